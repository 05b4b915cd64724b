//! `plantstereo_msgs/PlantTraits` (Rust module `plantstereo`): the plant's per-frame traits from the
//! cloud node, with the ground plane they were measured against.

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
