//! Semi-global matching (Hirschmüller 2008) with OpenCV StereoSGBM's parameters: path costs with
//! penalties P1/P2 summed over 3 or 5 directions (one pass; 5 is OpenCV's default mode) or 4 or 8
//! (two passes), streamed row by row with the costs of the next rows made on another thread,
//! winner-take-all with a uniqueness ratio, parabola sub-pixel refinement, a left-right consistency
//! check (disp12MaxDiff) and a speckle filter.

use image::RgbImage;
use rayon::prelude::*;

use crate::cost::{prefilter, raw, CostInputs, CostStream};
use crate::simd::{min_of, U16s, LANES};
use crate::{DisparityMap, StereoError, Window};

/// Which aggregation paths are summed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Paths {
    /// Left, right and up: one pass, the cheapest.
    Three,
    /// Left, right, up and down: two passes.
    Four,
    /// Left, up-left, up, up-right and right: one pass over the image (OpenCV `MODE_SGBM`).
    Five,
    /// All eight directions: two passes (OpenCV `MODE_HH`).
    Eight,
}

impl TryFrom<u8> for Paths {
    type Error = StereoError;

    fn try_from(count: u8) -> Result<Self, StereoError> {
        match count {
            3 => Ok(Paths::Three),
            4 => Ok(Paths::Four),
            5 => Ok(Paths::Five),
            8 => Ok(Paths::Eight),
            other => Err(StereoError::Paths(other)),
        }
    }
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
    /// Regions of similar disparity of at most this many pixels are removed; 0 disables.
    pub speckle_window_size: usize,
    /// Largest disparity difference (px) between 4-neighbours of one speckle region (OpenCV's
    /// speckleRange: it passes 16 × this to its filter, in its 1/16-px units).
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

/// Path costs are kept with one padding value at each end of a pixel's disparities (`u16::MAX`, never
/// a minimum), so every disparity is updated by the same branch-free expression.
const PAD: u16 = u16::MAX;

/// One path's costs over a row: `w` padded cells of `D + 2` values, and each pixel's minimum.
struct PathRow {
    values: Vec<u16>,
    least: Vec<u16>,
}

impl PathRow {
    fn new(w: usize, nd: usize) -> Self {
        let mut values = vec![0u16; w * (nd + 2)];
        for cell in values.chunks_exact_mut(nd + 2) {
            (cell[0], cell[nd + 1]) = (PAD, PAD);
        }
        PathRow {
            values,
            least: vec![0u16; w],
        }
    }
}

/// The padded cell of a path that has not started (minimum 0): the first update gives the cost itself.
fn start_cell(nd: usize) -> Vec<u16> {
    let mut cell = vec![0u16; nd + 2];
    (cell[0], cell[nd + 1]) = (PAD, PAD);
    cell
}

/// One pixel of `N` paths: for each path j, L_j(d) = C(d) + min(L'_j(d), L'_j(d±1) + P1, min L'_j + P2)
/// − min L'_j from its predecessor's padded cell `prev[j]` and minimum `prev_least[j]`, written into the
/// padded cell `out[j]`; `total(d)` becomes `base(d)` plus the N new costs. Returns the new minima. One loop over the disparities for all paths, on 16-bit lanes.
#[inline(always)]
fn update<const N: usize>(
    cost: &[u16],
    prev: [&[u16]; N],
    prev_least: [u16; N],
    out: [&mut [u16]; N],
    base: &[u16],
    total: &mut [u16],
    (p1, p2): (u16, u16),
) -> [u16; N] {
    let nd = cost.len();
    let lo: [&[u16]; N] = std::array::from_fn(|j| &prev[j][..nd]);
    let mid: [&[u16]; N] = std::array::from_fn(|j| &prev[j][1..nd + 1]);
    let hi: [&[u16]; N] = std::array::from_fn(|j| &prev[j][2..nd + 2]);
    let jump: [u16; N] = std::array::from_fn(|j| prev_least[j].saturating_add(p2));
    let out: [&mut [u16]; N] = out.map(|o| &mut o[1..nd + 1]);
    let (base, total) = (&base[..nd], &mut total[..nd]);
    // Whole vectors first, then the disparities left over one at a time, by the same formula.
    let vectors = nd / LANES * LANES;
    let mut least_lanes = [U16s::splat(u16::MAX); N];
    for k in (0..vectors).step_by(LANES) {
        let c = U16s::load(&cost[k..]);
        let mut sum = U16s::load(&base[k..]);
        for j in 0..N {
            let p1 = U16s::splat(p1);
            let best = U16s::load(&mid[j][k..])
                .min(U16s::load(&lo[j][k..]).saturating_add(p1))
                .min(U16s::load(&hi[j][k..]).saturating_add(p1))
                .min(U16s::splat(jump[j]));
            // best ≥ min L', so the difference never underflows.
            let v = c.saturating_add(best.wrapping_sub(U16s::splat(prev_least[j])));
            v.store(&mut out[j][k..]);
            least_lanes[j] = least_lanes[j].min(v);
            sum = sum.saturating_add(v);
        }
        sum.store(&mut total[k..]);
    }
    let mut least = least_lanes.map(U16s::reduce_min);
    for k in vectors..nd {
        let c = cost[k];
        let mut sum = base[k];
        for j in 0..N {
            let best = mid[j][k]
                .min(lo[j][k].saturating_add(p1))
                .min(hi[j][k].saturating_add(p1))
                .min(jump[j]);
            let v = c.saturating_add(best - prev_least[j]);
            out[j][k] = v;
            least[j] = least[j].min(v);
            sum = sum.saturating_add(v);
        }
        total[k] = sum;
    }
    least
}

crate::simd::multiversion! {
    /// The two in-row paths of one row of costs: left to right into `scratch`, then right to left
    /// added into `out`.
    fn horizontal_paths(cost: &[u16], nd: usize, penalties: (u16, u16), scratch: &mut [u16], out: &mut [u16]) {
        let w = cost.len() / nd;
        let zeros = vec![0u16; nd];
        let start = start_cell(nd);
        let (mut prev, mut cur) = (start_cell(nd), start_cell(nd));
        let mut least = 0u16;
        for x in 0..w {
            let from = if x == 0 { &start } else { &prev };
            let (c, t) = (&cost[x * nd..(x + 1) * nd], &mut scratch[x * nd..(x + 1) * nd]);
            least = update::<1>(c, [from], [least], [&mut cur], &zeros, t, penalties)[0];
            std::mem::swap(&mut prev, &mut cur);
        }
        for x in (0..w).rev() {
            let from = if x + 1 == w { &start } else { &prev };
            let c = &cost[x * nd..(x + 1) * nd];
            let (b, t) = (&scratch[x * nd..(x + 1) * nd], &mut out[x * nd..(x + 1) * nd]);
            least = update::<1>(c, [from], [if x + 1 == w { 0 } else { least }], [&mut cur], b, t, penalties)[0];
            std::mem::swap(&mut prev, &mut cur);
        }
    }
}

/// The paths that come from the previous row, for one row: `offsets[j]` is where path j's predecessor
/// sits (x − 1, x or x + 1 on the previous row); `first` starts every path at its cost. `total` becomes
/// `base` plus the N paths.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn vertical_row<const N: usize>(
    cost: &[u16],
    nd: usize,
    offsets: &[i64],
    prev: &[PathRow; N],
    cur: &mut [PathRow; N],
    first: bool,
    base: &[u16],
    total: &mut [u16],
    penalties: (u16, u16),
) {
    let w = cost.len() / nd;
    let cell = nd + 2;
    let start = start_cell(nd);
    for x in 0..w {
        let from: [Option<usize>; N] = std::array::from_fn(|j| {
            let f = x as i64 + offsets[j];
            (!first && (0..w as i64).contains(&f)).then_some(f as usize)
        });
        let prev_cells: [&[u16]; N] = std::array::from_fn(|j| match from[j] {
            Some(f) => &prev[j].values[f * cell..(f + 1) * cell],
            None => &start,
        });
        let prev_least: [u16; N] = std::array::from_fn(|j| from[j].map_or(0, |f| prev[j].least[f]));
        let out = cur.each_mut().map(|r| &mut r.values[x * cell..(x + 1) * cell]);
        let least = update::<N>(
            &cost[x * nd..(x + 1) * nd],
            prev_cells,
            prev_least,
            out,
            &base[x * nd..(x + 1) * nd],
            &mut total[x * nd..(x + 1) * nd],
            penalties,
        );
        for (r, l) in cur.iter_mut().zip(least) {
            r.least[x] = l;
        }
    }
}

/// Sweeps the rows in `order`, advancing the paths from the previous row (`pass.offsets`) over a row of
/// costs and adding them to `base` into `total`.
struct VerticalPaths {
    prev: Vec<PathRow>,
    cur: Vec<PathRow>,
    offsets: &'static [i64],
}

crate::simd::multiversion! {
    #[allow(clippy::too_many_arguments)]
    fn vertical_row_1(cost: &[u16], nd: usize, offsets: &[i64], prev: &[PathRow; 1], cur: &mut [PathRow; 1], first: bool, base: &[u16], total: &mut [u16], penalties: (u16, u16)) {
        vertical_row::<1>(cost, nd, offsets, prev, cur, first, base, total, penalties)
    }
}

crate::simd::multiversion! {
    #[allow(clippy::too_many_arguments)]
    fn vertical_row_3(cost: &[u16], nd: usize, offsets: &[i64], prev: &[PathRow; 3], cur: &mut [PathRow; 3], first: bool, base: &[u16], total: &mut [u16], penalties: (u16, u16)) {
        vertical_row::<3>(cost, nd, offsets, prev, cur, first, base, total, penalties)
    }
}

impl VerticalPaths {
    fn new(w: usize, nd: usize, offsets: &'static [i64]) -> Self {
        let rows = || offsets.iter().map(|_| PathRow::new(w, nd)).collect();
        VerticalPaths {
            prev: rows(),
            cur: rows(),
            offsets,
        }
    }

    /// Advances every path by one row; `first` starts them.
    fn advance(
        &mut self,
        cost: &[u16],
        nd: usize,
        first: bool,
        base: &[u16],
        total: &mut [u16],
        penalties: (u16, u16),
    ) {
        let offsets = self.offsets;
        match (
            self.prev.as_slice().try_into(),
            self.cur.as_mut_slice().try_into(),
        ) {
            (Ok(prev), Ok(cur)) => {
                vertical_row_1(cost, nd, offsets, prev, cur, first, base, total, penalties)
            }
            _ => {
                let prev: &[PathRow; 3] = self.prev.as_slice().try_into().expect("1 or 3 paths");
                let cur: &mut [PathRow; 3] = self.cur.as_mut_slice().try_into().expect("1 or 3 paths");
                vertical_row_3(cost, nd, offsets, prev, cur, first, base, total, penalties)
            }
        }
        std::mem::swap(&mut self.prev, &mut self.cur);
    }
}

/// One sweep over the image: downwards or upwards, with the in-row paths or not, and the x offsets of
/// the paths from the previous row.
struct Pass {
    downwards: bool,
    horizontal: bool,
    offsets: &'static [i64],
}

impl Paths {
    fn passes(self) -> &'static [Pass] {
        const DIAGONALS: &[i64] = &[-1, 0, 1];
        const VERTICAL: &[i64] = &[0];
        const fn pass(downwards: bool, offsets: &'static [i64]) -> Pass {
            Pass {
                downwards,
                horizontal: downwards,
                offsets,
            }
        }
        const THREE: &[Pass] = &[pass(true, VERTICAL)];
        const FOUR: &[Pass] = &[pass(true, VERTICAL), pass(false, VERTICAL)];
        const FIVE: &[Pass] = &[pass(true, DIAGONALS)];
        const EIGHT: &[Pass] = &[pass(true, DIAGONALS), pass(false, DIAGONALS)];
        match self {
            Paths::Three => THREE,
            Paths::Four => FOUR,
            Paths::Five => FIVE,
            Paths::Eight => EIGHT,
        }
    }
}

/// Rows per pipeline step: the costs of the next rows are made while these are aggregated.
const BATCH_ROWS: usize = 2;

/// Rows on their way through a pass, with their costs.
struct Batch {
    rows: Vec<usize>,
    cost: Vec<u16>,
}

impl Batch {
    fn new(stride: usize) -> Self {
        Batch {
            rows: Vec::new(),
            cost: vec![0u16; BATCH_ROWS * stride],
        }
    }

    fn prepare(&mut self, stream: &mut CostStream, rows: &[usize]) {
        let stride = self.cost.len() / BATCH_ROWS;
        self.rows = rows.to_vec();
        for (&y, out) in rows.iter().zip(self.cost.chunks_exact_mut(stride)) {
            stream.row(y, out);
        }
    }
}

/// Aggregates all paths, calling `finish(y, total_row)` for each row once its total is complete. The
/// costs of the next rows are made on another worker while a row is aggregated (the two halves of the
/// work are about equal, so two threads take about half the time of one). Two-pass modes keep
/// the first pass's sums (`w·h·D` u16), the only full-size buffer.
fn aggregate(inputs: &CostInputs, p: &SgmParams, mut finish: impl FnMut(usize, &[u16]) + Send) {
    let (w, h, nd) = (inputs.w, inputs.h, inputs.window.num_disparities);
    let stride = w * nd;
    let penalties = (p.p1, p.p2);
    let passes = p.paths.passes();
    let mut first_sums = if passes.len() > 1 {
        vec![0u16; h * stride]
    } else {
        Vec::new()
    };
    // One row each: the path totals, the in-row paths, and the left-to-right path on its own.
    let (mut total, mut horizontal, mut scratch) =
        (vec![0u16; stride], vec![0u16; stride], vec![0u16; stride]);
    let (mut ready, mut spare) = (Batch::new(stride), Batch::new(stride));
    for (pass_index, pass) in passes.iter().enumerate() {
        let last = pass_index + 1 == passes.len();
        let mut paths = VerticalPaths::new(w, nd, pass.offsets);
        let mut stream = CostStream::new(inputs);
        let order: Vec<usize> = if pass.downwards {
            (0..h).collect()
        } else {
            (0..h).rev().collect()
        };
        let batches: Vec<&[usize]> = order.chunks(BATCH_ROWS).collect();
        ready.prepare(&mut stream, batches[0]);
        for b in 0..batches.len() {
            rayon::join(
                || {
                    if let Some(rows) = batches.get(b + 1) {
                        spare.prepare(&mut stream, rows);
                    }
                },
                || {
                    for (i, &y) in ready.rows.iter().enumerate() {
                        let cost = &ready.cost[i * stride..(i + 1) * stride];
                        let first = y == order[0];
                        let row = y * stride..(y + 1) * stride;
                        if pass.horizontal {
                            horizontal_paths(cost, nd, penalties, &mut scratch, &mut horizontal);
                        }
                        if last {
                            let base = if pass.horizontal {
                                &horizontal
                            } else {
                                &first_sums[row]
                            };
                            paths.advance(cost, nd, first, base, &mut total, penalties);
                            finish(y, &total);
                        } else {
                            paths.advance(cost, nd, first, &horizontal, &mut first_sums[row], penalties);
                        }
                    }
                },
            );
            std::mem::swap(&mut ready, &mut spare);
        }
    }
}

/// The winner of one pixel's aggregated costs: its index and cost, or `None` when another disparity
/// (not a neighbour) comes within the uniqueness ratio.
#[inline(always)]
fn winner(s: &[u16], uniqueness_ratio: u32) -> Option<(usize, u16)> {
    let best = min_of(s);
    let k = s.iter().position(|&v| v == best).unwrap_or(0);
    let others = min_of(&s[..k.saturating_sub(1)]).min(min_of(s.get(k + 2..).unwrap_or(&[])));
    let factor = 100 - uniqueness_ratio.min(100);
    (others as u32 * factor >= best as u32 * 100).then_some((k, best))
}

crate::simd::multiversion! {
    /// Winner-take-all with sub-pixel refinement and the left-right check over one row of totals.
    fn select_row(total: &[u16], window: Window, p: &SgmParams, out: &mut [f32]) {
        let nd = window.num_disparities;
        let w = out.len();
        let min_d = window.min_disparity as f32;
        // As OpenCV: only columns where every disparity of the window has a right pixel are matched
        // (nearer ones would pick among the few disparities left, usually wrongly).
        let first = ((window.min_disparity as i64 + nd as i64).max(0) as usize).min(w);
        out.fill(f32::NAN);
        let (mut right_cost, mut right_k) = (vec![u16::MAX; w], vec![-1i64; w]);
        // The winner in OpenCV's 1/16 px fixed point, for the left-right check to round as it does.
        let mut fixed = vec![0i64; w];
        for x in first..w {
            let s = &total[x * nd..(x + 1) * nd];
            let Some((k, best)) = winner(s, p.uniqueness_ratio) else {
                continue;
            };
            // The right image's disparity: the left winner of least cost landing on each right pixel (on a
            // tie the rightmost, as OpenCV, which walks the row right to left).
            let xr = x as i64 - (window.min_disparity as i64 + k as i64);
            if (0..w as i64).contains(&xr) && best <= right_cost[xr as usize] {
                right_cost[xr as usize] = best;
                right_k[xr as usize] = k as i64;
            }
            let mut d = min_d + k as f32;
            fixed[x] = (window.min_disparity as i64 + k as i64) * 16;
            if k > 0 && k + 1 < nd {
                let (a, b, c) = (s[k - 1] as f32, best as f32, s[k + 1] as f32);
                let denom = a + c - 2.0 * b;
                if denom > 0.0 {
                    d += (a - c) / (2.0 * denom);
                }
                let (a, c, denom) = (a as i64, c as i64, (denom as i64).max(1));
                fixed[x] += ((a - c) * 16 + denom) / (denom * 2);
            }
            out[x] = d;
        }
        if p.disp12_max_diff >= 0 {
            // Left-right check with the 1/16-px disparity rounded down and up (OpenCV's rule): the
            // pixel is dropped only if the right image disagrees with both.
            let max_diff = p.disp12_max_diff as i64;
            for (x, slot) in out.iter_mut().enumerate().skip(first) {
                let d = *slot;
                if !d.is_finite() {
                    continue;
                }
                let disagrees = |di: i64| {
                    let xr = x as i64 - di;
                    (0..w as i64).contains(&xr)
                        && right_k[xr as usize] >= 0
                        && (window.min_disparity as i64 + right_k[xr as usize] - di).abs() > max_diff
                };
                if disagrees(fixed[x] >> 4) && disagrees((fixed[x] + 15) >> 4) {
                    *slot = f32::NAN;
                }
            }
        }
    }
}

/// Disparity of the left image by SGM, on the current rayon pool (run it inside `ThreadPool::install`
/// to choose the number of threads). Memory: a few batches of cost rows, plus one `w·h·D` u16 buffer
/// for the two-pass modes.
pub fn compute(
    left: &RgbImage,
    right: &RgbImage,
    window: Window,
    params: &SgmParams,
) -> Result<DisparityMap, StereoError> {
    let (w, h, _) = crate::check_inputs(left, right, window, params.block_size)?;
    // 0 or less: the smallest cap, as OpenCV clamps it.
    let cap = params.pre_filter_cap.max(1);
    if cap > 63 {
        return Err(StereoError::PreFilterCap(cap));
    }
    let (pl, pr) = (prefilter(left, cap), prefilter(right, cap));
    let (rl, rr) = (raw(left), raw(right));
    let inputs = CostInputs {
        left: &pl,
        right: &pr,
        left_raw: &rl,
        right_raw: &rr,
        w,
        h,
        window,
        block: params.block_size,
        cap,
        avx2: CostInputs::has_avx2(),
    };
    let mut data = vec![f32::NAN; w * h];
    aggregate(&inputs, params, |y, total| {
        select_row(total, window, params, &mut data[y * w..(y + 1) * w])
    });
    let mut map = DisparityMap {
        width: w,
        height: h,
        data,
    };
    // As StereoSGBM: a 3×3 median, then the speckle filter.
    median_3x3(&mut map, window.min_disparity);
    if params.speckle_window_size > 0 {
        filter_speckles(&mut map, params.speckle_window_size, params.speckle_range as f32);
    }
    Ok(map)
}

/// StereoSGBM's 3×3 median over the disparity map (replicated borders), with "no disparity" ranked
/// below the window as OpenCV's invalid value is: isolated holes fill, isolated values go.
pub fn median_3x3(map: &mut DisparityMap, min_disparity: i32) {
    let (w, h) = (map.width, map.height);
    if w == 0 || h == 0 {
        return;
    }
    let invalid = min_disparity as f32 - 1.0;
    let src: Vec<f32> = map
        .data
        .iter()
        .map(|d| if d.is_finite() { *d } else { invalid })
        .collect();
    map.data.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
        let rows = [y.saturating_sub(1), y, (y + 1).min(h - 1)].map(|r| &src[r * w..(r + 1) * w]);
        for (x, slot) in out.iter_mut().enumerate() {
            let (xm, xp) = (x.saturating_sub(1), (x + 1).min(w - 1));
            let mut v = [0f32; 9];
            for (i, row) in rows.iter().enumerate() {
                v[3 * i..3 * i + 3].copy_from_slice(&[row[xm], row[x], row[xp]]);
            }
            let m = median9(v);
            *slot = if m > invalid { m } else { f32::NAN };
        }
    });
}

/// Median of nine values by a fixed exchange network (no branches).
#[inline(always)]
fn median9(mut v: [f32; 9]) -> f32 {
    let mut sort = |a: usize, b: usize| {
        let (lo, hi) = (v[a].min(v[b]), v[a].max(v[b]));
        v[a] = lo;
        v[b] = hi;
    };
    for (a, b) in [
        (1, 2),
        (4, 5),
        (7, 8),
        (0, 1),
        (3, 4),
        (6, 7),
        (1, 2),
        (4, 5),
        (7, 8),
        (0, 3),
        (5, 8),
        (4, 7),
        (3, 6),
        (1, 4),
        (2, 5),
        (4, 7),
        (4, 2),
        (6, 4),
        (4, 2),
    ] {
        sort(a, b);
    }
    v[4]
}

/// Removes connected regions (4-neighbours differing by ≤ `range`) of at most `max_size` pixels, as
/// OpenCV's filterSpeckles.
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
        if region.len() <= max_size {
            for &p in &region {
                map.data[p] = f32::NAN;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_network_and_map_median_follow_opencv() {
        let mut state = 12345u64;
        for _ in 0..2000 {
            let v: [f32; 9] = std::array::from_fn(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 40) % 7) as f32
            });
            let mut sorted = v;
            sorted.sort_by(f32::total_cmp);
            assert_eq!(median9(v), sorted[4], "{v:?}");
        }
        // A hole inside a plateau fills; a lone value among holes goes.
        let nan = f32::NAN;
        let mut hole = DisparityMap {
            width: 3,
            height: 3,
            data: vec![10.0, 10.0, 10.0, 10.0, nan, 10.0, 10.0, 10.0, 10.0],
        };
        median_3x3(&mut hole, 5);
        assert_eq!(hole.data, vec![10.0; 9]);
        let mut lone = DisparityMap {
            width: 3,
            height: 3,
            data: vec![nan, nan, nan, nan, 20.0, nan, nan, nan, nan],
        };
        median_3x3(&mut lone, 5);
        assert!(lone.data.iter().all(|d| d.is_nan()), "{:?}", lone.data);
    }
}
