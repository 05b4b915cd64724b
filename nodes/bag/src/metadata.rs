//! rosbag2 bag metadata: `metadata.yaml` and the `serialized_metadata` of the MCAP `rosbag2` record,
//! written as version 5 (every distro reads it) or 9 (Jazzy+), read leniently from versions 4–9.
//!
//! The shapes follow rosbag2's own code: `rosbag2_storage/include/rosbag2_storage/yaml.hpp`
//! (`convert<BagMetadata>::encode`/`decode`: keys in this order, `files` from v5, `custom_data` v6,
//! `type_description_hash` v7, `ros_distro` v8, QoS as a YAML *string* with numeric enums up to v8 and a
//! *list* with rmw's names in v9), and `metadata_io.cpp` (`write_metadata` alone wraps the map under
//! `rosbag2_bagfile_information`; `rosbag2_storage_mcap/src/mcap_storage.cpp` `update_metadata` stores
//! the bare map, and Jazzy's `read_metadata` decodes it without a wrapper).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// The metadata version written by default: Humble's, which Iron, Jazzy and Kilted decode as well.
pub const WRITTEN_VERSION: u32 = 5;

/// The versions `bag record --metadata-version` writes: 5 (every distro) or 9 (Jazzy's own; Humble's
/// reader rejects its QoS lists).
pub const WRITABLE_VERSIONS: [u32; 2] = [5, 9];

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
    /// `RIHS01_…` (metadata v7+); empty when unknown.
    #[serde(default, skip_serializing)]
    pub type_description_hash: String,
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
    /// The recording distro (metadata v8+).
    #[serde(default, skip_serializing)]
    pub ros_distro: String,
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

    /// The metadata.yaml text at `self.version` (5 or 9): the map under `rosbag2_bagfile_information`.
    pub fn to_yaml(&self) -> String {
        let mut doc = serde_yaml::Mapping::new();
        doc.insert("rosbag2_bagfile_information".into(), self.encode().into());
        serde_yaml::to_string(&doc).expect("metadata serialises")
    }

    /// The `serialized_metadata` of the MCAP `rosbag2` record: the same map, without the wrapper.
    pub fn serialized_metadata(&self) -> String {
        serde_yaml::to_string(&self.encode()).expect("metadata serialises")
    }

    /// `convert<BagMetadata>::encode` at `self.version`: every key the version has, in rosbag2's order.
    fn encode(&self) -> serde_yaml::Mapping {
        use serde_yaml::{Mapping, Value};
        let v = self.version;
        let nanos = |key: &str, n: u64| Value::from(Mapping::from_iter([(key.into(), n.into())]));
        let mut m = Mapping::new();
        m.insert("version".into(), v.into());
        m.insert(
            "storage_identifier".into(),
            self.storage_identifier.clone().into(),
        );
        m.insert("duration".into(), nanos("nanoseconds", self.duration.nanoseconds));
        m.insert(
            "starting_time".into(),
            nanos(
                "nanoseconds_since_epoch",
                self.starting_time.nanoseconds_since_epoch,
            ),
        );
        m.insert("message_count".into(), self.message_count.into());
        let topics = self
            .topics_with_message_count
            .iter()
            .map(|t| {
                let md = &t.topic_metadata;
                let mut tm = Mapping::new();
                tm.insert("name".into(), md.name.clone().into());
                tm.insert("type".into(), md.type_name.clone().into());
                tm.insert(
                    "serialization_format".into(),
                    md.serialization_format.clone().into(),
                );
                let qos = if v >= 9 {
                    crate::qos::profiles_v9(&md.offered_qos_profiles)
                } else {
                    Value::String(md.offered_qos_profiles.clone())
                };
                tm.insert("offered_qos_profiles".into(), qos);
                if v >= 7 {
                    tm.insert(
                        "type_description_hash".into(),
                        md.type_description_hash.clone().into(),
                    );
                }
                let mut entry = Mapping::new();
                entry.insert("topic_metadata".into(), tm.into());
                entry.insert("message_count".into(), t.message_count.into());
                Value::from(entry)
            })
            .collect::<Vec<_>>();
        m.insert("topics_with_message_count".into(), topics.into());
        m.insert(
            "compression_format".into(),
            self.compression_format.clone().into(),
        );
        m.insert("compression_mode".into(), self.compression_mode.clone().into());
        m.insert(
            "relative_file_paths".into(),
            self.relative_file_paths
                .iter()
                .cloned()
                .map(Value::from)
                .collect::<Vec<_>>()
                .into(),
        );
        let files = self
            .files
            .iter()
            .map(|f| {
                Value::from(Mapping::from_iter([
                    ("path".into(), f.path.clone().into()),
                    (
                        "starting_time".into(),
                        nanos("nanoseconds_since_epoch", f.starting_time.nanoseconds_since_epoch),
                    ),
                    ("duration".into(), nanos("nanoseconds", f.duration.nanoseconds)),
                    ("message_count".into(), f.message_count.into()),
                ]))
            })
            .collect::<Vec<_>>();
        m.insert("files".into(), files.into());
        if v >= 6 {
            let custom = Mapping::from_iter(
                self.custom_data
                    .iter()
                    .map(|(k, v)| (k.clone().into(), v.clone().into())),
            );
            m.insert("custom_data".into(), custom.into());
        }
        if v >= 8 {
            m.insert("ros_distro".into(), self.ros_distro.clone().into());
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/fixtures/rosbag2");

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
        assert_eq!(written.version, 9);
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

    #[test]
    fn serialized_metadata_is_the_bare_map_at_its_version() {
        let path = format!("{FIXTURES}/cdr_test/metadata.yaml");
        let mut info = BagInfo::parse(&std::fs::read_to_string(&path).unwrap(), &path).unwrap();
        info.version = 5;
        let v5: serde_yaml::Value = serde_yaml::from_str(&info.serialized_metadata()).unwrap();
        assert!(v5.get("rosbag2_bagfile_information").is_none());
        assert_eq!(v5["version"], 5);
        assert!(
            v5["files"].is_sequence() && v5.get("custom_data").is_none() && v5.get("ros_distro").is_none()
        );
        let topic = &v5["topics_with_message_count"][0]["topic_metadata"];
        assert!(topic["offered_qos_profiles"]
            .as_str()
            .unwrap()
            .contains("history: 3"));
        assert!(topic.get("type_description_hash").is_none());
        // metadata.yaml wraps the same map.
        let wrapped: serde_yaml::Value = serde_yaml::from_str(&info.to_yaml()).unwrap();
        assert_eq!(wrapped["rosbag2_bagfile_information"], v5);

        info.version = 9;
        info.ros_distro = "jazzy".into();
        let v9: serde_yaml::Value = serde_yaml::from_str(&info.serialized_metadata()).unwrap();
        assert_eq!(
            (v9["version"].as_u64(), v9["ros_distro"].as_str()),
            (Some(9), Some("jazzy"))
        );
        assert!(v9["custom_data"].is_mapping());
        let topic = &v9["topics_with_message_count"][0]["topic_metadata"];
        assert_eq!(topic["type_description_hash"], "");
        let qos = &topic["offered_qos_profiles"][0];
        assert_eq!(
            (
                qos["history"].as_str(),
                qos["reliability"].as_str(),
                qos["durability"].as_str(),
                qos["depth"].as_u64()
            ),
            (
                Some("unknown"),
                Some("reliable"),
                Some("transient_local"),
                Some(4)
            )
        );
        let back = BagInfo::parse(&info.to_yaml(), "v9.yaml").unwrap();
        assert_eq!(back.version, 9);
        assert_eq!(back.topics_with_message_count.len(), 2);
    }
}
