//! RustDDS keeps a topic's received samples in the participant's topic cache up to the topic's resource
//! limits — 64 samples when none are set, whatever the reader's history depth — and ros2-client never
//! sets them. A reproducer of that upstream behaviour, beside the check that a `RosNode` subscription
//! (topics made with `bounded_policies`) holds only its history depth. Loopback DDS in one process.

use std::net::Ipv4Addr;
use std::time::Duration;

use futures::StreamExt;
use plantstereo_msgs::sensor_msgs::Image;
use plantstereo_runtime::args::RosArgs;
use plantstereo_runtime::{qos, Publish, RosNode};
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions};

const DOMAIN: &str = "95";
const MESSAGES: usize = 80;
const BYTES: usize = 3_000_000;

fn rss_mb() -> f64 {
    let statm = std::fs::read_to_string("/proc/self/statm").expect("/proc/self/statm");
    let pages: f64 = statm.split_whitespace().nth(1).unwrap().parse().unwrap();
    pages * 4096.0 / 1e6
}

fn image(k: usize) -> Image {
    Image {
        width: (BYTES / 4) as u32,
        height: 1,
        encoding: "bgra8".into(),
        step: BYTES as u32,
        data: vec![k as u8; BYTES],
        ..Default::default()
    }
}

/// Waits (up to `seconds`) until `received()` reaches `want`; returns the count.
async fn wait_for(want: usize, seconds: u64, received: impl Fn() -> usize) -> usize {
    let deadline = tokio::time::Instant::now() + Duration::from_secs(seconds);
    while received() < want && tokio::time::Instant::now() < deadline {
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    received()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn topics_keep_their_history_depth_not_64_samples() {
    std::env::set_var("ROS_DOMAIN_ID", DOMAIN);
    std::env::set_var("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST");
    let ros = RosArgs::default();
    let mut sender = RosNode::new("cache_probe_sender", &ros).unwrap();
    let ours_pub = sender
        .publisher::<Image>("/cache_probe/ours", qos::reliable(1))
        .unwrap();
    let upstream_pub = sender
        .publisher::<Image>("/cache_probe/upstream", qos::reliable(1))
        .unwrap();

    // Ours: a RosNode subscription, keep last 1.
    let mut receiver = RosNode::new("cache_probe_ours", &ros).unwrap();
    let ours = receiver
        .subscribe::<Image>("/cache_probe/ours", qos::reliable(1))
        .unwrap();
    // Upstream: the same subscription made through ros2-client's own topic.
    let dp = DomainParticipantBuilder::new(DOMAIN.parse().unwrap())
        .with_only_networks([Ipv4Addr::LOCALHOST])
        .build()
        .unwrap();
    let context = Context::from_domain_participant(dp).unwrap();
    let mut node = context
        .new_node(
            NodeName::new("/", "cache_probe_upstream").unwrap(),
            NodeOptions::new().enable_rosout(false),
        )
        .unwrap();
    let spinner = node.spinner().unwrap();
    tokio::spawn(spinner.spin());
    let profile = qos::reliable(1);
    let topic = node
        .create_topic(
            &Name::new("/cache_probe", "upstream").unwrap(),
            MessageTypeName::new("sensor_msgs", "Image"),
            &profile,
        )
        .unwrap();
    let upstream = node.create_subscription::<Image>(&topic, Some(profile)).unwrap();

    let count = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let drain = |sub: ros2_client::Subscription<Image>,
                 count: std::sync::Arc<std::sync::atomic::AtomicUsize>| {
        tokio::spawn(async move {
            let mut stream = Box::pin(sub.async_stream());
            while let Some(m) = stream.next().await {
                if m.is_ok() {
                    count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                }
            }
        })
    };
    tokio::time::sleep(Duration::from_secs(2)).await; // discovery

    let mut growth = Vec::new();
    for (sub, publisher, name) in [(ours, &ours_pub, "ours"), (upstream, &upstream_pub, "upstream")] {
        count.store(0, std::sync::atomic::Ordering::Relaxed);
        let task = drain(sub, count.clone());
        let received = || count.load(std::sync::atomic::Ordering::Relaxed);
        let before = rss_mb();
        for k in 0..MESSAGES {
            publisher.send(image(k)).unwrap();
            // Reliable keep-last 1: pace the writer so that every sample is delivered (and taken).
            wait_for(k + 1, 10, received).await;
        }
        let got = wait_for(MESSAGES, 30, received).await;
        assert!(got >= MESSAGES * 9 / 10, "{name}: {got} of {MESSAGES} received");
        growth.push((name, rss_mb() - before));
        task.abort();
    }
    eprintln!(
        "RSS growth after {MESSAGES} × {} MB taken samples: {growth:?}",
        BYTES / 1_000_000
    );
    let (ours_mb, upstream_mb) = (growth[0].1, growth[1].1);
    // Both runs grow by what sending and receiving 240 MB allocated (the allocator keeps freed buffers
    // across threads, so RSS does not fall back; measured in either order). Upstream grows by ~64 taken
    // samples (192 MB) more: the reader cache; ours keeps one (3 MB).
    assert!(
        upstream_mb - ours_mb > 120.0,
        "the upstream topic cache kept {upstream_mb:.0} MB against ours {ours_mb:.0} MB (expected ~192 more)"
    );
}
