//! `stereo_msgs/DisparityImage`: a float disparity image with focal length, baseline and search range.

use serde::{Deserialize, Serialize};

use crate::image_view::{FloatImage, ImageError, ImageView};
use crate::ros_message;
use crate::sensor_msgs::{Image, RegionOfInterest};
use crate::std_msgs::Header;

/// `stereo_msgs/msg/DisparityImage`. `image` is 32FC1; depth Z = f·T/d; invalid pixels hold a value
/// below `min_disparity` (NaN, inf, or −1 are common), per the message's own convention.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DisparityImage {
    pub header: Header,
    pub image: Image,
    /// Focal length in pixels.
    pub f: f32,
    /// Baseline in world units (metres).
    pub t: f32,
    pub valid_window: RegionOfInterest,
    pub min_disparity: f32,
    pub max_disparity: f32,
    /// Smallest disparity increment the estimator resolves.
    pub delta_d: f32,
}
ros_message!(
    DisparityImage,
    "stereo_msgs/msg/DisparityImage",
    "std_msgs/Header header\nsensor_msgs/Image image\nfloat32 f\nfloat32 t\nsensor_msgs/RegionOfInterest valid_window\nfloat32 min_disparity\nfloat32 max_disparity\nfloat32 delta_d\n",
    [Header, Image, RegionOfInterest]
);

impl DisparityImage {
    /// The disparities, NaN where invalid (not finite, or below `min_disparity`: the message's
    /// convention for pixels without a disparity).
    pub fn values(&self) -> Result<FloatImage, ImageError> {
        let mut img = ImageView::new(&self.image)?.to_f32()?;
        let min = self.min_disparity;
        for d in img.iter_mut() {
            if !(d.is_finite() && *d >= min) {
                *d = f32::NAN;
            }
        }
        Ok(img)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image_view::from_f32;

    #[test]
    fn values_below_min_disparity_are_invalid() {
        let img = FloatImage::from_raw(4, 1, vec![200.0, 99.0, f32::INFINITY, -1.0]).unwrap();
        let msg = DisparityImage {
            image: from_f32(Header::default(), &img),
            min_disparity: 100.0,
            ..Default::default()
        };
        let v = msg.values().unwrap();
        assert_eq!(v.as_raw()[0], 200.0);
        assert!(v.as_raw()[1..].iter().all(|d| d.is_nan()));
        let mut wrong = msg.clone();
        wrong.image.encoding = "mono8".into();
        assert!(wrong.values().is_err());
    }
}
