//! `stereo_msgs/DisparityImage`: a float disparity image with focal length, baseline and search range.

use serde::{Deserialize, Serialize};

use crate::ros_message;
use crate::sensor_msgs::{Image, RegionOfInterest};
use crate::std_msgs::Header;

/// `stereo_msgs/msg/DisparityImage`. `image` is 32FC1; depth Z = f·T/d; invalid pixels hold a value
/// below `min_disparity` (NaN, inf, or −1 are common), per the message's own convention.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DisparityImage {
    pub header: Header,
    pub image: Image,
    /// Focal length in pixels.
    pub f: f32,
    /// Baseline in world units (metres).
    pub t: f32,
    pub valid_window: RegionOfInterest,
    pub min_disparity: f32,
    pub max_disparity: f32,
    /// Smallest disparity increment the estimator resolves.
    pub delta_d: f32,
}
ros_message!(
    DisparityImage,
    "stereo_msgs/msg/DisparityImage",
    "std_msgs/Header header\nsensor_msgs/Image image\nfloat32 f\nfloat32 t\nsensor_msgs/RegionOfInterest valid_window\nfloat32 min_disparity\nfloat32 max_disparity\nfloat32 delta_d\n",
    [Header, Image, RegionOfInterest]
);
