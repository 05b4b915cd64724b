//! What a frame set becomes: ROS messages on the real driver topics (plus `/sim` ground truth), image
//! files, and datasets in the PlantStereo layout.

use std::path::Path;

use anyhow::Context as _;
use image::{GrayImage, ImageBuffer, Luma};
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::camera_model::PinholeCamera;
use plantstereo_msgs::float_tiff;
use plantstereo_msgs::geometry_msgs::{Transform, TransformStamped};
use plantstereo_msgs::image_view::{self, FloatImage};
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image, RegionOfInterest};
use plantstereo_msgs::std_msgs::Header;
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_msgs::tf2_msgs::TFMessage;

use crate::raster::Camera;
use crate::render::FrameSet;
use crate::scene::Scene;

/// Frame ids of the published messages.
pub const ZED_LEFT_FRAME: &str = "zed_left_camera_optical_frame";
pub const ZED_RIGHT_FRAME: &str = "zed_right_camera_optical_frame";
pub const MECH_FRAME: &str = "mechmind_camera_optical_frame";

/// The topics, as the real drivers name them, and the simulator's ground truth.
pub mod topics {
    pub const LEFT_IMAGE: &str = "/zed/zed_node/left/image_rect_color";
    pub const RIGHT_IMAGE: &str = "/zed/zed_node/right/image_rect_color";
    pub const LEFT_INFO: &str = "/zed/zed_node/left/camera_info";
    pub const RIGHT_INFO: &str = "/zed/zed_node/right/camera_info";
    pub const MECH_DEPTH: &str = "/mechmind/depth_image";
    pub const MECH_INFO: &str = "/mechmind/camera_info";
    pub const TF_STATIC: &str = "/tf_static";
    pub const GT_DISPARITY: &str = "/sim/disparity";
    pub const GT_DEPTH: &str = "/sim/depth";
    pub const GT_LABELS: &str = "/sim/labels";
}

/// All messages of one frame set, stamped `zed_stamp` (the Mech-Mind's later by the configured delay).
pub struct FrameMessages {
    pub left: Image,
    pub right: Image,
    pub left_info: CameraInfo,
    pub right_info: CameraInfo,
    pub mech_depth: Image,
    pub mech_info: CameraInfo,
    pub gt_disparity: DisparityImage,
    pub gt_depth: Image,
    pub gt_labels: Image,
}

fn camera_info(camera: &Camera, frame: &str, tx: f64, stamp: Time) -> CameraInfo {
    PinholeCamera::rectified(
        frame,
        camera.width as u32,
        camera.height as u32,
        camera.fx,
        camera.fy,
        camera.cx,
        camera.cy,
        tx,
    )
    .to_camera_info(Header::new(stamp, frame))
}

impl FrameMessages {
    pub fn new(scene: &Scene, frames: &FrameSet, zed_stamp: Time) -> Self {
        let rig = &scene.rig;
        let mech_stamp =
            Time::from_nanos(zed_stamp.as_nanos() + (scene.config.frames.mech_delay_ms * 1e6) as i64);
        let left_header = Header::new(zed_stamp, ZED_LEFT_FRAME);
        let truth = &frames.truth;
        let (w, h) = (truth.width as u32, truth.height as u32);
        let disparity = FloatImage::from_raw(w, h, truth.disparity.clone()).expect("size");
        let depth = FloatImage::from_raw(w, h, truth.depth.clone()).expect("size");
        let labels = GrayImage::from_raw(w, h, truth.labels.clone()).expect("size");
        let mech_depth = FloatImage::from_raw(
            rig.mech.width as u32,
            rig.mech.height as u32,
            frames.mech_depth_mm.clone(),
        )
        .expect("size");
        let valid: Vec<f32> = truth.disparity.iter().copied().filter(|d| *d > 0.0).collect();
        let min_d = valid.iter().copied().fold(f32::INFINITY, f32::min);
        let max_d = valid.iter().copied().fold(0.0, f32::max);
        let mut mech_info = PinholeCamera::rectified(
            MECH_FRAME,
            rig.mech.width as u32,
            rig.mech.height as u32,
            rig.mech.fx,
            rig.mech.fy,
            rig.mech.cx,
            rig.mech.cy,
            0.0,
        )
        .to_camera_info(Header::new(mech_stamp, MECH_FRAME));
        mech_info.distortion_model = "plumb_bob".into();
        FrameMessages {
            left: image_view::from_rgb8(left_header.clone(), &frames.left),
            right: image_view::from_rgb8(Header::new(zed_stamp, ZED_RIGHT_FRAME), &frames.right),
            left_info: camera_info(&rig.left, ZED_LEFT_FRAME, 0.0, zed_stamp),
            right_info: camera_info(&rig.right, ZED_RIGHT_FRAME, -rig.focal * rig.baseline, zed_stamp),
            mech_depth: image_view::from_f32(Header::new(mech_stamp, MECH_FRAME), &mech_depth),
            mech_info,
            gt_disparity: DisparityImage {
                header: left_header.clone(),
                image: image_view::from_f32(left_header.clone(), &disparity),
                f: rig.focal as f32,
                t: rig.baseline as f32,
                valid_window: RegionOfInterest {
                    x_offset: 0,
                    y_offset: 0,
                    height: h,
                    width: w,
                    do_rectify: false,
                },
                min_disparity: if min_d.is_finite() { min_d } else { 0.0 },
                max_disparity: max_d,
                delta_d: 0.0,
            },
            gt_depth: image_view::from_f32(left_header.clone(), &depth),
            gt_labels: image_view::from_luma8(left_header, &labels),
        }
    }
}

/// `/tf_static`: the Mech-Mind camera's pose in the ZED-left optical frame.
pub fn tf_static(scene: &Scene, stamp: Time) -> TFMessage {
    TFMessage {
        transforms: vec![TransformStamped {
            header: Header::new(stamp, ZED_LEFT_FRAME),
            child_frame_id: MECH_FRAME.into(),
            transform: Transform::from_isometry(&scene.rig.mech_to_zed),
        }],
    }
}

/// Writes the integer disparity PNG: 8-bit when every value fits, else 16-bit (disparities reach ~260).
pub fn write_integer_disparity(
    path: &Path,
    width: u32,
    height: u32,
    disparity: &[f32],
) -> anyhow::Result<()> {
    let rounded: Vec<u16> = disparity
        .iter()
        .map(|d| d.round().clamp(0.0, 65535.0) as u16)
        .collect();
    if rounded.iter().all(|&d| d <= 255) {
        GrayImage::from_raw(width, height, rounded.iter().map(|&d| d as u8).collect())
            .expect("size")
            .save(path)?;
    } else {
        ImageBuffer::<Luma<u16>, _>::from_raw(width, height, rounded)
            .expect("size")
            .save(path)?;
    }
    Ok(())
}

/// Saves a frame set as image files: left.png, right.png, disparity.tiff, labels.png, mech_depth_mm.tiff,
/// and camera.yaml (the rectified left pinhole and the baseline: fx, fy, cx, cy, baseline in m).
pub fn save_frame(dir: &Path, frames: &FrameSet, scene: &Scene) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let t = &frames.truth;
    frames.left.save(dir.join("left.png"))?;
    frames.right.save(dir.join("right.png"))?;
    float_tiff::write(
        &dir.join("disparity.tiff"),
        t.width as u32,
        t.height as u32,
        &t.disparity,
    )?;
    let labels: Vec<u8> = t.labels.iter().map(|l| l * 80).collect();
    GrayImage::from_raw(t.width as u32, t.height as u32, labels)
        .expect("size")
        .save(dir.join("labels.png"))?;
    let m = &scene.rig.mech;
    float_tiff::write(
        &dir.join("mech_depth_mm.tiff"),
        m.width as u32,
        m.height as u32,
        &frames.mech_depth_mm,
    )?;
    let l = &scene.rig.left;
    std::fs::write(
        dir.join("camera.yaml"),
        format!(
            "# ZED-left rectified pinhole (px) and stereo baseline (m)\nfx: {}\nfy: {}\ncx: {}\ncy: {}\nbaseline: {}\n",
            l.fx, l.fy, l.cx, l.cy, scene.rig.baseline
        ),
    )?;
    Ok(())
}

/// Shares of frames per split, in the order training, validation, testing.
pub const SPLITS: [&str; 3] = ["training", "validation", "testing"];

/// The split of frame `index` out of `count`, with `ratios` for training/validation/testing: contiguous
/// blocks, so neighbouring (similar) frames stay in the same split.
pub fn split_of(index: u32, count: u32, ratios: [f64; 3]) -> &'static str {
    let total: f64 = ratios.iter().sum();
    let train_end = (count as f64 * ratios[0] / total).round() as u32;
    let validation_end = (count as f64 * (ratios[0] + ratios[1]) / total).round() as u32;
    if index < train_end {
        SPLITS[0]
    } else if index < validation_end {
        SPLITS[1]
    } else {
        SPLITS[2]
    }
}

/// Writes frame set `frames` as entry `number` of `ROOT/<subset>/<split>/` in the PlantStereo layout:
/// `left_view/`, `right_view/` (png), `disp_high_acc/` (float32 tiff, 0 = invalid), `disp/` (integer png),
/// plus the simulator's `labels/` (png: 1 ground, 2 plant, 3 pot).
pub fn write_dataset_entry(dir: &Path, number: u32, frames: &FrameSet) -> anyhow::Result<()> {
    let name = format!("{number:06}");
    for sub in ["left_view", "right_view", "disp", "disp_high_acc", "labels"] {
        std::fs::create_dir_all(dir.join(sub))
            .with_context(|| format!("cannot create {}", dir.join(sub).display()))?;
    }
    let t = &frames.truth;
    let (w, h) = (t.width as u32, t.height as u32);
    frames
        .left
        .save(dir.join("left_view").join(format!("{name}.png")))?;
    frames
        .right
        .save(dir.join("right_view").join(format!("{name}.png")))?;
    float_tiff::write(
        &dir.join("disp_high_acc").join(format!("{name}.tiff")),
        w,
        h,
        &t.disparity,
    )?;
    write_integer_disparity(&dir.join("disp").join(format!("{name}.png")), w, h, &t.disparity)?;
    GrayImage::from_raw(w, h, t.labels.clone())
        .expect("size")
        .save(dir.join("labels").join(format!("{name}.png")))?;
    Ok(())
}
