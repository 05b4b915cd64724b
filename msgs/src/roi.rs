//! A window of a camera's full image (a region of interest), as image_proc publishes a crop: the cropped
//! image, and a camera_info that keeps the full image's size, K and P and names the window in `roi`
//! (offsets and size in full-image pixels, `do_rectify` true; image_proc `crop_decimate.cpp`).
//! image_geometry's `PinholeCameraModel` (C++ `pinhole_camera_model.cpp`, Python `cameramodels.py`)
//! reads such a camera_info as the camera of the cropped image, principal point moved by the offsets;
//! [`crate::camera_model::PinholeCamera::from_camera_info`] does the same.

use crate::sensor_msgs::{CameraInfo, RegionOfInterest};

/// Why a window does not fit its image.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WindowError {
    #[error("window {window} is empty (expected a width and height of at least 1 px)")]
    Empty { window: Window },
    #[error("window {window} reaches beyond the {width}×{height} image")]
    Outside { window: Window, width: u32, height: u32 },
}

/// A rectangle of an image in its pixels: columns `x..x + width`, rows `y..y + height`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Window {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

impl std::fmt::Display for Window {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "[{}, {}, {}, {}] (x, y, width, height)",
            self.x, self.y, self.width, self.height
        )
    }
}

impl Window {
    /// The whole of a `width`×`height` image.
    pub fn full(width: u32, height: u32) -> Self {
        Window {
            x: 0,
            y: 0,
            width,
            height,
        }
    }

    /// Pixels in the window.
    pub fn area(&self) -> u64 {
        self.width as u64 * self.height as u64
    }

    /// Whether the window is the whole `width`×`height` image.
    pub fn is_full(&self, width: u32, height: u32) -> bool {
        *self == Window::full(width, height)
    }

    /// Checks the window is non-empty and inside a `width`×`height` image.
    pub fn check(self, width: u32, height: u32) -> Result<Self, WindowError> {
        if self.width == 0 || self.height == 0 {
            return Err(WindowError::Empty { window: self });
        }
        let fits =
            |offset: u32, size: u32, limit: u32| offset.checked_add(size).is_some_and(|end| end <= limit);
        if !(fits(self.x, self.width, width) && fits(self.y, self.height, height)) {
            return Err(WindowError::Outside {
                window: self,
                width,
                height,
            });
        }
        Ok(self)
    }

    /// The window a camera_info's `roi` names in its full image: all zeros is the whole image (the
    /// convention of image_geometry and of every driver that publishes no ROI).
    pub fn of_info(info: &CameraInfo) -> Result<Self, WindowError> {
        let roi = info.roi;
        if (roi.x_offset, roi.y_offset, roi.width, roi.height) == (0, 0, 0, 0) {
            return Ok(Window::full(info.width, info.height));
        }
        Window {
            x: roi.x_offset,
            y: roi.y_offset,
            width: roi.width,
            height: roi.height,
        }
        .check(info.width, info.height)
    }

    /// The camera_info of this window of `info`'s image, as image_proc's crop publishes it: the full
    /// image's size, K, P, D and R, with `roi` set to the window (in full-image pixels) and `do_rectify`
    /// true when it is not the whole image. The window is in the pixels of `info`'s own image, so a crop
    /// of a crop adds the offsets.
    pub fn crop_info(&self, info: &CameraInfo) -> Result<CameraInfo, WindowError> {
        let current = Window::of_info(info)?;
        let inner = self.check(current.width, current.height)?;
        let mut out = info.clone();
        let whole = Window {
            x: current.x + inner.x,
            y: current.y + inner.y,
            ..inner
        };
        out.roi = if whole.is_full(info.width, info.height) {
            RegionOfInterest {
                do_rectify: info.roi.do_rectify,
                ..Default::default()
            }
        } else {
            RegionOfInterest {
                x_offset: whole.x,
                y_offset: whole.y,
                width: whole.width,
                height: whole.height,
                do_rectify: true,
            }
        };
        Ok(out)
    }

    /// The rows of this window of a row-major image of `width` columns and `channels` values a pixel.
    pub fn crop<T: Copy>(&self, data: &[T], width: usize, channels: usize) -> Vec<T> {
        let (x, w) = (self.x as usize * channels, self.width as usize * channels);
        let row = width * channels;
        (self.y as usize..(self.y + self.height) as usize)
            .flat_map(|r| data[r * row + x..r * row + x + w].iter().copied())
            .collect()
    }

    /// This window of an image (the window must lie inside it: [`Self::check`]).
    pub fn cut<P: image::Pixel + 'static>(
        &self,
        image: &image::ImageBuffer<P, Vec<P::Subpixel>>,
    ) -> image::ImageBuffer<P, Vec<P::Subpixel>> {
        image::imageops::crop_imm(image, self.x, self.y, self.width, self.height).to_image()
    }

    /// The inverse of [`Self::crop`] for one value a pixel: a `width`×`height` frame holding `values`
    /// (this window's, row-major) in the window and `fill` elsewhere; `None` when `values` is not the
    /// window's size or the window does not fit the frame.
    pub fn place<T: Copy>(&self, values: &[T], width: usize, height: usize, fill: T) -> Option<Vec<T>> {
        let (x, y, w, h) = (
            self.x as usize,
            self.y as usize,
            self.width as usize,
            self.height as usize,
        );
        if w == 0 || values.len() != w * h || x + w > width || y + h > height {
            return None;
        }
        let mut out = vec![fill; width * height];
        for (row, src) in values.chunks_exact(w).enumerate() {
            let start = (y + row) * width + x;
            out[start..start + w].copy_from_slice(src);
        }
        Some(out)
    }

    /// The smallest window holding both.
    pub fn union(&self, other: &Window) -> Window {
        let (x, y) = (self.x.min(other.x), self.y.min(other.y));
        let right = (self.x + self.width).max(other.x + other.width);
        let bottom = (self.y + self.height).max(other.y + other.height);
        Window {
            x,
            y,
            width: right - x,
            height: bottom - y,
        }
    }

    /// Where both overlap, if anywhere.
    pub fn intersection(&self, other: &Window) -> Option<Window> {
        let (x, y) = (self.x.max(other.x), self.y.max(other.y));
        let right = (self.x + self.width).min(other.x + other.width);
        let bottom = (self.y + self.height).min(other.y + other.height);
        (right > x && bottom > y).then_some(Window {
            x,
            y,
            width: right - x,
            height: bottom - y,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(width: u32, height: u32) -> CameraInfo {
        CameraInfo {
            width,
            height,
            k: [700.0, 0.0, 550.0, 0.0, 700.0, 310.0, 0.0, 0.0, 1.0],
            p: [700.0, 0.0, 550.0, 0.0, 0.0, 700.0, 310.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            ..Default::default()
        }
    }

    #[test]
    fn a_zero_roi_is_the_whole_image() {
        assert_eq!(Window::of_info(&info(1104, 621)), Ok(Window::full(1104, 621)));
    }

    #[test]
    fn crops_follow_image_proc() {
        let full = info(1104, 621);
        let w = Window {
            x: 100,
            y: 40,
            width: 512,
            height: 300,
        };
        let cropped = w.crop_info(&full).unwrap();
        // Size, K and P stay the full image's; roi names the window; do_rectify set.
        assert_eq!(
            (cropped.width, cropped.height, cropped.k, cropped.p),
            (1104, 621, full.k, full.p)
        );
        assert_eq!(
            cropped.roi,
            RegionOfInterest {
                x_offset: 100,
                y_offset: 40,
                height: 300,
                width: 512,
                do_rectify: true
            }
        );
        assert_eq!(Window::of_info(&cropped), Ok(w));
        // A crop of the crop adds the offsets; the whole of it is the crop itself.
        let inner = Window {
            x: 10,
            y: 5,
            width: 20,
            height: 30,
        };
        let twice = Window::of_info(&inner.crop_info(&cropped).unwrap()).unwrap();
        assert_eq!((twice.x, twice.y, twice.width, twice.height), (110, 45, 20, 30));
        let same = Window::full(512, 300).crop_info(&cropped).unwrap();
        assert_eq!(same.roi, cropped.roi);
        // The full window is no ROI at all.
        assert_eq!(
            Window::full(1104, 621).crop_info(&full).unwrap().roi,
            RegionOfInterest::default()
        );
    }

    #[test]
    fn bad_windows_are_named() {
        let full = info(100, 50);
        let outside = Window {
            x: 90,
            y: 0,
            width: 20,
            height: 10,
        };
        let err = outside.crop_info(&full).unwrap_err();
        assert_eq!(
            err.to_string(),
            "window [90, 0, 20, 10] (x, y, width, height) reaches beyond the 100×50 image"
        );
        let empty = Window { width: 0, ..outside };
        assert!(matches!(empty.check(100, 50), Err(WindowError::Empty { .. })));
        let overflow = Window {
            x: u32::MAX,
            y: 0,
            width: 2,
            height: 1,
        };
        assert!(matches!(
            overflow.check(100, 50),
            Err(WindowError::Outside { .. })
        ));
        let mut bad = full.clone();
        bad.roi = RegionOfInterest {
            x_offset: 60,
            y_offset: 0,
            width: 50,
            height: 50,
            do_rectify: true,
        };
        assert!(Window::of_info(&bad).is_err());
    }

    #[test]
    fn crop_copies_the_window_rows() {
        // A 5×3 image with 2 channels, value = 10·row + column (both channels).
        let data: Vec<u16> = (0..3)
            .flat_map(|r| (0..5).flat_map(move |c| [10 * r + c; 2]))
            .collect();
        let w = Window {
            x: 1,
            y: 1,
            width: 3,
            height: 2,
        };
        assert_eq!(
            w.crop(&data, 5, 2),
            vec![11, 11, 12, 12, 13, 13, 21, 21, 22, 22, 23, 23]
        );
        let image = image::GrayImage::from_fn(5, 3, |c, r| image::Luma([(10 * r + c) as u8]));
        assert_eq!(w.cut(&image).into_raw(), vec![11, 12, 13, 21, 22, 23]);
    }

    #[test]
    fn place_puts_the_window_back_in_its_frame() {
        let w = Window {
            x: 3,
            y: 1,
            width: 2,
            height: 2,
        };
        assert_eq!(
            w.place(&[1, 2, 3, 4], 6, 4, 0).unwrap(),
            vec![0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 2, 0, 0, 0, 0, 3, 4, 0, 0, 0, 0, 0, 0, 0]
        );
        assert_eq!(w.place(&[1, 2, 3], 6, 4, 0), None, "not the window's size");
        assert_eq!(w.place(&[1, 2, 3, 4], 4, 4, 0), None, "does not fit the frame");
        let data: Vec<u8> = (0..24).collect();
        assert_eq!(
            w.crop(&w.place(&[1, 2, 3, 4], 6, 4, 0).unwrap(), 6, 1),
            vec![1, 2, 3, 4]
        );
        assert_eq!(w.crop(&data, 6, 1).len(), 4);
    }

    #[test]
    fn union_and_intersection() {
        let a = Window {
            x: 0,
            y: 0,
            width: 10,
            height: 10,
        };
        let b = Window {
            x: 5,
            y: 8,
            width: 10,
            height: 10,
        };
        assert_eq!(
            a.union(&b),
            Window {
                x: 0,
                y: 0,
                width: 15,
                height: 18
            }
        );
        assert_eq!(
            a.intersection(&b),
            Some(Window {
                x: 5,
                y: 8,
                width: 5,
                height: 2
            })
        );
        let far = Window { x: 20, ..b };
        assert_eq!(a.intersection(&far), None);
    }
}
