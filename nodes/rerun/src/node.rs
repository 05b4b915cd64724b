//! The rerun node's wiring: every topic it shows is received into a newest-only slot; one logging job at
//! a time drains the slots into the recording, so a slow sink drops stale frames (counted) instead of
//! queueing them. Once a second it logs each topic's rate, latency behind the ZED image and drops.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use futures::StreamExt;
use plantstereo_msgs::plantstereo::{EvalMetrics, PlantTraits};
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image, PointCloud2};
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_rerun::scene::{CloudKind, DisparitySource};
use plantstereo_rerun::{Scene, SceneOptions};
use plantstereo_runtime::drivers::ours;
use plantstereo_runtime::{qos, Drivers, RosNode, TfBuffer, TfListener, Throttle};

use crate::Cli;

/// Node parameters (`-p name:=value`, `--params-file`); the sinks are flags (see `Cli`).
#[derive(Debug, Default, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Params {
    /// Which driver releases' topics to show (`drivers.zed`, `drivers.depth`).
    drivers: Drivers,
}

/// A message to show.
enum Input {
    Left(Image),
    Disparity(DisparitySource, DisparityImage),
    Cloud(CloudKind, PointCloud2),
    Traits(PlantTraits),
    Metrics(EvalMetrics),
}

impl Input {
    /// The slot (topic) it waits in; `left` is the ZED-left image topic of the driver release.
    fn topic(&self, left: &'static str) -> &'static str {
        match self {
            Input::Left(_) => left,
            Input::Disparity(DisparitySource::Stereo, _) => ours::STEREO_DISPARITY,
            Input::Disparity(DisparitySource::Registered, _) => ours::REGISTERED_DISPARITY,
            Input::Cloud(CloudKind::All, _) => ours::CLOUD,
            Input::Cloud(CloudKind::Plant, _) => ours::CLOUD_PLANT,
            Input::Cloud(CloudKind::Ground, _) => ours::CLOUD_GROUND,
            Input::Traits(_) => ours::TRAITS,
            Input::Metrics(_) => ours::EVAL_METRICS,
        }
    }

    fn stamp_ns(&self) -> i64 {
        match self {
            Input::Left(m) => m.header.stamp.as_nanos(),
            Input::Disparity(_, m) => m.header.stamp.as_nanos(),
            Input::Cloud(_, m) => m.header.stamp.as_nanos(),
            Input::Traits(m) => m.header.stamp.as_nanos(),
            Input::Metrics(m) => m.header.stamp.as_nanos(),
        }
    }
}

/// Per topic: messages received this second and in all, dropped, and the latest latency.
#[derive(Default)]
struct Health {
    this_second: u64,
    dropped: u64,
    latency_ms: Option<f64>,
}

/// What one logging job gets: the newest message of each topic, and the health figures due.
struct Job {
    inputs: Vec<Input>,
    health: Vec<(String, f64, Option<f64>, u64)>,
}

fn log_job(scene: &mut Scene, job: Job, left: &'static str) -> Vec<String> {
    let mut errors = Vec::new();
    for input in job.inputs {
        let topic = input.topic(left);
        let result = match &input {
            Input::Left(m) => scene.left_image(m),
            Input::Disparity(source, m) => scene.disparity(*source, m),
            Input::Cloud(kind, m) => scene.cloud(*kind, m).map(|_| ()),
            Input::Traits(m) => scene.traits(m),
            Input::Metrics(m) => scene.metrics(m),
        };
        if let Err(e) = result {
            errors.push(format!("{topic}: {e:#}"));
        }
    }
    for (topic, rate, latency, dropped) in job.health {
        if let Err(e) = scene.health(&topic, rate, latency, dropped) {
            errors.push(format!("health of {topic}: {e:#}"));
        }
    }
    errors
}

pub async fn run(ros: plantstereo_runtime::RosArgs, cli: &Cli) -> anyhow::Result<()> {
    let mut node = RosNode::new("rerun_node", &ros)?;
    let params: Params = node.params.deserialize()?;
    let (zed, depth_topics) = (params.drivers.zed.topics(), params.drivers.depth.topics());
    let mut sinks: Vec<Box<dyn rerun::sink::LogSink>> = Vec::new();
    if let Some(path) = &cli.save {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| {
                anyhow::anyhow!("--save {}: cannot create {}: {e}", path.display(), dir.display())
            })?;
        }
        sinks.push(Box::new(rerun::sink::FileSink::new(path)?));
        tracing::info!(path = %path.display(), "recording to file");
    }
    if cli.serve {
        let sink =
            rerun::grpc_server::GrpcServerSink::new(&cli.bind, cli.port, rerun::ServerOptions::default())
                .map_err(|e| anyhow::anyhow!("--serve on {}:{}: {e}", cli.bind, cli.port))?;
        sinks.push(Box::new(sink));
        tracing::info!(url = %format!("rerun+http://{}:{}/proxy", cli.bind, cli.port), "serving viewers");
    }
    let url = cli
        .connect
        .clone()
        .or_else(|| (cli.save.is_none() && !cli.serve).then(|| crate::DEFAULT_URL.to_string()));
    if let Some(url) = &url {
        let uri = url.parse().map_err(|e| {
            anyhow::anyhow!(
                "--connect {url}: not a viewer address (expected e.g. {}): {e}",
                crate::DEFAULT_URL
            )
        })?;
        sinks.push(Box::new(rerun::sink::GrpcSink::new(uri)));
        tracing::info!(%url, "streaming to viewer");
    }
    let rec = rerun::RecordingStreamBuilder::new("plantstereo").buffered()?;
    rec.set_sinks(sinks);
    let mut scene = Some(Scene::new(
        rec.clone(),
        SceneOptions {
            point_budget: cli.point_budget,
            ..Default::default()
        },
    )?);

    let left = node.subscribe::<Image>(zed.left_image, qos::sensor_data())?;
    let disparity = |n: &mut RosNode, topic| n.subscribe::<DisparityImage>(topic, qos::reliable(5));
    let stereo = disparity(&mut node, ours::STEREO_DISPARITY)?;
    let registered = disparity(&mut node, ours::REGISTERED_DISPARITY)?;
    let cloud = |n: &mut RosNode, topic| n.subscribe::<PointCloud2>(topic, qos::reliable(5));
    let (all, plant, ground) = (
        cloud(&mut node, ours::CLOUD)?,
        cloud(&mut node, ours::CLOUD_PLANT)?,
        cloud(&mut node, ours::CLOUD_GROUND)?,
    );
    let traits = node.subscribe::<PlantTraits>(ours::TRAITS, qos::reliable(10))?;
    let metrics = node.subscribe::<EvalMetrics>(ours::EVAL_METRICS, qos::reliable(10))?;
    let left_infos = node.subscribe_streamed_or_latched::<CameraInfo>(zed.left_info)?;
    let mech_infos = node.subscribe_streamed_or_latched::<CameraInfo>(depth_topics.info)?;
    let tf_listener = TfListener::new(&mut node)?;

    let mut inputs = futures::stream::select_all([
        left.async_stream()
            .map(|m| m.map(|(v, _)| Input::Left(v)))
            .boxed(),
        stereo
            .async_stream()
            .map(|m| m.map(|(v, _)| Input::Disparity(DisparitySource::Stereo, v)))
            .boxed(),
        registered
            .async_stream()
            .map(|m| m.map(|(v, _)| Input::Disparity(DisparitySource::Registered, v)))
            .boxed(),
        all.async_stream()
            .map(|m| m.map(|(v, _)| Input::Cloud(CloudKind::All, v)))
            .boxed(),
        plant
            .async_stream()
            .map(|m| m.map(|(v, _)| Input::Cloud(CloudKind::Plant, v)))
            .boxed(),
        ground
            .async_stream()
            .map(|m| m.map(|(v, _)| Input::Cloud(CloudKind::Ground, v)))
            .boxed(),
        traits
            .async_stream()
            .map(|m| m.map(|(v, _)| Input::Traits(v)))
            .boxed(),
        metrics
            .async_stream()
            .map(|m| m.map(|(v, _)| Input::Metrics(v)))
            .boxed(),
    ]);
    let mut left_infos = plantstereo_runtime::dds::merged(&left_infos);
    let mut mech_infos = plantstereo_runtime::dds::merged(&mech_infos);
    let mut tf_updates = tf_listener.updates();
    let mut tf = TfBuffer::new();
    let (mut left_info, mut mech_info): (Option<CameraInfo>, Option<CameraInfo>) = (None, None);
    let mut cameras_logged = (false, false);

    let mut slots: Vec<Input> = Vec::new();
    let mut health: HashMap<&'static str, Health> = HashMap::new();
    // When each recent ZED image arrived, by stamp: the reference for the other topics' latency.
    let mut left_arrivals: std::collections::VecDeque<(i64, Instant)> = Default::default();
    let mut job: Option<tokio::task::JoinHandle<(Scene, Vec<String>)>> = None;
    let mut throttle = Throttle::new(Duration::from_secs(5));
    let mut tick = tokio::time::interval(Duration::from_secs(1));
    let mut health_due = false;
    let shutdown = plantstereo_runtime::shutdown::signal();
    tokio::pin!(shutdown);
    loop {
        let finished = plantstereo_runtime::job::finished(&mut job);
        tokio::select! {
            _ = &mut shutdown => break,
            _ = tick.tick() => health_due = true,
            // Cameras are re-logged only when their calibration changes (drivers repeat it every frame).
            Some(msg) = left_infos.next() => if let Ok((mut i, _)) = msg {
                i.header.stamp = Default::default();
                if left_info.as_ref() != Some(&i) { left_info = Some(i); cameras_logged.0 = false }
            },
            Some(msg) = mech_infos.next() => if let Ok((mut i, _)) = msg {
                i.header.stamp = Default::default();
                if mech_info.as_ref() != Some(&i) { mech_info = Some(i); cameras_logged.1 = false }
            },
            Some(update) = tf_updates.next() => match tf.apply(update) {
                Ok(()) => cameras_logged.1 = false,
                Err(e) => throttle.warn("decode", e),
            },
            Some(msg) = inputs.next() => {
                let input = match msg {
                    Ok(i) => i,
                    Err(e) => { throttle.warn("decode", format!("dropped a message that does not decode: {e:?}")); continue; }
                };
                let topic = input.topic(zed.left_image);
                let now = Instant::now();
                let h = health.entry(topic).or_default();
                h.this_second += 1;
                if let Input::Left(_) = input {
                    left_arrivals.push_back((input.stamp_ns(), now));
                    if left_arrivals.len() > 64 { left_arrivals.pop_front(); }
                } else if let Some((_, at)) = left_arrivals.iter().find(|(s, _)| *s == input.stamp_ns()) {
                    h.latency_ms = Some(now.duration_since(*at).as_secs_f64() * 1e3);
                }
                // Newest only: a message still waiting for the logger is replaced, and counted as dropped.
                if let Some(k) = slots.iter().position(|s| s.topic(zed.left_image) == topic) {
                    slots[k] = input;
                    h.dropped += 1;
                } else {
                    slots.push(input);
                }
            },
            result = finished => {
                job = None;
                match result {
                    Ok((s, errors)) => {
                        scene = Some(s);
                        for e in errors { throttle.warn("log", e); }
                    }
                    Err(e) => anyhow::bail!("the logging task failed: {e}"),
                }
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
        if !cameras_logged.1 && mech_info.is_some() {
            // The depth camera's pose in ZED-left, through whatever chain the tf tree holds.
            let pose = match (&left_info, &mech_info) {
                (Some(l), Some(m)) => tf
                    .lookup(&l.header.frame_id, &m.header.frame_id, Default::default())
                    .ok(),
                _ => None,
            };
            if let Err(e) = s.mech_camera(mech_info.as_ref(), pose.as_ref()) {
                throttle.warn("log", format!("Mech-Mind camera: {e:#}"));
            }
            cameras_logged.1 = pose.is_some() && mech_info.is_some();
        }
        if job.is_none() && (!slots.is_empty() || health_due) {
            let mut figures = Vec::new();
            if health_due {
                for (topic, h) in health.iter_mut() {
                    figures.push((topic.to_string(), h.this_second as f64, h.latency_ms, h.dropped));
                    h.this_second = 0;
                }
                let dropped: u64 = health.values().map(|h| h.dropped).sum();
                if dropped > 0 {
                    tracing::debug!(dropped, "frames dropped so far to keep up");
                }
                health_due = false;
            }
            let work = Job {
                inputs: std::mem::take(&mut slots),
                health: figures,
            };
            let mut s = scene.take().expect("checked above");
            let left_topic = zed.left_image;
            job = Some(tokio::task::spawn_blocking(move || {
                let errors = log_job(&mut s, work, left_topic);
                (s, errors)
            }));
        }
    }
    if let Some(handle) = job.take() {
        if let Ok((s, _)) = handle.await {
            scene = Some(s);
        }
    }
    // What was accepted is still logged before the file is closed.
    if let Some(mut s) = scene.take() {
        let errors = tokio::task::spawn_blocking(move || {
            let errors = log_job(
                &mut s,
                Job {
                    inputs: slots,
                    health: Vec::new(),
                },
                zed.left_image,
            );
            drop(s);
            errors
        })
        .await?;
        for e in errors {
            throttle.warn("log", e);
        }
    }
    rec.flush_blocking()?;
    let dropped: u64 = health.values().map(|h| h.dropped).sum();
    tracing::info!(dropped, "stopped");
    Ok(())
}
