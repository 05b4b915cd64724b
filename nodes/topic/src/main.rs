//! `topic`: publish, echo and list ROS 2 topics over DDS, with `--ros-args` like every plantstereo node.

use std::sync::Arc;
use std::time::Duration;

use anyhow::Context as _;
use clap::{Args, Parser, Subcommand, ValueEnum};
use futures::StreamExt;
use plantstereo_msgs::{RosMessage, Shared};
use plantstereo_runtime::{qos, RosNode};
use plantstereo_topic::flood::{self, process_cpu_seconds, Kind, Latency, Received, Stamped};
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
        /// Matching subscriptions to wait for before the first message (default: 1 with --times, else
        /// 0, as `ros2 topic pub`).
        #[arg(long, short = 'w')]
        wait_matching_subscriptions: Option<usize>,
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
    /// Publish big messages of a fixed size at a rate, stamped when sent (transport measurements); prints
    /// one JSON line: sent, cpu_s, wall_s.
    Flood(FloodArgs),
    /// Receive big messages (reliable, keep-last 10) and print one JSON line: received, latency (now −
    /// header.stamp) median/p99/max in ms, cpu_s, wall_s.
    Sink {
        #[arg(value_enum)]
        kind: Kind,
        topic: String,
        #[arg(long, default_value_t = 150)]
        count: usize,
        /// Give up after this many seconds.
        #[arg(long, default_value_t = 60.0)]
        timeout: f64,
    },
    /// List the topics seen on the DDS graph with their types.
    List {
        /// Seconds to listen for discovery before printing.
        #[arg(long, default_value_t = 2.0)]
        wait: f64,
    },
}

#[derive(Args)]
struct FloodArgs {
    #[arg(value_enum)]
    kind: Kind,
    topic: String,
    #[arg(long, default_value_t = 15.0)]
    rate: f64,
    #[arg(long, default_value_t = 150)]
    count: usize,
    /// Wait for this many subscribers before the first message.
    #[arg(long, default_value_t = 1)]
    subscribers: usize,
    /// Seconds to wait for them.
    #[arg(long, default_value_t = 60.0)]
    timeout: f64,
    /// Seconds to stay after the last message, for readers' repair requests.
    #[arg(long, default_value_t = 3.0)]
    linger: f64,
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
            wait_matching_subscriptions,
        } => {
            let wait_for = wait_matching_subscriptions.unwrap_or(usize::from(times.is_some()));
            with_message_type!(&msg_type, M => publish::<M>(node, &topic, &value, rate, times, qos.profile(), stamp_now, wait_for).await)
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
        Command::Flood(args) => match args.kind {
            Kind::Image => flood(node, &args, |seq| flood::image(false, seq)).await,
            Kind::Depth => flood(node, &args, |seq| flood::image(true, seq)).await,
            Kind::Disparity => flood(node, &args, flood::disparity).await,
            Kind::Cloud10 => flood(node, &args, |seq| flood::cloud(flood::CLOUD10_POINTS, seq)).await,
            Kind::Cloud32 => flood(node, &args, |seq| flood::cloud(flood::CLOUD32_POINTS, seq)).await,
        },
        Command::Sink {
            kind,
            topic,
            count,
            timeout,
        } => {
            use plantstereo_msgs::{sensor_msgs, stereo_msgs};
            let wait = Duration::from_secs_f64(timeout);
            match kind {
                Kind::Image | Kind::Depth => {
                    sink::<sensor_msgs::Image>(node, kind, &topic, count, wait, |m| (&m.header, &m.data))
                        .await
                }
                Kind::Disparity => {
                    sink::<stereo_msgs::DisparityImage>(node, kind, &topic, count, wait, |m| {
                        (&m.header, &m.image.data)
                    })
                    .await
                }
                Kind::Cloud10 | Kind::Cloud32 => {
                    sink::<sensor_msgs::PointCloud2>(node, kind, &topic, count, wait, |m| {
                        (&m.header, &m.data)
                    })
                    .await
                }
            }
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

#[allow(clippy::too_many_arguments)]
async fn publish<M: RosMessage>(
    node: &mut RosNode,
    topic: &str,
    value: &str,
    rate: f64,
    times: Option<u64>,
    qos: QosProfile,
    stamp_now: bool,
    wait_for: usize,
) -> anyhow::Result<()> {
    let text = match value.strip_prefix('@') {
        Some(path) => {
            std::fs::read_to_string(path).with_context(|| format!("cannot read message file {path}"))?
        }
        None => value.to_owned(),
    };
    let mut msg: M = message_from_text(&text)?;
    let publisher = node.publisher::<M>(topic, qos)?;
    // A counted run waits for one matching subscription first, as `ros2 topic pub --times` does
    // (ros2cli, ros2topic/verb/pub.py: `--wait-matching-subscriptions` defaults to 1 with
    // --times/--once): messages published before the match would reach no one.
    if wait_for > 0 {
        wait_for_subscribers(node, &publisher, topic, wait_for, Duration::from_secs(60)).await?;
    }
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

/// Waits until `publisher` has `n` matched subscriptions, at most `wait`.
async fn wait_for_subscribers<M: RosMessage>(
    node: &RosNode,
    publisher: &ros2_client::Publisher<M>,
    topic: &str,
    n: usize,
    wait: Duration,
) -> anyhow::Result<()> {
    let started = std::time::Instant::now();
    // The node knows the publisher only after its first match; count the rest after that.
    tokio::time::timeout(wait, publisher.wait_for_subscription(node.inner()))
        .await
        .with_context(|| format!("no subscriber on {topic} within {wait:?}"))?;
    while publisher.get_subscription_count(node.inner()) < n {
        anyhow::ensure!(
            started.elapsed() < wait,
            "no {n} subscribers on {topic} within {wait:?}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    Ok(())
}

/// `topic flood`: `count` messages made by `make` at `rate`, each stamped just before it is published.
async fn flood<M: RosMessage + Clone + Stamped + Sync>(
    node: &mut RosNode,
    a: &FloodArgs,
    make: impl Fn(usize) -> M,
) -> anyhow::Result<()> {
    let rate = a.rate;
    anyhow::ensure!(
        rate > 0.0 && rate.is_finite(),
        "--rate must be a positive number of Hz, got {rate}"
    );
    // Shared: each publish hands over a reference, not a copy, as rclpy publishes the same object.
    let publisher = node.publisher::<Shared<M>>(&a.topic, qos::reliable(10))?;
    wait_for_subscribers(
        node,
        &publisher,
        &a.topic,
        a.subscribers,
        Duration::from_secs_f64(a.timeout),
    )
    .await?;
    // The reader's locators can trail the match.
    tokio::time::sleep(Duration::from_millis(500)).await;
    let mut messages = [Shared::new(make(0)), Shared::new(make(1))];
    let (cpu0, t0) = (process_cpu_seconds(), std::time::Instant::now());
    let period = Duration::from_secs_f64(1.0 / rate);
    for seq in 0..a.count {
        tokio::time::sleep_until((t0 + period * seq as u32).into()).await;
        let message = &mut messages[seq % 2];
        // The writer keeps only the serialized bytes, so this message is ours alone again: no copy.
        *Arc::make_mut(&mut message.0).stamp_mut() = plantstereo_msgs::builtin_interfaces::Time::now();
        publisher
            .async_publish(message.clone())
            .await
            .map_err(|e| anyhow::anyhow!("publish on {}: {e:?}", a.topic))?;
    }
    tokio::time::sleep(Duration::from_secs_f64(a.linger)).await;
    let report = serde_json::json!({
        "sent": a.count,
        "cpu_s": process_cpu_seconds() - cpu0,
        "wall_s": t0.elapsed().as_secs_f64(),
    });
    println!("{report}");
    Ok(())
}

/// `topic sink`: receives up to `count` messages within `wait` and prints their latency summary.
async fn sink<M: RosMessage>(
    node: &mut RosNode,
    kind: Kind,
    topic: &str,
    count: usize,
    wait: Duration,
    parts: impl Fn(&M) -> (&plantstereo_msgs::std_msgs::Header, &Vec<u8>),
) -> anyhow::Result<()> {
    let subscription = node.subscribe::<M>(topic, qos::reliable(10))?;
    let mut stream = Box::pin(subscription.async_stream());
    let deadline = tokio::time::Instant::now() + wait;
    let (mut latencies, mut first_ok, mut start) = (Vec::new(), None, None);
    println!("{}", serde_json::json!({ "ready": true }));
    while latencies.len() < count {
        let Ok(next) = tokio::time::timeout_at(deadline, stream.next()).await else {
            break;
        };
        match next {
            Some(Ok((msg, _))) => {
                let now = plantstereo_msgs::builtin_interfaces::Time::now().as_nanos();
                let (header, data) = parts(&msg);
                start.get_or_insert_with(|| (process_cpu_seconds(), std::time::Instant::now()));
                latencies.push((now - header.stamp.as_nanos()) as f64 / 1e6);
                first_ok.get_or_insert_with(|| kind.payload_matches(data));
            }
            Some(Err(e)) => tracing::warn!(topic, "a message that does not decode: {e:?}"),
            None => break,
        }
    }
    let (cpu0, t0) = start.unwrap_or((process_cpu_seconds(), std::time::Instant::now()));
    let report = Received {
        received: latencies.len(),
        latency_ms: Latency::of(&latencies),
        cpu_s: process_cpu_seconds() - cpu0,
        wall_s: t0.elapsed().as_secs_f64(),
        first_bytes_ok: first_ok,
        latencies_ms: latencies,
    };
    println!("{}", serde_json::to_string(&report)?);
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
