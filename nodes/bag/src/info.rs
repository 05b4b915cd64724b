//! The `bag info` report: what `ros2 bag info` prints, from metadata.yaml or, without one, from the
//! messages themselves.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::BagReader;

/// A human-readable summary of a bag.
pub fn describe(bag: &BagReader) -> anyhow::Result<String> {
    let size: u64 = bag
        .files
        .iter()
        .filter_map(|f| std::fs::metadata(f).ok())
        .map(|m| m.len())
        .sum();
    // topic → (type, count)
    let mut topics: BTreeMap<String, (String, u64)> = BTreeMap::new();
    let (start, end, count) = match &bag.info {
        Some(info) => {
            for t in &info.topics_with_message_count {
                topics.insert(
                    t.topic_metadata.name.clone(),
                    (t.topic_metadata.type_name.clone(), t.message_count),
                );
            }
            let start = info.starting_time.nanoseconds_since_epoch;
            (start, start + info.duration.nanoseconds, info.message_count)
        }
        None => {
            let messages = bag.messages()?;
            for m in &messages {
                topics
                    .entry(m.topic.clone())
                    .or_insert_with(|| (m.type_name.clone(), 0))
                    .1 += 1;
            }
            let start = messages.iter().map(|m| m.log_time_ns).min().unwrap_or(0);
            let end = messages.iter().map(|m| m.log_time_ns).max().unwrap_or(0);
            (start, end, messages.len() as u64)
        }
    };
    let mut out = String::new();
    let files: Vec<String> = bag
        .files
        .iter()
        .map(|f| f.file_name().unwrap_or_default().to_string_lossy().into_owned())
        .collect();
    writeln!(out, "Files:             {}", files.join(", "))?;
    writeln!(out, "Bag size:          {:.1} KiB", size as f64 / 1024.0)?;
    writeln!(out, "Storage id:        mcap")?;
    writeln!(
        out,
        "Metadata:          {}",
        if bag.info.is_some() {
            "metadata.yaml"
        } else {
            "missing (read from the MCAP files)"
        }
    )?;
    writeln!(out, "Duration:          {:.3} s", (end - start) as f64 * 1e-9)?;
    writeln!(
        out,
        "Start:             {:.3} (ns since epoch {start})",
        start as f64 * 1e-9
    )?;
    writeln!(out, "Messages:          {count}")?;
    writeln!(out, "Topic information:")?;
    for (name, (ty, n)) in topics {
        writeln!(
            out,
            "  Topic: {name} | Type: {ty} | Count: {n} | Serialization Format: cdr"
        )?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn describes_the_talker_fixture() {
        let dir =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/rosbag2/talker");
        let text = describe(&BagReader::open(&dir).unwrap()).unwrap();
        assert!(text.contains("Messages:          20"), "{text}");
        assert!(
            text.contains("Topic: /topic | Type: std_msgs/msg/String | Count: 10"),
            "{text}"
        );
        assert!(text.contains("Duration:          4.531 s"), "{text}");
        // The .mcap on its own, as `ros2 bag info talker.mcap` opens it.
        let single = describe(&BagReader::open(&dir.join("talker.mcap")).unwrap()).unwrap();
        assert!(single.contains("Messages:          20"), "{single}");
        assert!(single.contains("Files:             talker.mcap"), "{single}");
    }
}
