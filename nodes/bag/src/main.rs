//! `bag`: rosbag2 MCAP tools modelled on `ros2 bag`: info, play, record, reindex.

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};
use plantstereo_bag::{play, record, BagReader, Compression, WriterOptions};
use plantstereo_runtime::{qos, RosNode};

#[derive(Parser)]
#[command(name = "bag", about = "rosbag2 MCAP bags: info, play, record, reindex")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Duration, start, message counts and types per topic, size.
    Info { dir: PathBuf },
    /// Publish a bag's messages over DDS with their original timing.
    Play {
        dir: PathBuf,
        #[arg(long, default_value_t = 1.0)]
        rate: f64,
        #[arg(long = "loop")]
        looped: bool,
        /// Only these topics.
        #[arg(long, num_args = 1..)]
        topics: Vec<String>,
        /// Rename a topic: FROM:=TO (repeatable).
        #[arg(long, num_args = 1..)]
        remap: Vec<String>,
        /// Seconds to skip from the start.
        #[arg(long, default_value_t = 0.0)]
        start_offset: f64,
        /// Publish /clock with the bag's time.
        #[arg(long)]
        clock: bool,
        /// /clock rate in Hz.
        #[arg(long, default_value_t = 40.0)]
        clock_rate: f64,
        /// Publish with this QoS instead of the recorded one.
        #[arg(long, value_enum)]
        qos: Option<QosChoice>,
        /// Seconds between advertising the topics and the first message.
        #[arg(long, default_value_t = 0.5)]
        delay: f64,
        /// Pace playback by a consumer: after each message of the bag topic given by --pace-after,
        /// wait for one message on this topic (e.g. /plantstereo/stereo/disparity).
        #[arg(long, requires = "pace_after")]
        pace_by: Option<String>,
        /// The bag topic after whose messages playback waits for --pace-by.
        #[arg(long, requires = "pace_by")]
        pace_after: Option<String>,
        /// Seconds to wait for --pace-by before playing on.
        #[arg(long, default_value_t = 30.0)]
        pace_timeout: f64,
    },
    /// Record topics into a new bag until SIGINT/SIGTERM.
    Record {
        #[arg(short = 'o', long)]
        output: PathBuf,
        topics: Vec<String>,
        /// Record every topic discovery shows.
        #[arg(short, long)]
        all: bool,
        #[arg(long, value_enum, default_value_t = CompressionChoice::None)]
        compression: CompressionChoice,
        /// Split into files of about this many bytes.
        #[arg(short = 'b', long)]
        max_bag_size: Option<u64>,
        /// Subscription QoS (default: adapt to the publishers, as `ros2 bag record` does).
        #[arg(long, value_enum)]
        qos: Option<QosChoice>,
        /// Messages that may wait for the disk before new ones are dropped.
        #[arg(long, default_value_t = 64)]
        queue: usize,
        /// rosbag2 metadata version: 5 (Humble's; every distro reads it) or 9 (Jazzy's: QoS as lists
        /// of names, custom_data, ros_distro; Humble cannot read it).
        #[arg(long, default_value_t = plantstereo_bag::metadata::WRITTEN_VERSION)]
        metadata_version: u32,
    },
    /// Rebuild metadata.yaml from the MCAP files (and repair files a killed recorder cut short).
    Reindex { dir: PathBuf },
}

#[derive(Clone, Copy, ValueEnum)]
enum QosChoice {
    Sensor,
    Reliable,
    Latched,
}

#[derive(Clone, Copy, ValueEnum)]
enum CompressionChoice {
    None,
    Zstd,
}

impl QosChoice {
    fn profile(self) -> ros2_client::QosProfile {
        match self {
            QosChoice::Sensor => {
                qos::sensor_data().history(ros2_client::qos::History::KeepLast { depth: 100 })
            }
            QosChoice::Reliable => qos::reliable(100),
            QosChoice::Latched => qos::latched(),
        }
    }
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    let (cli, ros) = plantstereo_runtime::init::<Cli>("bag");
    match cli.command {
        Command::Info { dir } => {
            print!("{}", plantstereo_bag::info::describe(&BagReader::open(&dir)?)?);
        }
        Command::Reindex { dir } => {
            let report = plantstereo_bag::reindex::reindex(&dir)?;
            println!(
                "reindexed {}: {} messages in {} files{}",
                dir.display(),
                report.info.message_count,
                report.info.relative_file_paths.len(),
                if report.repaired.is_empty() {
                    String::new()
                } else {
                    format!(", repaired {}", report.repaired.join(", "))
                }
            );
        }
        Command::Play {
            dir,
            rate,
            looped,
            topics,
            remap,
            start_offset,
            clock,
            clock_rate,
            qos,
            delay,
            pace_by,
            pace_after,
            pace_timeout,
        } => {
            let remaps = remap
                .iter()
                .map(|r| {
                    r.split_once(":=")
                        .map(|(a, b)| (a.to_owned(), b.to_owned()))
                        .ok_or_else(|| anyhow::anyhow!("--remap '{r}' is malformed: expected FROM:=TO"))
                })
                .collect::<anyhow::Result<Vec<_>>>()?;
            let node = RosNode::new(&format!("bag_player_{}", std::process::id()), &ros)?;
            let options = play::PlayOptions {
                dir,
                rate,
                looped,
                topics,
                remaps,
                start_offset,
                clock_hz: clock.then_some(clock_rate),
                qos_override: qos.map(QosChoice::profile),
                delay: std::time::Duration::from_secs_f64(delay.max(0.0)),
                pace: pace_by.zip(pace_after).map(|(by, after)| play::Pace {
                    after,
                    by,
                    timeout: std::time::Duration::from_secs_f64(pace_timeout.max(0.1)),
                }),
            };
            tokio::select! {
                result = play::play(&node, &options) => {
                    let n = result?;
                    tracing::info!(published = n, "playback finished");
                }
                _ = plantstereo_runtime::shutdown::signal() => {}
            }
        }
        Command::Record {
            output,
            topics,
            all,
            compression,
            max_bag_size,
            qos,
            queue,
            metadata_version,
        } => {
            anyhow::ensure!(
                all || !topics.is_empty(),
                "name the topics to record, or pass --all"
            );
            let node = RosNode::new(&format!("bag_recorder_{}", std::process::id()), &ros)?;
            let topics = topics
                .iter()
                .map(|t| node.resolve(t))
                .collect::<anyhow::Result<Vec<_>>>()?;
            let options = record::RecordOptions {
                dir: output.clone(),
                topics,
                all,
                writer: WriterOptions {
                    compression: match compression {
                        CompressionChoice::None => Compression::None,
                        CompressionChoice::Zstd => Compression::Zstd,
                    },
                    max_file_size: max_bag_size,
                    metadata_version,
                    ..Default::default()
                },
                qos: qos.map(QosChoice::profile),
                queue,
            };
            let (info, dropped) =
                record::record(&node, &options, plantstereo_runtime::shutdown::signal()).await?;
            println!(
                "recorded {} messages into {} ({} dropped)",
                info.message_count,
                output.display(),
                dropped
            );
        }
    }
    Ok(())
}
