//! The registration node's library: calibration (eq. 1, SO(3) averaging, calibration files, error
//! report, the chessboard test's corners in `chessboard`), registration of depth onto ZED-left
//! (eqs. 2–5), one depth image from messages to messages (`frame`), the output messages, and the
//! registration error measured against the ZED (`check`'s tile shifts, `align`), refined online
//! (`refine`) and checked from messages (`online`), the check's pieces between the node's inputs and outputs (`checking`), and the node's parameters
//! (`params`).

pub mod align;
pub mod calib;
pub mod check;
pub mod checking;
pub mod chessboard;
pub mod frame;
pub mod messages;
pub mod online;
pub mod params;
pub mod refine;
pub mod register;

pub use register::{
    depth_in_metres, detect_unit, DepthMetres, DepthUnit, Mode, Pinhole, Registered, Registration,
};
