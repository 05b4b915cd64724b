//! Message values for the `topic` tool: YAML/JSON text ↔ typed messages, defaults filled in, and the
//! table of message types it can publish and echo.

pub mod flood;

use anyhow::Context as _;
use plantstereo_msgs::RosMessage;

/// Calls `$body` with `$M` bound to the message type named `$name` (`pkg/msg/Type` or `pkg/Type`).
#[macro_export]
macro_rules! with_message_type {
    ($name:expr, $M:ident => $body:expr) => {{
        use plantstereo_msgs::{
            builtin_interfaces, geometry_msgs, plantstereo, sensor_msgs, std_msgs, stereo_msgs, tf2_msgs,
        };
        let def = plantstereo_msgs::definition($name);
        match def.map(|d| d.type_name) {
            Some("sensor_msgs/msg/Image") => {
                type $M = sensor_msgs::Image;
                $body
            }
            Some("sensor_msgs/msg/CameraInfo") => {
                type $M = sensor_msgs::CameraInfo;
                $body
            }
            Some("sensor_msgs/msg/PointCloud2") => {
                type $M = sensor_msgs::PointCloud2;
                $body
            }
            Some("sensor_msgs/msg/PointField") => {
                type $M = sensor_msgs::PointField;
                $body
            }
            Some("sensor_msgs/msg/RegionOfInterest") => {
                type $M = sensor_msgs::RegionOfInterest;
                $body
            }
            Some("plantstereo_msgs/msg/EvalMetrics") => {
                type $M = plantstereo::EvalMetrics;
                $body
            }
            Some("plantstereo_msgs/msg/RegistrationCheck") => {
                type $M = plantstereo::RegistrationCheck;
                $body
            }
            Some("plantstereo_msgs/msg/PlantTraits") => {
                type $M = plantstereo::PlantTraits;
                $body
            }
            Some("stereo_msgs/msg/DisparityImage") => {
                type $M = stereo_msgs::DisparityImage;
                $body
            }
            Some("std_msgs/msg/Header") => {
                type $M = std_msgs::Header;
                $body
            }
            Some("builtin_interfaces/msg/Time") => {
                type $M = builtin_interfaces::Time;
                $body
            }
            Some("builtin_interfaces/msg/Duration") => {
                type $M = builtin_interfaces::Duration;
                $body
            }
            Some("geometry_msgs/msg/Vector3") => {
                type $M = geometry_msgs::Vector3;
                $body
            }
            Some("geometry_msgs/msg/Quaternion") => {
                type $M = geometry_msgs::Quaternion;
                $body
            }
            Some("geometry_msgs/msg/Transform") => {
                type $M = geometry_msgs::Transform;
                $body
            }
            Some("geometry_msgs/msg/TransformStamped") => {
                type $M = geometry_msgs::TransformStamped;
                $body
            }
            Some("tf2_msgs/msg/TFMessage") => {
                type $M = tf2_msgs::TFMessage;
                $body
            }
            Some("rosgraph_msgs/msg/Clock") => {
                type $M = plantstereo_msgs::rosgraph_msgs::Clock;
                $body
            }
            _ => Err(anyhow::anyhow!(
                "unknown message type '{}': expected one of {}",
                $name,
                plantstereo_msgs::all_definitions()
                    .iter()
                    .map(|d| d.type_name)
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        }
    }};
}

/// Parses a message from YAML (or JSON) text; fields left out keep their default values (the msgs types
/// are `serde(default)`), as with `ros2 topic pub`. Unknown or mistyped fields are errors naming the field.
pub fn message_from_text<M: RosMessage>(text: &str) -> anyhow::Result<M> {
    let text = if text.trim().is_empty() { "{}" } else { text };
    // Through a JSON value: serde_yaml cannot feed `uint8[]` (serde_bytes) fields directly.
    let value: serde_json::Value =
        serde_yaml::from_str(text).with_context(|| format!("message text is not YAML: {text}"))?;
    serde_path_to_error::deserialize(value).map_err(|e| {
        anyhow::anyhow!(
            "message text does not fit {}: {}: {}",
            M::DEF.type_name,
            e.path(),
            e.inner()
        )
    })
}

/// One message as a single JSON line (what `topic echo` prints).
pub fn message_to_json<M: RosMessage>(msg: &M) -> anyhow::Result<String> {
    Ok(serde_json::to_string(msg)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};

    #[test]
    fn defaults_fill_missing_fields() {
        let img: Image = message_from_text(
            "{header: {frame_id: left}, width: 2, height: 1, encoding: mono8, step: 2, data: [7, 9]}",
        )
        .unwrap();
        assert_eq!((img.width, img.height, img.step), (2, 1, 2));
        assert_eq!(img.header.frame_id, "left");
        assert_eq!(img.data, [7, 9]);
        let info: CameraInfo = message_from_text("").unwrap();
        assert_eq!(info, CameraInfo::default());
    }

    #[test]
    fn unknown_fields_and_types_are_named() {
        let err = message_from_text::<Image>("{header: {frame: x}}").unwrap_err();
        assert!(
            format!("{err:#}").contains("sensor_msgs/msg/Image: header.frame: unknown field `frame`"),
            "{err:#}"
        );
        let err = message_from_text::<Image>("{width: wide}").unwrap_err();
        assert!(format!("{err:#}").contains("invalid type"), "{err:#}");
    }

    #[test]
    fn json_round_trip() {
        let img: Image = message_from_text("{width: 1, data: [1, 2, 3]}").unwrap();
        let line = message_to_json(&img).unwrap();
        assert_eq!(message_from_text::<Image>(&line).unwrap(), img);
    }

    #[test]
    fn type_table() {
        let name =
            with_message_type!("sensor_msgs/CameraInfo", M => Ok(<M as RosMessage>::DEF.type_name)).unwrap();
        assert_eq!(name, "sensor_msgs/msg/CameraInfo");
        let err =
            with_message_type!("foo_msgs/msg/Bar", M => Ok(<M as RosMessage>::DEF.type_name)).unwrap_err();
        assert!(err
            .to_string()
            .contains("unknown message type 'foo_msgs/msg/Bar'"));
    }
}
