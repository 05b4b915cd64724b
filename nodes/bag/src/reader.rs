//! Reads rosbag2 MCAP bags: metadata.yaml when present (else the MCAP files themselves), then every
//! message in file order with its channel (topic, type, schema, QoS), times and raw CDR.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _};
use plantstereo_msgs::RosMessage;

use crate::mcap_file::ChannelInfo;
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

/// What reading one MCAP file found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileScan {
    pub path: PathBuf,
    pub messages: u64,
    /// The file has no footer (a recorder that was killed): it was read up to the last complete record.
    pub truncated: bool,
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
    /// Opens a bag folder, or one `.mcap` file of a bag on its own (as `ros2 bag info file.mcap` does:
    /// its summary, not metadata.yaml, tells what it holds).
    pub fn open(dir: &Path) -> anyhow::Result<Self> {
        if dir.is_file() && dir.extension().is_some_and(|x| x == "mcap") {
            return Ok(BagReader {
                dir: dir.parent().map(Path::to_path_buf).unwrap_or_default(),
                info: None,
                files: vec![dir.to_owned()],
            });
        }
        if !dir.is_dir() {
            bail!("{} is neither a bag folder nor an .mcap file", dir.display());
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
            None => mcap_files(dir)?,
        };
        Ok(BagReader {
            dir: dir.to_owned(),
            info,
            files,
        })
    }

    /// The `.mcap` files present in `dir`, whatever metadata.yaml says.
    pub fn open_files_only(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
        mcap_files(dir)
    }

    /// Calls `f` with every message in file order until it returns `Ok(false)`. A file cut short (no
    /// footer) yields every complete message before the cut; a damaged file is an error naming it.
    pub fn visit(
        &self,
        mut f: impl FnMut(&ChannelInfo, BagMessage) -> anyhow::Result<bool>,
    ) -> anyhow::Result<Vec<FileScan>> {
        let mut scans = Vec::new();
        for path in &self.files {
            let (scan, more) = visit_file(path, &mut f)?;
            scans.push(scan);
            if !more {
                break;
            }
        }
        Ok(scans)
    }

    /// Every message, in file order.
    pub fn messages(&self) -> anyhow::Result<Vec<BagMessage>> {
        let mut out = Vec::new();
        self.visit(|_, m| {
            out.push(m);
            Ok(true)
        })?;
        Ok(out)
    }

    /// Every message of `topic` decoded as `M`, in order — the replay harness for node library code.
    pub fn decoded<M: RosMessage>(&self, topic: &str) -> anyhow::Result<Vec<(u64, M)>> {
        let mut out = Vec::new();
        self.visit(|_, m| {
            if m.topic == topic {
                out.push((m.log_time_ns, m.decode()?));
            }
            Ok(true)
        })?;
        Ok(out)
    }
}

/// The `.mcap` files of a folder, in name order (split files sort as `_0`, `_1`, …, `_10`).
fn mcap_files(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot list {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    let index = |p: &PathBuf| {
        let stem = p.file_stem().unwrap_or_default().to_string_lossy().into_owned();
        let n = stem.rsplit('_').next().and_then(|n| n.parse::<u64>().ok());
        (n, stem)
    };
    files.sort_by_key(index);
    if files.is_empty() {
        bail!("{} has neither metadata.yaml nor .mcap files", dir.display());
    }
    Ok(files)
}

fn visit_file(
    path: &Path,
    f: &mut impl FnMut(&ChannelInfo, BagMessage) -> anyhow::Result<bool>,
) -> anyhow::Result<(FileScan, bool)> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    visit_bytes(&bytes, path, f)
}

/// [`BagReader::visit`] over one MCAP file's bytes, read from `path` (which names it in errors): its
/// scan, and whether `f` wants more. Untrusted bytes give errors, never a panic (fuzzed: fuzz/).
pub fn visit_bytes(
    bytes: &[u8],
    path: &Path,
    f: &mut impl FnMut(&ChannelInfo, BagMessage) -> anyhow::Result<bool>,
) -> anyhow::Result<(FileScan, bool)> {
    if !bytes.starts_with(mcap::MAGIC) {
        bail!(
            "{} is not an MCAP file: it does not start with the MCAP magic bytes",
            path.display()
        );
    }
    let truncated = !bytes.ends_with(mcap::MAGIC);
    let options = if truncated {
        mcap::read::Options::IgnoreEndMagic.into()
    } else {
        Default::default()
    };
    let stream = mcap::MessageStream::new_with_options(bytes, options)
        .with_context(|| format!("{} is not an MCAP file", path.display()))?;
    let mut channels: HashMap<u16, ChannelInfo> = HashMap::new();
    let mut count = 0u64;
    for item in stream {
        let msg = match item {
            Ok(msg) => msg,
            Err(e) if truncated => {
                tracing::warn!(file = %path.display(), read = count, "file ends mid-record ({e}); keeping the messages before the cut");
                break;
            }
            Err(e) => bail!("{}: damaged after {count} messages: {e}", path.display()),
        };
        if msg.channel.message_encoding != "cdr" {
            bail!(
                "{}: topic {} uses message encoding '{}' (expected cdr)",
                path.display(),
                msg.channel.topic,
                msg.channel.message_encoding
            );
        }
        let channel = channels.entry(msg.channel.id).or_insert_with(|| ChannelInfo {
            topic: msg.channel.topic.clone(),
            type_name: msg
                .channel
                .schema
                .as_ref()
                .map(|s| s.name.clone())
                .unwrap_or_default(),
            schema_text: msg
                .channel
                .schema
                .as_ref()
                .map(|s| String::from_utf8_lossy(&s.data).into_owned())
                .unwrap_or_default(),
            offered_qos_profiles: msg
                .channel
                .metadata
                .get("offered_qos_profiles")
                .cloned()
                .unwrap_or_default(),
        });
        plantstereo_msgs::cdr::body(&msg.data).with_context(|| {
            format!(
                "{}: message {count} on {} (log time {})",
                path.display(),
                channel.topic,
                msg.log_time
            )
        })?;
        count += 1;
        let message = BagMessage {
            topic: channel.topic.clone(),
            type_name: channel.type_name.clone(),
            log_time_ns: msg.log_time,
            publish_time_ns: msg.publish_time,
            data: msg.data.into_owned(),
        };
        if !f(channel, message)? {
            return Ok((
                FileScan {
                    path: path.to_owned(),
                    messages: count,
                    truncated,
                },
                false,
            ));
        }
    }
    Ok((
        FileScan {
            path: path.to_owned(),
            messages: count,
            truncated,
        },
        true,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chunk_claiming_a_huge_record_is_an_error_naming_the_file() {
        // Found by fuzzing (fuzz/ mcap): a record inside a zstd chunk claiming ~1.6·10¹⁸ bytes aborted
        // the process on reserving them (mcap 0.26.0; fixed in vendor/mcap).
        let bytes = include_bytes!("../../../fuzz/seeds/mcap/crash_huge_record_in_zstd_chunk.mcap");
        let mut seen = 0;
        let err = visit_bytes(bytes, Path::new("bad/bad_0.mcap"), &mut |_, _| {
            seen += 1;
            Ok(true)
        })
        .unwrap_err();
        assert!(
            format!("{err:#}").starts_with("bad/bad_0.mcap: damaged after 1 messages"),
            "{err:#}"
        );
        assert_eq!(seen, 1, "the message before the damaged chunk");
    }
}
