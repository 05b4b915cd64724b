//! The rerun node's wiring: every shown topic goes into the feed's newest-only slots; one logging job at a
//! time drains them into the recording off the event loop, so a slow sink drops stale frames (counted)
//! instead of queueing them. Once a second each topic's rate, latency and drops are logged too.

use std::time::{Duration, Instant};

use futures::StreamExt;
use plantstereo_msgs::plantstereo::{EvalMetrics, PlantTraits, RegistrationCheck};
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image, PointCloud2};
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_rerun::feed::{log_job, Feed, Input, Placed, Waiting};
use plantstereo_rerun::scene::{CloudKind, DisparitySource};
use plantstereo_rerun::sinks::recording;
use plantstereo_rerun::Scene;
use plantstereo_runtime::drivers::ours;
use plantstereo_runtime::roi::BySize;
use plantstereo_runtime::{inputs, qos, RosNode, TfBuffer, TfListener, Throttle};

use crate::settings::Params;
use crate::Cli;

pub async fn run(ros: plantstereo_runtime::RosArgs, cli: &Cli) -> anyhow::Result<()> {
    let mut node = RosNode::new("rerun_node", &ros)?;
    let settings = node.params.deserialize::<Params>()?.with(cli)?;
    let (zed, depth) = (settings.drivers.zed.topics(), settings.drivers.depth);
    // Held to the end: it keeps the web viewer's server up while the node runs.
    let sinks = recording(&settings.sinks())?;
    let rec = sinks.rec.clone();
    let mut scene = Some(Scene::new(rec.clone(), settings.options)?);

    let left = node.subscribe::<Image>(zed.left_image, qos::sensor_data())?;
    let disparity = |n: &mut RosNode, topic| n.subscribe::<DisparityImage>(topic, qos::reliable(5));
    let stereo = disparity(&mut node, ours::STEREO_DISPARITY)?;
    let registered = disparity(&mut node, ours::REGISTERED_DISPARITY)?;
    let sources = node.subscribe::<Image>(ours::STEREO_SOURCE, qos::reliable(5))?;
    let cloud = |n: &mut RosNode, topic| n.subscribe::<PointCloud2>(topic, qos::reliable(5));
    let (all, plant, ground) = (
        cloud(&mut node, ours::CLOUD)?,
        cloud(&mut node, ours::CLOUD_PLANT)?,
        cloud(&mut node, ours::CLOUD_GROUND)?,
    );
    let traits = node.subscribe::<PlantTraits>(ours::TRAITS, qos::reliable(10))?;
    let metrics = node.subscribe::<EvalMetrics>(ours::EVAL_METRICS, qos::reliable(10))?;
    let checks = node.subscribe::<RegistrationCheck>(ours::REGISTRATION_CHECK, qos::reliable(10))?;
    let left_infos = node.subscribe_streamed_or_latched::<CameraInfo>(zed.left_info)?;
    let mech_infos = node.subscribe_streamed_or_latched::<CameraInfo>(depth.topics().info)?;
    // The windows our disparities are cut to (roi), by the camera_info published with each.
    let window_infos = [ours::STEREO_INFO, ours::REGISTERED_INFO]
        .map(|topic| node.subscribe::<CameraInfo>(topic, qos::reliable(5)));
    let tf_listener = TfListener::new(&mut node)?;

    let mut inputs = inputs::merge(vec![
        inputs::tagged(&left, Input::Left),
        inputs::tagged(&stereo, |m| Input::Disparity(DisparitySource::Stereo, m, None)),
        inputs::tagged(&registered, |m| {
            Input::Disparity(DisparitySource::Registered, m, None)
        }),
        inputs::tagged(&sources, |m| Input::Source(m, None)),
        inputs::tagged(&all, |m| Input::Cloud(CloudKind::All, m)),
        inputs::tagged(&plant, |m| Input::Cloud(CloudKind::Plant, m)),
        inputs::tagged(&ground, |m| Input::Cloud(CloudKind::Ground, m)),
        inputs::tagged(&traits, Input::Traits),
        inputs::tagged(&metrics, Input::Metrics),
        inputs::tagged(&checks, Input::Check),
    ]);
    let [stereo_infos, registered_infos] = window_infos;
    let (stereo_infos, registered_infos) = (stereo_infos?, registered_infos?);
    let mut window_infos = inputs::merge(vec![
        inputs::tagged(&stereo_infos, |i| i),
        inputs::tagged(&registered_infos, |i| i),
    ]);
    let (mut windows, mut waiting) = (BySize::default(), Waiting::default());
    let mut left_infos = plantstereo_runtime::dds::merged(&left_infos);
    let mut mech_infos = plantstereo_runtime::dds::merged(&mech_infos);
    let mut tf_updates = tf_listener.updates();
    let mut tf = TfBuffer::new();
    let (mut left_info, mut mech_info): (Option<CameraInfo>, Option<CameraInfo>) = (None, None);
    let mut cameras_logged = (false, false);
    let mut feed = Feed::new(zed.left_image);
    let mut job: Option<tokio::task::JoinHandle<(Scene, Vec<String>)>> = None;
    let mut throttle = Throttle::new(Duration::from_secs(5));
    let mut tick = tokio::time::interval(Duration::from_secs(1));
    let mut shutdown = inputs::shutdown();
    loop {
        let finished = plantstereo_runtime::job::finished(&mut job);
        tokio::select! {
            _ = &mut shutdown => break,
            _ = tick.tick() => feed.second_passed(),
            // Cameras are re-logged only when their calibration changes (drivers repeat it every frame).
            Some(msg) = left_infos.next() => if let Ok((mut i, _)) = msg {
                i.header.stamp = Default::default();
                if left_info.as_ref() != Some(&i) { windows.keep(i.clone()); left_info = Some(i); cameras_logged.0 = false }
            },
            // The depth camera's own camera_info only (the shared topic also carries the 2D camera's).
            Some(msg) = mech_infos.next() => if let Ok((mut i, _)) = msg {
                i.header.stamp = Default::default();
                if i.header.frame_id == depth.depth_frame() && mech_info.as_ref() != Some(&i) { mech_info = Some(i); cameras_logged.1 = false }
            },
            Some(update) = tf_updates.next() => match tf.apply(update) {
                Ok(()) => cameras_logged.1 = false,
                Err(e) => throttle.warn("decode", e),
            },
            Some(msg) = window_infos.next() => if let Some(info) = inputs::decoded(msg, &mut throttle, "a camera_info") {
                windows.keep(info);
                for input in waiting.release(&windows) { feed.receive(input, Instant::now()) }
            },
            Some(msg) = inputs.next() => if let Some(input) = inputs::decoded(msg, &mut throttle, "a message") {
                match input.placed(&windows) {
                    Placed::Ready(input) => feed.receive(input, Instant::now()),
                    Placed::Waits(early) => waiting.hold(early, zed.left_image),
                }
            },
            result = finished => {
                job = None;
                let (s, errors) = result.map_err(|e| anyhow::anyhow!("the logging task failed: {e}"))?;
                scene = Some(s);
                for e in errors { throttle.warn("log", e); }
            },
        }
        let Some(s) = scene.as_ref() else { continue };
        if !cameras_logged.0 {
            if let Some(info) = &left_info {
                if let Err(e) = s.left_camera(info) {
                    throttle.warn("log", format!("left camera: {e:#}"));
                }
                cameras_logged.0 = true;
            }
        }
        if let (false, Some(m)) = (cameras_logged.1, &mech_info) {
            // The depth camera's pose in ZED-left, through whatever chain the tf tree holds.
            let pose = left_info.as_ref().and_then(|l| {
                tf.lookup(&l.header.frame_id, &m.header.frame_id, Default::default())
                    .ok()
            });
            if let Err(e) = s.mech_camera(Some(m), pose.as_ref()) {
                throttle.warn("log", format!("Mech-Mind camera: {e:#}"));
            }
            cameras_logged.1 = pose.is_some();
        }
        if job.is_none() {
            if let Some(work) = feed.take_job() {
                let (mut s, left_topic) = (scene.take().expect("checked above"), feed.left_topic());
                job = Some(tokio::task::spawn_blocking(move || {
                    let errors = log_job(&mut s, work, left_topic);
                    (s, errors)
                }));
            }
        }
    }
    if let Some(handle) = job.take() {
        if let Ok((s, _)) = handle.await {
            scene = Some(s);
        }
    }
    // What was accepted is still logged before the file is closed.
    if let (Some(work), true) = (feed.take_job(), scene.is_some()) {
        let mut s = scene.take().expect("checked above");
        let left_topic = feed.left_topic();
        let (errors, s) = tokio::task::spawn_blocking(move || (log_job(&mut s, work, left_topic), s)).await?;
        scene = Some(s);
        for e in errors {
            throttle.warn("log", e);
        }
    }
    rec.flush_blocking()?;
    drop(sinks);
    let images = scene.as_ref().map_or(0, Scene::images_logged);
    tracing::info!(dropped = feed.dropped(), images, "stopped");
    Ok(())
}
