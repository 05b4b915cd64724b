//! What a frame set becomes: ROS messages on the real driver topics (plus `/sim` ground truth), image
//! files, and datasets in the PlantStereo layout.

use std::path::Path;

use anyhow::Context as _;
use image::GrayImage;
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

/// The simulator's own topics (ground truth) and tf; the driver topics are the scene's `drivers`'
/// (`drivers.zed.topics()`, `drivers.depth.topics()` of [`plantstereo_runtime::drivers`]).
pub mod topics {
    pub use plantstereo_runtime::drivers::ours::TF_STATIC;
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
    /// The depth camera's 2D image (BGR8, as the Mech-Eye interface publishes it), when rendered; in
    /// the depth image's pixels, stamped as it.
    pub mech_color: Option<Image>,
    pub gt_disparity: DisparityImage,
    pub gt_depth: Image,
    pub gt_labels: Image,
}

/// The rectified pinhole of `camera` as the ZED wrapper's camera_info (`tx` = −f·B for the right
/// camera, 0 for the left), in `frame`, stamped `stamp`.
pub fn camera_info(camera: &Camera, frame: &str, tx: f64, stamp: Time) -> CameraInfo {
    let camera = &camera.intrinsics;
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
        let (zed_left_frame, zed_right_frame) = scene.config.drivers.zed.optical_frames();
        let mech_frame = scene.config.drivers.depth.depth_frame();
        let mech_stamp =
            Time::from_nanos(zed_stamp.as_nanos() + (scene.config.frames.mech_delay_ms * 1e6) as i64);
        let left_header = Header::new(zed_stamp, zed_left_frame);
        let truth = &frames.truth;
        let (w, h) = (truth.width as u32, truth.height as u32);
        let disparity = FloatImage::from_raw(w, h, truth.disparity.clone()).expect("size");
        let depth = FloatImage::from_raw(w, h, truth.depth.clone()).expect("size");
        let labels = GrayImage::from_raw(w, h, truth.labels.clone()).expect("size");
        let mech = &rig.mech.intrinsics;
        let mech_depth = FloatImage::from_raw(
            mech.width as u32,
            mech.height as u32,
            frames.mech_depth_mm.clone(),
        )
        .expect("size");
        let valid: Vec<f32> = truth.disparity.iter().copied().filter(|d| *d > 0.0).collect();
        let min_d = valid.iter().copied().fold(f32::INFINITY, f32::min);
        let max_d = valid.iter().copied().fold(0.0, f32::max);
        let mut mech_info = PinholeCamera::rectified(
            mech_frame,
            mech.width as u32,
            mech.height as u32,
            mech.fx,
            mech.fy,
            mech.cx,
            mech.cy,
            0.0,
        )
        .to_camera_info(Header::new(mech_stamp, mech_frame));
        mech_info.distortion_model = "plumb_bob".into();
        FrameMessages {
            // bgra8, as the ZED wrapper publishes by default (video.enable_24bit_output: false).
            left: image_view::bgra8_from_rgb(left_header.clone(), &frames.left),
            right: image_view::bgra8_from_rgb(Header::new(zed_stamp, zed_right_frame), &frames.right),
            left_info: camera_info(&rig.left, zed_left_frame, 0.0, zed_stamp),
            right_info: camera_info(&rig.right, zed_right_frame, -rig.focal * rig.baseline, zed_stamp),
            mech_depth: image_view::from_f32(Header::new(mech_stamp, mech_frame), &mech_depth),
            mech_info,
            mech_color: frames
                .mech_image
                .as_ref()
                .map(|image| image_view::bgr8_from_rgb(Header::new(mech_stamp, mech_frame), image)),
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

/// The two `/tf_static` messages of a robot, as two publishers send them: the ZED's own tree (what
/// robot_state_publisher sends from the wrapper's URDF: camera link → left/right camera frame → optical)
/// and the calibration (camera link → depth camera), so the depth camera is three edges from ZED-left.
pub fn tf_static(scene: &Scene, stamp: Time) -> [TFMessage; 2] {
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};
    use plantstereo_runtime::drivers;
    let releases = scene.config.drivers;
    let (left_optical, right_optical) = releases.zed.optical_frames();
    // zed_macro.urdf.xacro: left/right camera frames at ±baseline/2 along the link's y axis; optical
    // frames rotated rpy = (−π/2, 0, −π/2) (z forward, x right, y down).
    let half = scene.rig.baseline / 2.0;
    let to_optical = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_euler_angles(-std::f64::consts::FRAC_PI_2, 0.0, -std::f64::consts::FRAC_PI_2),
    );
    let edge = |parent: &str, child: &str, pose: &Isometry3<f64>| TransformStamped {
        header: Header::new(stamp, parent),
        child_frame_id: child.into(),
        transform: Transform::from_isometry(pose),
    };
    let (left_frame, right_frame) = (drivers::ZED_LEFT_CAMERA_FRAME, drivers::ZED_RIGHT_CAMERA_FRAME);
    let link_to_left = Isometry3::translation(0.0, half, 0.0);
    let link_to_right = Isometry3::translation(0.0, -half, 0.0);
    let zed_tree = TFMessage {
        transforms: vec![
            edge(drivers::ZED_CAMERA_LINK, left_frame, &link_to_left),
            edge(left_frame, left_optical, &to_optical),
            edge(drivers::ZED_CAMERA_LINK, right_frame, &link_to_right),
            edge(right_frame, right_optical, &to_optical),
        ],
    };
    let link_to_depth = link_to_left * to_optical * scene.rig.mech_to_zed;
    let calibration = TFMessage {
        transforms: vec![edge(
            drivers::ZED_CAMERA_LINK,
            releases.depth.depth_frame(),
            &link_to_depth,
        )],
    };
    [zed_tree, calibration]
}

/// Saves a frame set as image files: left.png, right.png, disparity.tiff, labels.png, mech_depth_mm.tiff,
/// mech_color.png (when rendered), and camera.yaml (the rectified left pinhole and the baseline: fx, fy, cx, cy, baseline in m).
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
    let labels: Vec<u8> = t.labels.iter().map(|l| l * 60).collect();
    GrayImage::from_raw(t.width as u32, t.height as u32, labels)
        .expect("size")
        .save(dir.join("labels.png"))?;
    let m = &scene.rig.mech.intrinsics;
    float_tiff::write(
        &dir.join("mech_depth_mm.tiff"),
        m.width as u32,
        m.height as u32,
        &frames.mech_depth_mm,
    )?;
    if let Some(image) = &frames.mech_image {
        image.save(dir.join("mech_color.png"))?;
    }
    let l = &scene.rig.left.intrinsics;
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
/// plus the simulator's `labels/` (png: 1 ground, 2 plant, 3 pot, 4 board).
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
    plantstereo_msgs::integer_png::write(&dir.join("disp").join(format!("{name}.png")), w, h, &t.disparity)?;
    GrayImage::from_raw(w, h, t.labels.clone())
        .expect("size")
        .save(dir.join("labels").join(format!("{name}.png")))?;
    Ok(())
}
