//! Every topic our nodes publish, with its type, QoS and publishing node: the one table nodes advertise
//! from ([`crate::RosNode::advertise`]) and `docs/topics.md` is tested against, so that a subscriber's
//! reference cannot drift from what the nodes do.

use ros2_client::QosProfile;

use crate::drivers::ours;

/// A publication's QoS, in the terms a ROS 2 user sets on their subscription.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Qos {
    /// Reliable, volatile, keep last `depth` (rclcpp's default with that depth).
    Reliable { depth: usize },
    /// Reliable, transient local, keep last 1: late subscribers get the last sample.
    Latched,
}

impl Qos {
    pub fn profile(self) -> QosProfile {
        match self {
            Qos::Reliable { depth } => crate::qos::reliable(depth),
            Qos::Latched => crate::qos::latched(),
        }
    }

    /// How `docs/topics.md` writes it.
    pub fn describe(self) -> String {
        match self {
            Qos::Reliable { depth } => format!("reliable, volatile, keep last {depth}"),
            Qos::Latched => "reliable, transient local, keep last 1".into(),
        }
    }
}

/// One topic a node of ours publishes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Published {
    pub topic: &'static str,
    pub type_name: &'static str,
    pub qos: Qos,
    /// The executable that publishes it.
    pub node: &'static str,
}

const fn reliable(depth: usize) -> Qos {
    Qos::Reliable { depth }
}

const fn topic(topic: &'static str, type_name: &'static str, qos: Qos, node: &'static str) -> Published {
    Published {
        topic,
        type_name,
        qos,
        node,
    }
}

/// Every topic our nodes publish (names before remapping).
pub const PUBLISHED: &[Published] = &[
    topic(
        ours::REGISTERED_DISPARITY,
        "stereo_msgs/msg/DisparityImage",
        reliable(5),
        "register",
    ),
    topic(
        ours::REGISTERED_DEPTH,
        "sensor_msgs/msg/Image",
        reliable(5),
        "register",
    ),
    topic(
        ours::REGISTERED_INFO,
        "sensor_msgs/msg/CameraInfo",
        reliable(5),
        "register",
    ),
    topic(
        ours::REGISTRATION_CHECK,
        "plantstereo_msgs/msg/RegistrationCheck",
        reliable(5),
        "register",
    ),
    topic(
        ours::REFINED_TRANSFORM,
        "geometry_msgs/msg/TransformStamped",
        Qos::Latched,
        "register",
    ),
    topic(
        ours::STEREO_DISPARITY,
        "stereo_msgs/msg/DisparityImage",
        reliable(5),
        "stereo",
    ),
    topic(
        ours::STEREO_INFO,
        "sensor_msgs/msg/CameraInfo",
        reliable(5),
        "stereo",
    ),
    topic(
        ours::STEREO_SOURCE,
        "sensor_msgs/msg/Image",
        reliable(5),
        "stereo",
    ),
    topic(ours::CLOUD, "sensor_msgs/msg/PointCloud2", reliable(5), "cloud"),
    topic(
        ours::CLOUD_PLANT,
        "sensor_msgs/msg/PointCloud2",
        reliable(5),
        "cloud",
    ),
    topic(
        ours::CLOUD_GROUND,
        "sensor_msgs/msg/PointCloud2",
        reliable(5),
        "cloud",
    ),
    topic(
        ours::TRAITS,
        "plantstereo_msgs/msg/PlantTraits",
        reliable(10),
        "cloud",
    ),
    topic(
        ours::EVAL_METRICS,
        "plantstereo_msgs/msg/EvalMetrics",
        reliable(10),
        "eval",
    ),
];

/// The entry of `topic`, if a node of ours publishes it.
pub fn published(topic: &str) -> Option<&'static Published> {
    PUBLISHED.iter().find(|p| p.topic == topic)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_topic_once_and_qos_as_the_presets() {
        for (i, p) in PUBLISHED.iter().enumerate() {
            assert!(
                PUBLISHED[i + 1..].iter().all(|q| q.topic != p.topic),
                "{} twice",
                p.topic
            );
            assert!(p.topic.starts_with("/plantstereo/"), "{}", p.topic);
            assert!(
                plantstereo_msgs::definition(p.type_name).is_some(),
                "{}",
                p.type_name
            );
        }
        assert_eq!(
            published(ours::TRAITS).unwrap().qos.profile(),
            crate::qos::reliable(10)
        );
        assert_eq!(Qos::Latched.profile(), crate::qos::latched());
        assert_eq!(reliable(5).describe(), "reliable, volatile, keep last 5");
        assert!(published("/zed/zed_node/left/color/rect/image").is_none());
    }
}

#[cfg(test)]
mod doc {
    //! `docs/topics.md` against the code: every topic we publish has its row with the type, QoS and
    //! node of [`PUBLISHED`], no row names a topic we do not publish, and every driver topic we read
    //! (each release) is listed.

    use super::*;
    use crate::drivers::{DepthDriver, ZedDriver};

    fn doc() -> String {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/topics.md");
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    }

    /// The cells of the table rows under `heading` (up to the next heading of that level or higher).
    fn rows(doc: &str, heading: &str) -> Vec<Vec<String>> {
        let start = doc.find(heading).unwrap_or_else(|| panic!("no '{heading}'"));
        let section = &doc[start + heading.len()..];
        let section = &section[..section.find("\n## ").unwrap_or(section.len())];
        section
            .lines()
            .filter(|l| l.starts_with("| `"))
            .map(|l| {
                l.trim_matches('|')
                    .split('|')
                    .map(|c| c.trim().to_string())
                    .collect()
            })
            .collect()
    }

    #[test]
    fn topics_doc_lists_every_topic() {
        let doc = doc();
        let published = rows(&doc, "## What the nodes publish");
        assert_eq!(published.len(), PUBLISHED.len(), "rows: {published:?}");
        for p in PUBLISHED {
            let row = published
                .iter()
                .find(|r| r[0] == format!("`{}`", p.topic))
                .unwrap_or_else(|| panic!("docs/topics.md has no row for {}", p.topic));
            assert_eq!(row[1], format!("`{}`", p.type_name), "{}", p.topic);
            assert_eq!(row[2], p.qos.describe(), "{}", p.topic);
            assert_eq!(row[3], p.node, "{}", p.topic);
        }
        let read = rows(&doc, "## What the nodes read");
        let listed = |topic: &str| {
            read.iter().any(|r| r[0] == format!("`{topic}`")) || doc.contains(&format!("`{topic}`"))
        };
        for zed in [ZedDriver::Zed5, ZedDriver::Zed4] {
            let t = zed.topics();
            for topic in [t.left_image, t.right_image, t.left_info, t.right_info] {
                assert!(listed(topic), "docs/topics.md does not name {topic}");
            }
        }
        for depth in [DepthDriver::MechEye2_3, DepthDriver::MechEye2_0] {
            let t = depth.topics();
            for topic in [t.depth, t.info, t.color] {
                assert!(listed(topic), "docs/topics.md does not name {topic}");
            }
        }
        for topic in [ours::TF, ours::TF_STATIC] {
            assert!(read.iter().any(|r| r[0] == format!("`{topic}`")), "{topic}");
        }
    }
}
