//! The registration node's library: calibration (eq. 1, SO(3) averaging, calibration files, error
//! report), registration of depth onto ZED-left (eqs. 2–5), and the output messages.

pub mod calib;
pub mod messages;
pub mod register;

pub use register::{depth_in_metres, DepthMetres, DepthUnit, Mode, Pinhole, Registered, Registration};
