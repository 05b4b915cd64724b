//! `plantstereo_msgs` (Rust module `plantstereo`): our own messages — the plant's per-frame traits from
//! the cloud node, and the online evaluation's per-frame metrics — and the values of the stereo node's
//! per-pixel source image.

use serde::{Deserialize, Serialize};

use crate::geometry_msgs::Vector3;
use crate::ros_message;
use crate::std_msgs::Header;

/// Where a pixel of the stereo node's dense disparity came from: the values of its mono8 source image
/// (`/plantstereo/stereo/confidence`), made by the stereo node, read by the cloud node and drawn by
/// `rerun_node`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum StereoSource {
    /// No disparity.
    None = 0,
    /// Found by matching.
    Matched = 1,
    /// Continued from the last matched surface of the row at the image's right border.
    Border = 2,
    /// Interpolated between matched pixels of one surface (weak texture, rejected matches).
    Interpolated = 3,
    /// On the ground's plane, where the hole's side is ground.
    Plane = 4,
}

impl StereoSource {
    /// The sources of a disparity, in value order.
    pub const WITH_DISPARITY: [StereoSource; 4] = [
        StereoSource::Matched,
        StereoSource::Border,
        StereoSource::Interpolated,
        StereoSource::Plane,
    ];

    /// The name parameters use (`sources:=matched,plane`).
    pub fn name(self) -> &'static str {
        match self {
            StereoSource::None => "none",
            StereoSource::Matched => "matched",
            StereoSource::Border => "border",
            StereoSource::Interpolated => "interpolated",
            StereoSource::Plane => "plane",
        }
    }
}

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

/// `plantstereo_msgs/msg/RegistrationCheck`: one depth frame's registration error as the register node
/// measures it against the ZED (stereo's confident disparity and the views' photometric consistency),
/// and what online refinement did with it. Stamped as the depth image, in the ZED-left frame.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RegistrationCheck {
    pub header: Header,
    /// False when the frame gave no estimate (`status` says why); `error_px` is then NaN.
    pub measured: bool,
    /// Mean ZED-left image motion of the depth points from the transform in use to the one that fits
    /// the ZED's data (px).
    pub error_px: f64,
    /// Depth points tried and those that fit, and the fit's median residual (ln grey level).
    pub points: u32,
    pub inliers: u32,
    pub median_residual: f64,
    /// Whether refinement is on, and what this frame did: "moved 0.82 px", "gathering 2 of 3",
    /// "held: …", or why no estimate was made.
    pub refining: bool,
    pub status: String,
    /// The depth camera → ZED-left transform registering the next depth images.
    pub transform: crate::geometry_msgs::Transform,
    /// Seconds the check took.
    pub seconds: f64,
}
ros_message!(
    RegistrationCheck,
    "plantstereo_msgs/msg/RegistrationCheck",
    "std_msgs/Header header\nbool measured\nfloat64 error_px\nuint32 points\nuint32 inliers\nfloat64 median_residual\nbool refining\nstring status\ngeometry_msgs/Transform transform\nfloat64 seconds\n",
    [Header, crate::geometry_msgs::Transform]
);

#[cfg(test)]
mod interface_package {
    //! The ROS interface package (`msgs/ros/plantstereo_msgs`, what rosidl builds for rclpy and rclcpp)
    //! says what the Rust definitions say: each `.msg`, without its comments and blank lines, is the
    //! definition text our nodes publish with, and every message of ours has one.

    use super::PlantTraits;
    use crate::RosMessage;

    /// A `.msg` file's fields, as rosidl reads them: comments (`#` to the end of the line) and blank
    /// lines dropped, whitespace between type and name made one space.
    fn fields(msg: &str) -> String {
        msg.lines()
            .map(|l| {
                l.split('#')
                    .next()
                    .unwrap_or("")
                    .split_whitespace()
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .filter(|l| !l.is_empty())
            .map(|l| l + "\n")
            .collect()
    }

    #[test]
    fn every_msg_file_matches_its_rust_definition() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("ros/plantstereo_msgs/msg");
        let ours: Vec<_> = crate::all_definitions()
            .into_iter()
            .filter(|d| d.type_name.starts_with("plantstereo_msgs/"))
            .collect();
        assert_eq!(ours.len(), 3);
        let mut files: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        files.sort();
        let mut expected: Vec<String> = ours
            .iter()
            .map(|d| format!("{}.msg", d.type_name.rsplit('/').next().unwrap()))
            .collect();
        expected.sort();
        assert_eq!(files, expected, "one .msg per message of ours, no other");
        for def in ours {
            let name = def.type_name.rsplit('/').next().unwrap();
            let text = std::fs::read_to_string(dir.join(format!("{name}.msg"))).unwrap();
            assert_eq!(fields(&text), def.text, "{name}.msg");
        }
        assert_eq!(PlantTraits::DEF.type_name, "plantstereo_msgs/msg/PlantTraits");
    }

    #[test]
    fn the_cmake_file_generates_every_msg() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("ros/plantstereo_msgs");
        let cmake = std::fs::read_to_string(root.join("CMakeLists.txt")).unwrap();
        for name in ["PlantTraits", "EvalMetrics", "RegistrationCheck"] {
            assert!(cmake.contains(&format!("\"msg/{name}.msg\"")), "{name}");
        }
        let xml = std::fs::read_to_string(root.join("package.xml")).unwrap();
        assert!(xml.contains("<member_of_group>rosidl_interface_packages</member_of_group>"));
        for dep in ["std_msgs", "geometry_msgs"] {
            assert!(
                xml.contains(&format!("<depend>{dep}</depend>")) && cmake.contains(dep),
                "{dep}"
            );
        }
    }
}
