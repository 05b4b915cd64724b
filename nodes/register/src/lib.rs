//! The registration node's library: calibration (eq. 1, SO(3) averaging, calibration files, error
//! report), registration of depth onto ZED-left (eqs. 2–5), one depth image from messages to messages
//! (`frame`), and the output messages.

pub mod calib;
pub mod frame;
pub mod messages;
pub mod register;

pub use register::{
    depth_in_metres, detect_unit, DepthMetres, DepthUnit, Mode, Pinhole, Registered, Registration,
};
