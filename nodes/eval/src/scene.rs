//! Scores on simulated scenes, where the truth is exact: the paper's counted metrics over the pixels
//! both cameras see, over every surface pixel and over plant pixels, and the cloud's quality against
//! the true surfaces (flying points, plant IoU, height and canopy-area error).

use std::path::{Path, PathBuf};

use anyhow::Context;
use image::RgbImage;
use plantstereo_cloud::{plant_traits, points_from_disparity, segment, Cloud, CloudParams, Label};
use plantstereo_cloud::{SegmentParams, StereoGeometry, TraitParams, Traits};
use plantstereo_msgs::roi::Window as Region;
use plantstereo_msgs::sensor_msgs::CameraInfo;
use plantstereo_runtime::roi::{footprint_window, Roi};
use plantstereo_sim::{render, FrameSet, PlantKind, Scene, SceneConfig, ZedPublish};
use plantstereo_stereo::region::match_region;
use plantstereo_stereo::window::{value_range, window_for};
use plantstereo_stereo::Window;
use serde::Serialize;

use crate::metrics::{evaluate, Aggregate, Evaluation, Metrics, Protocol};

/// A pair's exact truth, row-major over the left image.
#[derive(Debug, Clone, Copy)]
pub struct PairTruth<'a> {
    pub width: usize,
    pub height: usize,
    /// Disparity of the surface each left pixel sees (≤ 0 or NaN: none).
    pub disparity: &'a [f32],
    /// Whether the right camera sees that surface point too.
    pub visible_right: &'a [bool],
    /// 0 none, 1 ground, 2 plant.
    pub labels: &'a [u8],
    /// The first column matched (the window's minimum disparity): left of it nothing is seen by both.
    pub first_column: usize,
}

impl PairTruth<'_> {
    /// Whether both cameras see pixel `k`.
    fn seen_by_both(&self, k: usize) -> bool {
        self.visible_right[k] && k % self.width >= self.first_column
    }

    /// The truth where `keep(k)`, NaN elsewhere.
    fn masked(&self, keep: impl Fn(usize) -> bool) -> Vec<f32> {
        (0..self.disparity.len())
            .map(|k| if keep(k) { self.disparity[k] } else { f32::NAN })
            .collect()
    }

    fn label(&self, k: usize) -> Label {
        match self.labels[k] {
            1 => Label::Ground,
            2 => Label::Plant,
            _ => Label::Other,
        }
    }
}

/// Ground truth counts wherever there is a surface: the simulator's disparities pass the paper's
/// D_max of 256 at the plants' tops.
pub fn scene_protocol() -> Protocol {
    Protocol {
        max_disparity: f64::INFINITY,
        ..Protocol::default()
    }
}

/// The per-pixel scores of one estimate (NaN or ≤ 0: invalid, counted as 0).
#[derive(Debug, Clone)]
pub struct PixelScores {
    pub both: Evaluation,
    pub all: Evaluation,
    pub plant: Evaluation,
}

/// The truth over each set of pixels scored, made once per pair: every surface pixel, those both
/// cameras see, the plant pixels both see (NaN outside the set).
pub struct PixelSets<'a> {
    pub all: &'a [f32],
    pub both: Vec<f32>,
    pub plant: Vec<f32>,
}

impl<'a> PairTruth<'a> {
    pub fn sets(&self) -> PixelSets<'a> {
        PixelSets {
            all: self.disparity,
            both: self.masked(|k| self.seen_by_both(k)),
            plant: self.masked(|k| self.seen_by_both(k) && self.labels[k] == 2),
        }
    }
}

/// Scores `estimate` over the pixels both cameras see, every surface pixel, and the plant pixels
/// both cameras see.
pub fn score_pixels(estimate: &[f32], sets: &PixelSets) -> Result<PixelScores, crate::metrics::SizeMismatch> {
    let protocol = scene_protocol();
    Ok(PixelScores {
        both: evaluate(estimate, &sets.both, &protocol)?,
        all: evaluate(estimate, sets.all, &protocol)?,
        plant: evaluate(estimate, &sets.plant, &protocol)?,
    })
}

/// How a cloud made from an estimate compares with the true surfaces.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CloudScore {
    pub points: usize,
    /// Share of the points farther than 5 mm from every true surface point.
    pub flying: f64,
    /// Intersection over union of the points labelled plant and the points on a plant.
    pub plant_iou: f64,
    /// Plant height minus the true surfaces' (same estimator: the 99.9th percentile), m.
    pub height_error: f64,
    /// Relative canopy-area error against the canopy of the pixels both cameras see.
    pub canopy_error: f64,
    /// Relative canopy-area error against the whole true canopy (also what only the left camera sees).
    pub canopy_error_whole: f64,
}

/// Distance (m) beyond which a point is flying.
const FLYING: f32 = 0.005;

/// A pair's true surfaces, made once for every method scored on it: their cloud hashed in cells of
/// [`FLYING`], and their traits (true labels, the plane of the true ground) over every pixel and over
/// the pixels both cameras see.
pub struct TrueSurfaces {
    grid: std::collections::HashMap<[i64; 3], Vec<[f32; 3]>>,
    whole: Traits,
    seen: Traits,
}

fn cell(p: [f32; 3]) -> [i64; 3] {
    p.map(|v| (v / FLYING).floor() as i64)
}

impl TrueSurfaces {
    pub fn new(
        left: &RgbImage,
        truth: &PairTruth,
        sets: &PixelSets,
        geometry: &StereoGeometry,
    ) -> Result<Self, plantstereo_cloud::CloudError> {
        let (w, h) = (truth.width, truth.height);
        let cloud_of = |d: &[f32]| points_from_disparity(d, w, h, left, geometry, &CloudParams::default());
        let cloud = cloud_of(truth.disparity)?;
        let (plane, _) = segment(&cloud, &SegmentParams::default());
        let traits = |cloud: &Cloud| -> Traits {
            let labels: Vec<Label> = cloud.pixel.iter().map(|&k| truth.label(k as usize)).collect();
            plant_traits(cloud, &labels, plane.as_ref(), &TraitParams::default())
        };
        let (whole, seen) = (traits(&cloud), traits(&cloud_of(&sets.both)?));
        let mut grid: std::collections::HashMap<[i64; 3], Vec<[f32; 3]>> = Default::default();
        for p in &cloud.xyz {
            grid.entry(cell(*p)).or_default().push(*p);
        }
        Ok(TrueSurfaces { grid, whole, seen })
    }

    /// How many points of `cloud` lie farther than [`FLYING`] from every true surface point.
    fn flying_points(&self, cloud: &Cloud) -> usize {
        let near = |p: &[f32; 3]| {
            let c = cell(*p);
            (0..27).any(|n| {
                let key = [c[0] + n % 3 - 1, c[1] + (n / 3) % 3 - 1, c[2] + n / 9 - 1];
                self.grid.get(&key).is_some_and(|points| {
                    points
                        .iter()
                        .any(|q| (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f32>() <= FLYING * FLYING)
                })
            })
        };
        cloud.xyz.iter().filter(|p| !near(p)).count()
    }
}

/// The cloud of `estimate` against the true surfaces: its labels against the true labels, its traits
/// against theirs.
pub fn score_cloud(
    estimate: &[f32],
    left: &RgbImage,
    truth: &PairTruth,
    geometry: &StereoGeometry,
    surfaces: &TrueSurfaces,
) -> Result<CloudScore, plantstereo_cloud::CloudError> {
    let cloud = points_from_disparity(
        estimate,
        truth.width,
        truth.height,
        left,
        geometry,
        &CloudParams::default(),
    )?;
    let (plane, labels) = segment(&cloud, &SegmentParams::default());
    let traits = plant_traits(&cloud, &labels, plane.as_ref(), &TraitParams::default());
    let (mut both, mut either) = (0usize, 0usize);
    for (i, l) in labels.iter().enumerate() {
        let (a, b) = (
            *l == Label::Plant,
            truth.label(cloud.pixel[i] as usize) == Label::Plant,
        );
        both += (a && b) as usize;
        either += (a || b) as usize;
    }
    let relative = |a: f64, b: f64| if b > 0.0 { a / b - 1.0 } else { f64::NAN };
    Ok(CloudScore {
        points: cloud.len(),
        flying: surfaces.flying_points(&cloud) as f64 / cloud.len().max(1) as f64,
        plant_iou: if either == 0 {
            f64::NAN
        } else {
            both as f64 / either as f64
        },
        height_error: traits.plant_height - surfaces.whole.plant_height,
        canopy_error: relative(traits.canopy_area, surfaces.seen.canopy_area),
        canopy_error_whole: relative(traits.canopy_area, surfaces.whole.canopy_area),
    })
}

/// One method's scores over many pairs: pooled pixel metrics, and the cloud scores' worst and mean.
#[derive(Debug, Clone, Default)]
pub struct SceneAggregate {
    both: Aggregate,
    all: Aggregate,
    plant: Aggregate,
    clouds: Vec<CloudScore>,
}

impl SceneAggregate {
    pub fn add(&mut self, pixels: &PixelScores, cloud: CloudScore) {
        self.both.add(&pixels.both);
        self.all.add(&pixels.all);
        self.plant.add(&pixels.plant);
        self.clouds.push(cloud);
    }

    /// The summary, None before any pair.
    pub fn summary(&self, method: &str, presets: &str) -> Option<SceneRow> {
        let pairs = self.clouds.len();
        let mean = |f: fn(&CloudScore) -> f64| self.clouds.iter().map(f).sum::<f64>() / pairs as f64;
        let worst = |f: fn(&CloudScore) -> f64| {
            self.clouds
                .iter()
                .map(f)
                .max_by(|a, b| a.abs().total_cmp(&b.abs()))
                .unwrap_or(f64::NAN)
        };
        Some(SceneRow {
            method: method.to_string(),
            presets: presets.to_string(),
            pairs,
            both: self.both.pixel_weighted()?,
            all: self.all.pixel_weighted()?,
            plant: self.plant.pixel_weighted()?,
            flying_mean: mean(|c| c.flying),
            flying_worst: worst(|c| c.flying),
            plant_iou_mean: mean(|c| c.plant_iou),
            plant_iou_worst: self
                .clouds
                .iter()
                .map(|c| c.plant_iou)
                .fold(f64::INFINITY, f64::min),
            height_error_worst: worst(|c| c.height_error),
            canopy_error_worst: worst(|c| c.canopy_error),
            canopy_error_whole_worst: worst(|c| c.canopy_error_whole),
        })
    }
}

/// A method's line of the scene table (pixel metrics pooled over the pairs; worst = largest
/// magnitude, for IoU the least).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneRow {
    pub method: String,
    /// "all", or the preset the row is over.
    pub presets: String,
    pub pairs: usize,
    pub both: Metrics,
    pub all: Metrics,
    pub plant: Metrics,
    pub flying_mean: f64,
    pub flying_worst: f64,
    pub plant_iou_mean: f64,
    pub plant_iou_worst: f64,
    pub height_error_worst: f64,
    pub canopy_error_worst: f64,
    pub canopy_error_whole_worst: f64,
}

/// The rows as a Markdown table: counted bad-3, EPE and density over what both cameras see, counted
/// bad-3 and density over every surface pixel, plant coverage and counted bad-3, then the clouds.
pub fn markdown(rows: &[SceneRow]) -> String {
    let mut out = String::from(
        "| method | presets | pairs | both: bad-1 % | bad-3 % | bad-5 % | EPE px | RMSE px | density % | all: bad-3 % | density % | plant: bad-3 % | coverage % | flying % (worst) | plant IoU (worst) | height error mm (worst) | canopy error % (worst; of all) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let bad = |m: &Metrics, k: usize| m.counted.bad.get(k).copied().unwrap_or(f64::NAN);
        out.push_str(&format!(
            "| {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.3} ({:.3}) | {:.3} ({:.3}) | {:+.1} | {:+.1}; {:+.1} |\n",
            r.method,
            r.presets,
            r.pairs,
            bad(&r.both, 0),
            bad(&r.both, 1),
            bad(&r.both, 2),
            r.both.counted.epe,
            r.both.counted.rmse,
            r.both.density,
            bad(&r.all, 1),
            r.all.density,
            bad(&r.plant, 1),
            r.plant.density,
            100.0 * r.flying_mean,
            100.0 * r.flying_worst,
            r.plant_iou_mean,
            r.plant_iou_worst,
            1e3 * r.height_error_worst,
            100.0 * r.canopy_error_worst,
            100.0 * r.canopy_error_whole_worst,
        ));
    }
    out
}

/// Where a scene method's disparities come from.
#[derive(Debug, Clone, PartialEq)]
pub enum SceneMethod {
    /// SGM as the stereo node runs it (its parameters' defaults).
    Sgm,
    /// The node's SGM and `dense: true`.
    Dense,
    Bm,
    /// Float32 TIFFs made elsewhere from the pairs `--pairs-out` writes: `DIR/<preset>/<frame>.tiff`.
    Folder {
        name: String,
        dir: PathBuf,
    },
}

impl SceneMethod {
    /// `sgm`, `dense`, `bm`, or `NAME=DIR`.
    pub fn parse(text: &str) -> anyhow::Result<Self> {
        match text {
            "sgm" => Ok(SceneMethod::Sgm),
            "dense" => Ok(SceneMethod::Dense),
            "bm" => Ok(SceneMethod::Bm),
            other => match other.split_once('=') {
                Some((name, dir)) if !name.is_empty() && Path::new(dir).is_dir() => Ok(SceneMethod::Folder {
                    name: name.into(),
                    dir: dir.into(),
                }),
                _ => anyhow::bail!(
                    "method '{other}': expected sgm, dense, bm, or NAME=DIR with DIR/<preset>/<frame>.tiff"
                ),
            },
        }
    }

    pub fn name(&self) -> String {
        match self {
            SceneMethod::Sgm => "SGM (node defaults)".into(),
            SceneMethod::Dense => "SGM + dense".into(),
            SceneMethod::Bm => "BM".into(),
            SceneMethod::Folder { name, .. } => name.clone(),
        }
    }

    /// The disparity of `frames` over `region` of the frame (NaN where invalid, the region's size),
    /// searched over `window`; matched as the stereo node matches a window (`region::match_region`).
    fn estimate(
        &self,
        preset: PlantKind,
        frames: &FrameSet,
        infos: (&CameraInfo, &CameraInfo),
        region: Region,
        window: Window,
    ) -> anyhow::Result<Vec<f32>> {
        use plantstereo_stereo::matcher::{Matcher, MatcherConfig};
        let pair = (&frames.left, &frames.right);
        let matched = |matcher: &Matcher, dense: bool| -> anyhow::Result<Vec<f32>> {
            Ok(match_region(matcher, pair, infos, region, window, dense)?
                .map
                .data)
        };
        Ok(match self {
            SceneMethod::Sgm => matched(&MatcherConfig::default().matcher()?, false)?,
            SceneMethod::Dense => matched(&MatcherConfig::default().matcher()?, true)?,
            SceneMethod::Bm => matched(&Matcher::Bm(Default::default()), false)?,
            SceneMethod::Folder { dir, .. } => {
                let path = dir.join(preset.name()).join(format!("{}.tiff", frames.index));
                let (w, h, data) = plantstereo_msgs::float_tiff::read(&path)?;
                anyhow::ensure!(
                    (w, h) == (frames.left.width() as usize, frames.left.height() as usize),
                    "{}: {w}×{h}, the pair is {}×{}",
                    path.display(),
                    frames.left.width(),
                    frames.left.height()
                );
                region.crop(&data, w, 1)
            }
        })
    }
}

/// Which scenes: presets × frames of one seed, and where to write the pairs for outside matchers.
#[derive(Debug, Clone)]
pub struct SceneRun {
    pub presets: Vec<PlantKind>,
    pub frames: u32,
    pub seed: u64,
    /// What the ZED driver publishes of the scene (the whole half-HD2K frame by default).
    pub zed: ZedPublish,
    /// A fixed window, or None for the truth's range ± 8 px (as the node's auto window).
    pub window: Option<Window>,
    /// Which part of the frame is matched and scored, as the nodes' `roi`: `auto`, where the depth
    /// camera's pixels land (the register node's window, here from the simulator's truth of which
    /// ZED-left pixels have a depth), `full`, or a window.
    pub roi: Roi,
    /// Write `DIR/<preset>/<frame>_left.png`, `_right.png` and `<frame>_window.txt` (min, count).
    pub pairs_out: Option<PathBuf>,
    /// Rows for each preset too, not only over all pairs.
    pub by_preset: bool,
}

/// Scores every method on every pair of `run`: a row per method over all pairs, then with
/// `by_preset` a row per method and preset; `progress` is told each pair.
pub fn run_scenes(
    run: &SceneRun,
    methods: &[SceneMethod],
    mut progress: impl FnMut(PlantKind, u32),
) -> anyhow::Result<Vec<SceneRow>> {
    let mut totals = vec![SceneAggregate::default(); methods.len()];
    let mut rows_by_preset = Vec::new();
    for &preset in &run.presets {
        let mut per_preset = vec![SceneAggregate::default(); methods.len()];
        let mut config = SceneConfig::default();
        config.scene.plant = preset;
        config.seed = run.seed;
        config.zed.publish = run.zed;
        let scene = Scene::build(&config);
        let rig = &scene.rig;
        let geometry = StereoGeometry::of_pair(&rig.left.intrinsics, rig.baseline);
        let (w, h) = (
            rig.left.intrinsics.width as u32,
            rig.left.intrinsics.height as u32,
        );
        let info = |camera, tx| plantstereo_sim::output::camera_info(camera, "zed", tx, Default::default());
        let infos = (info(&rig.left, 0.0), info(&rig.right, -rig.focal * rig.baseline));
        for index in 0..run.frames {
            let frames = render(&scene, index);
            let t = &frames.truth;
            let registered = t.registered_disparity();
            let region = run
                .roi
                .window(w, h, footprint_window(&registered, w, h))
                .map_err(anyhow::Error::msg)?;
            // The truth, the left image and the camera of the region.
            let crop = |v: &[f32]| region.crop(v, w as usize, 1);
            let (disparity, visible_right, labels) = (
                crop(&t.disparity),
                region.crop(&t.visible_right, w as usize, 1),
                region.crop(&t.labels, w as usize, 1),
            );
            let left = region.cut(&frames.left);
            let geometry = StereoGeometry {
                cx: geometry.cx - region.x as f64,
                cy: geometry.cy - region.y as f64,
                ..geometry
            };
            let window = match run.window {
                Some(w) => w,
                None => window_for(
                    value_range(&disparity).context("the simulated frame has no disparities")?,
                    8.0,
                    16,
                ),
            };
            if let Some(dir) = &run.pairs_out {
                let dir = dir.join(preset.name());
                std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
                frames.left.save(dir.join(format!("{index}_left.png")))?;
                frames.right.save(dir.join(format!("{index}_right.png")))?;
                std::fs::write(
                    dir.join(format!("{index}_window.txt")),
                    format!("{} {}\n", window.min_disparity, window.num_disparities),
                )?;
            }
            let truth = PairTruth {
                width: region.width as usize,
                height: region.height as usize,
                disparity: &disparity,
                visible_right: &visible_right,
                labels: &labels,
                // Left of min_disparity in the frame nothing is seen by both; a region cut further
                // right has its matches in view (match_region reaches left of it).
                first_column: (window.min_disparity.max(0) as usize).saturating_sub(region.x as usize),
            };
            let sets = truth.sets();
            let surfaces = TrueSurfaces::new(&left, &truth, &sets, &geometry)
                .with_context(|| format!("the true surfaces of {} frame {index}", preset.name()))?;
            for (m, method) in methods.iter().enumerate() {
                let at = || format!("{} on {} frame {index}", method.name(), preset.name());
                let estimate = method
                    .estimate(preset, &frames, (&infos.0, &infos.1), region, window)
                    .with_context(at)?;
                let pixels = score_pixels(&estimate, &sets).with_context(at)?;
                let cloud = score_cloud(&estimate, &left, &truth, &geometry, &surfaces).with_context(at)?;
                totals[m].add(&pixels, cloud);
                per_preset[m].add(&pixels, cloud);
            }
            progress(preset, index);
        }
        if run.by_preset {
            rows_by_preset.extend(
                methods
                    .iter()
                    .zip(&per_preset)
                    .filter_map(|(m, total)| total.summary(&m.name(), preset.name())),
            );
        }
    }
    let mut rows: Vec<SceneRow> = methods
        .iter()
        .zip(&totals)
        .filter_map(|(m, total)| total.summary(&m.name(), "all"))
        .collect();
    rows.extend(rows_by_preset);
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_split_what_both_cameras_see_from_the_rest() {
        // 4×1: a plant pixel both see, a ground pixel only the left camera sees, two ground pixels
        // both see.
        let truth = PairTruth {
            width: 4,
            height: 1,
            disparity: &[2.0, 2.0, 2.0, 2.0],
            visible_right: &[true, false, true, true],
            labels: &[2, 1, 1, 1],
            first_column: 0,
        };
        let estimate = [2.0, f32::NAN, 6.0, 2.5];
        let s = score_pixels(&estimate, &truth.sets()).unwrap();
        let (both, all, plant) = (s.both.metrics(), s.all.metrics(), s.plant.metrics());
        assert_eq!((both.gt_pixels, all.gt_pixels, plant.gt_pixels), (3, 4, 1));
        // Over both: errors 0, 4, 0.5 → bad-1 1/3, bad-3 1/3; over all the invalid one counts d* = 2.
        assert_eq!(both.counted.bad[..2], [100.0 / 3.0, 100.0 / 3.0]);
        assert_eq!(all.counted.bad[0], 50.0);
        assert_eq!(all.density, 75.0);
        assert_eq!((plant.counted.bad[1], plant.density), (0.0, 100.0));
        // Left of the matched columns nothing is seen by both.
        let from_column_3 = PairTruth {
            first_column: 3,
            ..truth
        };
        let s = score_pixels(&estimate, &from_column_3.sets()).unwrap();
        assert_eq!(s.both.metrics().gt_pixels, 1);
        assert!(score_pixels(&estimate[..3], &truth.sets()).is_err());
    }
}
