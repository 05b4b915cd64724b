//! The compact forms a recording holds by default, at the precision a viewer needs: colour as JPEG,
//! depth as 16-bit millimetres and disparity as OpenCV's 16-bit fixed point (1/16 px, the
//! `StereoSGBM` output convention), both in lossless 16-bit PNG, which rerun decodes as an
//! `EncodedDepthImage` (`meter` says how many units make one metre, or one pixel for disparities). A
//! zero is "no value" in both, as in a ROS `16UC1` depth image. `--exact` keeps the raw float and RGB
//! forms instead.

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ImageBuffer, Luma, RgbImage};

/// How the recording stores images.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    /// JPEG colour at this quality (1–100), 16-bit PNG depth and disparity.
    Compact { jpeg_quality: u8 },
    /// Raw RGB and float images, as the messages carry them.
    Exact,
}

impl Default for Precision {
    fn default() -> Self {
        Precision::Compact { jpeg_quality: 90 }
    }
}

/// Units per metre of a compact depth image (millimetres).
pub const DEPTH_UNITS_PER_M: f32 = 1000.0;
/// Units per pixel of a compact disparity image (OpenCV's fixed point: 4 fractional bits).
pub const DISPARITY_UNITS_PER_PX: f32 = 16.0;

/// A JPEG of an RGB image at `quality` (clamped to 1–100): 4:2:0 chroma, as cameras and libjpeg's
/// defaults.
pub fn jpeg(rgb: &RgbImage, quality: u8) -> anyhow::Result<Vec<u8>> {
    let (w, h) = rgb.dimensions();
    let side =
        |v: u32| u16::try_from(v).map_err(|_| anyhow::anyhow!("{v} pixels: JPEG holds at most 65535 a side"));
    let (w, h) = (side(w)?, side(h)?);
    let mut out = Vec::new();
    let mut encoder = jpeg_encoder::Encoder::new(&mut out, quality.clamp(1, 100));
    encoder.set_sampling_factor(jpeg_encoder::SamplingFactor::R_4_2_0);
    // The standard Huffman tables: with tables optimised for the image (a few % smaller), the image
    // crate's decoder (zune-jpeg 0.5, what the viewer decodes with) reads garbage (PSNR 6 dB here,
    // where libjpeg reads 31 dB).
    encoder.set_optimized_huffman_tables(false);
    encoder.encode(rgb.as_raw(), w, h, jpeg_encoder::ColorType::Rgb)?;
    Ok(out)
}

/// `values` scaled by `units` and rounded to u16; NaN, non-positive values and values beyond u16
/// become 0 (no value).
pub fn fixed_point(values: &[f32], units: f32) -> Vec<u16> {
    values
        .iter()
        .map(|&v| {
            let q = (v * units).round();
            if q >= 1.0 && q <= u16::MAX as f32 {
                q as u16
            } else {
                0
            }
        })
        .collect()
}

/// A 16-bit greyscale PNG of `values` (row-major, `width`×`height`).
pub fn png16(values: Vec<u16>, width: u32, height: u32) -> Result<Vec<u8>, image::ImageError> {
    let img: ImageBuffer<Luma<u16>, Vec<u16>> =
        ImageBuffer::from_raw(width, height, values).ok_or_else(|| {
            image::ImageError::Parameter(image::error::ParameterError::from_kind(
                image::error::ParameterErrorKind::DimensionMismatch,
            ))
        })?;
    let mut out = Vec::new();
    // Default deflate with adaptive filters: on the demo's dense disparity 20 % smaller than fast
    // deflate at 12 ms an image (best: 7 % smaller again, at 6× the time).
    let encoder = PngEncoder::new_with_quality(&mut out, CompressionType::Default, FilterType::Adaptive);
    img.write_with_encoder(encoder)?;
    Ok(out)
}

/// Peak signal-to-noise ratio (dB) of `b` against `a`, 8-bit samples; infinite when equal.
pub fn psnr(a: &[u8], b: &[u8]) -> f64 {
    assert_eq!(a.len(), b.len(), "psnr of images of different sizes");
    let mse = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| (x as f64 - y as f64).powi(2))
        .sum::<f64>()
        / a.len().max(1) as f64;
    10.0 * (255.0f64.powi(2) / mse).log10()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_point_rounds_and_marks_what_it_cannot_hold() {
        let v = [0.4321, 1.0, f32::NAN, -2.0, 0.0001, 70.0, 4095.9375];
        assert_eq!(fixed_point(&v, DEPTH_UNITS_PER_M), [432, 1000, 0, 0, 0, 0, 0]);
        assert_eq!(
            fixed_point(&v, DISPARITY_UNITS_PER_PX),
            [7, 16, 0, 0, 0, 1120, 65535]
        );
    }

    #[test]
    fn png16_is_lossless_and_smaller_than_raw_for_smooth_depth() {
        let (w, h) = (64u32, 48u32);
        let depth: Vec<f32> = (0..w * h)
            .map(|i| {
                if i % w < 8 {
                    f32::NAN
                } else {
                    0.5 + (i % w) as f32 * 1e-3 + (i / w) as f32 * 2e-4
                }
            })
            .collect();
        let mm = fixed_point(&depth, DEPTH_UNITS_PER_M);
        let png = png16(mm.clone(), w, h).unwrap();
        assert!(
            png.len() < mm.len() * 2 / 4,
            "{} bytes of {}",
            png.len(),
            mm.len() * 2
        );
        let back = image::load_from_memory(&png).unwrap().into_luma16();
        assert_eq!(back.dimensions(), (w, h));
        assert_eq!(back.into_raw(), mm, "lossless");
        assert!(png16(mm, w + 1, h).is_err(), "wrong size");
    }

    #[test]
    fn jpeg_at_ninety_keeps_a_textured_image_above_35_db() {
        // Fine texture in brightness, colour that changes slowly (as in a photograph).
        let (w, h) = (96u32, 64u32);
        let rgb = RgbImage::from_fn(w, h, |x, y| {
            let t = (x as f32 * 0.3).sin() * 40.0 + (y as f32 * 0.2).cos() * 30.0;
            let (r, g, b) = (90.0 + x as f32, 140.0 - y as f32 * 0.5, 60.0 + y as f32);
            image::Rgb([(r + t) as u8, (g + t) as u8, (b + t) as u8])
        });
        let bytes = jpeg(&rgb, 90).unwrap();
        assert!(bytes.len() < (w * h * 3) as usize / 4, "{} bytes", bytes.len());
        let back = image::load_from_memory(&bytes).unwrap().into_rgb8();
        let db = psnr(rgb.as_raw(), back.as_raw());
        assert!(db >= 35.0, "PSNR {db:.1} dB");
        assert!(psnr(rgb.as_raw(), rgb.as_raw()).is_infinite());
    }
}
