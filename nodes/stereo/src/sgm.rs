//! Semi-global matching (Hirschmüller 2008) with OpenCV StereoSGBM's parameters: path costs with
//! penalties P1/P2 summed over 5 directions (one pass, OpenCV's default mode) or 8 (two passes),
//! winner-take-all with a uniqueness ratio, parabola sub-pixel refinement, a left-right consistency
//! check (disp12MaxDiff) and a speckle filter.

use image::RgbImage;

use crate::cost::{cost_volume, prefilter, raw};
use crate::{DisparityMap, StereoError, Window};

/// Which aggregation paths are summed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Paths {
    /// Left, up-left, up, up-right and right: one pass over the image (OpenCV `MODE_SGBM`).
    Five,
    /// All eight directions: two passes (OpenCV `MODE_HH`).
    Eight,
}

/// SGM parameters; defaults are the PlantStereo paper's (block 3, P1 216, P2 864, disp12MaxDiff 1) and
/// OpenCV's sample values for the rest (uniqueness 10, speckle 100 / 32).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SgmParams {
    pub block_size: usize,
    pub p1: u16,
    pub p2: u16,
    /// Percent by which the best cost must beat every other (non-neighbouring) one.
    pub uniqueness_ratio: u32,
    /// Largest allowed left-right disagreement in pixels; negative disables the check.
    pub disp12_max_diff: i32,
    /// Regions of similar disparity smaller than this many pixels are removed; 0 disables.
    pub speckle_window_size: usize,
    /// Disparity difference (in 1/16 px, as OpenCV) within a speckle region.
    pub speckle_range: i32,
    /// Clip of the Sobel prefilter (OpenCV uses 15 when given 0).
    pub pre_filter_cap: i32,
    pub paths: Paths,
}

impl Default for SgmParams {
    fn default() -> Self {
        SgmParams {
            block_size: 3,
            p1: 216,
            p2: 864,
            uniqueness_ratio: 10,
            disp12_max_diff: 1,
            speckle_window_size: 100,
            speckle_range: 32,
            pre_filter_cap: 15,
            paths: Paths::Five,
        }
    }
}

/// One SGM path update: L(p, d) = C(p, d) + min(L'(d), L'(d±1) + P1, min L' + P2) − min L'.
/// Branch-free over the interior so it vectorises on 16-bit lanes.
#[inline]
fn step(cost: &[u16], prev: &[u16], out: &mut [u16], p1: u16, p2: u16) {
    let nd = cost.len();
    let min_prev = prev.iter().copied().fold(u16::MAX, u16::min);
    let jump = min_prev.saturating_add(p2);
    // best ≥ min_prev, so cost + best − min_prev never underflows.
    out[0] = cost[0] + prev[0].min(prev[1].saturating_add(p1)).min(jump) - min_prev;
    out[nd - 1] = cost[nd - 1] + prev[nd - 1].min(prev[nd - 2].saturating_add(p1)).min(jump) - min_prev;
    let interior = out[1..nd - 1]
        .iter_mut()
        .zip(&cost[1..nd - 1])
        .zip(prev.windows(3));
    for ((o, &c), w) in interior {
        let best = w[1]
            .min(w[0].saturating_add(p1))
            .min(w[2].saturating_add(p1))
            .min(jump);
        *o = c + best - min_prev;
    }
}

/// Adds a path's costs at one pixel into the total. Path costs stay below C_max + P2 (≈ 3.4 k with the
/// paper's parameters), so eight of them fit in u16; saturation guards extreme parameters.
#[inline]
fn accumulate(total: &mut [u16], path: &[u16]) {
    for (t, l) in total.iter_mut().zip(path) {
        *t = t.saturating_add(*l);
    }
}

/// Sums the path costs into `total` (layout as the cost volume).
fn aggregate(cost: &[u16], w: usize, h: usize, nd: usize, p: &SgmParams, total: &mut [u16]) {
    let (p1, p2) = (p.p1, p.p2);
    // Each pass walks rows in order and pixels in order; `along` is the in-row direction and the
    // other three paths come from the previous row at x−1, x, x+1 (in walking order).
    let passes: &[bool] = match p.paths {
        Paths::Five => &[false],
        Paths::Eight => &[false, true],
    };
    let mut prev_row = vec![vec![0u16; w * nd]; 3];
    let mut cur_row = vec![vec![0u16; w * nd]; 3];
    let (mut along, mut along_next) = (vec![0u16; nd], vec![0u16; nd]);
    for &reverse in passes {
        let order = |i: usize, n: usize| if reverse { n - 1 - i } else { i };
        for row in 0..h {
            let y = order(row, h);
            for col in 0..w {
                let x = order(col, w);
                let at = (y * w + x) * nd;
                let c = &cost[at..at + nd];
                if col == 0 {
                    along.copy_from_slice(c);
                } else {
                    step(c, &along, &mut along_next, p1, p2);
                    std::mem::swap(&mut along, &mut along_next);
                }
                // Previous-row predecessors at walking offsets −1, 0, +1.
                for (i, offset) in [-1i64, 0, 1].into_iter().enumerate() {
                    let pc = col as i64 + offset;
                    let out = &mut cur_row[i][x * nd..(x + 1) * nd];
                    if row == 0 || pc < 0 || pc >= w as i64 {
                        out.copy_from_slice(c);
                    } else {
                        let px = order(pc as usize, w);
                        step(c, &prev_row[i][px * nd..(px + 1) * nd], out, p1, p2);
                    }
                }
                // One pass over the total for the four paths (each ≤ C_max + P2, so their sum fits u16).
                let t = &mut total[at..at + nd];
                let (o0, o1, o2) = (
                    &cur_row[0][x * nd..(x + 1) * nd],
                    &cur_row[1][x * nd..(x + 1) * nd],
                    &cur_row[2][x * nd..(x + 1) * nd],
                );
                for ((((t, a), b), c), d) in t.iter_mut().zip(&along).zip(o0).zip(o1).zip(o2) {
                    *t = t.saturating_add(a + b + c + d);
                }
            }
            if p.paths == Paths::Five {
                // OpenCV's fifth path: against the walking direction within the row.
                for col in (0..w).rev() {
                    let at = (y * w + col) * nd;
                    let c = &cost[at..at + nd];
                    if col + 1 == w {
                        along.copy_from_slice(c);
                    } else {
                        step(c, &along, &mut along_next, p1, p2);
                        std::mem::swap(&mut along, &mut along_next);
                    }
                    accumulate(&mut total[at..at + nd], &along);
                }
            }
            std::mem::swap(&mut prev_row, &mut cur_row);
        }
    }
}

/// Disparity of the left image by SGM.
pub fn compute(
    left: &RgbImage,
    right: &RgbImage,
    window: Window,
    params: &SgmParams,
) -> Result<DisparityMap, StereoError> {
    let (w, h, nd) = crate::check_inputs(left, right, window, params.block_size)?;
    let cap = params.pre_filter_cap.max(1);
    let (pl, pr) = (prefilter(left, cap), prefilter(right, cap));
    let cost = cost_volume(
        &pl,
        &pr,
        &raw(left),
        &raw(right),
        w,
        h,
        window,
        params.block_size,
        cap,
    );
    let mut total = vec![0u16; w * h * nd];
    aggregate(&cost, w, h, nd, params, &mut total);
    drop(cost);

    let min_d = window.min_disparity as f32;
    let mut data = vec![f32::NAN; w * h];
    // As OpenCV: only columns where every disparity of the window has a right pixel are matched
    // (nearer ones would pick among the few disparities left, usually wrongly).
    let first = (window.min_disparity as i64 + nd as i64 - 1).max(0) as usize;
    let mut winner = vec![usize::MAX; w];
    let (mut right_cost, mut right_k) = (vec![u16::MAX; w], vec![-1i64; w]);
    for y in 0..h {
        winner.fill(usize::MAX);
        right_cost.fill(u16::MAX);
        right_k.fill(-1);
        for x in first.min(w)..w {
            let s = &total[(y * w + x) * nd..(y * w + x + 1) * nd];
            let (mut k, mut best) = (0usize, u16::MAX);
            for (j, &v) in s.iter().enumerate() {
                if v < best {
                    (k, best) = (j, v);
                }
            }
            let threshold = best as u32 * 100;
            let factor = 100 - params.uniqueness_ratio.min(100);
            let unique = s
                .iter()
                .enumerate()
                .all(|(j, &v)| j.abs_diff(k) <= 1 || v as u32 * factor >= threshold);
            if !unique {
                continue;
            }
            winner[x] = k;
            // The right image's disparity: the left winner of least cost landing on each right pixel.
            let xr = x as i64 - (window.min_disparity as i64 + k as i64);
            if (0..w as i64).contains(&xr) && best < right_cost[xr as usize] {
                right_cost[xr as usize] = best;
                right_k[xr as usize] = k as i64;
            }
            let mut d = min_d + k as f32;
            if k > 0 && k + 1 < nd {
                let (a, b, c) = (s[k - 1] as f32, best as f32, s[k + 1] as f32);
                let denom = a + c - 2.0 * b;
                if denom > 0.0 {
                    d += (a - c) / (2.0 * denom);
                }
            }
            data[y * w + x] = d;
        }
        if params.disp12_max_diff >= 0 {
            // Left-right check with the disparity rounded down and up (OpenCV's rule): the pixel is
            // dropped only if the right image disagrees with both.
            let max_diff = params.disp12_max_diff as i64;
            for x in first.min(w)..w {
                let d = data[y * w + x];
                if !d.is_finite() {
                    continue;
                }
                let disagrees = |di: i64| {
                    let xr = x as i64 - di;
                    (0..w as i64).contains(&xr)
                        && right_k[xr as usize] >= 0
                        && (window.min_disparity as i64 + right_k[xr as usize] - di).abs() > max_diff
                };
                if disagrees(d.floor() as i64) && disagrees(d.ceil() as i64) {
                    data[y * w + x] = f32::NAN;
                }
            }
        }
    }
    let mut map = DisparityMap {
        width: w,
        height: h,
        data,
    };
    if params.speckle_window_size > 0 {
        filter_speckles(
            &mut map,
            params.speckle_window_size,
            params.speckle_range as f32 / 16.0,
        );
    }
    Ok(map)
}

/// Removes connected regions (4-neighbours differing by ≤ `range`) smaller than `max_size` pixels.
pub fn filter_speckles(map: &mut DisparityMap, max_size: usize, range: f32) {
    let (w, h) = (map.width, map.height);
    let mut label = vec![0u32; w * h];
    let mut next = 0u32;
    let mut stack = Vec::new();
    let mut region = Vec::new();
    for start in 0..w * h {
        if label[start] != 0 || !map.data[start].is_finite() {
            continue;
        }
        next += 1;
        label[start] = next;
        stack.push(start);
        region.clear();
        while let Some(p) = stack.pop() {
            region.push(p);
            let (x, y) = (p % w, p / w);
            let neighbours = [
                (x > 0).then(|| p - 1),
                (x + 1 < w).then(|| p + 1),
                (y > 0).then(|| p - w),
                (y + 1 < h).then(|| p + w),
            ];
            for q in neighbours.into_iter().flatten() {
                if label[q] == 0 && map.data[q].is_finite() && (map.data[q] - map.data[p]).abs() <= range {
                    label[q] = next;
                    stack.push(q);
                }
            }
        }
        if region.len() < max_size {
            for &p in &region {
                map.data[p] = f32::NAN;
            }
        }
    }
}
