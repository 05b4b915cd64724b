//! The stereo node's wiring: ZED left/right images and camera_infos in, `/plantstereo/stereo/disparity`
//! out; matching runs off the event loop, and when it is slower than the camera the newest pair wins.

use std::time::Duration;

use futures::StreamExt;
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_runtime::drivers::ours;
use plantstereo_runtime::{qos, ApproximateTimeSync, Drivers, Publish, RosNode, Throttle};
use plantstereo_stereo::bm::BmParams;
use plantstereo_stereo::messages::{pair_from_messages, to_message};
use plantstereo_stereo::sgm::{MatchingCost, Paths, SgmParams};
use plantstereo_stereo::window::{value_range, window_for};
use plantstereo_stereo::{DisparityMap, Window};
use serde::Deserialize;

use crate::Matcher;

/// Node parameters (`-p name:=value`, `--params-file`).
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Params {
    /// Which ZED driver release's topics to read (`drivers.zed`).
    drivers: Drivers,
    /// sgm, bm or gwcnet.
    method: String,
    /// gwcnet: the exported ONNX model (sidecar .json beside it).
    model: String,
    /// gwcnet: tract (CPU) or ort (ONNX Runtime; build feature `ort`).
    runtime: String,
    /// gwcnet with ort: cpu, cuda or tensorrt (registered with error-on-failure).
    device: String,
    /// fixed (min_disparity, num_disparities) or auto (from the registered disparity, else the last frame).
    window: String,
    min_disparity: i32,
    num_disparities: usize,
    /// auto: pixels added on both sides of the observed range.
    auto_margin: f64,
    /// Block size; 0 takes the method's default (SGM 3, BM 15).
    block_size: usize,
    /// SGM penalties; 0 takes the cost's (bt 216 / 864, census 72 / 288).
    p1: u16,
    p2: u16,
    /// Percent; negative takes the method's default (SGM 10, BM 15).
    uniqueness_ratio: i64,
    disp12_max_diff: i32,
    speckle_window_size: usize,
    speckle_range: i32,
    texture_threshold: u32,
    /// SGM aggregation paths: 3, 4, 5 (OpenCV's default) or 8.
    paths: u8,
    /// SGM matching cost: bt (Birchfield–Tomasi, OpenCV's) or census (set p1/p2 to its scale).
    cost: String,
    /// Worker threads for matching; 0 uses every core.
    threads: usize,
    /// Left/right stamps closer than this (s) form a pair.
    slop: f64,
    /// Value of pixels without disparity (below min_disparity, as the message defines).
    invalid_value: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            drivers: Drivers::default(),
            method: "sgm".into(),
            model: String::new(),
            runtime: "tract".into(),
            device: "cpu".into(),
            window: "fixed".into(),
            min_disparity: 0,
            num_disparities: 256,
            auto_margin: 8.0,
            block_size: 0,
            p1: 0,
            p2: 0,
            uniqueness_ratio: -1,
            disp12_max_diff: 1,
            speckle_window_size: 100,
            speckle_range: 32,
            texture_threshold: 10,
            paths: 5,
            cost: "bt".into(),
            threads: 0,
            slop: 0.005,
            invalid_value: -1.0,
        }
    }
}

impl Params {
    fn matcher(&self) -> anyhow::Result<Matcher> {
        let uniqueness = |default: u32| {
            if self.uniqueness_ratio < 0 {
                default
            } else {
                self.uniqueness_ratio as u32
            }
        };
        let block = |default: usize| {
            if self.block_size == 0 {
                default
            } else {
                self.block_size
            }
        };
        match self.method.as_str() {
            "sgm" => {
                let cost: MatchingCost = self
                    .cost
                    .parse()
                    .map_err(|e| anyhow::anyhow!("parameter cost: {e}"))?;
                let (p1, p2) = cost.penalties();
                let or = |given: u16, default: u16| if given == 0 { default } else { given };
                Ok(Matcher::Sgm(SgmParams {
                    block_size: block(3),
                    p1: or(self.p1, p1),
                    p2: or(self.p2, p2),
                    uniqueness_ratio: uniqueness(10),
                    disp12_max_diff: self.disp12_max_diff,
                    speckle_window_size: self.speckle_window_size,
                    speckle_range: self.speckle_range,
                    pre_filter_cap: 15,
                    paths: Paths::try_from(self.paths)
                        .map_err(|e| anyhow::anyhow!("parameter paths: {e}"))?,
                    cost,
                }))
            }
            "bm" => Ok(Matcher::Bm(BmParams {
                block_size: block(15),
                pre_filter_cap: 31,
                texture_threshold: self.texture_threshold,
                uniqueness_ratio: uniqueness(15),
            })),
            "gwcnet" => {
                anyhow::ensure!(
                    !self.model.is_empty(),
                    "parameter model: method gwcnet needs the path of an exported .onnx model"
                );
                Matcher::gwcnet(
                    std::path::Path::new(&self.model),
                    &self.runtime,
                    &self.device,
                    self.threads,
                )
            }
            other => {
                anyhow::bail!("parameter method: '{other}' is not a matcher: expected sgm, bm or gwcnet")
            }
        }
    }
}

enum Input {
    Left(Image),
    Right(Image),
}

type Job = tokio::task::JoinHandle<(Result<(DisparityImage, DisparityMap), String>, Time)>;

pub async fn run(ros: plantstereo_runtime::RosArgs) -> anyhow::Result<()> {
    let mut node = RosNode::new("stereo", &ros)?;
    let params: Params = node.params.deserialize()?;
    let matcher = params.matcher()?;
    let pool = crate::thread_pool(params.threads)?;
    anyhow::ensure!(
        params.window == "fixed" || params.window == "auto",
        "parameter window: '{}' is not a window mode: expected fixed or auto",
        params.window
    );
    let fixed = Window {
        min_disparity: params.min_disparity,
        num_disparities: params.num_disparities,
    };
    let zed = params.drivers.zed.topics();
    let left_sub = node.subscribe::<Image>(zed.left_image, qos::sensor_data())?;
    let right_sub = node.subscribe::<Image>(zed.right_image, qos::sensor_data())?;
    let left_info_subs = node.subscribe_streamed_or_latched::<CameraInfo>(zed.left_info)?;
    let right_info_subs = node.subscribe_streamed_or_latched::<CameraInfo>(zed.right_info)?;
    let registered_sub = node.subscribe::<DisparityImage>(ours::REGISTERED_DISPARITY, qos::sensor_data())?;
    let publisher = node.publisher::<DisparityImage>(ours::STEREO_DISPARITY, qos::reliable(5))?;

    let mut images = futures::stream::select(
        left_sub
            .async_stream()
            .map(|m| m.map(|(i, _)| Input::Left(i)))
            .boxed(),
        right_sub
            .async_stream()
            .map(|m| m.map(|(i, _)| Input::Right(i)))
            .boxed(),
    );
    let mut left_infos = plantstereo_runtime::dds::merged(&left_info_subs);
    let mut right_infos = plantstereo_runtime::dds::merged(&right_info_subs);
    let mut registered = Box::pin(registered_sub.async_stream());
    let (mut left_info, mut right_info): (Option<CameraInfo>, Option<CameraInfo>) = (None, None);
    let mut sync = ApproximateTimeSync::new(2, params.slop, 5);
    let mut throttle = Throttle::new(Duration::from_secs(5));
    // Observed disparity ranges for the auto window: of the registered disparity, and of our last result.
    let mut registered_range: Option<(f32, f32)> = None;
    let mut last_range: Option<(f32, f32)> = None;
    let mut job: Option<Job> = None;
    let mut pending: Option<Vec<Image>> = None;
    let (mut published, mut skipped) = (0u64, 0u64);
    let shutdown = plantstereo_runtime::shutdown::signal();
    tokio::pin!(shutdown);
    loop {
        let finished = plantstereo_runtime::job::finished(&mut job);
        tokio::select! {
            _ = &mut shutdown => break,
            Some(msg) = left_infos.next() => if let Ok((info, _)) = msg { left_info = Some(info) },
            Some(msg) = right_infos.next() => if let Ok((info, _)) = msg { right_info = Some(info) },
            Some(msg) = registered.next() => if let Ok((d, _)) = msg {
                let values = plantstereo_msgs::image_view::ImageView::new(&d.image).and_then(|v| v.to_f32());
                if let Ok(values) = values {
                    registered_range = value_range(values.as_raw()).or(registered_range);
                }
            },
            Some(msg) = images.next() => {
                let input = match msg {
                    Ok(input) => input,
                    Err(e) => { throttle.warn("decode", format!("dropped an image that does not decode: {e:?}")); continue; }
                };
                let (index, image) = match input { Input::Left(i) => (0, i), Input::Right(i) => (1, i) };
                let stamp = image.header.stamp;
                if let Some(pair) = sync.push(index, stamp, image) {
                    if pending.replace(pair).is_some() {
                        skipped += 1;
                    }
                }
            },
            result = finished => {
                job = None;
                match result {
                    Ok((Ok((msg, map)), _)) => {
                        last_range = value_range(&map.data).or(last_range);
                        if let Err(e) = publisher.send(msg) { throttle.warn("publish", e); }
                        published += 1;
                    }
                    Ok((Err(reason), stamp)) => throttle.warn("bad pair", format!("pair stamped {}.{:09} rejected: {reason}", stamp.sec, stamp.nanosec)),
                    Err(e) => throttle.warn("matcher", format!("matcher task failed: {e}")),
                }
            },
        }
        // Start the newest waiting pair when the matcher is free; older ones were counted as skipped.
        if job.is_none() {
            if let Some(pair) = pending.take() {
                let (Some(li), Some(ri)) = (left_info.clone(), right_info.clone()) else {
                    throttle.warn(
                        "missing info",
                        "images received but no ZED left and right camera_info yet: not matching",
                    );
                    continue;
                };
                let window = if params.window == "auto" {
                    registered_range
                        .or(last_range)
                        .map(|r| window_for(r, params.auto_margin as f32, 16))
                        .unwrap_or(fixed)
                } else {
                    fixed
                };
                let window = matcher.searched(window);
                let invalid = params.invalid_value as f32;
                let (pool, matcher) = (pool.clone(), matcher.clone());
                job = Some(tokio::task::spawn_blocking(move || {
                    let stamp = pair[0].header.stamp;
                    let result = pair_from_messages(&pair[0], &pair[1], &li, &ri)
                        .map_err(|e| e.to_string())
                        .and_then(|(l, r, rig)| {
                            let map = pool
                                .install(|| matcher.run(&l, &r, window))
                                .map_err(|e| format!("{e:#}"))?;
                            Ok((
                                to_message(&map, pair[0].header.clone(), &rig, window, invalid),
                                map,
                            ))
                        });
                    (result, stamp)
                }));
            }
        }
        if skipped > 0 && skipped.is_power_of_two() {
            throttle.warn(
                "skipped",
                format!(
                    "matching is slower than the camera: {skipped} pairs skipped so far (newest pair first)"
                ),
            );
        }
    }
    tracing::info!(published, skipped, "stopped");
    Ok(())
}
