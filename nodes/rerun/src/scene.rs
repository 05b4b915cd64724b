//! The recording's layout and the logging of each message kind into it. Entities:
//! `world` (ZED-left optical frame, y down), `world/zed_left` (pinhole) with `image`, `stereo_depth`,
//! `registered_depth`; `world/mechmind` (pose from tf, pinhole); `world/cloud/rgb`,
//! `world/cloud/labels/{plant,ground}`; `disparity/{stereo,registered}` (raw px); time series under
//! `metrics/`, `traits/` and `nodes/`. Timelines: `capture_time` (header stamps) and `frame` (ZED-left
//! images so far).

use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::image_view::ImageView;
use plantstereo_msgs::plantstereo::{EvalMetrics, PlantTraits, RegistrationCheck, StereoSource};
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image, PointCloud2};
use plantstereo_msgs::stereo_msgs::DisparityImage;
use rerun::blueprint::{
    Blueprint, BlueprintActivation, Horizontal, Spatial2DView, Spatial3DView, TimeSeriesView, Vertical,
};
use rerun::RecordingStream;

use crate::compact::{self, Precision};
use crate::convert::{cloud_points, disparity_and_depth, Placement};

/// Label colours: plant green, ground soil brown.
const PLANT: [u8; 3] = [40, 200, 60];
const GROUND: [u8; 3] = [150, 100, 60];

/// How much is drawn, at what precision, and how often.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneOptions {
    /// The whole cloud is evenly thinned to at most this many points, the plant and ground clouds to half
    /// as many each (the full clouds stay on DDS and in PLY).
    pub view_points: usize,
    /// Point radius (m).
    pub point_radius: f32,
    /// Compact images (JPEG, 16-bit PNG depth and disparity) or the messages' exact ones.
    pub precision: Precision,
    /// Log every Nth message of each image entity (ZED image, disparities, sources); 1: all.
    pub image_every: u32,
    /// Log every Nth message of each cloud; 1: all.
    pub cloud_every: u32,
}

impl Default for SceneOptions {
    fn default() -> Self {
        SceneOptions {
            view_points: 12_000,
            point_radius: 0.0015,
            precision: Precision::default(),
            image_every: 1,
            cloud_every: 1,
        }
    }
}

/// Every Nth message of one entity: the first, the (N+1)th, …
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Every {
    seen: u64,
}

impl Every {
    /// Whether this message (the next one seen) is logged.
    pub fn admits(&mut self, n: u32) -> bool {
        let admitted = self.seen.is_multiple_of(u64::from(n.max(1)));
        self.seen += 1;
        admitted
    }
}

/// A recording being written: one method per message kind.
pub struct Scene {
    rec: RecordingStream,
    options: SceneOptions,
    frame: i64,
    /// Per entity path: how many of its messages came.
    every: std::collections::HashMap<&'static str, Every>,
    logged_images: u64,
}

/// Which disparity a message is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DisparitySource {
    Stereo,
    Registered,
}

/// Which cloud a message is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CloudKind {
    All,
    Plant,
    Ground,
}

/// The stereo disparity's sources, drawn over it.
pub const SOURCE_PATH: &str = "disparity/stereo/source";
/// The ZED-left image.
pub const LEFT_IMAGE: &str = "world/zed_left/image";

/// The layout sent at start: images and disparities left, clouds and cameras centre, plots right.
pub fn blueprint() -> Blueprint {
    Blueprint::new(Horizontal::new([
        Vertical::new([
            // The image alone: the depth images under the camera are shown in 3-D.
            Spatial2DView::new("ZED left")
                .with_origin("world/zed_left")
                .with_contents(["+ $origin/image"])
                .into(),
            Spatial2DView::new("Stereo disparity (px)")
                .with_origin("disparity/stereo")
                .into(),
            Spatial2DView::new("Registered disparity (px)")
                .with_origin("disparity/registered")
                .into(),
        ])
        .into(),
        Spatial3DView::new("Plant clouds and cameras")
            .with_origin("world")
            .into(),
        Vertical::new([
            TimeSeriesView::new("Stereo vs depth camera")
                .with_origin("metrics")
                .into(),
            TimeSeriesView::new("Plant traits").with_origin("traits").into(),
            TimeSeriesView::new("Node rates and latencies")
                .with_origin("nodes")
                .into(),
        ])
        .into(),
    ]))
    .with_auto_views(false)
}

impl Scene {
    /// Starts the recording: the layout and the world's axes.
    pub fn new(rec: RecordingStream, options: SceneOptions) -> anyhow::Result<Self> {
        blueprint().send(&rec, BlueprintActivation::default())?;
        rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Y_DOWN())?;
        // The stereo node's dense sources (`/plantstereo/stereo/confidence`), over its disparity.
        rec.log_static(
            SOURCE_PATH,
            &rerun::AnnotationContext::new([
                (
                    StereoSource::Matched as u16,
                    "matched",
                    rerun::Rgba32::from_unmultiplied_rgba(0, 0, 0, 0),
                ),
                (
                    StereoSource::Border as u16,
                    "border fill",
                    rerun::Rgba32::from_rgb(255, 160, 0),
                ),
                (
                    StereoSource::Interpolated as u16,
                    "interpolated",
                    rerun::Rgba32::from_rgb(0, 170, 255),
                ),
                (
                    StereoSource::Plane as u16,
                    "ground plane",
                    rerun::Rgba32::from_rgb(160, 110, 60),
                ),
            ]),
        )?;
        Ok(Scene {
            rec,
            options,
            frame: 0,
            every: Default::default(),
            logged_images: 0,
        })
    }

    pub fn recording(&self) -> &RecordingStream {
        &self.rec
    }

    /// How many ZED-left images were logged (`image_every` leaves some out).
    pub fn images_logged(&self) -> u64 {
        self.logged_images
    }

    /// Whether the next message of `path` is logged (`image_every` or `cloud_every`).
    fn admits(&mut self, path: &'static str, every: u32) -> bool {
        self.every.entry(path).or_default().admits(every)
    }

    fn at(&self, stamp: Time) {
        self.rec.set_time_sequence("frame", self.frame);
        self.rec
            .set_timestamp_secs_since_epoch("capture_time", stamp.sec as f64 + stamp.nanosec as f64 * 1e-9);
    }

    fn pinhole(info: &CameraInfo) -> rerun::Pinhole {
        let k = info.k.map(|v| v as f32);
        // Column-major: columns (fx, 0, 0), (0, fy, 0), (cx, cy, 1).
        rerun::Pinhole::new([[k[0], 0.0, 0.0], [0.0, k[4], 0.0], [k[2], k[5], 1.0]])
            .with_resolution([info.width as f32, info.height as f32])
    }

    /// The ZED-left camera (static: it is the world's origin).
    pub fn left_camera(&self, info: &CameraInfo) -> anyhow::Result<()> {
        self.rec.log_static("world/zed_left", &Self::pinhole(info))?;
        Ok(())
    }

    /// The Mech-Mind camera: its intrinsics, and its pose in the ZED-left frame from the calibration.
    pub fn mech_camera(
        &self,
        info: Option<&CameraInfo>,
        mech_to_zed: Option<&nalgebra::Isometry3<f64>>,
    ) -> anyhow::Result<()> {
        if let Some(iso) = mech_to_zed {
            let t = iso.translation.vector.map(|v| v as f32);
            let q = iso.rotation.coords.map(|v| v as f32);
            self.rec.log_static(
                "world/mechmind",
                &rerun::Transform3D::from_translation_rotation(
                    [t.x, t.y, t.z],
                    rerun::Quaternion::from_xyzw([q.x, q.y, q.z, q.w]),
                ),
            )?;
        }
        if let Some(info) = info {
            self.rec.log_static("world/mechmind", &Self::pinhole(info))?;
        }
        Ok(())
    }

    /// The ZED-left image (JPEG unless exact); advances the `frame` timeline, logged or not.
    pub fn left_image(&mut self, msg: &Image) -> anyhow::Result<()> {
        self.frame += 1;
        if !self.admits(LEFT_IMAGE, self.options.image_every) {
            return Ok(());
        }
        let rgb = ImageView::new(msg)
            .and_then(|v| v.to_rgb8())
            .map_err(|e| anyhow::anyhow!("left image: {e}"))?;
        self.at(msg.header.stamp);
        let (w, h) = rgb.dimensions();
        match self.options.precision {
            Precision::Exact => self
                .rec
                .log(LEFT_IMAGE, &rerun::Image::from_rgb24(rgb.into_raw(), [w, h]))?,
            Precision::Compact { jpeg_quality } => {
                let bytes = compact::jpeg(&rgb, jpeg_quality)
                    .map_err(|e| anyhow::anyhow!("left image: JPEG: {e}"))?;
                self.rec.log(
                    LEFT_IMAGE,
                    &rerun::EncodedImage::from_file_contents(bytes).with_media_type(rerun::MediaType::JPEG),
                )?
            }
        }
        self.logged_images += 1;
        Ok(())
    }

    /// A disparity: raw pixels under `disparity/…`, metres on the camera; a window's placed in the
    /// whole frame (NaN around it), which the ZED-left camera's pinhole describes.
    pub fn disparity(
        &mut self,
        source: DisparitySource,
        msg: &DisparityImage,
        at: Option<&Placement>,
    ) -> anyhow::Result<()> {
        let (raw_path, depth_path) = match source {
            DisparitySource::Stereo => ("disparity/stereo", "world/zed_left/stereo_depth"),
            DisparitySource::Registered => ("disparity/registered", "world/zed_left/registered_depth"),
        };
        if !self.admits(raw_path, self.options.image_every) {
            return Ok(());
        }
        let (mut w, mut h, mut raw, mut depth) = disparity_and_depth(msg)?;
        if let Some(at) = at {
            let place = |v: &[f32]| {
                at.place(v, f32::NAN)
                    .ok_or_else(|| anyhow::anyhow!("disparity: not its window's size"))
            };
            (raw, depth) = (place(&raw)?, place(&depth)?);
            (w, h) = at.frame;
        }
        self.at(msg.header.stamp);
        use rerun::components::Colormap;
        match self.options.precision {
            Precision::Exact => {
                let bytes = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
                let image = |v: &[f32], colormap| {
                    rerun::DepthImage::from_data_type_and_bytes(
                        bytes(v),
                        [w, h],
                        rerun::datatypes::ChannelDatatype::F32,
                    )
                    .with_meter(1.0)
                    .with_colormap(colormap)
                };
                self.rec.log(raw_path, &image(&raw, Colormap::Viridis))?;
                self.rec.log(depth_path, &image(&depth, Colormap::Turbo))?;
            }
            Precision::Compact { .. } => {
                let image = |v: &[f32], units: f32, colormap| -> anyhow::Result<rerun::EncodedDepthImage> {
                    let png = compact::png16(compact::fixed_point(v, units), w, h)
                        .map_err(|e| anyhow::anyhow!("disparity: PNG: {e}"))?;
                    Ok(rerun::EncodedDepthImage::new(png)
                        .with_media_type(rerun::MediaType::PNG)
                        .with_meter(units)
                        .with_colormap(colormap))
                };
                let disparity = image(&raw, compact::DISPARITY_UNITS_PER_PX, Colormap::Viridis)?;
                self.rec.log(raw_path, &disparity)?;
                let depth = image(&depth, compact::DEPTH_UNITS_PER_M, Colormap::Turbo)?;
                self.rec.log(depth_path, &depth)?;
            }
        }
        Ok(())
    }

    /// Where each stereo disparity came from (the stereo node's mono8 source image with `dense: true`),
    /// a segmentation over the stereo disparity: matched pixels clear, fills coloured by kind.
    pub fn disparity_source(&mut self, msg: &Image, at: Option<&Placement>) -> anyhow::Result<()> {
        if !self.admits(SOURCE_PATH, self.options.image_every) {
            return Ok(());
        }
        let (mut w, mut h) = (msg.width, msg.height);
        anyhow::ensure!(
            msg.encoding == "mono8" && msg.step == w && msg.data.len() == (w * h) as usize,
            "source image: {} {w}×{h}, step {}, {} bytes (expected mono8, one byte per pixel)",
            msg.encoding,
            msg.step,
            msg.data.len()
        );
        let data = match at {
            // Around a window nothing was filled: clear, as matched pixels are.
            Some(at) => {
                (w, h) = at.frame;
                at.place(&msg.data, StereoSource::Matched as u8)
                    .ok_or_else(|| anyhow::anyhow!("source image: not its window's size"))?
            }
            None => msg.data.clone(),
        };
        self.at(msg.header.stamp);
        let format =
            rerun::datatypes::ImageFormat::segmentation([w, h], rerun::datatypes::ChannelDatatype::U8);
        self.rec.log(
            SOURCE_PATH,
            &rerun::SegmentationImage::new(data, format).with_opacity(0.5),
        )?;
        Ok(())
    }

    /// A cloud: the whole one coloured by rgb, plant and ground ones by label, thinned to
    /// `view_points`. Returns the points drawn (0 for a cloud `cloud_every` leaves out).
    pub fn cloud(&mut self, kind: CloudKind, msg: &PointCloud2) -> anyhow::Result<usize> {
        // The whole cloud is thinned to `view_points`; the plant and ground clouds (parts of it, drawn
        // by label) to half as many each, so that the plant, often a tenth of the whole, keeps its detail.
        let half = self.options.view_points / 2;
        let (path, budget, label) = match kind {
            CloudKind::All => ("world/cloud/rgb", self.options.view_points, None),
            CloudKind::Plant => ("world/cloud/labels/plant", half, Some(PLANT)),
            CloudKind::Ground => ("world/cloud/labels/ground", half, Some(GROUND)),
        };
        if !self.admits(path, self.options.cloud_every) {
            return Ok(0);
        }
        let (positions, colours, _total) = cloud_points(msg, budget)?;
        self.at(msg.header.stamp);
        let n = positions.len();
        let points = rerun::Points3D::new(positions).with_radii([self.options.point_radius]);
        let colour = |[r, g, b]: [u8; 3]| rerun::Color::from_rgb(r, g, b);
        let points = match (label, colours) {
            (Some(label), _) => points.with_colors([colour(label)]),
            (None, Some(c)) => points.with_colors(c.into_iter().map(colour)),
            (None, None) => points,
        };
        self.rec.log(path, &points)?;
        Ok(n)
    }

    fn scalar(&self, path: &str, value: f64) -> anyhow::Result<()> {
        if value.is_finite() {
            self.rec.log(path, &rerun::Scalars::single(value))?;
        }
        Ok(())
    }

    pub fn traits(&self, msg: &PlantTraits) -> anyhow::Result<()> {
        self.at(msg.header.stamp);
        self.scalar("traits/plant_height_m", msg.plant_height)?;
        self.scalar("traits/canopy_area_m2", msg.canopy_area)?;
        self.scalar("traits/footprint_area_m2", msg.footprint_area)?;
        self.scalar("traits/plant_points", msg.plant_points as f64)?;
        Ok(())
    }

    /// The evaluation's metrics: bad-δ (valid-only and counted), EPE, RMSE and density.
    pub fn metrics(&self, msg: &EvalMetrics) -> anyhow::Result<()> {
        self.at(msg.header.stamp);
        for (k, t) in msg.thresholds.iter().enumerate() {
            let name = if t.fract() == 0.0 {
                format!("{t:.0}")
            } else {
                t.to_string().replace('.', "_")
            };
            if let Some(v) = msg.bad_valid_only.get(k) {
                self.scalar(&format!("metrics/bad{name}_valid_only"), *v)?;
            }
            if let Some(v) = msg.bad_counted.get(k) {
                self.scalar(&format!("metrics/bad{name}_counted"), *v)?;
            }
        }
        self.scalar("metrics/epe_valid_only", msg.epe_valid_only)?;
        self.scalar("metrics/rmse_valid_only", msg.rmse_valid_only)?;
        self.scalar("metrics/density", msg.density)?;
        Ok(())
    }

    /// The register node's measured registration error (px) and the share of depth points that fit,
    /// on the frames that gave an estimate.
    pub fn registration_check(&self, msg: &RegistrationCheck) -> anyhow::Result<()> {
        if !msg.measured {
            return Ok(());
        }
        self.at(msg.header.stamp);
        self.scalar("registration/error_px", msg.error_px)?;
        if msg.points > 0 {
            self.scalar(
                "registration/inlier_share",
                msg.inliers as f64 / msg.points as f64,
            )?;
        }
        Ok(())
    }

    /// A node's message rate (Hz) and latency behind the ZED image of the same stamp (ms), and the
    /// frames this node dropped to keep up.
    pub fn health(
        &self,
        topic: &str,
        rate_hz: f64,
        latency_ms: Option<f64>,
        dropped: u64,
    ) -> anyhow::Result<()> {
        let name = topic.trim_start_matches('/').replace('/', "_");
        self.scalar(&format!("nodes/rate_hz/{name}"), rate_hz)?;
        if let Some(l) = latency_ms {
            self.scalar(&format!("nodes/latency_ms/{name}"), l)?;
        }
        self.scalar(&format!("nodes/dropped/{name}"), dropped as f64)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stereo_sources_are_a_segmentation_over_the_disparity() {
        let path = std::env::temp_dir().join(format!("plantstereo-sources-{}.rrd", std::process::id()));
        let rec = rerun::RecordingStreamBuilder::new("plantstereo-test")
            .save(&path)
            .unwrap();
        let mut scene = Scene::new(rec.clone(), SceneOptions::default()).unwrap();
        let mut source = Image {
            encoding: "mono8".into(),
            width: 4,
            height: 2,
            step: 4,
            data: vec![1, 1, 2, 3, 4, 4, 0, 1],
            ..Default::default()
        };
        scene.disparity_source(&source, None).unwrap();
        source.encoding = "rgb8".into();
        let err = scene.disparity_source(&source, None).unwrap_err().to_string();
        assert!(
            err.contains("source image: rgb8 4×2") && err.contains("expected mono8"),
            "{err}"
        );
        rec.flush_blocking().unwrap();
        drop((scene, rec));
        let summary = crate::inspect::summarize(&path).unwrap();
        let entity = &summary[&format!("/{SOURCE_PATH}")];
        assert_eq!(entity.image_sizes, [[4, 2]], "{entity:?}");
        assert!(
            entity
                .components
                .keys()
                .any(|c| c.starts_with("AnnotationContext")),
            "{entity:?}"
        );
        std::fs::remove_file(path).unwrap();
    }

    #[test]
    fn the_registration_error_is_plotted_where_it_was_measured() {
        let path = std::env::temp_dir().join(format!("plantstereo-check-{}.rrd", std::process::id()));
        let rec = rerun::RecordingStreamBuilder::new("plantstereo-test")
            .save(&path)
            .unwrap();
        let scene = Scene::new(rec.clone(), SceneOptions::default()).unwrap();
        let check = |sec, measured, error_px| RegistrationCheck {
            header: plantstereo_msgs::std_msgs::Header::new(
                plantstereo_msgs::builtin_interfaces::Time { sec, nanosec: 0 },
                "left",
            ),
            measured,
            error_px,
            points: 200,
            inliers: 150,
            ..Default::default()
        };
        for c in [
            check(1, true, 9.5),
            check(2, false, f64::NAN),
            check(3, true, 1.25),
        ] {
            scene.registration_check(&c).unwrap();
        }
        rec.flush_blocking().unwrap();
        drop((scene, rec));
        let summary = crate::inspect::summarize(&path).unwrap();
        assert_eq!(summary["/registration/error_px"].scalars, [9.5, 1.25]);
        assert_eq!(summary["/registration/inlier_share"].scalars, [0.75, 0.75]);
        std::fs::remove_file(path).unwrap();
    }
}
