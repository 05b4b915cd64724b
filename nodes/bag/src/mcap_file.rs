//! One MCAP file of a bag: the `ros2` profile, `ros2msg` schemas, `cdr` channels with their QoS metadata,
//! and per-file statistics that metadata.yaml reports. The bag writer and `bag reindex` both write these.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::Context as _;

use crate::metadata::{FileInformation, Nanoseconds, SinceEpoch};
use crate::Compression;

/// What a channel of a bag is: topic, ROS type, the schema text and the publishers' QoS (YAML text).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    pub topic: String,
    pub type_name: String,
    pub schema_text: String,
    pub offered_qos_profiles: String,
}

pub(crate) struct McapFile {
    path: PathBuf,
    mcap: mcap::Writer<BufWriter<File>>,
    schemas: BTreeMap<String, u16>,
    channels: BTreeMap<String, (u16, u32)>,
    first_ns: Option<u64>,
    last_ns: u64,
    count: u64,
    /// Payload bytes written so far (the size used for splitting).
    pub bytes: u64,
}

impl McapFile {
    pub fn create(path: &Path, compression: Compression, chunk_size: u64) -> anyhow::Result<Self> {
        let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        let compression = match compression {
            Compression::None => None,
            Compression::Zstd => Some(mcap::Compression::Zstd),
        };
        let mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("plantstereo_bag ", env!("CARGO_PKG_VERSION")))
            .compression(compression)
            .chunk_size(Some(chunk_size))
            .create(BufWriter::new(file))
            .with_context(|| format!("cannot start MCAP file {}", path.display()))?;
        Ok(McapFile {
            path: path.to_owned(),
            mcap,
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            first_ns: None,
            last_ns: 0,
            count: 0,
            bytes: 0,
        })
    }

    /// Appends a message, declaring its schema and channel in this file on first use.
    pub fn write(
        &mut self,
        channel: &ChannelInfo,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: &[u8],
    ) -> anyhow::Result<()> {
        let (channel_id, sequence) = match self.channels.get(&channel.topic) {
            Some(&ids) => ids,
            None => {
                let schema_id = match self.schemas.get(&channel.type_name) {
                    Some(&id) => id,
                    None => {
                        let id = self.mcap.add_schema(
                            &channel.type_name,
                            "ros2msg",
                            channel.schema_text.as_bytes(),
                        )?;
                        self.schemas.insert(channel.type_name.clone(), id);
                        id
                    }
                };
                // The keys Jazzy's rosbag2_storage_mcap writes (`create_topic`); Humble reads only the
                // first, Jazzy takes `topic_type_hash` as the type description hash (RIHS01 of the types we
                // define, empty for others: unknown).
                let metadata = BTreeMap::from([
                    (
                        "offered_qos_profiles".to_owned(),
                        channel.offered_qos_profiles.clone(),
                    ),
                    (
                        "topic_type_hash".to_owned(),
                        crate::type_description_hash(&channel.type_name),
                    ),
                ]);
                let id = self
                    .mcap
                    .add_channel(schema_id, &channel.topic, "cdr", &metadata)?;
                (id, 0)
            }
        };
        self.mcap.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id,
                sequence,
                log_time: log_time_ns,
                publish_time: publish_time_ns,
            },
            data,
        )?;
        self.channels
            .insert(channel.topic.clone(), (channel_id, sequence.wrapping_add(1)));
        self.first_ns = Some(self.first_ns.map_or(log_time_ns, |f| f.min(log_time_ns)));
        self.last_ns = self.last_ns.max(log_time_ns);
        self.count += 1;
        self.bytes += data.len() as u64;
        Ok(())
    }

    /// Adds the Metadata record rosbag2 reads from a bare `.mcap` (`ros2 bag info file.mcap`): named
    /// `rosbag2`, with `serialized_metadata` — the bag metadata map without metadata.yaml's wrapper, as
    /// Jazzy's `MCAPStorage::update_metadata` writes it and `read_metadata` decodes the last one — and
    /// `ROS_DISTRO`, the key Iron's reader requires and Jazzy's still reads. Humble ignores the record.
    pub fn write_rosbag2_record(&mut self, info: &crate::metadata::BagInfo) -> anyhow::Result<()> {
        self.mcap.write_metadata(&mcap::records::Metadata {
            name: "rosbag2".to_owned(),
            metadata: BTreeMap::from([
                ("serialized_metadata".to_owned(), info.serialized_metadata()),
                ("ROS_DISTRO".to_owned(), info.ros_distro.clone()),
            ]),
        })?;
        Ok(())
    }

    /// The statistics of this file for metadata.yaml.
    pub fn information(&self) -> FileInformation {
        let first = self.first_ns.unwrap_or(0);
        FileInformation {
            path: self
                .path
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned(),
            starting_time: SinceEpoch {
                nanoseconds_since_epoch: first,
            },
            duration: Nanoseconds {
                nanoseconds: self.last_ns.saturating_sub(first),
            },
            message_count: self.count,
        }
    }

    /// Writes the summary, indexes and footer.
    pub fn finish(mut self) -> anyhow::Result<FileInformation> {
        self.mcap
            .finish()
            .with_context(|| format!("cannot finish {}", self.path.display()))?;
        Ok(self.information())
    }
}
