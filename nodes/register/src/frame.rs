//! One depth image through registration, from ROS messages to ROS messages, and what the node keeps
//! between images: the cameras' camera_infos (the depth camera's by image size), the tf tree and the unit.
//!
//! [`Inputs::prepare`] runs on the event loop (cheap checks, names what is missing); [`process`] does the
//! registration off it. The Mech-Eye interface shares `/mechmind/camera_info` between its 2D and depth
//! captures, so a camera_info is applied to a depth image only when their sizes agree.

use std::collections::VecDeque;

use nalgebra::Isometry3;
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::image_view::{Encoding, ImageView};
use plantstereo_msgs::roi::Window;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::std_msgs::Header;
use plantstereo_runtime::roi::{auto_window, footprint_window, steady, Roi};
use plantstereo_runtime::tf::{TfBuffer, TfError};

use crate::calib::Intrinsics;
use crate::messages::{registration_from_infos, to_messages, RegisteredMessages};
use crate::register::{depth_in_metres, detect_unit, DepthUnit, Mode, RegisterError};
use crate::Registration;

/// Registration settings of the node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub mode: Mode,
    pub depth_unit: DepthUnit,
    pub min_depth: f64,
    pub max_depth: f64,
    pub max_jump: f64,
    pub invalid_value: f32,
    /// The window of ZED-left the outputs cover.
    pub roi: Roi,
}

impl Default for Settings {
    /// The node's defaults: mesh mode, unit decided from the values, 0.3–1.5 m, triangles across
    /// relative jumps over 3 % not drawn, unregistered pixels −1, outputs over where the depth camera looks
    /// (`roi: auto`).
    fn default() -> Self {
        Settings {
            mode: Mode::Mesh,
            depth_unit: DepthUnit::Auto,
            min_depth: 0.3,
            max_depth: 1.5,
            max_jump: 0.03,
            invalid_value: -1.0,
            roi: Roi::Auto,
        }
    }
}

/// Where the depth camera's pose comes from.
#[derive(Debug, Clone)]
pub enum Extrinsics {
    /// A calibration file: the transform, and intrinsics that override the depth camera_info's.
    File(Isometry3<f64>, Option<Intrinsics>),
    /// The tf tree (`/tf_static`, `/tf`).
    Tf,
}

/// Why a depth image was not registered; each names what is missing or wrong.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    #[error("depth image received but no {0} yet: not publishing")]
    MissingInfo(String),
    #[error("no depth camera_info of the depth image's size {width}×{height} yet (received: {have}): not publishing")]
    NoInfoOfSize { width: u32, height: u32, have: String },
    #[error(
        "no depth → ZED-left transform ({0}): set calibration_file or publish the calibration on /tf_static"
    )]
    Tf(TfError),
    #[error("{0}")]
    Roi(String),
    #[error("camera_info unusable: {0}")]
    BadInfo(#[from] plantstereo_msgs::camera_model::CameraError),
    #[error("depth image rejected: {0}")]
    Depth(#[from] RegisterError),
    #[error("depth unit auto: the depth image has no valid value to decide mm or m by")]
    UndecidedUnit,
}

impl FrameError {
    /// The kind, for rate-limited logging: one kind of trouble does not hide another.
    pub fn kind(&self) -> &'static str {
        match self {
            FrameError::MissingInfo(_) | FrameError::NoInfoOfSize { .. } => "missing info",
            FrameError::Tf(_) => "missing tf",
            FrameError::BadInfo(_) => "bad info",
            FrameError::Roi(_) => "roi",
            FrameError::Depth(_) | FrameError::UndecidedUnit => "bad depth",
        }
    }
}

/// Depth-camera camera_infos kept, one per image size (depth, 2D camera, point cloud).
const INFO_SIZES: usize = 4;

/// What the node keeps between depth images.
#[derive(Debug, Default)]
pub struct Inputs {
    depth_infos: VecDeque<CameraInfo>,
    left: Option<CameraInfo>,
    right: Option<CameraInfo>,
    pub tf: TfBuffer,
    /// The refined depth camera → ZED-left transform, used in place of the tf tree's or the file's.
    pub refined: Option<Isometry3<f64>>,
    /// The unit auto decided, once.
    unit: Option<DepthUnit>,
    last_depth_size: Option<(u32, u32)>,
}

/// A depth image ready to register, with what it is registered with.
pub struct Prepared {
    depth: Image,
    registration: Registration,
    left: CameraInfo,
    unit: DepthUnit,
    /// Set on the image that made `depth_unit: auto` decide (the node logs it once).
    pub decided_unit: Option<DepthUnit>,
}

impl Inputs {
    /// Keeps a depth camera_info (newest per size). Returns a warning when its size is not the depth
    /// image's (the 2D camera's intrinsics): it is kept apart and never applied to depth.
    pub fn depth_info(&mut self, info: CameraInfo) -> Option<String> {
        let size = (info.width, info.height);
        let warning = self.last_depth_size.filter(|s| *s != size).map(|(w, h)| {
            format!(
                "ignoring a depth camera_info of {}×{} (frame '{}'): the depth image is {w}×{h} (the camera shares camera_info between its 2D and depth images)",
                info.width, info.height, info.header.frame_id
            )
        });
        self.depth_infos.retain(|i| (i.width, i.height) != size);
        self.depth_infos.push_back(info);
        if self.depth_infos.len() > INFO_SIZES {
            self.depth_infos.pop_front();
        }
        warning
    }

    pub fn left_info(&mut self, info: CameraInfo) {
        self.left = Some(info);
    }

    pub fn right_info(&mut self, info: CameraInfo) {
        self.right = Some(info);
    }

    /// Checks everything a depth image needs and builds its registration.
    pub fn prepare(
        &mut self,
        depth: Image,
        settings: &Settings,
        extrinsics: &Extrinsics,
    ) -> Result<Prepared, FrameError> {
        // The image itself first: a malformed or non-depth image is named as such, whatever else is missing.
        let view = ImageView::new(&depth).map_err(RegisterError::from)?;
        if !matches!(view.encoding, Encoding::F32 | Encoding::U16) {
            return Err(RegisterError::NotDepth(view.encoding.as_str()).into());
        }
        let size = (depth.width, depth.height);
        self.last_depth_size = Some(size);
        let missing: Vec<&str> = [
            ("ZED left camera_info", self.left.is_none()),
            ("ZED right camera_info", self.right.is_none()),
            ("depth camera_info", self.depth_infos.is_empty()),
        ]
        .into_iter()
        .filter_map(|(name, missing)| missing.then_some(name))
        .collect();
        if !missing.is_empty() {
            return Err(FrameError::MissingInfo(missing.join(", ")));
        }
        let (left, right) = (
            self.left.as_ref().expect("checked"),
            self.right.as_ref().expect("checked"),
        );
        let info = match extrinsics {
            Extrinsics::File(_, Some(k)) => CameraInfo {
                width: k.width,
                height: k.height,
                k: k.k,
                p: [0.0; 12],
                header: Header::new(Time::default(), depth.header.frame_id.clone()),
                ..Default::default()
            },
            _ => self
                .depth_infos
                .iter()
                .find(|i| (i.width, i.height) == size)
                .cloned()
                .ok_or_else(|| FrameError::NoInfoOfSize {
                    width: size.0,
                    height: size.1,
                    have: self
                        .depth_infos
                        .iter()
                        .map(|i| format!("{}×{} '{}'", i.width, i.height, i.header.frame_id))
                        .collect::<Vec<_>>()
                        .join(", "),
                })?,
        };
        let depth_to_left = match (self.refined, extrinsics) {
            (Some(t), _) => t,
            (None, Extrinsics::File(t, _)) => *t,
            (None, Extrinsics::Tf) => {
                let depth_frame = if depth.header.frame_id.is_empty() {
                    &info.header.frame_id
                } else {
                    &depth.header.frame_id
                };
                self.tf
                    .lookup(&left.header.frame_id, depth_frame, Time::default())
                    .map_err(FrameError::Tf)?
            }
        };
        let (unit, decided_unit) = match (settings.depth_unit, self.unit) {
            (DepthUnit::Auto, Some(unit)) => (unit, None),
            (DepthUnit::Auto, None) => {
                let unit = detect_unit(&depth)?.ok_or(FrameError::UndecidedUnit)?;
                self.unit = Some(unit);
                (unit, Some(unit))
            }
            (unit, _) => (unit, None),
        };
        let registration = registration_from_infos(&info, left, right, depth_to_left, settings.max_jump)?;
        Ok(Prepared {
            depth,
            registration,
            left: left.clone(),
            unit,
            decided_unit,
        })
    }
}

/// A registered depth image: its messages, the share of ZED-left it covers, and with `keep` what the
/// online check compares with the ZED.
pub struct Processed {
    pub messages: RegisteredMessages,
    /// The window of ZED-left the messages cover.
    pub window: Window,
    pub density: f64,
    pub kept: Option<Kept>,
}

/// What the online check needs of a registered depth image.
pub struct Kept {
    pub stamp: Time,
    /// The ZED-left frame the disparity is in, and the depth image's frame.
    pub zed_frame: String,
    pub depth_frame: String,
    pub registration: Registration,
    pub depth: crate::DepthMetres,
    /// The registered disparity on ZED-left (the whole frame), NaN where empty.
    pub disparity: Vec<f32>,
}

/// Registers a prepared depth image: disparity, depth and camera_info on ZED-left, stamped with the
/// depth image's stamp in the ZED-left frame; `keep` also returns the depth and the disparity.
/// `previous` is the window of the frame published before (`roi: auto` keeps it while it fits,
/// `roi::steady`).
pub fn process(
    prepared: &Prepared,
    settings: &Settings,
    keep: bool,
    previous: Option<Window>,
) -> Result<Processed, FrameError> {
    let Prepared {
        depth,
        registration,
        left,
        unit,
        ..
    } = prepared;
    let metres = depth_in_metres(depth, *unit, settings.min_depth as f32, settings.max_depth as f32)?;
    let out = registration.register(&metres, settings.mode)?;
    let header = Header::new(depth.header.stamp, left.header.frame_id.clone());
    let range = (settings.min_depth, settings.max_depth);
    let window = output_window(registration, settings.roi, range, &out.disparity, previous)?;
    let messages = to_messages(
        registration,
        &out,
        header,
        left,
        window,
        range,
        settings.invalid_value,
    );
    let density = out.density();
    let kept = keep.then(|| Kept {
        stamp: depth.header.stamp,
        zed_frame: left.header.frame_id.clone(),
        depth_frame: depth.header.frame_id.clone(),
        registration: registration.clone(),
        depth: metres,
        disparity: out.disparity,
    });
    Ok(Processed {
        messages,
        window,
        density,
        kept,
    })
}

/// The window of ZED-left a registration's outputs cover: with `roi: auto` where this frame's depth
/// pixels landed (`disparity`, the registered disparity on the whole ZED-left frame), or with none
/// where the depth camera looks over `range`, the `previous` frame's while that holds it
/// (`roi::steady`); the whole frame when the depth camera does not look into it.
pub fn output_window(
    registration: &Registration,
    roi: Roi,
    range: (f64, f64),
    disparity: &[f32],
    previous: Option<Window>,
) -> Result<Window, FrameError> {
    let zed = &registration.zed;
    let (w, h) = (zed.width as u32, zed.height as u32);
    let auto = matches!(roi, Roi::Auto)
        .then(|| {
            footprint_window(disparity, w, h)
                .or_else(|| auto_window(zed, &registration.depth_camera, &registration.mech_to_zed, range))
                .map(|needed| steady(previous, needed))
        })
        .flatten();
    roi.window(w, h, auto).map_err(FrameError::Roi)
}
