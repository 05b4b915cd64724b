//! The registration node's wiring: depth image, camera_infos and tf in; registered disparity, depth and
//! camera_info out. Registration runs off the event loop, the newest depth image first; with `check` or
//! `refine`, so does the check of each registered frame against the ZED's views and stereo (and the
//! depth camera's 2D image).

use std::time::{Duration, Instant};

use futures::StreamExt;
use plantstereo_msgs::geometry_msgs::TransformStamped;
use plantstereo_msgs::plantstereo::RegistrationCheck;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_register::align::AlignParams;
use plantstereo_register::calib::CalibrationFile;
use plantstereo_register::checking::{self, ZedPart};
use plantstereo_register::frame::{self, Extrinsics, Inputs};
use plantstereo_register::online::{Pairing, Textures};
use plantstereo_register::params::Params;
use plantstereo_register::refine::Refiner;
use plantstereo_runtime::drivers::ours;
use plantstereo_runtime::inputs;
use plantstereo_runtime::job::NewestWins;
use plantstereo_runtime::{qos, ApproximateTimeSync, Publish, RosNode, TfListener, Throttle};

enum Info {
    Depth(CameraInfo),
    Left(CameraInfo),
    Right(CameraInfo),
}

type Outcome = Result<frame::Processed, frame::FrameError>;

pub async fn run(ros: plantstereo_runtime::RosArgs) -> anyhow::Result<()> {
    let mut node = RosNode::new("register", &ros)?;
    let params: Params = node.params.deserialize()?;
    params.validate().map_err(anyhow::Error::msg)?;
    let extrinsics = match params.calibration_file.as_str() {
        "" => Extrinsics::Tf,
        path => {
            let c = CalibrationFile::load(std::path::Path::new(path))?;
            Extrinsics::File(c.transform(), c.depth_camera)
        }
    };
    let settings = params.settings();
    let (zed, depth_topics) = (params.drivers.zed.topics(), params.drivers.depth.topics());
    let depth_infos = node.subscribe_streamed_or_latched::<CameraInfo>(depth_topics.info)?;
    let left_infos = node.subscribe_streamed_or_latched::<CameraInfo>(zed.left_info)?;
    let right_infos = node.subscribe_streamed_or_latched::<CameraInfo>(zed.right_info)?;
    let tf = TfListener::new(&mut node)?;
    let disparity_pub = node.advertise(ours::REGISTERED_DISPARITY)?;
    let depth_pub = node.advertise(ours::REGISTERED_DEPTH)?;
    let info_pub = node.advertise(ours::REGISTERED_INFO)?;
    // Depth images are ~9 MB: subscribe reliably when the driver publishes reliably (a best-effort
    // reader loses the whole image to one lost fragment); keep a few, so a busy moment drops none.
    let depth_sub = node.subscribe_matching::<Image>(depth_topics.depth, 4).await?;
    let depth_name = node.resolve(depth_topics.depth)?;
    let checking = params.check || params.refine;
    // The check's inputs: the ZED's views and stereo's disparity and sources (latest-first like the
    // stereo node's own: a late image is no use).
    let check_subs = checking
        .then(|| -> anyhow::Result<_> {
            Ok((
                node.subscribe::<Image>(zed.left_image, qos::sensor_data())?,
                node.subscribe::<Image>(zed.right_image, qos::sensor_data())?,
                node.subscribe::<DisparityImage>(ours::STEREO_DISPARITY, qos::reliable(5))?,
                node.subscribe::<Image>(ours::STEREO_SOURCE, qos::reliable(5))?,
                node.subscribe::<CameraInfo>(ours::STEREO_INFO, qos::reliable(5))?,
            ))
        })
        .transpose()?;
    // The depth camera's 2D images, kept for the depth images they belong to.
    let texture_sub = checking
        .then(|| node.subscribe::<Image>(depth_topics.color, qos::reliable(2)))
        .transpose()?;
    let mut textures = Textures::new(params.texture_slop, Duration::from_secs(1));
    let check_pub = checking
        .then(|| node.advertise::<RegistrationCheck>(ours::REGISTRATION_CHECK))
        .transpose()?;
    let refined_pub = params
        .refine
        .then(|| node.advertise::<TransformStamped>(ours::REFINED_TRANSFORM))
        .transpose()?;
    let mut zed_parts = inputs::merge(check_subs.iter().flat_map(
        |(left, right, disparity, source, info)| {
            [
                inputs::tagged(left, ZedPart::Left),
                inputs::tagged(right, ZedPart::Right),
                inputs::tagged(disparity, ZedPart::Disparity),
                inputs::tagged(source, ZedPart::Source),
                inputs::tagged(info, ZedPart::Info),
            ]
        },
    ));
    // Stereo publishes a pair's disparity, sources and camera_info stamped as its left image, up to a second after
    // it: the views wait for it in queues of 15 (1 s at the ZED's 15 Hz).
    let mut zed_sync: ApproximateTimeSync<ZedPart> = ApproximateTimeSync::new(5, 0.01, 15);
    let mut pairing = Pairing::new(params.check_slop, params.depth_delay, 2);
    let mut checks: NewestWins<checking::Checked> = NewestWins::new();
    let mut refiner: Option<Refiner> = None;
    let mut depth_stream = inputs::tagged(&depth_sub, |d| d);
    let mut infos = inputs::merge(
        [
            inputs::tagged_all(&depth_infos, Info::Depth),
            inputs::tagged_all(&left_infos, Info::Left),
            inputs::tagged_all(&right_infos, Info::Right),
        ]
        .into_iter()
        .flatten(),
    );
    let mut tf_updates = tf.updates();
    let mut state = Inputs::default();
    let mut jobs: NewestWins<Outcome> = NewestWins::new();
    let mut throttle = Throttle::new(Duration::from_secs(5));
    // The window last published: the next frame's auto window stays it while that fits (roi::steady).
    let (mut published, last_window) = (0u64, std::cell::Cell::new(None));
    // The depth camera can stop (or wait for a capture) while the ZED goes on: say so.
    let (mut last_depth, mut last_zed) = (Instant::now(), None::<Instant>);
    let mut watchdog = tokio::time::interval(Duration::from_secs(1));
    let mut shutdown = inputs::shutdown();
    // Publishes a registered frame; returns what the check keeps of it.
    let mut publish = |outcome: Result<Outcome, tokio::task::JoinError>, throttle: &mut Throttle| {
        let processed = match outcome {
            Ok(Ok(processed)) => processed,
            Ok(Err(e)) => return throttle.report(e.kind(), Err(e)),
            Err(e) => return throttle.report("registration", Err(format!("registration task failed: {e}"))),
        };
        let m = processed.messages;
        throttle.report("publish", disparity_pub.send(m.disparity));
        throttle.report("publish", depth_pub.send(m.depth));
        throttle.report("publish", info_pub.send(m.camera_info));
        published += 1;
        if last_window.replace(Some(processed.window)) != Some(processed.window) {
            tracing::info!(density = processed.density, window = %processed.window, "registered frame published, of this window of ZED-left (roi)");
        }
        processed.kept
    };
    let mut texture_stream = inputs::merge(texture_sub.iter().map(|sub| inputs::tagged(sub, |i| i)));
    let mut submitter = checking::Submitter::new(AlignParams::default());
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            _ = watchdog.tick() => {
                if let Some(ready) = textures.expired(Instant::now()) {
                    submitter.submit(&mut checks, ready, true, &mut throttle);
                }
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
                        let previous = last_window.get();
                        jobs.submit(move || frame::process(&prepared, &settings, checking, previous));
                    }
                    Err(e) => throttle.warn(e.kind(), e),
                }
            },
            outcome = jobs.finished() => if let Some(pair) = publish(outcome, &mut throttle).and_then(|kept| pairing.add_frame(kept)) {
                for ready in textures.pair(pair, Instant::now()) {
                    submitter.submit(&mut checks, ready, textures.seen(), &mut throttle);
                }
            },
            Some(msg) = texture_stream.next() => if let Some(ready) = inputs::decoded(msg, &mut throttle, "a 2D image").and_then(|image| textures.image(image)) {
                submitter.submit(&mut checks, ready, true, &mut throttle);
            },
            Some(msg) = zed_parts.next() => {
                let Some(part) = inputs::decoded(msg, &mut throttle, "a ZED image or stereo message") else { continue };
                let (index, stamp) = (part.index(), part.stamp());
                if let Some(pair) = zed_sync.push(index, stamp, part).and_then(ZedPart::messages).and_then(|zed| pairing.add_zed(zed)) {
                    for ready in textures.pair(pair, Instant::now()) {
                        submitter.submit(&mut checks, ready, textures.seen(), &mut throttle);
                    }
                }
            },
            checked = checks.finished() => match checked {
                Ok(checked) => {
                    let report = checking::finish(checked, params.refine, &mut refiner, &mut state, &mut throttle);
                    if let (Some(p), Some(t)) = (&refined_pub, report.refined) { throttle.report("publish", p.send(t)); }
                    if let Some(p) = &check_pub { throttle.report("publish", p.send(report.message)); }
                }
                Err(e) => throttle.warn("check", format!("check task failed: {e}")),
            },
        }
    }
    let skipped = jobs.skipped();
    for outcome in jobs.drain().await {
        publish(outcome, &mut throttle);
    }
    tracing::info!(published, skipped, checks_skipped = checks.skipped(), "stopped");
    Ok(())
}
