//! Stereo matching for rectified pairs: block matching (BM) and semi-global matching (SGM) with
//! OpenCV's costs and parameters — plain functions over images.

pub mod bm;
pub mod cost;
pub mod messages;
pub mod sgm;
pub mod window;

/// A disparity map, row-major; NaN where no disparity was found.
#[derive(Debug, Clone, PartialEq)]
pub struct DisparityMap {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl DisparityMap {
    /// Share of pixels with a disparity.
    pub fn density(&self) -> f64 {
        self.data.iter().filter(|d| d.is_finite()).count() as f64 / self.data.len().max(1) as f64
    }
}

/// The disparities searched: `min_disparity ..= min_disparity + num_disparities − 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    pub min_disparity: i32,
    pub num_disparities: usize,
}

/// Why a pair cannot be matched.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StereoError {
    #[error("left image is {lw}×{lh} but right is {rw}×{rh}: a rectified pair has one size")]
    SizeMismatch { lw: u32, lh: u32, rw: u32, rh: u32 },
    #[error("num_disparities must be ≥ 2, got {0}")]
    Window(usize),
    #[error("block_size must be odd and ≥ 1, got {0}")]
    BlockSize(usize),
}
