//! `register refine --bag`: online refinement run over a recording. Each depth image is registered with
//! the transform in use, stereo is matched on the ZED pair of its stamp (SGM at the node's defaults, its
//! matches that pass the photometric check), the frame is checked and handed to the refiner; the
//! refined transform is written as a calibration file.

use std::collections::VecDeque;
use std::path::Path;

use anyhow::Context as _;
use nalgebra::Isometry3;
use plantstereo_bag::BagReader;
use plantstereo_msgs::image_view::{luma_bt601, ImageView};
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::tf2_msgs::TFMessage;
use plantstereo_register::align::AlignParams;
use plantstereo_register::calib::CalibrationFile;
use plantstereo_register::frame::{self, Extrinsics, Inputs, Kept, Settings};
use plantstereo_register::online::{self, ZedEvidence};
use plantstereo_register::refine::{RefineParams, Refiner};
use plantstereo_runtime::drivers::Drivers;
use plantstereo_stereo::matcher::MatcherConfig;
use plantstereo_stereo::window::{value_range, window_for};

/// What one depth frame gave.
pub struct FrameReport {
    pub stamp_ns: i64,
    /// The measured error at the transform the frame was registered with (None: no estimate).
    pub error_px: Option<f64>,
    pub status: String,
}

/// The run: each frame's report and the refined transform.
pub struct Refined {
    pub frames: Vec<FrameReport>,
    pub transform: Isometry3<f64>,
    pub start: Isometry3<f64>,
}

/// ZED images kept while waiting for the depth image of their stamp, per side.
const KEEP_IMAGES: usize = 8;

/// Runs the refinement over `bag`, from `calibration` (else the bag's tf tree); depth and ZED images
/// closer than `slop` (s) are one frame. `progress` is told each frame.
pub fn refine_bag(
    bag: &Path,
    calibration: Option<&CalibrationFile>,
    drivers: Drivers,
    slop: f64,
    mut progress: impl FnMut(&FrameReport),
) -> anyhow::Result<Refined> {
    let reader = BagReader::open(bag)?;
    let (zed, depth_topics) = (drivers.zed.topics(), drivers.depth.topics());
    let settings = Settings::default();
    let extrinsics = match calibration {
        Some(c) => Extrinsics::File(c.transform(), c.depth_camera.clone()),
        None => Extrinsics::Tf,
    };
    let mut inputs = Inputs::default();
    let (mut lefts, mut rights) = (VecDeque::<Image>::new(), VecDeque::<Image>::new());
    let mut pending = VecDeque::<Image>::new();
    let mut refiner: Option<Refiner> = None;
    let mut frames = Vec::new();
    let mut start = None;
    let slop_ns = (slop * 1e9).round() as i64;
    let mut first_error: Option<anyhow::Error> = None;
    reader.visit(|_, m| {
        let topic = m.topic.as_str();
        if topic == depth_topics.info {
            inputs.depth_info(m.decode::<CameraInfo>()?);
        } else if topic == zed.left_info {
            inputs.left_info(m.decode::<CameraInfo>()?);
        } else if topic == zed.right_info {
            inputs.right_info(m.decode::<CameraInfo>()?);
        } else if topic == "/tf_static" {
            inputs.tf.insert_static(&m.decode::<TFMessage>()?);
        } else if topic == zed.left_image || topic == zed.right_image {
            let side = if topic == zed.left_image {
                &mut lefts
            } else {
                &mut rights
            };
            side.push_back(m.decode::<Image>()?);
            if side.len() > KEEP_IMAGES {
                side.pop_front();
            }
        } else if topic == depth_topics.depth {
            pending.push_back(m.decode::<Image>()?);
            if pending.len() > 3 {
                pending.pop_front();
            }
        } else {
            return Ok(true);
        }
        // Every waiting depth image whose ZED pair has come.
        while let Some(depth) = pending.front() {
            let t = depth.header.stamp.as_nanos();
            let near = |images: &VecDeque<Image>| {
                images
                    .iter()
                    .filter(|i| (i.header.stamp.as_nanos() - t).abs() <= slop_ns)
                    .min_by_key(|i| (i.header.stamp.as_nanos() - t).abs())
                    .cloned()
            };
            let (Some(left), Some(right)) = (near(&lefts), near(&rights)) else {
                break;
            };
            let depth = pending.pop_front().expect("front exists");
            inputs.refined = refiner.as_ref().map(Refiner::transform);
            let report = match one_frame(
                &mut inputs,
                depth,
                &left,
                &right,
                &settings,
                &extrinsics,
                &mut refiner,
            ) {
                Ok((report, transform)) => {
                    start.get_or_insert(transform);
                    report
                }
                Err(e) => {
                    let report = FrameReport {
                        stamp_ns: t,
                        error_px: None,
                        status: format!("skipped: {e:#}"),
                    };
                    first_error.get_or_insert(e);
                    report
                }
            };
            progress(&report);
            frames.push(report);
        }
        Ok(true)
    })?;
    let (Some(refiner), Some(start)) = (refiner, start) else {
        let why = first_error.map_or_else(
            || {
                format!(
                    "no depth image on {} with ZED images on {} and {} within {slop} s",
                    depth_topics.depth, zed.left_image, zed.right_image
                )
            },
            |e| format!("{e:#}"),
        );
        anyhow::bail!("{}: nothing to refine on: {why}", bag.display());
    };
    Ok(Refined {
        frames,
        transform: refiner.transform(),
        start,
    })
}

/// One depth frame: registered, stereo matched on its ZED pair, checked and handed to the refiner.
/// Returns its report and the transform it was registered with.
fn one_frame(
    inputs: &mut Inputs,
    depth: Image,
    left: &Image,
    right: &Image,
    settings: &Settings,
    extrinsics: &Extrinsics,
    refiner: &mut Option<Refiner>,
) -> anyhow::Result<(FrameReport, Isometry3<f64>)> {
    let stamp_ns = depth.header.stamp.as_nanos();
    let prepared = inputs.prepare(depth, settings, extrinsics)?;
    let kept = frame::process(&prepared, settings, true)?
        .kept
        .expect("kept when asked");
    let zed = stereo_evidence(&kept, left, right)?;
    let alignment = online::check_evidence(&kept, &zed, &AlignParams::default());
    let used = kept.registration.mech_to_zed;
    let refiner = refiner.get_or_insert_with(|| Refiner::new(used, RefineParams::default()));
    let step = refiner.update(
        &kept.registration,
        &online::motion_probes(&kept),
        alignment.as_ref(),
    );
    let status = online::status(&alignment, Some(&step));
    Ok((
        FrameReport {
            stamp_ns,
            error_px: alignment.ok().map(|a| a.error_px),
            status,
        },
        used,
    ))
}

/// Stereo on the ZED pair over the registered disparity's range (8 px margin), its matches that pass
/// the photometric check, and the views as grey levels.
fn stereo_evidence(kept: &Kept, left: &Image, right: &Image) -> anyhow::Result<ZedEvidence> {
    let rgb = |what: &str, image: &Image| {
        ImageView::new(image).and_then(|v| v.to_rgb8()).with_context(|| {
            format!(
                "the {what} image stamped {}.{:09}",
                image.header.stamp.sec, image.header.stamp.nanosec
            )
        })
    };
    let (l, r) = (rgb("left", left)?, rgb("right", right)?);
    let (w, h) = (kept.registration.zed.width, kept.registration.zed.height);
    anyhow::ensure!(
        (l.width() as usize, l.height() as usize) == (w, h),
        "the ZED images are {}×{}, the registered disparity {w}×{h}",
        l.width(),
        l.height()
    );
    let range =
        value_range(&kept.disparity).context("the registered disparity is empty: no depth to check")?;
    let window = window_for(range, 8.0, 16);
    let mut map = plantstereo_stereo::sgm::compute(&l, &r, window, &MatcherConfig::default_sgm())?;
    plantstereo_stereo::dense::photometric_check(&mut map, &l, &r, &Default::default());
    let grey = |img: &image::RgbImage| {
        img.pixels()
            .map(|p| luma_bt601(p[0], p[1], p[2]) as f32)
            .collect()
    };
    Ok(ZedEvidence {
        left: grey(&l),
        right: grey(&r),
        stereo: map.data,
    })
}
