//! ROS 2 message types used by the plantstereo nodes, as serde structs in `.msg` field order.
//! Each type knows its ROS name and `.msg` schema text; [`cdr`] encodes them as ROS 2 does on the wire.

pub mod builtin_interfaces;
pub mod camera_model;
pub mod cdr;
pub mod cloud_view;
pub mod float_tiff;
pub mod geometry_msgs;
pub mod image_view;
pub mod integer_png;
pub mod plantstereo;
pub mod roi;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
pub mod shared;
pub mod std_msgs;
pub mod stereo_msgs;
pub mod tf2_msgs;
pub mod type_hash;

pub use cdr::{decode, encode, CdrError};
pub use shared::Shared;

/// The definition of one ROS message type: its name and its `.msg` text.
#[derive(Debug)]
pub struct MsgDef {
    /// Full ROS type name, e.g. `sensor_msgs/msg/Image`.
    pub type_name: &'static str,
    /// The `.msg` text of this type alone.
    pub text: &'static str,
    /// The message types this one's fields refer to directly.
    pub deps: &'static [&'static MsgDef],
}

impl MsgDef {
    /// `sensor_msgs` of `sensor_msgs/msg/Image`.
    pub fn package(&self) -> &'static str {
        self.type_name.split('/').next().unwrap_or_default()
    }

    /// `Image` of `sensor_msgs/msg/Image`.
    pub fn name(&self) -> &'static str {
        self.type_name.rsplit('/').next().unwrap_or_default()
    }

    /// The DDS type name ROS 2 uses on the wire, e.g. `sensor_msgs::msg::dds_::Image_`.
    pub fn dds_type_name(&self) -> String {
        format!("{}::msg::dds_::{}_", self.package(), self.name())
    }

    /// The full definition in the rosbag2 / MCAP `ros2msg` schema format: this type's text, then every
    /// dependency once (depth-first), each after a line of 80 `=` and a `MSG: pkg/Type` line.
    pub fn schema_text(&self) -> String {
        let mut out = String::from(self.text);
        let mut seen: Vec<&'static str> = vec![self.type_name];
        fn visit(def: &MsgDef, seen: &mut Vec<&'static str>, out: &mut String) {
            for dep in def.deps {
                if seen.contains(&dep.type_name) {
                    continue;
                }
                seen.push(dep.type_name);
                out.push_str(&"=".repeat(80));
                out.push_str(&format!("\nMSG: {}/{}\n", dep.package(), dep.name()));
                out.push_str(dep.text);
                visit(dep, seen, out);
            }
        }
        visit(self, &mut seen, &mut out);
        out
    }
}

/// A ROS 2 message type: serde in `.msg` field order plus its definition.
pub trait RosMessage:
    serde::Serialize + serde::de::DeserializeOwned + Clone + std::fmt::Debug + Send + 'static
{
    /// Name and `.msg` text of this type.
    const DEF: &'static MsgDef;

    /// [`Self::DEF`] reached through a value (handy in macros).
    fn def_of(_: &Self) -> &'static MsgDef {
        Self::DEF
    }
}

/// Implements [`RosMessage`] for a struct: `ros_message!(Type, "pkg/msg/Type", TEXT, [DepTypes])`.
macro_rules! ros_message {
    ($ty:ty, $type_name:literal, $text:expr, [$($dep:ty),*]) => {
        impl $crate::RosMessage for $ty {
            const DEF: &'static $crate::MsgDef = &$crate::MsgDef {
                type_name: $type_name,
                text: $text,
                deps: &[$(<$dep as $crate::RosMessage>::DEF),*],
            };
        }
    };
}
pub(crate) use ros_message;

/// Every message definition this crate provides, for tools that look types up by name.
pub fn all_definitions() -> Vec<&'static MsgDef> {
    vec![
        builtin_interfaces::Time::DEF,
        builtin_interfaces::Duration::DEF,
        std_msgs::Header::DEF,
        sensor_msgs::RegionOfInterest::DEF,
        sensor_msgs::Image::DEF,
        sensor_msgs::CameraInfo::DEF,
        sensor_msgs::PointField::DEF,
        sensor_msgs::PointCloud2::DEF,
        stereo_msgs::DisparityImage::DEF,
        geometry_msgs::Vector3::DEF,
        geometry_msgs::Quaternion::DEF,
        geometry_msgs::Transform::DEF,
        geometry_msgs::TransformStamped::DEF,
        tf2_msgs::TFMessage::DEF,
        rosgraph_msgs::Clock::DEF,
        plantstereo::PlantTraits::DEF,
        plantstereo::EvalMetrics::DEF,
        plantstereo::RegistrationCheck::DEF,
    ]
}

/// Looks a definition up by its full ROS type name (`pkg/msg/Type`, or `pkg/Type`).
pub fn definition(type_name: &str) -> Option<&'static MsgDef> {
    all_definitions()
        .into_iter()
        .find(|d| d.type_name == type_name || format!("{}/{}", d.package(), d.name()) == type_name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schema_text_lists_each_dependency_once_depth_first() {
        let text = stereo_msgs::DisparityImage::DEF.schema_text();
        let sections: Vec<&str> = text.lines().filter(|l| l.starts_with("MSG: ")).collect();
        assert_eq!(
            sections,
            [
                "MSG: std_msgs/Header",
                "MSG: builtin_interfaces/Time",
                "MSG: sensor_msgs/Image",
                "MSG: sensor_msgs/RegionOfInterest"
            ]
        );
        assert_eq!(text.matches(&"=".repeat(80)).count(), 4);
        assert!(text.starts_with("std_msgs/Header header\n"));
    }

    #[test]
    fn names_split_into_package_and_type() {
        let def = sensor_msgs::Image::DEF;
        assert_eq!(def.package(), "sensor_msgs");
        assert_eq!(def.name(), "Image");
        assert_eq!(def.dds_type_name(), "sensor_msgs::msg::dds_::Image_");
        assert_eq!(
            definition("sensor_msgs/Image").unwrap().type_name,
            "sensor_msgs/msg/Image"
        );
        assert!(definition("sensor_msgs/msg/Nope").is_none());
    }
}
