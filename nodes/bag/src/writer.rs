//! Writes rosbag2 bags in MCAP: `ros2` profile, `ros2msg` schemas from the message definitions, channel
//! QoS metadata, optional zstd chunks, and metadata.yaml (version 5) when finished.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _};
use plantstereo_msgs::{MsgDef, RosMessage};

use crate::metadata::{BagInfo, FileInformation, Nanoseconds, SinceEpoch, TopicMetadata, TopicWithCount};

/// Chunk compression of the MCAP files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compression {
    #[default]
    None,
    Zstd,
}

/// How a bag is written.
#[derive(Debug, Clone)]
pub struct WriterOptions {
    pub compression: Compression,
    /// Uncompressed bytes per chunk.
    pub chunk_size: u64,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            compression: Compression::None,
            chunk_size: 768 * 1024,
        }
    }
}

struct Topic {
    channel_id: u16,
    metadata: TopicMetadata,
    count: u64,
    sequence: u32,
}

/// A bag being written. Call [`BagWriter::finish`] to close the MCAP file and write metadata.yaml.
pub struct BagWriter {
    dir: PathBuf,
    file_name: String,
    mcap: mcap::Writer<BufWriter<File>>,
    topics: BTreeMap<String, Topic>,
    schemas: BTreeMap<&'static str, u16>,
    first_ns: Option<u64>,
    last_ns: u64,
}

impl BagWriter {
    /// Creates bag folder `dir` (must not exist, like `ros2 bag record -o`).
    pub fn create(dir: &Path, options: &WriterOptions) -> anyhow::Result<Self> {
        if dir.exists() {
            bail!("bag folder {} already exists", dir.display());
        }
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create bag folder {}", dir.display()))?;
        let stem = dir.file_name().and_then(|n| n.to_str()).unwrap_or("bag");
        let file_name = format!("{stem}_0.mcap");
        let file =
            File::create(dir.join(&file_name)).with_context(|| format!("cannot create {file_name}"))?;
        let compression = match options.compression {
            Compression::None => None,
            Compression::Zstd => Some(mcap::Compression::Zstd),
        };
        let mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("plantstereo_bag ", env!("CARGO_PKG_VERSION")))
            .compression(compression)
            .chunk_size(Some(options.chunk_size))
            .create(BufWriter::new(file))
            .context("cannot start the MCAP file")?;
        Ok(BagWriter {
            dir: dir.to_owned(),
            file_name,
            mcap,
            topics: BTreeMap::new(),
            schemas: BTreeMap::new(),
            first_ns: None,
            last_ns: 0,
        })
    }

    /// Declares `topic` of type `def` with the publishers' QoS (rosbag2's YAML text).
    pub fn add_topic(
        &mut self,
        topic: &str,
        def: &'static MsgDef,
        offered_qos_profiles: &str,
    ) -> anyhow::Result<()> {
        if let Some(existing) = self.topics.get(topic) {
            if existing.metadata.type_name != def.type_name {
                bail!(
                    "topic {topic} is already in the bag as {}, not {}",
                    existing.metadata.type_name,
                    def.type_name
                );
            }
            return Ok(());
        }
        let schema_id = match self.schemas.get(def.type_name) {
            Some(id) => *id,
            None => {
                let id = self
                    .mcap
                    .add_schema(def.type_name, "ros2msg", def.schema_text().as_bytes())?;
                self.schemas.insert(def.type_name, id);
                id
            }
        };
        let mut metadata = BTreeMap::new();
        metadata.insert("offered_qos_profiles".to_owned(), offered_qos_profiles.to_owned());
        let channel_id = self.mcap.add_channel(schema_id, topic, "cdr", &metadata)?;
        self.topics.insert(
            topic.to_owned(),
            Topic {
                channel_id,
                metadata: TopicMetadata {
                    name: topic.to_owned(),
                    type_name: def.type_name.to_owned(),
                    serialization_format: "cdr".into(),
                    offered_qos_profiles: offered_qos_profiles.to_owned(),
                },
                count: 0,
                sequence: 0,
            },
        );
        Ok(())
    }

    /// Appends a serialized message (CDR with encapsulation header) of a declared topic.
    pub fn write_raw(
        &mut self,
        topic: &str,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> anyhow::Result<()> {
        let entry = self
            .topics
            .get_mut(topic)
            .with_context(|| format!("topic {topic} was not added to the bag"))?;
        self.mcap.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: entry.channel_id,
                sequence: entry.sequence,
                log_time: log_time_ns,
                publish_time: publish_time_ns,
            },
            cdr,
        )?;
        entry.sequence = entry.sequence.wrapping_add(1);
        entry.count += 1;
        self.first_ns = Some(self.first_ns.map_or(log_time_ns, |f| f.min(log_time_ns)));
        self.last_ns = self.last_ns.max(log_time_ns);
        Ok(())
    }

    /// Serializes and appends a message, declaring its topic (reliable QoS, depth 10) on first use.
    pub fn write<M: RosMessage>(&mut self, topic: &str, log_time_ns: u64, msg: &M) -> anyhow::Result<()> {
        if !self.topics.contains_key(topic) {
            self.add_topic(topic, M::DEF, &crate::metadata::qos_profile_yaml(true, false, 10))?;
        }
        let cdr = plantstereo_msgs::encode(msg)?;
        self.write_raw(topic, log_time_ns, log_time_ns, &cdr)
    }

    /// Closes the MCAP file (summary, indexes) and writes metadata.yaml; returns what it wrote.
    pub fn finish(mut self) -> anyhow::Result<BagInfo> {
        let first = self.first_ns.unwrap_or(0);
        let duration = Nanoseconds {
            nanoseconds: self.last_ns.saturating_sub(first),
        };
        let count: u64 = self.topics.values().map(|t| t.count).sum();
        let info = BagInfo {
            version: crate::metadata::WRITTEN_VERSION,
            storage_identifier: "mcap".into(),
            duration,
            starting_time: SinceEpoch {
                nanoseconds_since_epoch: first,
            },
            message_count: count,
            topics_with_message_count: self
                .topics
                .values()
                .map(|t| TopicWithCount {
                    topic_metadata: t.metadata.clone(),
                    message_count: t.count,
                })
                .collect(),
            compression_format: String::new(),
            compression_mode: String::new(),
            relative_file_paths: vec![self.file_name.clone()],
            files: vec![FileInformation {
                path: self.file_name.clone(),
                starting_time: SinceEpoch {
                    nanoseconds_since_epoch: first,
                },
                duration,
                message_count: count,
            }],
            custom_data: BTreeMap::new(),
        };
        let yaml = info.to_yaml();
        let mut metadata = BTreeMap::new();
        metadata.insert("serialized_metadata".to_owned(), yaml.clone());
        self.mcap.write_metadata(&mcap::records::Metadata {
            name: "rosbag2".into(),
            metadata,
        })?;
        self.mcap.finish().context("cannot finish the MCAP file")?;
        std::fs::write(self.dir.join("metadata.yaml"), yaml)
            .with_context(|| format!("cannot write {}/metadata.yaml", self.dir.display()))?;
        Ok(info)
    }
}
