//! Disparity + left image → 3-D points in the ZED-left optical frame (REP 103: x right, y down,
//! z forward) with Z = f·B/d, keeping valid disparities within a depth range.

use image::RgbImage;
use serde::{Deserialize, Serialize};

/// The rectified pair's geometry: the left camera's pinhole and the baseline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StereoGeometry {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Metres between the optical centres.
    pub baseline: f64,
}

/// Which points are kept.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CloudParams {
    /// Depth range kept (m).
    pub min_depth: f64,
    pub max_depth: f64,
}

impl Default for CloudParams {
    fn default() -> Self {
        CloudParams {
            min_depth: 0.3,
            max_depth: 1.0,
        }
    }
}

/// Points of one frame, structure of arrays; `pixel` is the row-major index each point came from.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Cloud {
    pub width: usize,
    pub height: usize,
    pub xyz: Vec<[f32; 3]>,
    pub rgb: Vec<[u8; 3]>,
    pub pixel: Vec<u32>,
}

impl Cloud {
    pub fn len(&self) -> usize {
        self.xyz.len()
    }

    pub fn is_empty(&self) -> bool {
        self.xyz.is_empty()
    }

    /// The points at `indices`, in that order, on the same pixel grid.
    pub fn select(&self, indices: &[usize]) -> Cloud {
        Cloud {
            width: self.width,
            height: self.height,
            xyz: indices.iter().map(|&i| self.xyz[i]).collect(),
            rgb: indices.iter().map(|&i| self.rgb[i]).collect(),
            pixel: indices.iter().map(|&i| self.pixel[i]).collect(),
        }
    }
}

/// Why a cloud cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CloudError {
    #[error("disparity is {dw}×{dh} but the image is {iw}×{ih}: they must come from the same camera")]
    SizeMismatch { dw: usize, dh: usize, iw: u32, ih: u32 },
    #[error("disparity has {len} values, expected {w}×{h} = {}", w * h)]
    Length { len: usize, w: usize, h: usize },
    #[error("camera geometry: {0} must be finite and non-zero")]
    Geometry(&'static str),
    #[error("disparity is {w}×{h}: an image without pixels has no cloud")]
    Empty { w: usize, h: usize },
}

impl StereoGeometry {
    /// The geometry of a rectified pair: its left camera's intrinsics and the baseline (m).
    pub fn of_pair(left: &plantstereo_msgs::camera_model::Pinhole, baseline: f64) -> Self {
        StereoGeometry {
            fx: left.fx,
            fy: left.fy,
            cx: left.cx,
            cy: left.cy,
            baseline,
        }
    }

    fn check(&self) -> Result<(), CloudError> {
        for (name, v) in [("fx", self.fx), ("fy", self.fy), ("baseline", self.baseline)] {
            if !v.is_finite() || v == 0.0 {
                return Err(CloudError::Geometry(name));
            }
        }
        if !self.cx.is_finite() || !self.cy.is_finite() {
            return Err(CloudError::Geometry("cx, cy"));
        }
        Ok(())
    }
}

/// The points of every pixel with a finite positive disparity whose depth lies in the range.
pub fn points_from_disparity(
    disparity: &[f32],
    width: usize,
    height: usize,
    image: &RgbImage,
    geometry: &StereoGeometry,
    params: &CloudParams,
) -> Result<Cloud, CloudError> {
    if (image.width() as usize, image.height() as usize) != (width, height) {
        return Err(CloudError::SizeMismatch {
            dw: width,
            dh: height,
            iw: image.width(),
            ih: image.height(),
        });
    }
    if width == 0 || height == 0 {
        return Err(CloudError::Empty { w: width, h: height });
    }
    if width.checked_mul(height) != Some(disparity.len()) {
        return Err(CloudError::Length {
            len: disparity.len(),
            w: width,
            h: height,
        });
    }
    geometry.check()?;
    let fb = (geometry.fx * geometry.baseline.abs()) as f32;
    // Disparities giving depths in range: fb / max ≤ d ≤ fb / min.
    let (d_min, d_max) = (
        (fb / params.max_depth as f32).max(f32::MIN_POSITIVE),
        fb / params.min_depth as f32,
    );
    let column: Vec<f32> = (0..width)
        .map(|u| ((u as f64 - geometry.cx) / geometry.fx) as f32)
        .collect();
    let valid = disparity.iter().filter(|d| (d_min..=d_max).contains(*d)).count();
    let mut cloud = Cloud {
        width,
        height,
        xyz: Vec::with_capacity(valid),
        rgb: Vec::with_capacity(valid),
        pixel: Vec::with_capacity(valid),
    };
    let raw = image.as_raw();
    for (v, row) in disparity.chunks_exact(width).enumerate() {
        let row_factor = ((v as f64 - geometry.cy) / geometry.fy) as f32;
        for (u, &d) in row.iter().enumerate() {
            // NaN fails the range test too.
            if !(d_min..=d_max).contains(&d) {
                continue;
            }
            let z = fb / d;
            let i = v * width + u;
            cloud.xyz.push([column[u] * z, row_factor * z, z]);
            cloud.rgb.push([raw[i * 3], raw[i * 3 + 1], raw[i * 3 + 2]]);
            cloud.pixel.push(i as u32);
        }
    }
    Ok(cloud)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn back_projects_with_z_equal_f_b_over_d() {
        let g = StereoGeometry {
            fx: 1000.0,
            fy: 1000.0,
            cx: 2.0,
            cy: 1.0,
            baseline: 0.12,
        };
        let image = RgbImage::from_pixel(4, 2, image::Rgb([10, 200, 30]));
        // 240 px → 0.5 m; NaN, 0 and 60 px (2 m, out of range) are dropped.
        let d = [240.0, f32::NAN, 0.0, 60.0, 240.0, 240.0, -3.0, 240.0];
        let c = points_from_disparity(&d, 4, 2, &image, &g, &CloudParams::default()).unwrap();
        assert_eq!(c.pixel, vec![0, 4, 5, 7]);
        assert_eq!(c.xyz[0], [-0.001, -0.0005, 0.5]);
        assert_eq!(c.xyz[3], [0.0005, 0.0, 0.5]);
        assert_eq!(c.rgb[1], [10, 200, 30]);
        let bad = StereoGeometry { baseline: 0.0, ..g };
        let err = points_from_disparity(&d, 4, 2, &image, &bad, &CloudParams::default()).unwrap_err();
        assert_eq!(
            err.to_string(),
            "camera geometry: baseline must be finite and non-zero"
        );
        let err = points_from_disparity(&d, 8, 1, &image, &g, &CloudParams::default()).unwrap_err();
        assert!(
            err.to_string().contains("disparity is 8×1 but the image is 4×2"),
            "{err}"
        );
    }

    #[test]
    fn an_image_without_pixels_is_an_error() {
        // Found by fuzzing (fuzz/ cdr_disparity_image): a 0×5 disparity panicked in `chunks_exact(0)`.
        let g = StereoGeometry {
            fx: 1000.0,
            fy: 1000.0,
            cx: 0.0,
            cy: 2.0,
            baseline: 0.12,
        };
        for (w, h) in [(0, 5), (5, 0), (0, 0)] {
            let image = RgbImage::new(w, h);
            let err = points_from_disparity(&[], w as usize, h as usize, &image, &g, &CloudParams::default())
                .unwrap_err();
            assert_eq!(
                err,
                CloudError::Empty {
                    w: w as usize,
                    h: h as usize
                }
            );
            assert_eq!(
                err.to_string(),
                format!("disparity is {w}×{h}: an image without pixels has no cloud")
            );
        }
    }
}
