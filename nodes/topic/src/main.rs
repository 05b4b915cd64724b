//! `topic`: publish, echo and list ROS 2 topics over DDS, with `--ros-args` like every plantstereo node.

use std::time::Duration;

use anyhow::Context as _;
use clap::{Parser, Subcommand, ValueEnum};
use futures::StreamExt;
use plantstereo_msgs::RosMessage;
use plantstereo_runtime::{qos, RosNode};
use plantstereo_topic::{message_from_text, message_to_json, with_message_type};
use ros2_client::QosProfile;

#[derive(Parser)]
#[command(
    name = "topic",
    about = "Publish, echo and list ROS 2 topics without a ROS install"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Publish a message (YAML, missing fields default) at a rate.
    Pub {
        topic: String,
        /// Message type, e.g. sensor_msgs/msg/CameraInfo.
        msg_type: String,
        /// Message value as YAML or JSON, e.g. '{header: {frame_id: left}}', or @FILE to read it from a file.
        #[arg(default_value = "")]
        value: String,
        #[arg(long, default_value_t = 1.0)]
        rate: f64,
        /// Stop after this many messages (default: until interrupted).
        #[arg(long)]
        times: Option<u64>,
        #[arg(long, value_enum, default_value_t = QosChoice::Reliable)]
        qos: QosChoice,
        /// Stamp header.stamp with the current time on each message.
        #[arg(long)]
        stamp_now: bool,
    },
    /// Print each received message as one JSON line.
    Echo {
        topic: String,
        msg_type: String,
        /// Exit after this many messages.
        #[arg(long)]
        count: Option<u64>,
        /// Exit with an error when nothing arrives for this many seconds.
        #[arg(long)]
        timeout: Option<f64>,
        #[arg(long, value_enum, default_value_t = QosChoice::Sensor)]
        qos: QosChoice,
    },
    /// List the topics seen on the DDS graph with their types.
    List {
        /// Seconds to listen for discovery before printing.
        #[arg(long, default_value_t = 2.0)]
        wait: f64,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum QosChoice {
    /// Best effort, keep last 5 (matches every publisher).
    Sensor,
    /// Reliable, keep last 10.
    Reliable,
    /// Reliable, transient local (latched).
    Latched,
}

impl QosChoice {
    fn profile(self) -> QosProfile {
        match self {
            QosChoice::Sensor => qos::sensor_data(),
            QosChoice::Reliable => qos::reliable(10),
            QosChoice::Latched => qos::latched(),
        }
    }
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    let (cli, ros) = plantstereo_runtime::init::<Cli>("topic");
    let mut node = RosNode::new(&format!("topic_{}", std::process::id()), &ros)?;
    tokio::select! {
        result = run(&mut node, cli.command) => result,
        _ = plantstereo_runtime::shutdown::signal() => Ok(()),
    }
}

async fn run(node: &mut RosNode, command: Command) -> anyhow::Result<()> {
    match command {
        Command::Pub {
            topic,
            msg_type,
            value,
            rate,
            times,
            qos,
            stamp_now,
        } => {
            with_message_type!(&msg_type, M => publish::<M>(node, &topic, &value, rate, times, qos.profile(), stamp_now).await)
        }
        Command::Echo {
            topic,
            msg_type,
            count,
            timeout,
            qos,
        } => {
            with_message_type!(&msg_type, M => echo::<M>(node, &topic, count, timeout, qos.profile()).await)
        }
        Command::List { wait } => {
            tokio::time::sleep(Duration::from_secs_f64(wait)).await;
            let mut topics = node.discovered_topics();
            topics.sort();
            topics.dedup();
            for (name, ty) in topics {
                println!("{name} [{ty}]");
            }
            Ok(())
        }
    }
}

async fn publish<M: RosMessage>(
    node: &mut RosNode,
    topic: &str,
    value: &str,
    rate: f64,
    times: Option<u64>,
    qos: QosProfile,
    stamp_now: bool,
) -> anyhow::Result<()> {
    let text = match value.strip_prefix('@') {
        Some(path) => {
            std::fs::read_to_string(path).with_context(|| format!("cannot read message file {path}"))?
        }
        None => value.to_owned(),
    };
    let mut msg: M = message_from_text(&text)?;
    let publisher = node.publisher::<M>(topic, qos)?;
    let mut ticker = tokio::time::interval(Duration::from_secs_f64(1.0 / rate.max(1e-3)));
    let mut sent = 0u64;
    while times.is_none_or(|n| sent < n) {
        ticker.tick().await;
        if stamp_now {
            msg = restamp(msg)?;
        }
        publisher
            .async_publish(msg.clone())
            .await
            .map_err(|e| anyhow::anyhow!("publish on {topic}: {e:?}"))?;
        sent += 1;
    }
    tracing::info!(topic, sent, "done publishing");
    // Let reliable readers fetch the last samples before the writer goes away.
    tokio::time::sleep(Duration::from_millis(300)).await;
    Ok(())
}

/// Sets `header.stamp` to now through the JSON form, for any type with a header.
fn restamp<M: RosMessage>(msg: M) -> anyhow::Result<M> {
    let mut value = serde_json::to_value(&msg)?;
    if let Some(stamp) = value.pointer_mut("/header/stamp") {
        *stamp = serde_json::to_value(plantstereo_msgs::builtin_interfaces::Time::now())?;
    }
    Ok(serde_json::from_value(value)?)
}

async fn echo<M: RosMessage>(
    node: &mut RosNode,
    topic: &str,
    count: Option<u64>,
    timeout: Option<f64>,
    qos: QosProfile,
) -> anyhow::Result<()> {
    let subscription = node.subscribe::<M>(topic, qos)?;
    let mut stream = Box::pin(subscription.async_stream());
    let mut received = 0u64;
    while count.is_none_or(|n| received < n) {
        let next = match timeout {
            Some(secs) => tokio::time::timeout(Duration::from_secs_f64(secs), stream.next())
                .await
                .with_context(|| format!("no message on {topic} within {secs} s"))?,
            None => stream.next().await,
        };
        match next {
            Some(Ok((msg, _info))) => {
                println!("{}", message_to_json(&msg)?);
                received += 1;
            }
            Some(Err(e)) => tracing::warn!(
                topic,
                "dropped a message that does not decode as {}: {e:?}",
                M::DEF.type_name
            ),
            None => break,
        }
    }
    Ok(())
}
