//! Writes rosbag2 bags: MCAP files (split by size when asked) with schemas from the message definitions
//! and channel QoS metadata, each file closed with rosbag2's `rosbag2` metadata record, and metadata.yaml
//! (version 5, or 9 when asked) when finished.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _};
use plantstereo_msgs::{MsgDef, RosMessage};

use crate::mcap_file::{ChannelInfo, McapFile};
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
    /// Start a new MCAP file once this many payload bytes are in the current one (`ros2 bag record -b`).
    pub max_file_size: Option<u64>,
    /// metadata.yaml and `serialized_metadata` version: 5 (default, every distro) or 9 (Jazzy+).
    pub metadata_version: u32,
    /// `ROS_DISTRO` recorded in the `rosbag2` record (and `ros_distro` in v9); the environment's by default.
    pub ros_distro: String,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            compression: Compression::None,
            chunk_size: 768 * 1024,
            max_file_size: None,
            metadata_version: crate::metadata::WRITTEN_VERSION,
            ros_distro: std::env::var("ROS_DISTRO").unwrap_or_default(),
        }
    }
}

/// A bag being written. Call [`BagWriter::finish`] to close the MCAP file and write metadata.yaml.
pub struct BagWriter {
    dir: PathBuf,
    stem: String,
    options: WriterOptions,
    current: McapFile,
    done_files: Vec<FileInformation>,
    topics: BTreeMap<String, (ChannelInfo, u64)>,
}

impl BagWriter {
    /// Creates bag folder `dir` (must not exist, like `ros2 bag record -o`).
    pub fn create(dir: &Path, options: &WriterOptions) -> anyhow::Result<Self> {
        if !crate::metadata::WRITABLE_VERSIONS.contains(&options.metadata_version) {
            bail!(
                "metadata version {} cannot be written (expected one of {:?})",
                options.metadata_version,
                crate::metadata::WRITABLE_VERSIONS
            );
        }
        if dir.exists() {
            bail!("bag folder {} already exists", dir.display());
        }
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create bag folder {}", dir.display()))?;
        let stem = dir
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("bag")
            .to_owned();
        let current = McapFile::create(
            &dir.join(format!("{stem}_0.mcap")),
            options.compression,
            options.chunk_size,
        )?;
        Ok(BagWriter {
            dir: dir.to_owned(),
            stem,
            options: options.clone(),
            current,
            done_files: Vec::new(),
            topics: BTreeMap::new(),
        })
    }

    /// Declares `topic` of type `def` with the publishers' QoS (rosbag2's YAML text).
    pub fn add_topic(
        &mut self,
        topic: &str,
        def: &'static MsgDef,
        offered_qos_profiles: &str,
    ) -> anyhow::Result<()> {
        self.add_channel(ChannelInfo {
            topic: topic.to_owned(),
            type_name: def.type_name.to_owned(),
            schema_text: def.schema_text(),
            offered_qos_profiles: offered_qos_profiles.to_owned(),
        })
    }

    /// Declares a channel of any type (schema text may be empty for types this crate does not know).
    pub fn add_channel(&mut self, mut channel: ChannelInfo) -> anyhow::Result<()> {
        if let Some((existing, _)) = self.topics.get(&channel.topic) {
            if existing.type_name != channel.type_name {
                bail!(
                    "topic {} is already in the bag as {}, not {}",
                    channel.topic,
                    existing.type_name,
                    channel.type_name
                );
            }
            return Ok(());
        }
        channel.offered_qos_profiles =
            crate::qos::channel_text(&channel.offered_qos_profiles, self.options.metadata_version);
        self.topics.insert(channel.topic.clone(), (channel, 0));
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
        let (channel, count) = self
            .topics
            .get_mut(topic)
            .with_context(|| format!("topic {topic} was not added to the bag"))?;
        self.current.write(channel, log_time_ns, publish_time_ns, cdr)?;
        *count += 1;
        if self
            .options
            .max_file_size
            .is_some_and(|max| self.current.bytes >= max)
        {
            self.split()?;
        }
        Ok(())
    }

    /// Serializes and appends a message, declaring its topic (reliable QoS, depth 10) on first use.
    pub fn write<M: RosMessage>(&mut self, topic: &str, log_time_ns: u64, msg: &M) -> anyhow::Result<()> {
        if !self.topics.contains_key(topic) {
            self.add_topic(
                topic,
                M::DEF,
                &crate::qos::offered_from_profile(&plantstereo_runtime::qos::reliable(10)),
            )?;
        }
        let cdr = plantstereo_msgs::encode(msg)?;
        self.write_raw(topic, log_time_ns, log_time_ns, &cdr)
    }

    fn split(&mut self) -> anyhow::Result<()> {
        let path = self
            .dir
            .join(format!("{}_{}.mcap", self.stem, self.done_files.len() + 1));
        let next = McapFile::create(&path, self.options.compression, self.options.chunk_size)?;
        let mut done = std::mem::replace(&mut self.current, next);
        let mut files = self.done_files.clone();
        files.push(done.information());
        done.write_rosbag2_record(&self.bag_info(files))?;
        self.done_files.push(done.finish()?);
        Ok(())
    }

    /// Closes the MCAP file (summary, indexes) and writes metadata.yaml; returns what it wrote.
    pub fn finish(mut self) -> anyhow::Result<BagInfo> {
        let mut files = self.done_files.clone();
        files.push(self.current.information());
        let info = self.bag_info(files);
        self.current.write_rosbag2_record(&info)?;
        self.current.finish()?;
        std::fs::write(self.dir.join("metadata.yaml"), info.to_yaml())
            .with_context(|| format!("cannot write {}/metadata.yaml", self.dir.display()))?;
        Ok(info)
    }

    fn bag_info(&self, files: Vec<FileInformation>) -> BagInfo {
        BagInfo {
            version: self.options.metadata_version,
            ros_distro: self.options.ros_distro.clone(),
            ..bag_info(files, &self.topics)
        }
    }
}

fn topic_metadata(channel: &ChannelInfo) -> TopicMetadata {
    TopicMetadata {
        name: channel.topic.clone(),
        type_name: channel.type_name.clone(),
        serialization_format: "cdr".into(),
        offered_qos_profiles: channel.offered_qos_profiles.clone(),
        type_description_hash: crate::type_description_hash(&channel.type_name),
    }
}

/// The metadata of a bag made of `files` (non-empty ones count for the time span) with these topics
/// (name → channel and message count).
pub(crate) fn bag_info(
    files: Vec<FileInformation>,
    topics: &BTreeMap<String, (ChannelInfo, u64)>,
) -> BagInfo {
    let topics = topics
        .values()
        .map(|(c, n)| TopicWithCount {
            topic_metadata: topic_metadata(c),
            message_count: *n,
        })
        .collect();
    let spans: Vec<(u64, u64)> = files
        .iter()
        .filter(|f| f.message_count > 0)
        .map(|f| {
            (
                f.starting_time.nanoseconds_since_epoch,
                f.starting_time.nanoseconds_since_epoch + f.duration.nanoseconds,
            )
        })
        .collect();
    let first = spans.iter().map(|s| s.0).min().unwrap_or(0);
    let last = spans.iter().map(|s| s.1).max().unwrap_or(0);
    BagInfo {
        version: crate::metadata::WRITTEN_VERSION,
        storage_identifier: "mcap".into(),
        duration: Nanoseconds {
            nanoseconds: last - first,
        },
        starting_time: SinceEpoch {
            nanoseconds_since_epoch: first,
        },
        message_count: files.iter().map(|f| f.message_count).sum(),
        topics_with_message_count: topics,
        compression_format: String::new(),
        compression_mode: String::new(),
        relative_file_paths: files.iter().map(|f| f.path.clone()).collect(),
        files,
        custom_data: BTreeMap::new(),
        ros_distro: String::new(),
    }
}
