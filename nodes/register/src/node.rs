//! The registration node's wiring: depth image, camera_infos and tf in; registered disparity, depth and
//! camera_info out. Registration runs off the event loop, the newest depth image first.

use std::time::{Duration, Instant};

use futures::StreamExt;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_register::calib::CalibrationFile;
use plantstereo_register::frame::{self, Extrinsics, Inputs, Settings};
use plantstereo_register::messages::RegisteredMessages;
use plantstereo_register::{DepthUnit, Mode};
use plantstereo_runtime::drivers::ours;
use plantstereo_runtime::inputs;
use plantstereo_runtime::job::NewestWins;
use plantstereo_runtime::{qos, Drivers, Publish, RosNode, TfListener, Throttle};
use serde::Deserialize;

/// Node parameters (`-p name:=value` or `--params-file`).
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Params {
    /// Which driver releases' topics to read (`drivers.zed`, `drivers.depth`).
    drivers: Drivers,
    mode: Mode,
    /// Unit of 32FC1 depth: auto (decided from the values once), mm or m.
    depth_unit: DepthUnit,
    min_depth: f64,
    max_depth: f64,
    /// Relative depth jump above which mesh triangles are not drawn.
    max_jump: f64,
    /// Calibration file with the depth camera → ZED-left transform; empty: take it from the tf tree.
    calibration_file: String,
    /// Value of unregistered disparity pixels (below min_disparity, as the message defines).
    invalid_value: f64,
    /// Warn when the ZED publishes but no depth image came for this long (s).
    depth_timeout: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            drivers: Drivers::default(),
            mode: Mode::Mesh,
            depth_unit: DepthUnit::Auto,
            min_depth: 0.3,
            max_depth: 1.5,
            max_jump: 0.03,
            calibration_file: String::new(),
            invalid_value: -1.0,
            depth_timeout: 3.0,
        }
    }
}

enum Info {
    Depth(CameraInfo),
    Left(CameraInfo),
    Right(CameraInfo),
}

type Outcome = Result<(RegisteredMessages, f64), frame::FrameError>;

pub async fn run(ros: plantstereo_runtime::RosArgs) -> anyhow::Result<()> {
    let mut node = RosNode::new("register", &ros)?;
    let params: Params = node.params.deserialize()?;
    anyhow::ensure!(
        params.min_depth > 0.0 && params.min_depth < params.max_depth,
        "parameter min_depth/max_depth: need 0 < min_depth < max_depth, got {} / {}",
        params.min_depth,
        params.max_depth
    );
    let extrinsics = match params.calibration_file.as_str() {
        "" => Extrinsics::Tf,
        path => {
            let c = load_calibration(std::path::Path::new(path))?;
            Extrinsics::File(c.transform(), c.depth_camera)
        }
    };
    let settings = Settings {
        mode: params.mode,
        depth_unit: params.depth_unit,
        min_depth: params.min_depth,
        max_depth: params.max_depth,
        max_jump: params.max_jump,
        invalid_value: params.invalid_value as f32,
    };
    let (zed, depth_topics) = (params.drivers.zed.topics(), params.drivers.depth.topics());
    let depth_infos = node.subscribe_streamed_or_latched::<CameraInfo>(depth_topics.info)?;
    let left_infos = node.subscribe_streamed_or_latched::<CameraInfo>(zed.left_info)?;
    let right_infos = node.subscribe_streamed_or_latched::<CameraInfo>(zed.right_info)?;
    let tf = TfListener::new(&mut node)?;
    let disparity_pub = node.publisher(ours::REGISTERED_DISPARITY, qos::reliable(5))?;
    let depth_pub = node.publisher(ours::REGISTERED_DEPTH, qos::reliable(5))?;
    let info_pub = node.publisher(ours::REGISTERED_INFO, qos::reliable(5))?;
    // Depth images are ~9 MB: subscribe reliably when the driver publishes reliably (a best-effort
    // reader loses the whole image to one lost fragment); keep a few, so a busy moment drops none.
    let depth_sub = node.subscribe_matching::<Image>(depth_topics.depth, 4).await?;
    let depth_name = node.resolve(depth_topics.depth)?;

    let mut depth_stream = inputs::tagged(&depth_sub, |d| d);
    let mut infos = futures::stream::select_all([
        plantstereo_runtime::dds::merged(&depth_infos)
            .map(|m| m.map(|(i, _)| Info::Depth(i)))
            .boxed(),
        plantstereo_runtime::dds::merged(&left_infos)
            .map(|m| m.map(|(i, _)| Info::Left(i)))
            .boxed(),
        plantstereo_runtime::dds::merged(&right_infos)
            .map(|m| m.map(|(i, _)| Info::Right(i)))
            .boxed(),
    ]);
    let mut tf_updates = tf.updates();
    let mut state = Inputs::default();
    let mut jobs: NewestWins<Outcome> = NewestWins::new();
    let mut throttle = Throttle::new(Duration::from_secs(5));
    let mut published = 0u64;
    // The depth camera can stop (or wait for a capture) while the ZED goes on: say so.
    let (mut last_depth, mut last_zed) = (Instant::now(), None::<Instant>);
    let mut watchdog = tokio::time::interval(Duration::from_secs(1));
    let mut shutdown = inputs::shutdown();
    let mut publish =
        |outcome: Result<Outcome, tokio::task::JoinError>, throttle: &mut Throttle| match outcome {
            Ok(Ok((m, density))) => {
                for result in [
                    disparity_pub.send(m.disparity),
                    depth_pub.send(m.depth),
                    info_pub.send(m.camera_info),
                ] {
                    if let Err(e) = result {
                        throttle.warn("publish", e);
                    }
                }
                published += 1;
                if published == 1 {
                    tracing::info!(density, "first registered frame published");
                }
            }
            Ok(Err(e)) => throttle.warn(e.kind(), e),
            Err(e) => throttle.warn("registration", format!("registration task failed: {e}")),
        };
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            _ = watchdog.tick() => {
                let zed_running = last_zed.is_some_and(|t| t.elapsed() < Duration::from_secs(2));
                let quiet = last_depth.elapsed().as_secs_f64();
                if zed_running && quiet > params.depth_timeout {
                    throttle.warn("no depth", format!("no depth image on {depth_name} for {quiet:.0} s while the ZED publishes (the Mech-Eye interface publishes only on a capture service call): no registered disparity until one comes"));
                }
            },
            Some(msg) = infos.next() => match inputs::decoded(msg, &mut throttle, "a camera_info") {
                Some(Info::Depth(info)) => if let Some(warning) = state.depth_info(info) { throttle.warn("2D camera_info", warning) },
                Some(Info::Left(info)) => { last_zed = Some(Instant::now()); state.left_info(info) }
                Some(Info::Right(info)) => state.right_info(info),
                None => {}
            },
            Some(update) = tf_updates.next() => if let Err(e) = state.tf.apply(update) { throttle.warn("bad tf", e) },
            Some(msg) = depth_stream.next() => {
                last_depth = Instant::now();
                let Some(depth) = inputs::decoded(msg, &mut throttle, "a depth image") else { continue };
                match state.prepare(depth, &settings, &extrinsics) {
                    Ok(prepared) => {
                        if let Some(unit) = prepared.decided_unit {
                            tracing::info!(?unit, "depth_unit auto: the depth image's values are in {unit:?}");
                        }
                        jobs.submit(move || frame::process(&prepared, &settings));
                    }
                    Err(e) => throttle.warn(e.kind(), e),
                }
            },
            outcome = jobs.finished() => publish(outcome, &mut throttle),
        }
    }
    let skipped = jobs.skipped();
    for outcome in jobs.drain().await {
        publish(outcome, &mut throttle);
    }
    tracing::info!(published, skipped, "stopped");
    Ok(())
}

/// Reads and checks a calibration file.
pub fn load_calibration(path: &std::path::Path) -> anyhow::Result<CalibrationFile> {
    use anyhow::Context as _;
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read calibration file {}", path.display()))?;
    Ok(CalibrationFile::parse(&text, &path.display().to_string())?)
}
