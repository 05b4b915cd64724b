//! rosbag2 `metadata.yaml`: written as version 5 (read by Humble and Jazzy alike), read leniently from
//! versions 4–9, whose `offered_qos_profiles` may be a YAML string (≤ 8) or a list (9).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// The metadata version this crate writes.
pub const WRITTEN_VERSION: u32 = 5;

/// One topic of a bag.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicMetadata {
    pub name: String,
    #[serde(rename = "type")]
    pub type_name: String,
    pub serialization_format: String,
    /// The QoS profiles of the recorded publishers, as rosbag2's YAML text.
    #[serde(default, deserialize_with = "qos_text")]
    pub offered_qos_profiles: String,
}

fn qos_text<'de, D: serde::Deserializer<'de>>(d: D) -> Result<String, D::Error> {
    let value = serde_yaml::Value::deserialize(d)?;
    Ok(match value {
        serde_yaml::Value::String(s) => s,
        serde_yaml::Value::Null => String::new(),
        other => serde_yaml::to_string(&other).map_err(serde::de::Error::custom)?,
    })
}

/// `custom_data: ~` (rosbag2 writes it for an empty map) reads as an empty map.
fn null_as_empty<'de, D: serde::Deserializer<'de>>(d: D) -> Result<BTreeMap<String, String>, D::Error> {
    Ok(Option::<BTreeMap<String, String>>::deserialize(d)?.unwrap_or_default())
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicWithCount {
    pub topic_metadata: TopicMetadata,
    pub message_count: u64,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Nanoseconds {
    pub nanoseconds: u64,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SinceEpoch {
    pub nanoseconds_since_epoch: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileInformation {
    pub path: String,
    pub starting_time: SinceEpoch,
    pub duration: Nanoseconds,
    pub message_count: u64,
}

/// The `rosbag2_bagfile_information` block.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BagInfo {
    pub version: u32,
    pub storage_identifier: String,
    /// Last message time minus first.
    pub duration: Nanoseconds,
    pub starting_time: SinceEpoch,
    pub message_count: u64,
    pub topics_with_message_count: Vec<TopicWithCount>,
    #[serde(default)]
    pub compression_format: String,
    #[serde(default)]
    pub compression_mode: String,
    pub relative_file_paths: Vec<String>,
    #[serde(default)]
    pub files: Vec<FileInformation>,
    #[serde(
        default,
        deserialize_with = "null_as_empty",
        skip_serializing_if = "BTreeMap::is_empty"
    )]
    pub custom_data: BTreeMap<String, String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Document {
    rosbag2_bagfile_information: BagInfo,
}

/// Why a metadata.yaml cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum MetadataError {
    #[error("{path}: not a rosbag2 metadata file: {message}")]
    Parse { path: String, message: String },
    #[error("{path}: metadata version {version} is not supported (expected 4 to 9)")]
    Version { path: String, version: u32 },
}

impl BagInfo {
    /// Parses metadata.yaml text (`path` names the file in errors).
    pub fn parse(text: &str, path: &str) -> Result<Self, MetadataError> {
        let doc: Document = serde_yaml::from_str(text).map_err(|e| MetadataError::Parse {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
        let info = doc.rosbag2_bagfile_information;
        if !(4..=9).contains(&info.version) {
            return Err(MetadataError::Version {
                path: path.to_owned(),
                version: info.version,
            });
        }
        Ok(info)
    }

    /// The metadata.yaml text (version 5).
    pub fn to_yaml(&self) -> String {
        let doc = Document {
            rosbag2_bagfile_information: BagInfo {
                version: WRITTEN_VERSION,
                ..self.clone()
            },
        };
        serde_yaml::to_string(&doc).expect("metadata serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/fixtures/rosbag2");

    #[test]
    fn reads_the_real_rosbag2_metadata_files() {
        for (bag, version, count, topics) in [("talker", 4, 20, 3), ("cdr_test", 7, 7, 2)] {
            let path = format!("{FIXTURES}/{bag}/metadata.yaml");
            let info = BagInfo::parse(&std::fs::read_to_string(&path).unwrap(), &path).unwrap();
            assert_eq!(
                (
                    info.version,
                    info.message_count,
                    info.topics_with_message_count.len()
                ),
                (version, count, topics)
            );
            assert_eq!(info.storage_identifier, "mcap");
            assert!(info.topics_with_message_count[0]
                .topic_metadata
                .offered_qos_profiles
                .contains("history: 3"));
        }
    }

    #[test]
    fn version_9_qos_lists_and_bad_files() {
        let v9 = "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  duration: {nanoseconds: 1}\n  starting_time: {nanoseconds_since_epoch: 2}\n  message_count: 1\n  topics_with_message_count:\n    - topic_metadata: {name: /a, type: std_msgs/msg/String, serialization_format: cdr, offered_qos_profiles: [{history: keep_last, depth: 10}]}\n      message_count: 1\n  relative_file_paths: [a_0.mcap]\n";
        let info = BagInfo::parse(v9, "m.yaml").unwrap();
        assert!(info.topics_with_message_count[0]
            .topic_metadata
            .offered_qos_profiles
            .contains("keep_last"));
        let written = BagInfo::parse(&info.to_yaml(), "w.yaml").unwrap();
        assert_eq!(written.version, 5);
        assert_eq!(written.topics_with_message_count, info.topics_with_message_count);
        let err = BagInfo::parse("rosbag2_bagfile_information:\n  version: 3\n", "old.yaml").unwrap_err();
        assert!(err.to_string().starts_with("old.yaml"), "{err}");
        assert!(
            BagInfo::parse(&v9.replace("version: 9", "version: 12"), "new.yaml")
                .unwrap_err()
                .to_string()
                .contains("version 12")
        );
    }
}
