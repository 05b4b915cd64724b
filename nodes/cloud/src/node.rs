//! The cloud node's wiring: a disparity (`/plantstereo/stereo/disparity`; remap it to the registered
//! one) synced with the ZED-left image (and with `sources` set, the stereo node's source image), plus the
//! left camera_info and the disparity's own (of its window, with `roi`), in; clouds and traits out. Each
//! frame runs off the event loop, the newest first.

use std::path::PathBuf;
use std::time::Duration;

use futures::StreamExt;
use plantstereo_cloud::frame::{process_with_sources, FrameOutput};
use plantstereo_cloud::params::Params;
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::plantstereo::PlantTraits;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image, PointCloud2};
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_runtime::drivers::ours;
use plantstereo_runtime::inputs;
use plantstereo_runtime::job::NewestWins;
use plantstereo_runtime::roi::BySize;
use plantstereo_runtime::{qos, ApproximateTimeSync, Publish, RosNode, Throttle};

enum Input {
    Disparity(DisparityImage),
    Image(Image),
    Source(Image),
}

pub async fn run(ros: plantstereo_runtime::RosArgs) -> anyhow::Result<()> {
    let mut node = RosNode::new("cloud", &ros)?;
    let params: Params = node.params.deserialize()?;
    params.validate().map_err(anyhow::Error::msg)?;
    let (settings, keep) = (params.settings(), params.sources().map_err(anyhow::Error::msg)?);
    let zed = params.drivers.zed.topics();
    let disparity_sub = node.subscribe::<DisparityImage>(ours::STEREO_DISPARITY, qos::reliable(5))?;
    let image_sub = node.subscribe::<Image>(zed.left_image, qos::sensor_data())?;
    let source_sub = keep
        .map(|_| node.subscribe::<Image>(ours::STEREO_SOURCE, qos::reliable(5)))
        .transpose()?;
    let info_subs = node.subscribe_streamed_or_latched::<CameraInfo>(zed.left_info)?;
    // The disparity's own camera_info: with `roi`, of the window it covers (image_proc's crop).
    let window_info_sub = node.subscribe::<CameraInfo>(ours::STEREO_INFO, qos::reliable(5))?;
    let all_pub = node.advertise::<PointCloud2>(ours::CLOUD)?;
    let plant_pub = node.advertise::<PointCloud2>(ours::CLOUD_PLANT)?;
    let ground_pub = node.advertise::<PointCloud2>(ours::CLOUD_GROUND)?;
    let traits_pub = node.advertise::<PlantTraits>(ours::TRAITS)?;

    let mut streams = vec![
        inputs::tagged(&disparity_sub, Input::Disparity),
        inputs::tagged(&image_sub, Input::Image),
    ];
    if let Some(sub) = &source_sub {
        streams.push(inputs::tagged(sub, Input::Source));
    }
    let mut inputs = inputs::merge(streams);
    let mut infos = plantstereo_runtime::dds::merged(&info_subs);
    let mut window_infos = Box::pin(window_info_sub.async_stream());
    let mut known = BySize::default();
    let mut sync = ApproximateTimeSync::new(2 + keep.is_some() as usize, params.slop, 5);
    let mut throttle = Throttle::new(Duration::from_secs(5));
    let mut jobs: NewestWins<(anyhow::Result<FrameOutput>, Time)> = NewestWins::new();
    let mut frames = 0u64;
    let mut finish = |outcome: Result<(anyhow::Result<FrameOutput>, Time), tokio::task::JoinError>,
                      throttle: &mut Throttle| {
        let output = match outcome {
            Ok((Ok(output), _)) => output,
            Ok((Err(e), stamp)) => {
                return throttle.warn(
                    "bad frame",
                    format!("frame stamped {}.{:09} rejected: {e:#}", stamp.sec, stamp.nanosec),
                )
            }
            Err(e) => return throttle.warn("cloud", format!("cloud task failed: {e}")),
        };
        if output.cloud.is_empty() {
            throttle.warn(
                "empty",
                "no valid disparity within the depth range: publishing empty clouds",
            );
        }
        frames += 1;
        tracing::debug!(
            points = output.cloud.len(),
            plant_height = output.traits.plant_height,
            "frame"
        );
        let stamp = output.traits.header.stamp;
        if params.ply_every > 0 && frames.is_multiple_of(params.ply_every) {
            let path = PathBuf::from(&params.ply_dir)
                .join(format!("cloud_{:010}_{:09}.ply", stamp.sec, stamp.nanosec));
            match write_ply(&path, &output) {
                Ok(()) => tracing::info!(path = %path.display(), "wrote PLY"),
                Err(e) => throttle.warn("ply", format!("cannot write {}: {e}", path.display())),
            }
        }
        for (publisher, msg) in [
            (&all_pub, output.all),
            (&plant_pub, output.plant),
            (&ground_pub, output.ground),
        ] {
            throttle.report("publish", publisher.send(msg));
        }
        throttle.report("publish", traits_pub.send(output.traits));
    };
    let mut shutdown = inputs::shutdown();
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            Some(msg) = infos.next() => if let Ok((i, _)) = msg { known.keep(i) },
            Some(msg) = window_infos.next() => if let Ok((i, _)) = msg { known.keep(i) },
            Some(msg) = inputs.next() => {
                let Some(input) = inputs::decoded(msg, &mut throttle, "a disparity or image") else { continue };
                let (index, stamp) = match &input {
                    Input::Disparity(d) => (0, d.header.stamp),
                    Input::Image(i) => (1, i.header.stamp),
                    Input::Source(s) => (2, s.header.stamp),
                };
                let Some(set) = sync.push(index, stamp, input) else { continue };
                let mut set = set.into_iter();
                let (Some(Input::Disparity(disparity)), Some(Input::Image(image))) = (set.next(), set.next()) else {
                    unreachable!("the sync returns one message per topic, in topic order");
                };
                let (w, h) = (disparity.image.width, disparity.image.height);
                let Some(info) = known.of_image(disparity.header.stamp, w, h).cloned() else {
                    throttle.warn("missing info", format!("a {w}×{h} disparity and an image received but no camera_info of that size yet (ZED left, or the disparity's own with roi): no cloud"));
                    continue;
                };
                let source = match set.next() {
                    Some(Input::Source(s)) => Some(s),
                    _ => None,
                };
                jobs.submit(move || {
                    let sources = source.as_ref().zip(keep);
                    (process_with_sources(&disparity, &image, sources, &info, &settings), stamp)
                });
            },
            outcome = jobs.finished() => finish(outcome, &mut throttle),
        }
    }
    let skipped = jobs.skipped();
    for outcome in jobs.drain().await {
        finish(outcome, &mut throttle);
    }
    tracing::info!(frames, skipped, "stopped");
    Ok(())
}

/// Writes a frame's labelled cloud as binary PLY.
fn write_ply(path: &std::path::Path, output: &FrameOutput) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    plantstereo_cloud::encode::write_ply(&mut f, &output.cloud, &output.labels)?;
    std::io::Write::flush(&mut f)
}
