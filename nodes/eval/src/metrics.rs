//! The PlantStereo metrics (Sec. V-B): over the N pixels with 0 < d* < D_max, bad-δ (share of pixels with
//! |d − d*| > δ, in %), EPE (mean |d − d*|), RMSE, and density (share of the N with a valid estimate).
//! Two conventions for pixels the estimator left invalid (not finite or ≤ 0): `counted` (the estimate
//! is taken as 0, so the error is d*; the reading behind the paper's BM/SGM table) and `valid_only`.

use plantstereo_msgs::plantstereo::EvalMetrics;
use plantstereo_msgs::roi::Window;
use plantstereo_msgs::std_msgs::Header;
use serde::Serialize;

/// Which pixels count, and the bad-δ thresholds.
#[derive(Debug, Clone, PartialEq)]
pub struct Protocol {
    /// Ground truth counts where 0 < d* < `max_disparity` (the paper's D_max, 256).
    pub max_disparity: f64,
    pub thresholds: Vec<f64>,
}

impl Default for Protocol {
    fn default() -> Self {
        Protocol {
            max_disparity: 256.0,
            thresholds: vec![1.0, 3.0, 5.0],
        }
    }
}

/// Error sums over a set of pixels: enough to merge images pixel-weighted.
#[derive(Debug, Clone, Default, PartialEq)]
struct Sums {
    n: u64,
    abs: f64,
    squared: f64,
    bad: Vec<u64>,
}

impl Sums {
    fn new(thresholds: usize) -> Self {
        Sums {
            bad: vec![0; thresholds],
            ..Default::default()
        }
    }

    fn add(&mut self, err: f64, thresholds: &[f64]) {
        self.n += 1;
        self.abs += err;
        self.squared += err * err;
        for (b, t) in self.bad.iter_mut().zip(thresholds) {
            *b += (err > *t) as u64;
        }
    }

    fn merge(&mut self, other: &Sums) {
        self.n += other.n;
        self.abs += other.abs;
        self.squared += other.squared;
        for (a, b) in self.bad.iter_mut().zip(&other.bad) {
            *a += b;
        }
    }

    fn block(&self) -> Block {
        let n = self.n as f64;
        let of = |v: f64| if self.n == 0 { f64::NAN } else { v };
        Block {
            bad: self.bad.iter().map(|b| of(100.0 * *b as f64 / n)).collect(),
            epe: of(self.abs / n),
            rmse: of((self.squared / n).sqrt()),
            pixels: self.n,
        }
    }
}

/// Metrics over one set of pixels; NaN when the set is empty.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Block {
    /// bad-δ in %, one per threshold.
    pub bad: Vec<f64>,
    pub epe: f64,
    pub rmse: f64,
    pub pixels: u64,
}

/// The metrics of one image or of a set of images.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    pub thresholds: Vec<f64>,
    /// Ground-truth pixels evaluated (N).
    pub gt_pixels: u64,
    /// % of N with a valid estimate.
    pub density: f64,
    /// Invalid estimates counted as 0.
    pub counted: Block,
    pub valid_only: Block,
}

/// Per-image sums kept for aggregation.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    thresholds: Vec<f64>,
    counted: Sums,
    valid: Sums,
}

/// Why an estimate cannot be scored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("estimate has {estimate} pixels but the ground truth {truth}: they must be the same image")]
pub struct SizeMismatch {
    pub estimate: usize,
    pub truth: usize,
}

/// The message of one frame's metrics.
pub fn to_message(m: &Metrics, header: Header, frames: u32) -> EvalMetrics {
    EvalMetrics {
        header,
        thresholds: m.thresholds.clone(),
        bad_counted: m.counted.bad.clone(),
        bad_valid_only: m.valid_only.bad.clone(),
        epe_counted: m.counted.epe,
        rmse_counted: m.counted.rmse,
        epe_valid_only: m.valid_only.epe,
        rmse_valid_only: m.valid_only.rmse,
        density: m.density,
        gt_pixels: m.gt_pixels as u32,
        frames,
    }
}

/// The values of two images of windows `wa` and `wb` of one frame (row-major, each its window's size)
/// over the part of the frame both cover; `None` when they do not overlap or a size is not its window's.
pub fn common_part(a: &[f32], wa: Window, b: &[f32], wb: Window) -> Option<(Vec<f32>, Vec<f32>)> {
    let both = wa.intersection(&wb)?;
    let cut = |data: &[f32], w: Window| {
        (data.len() as u64 == w.area()).then(|| {
            let inner = Window {
                x: both.x - w.x,
                y: both.y - w.y,
                ..both
            };
            inner.crop(data, w.width as usize, 1)
        })
    };
    Some((cut(a, wa)?, cut(b, wb)?))
}

/// Scores `estimate` against `truth` (same size, row-major).
pub fn evaluate(estimate: &[f32], truth: &[f32], protocol: &Protocol) -> Result<Evaluation, SizeMismatch> {
    if estimate.len() != truth.len() {
        return Err(SizeMismatch {
            estimate: estimate.len(),
            truth: truth.len(),
        });
    }
    let t = &protocol.thresholds;
    let mut e = Evaluation {
        thresholds: t.clone(),
        counted: Sums::new(t.len()),
        valid: Sums::new(t.len()),
    };
    for (&d, &g) in estimate.iter().zip(truth) {
        let g = g as f64;
        if !(g.is_finite() && g > 0.0 && g < protocol.max_disparity) {
            continue;
        }
        let d = d as f64;
        if d.is_finite() && d > 0.0 {
            let err = (d - g).abs();
            e.valid.add(err, t);
            e.counted.add(err, t);
        } else {
            e.counted.add(g, t);
        }
    }
    Ok(e)
}

impl Evaluation {
    pub fn metrics(&self) -> Metrics {
        let n = self.counted.n;
        Metrics {
            thresholds: self.thresholds.clone(),
            gt_pixels: n,
            density: if n == 0 {
                f64::NAN
            } else {
                100.0 * self.valid.n as f64 / n as f64
            },
            counted: self.counted.block(),
            valid_only: self.valid.block(),
        }
    }
}

/// Metrics over many images, both ways: pixel-weighted (all pixels pooled) and image-mean (the mean of
/// the per-image values, images with no ground truth left out).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Aggregate {
    pooled: Option<Evaluation>,
    per_image: Vec<Metrics>,
}

impl Aggregate {
    pub fn add(&mut self, e: &Evaluation) {
        match &mut self.pooled {
            Some(p) => {
                p.counted.merge(&e.counted);
                p.valid.merge(&e.valid);
            }
            None => self.pooled = Some(e.clone()),
        }
        self.per_image.push(e.metrics());
    }

    pub fn images(&self) -> usize {
        self.per_image.len()
    }

    pub fn pixel_weighted(&self) -> Option<Metrics> {
        self.pooled.as_ref().map(Evaluation::metrics)
    }

    pub fn image_mean(&self) -> Option<Metrics> {
        let images: Vec<&Metrics> = self.per_image.iter().filter(|m| m.gt_pixels > 0).collect();
        let first = images.first()?;
        let mean =
            |f: &dyn Fn(&Metrics) -> f64| images.iter().map(|m| f(m)).sum::<f64>() / images.len() as f64;
        let block = |pick: fn(&Metrics) -> &Block| Block {
            bad: (0..first.thresholds.len())
                .map(|k| mean(&|m| pick(m).bad[k]))
                .collect(),
            epe: mean(&|m| pick(m).epe),
            rmse: mean(&|m| pick(m).rmse),
            pixels: images.iter().map(|m| pick(m).pixels).sum(),
        };
        Some(Metrics {
            thresholds: first.thresholds.clone(),
            gt_pixels: images.iter().map(|m| m.gt_pixels).sum(),
            density: mean(&|m| m.density),
            counted: block(|m| &m.counted),
            valid_only: block(|m| &m.valid_only),
        })
    }
}

/// The register node's measured registration error over the run (its `RegistrationCheck`s): how far
/// the ground truth the metrics score against is itself misplaced.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RegistrationErrors {
    /// Checks received, and those that gave an estimate.
    pub checks: u64,
    pub measured: u64,
    sum_px: f64,
    pub last_px: Option<f64>,
    pub max_px: Option<f64>,
}

impl RegistrationErrors {
    /// Adds one check: its error when `measured`.
    pub fn add(&mut self, measured: bool, error_px: f64) {
        self.checks += 1;
        if measured && error_px.is_finite() {
            self.measured += 1;
            self.sum_px += error_px;
            self.last_px = Some(error_px);
            self.max_px = Some(self.max_px.map_or(error_px, |m| m.max(error_px)));
        }
    }

    /// Mean of the measured errors (px).
    pub fn mean_px(&self) -> Option<f64> {
        (self.measured > 0).then(|| self.sum_px / self.measured as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_of_one_frame_are_compared_where_both_cover_it() {
        // Frame pixel (x, y) has value 100·y + x in both images.
        let image = |w: Window| -> Vec<f32> {
            (w.y..w.y + w.height)
                .flat_map(|y| (w.x..w.x + w.width).map(move |x| (100 * y + x) as f32))
                .collect()
        };
        let full = Window::full(8, 6);
        let part = Window {
            x: 2,
            y: 1,
            width: 4,
            height: 3,
        };
        let (a, b) = common_part(&image(full), full, &image(part), part).unwrap();
        assert_eq!(a, b);
        assert_eq!(a, image(part));
        let other = Window {
            x: 4,
            y: 3,
            width: 4,
            height: 3,
        };
        let (a, b) = common_part(&image(part), part, &image(other), other).unwrap();
        assert_eq!((a.clone(), b), (vec![304.0, 305.0], vec![304.0, 305.0]));
        let apart = Window {
            x: 7,
            y: 5,
            width: 1,
            height: 1,
        };
        assert!(common_part(&image(part), part, &image(apart), apart).is_none());
        assert!(
            common_part(&a, part, &image(other), other).is_none(),
            "not the window's size"
        );
    }

    #[test]
    fn hand_computed_values() {
        // GT: 200, 210, 0 (ignored), 300 (≥ D_max, ignored), 220, 230. Estimates: +0.5, −2, any, any, NaN, +6.
        let truth = [200.0, 210.0, 0.0, 300.0, 220.0, 230.0];
        let estimate = [200.5, 208.0, 5.0, 1.0, f32::NAN, 236.0];
        let m = evaluate(&estimate, &truth, &Protocol::default())
            .unwrap()
            .metrics();
        assert_eq!(m.gt_pixels, 4);
        assert_eq!(m.density, 75.0);
        // valid-only errors 0.5, 2, 6.
        assert_eq!(m.valid_only.bad, vec![200.0 / 3.0, 100.0 / 3.0, 100.0 / 3.0]);
        assert!((m.valid_only.epe - 8.5 / 3.0).abs() < 1e-12);
        assert!((m.valid_only.rmse - ((0.25 + 4.0 + 36.0) / 3.0f64).sqrt()).abs() < 1e-12);
        // counted adds the invalid pixel with error d* = 220.
        assert_eq!(m.counted.bad, vec![75.0, 50.0, 50.0]);
        assert!((m.counted.epe - 228.5 / 4.0).abs() < 1e-12);
        assert_eq!(m.counted.pixels, 4);
        assert!(evaluate(&estimate[..2], &truth, &Protocol::default()).is_err());
    }

    #[test]
    fn pixel_weighted_and_image_mean_differ_as_they_should() {
        let p = Protocol::default();
        let a = evaluate(&[101.0, 100.0], &[100.0, 100.0], &p).unwrap(); // EPE 0.5 over 2
        let b = evaluate(&[104.0; 4], &[100.0; 4], &p).unwrap(); // EPE 4 over 4
        let empty = evaluate(&[1.0], &[0.0], &p).unwrap();
        let mut all = Aggregate::default();
        for e in [&a, &b, &empty] {
            all.add(e);
        }
        assert_eq!(all.images(), 3);
        assert!((all.pixel_weighted().unwrap().valid_only.epe - 17.0 / 6.0).abs() < 1e-12);
        assert!((all.image_mean().unwrap().valid_only.epe - 2.25).abs() < 1e-12);
        assert!(empty.metrics().valid_only.epe.is_nan());
    }

    #[test]
    fn registration_errors_count_what_was_measured() {
        let mut r = RegistrationErrors::default();
        assert_eq!(r.mean_px(), None);
        r.add(true, 3.0);
        r.add(false, f64::NAN);
        r.add(true, 1.0);
        assert_eq!((r.checks, r.measured), (3, 2));
        assert_eq!(
            (r.mean_px(), r.last_px, r.max_px),
            (Some(2.0), Some(1.0), Some(3.0))
        );
    }
}
