//! Float32 single-channel TIFF files — PlantStereo's `disp_high_acc` format, and how every tool here
//! stores disparity and depth maps: read and write, with errors that name the file.

use std::path::Path;

use anyhow::Context;

/// Writes `data` (row-major, `width`×`height`) as a float32 greyscale TIFF.
pub fn write(path: &Path, width: u32, height: u32, data: &[f32]) -> anyhow::Result<()> {
    anyhow::ensure!(
        data.len() == width as usize * height as usize,
        "{}: {} values for a {width}×{height} image",
        path.display(),
        data.len()
    );
    let file = std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    tiff::encoder::TiffEncoder::new(std::io::BufWriter::new(file))?
        .write_image::<tiff::encoder::colortype::Gray32Float>(width, height, data)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// Reads a float32 greyscale TIFF as (width, height, row-major values).
pub fn read(path: &Path) -> anyhow::Result<(usize, usize, Vec<f32>)> {
    let file = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut decoder = tiff::decoder::Decoder::new(std::io::BufReader::new(file))
        .with_context(|| format!("{}: not a TIFF file", path.display()))?;
    let (w, h) = decoder.dimensions()?;
    match decoder
        .read_image()
        .with_context(|| format!("{}: cannot decode", path.display()))?
    {
        tiff::decoder::DecodingResult::F32(values) if values.len() == w as usize * h as usize => {
            Ok((w as usize, h as usize, values))
        }
        tiff::decoder::DecodingResult::F32(_) => {
            anyhow::bail!("{}: expected one float32 channel, found several", path.display())
        }
        _ => anyhow::bail!(
            "{}: expected float32 samples (a disparity or depth map)",
            path.display()
        ),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn round_trip_and_errors() {
        let dir = std::env::temp_dir().join(format!("plantstereo-float-tiff-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("d.tiff");
        let data = [0.0, 1.5, f32::NAN, 260.25, -1.0, 7.0];
        super::write(&path, 3, 2, &data).unwrap();
        let (w, h, back) = super::read(&path).unwrap();
        assert_eq!((w, h), (3, 2));
        assert_eq!(
            back.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            data.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        assert!(super::write(&path, 4, 2, &data)
            .unwrap_err()
            .to_string()
            .contains("6 values for a 4×2"));
        std::fs::write(dir.join("x.tiff"), b"not a tiff").unwrap();
        let err = super::read(&dir.join("x.tiff")).unwrap_err();
        assert!(format!("{err:#}").contains("x.tiff: not a TIFF file"), "{err:#}");
        let err = super::read(&dir.join("missing.tiff")).unwrap_err();
        assert!(err.to_string().contains("cannot open"), "{err}");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
