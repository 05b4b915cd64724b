//! Reads rosbag2 MCAP bags: metadata.yaml when present (else the MCAP files themselves), then every
//! message in file order with topic, type, log/publish time and raw CDR; typed decoding via msgs.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _};
use plantstereo_msgs::RosMessage;

use crate::metadata::BagInfo;

/// One message of a bag.
#[derive(Debug, Clone, PartialEq)]
pub struct BagMessage {
    pub topic: String,
    pub type_name: String,
    pub log_time_ns: u64,
    pub publish_time_ns: u64,
    /// CDR payload with its 4-byte encapsulation header.
    pub data: Vec<u8>,
}

impl BagMessage {
    /// Decodes the payload as `M`, checking that the bag's type is `M`'s.
    pub fn decode<M: RosMessage>(&self) -> anyhow::Result<M> {
        if self.type_name != M::DEF.type_name {
            bail!(
                "message on {} is a {}, not a {}",
                self.topic,
                self.type_name,
                M::DEF.type_name
            );
        }
        plantstereo_msgs::decode(&self.data).with_context(|| format!("message on {}", self.topic))
    }
}

/// An opened bag folder.
#[derive(Debug)]
pub struct BagReader {
    pub dir: PathBuf,
    /// From metadata.yaml; `None` when the file is missing (a recorder that was killed).
    pub info: Option<BagInfo>,
    pub files: Vec<PathBuf>,
}

impl BagReader {
    pub fn open(dir: &Path) -> anyhow::Result<Self> {
        if !dir.is_dir() {
            bail!("{} is not a bag folder", dir.display());
        }
        let meta_path = dir.join("metadata.yaml");
        let info = match std::fs::read_to_string(&meta_path) {
            Ok(text) => Some(BagInfo::parse(&text, &meta_path.display().to_string())?),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => return Err(e).with_context(|| format!("cannot read {}", meta_path.display())),
        };
        let files = match &info {
            Some(info) => {
                if info.storage_identifier != "mcap" {
                    bail!(
                        "{}: storage '{}' is not supported (expected mcap)",
                        meta_path.display(),
                        info.storage_identifier
                    );
                }
                info.relative_file_paths.iter().map(|p| dir.join(p)).collect()
            }
            None => {
                let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
                    .collect();
                files.sort();
                if files.is_empty() {
                    bail!("{} has neither metadata.yaml nor .mcap files", dir.display());
                }
                files
            }
        };
        Ok(BagReader {
            dir: dir.to_owned(),
            info,
            files,
        })
    }

    /// Every message of every file, in file order. A file cut short (no footer) yields every complete
    /// message before the cut; corruption is an error naming the file and the messages read before it.
    pub fn messages(&self) -> anyhow::Result<Vec<BagMessage>> {
        let mut out = Vec::new();
        for path in &self.files {
            read_file(path, &mut out)?;
        }
        Ok(out)
    }
}

fn read_file(path: &Path, out: &mut Vec<BagMessage>) -> anyhow::Result<()> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    if !bytes.starts_with(mcap::MAGIC) {
        bail!(
            "{} is not an MCAP file: it does not start with the MCAP magic bytes",
            path.display()
        );
    }
    let complete = bytes.ends_with(mcap::MAGIC);
    let options = if complete {
        Default::default()
    } else {
        mcap::read::Options::IgnoreEndMagic.into()
    };
    let stream = mcap::MessageStream::new_with_options(&bytes, options)
        .with_context(|| format!("{} is not an MCAP file", path.display()))?;
    let before = out.len();
    for item in stream {
        let msg = match item {
            Ok(msg) => msg,
            Err(e) if !complete => {
                tracing::warn!(
                    file = %path.display(),
                    read = out.len() - before,
                    "file ends mid-record ({e}); keeping the complete messages before the cut"
                );
                break;
            }
            Err(e) => bail!(
                "{}: corrupt after {} messages: {e}",
                path.display(),
                out.len() - before
            ),
        };
        if msg.channel.message_encoding != "cdr" {
            bail!(
                "{}: topic {} uses encoding '{}' (expected cdr)",
                path.display(),
                msg.channel.topic,
                msg.channel.message_encoding
            );
        }
        let type_name = msg
            .channel
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default();
        out.push(BagMessage {
            topic: msg.channel.topic.clone(),
            type_name,
            log_time_ns: msg.log_time,
            publish_time_ns: msg.publish_time,
            data: msg.data.into_owned(),
        });
    }
    Ok(())
}
