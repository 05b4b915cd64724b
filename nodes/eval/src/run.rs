//! Runs matchers over dataset entries and groups the scores into report rows (per subset × split and
//! over everything), writing each estimate as a float32 TIFF when asked.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context;
use plantstereo_stereo::window::{value_range, window_for};
use plantstereo_stereo::Window;

use crate::dataset::{Entry, Truth};
use crate::metrics::{evaluate, Aggregate, Protocol};
use crate::report::Row;

/// Where disparities come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Method {
    Sgm,
    Bm,
    /// Precomputed float32 TIFFs at `DIR/<subset>/<split>/NNNNNN.tiff` (0 or NaN = invalid).
    Folder(PathBuf),
}

impl Method {
    /// `sgm`, `bm`, or an existing folder of disparities.
    pub fn parse(text: &str) -> anyhow::Result<Method> {
        match text {
            "sgm" => Ok(Method::Sgm),
            "bm" => Ok(Method::Bm),
            "gwcnet" => anyhow::bail!("method gwcnet: the GwcNet backend is not built yet; export its disparities and pass their folder"),
            path if Path::new(path).is_dir() => Ok(Method::Folder(path.into())),
            other => anyhow::bail!("method '{other}': expected sgm, bm, or a folder of disparity TIFFs (DIR/<subset>/<split>/NNNNNN.tiff)"),
        }
    }

    pub fn name(&self) -> String {
        match self {
            Method::Sgm => "SGM".into(),
            Method::Bm => "BM".into(),
            Method::Folder(dir) => dir
                .file_name()
                .map_or("folder".into(), |n| n.to_string_lossy().into_owned()),
        }
    }
}

/// The disparity window the matchers search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WindowMode {
    Fixed(Window),
    /// From the ground truth's range ± a margin (as the stereo node's auto window does from the
    /// registered disparity).
    Auto {
        margin: f32,
    },
}

/// The estimate of `method` for `entry` (NaN where invalid).
fn estimate(method: &Method, entry: &Entry, truth: &[f32], window: WindowMode) -> anyhow::Result<Vec<f32>> {
    let window = match window {
        WindowMode::Fixed(w) => w,
        WindowMode::Auto { margin } => value_range(truth).map_or(
            Window {
                min_disparity: 0,
                num_disparities: 256,
            },
            |r| window_for(r, margin, 16),
        ),
    };
    let map = match method {
        Method::Sgm => {
            plantstereo_stereo::sgm::compute(&entry.left()?, &entry.right()?, window, &Default::default())?
        }
        Method::Bm => {
            plantstereo_stereo::bm::compute(&entry.left()?, &entry.right()?, window, &Default::default())?
        }
        Method::Folder(dir) => {
            let path = dir
                .join(&entry.subset)
                .join(&entry.split)
                .join(format!("{}.tiff", entry.name));
            return Ok(plantstereo_msgs::float_tiff::read(&path)?.2);
        }
    };
    Ok(map.data)
}

/// Scores every method on every entry against every chosen ground truth. With `out`, estimates are
/// written to `out/<method>/<subset>/<split>/NNNNNN.tiff` (0 = invalid). `progress` is told each
/// finished (method, entry).
pub fn evaluate_entries(
    entries: &[Entry],
    methods: &[Method],
    truths: &[Truth],
    window: WindowMode,
    protocol: &Protocol,
    out: Option<&Path>,
    mut progress: impl FnMut(&Method, &Entry),
) -> anyhow::Result<Vec<Row>> {
    let mut rows = Vec::new();
    for method in methods {
        // (truth, subset, split) → aggregate; subset "all" pools everything.
        let mut groups: BTreeMap<(Truth, String, String), Aggregate> = BTreeMap::new();
        for entry in entries {
            let (w, h, reference) = entry.truth(Truth::HighAccuracy)?;
            let estimate = estimate(method, entry, &reference, window).with_context(|| {
                format!(
                    "{} on {}/{}/{}",
                    method.name(),
                    entry.subset,
                    entry.split,
                    entry.name
                )
            })?;
            if let Some(out) = out {
                let dir = out.join(method.name()).join(&entry.subset).join(&entry.split);
                std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
                let zeroed: Vec<f32> = estimate
                    .iter()
                    .map(|d| if d.is_finite() { *d } else { 0.0 })
                    .collect();
                plantstereo_msgs::float_tiff::write(
                    &dir.join(format!("{}.tiff", entry.name)),
                    w as u32,
                    h as u32,
                    &zeroed,
                )?;
            }
            for &truth in truths {
                let gt = if truth == Truth::HighAccuracy {
                    reference.clone()
                } else {
                    entry.truth(truth)?.2
                };
                let scored = evaluate(&estimate, &gt, protocol)
                    .with_context(|| format!("{}/{}/{}", entry.subset, entry.split, entry.name))?;
                for (subset, split) in [
                    (entry.subset.clone(), entry.split.clone()),
                    ("all".into(), "all".into()),
                ] {
                    groups.entry((truth, subset, split)).or_default().add(&scored);
                }
            }
            progress(method, entry);
        }
        for ((truth, subset, split), agg) in groups {
            let (Some(pixel_weighted), Some(image_mean)) = (agg.pixel_weighted(), agg.image_mean()) else {
                continue;
            };
            rows.push(Row {
                method: method.name(),
                subset,
                split,
                truth: truth.folder().into(),
                images: agg.images(),
                pixel_weighted,
                image_mean,
            });
        }
    }
    Ok(rows)
}
