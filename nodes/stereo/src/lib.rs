//! Stereo matching for rectified pairs: block matching (BM) and semi-global matching (SGM) with
//! OpenCV's costs and parameters, and GwcNet from ONNX — plain functions over images, and the matcher
//! settings shared by the node and the CLI (`matcher`).

pub mod bm;
pub mod cost;
pub mod dense;
pub mod gwcnet;
pub mod matcher;
pub mod messages;
pub mod params;
pub mod region;
pub mod sgm;
mod simd;
pub use simd::Avx2;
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

/// Which columns SGM matches at the image's left border.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Borders {
    /// OpenCV StereoSGBM's: only x ≥ min + D, where every disparity of the window has a right pixel
    /// (bit-identical to OpenCV).
    #[default]
    OpenCv,
    /// Every x ≥ min, over the disparities of the window that are feasible there (d ≤ x): the left
    /// border columns the right camera sees are matched too.
    Full,
}

impl std::str::FromStr for Borders {
    type Err = StereoError;

    fn from_str(name: &str) -> Result<Self, StereoError> {
        match name {
            "opencv" => Ok(Borders::OpenCv),
            "full" => Ok(Borders::Full),
            other => Err(StereoError::Borders(other.to_string())),
        }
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
    #[error("BM block_size {block_size} with pre_filter_cap {pre_filter_cap}: block sums would overflow 16 bits (block² · 2 · cap must stay below 65536)")]
    BlockTooLarge { block_size: usize, pre_filter_cap: i32 },
    #[error("SGM block_size {block_size} with the {cost} cost (pre_filter_cap {pre_filter_cap}): block sums would overflow 16 bits; the largest block for these settings is {largest}")]
    SgmBlockTooLarge {
        block_size: usize,
        cost: &'static str,
        pre_filter_cap: i32,
        largest: usize,
    },
    #[error("a {w}×{h} image has no pixels to match")]
    Empty { w: u32, h: u32 },
    #[error("pre_filter_cap must be in 1..=63 (OpenCV's range), got {0}")]
    PreFilterCap(i32),
    #[error("cost '{0}' is not a matching cost: expected bt (Birchfield–Tomasi, OpenCV's) or census")]
    Cost(String),
    #[error(
        "borders '{0}': expected full (every column from min_disparity on) or opencv (OpenCV's columns)"
    )]
    Borders(String),
    #[error("SGM aggregates over 3, 4, 5 or 8 paths, not {0}")]
    Paths(u8),
}

/// A linear congruential generator for test inputs: `next` steps it and returns its state.
#[cfg(test)]
pub(crate) struct TestRng(pub u64);

#[cfg(test)]
impl TestRng {
    pub fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0
    }
}

/// Checks a pair and matcher settings; returns width, height and the number of disparities.
/// `cap` when it is in OpenCV's range of pre_filter_cap, 1..=63.
pub(crate) fn check_pre_filter_cap(cap: i32) -> Result<i32, StereoError> {
    if (1..=63).contains(&cap) {
        Ok(cap)
    } else {
        Err(StereoError::PreFilterCap(cap))
    }
}

/// Whether sums of `block`² pixel costs of at most `max_pixel` each fit the u16 block sums both
/// matchers keep; if not, the largest odd block whose sums do (1 at least).
pub(crate) fn block_sums_fit(block: usize, max_pixel: u32) -> Result<(), usize> {
    let fits = |b: u64| b * b * max_pixel as u64 <= u16::MAX as u64;
    if fits(block as u64) {
        return Ok(());
    }
    Err((1..=block as u64)
        .rev()
        .find(|b| b % 2 == 1 && fits(*b))
        .unwrap_or(1) as usize)
}

pub(crate) fn check_inputs(
    left: &image::RgbImage,
    right: &image::RgbImage,
    window: Window,
    block_size: usize,
) -> Result<(usize, usize, usize), StereoError> {
    if left.dimensions() != right.dimensions() {
        return Err(StereoError::SizeMismatch {
            lw: left.width(),
            lh: left.height(),
            rw: right.width(),
            rh: right.height(),
        });
    }
    if left.width() == 0 || left.height() == 0 {
        return Err(StereoError::Empty {
            w: left.width(),
            h: left.height(),
        });
    }
    if window.num_disparities < 2 {
        return Err(StereoError::Window(window.num_disparities));
    }
    if block_size.is_multiple_of(2) {
        return Err(StereoError::BlockSize(block_size));
    }
    Ok((
        left.width() as usize,
        left.height() as usize,
        window.num_disparities,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_inputs_are_named() {
        let (a, b) = (image::RgbImage::new(8, 4), image::RgbImage::new(8, 5));
        let window = Window {
            min_disparity: 0,
            num_disparities: 4,
        };
        let err = check_inputs(&a, &b, window, 3).unwrap_err();
        assert!(err.to_string().contains("8×4 but right is 8×5"), "{err}");
        assert_eq!(
            check_inputs(
                &a,
                &a,
                Window {
                    num_disparities: 1,
                    ..window
                },
                3
            )
            .unwrap_err(),
            StereoError::Window(1)
        );
        assert_eq!(
            check_inputs(&a, &a, window, 4).unwrap_err(),
            StereoError::BlockSize(4)
        );
        assert_eq!(check_inputs(&a, &a, window, 3).unwrap(), (8, 4, 4));
        assert!(sgm::compute(&a, &b, window, &sgm::SgmParams::default()).is_err());
        assert!(bm::compute(
            &a,
            &a,
            window,
            &bm::BmParams {
                block_size: 2,
                ..Default::default()
            }
        )
        .is_err());
    }
}
