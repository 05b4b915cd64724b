//! The camera drivers' topics and frames, as their releases publish them: the one place where node and
//! simulator names of driver inputs come from. Parameter `drivers` picks a release (default: current).
//!
//! Checked against the drivers' own source (see each constant). ZED: stereolabs/zed-ros2-wrapper,
//! `zed_components/src/zed_camera/src/zed_camera_component_video_depth.cpp` (topic names) and
//! `zed_camera_component_main.cpp` (`setTFCoordFrameNames`, QoS `mQos(QOS_QUEUE_SIZE)` = reliable,
//! volatile, keep last 10), CHANGELOG v5.1.0 (the rename). Mech-Eye: MechMindRobotics/mecheye_ros2_interface,
//! `src/MechMindCamera.cpp` (`create_publisher<Image>("/mechmind/depth_map", 1)`: reliable, keep last 1),
//! `include/MechMindCamera.h` (`depth_frame_id = "mechmind_camera/depth_map"`), `migration-guide.md`
//! (2.0.2 → 2.3.4: `/mechmind/depth_image` → `/mechmind/depth_map`).

use serde::{Deserialize, Serialize};

/// The ZED ROS 2 wrapper release whose names to use.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ZedDriver {
    /// zed-ros2-wrapper 5.1 and later: `~/left/color/rect/image`, `<camera>_left_camera_frame_optical`.
    #[default]
    #[serde(rename = "zed5")]
    Zed5,
    /// zed-ros2-wrapper 4.x–5.0: `~/left/image_rect_color`, `<camera>_left_camera_optical_frame`.
    #[serde(rename = "zed4")]
    Zed4,
}

/// The Mech-Eye ROS 2 interface release whose names to use.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum DepthDriver {
    /// Mech-Eye ROS 2 interface for SDK 2.3.4 and later: `/mechmind/depth_map`.
    #[default]
    #[serde(rename = "mecheye2.3")]
    MechEye2_3,
    /// Mech-Eye ROS 2 interface for SDK 2.0.x: `/mechmind/depth_image`.
    #[serde(rename = "mecheye2.0")]
    MechEye2_0,
}

/// Node parameter `drivers`: a text (`-p drivers:=zed4,mecheye2.0`, the launch files' one switch) or a
/// map (`drivers: {zed: zed4, depth: mecheye2.0}` in a params file).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Drivers {
    pub zed: ZedDriver,
    pub depth: DepthDriver,
}

impl<'de> Deserialize<'de> for Drivers {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(default, deny_unknown_fields)]
        struct Fields {
            zed: ZedDriver,
            depth: DepthDriver,
        }
        impl Default for Fields {
            fn default() -> Self {
                let d = Drivers::default();
                Fields {
                    zed: d.zed,
                    depth: d.depth,
                }
            }
        }
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = Drivers;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("driver releases as text (e.g. \"zed4,mecheye2.0\") or a map {zed, depth}")
            }
            fn visit_str<E: serde::de::Error>(self, text: &str) -> Result<Drivers, E> {
                text.parse().map_err(E::custom)
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<Drivers, A::Error> {
                let f = Fields::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                Ok(Drivers {
                    zed: f.zed,
                    depth: f.depth,
                })
            }
        }
        deserializer.deserialize_any(Visit)
    }
}

impl std::str::FromStr for Drivers {
    type Err = String;

    /// `zed4,mecheye2.0` (either part may be left out, in any order; omitted parts stay current).
    fn from_str(text: &str) -> Result<Self, String> {
        let mut drivers = Drivers::default();
        for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            match part {
                "zed5" => drivers.zed = ZedDriver::Zed5,
                "zed4" => drivers.zed = ZedDriver::Zed4,
                "mecheye2.3" => drivers.depth = DepthDriver::MechEye2_3,
                "mecheye2.0" => drivers.depth = DepthDriver::MechEye2_0,
                other => {
                    return Err(format!(
                    "driver release '{other}' is not known: expected zed5 or zed4, mecheye2.3 or mecheye2.0"
                ))
                }
            }
        }
        Ok(drivers)
    }
}

/// The ZED node's namespace and name as the wrapper's launch file sets them by default (`camera_name`
/// zed, `node_name` zed_node: `zed_wrapper/launch/zed_camera.launch.py`).
pub const ZED_NODE: &str = "/zed/zed_node";
/// The ZED's tf frames above the optical ones, the same in every release (the wrapper's URDF,
/// `zed_macro.urdf.xacro`: `${name}_camera_link` → `${name}_left_camera_frame` → optical).
pub const ZED_CAMERA_LINK: &str = "zed_camera_link";
pub const ZED_LEFT_CAMERA_FRAME: &str = "zed_left_camera_frame";
pub const ZED_RIGHT_CAMERA_FRAME: &str = "zed_right_camera_frame";

/// The ZED topics a node subscribes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ZedTopics {
    pub left_image: &'static str,
    pub right_image: &'static str,
    /// camera_info beside the image (`image_transport::getCameraInfoTopic`); 5.1+ also publishes a copy
    /// at `<image>/camera_info`.
    pub left_info: &'static str,
    pub right_info: &'static str,
}

/// The Mech-Eye topics a node subscribes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DepthTopics {
    pub depth: &'static str,
    /// Shared by every image the camera captures: the 2D camera's intrinsics follow a 2D capture.
    pub info: &'static str,
    /// The 2D capture (BGR8): `create_publisher<Image>("/mechmind/color_image", 1)` in both releases.
    pub color: &'static str,
}

impl ZedDriver {
    pub const fn topics(self) -> ZedTopics {
        match self {
            // video_depth.cpp (5.1+): make_topic(sens_left, color, rectified, type_image).
            ZedDriver::Zed5 => ZedTopics {
                left_image: "/zed/zed_node/left/color/rect/image",
                right_image: "/zed/zed_node/right/color/rect/image",
                left_info: "/zed/zed_node/left/color/rect/camera_info",
                right_info: "/zed/zed_node/right/color/rect/camera_info",
            },
            // video_depth.cpp (≤ 5.0): "/image_rect_color" under "left"/"right".
            ZedDriver::Zed4 => ZedTopics {
                left_image: "/zed/zed_node/left/image_rect_color",
                right_image: "/zed/zed_node/right/image_rect_color",
                left_info: "/zed/zed_node/left/camera_info",
                right_info: "/zed/zed_node/right/camera_info",
            },
        }
    }

    /// The optical frames of the left and right cameras (`mLeftCamOptFrameId`, `mRightCamOptFrameId`).
    pub const fn optical_frames(self) -> (&'static str, &'static str) {
        match self {
            ZedDriver::Zed5 => ("zed_left_camera_frame_optical", "zed_right_camera_frame_optical"),
            ZedDriver::Zed4 => ("zed_left_camera_optical_frame", "zed_right_camera_optical_frame"),
        }
    }
}

impl DepthDriver {
    pub const fn topics(self) -> DepthTopics {
        match self {
            DepthDriver::MechEye2_3 => DepthTopics {
                depth: "/mechmind/depth_map",
                info: "/mechmind/camera_info",
                color: "/mechmind/color_image",
            },
            DepthDriver::MechEye2_0 => DepthTopics {
                depth: "/mechmind/depth_image",
                info: "/mechmind/camera_info",
                color: "/mechmind/color_image",
            },
        }
    }

    /// The depth image's frame id (`depth_frame_id`, the same string in both releases).
    pub fn depth_frame(self) -> &'static str {
        "mechmind_camera/depth_map"
    }
}

/// Topics of the plantstereo nodes themselves.
pub mod ours {
    pub const REGISTERED_DISPARITY: &str = "/plantstereo/registered/disparity";
    pub const REGISTERED_DEPTH: &str = "/plantstereo/registered/depth";
    pub const REGISTERED_INFO: &str = "/plantstereo/registered/camera_info";
    /// With `check: true` or `refine: true`: each depth frame's measured registration error
    /// (`plantstereo_msgs/RegistrationCheck`), and with `refine: true` the refined depth camera →
    /// ZED-left transform (`geometry_msgs/TransformStamped`, transient local: latched).
    pub const REGISTRATION_CHECK: &str = "/plantstereo/registered/check";
    pub const REFINED_TRANSFORM: &str = "/plantstereo/registered/refined_transform";
    pub const STEREO_DISPARITY: &str = "/plantstereo/stereo/disparity";
    /// ZED-left's camera_info of each stereo disparity, stamped as it: with `roi`, the window the
    /// disparity covers, as image_proc publishes a crop (full-frame K and P, `roi` set).
    pub const STEREO_INFO: &str = "/plantstereo/stereo/camera_info";
    /// With `dense: true`: where each stereo disparity came from (mono8: 0 none, 1 matched,
    /// 2 right-border fill, 3 interpolated, 4 ground plane), stamped as the disparity.
    pub const STEREO_SOURCE: &str = "/plantstereo/stereo/confidence";
    pub const CLOUD: &str = "/plantstereo/cloud";
    pub const CLOUD_PLANT: &str = "/plantstereo/cloud/plant";
    pub const CLOUD_GROUND: &str = "/plantstereo/cloud/ground";
    pub const TRAITS: &str = "/plantstereo/traits";
    pub const EVAL_METRICS: &str = "/plantstereo/eval/metrics";
    pub const TF_STATIC: &str = "/tf_static";
    pub const TF: &str = "/tf";
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn current_releases_are_the_default_and_legacy_ones_are_named() {
        let d = Drivers::default();
        assert_eq!(d.zed.topics().left_image, "/zed/zed_node/left/color/rect/image");
        assert_eq!(
            d.zed.topics().right_info,
            "/zed/zed_node/right/color/rect/camera_info"
        );
        assert_eq!(d.depth.topics().depth, "/mechmind/depth_map");
        assert_eq!(d.zed.optical_frames().0, "zed_left_camera_frame_optical");
        let legacy: Drivers = serde_yaml::from_str("{zed: zed4, depth: mecheye2.0}").unwrap();
        assert_eq!(
            serde_yaml::from_str::<Drivers>("zed4,mecheye2.0").unwrap(),
            legacy
        );
        assert_eq!(
            serde_yaml::from_str::<Drivers>("{zed: zed4}").unwrap().depth,
            DepthDriver::MechEye2_3
        );
        assert_eq!(
            legacy.zed.topics().left_image,
            "/zed/zed_node/left/image_rect_color"
        );
        assert_eq!(legacy.depth.topics().depth, "/mechmind/depth_image");
        assert_eq!(legacy.zed.optical_frames().1, "zed_right_camera_optical_frame");
        assert_eq!("mecheye2.0, zed4".parse::<Drivers>().unwrap(), legacy);
        assert_eq!("".parse::<Drivers>().unwrap(), d);
        let err = "zed4,kinect".parse::<Drivers>().unwrap_err();
        assert!(err.contains("'kinect'") && err.contains("mecheye2.0"), "{err}");
        for text in ["{zed: zed6}", "{depth: mecheye3}", "{camera: zed}"] {
            assert!(serde_yaml::from_str::<Drivers>(text).is_err(), "{text}");
        }
        // Every name resolves under the ZED node's namespace.
        for z in [ZedDriver::Zed5, ZedDriver::Zed4] {
            let t = z.topics();
            for name in [t.left_image, t.right_image, t.left_info, t.right_info] {
                assert!(name.starts_with(ZED_NODE), "{name}");
            }
        }
    }
}
