//! Dense disparity from a matched map: matches the images contradict are rejected first (beside
//! depth edges, where SGM gives the ground a leaf hides some disparity), then what matching rejected
//! is filled without inventing surfaces — ground (also behind leaves) from the ground's plane, holes
//! between two sides of one surface interpolated, never across a depth edge, and what nothing tells
//! left empty — filled pixels refined by a colour-guided weighted median of their neighbours, and
//! rejected matches the fill left empty given back where the surface around agrees; each pixel keeps
//! its [`Source`], so users can keep only the matched ones.

use image::RgbImage;

use crate::DisparityMap;

/// Where a pixel's disparity came from (the values of the published mono8 source image).
pub use plantstereo_msgs::plantstereo::StereoSource as Source;

/// A plane of the scene in disparity space, d = a·x + b·y + c (1/Z of a plane is linear in the
/// image, and d = f·B/Z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisparityPlane {
    pub a: f32,
    pub b: f32,
    pub c: f32,
}

impl DisparityPlane {
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.a * x as f32 + self.b * y as f32 + self.c
    }

    /// The plane through three points (x, y, d); `None` when they are collinear.
    fn through(p: [(f32, f32, f32); 3]) -> Option<Self> {
        let (u, v) = (
            [p[1].0 - p[0].0, p[1].1 - p[0].1, p[1].2 - p[0].2],
            [p[2].0 - p[0].0, p[2].1 - p[0].1, p[2].2 - p[0].2],
        );
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        if n[2].abs() < 1e-6 {
            return None;
        }
        let (a, b) = (-n[0] / n[2], -n[1] / n[2]);
        Some(DisparityPlane {
            a,
            b,
            c: p[0].2 - a * p[0].0 - b * p[0].1,
        })
    }
}

/// The ground: the plane most matched pixels lie on (within `tolerance` px), by RANSAC over a grid
/// sample of the map, refined by least squares over its inliers; `None` unless it holds a fifth of the
/// sample (deterministic: a fixed seed).
pub fn ground_plane(map: &DisparityMap, tolerance: f32) -> Option<DisparityPlane> {
    let (w, h) = (map.width, map.height);
    let sample: Vec<(f32, f32, f32)> = (0..h)
        .step_by(4)
        .flat_map(|y| (0..w).step_by(4).map(move |x| (x, y)))
        .filter_map(|(x, y)| {
            let d = map.data[y * w + x];
            d.is_finite().then_some((x as f32, y as f32, d))
        })
        .collect();
    if sample.len() < 50 {
        return None;
    }
    let inliers = |p: &DisparityPlane| {
        sample
            .iter()
            .filter(|(x, y, d)| (p.a * x + p.b * y + p.c - d).abs() <= tolerance)
            .count()
    };
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut pick = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        sample[(state >> 33) as usize % sample.len()]
    };
    let mut best: Option<(usize, DisparityPlane)> = None;
    for _ in 0..200 {
        let Some(plane) = DisparityPlane::through([pick(), pick(), pick()]) else {
            continue;
        };
        let n = inliers(&plane);
        if best.is_none_or(|(m, _)| n > m) {
            best = Some((n, plane));
        }
    }
    let (count, plane) = best?;
    if count * 5 < sample.len() {
        return None;
    }
    // Least squares over the inliers: the normal equations of d = a·x + b·y + c.
    let (mut m, mut r) = ([[0.0f64; 3]; 3], [0.0f64; 3]);
    for (x, y, d) in sample
        .iter()
        .filter(|(x, y, d)| (plane.a * x + plane.b * y + plane.c - d).abs() <= tolerance)
    {
        let v = [*x as f64, *y as f64, 1.0];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += v[i] * v[j];
            }
            r[i] += v[i] * *d as f64;
        }
    }
    let solved = solve3(m, r)?;
    Some(DisparityPlane {
        a: solved[0] as f32,
        b: solved[1] as f32,
        c: solved[2] as f32,
    })
}

/// `m · x = r` by Cramer's rule; `None` when singular.
fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(m);
    if d.abs() < 1e-9 {
        return None;
    }
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut mk = m;
        for i in 0..3 {
            mk[i][k] = r[i];
        }
        *o = det(mk) / d;
    }
    Some(out)
}

/// How matches are checked ([`photometric_check`]) and holes filled ([`fill`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DenseParams {
    /// Two sides of a hole closer than this (px) are one surface: interpolated between; farther apart
    /// they are a depth edge: filled from the far side.
    pub edge_step: f32,
    /// Matched pixels of the background side used for its slope (0: constant fill).
    pub slope_pixels: usize,
    /// Half size of the colour-guided median window over filled pixels (0: none).
    pub refine_radius: usize,
    /// Colour distance (0–255 per channel, Euclidean) at which a neighbour's weight falls to e^-½.
    pub colour_sigma: f32,
    /// A hole's side within this (px) of the ground plane is ground: the hole follows the plane there
    /// (0: no plane).
    pub plane_tolerance: f32,
    /// At a depth edge, pixels of the near side's part continued from it (0: none).
    pub near_fill: usize,
    /// [`densify`]: matches near a depth edge whose photometric error ([`photometric_check`]) exceeds
    /// this many times the matches' median are rejected before the fill (0: none).
    pub mismatch_factor: f32,
    /// Half size (px) of the error's window.
    pub mismatch_radius: usize,
    /// Colour distance (sum over RGB) at which a window pixel's weight falls to 1/e.
    pub mismatch_colour_gamma: f32,
    /// A match is checked when a depth edge lies within this many pixels on its row.
    pub mismatch_reach: usize,
}

impl Default for DenseParams {
    fn default() -> Self {
        DenseParams {
            edge_step: 1.0,
            slope_pixels: 8,
            refine_radius: 2,
            colour_sigma: 14.0,
            plane_tolerance: 0.75,
            near_fill: 4,
            mismatch_factor: 2.0,
            mismatch_radius: 2,
            mismatch_colour_gamma: 10.0,
            mismatch_reach: 16,
        }
    }
}

/// A dense disparity map and each pixel's [`Source`] (row-major, as the map).
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    pub map: DisparityMap,
    pub source: Vec<u8>,
}

/// Fills the invalid pixels of `matched` (NaN) guided by the left image. The ground is the plane most
/// matched pixels lie on ([`ground_plane`]). Rows are independent: a hole is a run of invalid pixels;
/// with both sides on the ground it follows the plane; with sides closer than `edge_step` it is
/// interpolated; at a depth edge it splits where its colours turn from one side's to the other's: the
/// far part (the occlusion) follows the ground plane when its side is ground and stays empty
/// otherwise (what hides behind a leaf is not known), the near part is continued `near_fill` pixels;
/// at the right border the last surface continues along its slope, the left border (which the right
/// camera does not see) stays empty. Then every interpolated or border-filled pixel takes the
/// colour-weighted median of the matched and filled pixels around it — for a border fill only of those
/// no nearer than itself.
pub fn fill(matched: &DisparityMap, left: &RgbImage, params: &DenseParams) -> Dense {
    let (w, h) = (matched.width, matched.height);
    assert_eq!(
        (left.width() as usize, left.height() as usize),
        (w, h),
        "the guide image has the map's size"
    );
    let mut data = matched.data.clone();
    let mut source: Vec<u8> = matched
        .data
        .iter()
        .map(|d| if d.is_finite() { Source::Matched } else { Source::None } as u8)
        .collect();
    let plane = (params.plane_tolerance > 0.0)
        .then(|| ground_plane(matched, params.plane_tolerance))
        .flatten();
    let pixels = left.as_raw();
    for y in 0..h {
        let row = y * w..(y + 1) * w;
        let guide = &pixels[3 * row.start..3 * row.end];
        let ground = plane.map(|p| RowPlane { plane: p, y });
        fill_row(&mut data[row.clone()], &mut source[row], guide, ground, params);
    }
    if params.refine_radius > 0 {
        data = refine(&data, &source, left, w, h, params);
    }
    Dense {
        map: DisparityMap {
            width: w,
            height: h,
            data,
        },
        source,
    }
}

impl Dense {
    /// Empties (NaN, [`Source::None`]) every pixel whose disparity lies outside `lo..=hi`: a fill that
    /// continued a surface past the searched range, which a DisparityImage of that range cannot carry
    /// (below its `min_disparity` reads as invalid). Matches lie inside by construction.
    pub fn within(&mut self, lo: f32, hi: f32) -> usize {
        let mut emptied = 0;
        for (d, s) in self.map.data.iter_mut().zip(&mut self.source) {
            if d.is_finite() && !(lo..=hi).contains(d) {
                *d = f32::NAN;
                *s = Source::None as u8;
                emptied += 1;
            }
        }
        emptied
    }
}

/// Half size of the neighbourhood that decides whether a rejected match comes back, how many of its
/// pixels must have a disparity, and how many times the decision is repeated (each round reaches
/// one window further into a vein or along a stem).
const RESTORE_RADIUS: usize = 2;
const RESTORE_SUPPORT: usize = 12;
const RESTORE_ROUNDS: usize = 2;

/// The dense map of a matched map and its pair: matches the images contradict are rejected
/// ([`photometric_check`]), the holes filled ([`fill`]), and then a rejected match the fill left empty
/// comes back where the surface around it agrees with it to 1 px (the median of the disparities in
/// its 5×5 window, at least 12 of them): fine texture the cameras see a little differently (veins,
/// pebbles) keeps its matches, while in an occlusion the neighbours were rejected too or lie on the
/// far surface.
pub fn densify(matched: &DisparityMap, left: &RgbImage, right: &RgbImage, params: &DenseParams) -> Dense {
    if params.mismatch_factor <= 0.0 {
        return fill(matched, left, params);
    }
    let mut checked = matched.clone();
    photometric_check(&mut checked, left, right, params);
    let mut dense = fill(&checked, left, params);
    restore(matched, &mut dense);
    dense
}

/// [`densify`], then [`Dense::within`] the range `window` searched: what the stereo node publishes (a
/// DisparityImage of that range cannot carry a fill beyond it).
pub fn densify_for(
    matched: &DisparityMap,
    left: &RgbImage,
    right: &RgbImage,
    params: &DenseParams,
    window: crate::Window,
) -> Dense {
    let mut dense = densify(matched, left, right, params);
    let lo = window.min_disparity as f32;
    dense.within(lo, lo + window.num_disparities as f32 - 1.0);
    dense
}

/// Gives back each match of `matched` that `dense` left empty where the median of the disparities in
/// its 5×5 window (at least 12 of them) agrees with it to 1 px; twice, so a restored match can
/// support its neighbour.
fn restore(matched: &DisparityMap, dense: &mut Dense) {
    let (w, h) = (matched.width, matched.height);
    let r = RESTORE_RADIUS;
    let mut around = Vec::with_capacity((2 * r + 1) * (2 * r + 1));
    for _ in 0..RESTORE_ROUNDS {
        let mut back = Vec::new();
        for (k, own) in matched.data.iter().enumerate() {
            if dense.source[k] != Source::None as u8 || !own.is_finite() {
                continue;
            }
            let (x, y) = (k % w, k / w);
            around.clear();
            for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
                let row = &dense.map.data[yy * w..(yy + 1) * w];
                around.extend(
                    row[x.saturating_sub(r)..(x + r + 1).min(w)]
                        .iter()
                        .filter(|d| d.is_finite()),
                );
            }
            if around.len() < RESTORE_SUPPORT {
                continue;
            }
            let mid = around.len() / 2;
            let (_, median, _) = around.select_nth_unstable_by(mid, f32::total_cmp);
            if (own - *median).abs() <= 1.0 {
                back.push(k);
            }
        }
        if back.is_empty() {
            break;
        }
        for k in back {
            dense.map.data[k] = matched.data[k];
            dense.source[k] = Source::Matched as u8;
        }
    }
}

/// Rejects (sets to NaN) the matches the images contradict; returns how many. Per matched pixel
/// within `mismatch_reach` px of a depth edge on its row (valid disparities more than 2 px apart):
/// the colour-weighted mean over its (2r+1)² window of the RGB difference (sum over channels) between
/// the left image and the right image sampled at x − d (linear between pixels), weights
/// exp(−colour distance / `mismatch_colour_gamma`) so that a leaf's border is judged by the leaf;
/// above `mismatch_factor` × the median error of the matches (over every 4th pixel of every 4th row),
/// and at least a grey level per channel, it goes; a factor of 0 (or NaN) checks nothing.
///
/// What it catches (simulator, all presets, frame 0): the pixels only the left camera sees — the
/// ground a leaf hides from the right camera — which SGM's paths give some disparity and the
/// left-right check, made from the same costs, keeps; there the shifted window lands on unrelated
/// ground. Unweighted, at integer disparities and everywhere, 2× the median removed 93–95 % of the
/// matches more than 3 px off and 3–5 % of those within 1 px (veins, stems, pebbles: fine texture
/// half a pixel of rounding misaligns); sampled between pixels, weighted and only near depth edges it
/// removes 78–85 % of them and 0.5–1 % of the good ones.
pub fn photometric_check(
    map: &mut DisparityMap,
    left: &RgbImage,
    right: &RgbImage,
    params: &DenseParams,
) -> usize {
    use rayon::prelude::*;
    if params.mismatch_factor.is_nan() || params.mismatch_factor <= 0.0 {
        return 0;
    }
    let (w, h) = (map.width, map.height);
    assert_eq!(
        (left.dimensions(), right.dimensions()),
        ((w as u32, h as u32), (w as u32, h as u32)),
        "the images have the map's size"
    );
    let (lp, rp) = (left.as_raw(), right.as_raw());
    let r = params.mismatch_radius as i64;
    // Integer weights: 256·exp(−colour distance / γ).
    let weight: Vec<u32> = (0..=765)
        .map(|c| {
            (256.0 * (-(c as f32) / params.mismatch_colour_gamma.max(f32::MIN_POSITIVE)).exp()).round() as u32
        })
        .collect();
    // The error at (x, y) for disparity d, in 1/16 grey levels: d in 1/16 px, the right sample for
    // left column xx between xx − whole − 1 (weight frac/16) and xx − whole.
    let error = |x: usize, y: usize, d: f32| -> u32 {
        let sixteenths = (d * 16.0).round() as i64;
        let (whole, frac) = (sixteenths >> 4, (sixteenths & 15) as i32);
        // Left columns whose two right samples (xx − whole − 1, xx − whole) lie in the image.
        let x0 = (x as i64 - r).max(whole + 1).max(0);
        let x1 = (x as i64 + r).min(w as i64 - 1).min(w as i64 - 1 + whole);
        let (y0, y1) = ((y as i64 - r).max(0), (y as i64 + r).min(h as i64 - 1));
        if x0 > x1 {
            return u32::MAX;
        }
        let k = 3 * (y * w + x);
        let centre = [lp[k] as i32, lp[k + 1] as i32, lp[k + 2] as i32];
        let (mut sum, mut norm) = (0u64, 0u64);
        for yy in y0..=y1 {
            let row = yy as usize * w;
            let l = &lp[3 * (row + x0 as usize)..3 * (row + x1 as usize + 1)];
            let rr = &rp[3 * (row + (x0 - whole - 1) as usize)..3 * (row + (x1 - whole) as usize + 1)];
            for (i, p) in l.chunks_exact(3).enumerate() {
                let (mut distance, mut e) = (0i32, 0i32);
                for c in 0..3 {
                    let v = p[c] as i32;
                    distance += (v - centre[c]).abs();
                    let sample = frac * rr[3 * i + c] as i32 + (16 - frac) * rr[3 * i + 3 + c] as i32;
                    e += (16 * v - sample).abs();
                }
                let wq = weight[distance as usize] as u64;
                sum += wq * e as u64;
                norm += wq;
            }
        }
        (sum / norm.max(1)) as u32
    };
    // The typical error of a match: the median over every fourth pixel of every fourth row.
    let mut sample: Vec<u32> = (0..h)
        .step_by(4)
        .flat_map(|y| (0..w).step_by(4).map(move |x| (x, y)))
        .filter_map(|(x, y)| {
            let d = map.data[y * w + x];
            d.is_finite().then(|| error(x, y, d)).filter(|&e| e != u32::MAX)
        })
        .collect();
    if sample.is_empty() {
        return 0;
    }
    let mid = sample.len() / 2;
    let (_, median, _) = sample.select_nth_unstable(mid);
    // At least a grey level per channel (3·16 sixteenths): on noise-free images the median is about
    // the rounding of 8-bit pixels.
    let limit = ((params.mismatch_factor as f64 * *median as f64) as u64).max(48);
    // The matches within `reach` of a depth edge on their row, checked against it.
    let reach = params.mismatch_reach;
    let rejected: Vec<usize> = map
        .data
        .par_chunks(w)
        .enumerate()
        .flat_map_iter(|(y, row)| {
            let (lo, hi) = window_extremes(row, reach);
            let mut out = Vec::new();
            for x in 0..w {
                let d = row[x];
                if d.is_finite() && hi[x] - lo[x] > 2.0 && error(x, y, d) as u64 > limit {
                    out.push(y * w + x);
                }
            }
            out
        })
        .collect();
    for &k in &rejected {
        map.data[k] = f32::NAN;
    }
    rejected.len()
}

/// The least and largest finite value of `row` within `reach` of each position (the window clipped to
/// the row; `f32::MAX` and `f32::MIN` where it holds none), in O(1) a position: van Herk / Gil–Werman
/// running extremes over blocks of the window's length.
fn window_extremes(row: &[f32], reach: usize) -> (Vec<f32>, Vec<f32>) {
    let w = row.len();
    // A window reaching past the row on both sides is the whole row.
    let reach = reach.min(w);
    let span = 2 * reach + 1;
    let low = |d: f32| if d.is_finite() { d } else { f32::MAX };
    let high = |d: f32| if d.is_finite() { d } else { f32::MIN };
    // Padded by `reach` on both sides so every window is `span` long: position x's window is
    // padded[x..x + span].
    let n = w + 2 * reach;
    let at = |i: usize| {
        if i >= reach && i < reach + w {
            row[i - reach]
        } else {
            f32::NAN
        }
    };
    let (mut prefix, mut suffix) = (vec![(0f32, 0f32); n], vec![(0f32, 0f32); n]);
    for i in 0..n {
        let v = at(i);
        prefix[i] = match i % span {
            0 => (low(v), high(v)),
            _ => (prefix[i - 1].0.min(low(v)), prefix[i - 1].1.max(high(v))),
        };
    }
    for i in (0..n).rev() {
        let v = at(i);
        suffix[i] = match (i + 1) % span == 0 || i + 1 == n {
            true => (low(v), high(v)),
            false => (suffix[i + 1].0.min(low(v)), suffix[i + 1].1.max(high(v))),
        };
    }
    // A window starting at i ends at i + span − 1: the suffix of i's block and the prefix of the next.
    (0..w)
        .map(|x| {
            let (a, b) = (suffix[x], prefix[x + span - 1]);
            (a.0.min(b.0), a.1.max(b.1))
        })
        .unzip()
}

/// The ground plane on one row.
#[derive(Debug, Clone, Copy)]
struct RowPlane {
    plane: DisparityPlane,
    y: usize,
}

impl RowPlane {
    fn at(&self, x: usize) -> f32 {
        self.plane.at(x, self.y)
    }
}

/// One row's holes (`guide`: the row's RGB bytes).
fn fill_row(
    row: &mut [f32],
    source: &mut [u8],
    guide: &[u8],
    ground: Option<RowPlane>,
    params: &DenseParams,
) {
    let w = row.len();
    let mut x = 0;
    while x < w {
        if row[x].is_finite() {
            x += 1;
            continue;
        }
        let start = x;
        while x < w && !row[x].is_finite() {
            x += 1;
        }
        let end = x; // the hole is start..end
        let left = start.checked_sub(1).map(|i| row[i]);
        let right = (end < w).then(|| row[end]);
        match (left, right) {
            (Some(a), Some(b))
                if ground.is_some_and(|g| {
                    (a - g.at(start - 1)).abs() <= params.plane_tolerance
                        && (b - g.at(end)).abs() <= params.plane_tolerance
                }) =>
            {
                let g = ground.expect("checked");
                for x in start..end {
                    row[x] = g.at(x);
                    source[x] = Source::Plane as u8;
                }
            }
            (Some(a), Some(b)) if (a - b).abs() < params.edge_step => {
                let n = (end - start + 1) as f32;
                for (i, x) in (start..end).enumerate() {
                    let t = (i + 1) as f32 / n;
                    row[x] = a + (b - a) * t;
                    source[x] = Source::Interpolated as u8;
                }
            }
            (None, None) => {}
            (Some(a), Some(b)) => {
                // A depth edge: the left-right check rejected the occluded far surface and the near
                // surface's border. The split is where the hole's colours turn from one side's to the
                // other's; each part continues its own side.
                let split = colour_split(guide, start, end);
                let (from_left, from_right) = if a < b {
                    (
                        Side::new(start - 1, -1, Part::Far { near: b }),
                        Side::new(end, 1, Part::Near),
                    )
                } else {
                    (
                        Side::new(start - 1, -1, Part::Near),
                        Side::new(end, 1, Part::Far { near: a }),
                    )
                };
                extend(row, source, start..split, from_left, ground, params);
                extend(row, source, split..end, from_right, ground, params);
            }
            // At the right border the right camera still sees the row (x − d < w): its last surface
            // continues. At the left border it sees nothing left of the first match (x − d < 0 there):
            // left empty, as nothing there is seen by both cameras.
            (Some(_), None) => extend(
                row,
                source,
                start..end,
                Side::new(start - 1, -1, Part::Border),
                ground,
                params,
            ),
            (None, Some(_)) => {}
        }
    }
}

/// Which part of a hole a side continues.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Part {
    /// The far part of a depth edge (the occlusion), behind the near side's disparity.
    Far { near: f32 },
    /// The near part of a depth edge (the near surface's rejected border).
    Near,
    /// The row's end at the right image border.
    Border,
}

/// The matched side a part of a hole continues: its last pixel `anchor` (the side lies `dir` steps
/// away from the hole), and which part it fills.
#[derive(Debug, Clone, Copy)]
struct Side {
    anchor: usize,
    dir: i64,
    part: Part,
}

impl Side {
    fn new(anchor: usize, dir: i64, part: Part) -> Self {
        Side { anchor, dir, part }
    }
}

/// Fills `span` continuing `side`. A far part or the border follows the ground plane where the side
/// is ground (a far part capped behind the near side); otherwise a far part stays empty (what hides
/// behind a leaf is not known: another leaf, a stem), the border continues the side along its slope,
/// and a near part does so for `near_fill` pixels at most (by default 4: the leaf's border that the
/// left-right and photometric checks rejected; grown further, a leaf's edge spreads onto the ground
/// as flying points and false canopy).
fn extend(
    row: &mut [f32],
    source: &mut [u8],
    span: std::ops::Range<usize>,
    side: Side,
    ground: Option<RowPlane>,
    params: &DenseParams,
) {
    let on_ground = ground.filter(|g| {
        side.part != Part::Near && (row[side.anchor] - g.at(side.anchor)).abs() <= params.plane_tolerance
    });
    if let Some(g) = on_ground {
        for x in span {
            let mut d = g.at(x);
            if let Part::Far { near } = side.part {
                d = d.min(near - params.edge_step * 0.5);
            }
            row[x] = d.max(0.0);
            source[x] = Source::Plane as u8;
        }
        return;
    }
    let (span, kind) = match (side.part, side.dir) {
        (Part::Far { .. }, _) => return,
        (Part::Near, 1) => (
            span.end.saturating_sub(params.near_fill).max(span.start)..span.end,
            Source::Interpolated,
        ),
        (Part::Near, _) => (
            span.start..(span.start + params.near_fill).min(span.end),
            Source::Interpolated,
        ),
        (Part::Border, _) => (span, Source::Border),
    };
    let step = slope(row, source, side.anchor, side.dir, params.slope_pixels);
    let base = row[side.anchor];
    for x in span {
        row[x] = (base + step * (x as f32 - side.anchor as f32)).max(0.0);
        source[x] = kind as u8;
    }
}

/// Where a depth-edge hole `start..end` splits between its left and right sides: the position that
/// best separates the pixels like the left side's colour from those like the right side's (up to
/// four pixels of each side), a least-cost split over the run.
fn colour_split(guide: &[u8], start: usize, end: usize) -> usize {
    let w = guide.len() / 3;
    let colour = |x: usize| {
        let p = &guide[3 * x..3 * x + 3];
        [p[0] as f32, p[1] as f32, p[2] as f32]
    };
    let mean = |xs: &mut dyn Iterator<Item = usize>| {
        let (mut sum, mut n) = ([0.0f32; 3], 0.0f32);
        for x in xs {
            let c = colour(x);
            for i in 0..3 {
                sum[i] += c[i];
            }
            n += 1.0;
        }
        sum.map(|v| v / n.max(1.0))
    };
    let (l, r) = (
        mean(&mut (start.saturating_sub(4)..start)),
        mean(&mut (end..(end + 4).min(w))),
    );
    let dist = |c: [f32; 3], m: [f32; 3]| (0..3).map(|i| (c[i] - m[i]).powi(2)).sum::<f32>().sqrt();
    // cost(s) = Σ_{x<s} d(x, left) + Σ_{x≥s} d(x, right); s from start to end.
    let mut cost: f32 = (start..end).map(|x| dist(colour(x), r)).sum();
    let (mut best, mut best_cost) = (start, cost);
    for x in start..end {
        let c = colour(x);
        cost += dist(c, l) - dist(c, r);
        if cost < best_cost {
            (best, best_cost) = (x + 1, cost);
        }
    }
    best
}

/// The disparity change per pixel towards the hole of the matched pixels behind `anchor` (going
/// `dir` away from the hole): a least-squares line over up to `n` of them, 0 when too few.
fn slope(row: &[f32], source: &[u8], anchor: usize, dir: i64, n: usize) -> f32 {
    let mut points = Vec::with_capacity(n);
    let mut x = anchor as i64;
    while points.len() < n && (0..row.len() as i64).contains(&x) {
        let i = x as usize;
        if source[i] != Source::Matched as u8 {
            break;
        }
        points.push((x as f32 - anchor as f32, row[i]));
        x += dir;
    }
    if points.len() < 4 {
        return 0.0;
    }
    let m = points.len() as f32;
    let (sx, sy) = points.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / m, sy / m);
    let (num, den) = points.iter().fold((0.0, 0.0), |(n, d), (x, y)| {
        (n + (x - mx) * (y - my), d + (x - mx) * (x - mx))
    });
    if den <= 0.0 {
        0.0
    } else {
        num / den
    }
}

/// The colour-guided weighted median over the filled pixels.
fn refine(
    data: &[f32],
    source: &[u8],
    left: &RgbImage,
    w: usize,
    h: usize,
    params: &DenseParams,
) -> Vec<f32> {
    use rayon::prelude::*;
    let r = params.refine_radius as i64;
    let inv = 1.0 / (2.0 * params.colour_sigma * params.colour_sigma);
    // exp(−dist²/2σ²) by table over dist² / 16 (3·255² / 16 + 1 entries).
    let weights: Vec<f32> = (0..=(3 * 255 * 255) / 16 + 1)
        .map(|q| (-((q * 16) as f32) * inv).exp())
        .collect();
    let pixels = left.as_raw();
    let colour = |k: usize| {
        let p = &pixels[3 * k..3 * k + 3];
        [p[0] as i32, p[1] as i32, p[2] as i32]
    };
    let mut out = data.to_vec();
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let mut samples: Vec<(f32, f32)> = Vec::with_capacity(((2 * r + 1) * (2 * r + 1)) as usize);
        for (x, slot) in row.iter_mut().enumerate() {
            let k = y * w + x;
            let kind = source[k];
            if kind != Source::Border as u8 && kind != Source::Interpolated as u8 {
                continue;
            }
            let (own, c) = (data[k], colour(k));
            samples.clear();
            for dy in -r..=r {
                let yy = y as i64 + dy;
                if !(0..h as i64).contains(&yy) {
                    continue;
                }
                for dx in -r..=r {
                    let xx = x as i64 + dx;
                    if !(0..w as i64).contains(&xx) {
                        continue;
                    }
                    let j = yy as usize * w + xx as usize;
                    let d = data[j];
                    if !d.is_finite() || source[j] == Source::None as u8 {
                        continue;
                    }
                    // A border fill continues a surface: nothing nearer than it may pull it forward.
                    if kind == Source::Border as u8 && d > own + 0.5 {
                        continue;
                    }
                    let q = colour(j);
                    let dist2 = (c[0] - q[0]).pow(2) + (c[1] - q[1]).pow(2) + (c[2] - q[2]).pow(2);
                    samples.push((d, weights[dist2 as usize / 16]));
                }
            }
            if samples.is_empty() {
                continue;
            }
            samples.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
            let half = samples.iter().map(|s| s.1).sum::<f32>() / 2.0;
            let mut acc = 0.0;
            for (d, weight) in &samples {
                acc += weight;
                if acc >= half {
                    *slot = *d;
                    break;
                }
            }
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fills_beyond_the_searched_range_are_emptied() {
        let mut dense = Dense {
            map: map(5, &[vec![f32::NAN, 3.5, 10.0, 15.2, -0.5]]),
            source: [0, 2, 1, 3, 4].to_vec(),
        };
        assert_eq!(dense.within(0.0, 15.0), 2);
        let got: Vec<String> = dense.map.data.iter().map(|d| format!("{d}")).collect();
        assert_eq!(got, ["NaN", "3.5", "10", "NaN", "NaN"]);
        assert_eq!(dense.source, [0, 2, 1, 0, 0]);
    }

    #[test]
    fn window_extremes_are_the_finite_extremes_within_reach() {
        let mut rng = crate::TestRng(17);
        for (w, reach) in [
            (1usize, 0usize),
            (7, 0),
            (5, 16),
            (40, 1),
            (100, 16),
            (33, 16),
            (34, 16),
            (6, 1 << 40),
        ] {
            let row: Vec<f32> = (0..w)
                .map(|_| match rng.next() % 5 {
                    0 => f32::NAN,
                    k => (rng.next() % 300) as f32 / 4.0 + k as f32,
                })
                .collect();
            let (lo, hi) = window_extremes(&row, reach);
            for x in 0..w {
                let span = &row[x.saturating_sub(reach)..(x + reach + 1).min(w)];
                let finite = span.iter().copied().filter(|d| d.is_finite());
                let expected = (
                    finite.clone().fold(f32::MAX, f32::min),
                    finite.fold(f32::MIN, f32::max),
                );
                assert_eq!((lo[x], hi[x]), expected, "w {w}, reach {reach}, x {x}");
            }
        }
    }

    fn map(width: usize, rows: &[Vec<f32>]) -> DisparityMap {
        DisparityMap {
            width,
            height: rows.len(),
            data: rows.concat(),
        }
    }

    const N: f32 = f32::NAN;

    #[test]
    fn the_photometric_check_rejects_matches_the_images_contradict() {
        // A textured plane at disparity 10.25 (the left image is the right one shifted by 10.25 px,
        // sampled between pixels: unequal weights); the map has it right but for a 6×6 patch at 16.
        let (w, h) = (80usize, 40usize);
        // Periods of 27–42 px: linear sampling between pixels is close, a shift of 5 px is not.
        let texture = |x: f32, y: usize| {
            let y = y as f32;
            let v = 128.0 + 60.0 * (0.15 * x + 0.1 * y).sin() + 50.0 * (0.23 * x - 0.17 * y).sin();
            v.clamp(0.0, 255.0) as u8
        };
        let right = RgbImage::from_fn(w as u32, h as u32, |x, y| {
            let v = texture(x as f32, y as usize);
            image::Rgb([v, v / 2, 255 - v])
        });
        let left = RgbImage::from_fn(w as u32, h as u32, |x, y| {
            let v = texture(x as f32 - 10.25, y as usize);
            image::Rgb([v, v / 2, 255 - v])
        });
        let patch = |k: usize| (40..46).contains(&(k % w)) && (15..21).contains(&(k / w));
        let data: Vec<f32> = (0..w * h)
            .map(|k| {
                if k % w < 12 {
                    N
                } else if patch(k) {
                    16.0
                } else {
                    10.25
                }
            })
            .collect();
        let matched = DisparityMap {
            width: w,
            height: h,
            data,
        };
        let mut checked = matched.clone();
        let rejected = photometric_check(&mut checked, &left, &right, &DenseParams::default());
        let gone: Vec<usize> = (0..w * h)
            .filter(|&k| matched.data[k].is_finite() && checked.data[k].is_nan())
            .collect();
        assert_eq!(rejected, gone.len());
        assert!(
            gone.iter().all(|&k| patch(k)),
            "only the wrong patch goes: {gone:?}"
        );
        assert!(rejected >= 30, "{rejected} of the patch's 36");
        // The dense map takes the plane back over the patch.
        let dense = densify(&matched, &left, &right, &DenseParams::default());
        for k in (0..w * h).filter(|&k| patch(k)) {
            assert!(
                (dense.map.data[k] - 10.25).abs() < 0.01,
                "{k}: {}",
                dense.map.data[k]
            );
        }
        // All-invalid and flat inputs: nothing to judge, nothing rejected, no panic.
        let mut empty = DisparityMap {
            width: w,
            height: h,
            data: vec![N; w * h],
        };
        assert_eq!(
            photometric_check(&mut empty, &left, &right, &DenseParams::default()),
            0
        );
        let flat = RgbImage::from_pixel(w as u32, h as u32, image::Rgb([90, 90, 90]));
        let mut map = matched.clone();
        assert_eq!(
            photometric_check(&mut map, &flat, &flat, &DenseParams::default()),
            0
        );
    }

    #[test]
    fn rejected_matches_come_back_only_where_the_surface_around_agrees() {
        // A 10×10 surface at 20 with matches the fill left empty: (4, 4) at 20.5 (a vein: its
        // neighbours agree), (7, 4) at 35 (an occlusion's stray disparity: they do not), a 4×4 block
        // in a corner, and (0, 3), empty in both maps.
        let (w, h) = (10usize, 10usize);
        let mut matched = DisparityMap {
            width: w,
            height: h,
            data: vec![20.0; w * h],
        };
        matched.data[4 * w + 4] = 20.5;
        matched.data[4 * w + 7] = 35.0;
        matched.data[3 * w] = N;
        let mut dense = Dense {
            map: matched.clone(),
            source: vec![Source::Matched as u8; w * h],
        };
        let mut empty = |k: usize| {
            dense.map.data[k] = N;
            dense.source[k] = Source::None as u8;
        };
        for k in [4 * w + 4, 4 * w + 7, 3 * w] {
            empty(k);
        }
        for y in 6..10 {
            for x in 0..4 {
                empty(y * w + x);
            }
        }
        restore(&matched, &mut dense);
        assert_eq!(dense.map.data[4 * w + 4], 20.5);
        assert_eq!(dense.source[4 * w + 4], Source::Matched as u8);
        assert!(dense.map.data[4 * w + 7].is_nan() && dense.source[4 * w + 7] == Source::None as u8);
        assert!(dense.map.data[3 * w].is_nan(), "nothing to give back");
        // The emptied 4×4 block in the corner: (3, 6) sees 15 disparities in its window and comes back;
        // (1, 8) sees none and (3, 9) at the border 6: they stay empty.
        assert!(dense.map.data[6 * w + 3] == 20.0);
        assert!(dense.map.data[8 * w + 1].is_nan() && dense.map.data[9 * w + 3].is_nan());
    }

    #[test]
    fn holes_of_one_surface_interpolate_and_unknown_occlusions_stay_empty() {
        let params = DenseParams {
            refine_radius: 0,
            slope_pixels: 0,
            ..DenseParams::default()
        };
        let rows = vec![
            // One surface: 10 → 10.5 across the hole.
            vec![10.0, 10.0, N, N, N, 10.5, 10.5],
            // A leaf (40) in front of a far surface (10) that is not a known ground plane: what the
            // right camera cannot see behind the leaf is not guessed.
            vec![10.0, 10.0, N, N, 40.0, 40.0, 40.0],
            vec![40.0, 40.0, N, N, N, 10.0, 10.0],
            // The left border, which the right camera does not see, stays empty; the right border
            // continues the last surface.
            vec![N, N, 12.0, 12.0, 12.0, N, N],
            vec![N, N, N, N, N, N, N],
        ];
        // The guide: ground brown, leaf green, as the disparities say (40 is the leaf).
        let guide = RgbImage::from_fn(7, 5, |x, y| {
            let leaf = match y {
                1 => x >= 4,
                2 => x <= 1,
                _ => false,
            };
            if leaf {
                image::Rgb([40, 200, 40])
            } else {
                image::Rgb([120, 80, 40])
            }
        });
        let dense = fill(&map(7, &rows), &guide, &params);
        let row = |y: usize| dense.map.data[y * 7..(y + 1) * 7].to_vec();
        assert_eq!(row(0), [10.0, 10.0, 10.125, 10.25, 10.375, 10.5, 10.5]);
        assert_eq!(&dense.source[2..5], [3, 3, 3]);
        assert!(row(1)[2..4].iter().chain(&row(2)[2..5]).all(|d| d.is_nan()));
        assert_eq!(&dense.source[7 + 2..7 + 4], [0, 0]);
        assert!(row(3)[..2].iter().all(|d| d.is_nan()));
        assert_eq!(row(3)[5..], [12.0, 12.0]);
        assert!(row(4).iter().all(|d| d.is_nan()) && dense.source[28..].iter().all(|&s| s == 0));
        // Matched pixels are kept as they are.
        assert_eq!(row(1)[4..], [40.0, 40.0, 40.0]);
        assert_eq!(dense.source[0], Source::Matched as u8);
    }

    #[test]
    fn the_right_border_continues_the_last_surface_along_its_slope() {
        let params = DenseParams {
            refine_radius: 0,
            ..DenseParams::default()
        };
        // A slanted surface (1 px per column) up to four columns before the right border.
        let mut row: Vec<f32> = (0..12).map(|x| 20.0 + x as f32).collect();
        row.extend([N, N, N, N]);
        let dense = fill(&map(16, &[row]), &RgbImage::new(16, 1), &params);
        let filled = &dense.map.data[12..16];
        for (i, d) in filled.iter().enumerate() {
            assert!((d - (32.0 + i as f32)).abs() < 1e-3, "{filled:?}");
        }
        assert!(dense.source[12..].iter().all(|&s| s == Source::Border as u8));
    }

    #[test]
    fn the_ground_plane_is_found_and_fills_holes_on_the_ground() {
        // Ground d = 0.01·x + 0.05·y + 180 over 200 × 100, a leaf (230) in the middle, a hole on
        // the ground beside it (its occlusion) and one within the ground.
        let (w, h) = (200usize, 100usize);
        let ground = |x: usize, y: usize| 0.01 * x as f32 + 0.05 * y as f32 + 180.0;
        let mut data: Vec<f32> = (0..w * h).map(|k| ground(k % w, k / w)).collect();
        for y in 30..70 {
            for x in 80..120 {
                data[y * w + x] = 230.0;
            }
            for x in 70..80 {
                data[y * w + x] = N;
            }
        }
        for x in 20..30 {
            data[10 * w + x] = N;
        }
        let map = DisparityMap {
            width: w,
            height: h,
            data,
        };
        let plane = ground_plane(&map, 0.5).unwrap();
        assert!(
            (plane.a - 0.01).abs() < 1e-4 && (plane.b - 0.05).abs() < 1e-4 && (plane.c - 180.0).abs() < 1e-2,
            "{plane:?}"
        );
        let guide = RgbImage::from_fn(w as u32, h as u32, |x, y| {
            if (80..120).contains(&x) && (30..70).contains(&y) {
                image::Rgb([40, 200, 40])
            } else {
                image::Rgb([120, 80, 40])
            }
        });
        let dense = fill(
            &map,
            &guide,
            &DenseParams {
                refine_radius: 0,
                ..DenseParams::default()
            },
        );
        for (x, y) in [(72, 40), (79, 60), (25, 10)] {
            let k = y * w + x;
            assert_eq!(dense.source[k], Source::Plane as u8, "({x}, {y})");
            assert!(
                (dense.map.data[k] - ground(x, y)).abs() < 0.01,
                "({x}, {y}): {}",
                dense.map.data[k]
            );
        }
        // Without texture anywhere there is no plane.
        let empty = DisparityMap {
            width: w,
            height: h,
            data: vec![N; w * h],
        };
        assert!(ground_plane(&empty, 0.5).is_none());
    }

    #[test]
    fn a_depth_edge_hole_splits_where_the_colours_turn() {
        let params = DenseParams {
            refine_radius: 0,
            slope_pixels: 0,
            ..DenseParams::default()
        };
        // Ground (10) | hole of 6 | leaf (40); the hole's first 2 pixels look like the ground, the
        // other 4 like the leaf: the leaf's rejected border is given back to the leaf.
        let row = vec![10.0, 10.0, 10.0, 10.0, N, N, N, N, N, N, 40.0, 40.0, 40.0, 40.0];
        let guide = RgbImage::from_fn(14, 1, |x, _| {
            if x >= 6 {
                image::Rgb([40, 200, 40])
            } else {
                image::Rgb([120, 80, 40])
            }
        });
        let dense = fill(
            &map(14, std::slice::from_ref(&row)),
            &guide,
            &DenseParams {
                near_fill: 4,
                ..params
            },
        );
        // The far part (ground, but no plane known in one row) stays empty; the near part continues
        // the leaf where its colours are the leaf's.
        assert!(dense.map.data[4..6].iter().all(|d| d.is_nan()));
        assert_eq!(dense.map.data[6..10], [40.0, 40.0, 40.0, 40.0]);
        assert_eq!(dense.source[4..10], [0, 0, 3, 3, 3, 3]);
        // Without near fill the near part stays empty too.
        let dense = fill(
            &map(14, &[row]),
            &guide,
            &DenseParams {
                near_fill: 0,
                ..params
            },
        );
        assert!(dense.map.data[4..10].iter().all(|d| d.is_nan()));
    }

    #[test]
    fn the_colour_guided_median_keeps_occlusions_behind() {
        // A border fill (10) beside a leaf (39–40) in the row below: refinement may only use
        // neighbours no nearer than the fill.
        let rows = vec![vec![40.0, 10.0, N, N], vec![40.0, 10.0, 11.0, 39.0]];
        let left = RgbImage::from_pixel(4, 2, image::Rgb([90, 60, 30]));
        let dense = fill(&map(4, &rows), &left, &DenseParams::default());
        assert_eq!(&dense.source[..4], [1, 1, 2, 2]);
        assert!(
            dense.map.data[2] <= 10.5 && dense.map.data[3] <= 10.5,
            "{:?}",
            dense.map.data
        );
    }
}
