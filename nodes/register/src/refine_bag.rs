//! `register refine --bag`: online refinement run over a recording. Each depth image is registered with
//! the transform in use, stereo is matched on the ZED pair of its stamp (SGM at the node's defaults, its
//! matches that pass the photometric check), the frame is checked (with the depth camera's 2D image of
//! its stamp when recorded) and handed to the refiner; the refined transform is written as a
//! calibration file.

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
/// closer than `slop` (s) are one frame, and the depth camera's 2D image closer than `texture_slop` is
/// its own. `progress` is told each frame.
pub fn refine_bag(
    bag: &Path,
    calibration: Option<&CalibrationFile>,
    drivers: Drivers,
    slop: f64,
    texture_slop: f64,
    mut progress: impl FnMut(&FrameReport),
) -> anyhow::Result<Refined> {
    let reader = BagReader::open(bag)?;
    let (zed, depth_topics) = (drivers.zed.topics(), drivers.depth.topics());
    let settings = Settings::default();
    let extrinsics = match calibration {
        Some(c) => Extrinsics::File(c.transform(), c.depth_camera.clone()),
        None => Extrinsics::Tf,
    };
    let mut run = Run {
        inputs: Inputs::default(),
        lefts: VecDeque::new(),
        rights: VecDeque::new(),
        textures: VecDeque::new(),
        pending: VecDeque::new(),
        textures_seen: false,
        texture_slop_ns: (texture_slop * 1e9).round() as i64,
        refiner: None,
        frames: Vec::new(),
        start: None,
        first_error: None,
        slop_ns: (slop * 1e9).round() as i64,
    };
    let keep = |queue: &mut VecDeque<Image>, image: Image, size: usize| {
        queue.push_back(image);
        if queue.len() > size {
            queue.pop_front();
        }
    };
    reader.visit(|_, m| {
        let topic = m.topic.as_str();
        if topic == depth_topics.info {
            run.inputs.depth_info(m.decode::<CameraInfo>()?);
        } else if topic == zed.left_info {
            run.inputs.left_info(m.decode::<CameraInfo>()?);
        } else if topic == zed.right_info {
            run.inputs.right_info(m.decode::<CameraInfo>()?);
        } else if topic == "/tf_static" {
            run.inputs.tf.insert_static(&m.decode::<TFMessage>()?);
        } else if topic == zed.left_image {
            keep(&mut run.lefts, m.decode::<Image>()?, KEEP_IMAGES);
        } else if topic == zed.right_image {
            keep(&mut run.rights, m.decode::<Image>()?, KEEP_IMAGES);
        } else if topic == depth_topics.color {
            run.textures_seen = true;
            keep(&mut run.textures, m.decode::<Image>()?, 2);
        } else if topic == depth_topics.depth {
            run.pending.push_back(m.decode::<Image>()?);
            if run.pending.len() > 3 {
                // Its ZED pair never came: say so, not drop it silently.
                let dropped = run.pending.pop_front().expect("four waiting");
                let report = FrameReport {
                    stamp_ns: dropped.header.stamp.as_nanos(),
                    error_px: None,
                    status: format!(
                        "skipped: no ZED images on {} and {} within {slop} s",
                        zed.left_image, zed.right_image
                    ),
                };
                progress(&report);
                run.frames.push(report);
            }
        } else {
            return Ok(true);
        }
        run.drain(Some(m.log_time_ns as i64), &settings, &extrinsics, &mut progress);
        Ok(true)
    })?;
    run.drain(None, &settings, &extrinsics, &mut progress);
    let Run {
        refiner,
        start,
        frames,
        first_error,
        ..
    } = run;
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

/// The run's state between the recording's messages.
struct Run {
    inputs: Inputs,
    lefts: VecDeque<Image>,
    rights: VecDeque<Image>,
    /// The depth camera's 2D images.
    textures: VecDeque<Image>,
    /// Depth images waiting for their ZED pair (and 2D image).
    pending: VecDeque<Image>,
    /// Whether the recording has 2D images (only then does a depth image wait for one).
    textures_seen: bool,
    texture_slop_ns: i64,
    refiner: Option<Refiner>,
    frames: Vec<FrameReport>,
    start: Option<Isometry3<f64>>,
    first_error: Option<anyhow::Error>,
    slop_ns: i64,
}

impl Run {
    /// Runs every waiting depth image whose ZED pair has come. One without a 2D image within the slop
    /// waits for it until the recording is past its stamp by the slop (`now`, log time; None: the end).
    fn drain(
        &mut self,
        now: Option<i64>,
        settings: &Settings,
        extrinsics: &Extrinsics,
        progress: &mut impl FnMut(&FrameReport),
    ) {
        while let Some(depth) = self.pending.front() {
            let t = depth.header.stamp.as_nanos();
            let near = |images: &VecDeque<Image>, slop_ns: i64| {
                online::nearest(images, depth.header.stamp, slop_ns, |i| i.header.stamp)
                    .map(|k| images[k].clone())
            };
            let (Some(left), Some(right)) =
                (near(&self.lefts, self.slop_ns), near(&self.rights, self.slop_ns))
            else {
                break;
            };
            let texture = near(&self.textures, self.texture_slop_ns);
            let wait_until = t + self.texture_slop_ns;
            if texture.is_none() && self.textures_seen && now.is_some_and(|now| now <= wait_until) {
                break;
            }
            let without_texture = texture.is_none() && self.textures_seen;
            let depth = self.pending.pop_front().expect("front exists");
            self.inputs.refined = self.refiner.as_ref().map(Refiner::transform);
            let report = match one_frame(
                &mut self.inputs,
                depth,
                [&left, &right],
                texture.as_ref(),
                settings,
                extrinsics,
                &mut self.refiner,
            ) {
                Ok((report, transform)) => {
                    self.start.get_or_insert(transform);
                    report
                }
                Err(e) => {
                    let report = FrameReport {
                        stamp_ns: t,
                        error_px: None,
                        status: format!("skipped: {e:#}"),
                    };
                    self.first_error.get_or_insert(e);
                    report
                }
            };
            let report = if without_texture {
                FrameReport {
                    status: format!(
                        "{} (no 2D image within {} s)",
                        report.status,
                        self.texture_slop_ns as f64 * 1e-9
                    ),
                    ..report
                }
            } else {
                report
            };
            progress(&report);
            self.frames.push(report);
        }
    }
}

/// One depth frame: registered, stereo matched on its ZED pair, checked (with the depth camera's 2D
/// image when there is one) and handed to the refiner. Returns its report and the transform it was
/// registered with.
fn one_frame(
    inputs: &mut Inputs,
    depth: Image,
    [left, right]: [&Image; 2],
    texture: Option<&Image>,
    settings: &Settings,
    extrinsics: &Extrinsics,
    refiner: &mut Option<Refiner>,
) -> anyhow::Result<(FrameReport, Isometry3<f64>)> {
    let stamp_ns = depth.header.stamp.as_nanos();
    let prepared = inputs.prepare(depth, settings, extrinsics)?;
    let kept = frame::process(&prepared, settings, true, None)?
        .kept
        .expect("kept when asked");
    let zed = stereo_evidence(&kept, left, right)?;
    // A 2D image that is not in the depth image's pixels is left out, and the status says so.
    let (texture, texture_note) =
        match texture.map(|t| online::texture_grey(t, kept.depth.width, kept.depth.height)) {
            Some(Ok(grey)) => (Some(grey), String::new()),
            Some(Err(e)) => (None, format!(" (2D image left out: {e})")),
            None => (None, String::new()),
        };
    let alignment = online::check_evidence(&kept, &zed, texture.as_deref(), &AlignParams::default());
    let used = kept.registration.mech_to_zed;
    let refiner = refiner.get_or_insert_with(|| Refiner::new(used, RefineParams::default()));
    let step = refiner.update(
        &kept.registration,
        &online::motion_probes(&kept),
        alignment.as_ref(),
    );
    let status = online::status(&alignment, Some(&step)) + &texture_note;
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
