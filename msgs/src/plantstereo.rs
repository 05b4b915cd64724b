//! `plantstereo_msgs` (Rust module `plantstereo`): our own messages — the plant's per-frame traits from
//! the cloud node, and the online evaluation's per-frame metrics.

use serde::{Deserialize, Serialize};

use crate::geometry_msgs::Vector3;
use crate::ros_message;
use crate::std_msgs::Header;

/// `plantstereo_msgs/msg/PlantTraits`. Lengths in metres, areas in m², in the header's frame (ZED-left
/// optical); the ground plane is normal·p + ground_offset = 0, normal towards the camera.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlantTraits {
    pub header: Header,
    pub plant_height: f64,
    pub canopy_area: f64,
    pub footprint_area: f64,
    pub plant_points: u32,
    pub ground_points: u32,
    pub ground_normal: Vector3,
    pub ground_offset: f64,
    /// False when no ground plane was found (the other values are then zero).
    pub ground_found: bool,
}
ros_message!(
    PlantTraits,
    "plantstereo_msgs/msg/PlantTraits",
    "std_msgs/Header header\nfloat64 plant_height\nfloat64 canopy_area\nfloat64 footprint_area\nuint32 plant_points\nuint32 ground_points\ngeometry_msgs/Vector3 ground_normal\nfloat64 ground_offset\nbool ground_found\n",
    [Header, Vector3]
);

/// `plantstereo_msgs/msg/EvalMetrics`: one frame's stereo disparity scored against the registered
/// (depth-camera) disparity with the PlantStereo metrics, over pixels with 0 < d* < D_max. `counted`
/// takes invalid estimates as 0, `valid_only` leaves them out; bad values in %, one per threshold.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalMetrics {
    pub header: Header,
    pub thresholds: Vec<f64>,
    pub bad_counted: Vec<f64>,
    pub bad_valid_only: Vec<f64>,
    pub epe_counted: f64,
    pub rmse_counted: f64,
    pub epe_valid_only: f64,
    pub rmse_valid_only: f64,
    /// % of the evaluated pixels with a valid estimate.
    pub density: f64,
    pub gt_pixels: u32,
    /// Frames scored so far by this node.
    pub frames: u32,
}
ros_message!(
    EvalMetrics,
    "plantstereo_msgs/msg/EvalMetrics",
    "std_msgs/Header header\nfloat64[] thresholds\nfloat64[] bad_counted\nfloat64[] bad_valid_only\nfloat64 epe_counted\nfloat64 rmse_counted\nfloat64 epe_valid_only\nfloat64 rmse_valid_only\nfloat64 density\nuint32 gt_pixels\nuint32 frames\n",
    [Header]
);
