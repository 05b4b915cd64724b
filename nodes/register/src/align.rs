//! The depth camera's pose found from the ZED's data (#19): the 6-DoF transform under which the depth
//! points fit the ZED, and the mean image motion to it from the transform in use — the registration
//! error the node publishes.
//!
//! Stages from the transform in use: when the tile check reads over `coarse_px`, the motion undoing its
//! shifts (its ±24 px search reaches where the others cannot) and Gauss–Newton on the points' disparity
//! against stereo's matched surface (slope taken into account, depth edges left out, a constant stereo
//! offset as a seventh unknown); then Gauss–Newton on photometric consistency over the points both
//! views see, in two channels with an offset each: each point's ln grey level in the left view minus the
//! right view's at its disparity, and minus the depth camera's own 2D image's at the point when there is
//! one. Why: stereo's surface has the reach, the views have the exactness — but a slide along the
//! ground or a flat leaf changes neither disparity nor the views' agreement, only the plants' edges pin
//! it, and there stereo is least exact (with its stage at the true transform spinach read 1.9 px,
//! without 0.2 px). The depth camera's texture pins the slide everywhere: with it, refinement reaches
//! 0.00–0.01 px on every preset of the simulator, without it 0.13–1.18 px. Measurements:
//! `tests/refine_against_truth.rs`.

use nalgebra::{Isometry3, Matrix3, Matrix3x6, Point3, RowVector6, SMatrix, SVector, Vector3, Vector6};

use crate::check::{misalignment, CheckParams, Misalignment};
use crate::{DepthMetres, Registration};

/// How the alignment samples and weighs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignParams {
    /// Every `sample`-th depth pixel of every `sample`-th row is a point of the fit.
    pub sample: usize,
    /// Gauss–Newton iterations at most; stops earlier once a step moves the points < `converged_px`.
    pub iterations: usize,
    pub converged_px: f64,
    /// Residuals beyond this (px) are left out (occlusions, stereo's blunders, moved leaves); within
    /// `huber` (px) they count fully, between they are down-weighted.
    pub cutoff: f64,
    pub huber: f64,
    /// Stereo's slope above this (px per px) is a depth edge: left out (the surface is not smooth there).
    pub max_slope: f64,
    /// Pixels within `edge_band` px of a stereo step over `edge_step` px (or of a pixel without
    /// stereo) are left out: stereo's disparities are least exact beside depth edges (fattening).
    pub edge_band: usize,
    pub edge_step: f32,
    /// A stage needs this many points with a residual within its cutoff.
    pub min_points: usize,
    /// The coarse stage runs when the tile check measures more than `coarse_px`, the stereo surface
    /// stage (given the views) more than `geometric_px`.
    pub coarse_px: f64,
    pub geometric_px: f64,
    /// The photometric stage's robust weighting (differences of ln grey level).
    pub photometric_huber: f64,
    pub photometric_cutoff: f64,
}

impl Default for AlignParams {
    fn default() -> Self {
        AlignParams {
            sample: 4,
            iterations: 40,
            converged_px: 0.002,
            cutoff: 3.0,
            huber: 0.5,
            max_slope: 0.5,
            edge_band: 4,
            edge_step: 1.0,
            min_points: 2000,
            coarse_px: 1.5,
            geometric_px: 1.5,
            photometric_huber: 0.01,
            photometric_cutoff: 0.1,
        }
    }
}

/// Why no transform was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AlignError {
    #[error("only {found} depth points land on confident stereo ({needed} needed): textureless view, no depth, or depth and stereo do not overlap")]
    FewPoints { found: usize, needed: usize },
    #[error("the points do not fix all six degrees of freedom (one flat surface?)")]
    Degenerate,
    #[error("neither a stereo disparity nor the views to align with")]
    NothingToAlignWith,
    #[error("the depth camera's 2D image has {got} grey levels, its depth image {want} pixels")]
    TextureSize { got: usize, want: usize },
}

/// The transform found, and how well it fits.
#[derive(Debug, Clone, PartialEq)]
pub struct Alignment {
    /// Depth camera → ZED-left.
    pub transform: Isometry3<f64>,
    /// Mean ZED-left image motion of the depth points from the transform in use to `transform` (px):
    /// the registration error as measured.
    pub error_px: f64,
    /// Depth points the fit tried, those with a residual within the cutoff at its last iteration (in
    /// either channel), and the median |residual| over both channels.
    pub points: usize,
    pub inliers: usize,
    pub median_residual: f64,
    /// Stereo's constant disparity offset found beside the transform (px; registered + offset =
    /// stereo), when stereo was given.
    pub stereo_offset: Option<f64>,
    /// Whether the last stage was the photometric one (its residuals are ln grey levels, else px).
    pub photometric: bool,
    pub iterations: usize,
}

/// Stereo disparity with its slopes, bilinearly sampled between pixels.
struct Surface {
    d: Vec<f32>,
    gx: Vec<f32>,
    gy: Vec<f32>,
    w: usize,
    h: usize,
}

impl Surface {
    /// The surface of `d` (bilinear values and central-difference slopes; NaN where a neighbour is).
    fn new(d: Vec<f32>, w: usize, h: usize) -> Self {
        let mut gx = vec![f32::NAN; w * h];
        let mut gy = vec![f32::NAN; w * h];
        for y in 1..h.saturating_sub(1) {
            for x in 1..w.saturating_sub(1) {
                let k = y * w + x;
                gx[k] = 0.5 * (d[k + 1] - d[k - 1]);
                gy[k] = 0.5 * (d[k + w] - d[k - w]);
            }
        }
        Surface { d, gx, gy, w, h }
    }

    /// Leaves out the pixels within `band` px of a step over `step` px or of a pixel without disparity
    /// (their slopes become NaN, so no sample there succeeds).
    fn without_edges(mut self, band: usize, step: f32) -> Self {
        let edge = edge_band(&self.d, self.w, self.h, band, step);
        for (g, near) in self.gx.iter_mut().zip(edge) {
            if near {
                *g = f32::NAN;
            }
        }
        self
    }

    /// A view as logarithms of its grey levels, so that the views' different gains become the
    /// residuals' constant offset. Not smoothed: smoothing mixes the two sides of an occlusion
    /// boundary, which differ between the views (a binomial σ = 1 px moved the fit 0.3–0.8 px off the
    /// true transform on the simulator; unsmoothed, 0.02–0.14 px).
    fn log_grey(grey: &[f32], w: usize, h: usize) -> Surface {
        let logs: Vec<f32> = grey.iter().map(|g| (g.max(0.0) + 1.0).ln()).collect();
        Surface::new(logs, w, h)
    }

    /// (d, ∂d/∂x, ∂d/∂y) at (x, y), where all four neighbours have them.
    fn at(&self, x: f64, y: f64) -> Option<(f64, f64, f64)> {
        let (fx, fy) = (x.floor(), y.floor());
        if fx < 0.0 || fy < 0.0 || fx + 1.0 >= self.w as f64 || fy + 1.0 >= self.h as f64 {
            return None;
        }
        let (ax, ay) = ((x - fx) as f32, (y - fy) as f32);
        let k = fy as usize * self.w + fx as usize;
        let bilinear = |m: &[f32]| {
            let top = m[k] * (1.0 - ax) + m[k + 1] * ax;
            let bottom = m[k + self.w] * (1.0 - ax) + m[k + self.w + 1] * ax;
            top * (1.0 - ay) + bottom * ay
        };
        let (d, gx, gy) = (bilinear(&self.d), bilinear(&self.gx), bilinear(&self.gy));
        (d.is_finite() && gx.is_finite() && gy.is_finite()).then_some((d as f64, gx as f64, gy as f64))
    }
}

/// Pixels within `band` px (along rows and columns) of a step over `step` px between neighbours, or
/// of a neighbour without disparity.
fn edge_band(d: &[f32], w: usize, h: usize, band: usize, step: f32) -> Vec<bool> {
    let stepped = |a: f32, b: f32| !(a - b).abs().le(&step);
    let mut edge = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            let right = x + 1 < w && stepped(d[k], d[k + 1]);
            let down = y + 1 < h && stepped(d[k], d[k + w]);
            if right || down || !d[k].is_finite() {
                edge[k] = true;
                if right {
                    edge[k + 1] = true;
                }
                if down {
                    edge[k + w] = true;
                }
            }
        }
    }
    if band == 0 {
        return edge;
    }
    // Dilate along the rows, then along the columns.
    let mut out = edge.clone();
    for y in 0..h {
        spread(&edge[y * w..(y + 1) * w], &mut out[y * w..(y + 1) * w], band);
    }
    let mut column = vec![false; h];
    let mut spread_column = vec![false; h];
    for x in 0..w {
        for y in 0..h {
            column[y] = out[y * w + x];
        }
        spread_column.copy_from_slice(&column);
        spread(&column, &mut spread_column, band);
        for y in 0..h {
            out[y * w + x] = spread_column[y];
        }
    }
    out
}

/// Marks in `out` every place within `reach` of a marked place of `line`.
fn spread(line: &[bool], out: &mut [bool], reach: usize) {
    let mut since = usize::MAX / 2;
    for (i, marked) in line.iter().enumerate() {
        since = if *marked { 0 } else { since + 1 };
        out[i] |= since <= reach;
    }
    since = usize::MAX / 2;
    for (i, marked) in line.iter().enumerate().rev() {
        since = if *marked { 0 } else { since + 1 };
        out[i] |= since <= reach;
    }
}

/// Projection into ZED-left as (x, y, disparity), and its derivative by a small motion (translation τ,
/// rotation ω) of the point: p + ω×p + τ.
pub(crate) fn project_with_motion_derivative(
    reg: &Registration,
    p: &Point3<f64>,
) -> (Vector3<f64>, Matrix3x6<f64>) {
    let (fx, fy, fb) = (reg.zed.fx, reg.zed.fy, reg.focal * reg.baseline);
    let iz = 1.0 / p.z;
    #[rustfmt::skip]
    let by_point = Matrix3::new(
        fx * iz, 0.0, -fx * p.x * iz * iz,
        0.0, fy * iz, -fy * p.y * iz * iz,
        0.0, 0.0, -fb * iz * iz,
    );
    #[rustfmt::skip]
    let by_motion = Matrix3x6::new(
        1.0, 0.0, 0.0, 0.0, p.z, -p.y,
        0.0, 1.0, 0.0, -p.z, 0.0, p.x,
        0.0, 0.0, 1.0, p.y, -p.x, 0.0,
    );
    (project(reg, p), by_point * by_motion)
}

/// The projection alone.
pub(crate) fn project(reg: &Registration, p: &Point3<f64>) -> Vector3<f64> {
    let iz = 1.0 / p.z;
    Vector3::new(
        reg.zed.fx * p.x * iz + reg.zed.cx,
        reg.zed.fy * p.y * iz + reg.zed.cy,
        reg.focal * reg.baseline * iz,
    )
}

/// The valid depth points of every `sample`-th depth pixel, in the depth camera's frame.
pub fn depth_points(reg: &Registration, depth: &DepthMetres, sample: usize) -> Vec<Point3<f64>> {
    sampled_points(reg, depth, sample)
        .into_iter()
        .map(|(p, _)| p)
        .collect()
}

/// [`depth_points`] with each one's depth pixel index.
fn sampled_points(reg: &Registration, depth: &DepthMetres, sample: usize) -> Vec<(Point3<f64>, usize)> {
    let c = &reg.depth_camera;
    let sample = sample.max(1);
    (0..depth.height)
        .step_by(sample)
        .flat_map(|v| (0..depth.width).step_by(sample).map(move |u| (u, v)))
        .filter_map(|(u, v)| {
            let k = v * depth.width + u;
            let z = depth.data[k] as f64;
            (z.is_finite() && z > 0.0).then(|| {
                (
                    Point3::new((u as f64 - c.cx) / c.fx * z, (v as f64 - c.cy) / c.fy * z, z),
                    k,
                )
            })
        })
        .collect()
}

/// Mean ZED-left image motion (px) of `points` (depth camera frame) between transforms `a` and `b`.
pub fn image_motion(
    reg: &Registration,
    points: &[Point3<f64>],
    a: &Isometry3<f64>,
    b: &Isometry3<f64>,
) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for p in points {
        let (pa, pb) = (a * p, b * p);
        if pa.z <= 0.0 || pb.z <= 0.0 {
            continue;
        }
        let (qa, qb) = (project(reg, &pa), project(reg, &pb));
        sum += (qa.x - qb.x).hypot(qa.y - qb.y);
        n += 1;
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// A small motion (τ, ω) as an isometry.
pub fn motion(v: &Vector6<f64>) -> Isometry3<f64> {
    Isometry3::new(v.fixed_rows::<3>(0).into(), v.fixed_rows::<3>(3).into())
}

/// The coarse stage: the motion that undoes the tile shifts the check measured ([`crate::check`]: each
/// tile's registered disparity lies `(dx, dy)` off stereo's, `dd` below it), least squares over the
/// points projecting into the measured tiles, each tile weighted by its compared pixels. The tile
/// search reaches ±24 px where the surface fit's reach is a leaf's edge blur; it is exact to ~1–2 px.
fn undo_tile_shifts(
    reg: &Registration,
    points: &[Point3<f64>],
    shifts: &Misalignment,
) -> Option<Isometry3<f64>> {
    let tiles = &shifts.tiles;
    let in_tile: Vec<(usize, Matrix3x6<f64>)> = points
        .iter()
        .filter_map(|p| {
            let p = reg.mech_to_zed * p;
            if p.z <= 0.0 {
                return None;
            }
            let (at, j) = project_with_motion_derivative(reg, &p);
            let tile = tiles.iter().position(|t| {
                (t.x.0 as f64..t.x.1 as f64).contains(&at.x) && (t.y.0 as f64..t.y.1 as f64).contains(&at.y)
            })?;
            Some((tile, j))
        })
        .collect();
    let mut counts = vec![0usize; tiles.len()];
    for (tile, _) in &in_tile {
        counts[*tile] += 1;
    }
    let mut normal = SMatrix::<f64, 6, 6>::zeros();
    let mut rhs = Vector6::<f64>::zeros();
    for (tile, j) in &in_tile {
        let t = &tiles[*tile];
        let weight = t.pixels as f64 / counts[*tile] as f64;
        // Where the points are now minus where stereo says they belong.
        let shift = Vector3::new(t.dx as f64, t.dy as f64, -t.dd as f64);
        normal += j.transpose() * j * weight;
        rhs += j.transpose() * shift * weight;
    }
    let damping = 1e-6 * normal.trace();
    let step = (normal + SMatrix::<f64, 6, 6>::identity() * damping)
        .cholesky()?
        .solve(&-rhs);
    Some(motion(&step) * reg.mech_to_zed)
}

/// The points (depth camera frame) both views see: not more than 0.5 px of disparity behind the nearest
/// surface at their pixel — in ZED-left `reg`'s registered disparity `front`, in ZED-right the points'
/// own nearest. A point a view does not see (hidden behind a leaf) looks like the leaf there: no
/// evidence, only bias (pepper's estimates crept 0.48 px from the true transform over 30 frames with
/// the left view's test alone, 0.04 px with both).
fn visible_in_both(reg: &Registration, points: &[Point3<f64>], front: &[f32]) -> Vec<usize> {
    let (w, h) = (reg.zed.width, reg.zed.height);
    let pixel = |x: f64, y: f64| {
        let (x, y) = (x.round(), y.round());
        (x >= 0.0 && y >= 0.0 && (x as usize) < w && (y as usize) < h).then(|| y as usize * w + x as usize)
    };
    let projected: Vec<Option<Vector3<f64>>> = points
        .iter()
        .map(|p| {
            let q = reg.mech_to_zed * p;
            (q.z > 0.0).then(|| project(reg, &q))
        })
        .collect();
    // The right view's nearest disparity per pixel, from the points themselves, spread over 3×3 so
    // that the sampling's gaps do not pass for holes.
    let mut splatted = vec![f32::NEG_INFINITY; w * h];
    for at in projected.iter().flatten() {
        if let Some(k) = pixel(at.x - at.z, at.y) {
            splatted[k] = splatted[k].max(at.z as f32);
        }
    }
    let mut right = vec![f32::NEG_INFINITY; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut m = f32::NEG_INFINITY;
            for yy in y.saturating_sub(1)..(y + 2).min(h) {
                for xx in x.saturating_sub(1)..(x + 2).min(w) {
                    m = m.max(splatted[yy * w + xx]);
                }
            }
            right[y * w + x] = m;
        }
    }
    projected
        .iter()
        .enumerate()
        .filter(|(_, at)| {
            let Some(at) = at else { return false };
            let Some(k) = pixel(at.x, at.y) else { return false };
            let nearest = front[k] as f64;
            let left_sees = !(nearest.is_finite() && at.z < nearest - 0.5);
            let right_sees = pixel(at.x - at.z, at.y).is_some_and(|r| at.z >= right[r] as f64 - 0.5);
            left_sees && right_sees
        })
        .map(|(i, _)| i)
        .collect()
}

/// Robust weighting: full weight within `huber`, down-weighted beyond, left out beyond `cutoff`.
#[derive(Debug, Clone, Copy)]
struct Robust {
    huber: f64,
    cutoff: f64,
}

/// A Gauss–Newton fit's end.
struct Fit {
    transform: Isometry3<f64>,
    offset: f64,
    inliers: usize,
    median_residual: f64,
    iterations: usize,
}

/// Up to two residuals of one point, each with its derivative by the motion: one per channel (each
/// channel has its own constant offset).
type Terms = [Option<(f64, RowVector6<f64>)>; 2];

/// Gauss–Newton over the points for the motion and a constant offset of each channel's residuals.
/// `term` gives point `i`'s residuals (before the offsets) and their derivatives by the motion, from the
/// point in ZED-left, its projection (x, y, d) and the projection's derivative by the motion.
fn gauss_newton(
    reg: &Registration,
    points: &[Point3<f64>],
    start: Isometry3<f64>,
    robust: Robust,
    params: &AlignParams,
    term: impl Fn(usize, &Vector3<f64>, &Matrix3x6<f64>) -> Terms,
) -> Result<Fit, AlignError> {
    let probes: Vec<Point3<f64>> = points.iter().step_by(points.len() / 500 + 1).copied().collect();
    let mut transform = start;
    let mut residuals = Vec::with_capacity(points.len());
    let (mut inliers, mut iterations, mut offset) = (0, 0, [0.0; 2]);
    for _ in 0..params.iterations {
        iterations += 1;
        let mut normal = SMatrix::<f64, 8, 8>::zeros();
        let mut rhs = SVector::<f64, 8>::zeros();
        residuals.clear();
        let mut fitting = 0;
        for (i, p) in points.iter().enumerate() {
            let p = transform * p;
            if p.z <= 0.0 {
                continue;
            }
            let (at, j) = project_with_motion_derivative(reg, &p);
            let before = residuals.len();
            for (channel, found) in term(i, &at, &j).into_iter().enumerate() {
                let Some((r, by_motion)) = found else {
                    continue;
                };
                let r = r - offset[channel];
                if r.abs() > robust.cutoff {
                    continue;
                }
                let mut a = SVector::<f64, 8>::zeros();
                a.fixed_rows_mut::<6>(0).copy_from(&by_motion.transpose());
                a[6 + channel] = -1.0;
                let weight = if r.abs() <= robust.huber {
                    1.0
                } else {
                    robust.huber / r.abs()
                };
                normal += a * a.transpose() * weight;
                rhs += a * (r * weight);
                residuals.push(r.abs());
            }
            fitting += usize::from(residuals.len() > before);
        }
        // Points with a residual within the cutoff in either channel.
        inliers = fitting;
        if inliers < params.min_points {
            return Err(AlignError::FewPoints {
                found: inliers,
                needed: params.min_points,
            });
        }
        // A channel no point used keeps its offset (its row is only the damping).
        for c in 6..8 {
            if normal[(c, c)] == 0.0 {
                normal[(c, c)] = 1.0;
            }
        }
        let damping = 1e-9 * normal.trace();
        let solved = (normal + SMatrix::<f64, 8, 8>::identity() * damping)
            .cholesky()
            .ok_or(AlignError::Degenerate)?
            .solve(&-rhs);
        let step: Vector6<f64> = solved.fixed_rows::<6>(0).into();
        offset[0] += solved[6];
        offset[1] += solved[7];
        let next = motion(&step) * transform;
        let moved = image_motion(reg, &probes, &transform, &next);
        transform = next;
        if moved < params.converged_px {
            break;
        }
    }
    let median_residual = if residuals.is_empty() {
        0.0
    } else {
        let mid = residuals.len() / 2;
        *residuals.select_nth_unstable_by(mid, f64::total_cmp).1
    };
    Ok(Fit {
        transform,
        offset: offset[0],
        inliers,
        median_residual,
        iterations,
    })
}

/// The ZED's rectified views as grey levels (w×h each), for the photometric stage.
pub struct Views<'a> {
    pub left: &'a [f32],
    pub right: &'a [f32],
}

/// What a frame offers to align with, on the ZED-left grid (w×h): the disparity `reg` registered
/// from the depth, stereo's confident disparity (NaN elsewhere), the rectified views as grey levels;
/// and on the depth image's grid, the depth camera's own 2D image of the same capture as grey levels.
pub struct Evidence<'a> {
    pub registered: Option<&'a [f32]>,
    pub stereo: Option<&'a [f32]>,
    pub views: Option<Views<'a>>,
    pub texture: Option<&'a [f32]>,
}

/// Finds the transform under which `depth`'s points fit the evidence, starting from `reg`'s transform:
/// with the registered and stereo disparities, first the motion undoing the tile shifts between them
/// (when they are over `coarse_px`); with stereo, the transform that puts the points on its surface;
/// with the views, then the one under which each point looks the same in both.
pub fn align(
    reg: &Registration,
    depth: &DepthMetres,
    evidence: Evidence,
    params: &AlignParams,
) -> Result<Alignment, AlignError> {
    let Evidence {
        registered,
        stereo,
        views,
        texture,
    } = evidence;
    let (w, h) = (reg.zed.width, reg.zed.height);
    let views_given = views.is_some();
    let surface = stereo.map(|s| {
        assert_eq!(s.len(), w * h, "stereo disparity of the ZED-left size");
        Surface::new(s.to_vec(), w, h).without_edges(params.edge_band, params.edge_step)
    });
    let sampled = sampled_points(reg, depth, params.sample);
    let points: Vec<Point3<f64>> = sampled.iter().map(|(p, _)| *p).collect();
    // Each point's ln grey level in the depth camera's own image.
    let textures: Option<Vec<f64>> = texture.map(|t| {
        assert_eq!(
            t.len(),
            depth.width * depth.height,
            "texture of the depth image's size"
        );
        sampled
            .iter()
            .map(|(_, k)| (t[*k].max(0.0) as f64 + 1.0).ln())
            .collect()
    });
    let start = reg.mech_to_zed;
    // Stereo's disparities may be off by a constant (its own calibration, sub-pixel bias): the offset,
    // so that it is not taken for a motion along the optical axis.
    let geometric = |at: &Vector3<f64>, j: &Matrix3x6<f64>| {
        let (d, gx, gy) = surface.as_ref()?.at(at.x, at.y)?;
        if gx.hypot(gy) > params.max_slope {
            return None;
        }
        // The point's disparity minus the surface's under its image motion.
        Some((at.z - d, j.row(2) - j.row(0) * gx - j.row(1) * gy))
    };
    let geometric = |_: usize, at: &Vector3<f64>, j: &Matrix3x6<f64>| [geometric(at, j), None];
    let robust = Robust {
        huber: params.huber,
        cutoff: params.cutoff,
    };
    let tiles = match (registered, stereo) {
        (Some(registered), Some(stereo)) => misalignment(registered, stereo, w, h, &CheckParams::default()),
        _ => None,
    };
    let coarse = tiles
        .as_ref()
        .filter(|m| m.error_px > params.coarse_px)
        .and_then(|m| undo_tile_shifts(reg, &points, m));
    let from = coarse.unwrap_or(start);
    // Near the transform the photometric stage alone: stereo's surface pulls the slide the views
    // cannot see towards its own edge errors (spinach: 1.9 px at the true transform, 0.2 px without).
    let skip_geometric = views.is_some() && tiles.as_ref().is_some_and(|m| m.error_px <= params.geometric_px);
    let mut fit = match surface {
        Some(_) if !skip_geometric => Some(gauss_newton(reg, &points, from, robust, params, geometric)?),
        _ => None,
    };
    let stereo_offset = fit.as_ref().map(|f| -f.offset);
    if let Some(views) = views {
        assert_eq!(
            (views.left.len(), views.right.len()),
            (w * h, w * h),
            "views of the ZED-left size"
        );
        let (left, right) = (
            Surface::log_grey(views.left, w, h),
            Surface::log_grey(views.right, w, h),
        );
        let from = fit.as_ref().map_or(start, |f| f.transform);
        let seen = match registered {
            Some(front) => visible_in_both(reg, &points, front),
            None => (0..points.len()).collect(),
        };
        let seen_textures: Option<Vec<f64>> = textures.map(|t| seen.iter().map(|&i| t[i]).collect());
        let photometric = |i: usize, at: &Vector3<f64>, j: &Matrix3x6<f64>| {
            let Some((l, lx, ly)) = left.at(at.x, at.y) else {
                return [None, None];
            };
            // ln grey level in the left view minus the right view's at the point's disparity, and
            // minus the depth camera's own at the point.
            let views = right
                .at(at.x - at.z, at.y)
                .map(|(r, rx, ry)| (l - r, j.row(0) * (lx - rx) + j.row(1) * (ly - ry) + j.row(2) * rx));
            let texture = seen_textures
                .as_ref()
                .map(|t| (l - t[i], j.row(0) * lx + j.row(1) * ly));
            [views, texture]
        };
        let robust = Robust {
            huber: params.photometric_huber,
            cutoff: params.photometric_cutoff,
        };
        let seen: Vec<Point3<f64>> = seen.iter().map(|&i| points[i]).collect();
        fit = Some(gauss_newton(reg, &seen, from, robust, params, photometric)?);
    }
    let fit = fit.ok_or(AlignError::NothingToAlignWith)?;
    Ok(Alignment {
        transform: fit.transform,
        error_px: image_motion(reg, &points, &start, &fit.transform),
        points: points.len(),
        inliers: fit.inliers,
        median_residual: fit.median_residual,
        stereo_offset,
        photometric: views_given,
        iterations: fit.iterations,
    })
}
