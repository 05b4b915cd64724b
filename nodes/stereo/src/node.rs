//! The stereo node's wiring: ZED left/right images and camera_infos in, `/plantstereo/stereo/disparity`
//! and its camera_info out, over the `roi` window (with `auto` the register node's); matching runs off
//! the event loop, and when it is slower than the camera the newest pair wins.

use std::time::Duration;

use futures::StreamExt;
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::image_view::mono8;
use plantstereo_msgs::roi::Window as Region;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_runtime::drivers::ours;
use plantstereo_runtime::inputs;
use plantstereo_runtime::job::NewestWins;
use plantstereo_runtime::roi::Follow;
use plantstereo_runtime::{qos, ApproximateTimeSync, Publish, RosNode, Throttle};
use plantstereo_stereo::matcher::{thread_pool, Matcher, MatcherConfig};
use plantstereo_stereo::messages::{pair_from_messages, to_message};
use plantstereo_stereo::params::Params;
use plantstereo_stereo::region::{match_region, RegionMatch};
use plantstereo_stereo::window::value_range;
use plantstereo_stereo::{DisparityMap, Window};

enum Input {
    Left(Image),
    Right(Image),
}

/// A matched pair: the disparity message, its camera_info (the window matched), the map, and with
/// `dense` the source image.
type Matched = (DisparityImage, CameraInfo, DisparityMap, Option<Image>);
type Outcome = (Result<Matched, String>, Time);

pub async fn run(ros: plantstereo_runtime::RosArgs) -> anyhow::Result<()> {
    let mut node = RosNode::new("stereo", &ros)?;
    let (params, config): (Params, MatcherConfig) = node.params.deserialize_split()?;
    let matcher = config.matcher().map_err(|e| anyhow::anyhow!("parameter {e:#}"))?;
    let pool = thread_pool(config.threads)?;
    params.validate().map_err(anyhow::Error::msg)?;
    let zed = params.drivers.zed.topics();
    let left_sub = node.subscribe::<Image>(zed.left_image, qos::sensor_data())?;
    let right_sub = node.subscribe::<Image>(zed.right_image, qos::sensor_data())?;
    let left_info_subs = node.subscribe_streamed_or_latched::<CameraInfo>(zed.left_info)?;
    let right_info_subs = node.subscribe_streamed_or_latched::<CameraInfo>(zed.right_info)?;
    let registered_sub = node.subscribe::<DisparityImage>(ours::REGISTERED_DISPARITY, qos::sensor_data())?;
    let registered_info_sub = node.subscribe::<CameraInfo>(ours::REGISTERED_INFO, qos::reliable(5))?;
    let publisher = node.advertise::<DisparityImage>(ours::STEREO_DISPARITY)?;
    let info_publisher = node.advertise::<CameraInfo>(ours::STEREO_INFO)?;
    let source_publisher = params
        .dense
        .then(|| node.advertise::<Image>(ours::STEREO_SOURCE))
        .transpose()?;

    let mut images = inputs::merge(vec![
        inputs::tagged(&left_sub, Input::Left),
        inputs::tagged(&right_sub, Input::Right),
    ]);
    let mut left_infos = plantstereo_runtime::dds::merged(&left_info_subs);
    let mut right_infos = plantstereo_runtime::dds::merged(&right_info_subs);
    let mut registered = Box::pin(registered_sub.async_stream());
    let mut registered_infos = Box::pin(registered_info_sub.async_stream());
    let mut follow = Follow::new(params.roi);
    let (mut left_info, mut right_info): (Option<CameraInfo>, Option<CameraInfo>) = (None, None);
    let mut sync = ApproximateTimeSync::new(2, params.slop, 5);
    let mut throttle = Throttle::new(Duration::from_secs(5));
    // Observed disparity ranges for the auto window: of the registered disparity, and of our last result.
    let mut registered_range: Option<(f32, f32)> = None;
    let mut last_range: Option<(f32, f32)> = None;
    // Matching off the event loop; when slower than the camera, the newest pair waits (older ones skipped).
    let mut jobs: NewestWins<Outcome> = NewestWins::new();
    let mut published = 0u64;
    let mut shutdown = inputs::shutdown();
    let mut finish = |outcome: Result<Outcome, tokio::task::JoinError>,
                      throttle: &mut Throttle,
                      last_range: &mut Option<(f32, f32)>| match outcome {
        Ok((Ok((msg, info, map, source)), _)) => {
            *last_range = value_range(&map.data).or(*last_range);
            throttle.report("publish", publisher.send(msg));
            throttle.report("publish", info_publisher.send(info));
            if let (Some(p), Some(source)) = (&source_publisher, source) {
                throttle.report("publish", p.send(source));
            }
            published += 1;
        }
        Ok((Err(reason), stamp)) => throttle.warn(
            "bad pair",
            format!(
                "pair stamped {}.{:09} rejected: {reason}",
                stamp.sec, stamp.nanosec
            ),
        ),
        Err(e) => throttle.warn("matcher", format!("matcher task failed: {e}")),
    };
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            Some(msg) = left_infos.next() => if let Ok((info, _)) = msg { left_info = Some(info) },
            Some(msg) = right_infos.next() => if let Ok((info, _)) = msg { right_info = Some(info) },
            Some(msg) = registered_infos.next() => if let Ok((info, _)) = msg { follow.follow(&info) },
            Some(msg) = registered.next() => if let Ok((d, _)) = msg {
                let values = plantstereo_msgs::image_view::ImageView::new(&d.image).and_then(|v| v.to_f32());
                if let Ok(values) = values {
                    registered_range = value_range(values.as_raw()).or(registered_range);
                }
            },
            Some(msg) = images.next() => {
                let Some(input) = inputs::decoded(msg, &mut throttle, "an image") else { continue };
                let (index, image) = match input { Input::Left(i) => (0, i), Input::Right(i) => (1, i) };
                let stamp = image.header.stamp;
                let Some(pair) = sync.push(index, stamp, image) else { continue };
                let (Some(li), Some(ri)) = (left_info.clone(), right_info.clone()) else {
                    throttle.warn("missing info", "images received but no ZED left and right camera_info yet: not matching");
                    continue;
                };
                let region = match follow.window(li.width, li.height) {
                    Ok((region, note)) => { if let Some(note) = note { tracing::info!("{note}") } region }
                    Err(e) => { throttle.warn("roi", e); continue }
                };
                let window = matcher.searched(params.window(registered_range.or(last_range)));
                let how = How { matcher: matcher.clone(), pool: pool.clone(), window, region, invalid: params.invalid_value as f32, dense: params.dense };
                jobs.submit(move || match_pair(&pair, &li, &ri, &how));
                let skipped = jobs.skipped();
                if skipped > 0 && skipped.is_power_of_two() {
                    throttle.warn("skipped", format!("matching is slower than the camera: {skipped} pairs skipped so far (newest pair first)"));
                }
            },
            outcome = jobs.finished() => finish(outcome, &mut throttle, &mut last_range),
        }
    }
    let skipped = jobs.skipped();
    for outcome in jobs.drain().await {
        finish(outcome, &mut throttle, &mut last_range);
    }
    tracing::info!(published, skipped, "stopped");
    Ok(())
}

/// How a pair is matched: the matcher on its pool over `window`, in `region` of the frame, `invalid`
/// where nothing was found, and with `dense` the fill.
struct How {
    matcher: Matcher,
    pool: std::sync::Arc<rayon::ThreadPool>,
    window: Window,
    region: Region,
    invalid: f32,
    dense: bool,
}

/// One pair through the matcher (and with `dense` the fill) into its messages (run off the event loop).
fn match_pair(pair: &[Image], left_info: &CameraInfo, right_info: &CameraInfo, how: &How) -> Outcome {
    let How {
        matcher,
        pool,
        window,
        region,
        invalid,
        dense,
    } = how;
    let (window, invalid) = (*window, *invalid);
    let stamp = pair[0].header.stamp;
    let result = pair_from_messages(&pair[0], &pair[1], left_info, right_info)
        .map_err(|e| e.to_string())
        .and_then(|(l, r, _)| {
            pool.install(|| {
                match_region(
                    matcher,
                    (&l, &r),
                    (left_info, right_info),
                    *region,
                    window,
                    *dense,
                )
            })
            .map_err(|e| format!("{e:#}"))
        })
        .map(|found| {
            let RegionMatch {
                map,
                source,
                rig,
                mut info,
            } = found;
            let header = pair[0].header.clone();
            let source = source.map(|s| mono8(header.clone(), map.width as u32, map.height as u32, s));
            info.header = header.clone();
            (to_message(&map, header, &rig, window, invalid), info, map, source)
        });
    (result, stamp)
}
