//! Between messages and the registration: a [`Registration`] from the cameras' camera_infos, and the
//! published DisparityImage, registered depth and its camera_info.

use nalgebra::Isometry3;
use plantstereo_msgs::camera_model::{CameraError, PinholeCamera, StereoCamera};
use plantstereo_msgs::image_view::{from_f32, FloatImage};
use plantstereo_msgs::roi::Window;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::std_msgs::Header;
use plantstereo_msgs::stereo_msgs::{DisparityImage, DisparityMeta};

use crate::register::{Pinhole, Registered, Registration};

/// A registration for these camera_infos: the depth camera's K (its P when rectified), the ZED-left
/// rectified projection, and f, B from the right camera's P (Tx = −f·B).
pub fn registration_from_infos(
    depth: &CameraInfo,
    left: &CameraInfo,
    right: &CameraInfo,
    mech_to_zed: Isometry3<f64>,
    max_jump: f64,
) -> Result<Registration, CameraError> {
    let depth_camera = PinholeCamera::from_camera_info(depth)?;
    let stereo = StereoCamera::from_camera_infos(left, right)?;
    Ok(Registration::new(
        Pinhole::from(&depth_camera),
        Pinhole::from(&stereo.left),
        mech_to_zed,
        stereo.focal(),
        stereo.baseline(),
        max_jump,
    ))
}

/// The outputs of one registered frame.
pub struct RegisteredMessages {
    pub disparity: DisparityImage,
    pub depth: Image,
    pub camera_info: CameraInfo,
}

/// Builds the messages: disparity 32FC1 with `invalid` where nothing registered (below min_disparity, as
/// the message defines), min/max disparity from the depth range, the valid window; depth 32FC1 metres
/// (NaN invalid, REP 118) in the ZED-left frame with ZED-left's camera_info. All three cover `window` of
/// the ZED-left frame, as image_proc publishes a crop ([`plantstereo_msgs::roi`]).
pub fn to_messages(
    reg: &Registration,
    out: &Registered,
    header: Header,
    left_info: &CameraInfo,
    window: Window,
    depth_range: (f64, f64),
    invalid: f32,
) -> RegisteredMessages {
    let (w, h) = (window.width, window.height);
    let fb = reg.focal * reg.baseline;
    let min_disparity = (fb / depth_range.1) as f32;
    let max_disparity = (fb / depth_range.0) as f32;
    let crop = |data: &[f32]| window.crop(data, out.width, 1);
    let depth = FloatImage::from_raw(w, h, crop(&out.depth)).expect("the window's size");
    // The window fits the frame (checked when chosen), and left_info is the frame's camera_info.
    let mut camera_info = window.crop_info(left_info).unwrap_or_else(|_| left_info.clone());
    camera_info.header = header.clone();
    RegisteredMessages {
        disparity: DisparityImage::from_map(
            header.clone(),
            w as usize,
            h as usize,
            &crop(&out.disparity),
            invalid,
            DisparityMeta {
                f: reg.focal as f32,
                t: reg.baseline as f32,
                min_disparity,
                max_disparity,
                // Float output from depth with sub-millimetre noise: resolution well below a pixel.
                delta_d: 1.0 / 64.0,
            },
        ),
        depth: from_f32(header, &depth),
        camera_info,
    }
}
