//! Integer disparity PNG files — PlantStereo's `disp` format: disparity rounded to whole pixels, 8-bit
//! when every value fits, else 16-bit (plant tops reach ~260 px); 0 = invalid.

use std::path::Path;

use anyhow::Context;
use image::{GrayImage, ImageBuffer, Luma};

/// Writes `disparity` (row-major, `width`×`height`; NaN and negatives become 0) rounded to a PNG.
pub fn write(path: &Path, width: u32, height: u32, disparity: &[f32]) -> anyhow::Result<()> {
    anyhow::ensure!(
        disparity.len() == width as usize * height as usize,
        "{}: {} values for a {width}×{height} image",
        path.display(),
        disparity.len()
    );
    let rounded: Vec<u16> = disparity
        .iter()
        .map(|d| {
            if d.is_finite() {
                d.round().clamp(0.0, 65535.0) as u16
            } else {
                0
            }
        })
        .collect();
    let saved = if rounded.iter().all(|&d| d <= 255) {
        GrayImage::from_raw(width, height, rounded.iter().map(|&d| d as u8).collect())
            .expect("size checked")
            .save(path)
    } else {
        ImageBuffer::<Luma<u16>, _>::from_raw(width, height, rounded)
            .expect("size checked")
            .save(path)
    };
    saved.with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eight_bit_when_it_fits_sixteen_when_not() {
        let dir = std::env::temp_dir().join(format!("plantstereo-integer-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (small, large) = (dir.join("small.png"), dir.join("large.png"));
        write(&small, 2, 2, &[0.4, 10.6, f32::NAN, 255.0]).unwrap();
        write(&large, 2, 1, &[259.5, 3.0]).unwrap();
        let a = image::open(&small).unwrap();
        assert_eq!(a.color(), image::ColorType::L8);
        assert_eq!(a.to_luma8().into_raw(), [0, 11, 0, 255]);
        let b = image::open(&large).unwrap();
        assert_eq!(b.color(), image::ColorType::L16);
        assert_eq!(b.to_luma16().into_raw(), [260, 3]);
        assert!(write(&small, 3, 3, &[1.0])
            .unwrap_err()
            .to_string()
            .contains("1 values for a 3×3"));
        std::fs::remove_dir_all(dir).unwrap();
    }
}
