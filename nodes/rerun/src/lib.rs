//! What field operators watch: ROS messages turned into a Rerun recording with a ready layout — the
//! ZED-left camera and image, disparities as raw values and as depth, clouds by colour and by label, the
//! Mech-Mind camera from the calibration, and time series of metrics, traits, rates and latencies.

pub mod compact;
pub mod convert;
pub mod feed;
pub mod inspect;
pub mod rotate;
pub mod scene;
pub mod sinks;

pub use scene::{Scene, SceneOptions};
