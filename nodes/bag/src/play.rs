//! `bag play`: publishes a bag's messages over DDS with their original timing (scaled by a rate), the QoS
//! they were recorded with (or an override), optional topic filter and remapping, looping and `/clock`.

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context as _;
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::rosgraph_msgs::Clock;
use plantstereo_runtime::raw::{RawCdr, RawWriter};
use plantstereo_runtime::RosNode;
use ros2_client::QosProfile;
use tokio::sync::mpsc;
use tokio::time::Instant;

use crate::{BagMessage, BagReader, ChannelInfo};

/// How to play a bag.
#[derive(Debug, Clone)]
pub struct PlayOptions {
    pub dir: PathBuf,
    /// Playback speed: 2.0 plays twice as fast.
    pub rate: f64,
    pub looped: bool,
    /// Only these topics (all when empty).
    pub topics: Vec<String>,
    /// `from:=to` topic renames applied before publishing.
    pub remaps: Vec<(String, String)>,
    /// Skip this many seconds from the start of the bag.
    pub start_offset: f64,
    /// Publish `/clock` with the bag's time at this rate (Hz), when set.
    pub clock_hz: Option<f64>,
    /// Publish every topic with this QoS instead of the recorded one.
    pub qos_override: Option<QosProfile>,
    /// Wait this long after advertising the topics before the first message (lets subscribers match).
    pub delay: Duration,
    /// Consumer pacing: after each message of a bag topic, wait for the chain's output.
    pub pace: Option<Pace>,
}

/// Playback paced by a consumer: after each message on `after` (a topic of the bag, before remapping),
/// wait until `by` delivers a message (or `timeout` passes); the rest of the bag's timing shifts by
/// the wait, so every frame is processed however fast the consumer is.
#[derive(Debug, Clone)]
pub struct Pace {
    pub after: String,
    pub by: String,
    pub timeout: Duration,
}

/// When, after playback start, a message logged at `log_ns` is due (bag starting at `first_ns`).
pub fn due_after(first_ns: u64, log_ns: u64, rate: f64) -> Duration {
    Duration::from_secs_f64(log_ns.saturating_sub(first_ns) as f64 * 1e-9 / rate)
}

struct Item {
    channel: ChannelInfo,
    message: BagMessage,
}

/// Plays the bag; returns the number of messages published.
pub async fn play(node: &RosNode, options: &PlayOptions) -> anyhow::Result<u64> {
    anyhow::ensure!(options.rate > 0.0, "--rate must be > 0, got {}", options.rate);
    let bag = BagReader::open(&options.dir)?;
    let mut writers: HashMap<String, RawWriter> = HashMap::new();
    let clock = match options.clock_hz {
        Some(_) => Some(
            node.raw_writer(
                "/clock",
                "rosgraph_msgs/msg/Clock",
                plantstereo_runtime::qos::reliable(1),
            )?
            .1,
        ),
        None => None,
    };
    let qos_for = |offered: &str| {
        options
            .qos_override
            .clone()
            .unwrap_or_else(|| crate::qos::profile_from_offered(offered))
    };
    // With metadata.yaml every topic is known up front: advertise all and let subscribers match first.
    if let Some(info) = &bag.info {
        for t in &info.topics_with_message_count {
            let m = &t.topic_metadata;
            if options.topics.is_empty() || options.topics.contains(&m.name) {
                let topic = rename(&m.name, &options.remaps);
                let (_, writer) = node.raw_writer(&topic, &m.type_name, qos_for(&m.offered_qos_profiles))?;
                writers.insert(topic, writer);
            }
        }
    }
    let mut pacer = match &options.pace {
        Some(p) => Some(plantstereo_runtime::Pacer::connect(node, &p.by, p.timeout).await?),
        None => None,
    };
    tokio::time::sleep(options.delay).await;
    let mut published = 0u64;
    loop {
        let (tx, mut rx) = mpsc::channel::<Item>(32);
        // Read in a blocking thread so large bags stream instead of sitting in memory.
        let reader = BagReader {
            dir: bag.dir.clone(),
            info: None,
            files: bag.files.clone(),
        };
        let topics = options.topics.clone();
        let read = tokio::task::spawn_blocking(move || {
            reader.visit(|channel, message| {
                if !topics.is_empty() && !topics.contains(&channel.topic) {
                    return Ok(true);
                }
                Ok(tx
                    .blocking_send(Item {
                        channel: channel.clone(),
                        message,
                    })
                    .is_ok())
            })
        });
        let mut first_ns: Option<u64> = None;
        let mut start = Instant::now();
        let mut next_clock = Instant::now();
        while let Some(Item { channel, message }) = rx.recv().await {
            let first = *first_ns.get_or_insert(message.log_time_ns);
            let offset_ns = (options.start_offset * 1e9) as u64;
            if message.log_time_ns < first + offset_ns {
                start = Instant::now();
                continue;
            }
            let due = start + due_after(first + offset_ns, message.log_time_ns, options.rate);
            if let (Some(clock), Some(hz)) = (&clock, options.clock_hz) {
                // Tick /clock while waiting for the message.
                while next_clock < due {
                    tokio::time::sleep_until(next_clock).await;
                    let elapsed = next_clock.saturating_duration_since(start).as_secs_f64() * options.rate;
                    let now_ns = first + offset_ns + (elapsed * 1e9) as u64;
                    let payload = plantstereo_msgs::encode(&Clock {
                        clock: Time::from_nanos(now_ns as i64),
                    })?;
                    let _ = clock.async_write(RawCdr { payload }, None).await;
                    next_clock += Duration::from_secs_f64(1.0 / hz);
                }
            }
            tokio::time::sleep_until(due).await;
            let topic = rename(&channel.topic, &options.remaps);
            if !writers.contains_key(&topic) {
                let (_, writer) =
                    node.raw_writer(&topic, &channel.type_name, qos_for(&channel.offered_qos_profiles))?;
                writers.insert(topic.clone(), writer);
            }
            let mut paced = pacer
                .as_mut()
                .filter(|_| options.pace.as_ref().is_some_and(|p| p.after == channel.topic));
            if let Some(pacer) = &mut paced {
                pacer.arm();
            }
            writers[&topic]
                .async_write(
                    RawCdr {
                        payload: message.data,
                    },
                    None,
                )
                .await
                .map_err(|e| anyhow::anyhow!("publish on {topic}: {e:?}"))?;
            published += 1;
            if let Some(pacer) = paced {
                let waited = Instant::now();
                pacer.wait().await;
                start += waited.elapsed();
                next_clock += waited.elapsed();
            }
        }
        read.await.context("bag reader thread")??;
        if !options.looped {
            break;
        }
    }
    // Reliable subscribers may still be repairing the last samples (megabyte images take many
    // fragments): stay until they acknowledge, or give up after a few seconds.
    for (topic, writer) in &writers {
        match tokio::time::timeout(Duration::from_secs(5), writer.async_wait_for_acknowledgments()).await {
            Ok(Ok(true)) | Ok(Err(_)) => {}
            Ok(Ok(false)) | Err(_) => tracing::warn!(
                topic,
                "a subscriber did not acknowledge the last messages within 5 s"
            ),
        }
    }
    Ok(published)
}

fn rename(topic: &str, remaps: &[(String, String)]) -> String {
    remaps
        .iter()
        .find(|(from, _)| from == topic)
        .map(|(_, to)| to.clone())
        .unwrap_or_else(|| topic.to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timing_scales_with_rate() {
        assert_eq!(due_after(1_000, 1_000, 1.0), Duration::ZERO);
        assert_eq!(due_after(0, 66_666_667, 1.0), Duration::from_nanos(66_666_667));
        assert_eq!(due_after(0, 1_000_000_000, 2.0), Duration::from_millis(500));
        assert_eq!(
            due_after(5, 1, 1.0),
            Duration::ZERO,
            "earlier than the first is due at once"
        );
    }

    #[test]
    fn remaps_rename_whole_topics() {
        let remaps = vec![("/a".to_string(), "/b".to_string())];
        assert_eq!(rename("/a", &remaps), "/b");
        assert_eq!(rename("/a/x", &remaps), "/a/x");
    }
}
