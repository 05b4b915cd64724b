//! `bag record`: subscribes to topics (listed, or all that discovery shows), writes each message as it
//! arrives, and finalises the bag on shutdown. DDS readers never block: a bounded queue feeds the writer
//! thread, and a full queue drops (and counts) instead of stalling the network side.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context as _;
use futures::StreamExt;
use plantstereo_runtime::RosNode;
use ros2_client::QosProfile;
use tokio::sync::mpsc;

use crate::{BagInfo, BagWriter, ChannelInfo, WriterOptions};

/// How to record.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    pub dir: PathBuf,
    /// Topics to record; empty with `all` records everything discovered.
    pub topics: Vec<String>,
    pub all: bool,
    pub writer: WriterOptions,
    /// Subscription QoS; `None` adapts to the publishers as `ros2 bag record` does.
    pub qos: Option<QosProfile>,
    /// Messages that may wait for the writer before new ones are dropped.
    pub queue: usize,
}

struct Received {
    topic: String,
    log_time_ns: u64,
    payload: Vec<u8>,
}

fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// Records until `stop` completes; returns the bag's metadata and the number of dropped messages.
pub async fn record(
    node: &RosNode,
    options: &RecordOptions,
    stop: impl std::future::Future<Output = ()>,
) -> anyhow::Result<(BagInfo, u64)> {
    let (tx, mut rx) = mpsc::channel::<Received>(options.queue.max(1));
    let dropped = Arc::new(AtomicU64::new(0));
    let mut writer = BagWriter::create(&options.dir, &options.writer)?;
    let (declare_tx, declare_rx) = std::sync::mpsc::channel::<ChannelInfo>();
    let writer_thread = std::thread::spawn(move || -> anyhow::Result<BagInfo> {
        while let Some(msg) = rx.blocking_recv() {
            while let Ok(channel) = declare_rx.try_recv() {
                writer.add_channel(channel)?;
            }
            writer.write_raw(&msg.topic, msg.log_time_ns, msg.log_time_ns, &msg.payload)?;
        }
        writer.finish()
    });
    let mut subscribed: BTreeMap<String, tokio::task::JoinHandle<()>> = BTreeMap::new();
    let discover = async {
        loop {
            for (topic, type_name) in node.discovered_topics() {
                let wanted = if options.all {
                    !topic.starts_with("/ros_discovery_info")
                } else {
                    options.topics.contains(&topic)
                };
                if !wanted || subscribed.contains_key(&topic) || !type_name.contains("/msg/") {
                    continue;
                }
                let writers = node.offered_qos(&topic)?;
                if writers.is_empty() {
                    continue; // a reader only so far: wait until a publisher shows its QoS
                }
                let qos = options
                    .qos
                    .clone()
                    .unwrap_or_else(|| crate::qos::adapted_to_writers(&writers, 100));
                let (_, reader) = node.raw_reader(&topic, &type_name, qos)?;
                let schema_text = plantstereo_msgs::definition(&type_name)
                    .map(|d| d.schema_text())
                    .unwrap_or_else(|| {
                        tracing::warn!(
                            topic,
                            type_name,
                            "type not known to plantstereo_msgs: recorded without schema text"
                        );
                        String::new()
                    });
                let offered = crate::qos::offered_from_writers(&writers);
                declare_tx.send(ChannelInfo {
                    topic: topic.clone(),
                    type_name: type_name.clone(),
                    schema_text,
                    offered_qos_profiles: offered,
                })?;
                tracing::info!(topic, type_name, "recording");
                let tx = tx.clone();
                let dropped = dropped.clone();
                let name = topic.clone();
                subscribed.insert(
                    topic,
                    tokio::spawn(async move {
                        let mut stream = Box::pin(reader.as_async_stream());
                        while let Some(sample) = stream.next().await {
                            let Ok(sample) = sample else { continue };
                            let msg = Received {
                                topic: name.clone(),
                                log_time_ns: now_ns(),
                                payload: sample.sample.payload,
                            };
                            if tx.try_send(msg).is_err() {
                                let n = dropped.fetch_add(1, Ordering::Relaxed) + 1;
                                if n.is_power_of_two() {
                                    tracing::warn!(
                                        topic = name,
                                        dropped = n,
                                        "writer is behind: dropping messages"
                                    );
                                }
                            }
                        }
                    }),
                );
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        #[allow(unreachable_code)]
        Ok::<(), anyhow::Error>(())
    };
    tokio::select! {
        result = discover => result?,
        _ = stop => {}
    }
    for (_, task) in subscribed {
        task.abort();
    }
    drop(tx);
    let info = tokio::task::spawn_blocking(move || writer_thread.join())
        .await
        .context("writer thread")?
        .map_err(|_| anyhow::anyhow!("bag writer thread panicked"))??;
    Ok((info, dropped.load(Ordering::Relaxed)))
}
