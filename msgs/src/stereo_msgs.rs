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

/// What a DisparityImage says about its values besides the pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisparityMeta {
    pub f: f32,
    pub t: f32,
    pub min_disparity: f32,
    pub max_disparity: f32,
    pub delta_d: f32,
}

/// The smallest window holding every finite value of a row-major `width`-wide map (zero when none).
pub fn valid_window(width: usize, map: &[f32]) -> RegionOfInterest {
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (k, d) in map.iter().enumerate() {
        if d.is_finite() {
            let (x, y) = (k % width, k / width);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        }
    }
    if x0 == usize::MAX {
        return RegionOfInterest::default();
    }
    RegionOfInterest {
        x_offset: x0 as u32,
        y_offset: y0 as u32,
        width: (x1 - x0 + 1) as u32,
        height: (y1 - y0 + 1) as u32,
        do_rectify: false,
    }
}

impl DisparityImage {
    /// The message of a `width`×`height` map with NaN where there is no disparity: 32FC1 holding
    /// `invalid` (below `min_disparity`, the message's convention) there, and the valid window.
    pub fn from_map(
        header: Header,
        width: usize,
        height: usize,
        map: &[f32],
        invalid: f32,
        meta: DisparityMeta,
    ) -> Self {
        let values: Vec<f32> = map
            .iter()
            .map(|d| if d.is_finite() { *d } else { invalid })
            .collect();
        let image = FloatImage::from_raw(width as u32, height as u32, values)
            .expect("a map of width × height values");
        DisparityImage {
            header: header.clone(),
            image: crate::image_view::from_f32(header, &image),
            f: meta.f,
            t: meta.t,
            valid_window: valid_window(width, map),
            min_disparity: meta.min_disparity,
            max_disparity: meta.max_disparity,
            delta_d: meta.delta_d,
        }
    }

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
    fn from_map_marks_invalid_pixels_and_the_valid_window() {
        let nan = f32::NAN;
        let map = [nan, nan, nan, nan, nan, 200.0, 210.0, nan, nan, nan, 205.0, nan];
        let meta = DisparityMeta {
            f: 1384.4,
            t: 0.12,
            min_disparity: 176.0,
            max_disparity: 271.0,
            delta_d: 0.0625,
        };
        let m = DisparityImage::from_map(Header::default(), 4, 3, &map, -1.0, meta);
        assert_eq!(
            (
                m.valid_window.x_offset,
                m.valid_window.y_offset,
                m.valid_window.width,
                m.valid_window.height
            ),
            (1, 1, 2, 2)
        );
        let v = m.values().unwrap();
        assert_eq!(v.as_raw()[5], 200.0);
        assert!(v.as_raw()[0].is_nan(), "−1 is below min_disparity");
        assert_eq!(&m.image.data[..4], &(-1.0f32).to_le_bytes());
        assert_eq!(valid_window(4, &[nan; 8]), RegionOfInterest::default());
    }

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
