//! Between messages and matchers: rectified pairs from sensor_msgs/Image (rgb8, bgr8, bgra8, mono8 …)
//! checked against each other and their camera_infos, and the published DisparityImage.

use plantstereo_msgs::camera_model::{CameraError, StereoCamera};
use plantstereo_msgs::image_view::{ImageError, ImageView};
use plantstereo_msgs::roi::Window as Region;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::std_msgs::Header;
use plantstereo_msgs::stereo_msgs::{DisparityImage, DisparityMeta};

use crate::{DisparityMap, Window};

/// Why a pair of messages cannot be matched.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PairError {
    #[error("left image: {0}")]
    Left(ImageError),
    #[error("right image: {0}")]
    Right(ImageError),
    #[error("left image is {lw}×{lh} but right is {rw}×{rh}")]
    SizeMismatch {
        lw: usize,
        lh: usize,
        rw: usize,
        rh: usize,
    },
    #[error("images are {iw}×{ih} but the camera_infos say {cw}×{ch}")]
    InfoMismatch { iw: usize, ih: usize, cw: u32, ch: u32 },
    #[error("camera_info: {0}")]
    Camera(#[from] CameraError),
    #[error("parameter roi: {0} (the ZED-left frame)")]
    Region(plantstereo_msgs::roi::WindowError),
}

/// The `region` of a validated pair, and the rig's camera_infos for it (image_proc's crop convention).
pub fn crop_pair(
    (left, right): (&image::RgbImage, &image::RgbImage),
    (left_info, right_info): (&CameraInfo, &CameraInfo),
    region: Region,
) -> Result<(image::RgbImage, image::RgbImage, StereoCamera, CameraInfo), PairError> {
    let crop = |info: &CameraInfo| region.crop_info(info).map_err(PairError::Region);
    let (li, ri) = (crop(left_info)?, crop(right_info)?);
    let rig = StereoCamera::from_camera_infos(&li, &ri)?;
    Ok((region.cut(left), region.cut(right), rig, li))
}

/// Validated RGB pair and the rig.
pub fn pair_from_messages(
    left: &Image,
    right: &Image,
    left_info: &CameraInfo,
    right_info: &CameraInfo,
) -> Result<(image::RgbImage, image::RgbImage, StereoCamera), PairError> {
    let lv = ImageView::new(left).map_err(PairError::Left)?;
    let rv = ImageView::new(right).map_err(PairError::Right)?;
    if (lv.width, lv.height) != (rv.width, rv.height) {
        return Err(PairError::SizeMismatch {
            lw: lv.width,
            lh: lv.height,
            rw: rv.width,
            rh: rv.height,
        });
    }
    let rig = StereoCamera::from_camera_infos(left_info, right_info)?;
    if (lv.width as u32, lv.height as u32) != (rig.left.width, rig.left.height) {
        return Err(PairError::InfoMismatch {
            iw: lv.width,
            ih: lv.height,
            cw: rig.left.width,
            ch: rig.left.height,
        });
    }
    Ok((
        lv.to_rgb8().map_err(PairError::Left)?,
        rv.to_rgb8().map_err(PairError::Right)?,
        rig,
    ))
}

/// The DisparityImage: 32FC1 with `invalid` (below min_disparity) where nothing was found, f and T from
/// the rig, the searched range, 1/16 px resolution, and the valid window.
pub fn to_message(
    map: &DisparityMap,
    header: Header,
    rig: &StereoCamera,
    window: Window,
    invalid: f32,
) -> DisparityImage {
    DisparityImage::from_map(
        header,
        map.width,
        map.height,
        &map.data,
        invalid,
        DisparityMeta {
            f: rig.focal() as f32,
            t: rig.baseline() as f32,
            min_disparity: window.min_disparity as f32,
            max_disparity: (window.min_disparity + window.num_disparities as i32 - 1) as f32,
            delta_d: 1.0 / 16.0,
        },
    )
}
