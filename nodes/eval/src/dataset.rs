//! The PlantStereo dataset layout: `ROOT/<subset>/<split>/{left_view,right_view,disp,disp_high_acc}/
//! NNNNNN.{png,tiff}` (subsets spinach, tomato, pepper, pumpkin; splits training, validation, testing;
//! `disp` integer png, `disp_high_acc` float32 tiff; 0 and values above 265 invalid).

use std::path::{Path, PathBuf};

use anyhow::Context;
use image::RgbImage;

pub const SUBSETS: [&str; 4] = ["spinach", "tomato", "pepper", "pumpkin"];
pub const SPLITS: [&str; 3] = ["training", "validation", "testing"];
/// Ground-truth values above this are invalid in the dataset files.
pub const MAX_STORED_DISPARITY: f32 = 265.0;

/// Which ground truth to score against: the float `disp_high_acc` or the integer `disp`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Truth {
    HighAccuracy,
    Integer,
}

impl Truth {
    pub fn folder(self) -> &'static str {
        match self {
            Truth::HighAccuracy => "disp_high_acc",
            Truth::Integer => "disp",
        }
    }
}

/// One stereo pair of the dataset.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Entry {
    pub subset: String,
    pub split: String,
    /// `NNNNNN`.
    pub name: String,
    /// `ROOT/<subset>/<split>`.
    pub dir: PathBuf,
}

impl Entry {
    fn image(&self, folder: &str) -> anyhow::Result<RgbImage> {
        let path = self.dir.join(folder).join(format!("{}.png", self.name));
        Ok(image::open(&path)
            .with_context(|| format!("cannot read {}", path.display()))?
            .to_rgb8())
    }

    pub fn left(&self) -> anyhow::Result<RgbImage> {
        self.image("left_view")
    }

    pub fn right(&self) -> anyhow::Result<RgbImage> {
        self.image("right_view")
    }

    /// The ground truth as (width, height, values), NaN where invalid.
    pub fn truth(&self, truth: Truth) -> anyhow::Result<(usize, usize, Vec<f32>)> {
        let dir = self.dir.join(truth.folder());
        let (w, h, values) = match truth {
            Truth::HighAccuracy => {
                plantstereo_msgs::float_tiff::read(&dir.join(format!("{}.tiff", self.name)))?
            }
            Truth::Integer => {
                let path = dir.join(format!("{}.png", self.name));
                let img = image::open(&path).with_context(|| format!("cannot read {}", path.display()))?;
                let (w, h) = (img.width(), img.height());
                let values: Vec<f32> = match img {
                    image::DynamicImage::ImageLuma8(g) => g.into_raw().into_iter().map(f32::from).collect(),
                    image::DynamicImage::ImageLuma16(g) => g.into_raw().into_iter().map(f32::from).collect(),
                    other => anyhow::bail!(
                        "{}: expected a one-channel 8- or 16-bit disparity png, found {:?}",
                        path.display(),
                        other.color()
                    ),
                };
                (w as usize, h as usize, values)
            }
        };
        let values = values
            .into_iter()
            .map(|d| {
                if d > 0.0 && d <= MAX_STORED_DISPARITY {
                    d
                } else {
                    f32::NAN
                }
            })
            .collect();
        Ok((w, h, values))
    }
}

/// The entries of `root` in the chosen subsets and splits, sorted. A subset or split folder that does
/// not exist is skipped; none at all is an error that says what was looked for.
pub fn entries(root: &Path, subsets: &[String], splits: &[String]) -> anyhow::Result<Vec<Entry>> {
    anyhow::ensure!(root.is_dir(), "{}: no such dataset folder", root.display());
    let mut out = Vec::new();
    for subset in subsets {
        for split in splits {
            let dir = root.join(subset).join(split);
            let left = dir.join("left_view");
            let Ok(files) = std::fs::read_dir(&left) else {
                continue;
            };
            let mut names: Vec<String> = files
                .filter_map(|f| f.ok())
                .filter_map(|f| {
                    f.file_name()
                        .to_str()
                        .and_then(|n| n.strip_suffix(".png"))
                        .map(str::to_owned)
                })
                .collect();
            names.sort();
            out.extend(names.into_iter().map(|name| Entry {
                subset: subset.clone(),
                split: split.clone(),
                name,
                dir: dir.clone(),
            }));
        }
    }
    anyhow::ensure!(
        !out.is_empty(),
        "{}: no PlantStereo entries for subsets {subsets:?} and splits {splits:?} (expected ROOT/<subset>/<split>/left_view/NNNNNN.png)",
        root.display()
    );
    Ok(out)
}
