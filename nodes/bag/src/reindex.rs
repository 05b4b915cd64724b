//! `bag reindex`: rebuilds metadata.yaml from the MCAP files of a bag whose recorder died, and rewrites
//! files cut short so that every reader (rosbags, Foxglove) can open them again.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Context as _;

use crate::mcap_file::{ChannelInfo, McapFile};
use crate::metadata::{BagInfo, FileInformation, Nanoseconds, SinceEpoch};
use crate::writer::bag_info;
use crate::{BagReader, Compression};

/// What reindexing did.
#[derive(Debug, Clone, PartialEq)]
pub struct ReindexReport {
    pub info: BagInfo,
    /// Files that had no footer and were rewritten.
    pub repaired: Vec<String>,
}

/// Rebuilds `dir/metadata.yaml` (ignoring any existing one) and repairs truncated MCAP files.
pub fn reindex(dir: &Path) -> anyhow::Result<ReindexReport> {
    let mcap_files = BagReader::open_files_only(dir)?;
    let mut files = Vec::new();
    let mut repaired = Vec::new();
    let mut topics: BTreeMap<String, (ChannelInfo, u64)> = BTreeMap::new();
    for path in &mcap_files {
        let single = BagReader {
            dir: dir.to_owned(),
            info: None,
            files: vec![path.clone()],
        };
        let name = path
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        let mut count = |channel: &ChannelInfo| {
            topics
                .entry(channel.topic.clone())
                .or_insert_with(|| (channel.clone(), 0))
                .1 += 1;
        };
        let information = if has_footer(path)? {
            let (mut first, mut last, mut n) = (u64::MAX, 0u64, 0u64);
            single.visit(|channel, m| {
                count(channel);
                (first, last, n) = (first.min(m.log_time_ns), last.max(m.log_time_ns), n + 1);
                Ok(true)
            })?;
            let first = if n == 0 { 0 } else { first };
            FileInformation {
                path: name,
                starting_time: SinceEpoch {
                    nanoseconds_since_epoch: first,
                },
                duration: Nanoseconds {
                    nanoseconds: last.saturating_sub(first),
                },
                message_count: n,
            }
        } else {
            // Copy every complete message into a new file with summary and footer, then swap it in.
            let tmp = path.with_extension("mcap.reindex");
            let mut out = McapFile::create(&tmp, Compression::Zstd, 768 * 1024)?;
            single.visit(|channel, m| {
                count(channel);
                out.write(channel, m.log_time_ns, m.publish_time_ns, &m.data)?;
                Ok(true)
            })?;
            // The repaired file gets the `rosbag2` record a closing recorder writes (metadata so far).
            let mut so_far = files.clone();
            so_far.push(FileInformation {
                path: name.clone(),
                ..out.information()
            });
            out.write_rosbag2_record(&bag_info(so_far, &topics))?;
            let information = out.finish()?;
            std::fs::rename(&tmp, path).with_context(|| format!("cannot replace {}", path.display()))?;
            repaired.push(name.clone());
            FileInformation {
                path: name,
                ..information
            }
        };
        files.push(information);
    }
    let info = bag_info(files, &topics);
    std::fs::write(dir.join("metadata.yaml"), info.to_yaml())
        .with_context(|| format!("cannot write {}/metadata.yaml", dir.display()))?;
    Ok(ReindexReport { info, repaired })
}

/// Whether an MCAP file ends with its closing magic bytes (a recorder that was killed leaves none).
fn has_footer(path: &Path) -> anyhow::Result<bool> {
    use std::io::{Read, Seek, SeekFrom};
    let mut file = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let len = file.metadata()?.len();
    if len < mcap::MAGIC.len() as u64 {
        return Ok(false);
    }
    let mut tail = vec![0u8; mcap::MAGIC.len()];
    file.seek(SeekFrom::End(-(mcap::MAGIC.len() as i64)))?;
    file.read_exact(&mut tail)?;
    Ok(tail == mcap::MAGIC)
}
