//! `sim live`: the camera simulator on DDS — pre-rendered frame sets published in a loop with fresh
//! stamps on the driver topics (their QoS), `/tf_static` from two publishers, optionally paced by a consumer.

use plantstereo_sim::{output, produce, Scene, SceneConfig};

/// The live camera simulator: pre-renders the frames, then publishes them in a loop with fresh stamps.
pub async fn run(
    config: SceneConfig,
    rate: f64,
    count: Option<u64>,
    pace: Option<(String, std::time::Duration)>,
    ros: plantstereo_runtime::RosArgs,
) -> anyhow::Result<()> {
    use output::topics;
    use plantstereo_msgs::builtin_interfaces::Time;
    use plantstereo_runtime::{qos, Publish};

    let mut node = plantstereo_runtime::RosNode::new("sim", &ros)?;
    let scene = Scene::build(&config);
    let indices: Vec<u32> = (0..config.frames.count).collect();
    let bar = indicatif::ProgressBar::new(indices.len() as u64);
    let frames = tokio::task::block_in_place(|| produce::render_frames(&scene, &indices, &bar));
    bar.finish_and_clear();
    // The drivers' QoS: the ZED wrapper's rclcpp::QoS(10), the Mech-Eye interface's depth 1 (reliable).
    let stream = qos::reliable(10);
    let (zed, mech) = (
        scene.config.drivers.zed.topics(),
        scene.config.drivers.depth.topics(),
    );
    let left = node.publisher(zed.left_image, stream.clone())?;
    let right = node.publisher(zed.right_image, stream.clone())?;
    let left_info = node.publisher(zed.left_info, stream.clone())?;
    let right_info = node.publisher(zed.right_info, stream.clone())?;
    let depth = node.publisher(mech.depth, qos::reliable(1))?;
    let depth_info = node.publisher(mech.info, qos::reliable(1))?;
    let color = scene
        .config
        .mech
        .color_image
        .then(|| node.publisher(mech.color, qos::reliable(1)))
        .transpose()?;
    let gt_disparity = node.publisher(topics::GT_DISPARITY, stream.clone())?;
    let gt_depth = node.publisher(topics::GT_DEPTH, stream.clone())?;
    let gt_labels = node.publisher(topics::GT_LABELS, stream.clone())?;
    // Two latched /tf_static publishers, as on a robot: the ZED's tree and the calibration.
    let tf_publishers = output::tf_static(&scene, Time::now())
        .into_iter()
        .map(|tf| {
            let publisher = node.publisher(topics::TF_STATIC, qos::latched())?;
            publisher.send(tf)?;
            Ok(publisher)
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut pacer = match &pace {
        Some((topic, timeout)) => Some(plantstereo_runtime::Pacer::connect(&node, topic, *timeout).await?),
        None => None,
    };
    tracing::info!(frames = frames.len(), rate, "publishing");
    let mut ticker = tokio::time::interval(std::time::Duration::from_secs_f64(1.0 / rate));
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut sent = 0u64;
    // When the first and the last 256 frame sets went out: the rate over the run, and over the second
    // half of those (after start-up: stereo matches whole frames until register's first window).
    const KEPT: usize = 256;
    let (mut first, mut ticks) = (None, std::collections::VecDeque::with_capacity(KEPT));
    let publish_loop = async {
        while count.is_none_or(|n| sent < n) {
            ticker.tick().await;
            let now = std::time::Instant::now();
            first.get_or_insert(now);
            if ticks.len() == KEPT {
                ticks.pop_front();
            }
            ticks.push_back(now);
            if let Some(pacer) = &mut pacer {
                pacer.arm();
            }
            let set = &frames[(sent % frames.len() as u64) as usize];
            let m = output::FrameMessages::new(&scene, set, Time::now());
            let result = (|| {
                left_info.send(m.left_info)?;
                right_info.send(m.right_info)?;
                left.send(m.left)?;
                right.send(m.right)?;
                if set.index % scene.config.frames.mech_every == 0 {
                    depth_info.send(m.mech_info)?;
                    depth.send(m.mech_depth)?;
                    if let (Some(publisher), Some(image)) = (&color, m.mech_color) {
                        publisher.send(image)?;
                    }
                }
                gt_disparity.send(m.gt_disparity)?;
                gt_depth.send(m.gt_depth)?;
                gt_labels.send(m.gt_labels)
            })();
            if let Err(e) = result {
                tracing::warn!("a subscriber is not keeping up: {e}");
            }
            sent += 1;
            if let Some(pacer) = &mut pacer {
                pacer.wait().await;
            }
        }
    };
    tokio::select! {
        _ = publish_loop => {}
        _ = plantstereo_runtime::shutdown::signal() => {}
    }
    drop(tf_publishers);
    // The rate achieved: with `pace`, how fast the chain took the frames (frame sets per second).
    let end = std::time::Instant::now();
    let rate = |from: Option<&std::time::Instant>, n: usize| {
        let seconds = from.map_or(0.0, |t| (end - *t).as_secs_f64());
        (seconds, if seconds > 0.0 { n as f64 / seconds } else { 0.0 })
    };
    let half = ticks.len() / 2;
    let (seconds, rate_hz) = rate(first.as_ref(), sent as usize);
    let (_, steady_rate_hz) = rate(ticks.get(half), ticks.len() - half);
    tracing::info!(sent, seconds, rate_hz, steady_rate_hz, "stopped");
    Ok(())
}
