//! The dataset recorder (the paper's semi-automatic dataset construction): synchronised ZED left/right
//! images and registered disparity become entries of the PlantStereo layout, numbered on from what the
//! subset already holds, split by ratio, skipping frames whose registered disparity is too sparse.

use std::path::{Path, PathBuf};

use anyhow::Context;
use image::RgbImage;

use crate::dataset::{MAX_STORED_DISPARITY, SPLITS};

/// Writes entries into `ROOT/<subset>/<split>/`.
#[derive(Debug)]
pub struct DatasetWriter {
    root: PathBuf,
    subset: String,
    /// Frames per split in each cycle of `ratios.iter().sum()` frames (training, validation, testing).
    ratios: [u32; 3],
    /// Smallest share of pixels with a registered disparity for a frame to be kept.
    min_density: f64,
    next_number: u32,
    seen: u64,
    pub written: u64,
    pub skipped: u64,
}

/// The largest `NNNNNN` under any split's left_view of `dir`, if any.
fn last_number(dir: &Path) -> Option<u32> {
    SPLITS
        .iter()
        .filter_map(|split| std::fs::read_dir(dir.join(split).join("left_view")).ok())
        .flatten()
        .filter_map(|e| e.ok()?.file_name().to_str()?.strip_suffix(".png")?.parse().ok())
        .max()
}

impl DatasetWriter {
    /// A writer continuing the numbering of `root/subset` (from 0 when it is new).
    pub fn new(root: &Path, subset: &str, ratios: [u32; 3], min_density: f64) -> anyhow::Result<Self> {
        anyhow::ensure!(
            !subset.is_empty() && !subset.contains(['/', '\\']),
            "subset '{subset}': expected a plain folder name such as spinach"
        );
        anyhow::ensure!(
            ratios.iter().sum::<u32>() > 0,
            "split ratios {ratios:?}: at least one must be positive"
        );
        let dir = root.join(subset);
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create dataset folder {}", dir.display()))?;
        Ok(DatasetWriter {
            root: root.to_owned(),
            subset: subset.to_owned(),
            ratios,
            min_density,
            next_number: last_number(&dir).map_or(0, |n| n + 1),
            seen: 0,
            written: 0,
            skipped: 0,
        })
    }

    pub fn next_number(&self) -> u32 {
        self.next_number
    }

    /// The split of the `k`-th kept frame: cycles of training, validation, testing by the ratios.
    fn split(&self, k: u64) -> &'static str {
        let cycle = self.ratios.iter().sum::<u32>() as u64;
        let at = (k % cycle) as u32;
        if at < self.ratios[0] {
            SPLITS[0]
        } else if at < self.ratios[0] + self.ratios[1] {
            SPLITS[1]
        } else {
            SPLITS[2]
        }
    }

    /// Adds one synchronised frame; returns the entry's folder and name, or None when it was skipped
    /// for density. `disparity` is row-major at the images' size, NaN or ≤ 0 where invalid.
    pub fn add(
        &mut self,
        left: &RgbImage,
        right: &RgbImage,
        disparity: &[f32],
    ) -> anyhow::Result<Option<PathBuf>> {
        let (w, h) = left.dimensions();
        anyhow::ensure!(
            right.dimensions() == (w, h) && disparity.len() == (w * h) as usize,
            "left {w}×{h}, right {}×{}, disparity {} values: a frame needs one size",
            right.width(),
            right.height(),
            disparity.len()
        );
        self.seen += 1;
        let stored: Vec<f32> = disparity
            .iter()
            .map(|&d| {
                if d.is_finite() && d > 0.0 && d <= MAX_STORED_DISPARITY {
                    d
                } else {
                    0.0
                }
            })
            .collect();
        let density = stored.iter().filter(|d| **d > 0.0).count() as f64 / stored.len().max(1) as f64;
        if density < self.min_density {
            self.skipped += 1;
            return Ok(None);
        }
        let split = self.split(self.written);
        let dir = self.root.join(&self.subset).join(split);
        for sub in ["left_view", "right_view", "disp", "disp_high_acc"] {
            std::fs::create_dir_all(dir.join(sub))
                .with_context(|| format!("cannot create {}", dir.join(sub).display()))?;
        }
        let name = format!("{:06}", self.next_number);
        left.save(dir.join("left_view").join(format!("{name}.png")))?;
        right.save(dir.join("right_view").join(format!("{name}.png")))?;
        plantstereo_msgs::float_tiff::write(
            &dir.join("disp_high_acc").join(format!("{name}.tiff")),
            w,
            h,
            &stored,
        )?;
        plantstereo_msgs::integer_png::write(&dir.join("disp").join(format!("{name}.png")), w, h, &stored)?;
        self.next_number += 1;
        self.written += 1;
        Ok(Some(dir.join(name)))
    }
}

/// The camera_info topic beside an image topic: the image's namespace and `camera_info`, as
/// image_transport's `getCameraInfoTopic` makes it (`/plantstereo/registered/disparity` →
/// `/plantstereo/registered/camera_info`).
pub fn info_topic(image_topic: &str) -> String {
    match image_topic.rsplit_once('/') {
        Some((ns, _)) => format!("{ns}/camera_info"),
        None => "camera_info".into(),
    }
}

/// A frame's images and its registered disparity at one size: with `roi` the disparity covers a window
/// of ZED-left (its camera_info's, `info`), and the images are cut to it — as the paper cut its
/// dataset's crops where the depth camera looks.
pub fn one_size(
    left: RgbImage,
    right: RgbImage,
    (w, h): (u32, u32),
    info: Option<&plantstereo_msgs::sensor_msgs::CameraInfo>,
) -> anyhow::Result<(RgbImage, RgbImage)> {
    if left.dimensions() == (w, h) {
        return Ok((left, right));
    }
    let info = info.with_context(|| {
        format!(
            "the registered disparity is {w}×{h}, the images {}×{}, and no camera_info of its stamp \
             says which window it covers (record its camera_info too)",
            left.width(),
            left.height()
        )
    })?;
    let window = plantstereo_msgs::roi::Window::of_info(info)?;
    anyhow::ensure!(
        (window.width, window.height) == (w, h) && (info.width, info.height) == left.dimensions(),
        "the registered camera_info describes a {}×{} window of a {}×{} frame; the disparity is {w}×{h}, \
         the images {}×{}",
        window.width,
        window.height,
        info.width,
        info.height,
        left.width(),
        left.height()
    );
    Ok((window.cut(&left), window.cut(&right)))
}

/// One synchronised frame: ZED left and right and the registered disparity (NaN where invalid).
pub struct Frame {
    pub left: RgbImage,
    pub right: RgbImage,
    pub disparity: Vec<f32>,
}

/// Disparity values of a DisparityImage, NaN where invalid (below min_disparity or not finite).
pub fn disparity_values(
    msg: &plantstereo_msgs::stereo_msgs::DisparityImage,
) -> anyhow::Result<(u32, u32, Vec<f32>)> {
    let img = msg
        .values()
        .map_err(|e| anyhow::anyhow!("disparity image: {e}"))?;
    Ok((img.width(), img.height(), img.into_raw()))
}

/// The frames of a bag: each registered disparity with the left image nearest in stamp (within 30 ms,
/// the depth camera lags the ZED a little) and the right image of that left image's stamp; a disparity
/// cut to a window with the images cut to it ([`one_size`], its camera_info from the bag).
pub fn frames_from_bag(bag: &Path, left: &str, right: &str, disparity: &str) -> anyhow::Result<Vec<Frame>> {
    use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
    use plantstereo_msgs::stereo_msgs::DisparityImage;
    let reader = plantstereo_bag::BagReader::open(bag)?;
    let lefts: Vec<(u64, Image)> = reader.decoded(left)?;
    let rights: Vec<(u64, Image)> = reader.decoded(right)?;
    let disparities: Vec<(u64, DisparityImage)> = reader.decoded(disparity)?;
    // Absent from a bag recorded before `roi` (whole frames need none).
    let infos: Vec<(u64, CameraInfo)> = reader.decoded(&info_topic(disparity)).unwrap_or_default();
    for (topic, count) in [
        (left, lefts.len()),
        (right, rights.len()),
        (disparity, disparities.len()),
    ] {
        anyhow::ensure!(count > 0, "{}: no messages on {topic}", bag.display());
    }
    let nanos = |t: plantstereo_msgs::builtin_interfaces::Time| t.as_nanos();
    let mut frames = Vec::new();
    for (_, d) in &disparities {
        let stamp = nanos(d.header.stamp);
        let Some((_, l)) = lefts
            .iter()
            .min_by_key(|(_, l)| (nanos(l.header.stamp) - stamp).abs())
            .filter(|(_, l)| (nanos(l.header.stamp) - stamp).abs() <= 30_000_000)
        else {
            tracing::warn!(
                stamp,
                "no left image within 30 ms of a registered disparity: skipped"
            );
            continue;
        };
        let Some((_, r)) = rights.iter().find(|(_, r)| r.header.stamp == l.header.stamp) else {
            tracing::warn!(stamp, "no right image with the left image's stamp: skipped");
            continue;
        };
        let to_rgb = |m: &Image, what: &str| {
            plantstereo_msgs::image_view::ImageView::new(m)
                .and_then(|v| v.to_rgb8())
                .map_err(|e| anyhow::anyhow!("{what} image: {e}"))
        };
        let (w, h, values) = disparity_values(d)?;
        let info = infos
            .iter()
            .map(|(_, i)| i)
            .find(|i| i.header.stamp == d.header.stamp);
        let (left, right) = one_size(to_rgb(l, "left")?, to_rgb(r, "right")?, (w, h), info)?;
        frames.push(Frame {
            left,
            right,
            disparity: values,
        });
    }
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::*;
    use plantstereo_msgs::roi::Window;
    use plantstereo_msgs::sensor_msgs::CameraInfo;

    #[test]
    fn a_windowed_disparity_gets_its_window_of_the_images() {
        assert_eq!(
            info_topic("/plantstereo/registered/disparity"),
            "/plantstereo/registered/camera_info"
        );
        assert_eq!(info_topic("disparity"), "camera_info");
        let image = |v: u8| RgbImage::from_fn(6, 4, |x, y| image::Rgb([v, x as u8, y as u8]));
        // Whole frames stay as they are, with or without a camera_info.
        let (l, r) = one_size(image(1), image(2), (6, 4), None).unwrap();
        assert_eq!((l, r), (image(1), image(2)));
        let frame = CameraInfo {
            width: 6,
            height: 4,
            ..Default::default()
        };
        let window = Window {
            x: 2,
            y: 1,
            width: 3,
            height: 2,
        };
        let info = window.crop_info(&frame).unwrap();
        let (l, r) = one_size(image(1), image(2), (3, 2), Some(&info)).unwrap();
        assert_eq!((l.dimensions(), r.dimensions()), ((3, 2), (3, 2)));
        assert_eq!((l.get_pixel(0, 0).0, r.get_pixel(2, 1).0), ([1, 2, 1], [2, 4, 2]));
        let err = one_size(image(1), image(2), (3, 2), None)
            .unwrap_err()
            .to_string();
        assert!(err.contains("no camera_info of its stamp"), "{err}");
        let err = one_size(image(1), image(2), (4, 2), Some(&info))
            .unwrap_err()
            .to_string();
        assert!(err.contains("describes a 3×2 window of a 6×4 frame"), "{err}");
    }
}
