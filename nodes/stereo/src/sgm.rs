//! Semi-global matching (Hirschmüller 2008) computing what OpenCV StereoSGBM computes: path costs with
//! penalties P1/P2 summed over 3 or 5 directions (one pass; 5 is OpenCV's default mode) or 4 or 8
//! (two passes, run side by side), streamed row by row with the costs of the next rows made beside,
//! winner-take-all with a uniqueness ratio, 1/16 px parabola sub-pixel refinement, a left-right
//! consistency check (disp12MaxDiff), a 3×3 median and a speckle filter.

use image::RgbImage;
use rayon::prelude::*;

use crate::cost::{census, prefilter, raw, CostImages, CostInputs, CostStream};
use crate::simd::{pick, Avx2, Pick, U16s, LANES};
use crate::{Borders, DisparityMap, StereoError, Window};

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

/// The per-pixel matching cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MatchingCost {
    /// OpenCV SGBM's (the paper's): Birchfield–Tomasi on the x-Sobel and the raw colours.
    BirchfieldTomasi,
    /// Hamming distance of 5×5 census descriptors of the grey images (0–24 per pixel): insensitive
    /// to gain and offset between the cameras. P1 and P2 should suit its scale (`penalties`).
    Census,
}

impl MatchingCost {
    /// The default P1 and P2: the paper's 216 and 864 for Birchfield–Tomasi (OpenCV's 8·cn·block² and
    /// 32·cn·block² with cn = 3, block 3), the same formula with cn = 1 for census (72 and 288).
    pub fn penalties(self) -> (u16, u16) {
        match self {
            MatchingCost::BirchfieldTomasi => (216, 864),
            MatchingCost::Census => (72, 288),
        }
    }
}

impl std::str::FromStr for MatchingCost {
    type Err = StereoError;

    fn from_str(name: &str) -> Result<Self, StereoError> {
        match name {
            "bt" => Ok(MatchingCost::BirchfieldTomasi),
            "census" => Ok(MatchingCost::Census),
            other => Err(StereoError::Cost(other.to_string())),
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
    pub cost: MatchingCost,
    /// Which left-border columns are matched (OpenCV's by default: bit-identical to StereoSGBM).
    pub borders: Borders,
    /// Colour-adaptive P2 (Hirschmüller 2008): along each path P2 is scaled by τ / (τ + Δ), Δ the
    /// largest channel difference of the left image between the pixel and its predecessor, so that
    /// disparity may jump where colour does (a leaf's edge) and stays smooth within a surface; never
    /// below P1. τ = this value; 0 keeps P2 constant (OpenCV's).
    pub p2_colour_scale: u16,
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
            cost: MatchingCost::BirchfieldTomasi,
            borders: Borders::OpenCv,
            p2_colour_scale: 0,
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
/// padded cell `out[j]`; `total(d)` becomes `base(d)` plus the N new costs. Returns the new minima.
/// One loop over the disparities for all paths, on 16-bit lanes.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn update<const N: usize>(
    cost: &[u16],
    prev: [&[u16]; N],
    prev_least: [u16; N],
    out: [&mut [u16]; N],
    base: &[u16],
    total: &mut [u16],
    (p1, p2): (u16, [u16; N]),
    avx2: Option<Avx2>,
) -> [u16; N] {
    let nd = cost.len();
    let mut jump = prev_least;
    for (j, p2) in jump.iter_mut().zip(p2) {
        *j = j.saturating_add(p2);
    }
    // Whole vectors first (AVX2 intrinsics where the CPU has them, else portable lanes), then the
    // disparities left over one at a time, by the same formula.
    let vectors = nd / LANES * LANES;
    let mut out = out;
    #[cfg(target_arch = "x86_64")]
    let least = if avx2.is_some() {
        // SAFETY: an `Avx2` exists only where the CPU supports AVX2.
        unsafe {
            path_avx2::steps(
                cost,
                &prev,
                &jump,
                &prev_least,
                &mut out,
                base,
                total,
                p1,
                nd / LANES,
            )
        }
    } else {
        portable_steps(
            cost,
            &prev,
            &jump,
            &prev_least,
            &mut out,
            base,
            total,
            p1,
            nd / LANES,
        )
    };
    #[cfg(not(target_arch = "x86_64"))]
    let least = {
        let _ = avx2;
        portable_steps(
            cost,
            &prev,
            &jump,
            &prev_least,
            &mut out,
            base,
            total,
            p1,
            nd / LANES,
        )
    };
    scalar_tail(
        cost,
        prev,
        prev_least,
        out,
        base,
        total,
        (p1, jump),
        vectors,
        least,
    )
}

/// The vector part of `update` in portable lanes: `steps` vectors of 16 disparities. Returns each
/// path's minimum over them.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn portable_steps<const N: usize>(
    cost: &[u16],
    prev: &[&[u16]; N],
    jump: &[u16; N],
    prev_least: &[u16; N],
    out: &mut [&mut [u16]; N],
    base: &[u16],
    total: &mut [u16],
    p1: u16,
    steps: usize,
) -> [u16; N] {
    let mut least_lanes = [U16s::splat(u16::MAX); N];
    let p1_lanes = U16s::splat(p1);
    for k in (0..steps * LANES).step_by(LANES) {
        let c = U16s::load(&cost[k..]);
        let mut sum = U16s::load(&base[k..]);
        for j in 0..N {
            let (lo, mid, hi) = (
                U16s::load(&prev[j][k..]),
                U16s::load(&prev[j][k + 1..]),
                U16s::load(&prev[j][k + 2..]),
            );
            // min(lo + P1, hi + P1) = min(lo, hi) + P1, saturating.
            let best = mid
                .min(lo.min(hi).saturating_add(p1_lanes))
                .min(U16s::splat(jump[j]));
            // best ≥ min L', so the difference never underflows.
            let v = c.saturating_add(best.wrapping_sub(U16s::splat(prev_least[j])));
            v.store(&mut out[j][k + 1..]);
            least_lanes[j] = least_lanes[j].min(v);
            sum = sum.saturating_add(v);
        }
        sum.store(&mut total[k..]);
    }
    let mut least = [u16::MAX; N];
    for (l, lanes) in least.iter_mut().zip(least_lanes) {
        *l = lanes.reduce_min();
    }
    least
}

/// `update` for the disparities from `from` on, one at a time, folding their minima into `least`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn scalar_tail<const N: usize>(
    cost: &[u16],
    prev: [&[u16]; N],
    prev_least: [u16; N],
    out: [&mut [u16]; N],
    base: &[u16],
    total: &mut [u16],
    (p1, jump): (u16, [u16; N]),
    from: usize,
    mut least: [u16; N],
) -> [u16; N] {
    for k in from..cost.len() {
        let c = cost[k];
        let mut sum = base[k];
        for j in 0..N {
            let (lo, mid, hi) = (prev[j][k], prev[j][k + 1], prev[j][k + 2]);
            let best = mid.min(lo.min(hi).saturating_add(p1)).min(jump[j]);
            let v = c.saturating_add(best - prev_least[j]);
            out[j][k + 1] = v;
            least[j] = least[j].min(v);
            sum = sum.saturating_add(v);
        }
        total[k] = sum;
    }
    least
}

#[cfg(target_arch = "x86_64")]
mod path_avx2 {
    use std::arch::x86_64::*;

    use crate::simd::avx2::lane_min;
    use crate::simd::LANES;

    /// The vector part of `update` with AVX2 intrinsics: `steps` vectors of 16 disparities. Returns
    /// each path's minimum over them.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn steps<const N: usize>(
        cost: &[u16],
        prev: &[&[u16]; N],
        jump: &[u16; N],
        prev_least: &[u16; N],
        out: &mut [&mut [u16]; N],
        base: &[u16],
        total: &mut [u16],
        p1: u16,
        steps: usize,
    ) -> [u16; N] {
        let n = steps * LANES;
        // Every access below is within lanes 0..n (the padded cells: 0..n + 2), checked once here.
        assert!(cost.len() >= n && base.len() >= n && total.len() >= n);
        assert!(prev.iter().all(|c| c.len() >= n + 2) && out.iter().all(|c| c.len() >= n + 2));
        let splat = |v: u16| _mm256_set1_epi16(v as i16);
        let p1 = splat(p1);
        let (mut jumps, mut leasts) = ([splat(0); N], [splat(0); N]);
        for j in 0..N {
            (jumps[j], leasts[j]) = (splat(jump[j]), splat(prev_least[j]));
        }
        let (jump, prev_least) = (jumps, leasts);
        let mut least = [splat(u16::MAX); N];
        // SAFETY (all loads and stores): k + LANES ≤ n, and + 2 within the padded cells, as asserted.
        let load = |s: &[u16], at: usize| unsafe { _mm256_loadu_si256(s.as_ptr().add(at).cast()) };
        for k in (0..n).step_by(LANES) {
            let c = load(cost, k);
            let mut sum = load(base, k);
            for j in 0..N {
                let (lo, mid, hi) = (load(prev[j], k), load(prev[j], k + 1), load(prev[j], k + 2));
                let best = _mm256_min_epu16(
                    _mm256_min_epu16(mid, _mm256_adds_epu16(_mm256_min_epu16(lo, hi), p1)),
                    jump[j],
                );
                // best ≥ min L', so the difference never underflows.
                let v = _mm256_adds_epu16(c, _mm256_sub_epi16(best, prev_least[j]));
                unsafe { _mm256_storeu_si256(out[j].as_mut_ptr().add(k + 1).cast(), v) };
                least[j] = _mm256_min_epu16(least[j], v);
                sum = _mm256_adds_epu16(sum, v);
            }
            unsafe { _mm256_storeu_si256(total.as_mut_ptr().add(k).cast(), sum) };
        }
        let mut minima = [0u16; N];
        for (m, &v) in minima.iter_mut().zip(&least) {
            *m = lane_min(v);
        }
        minima
    }
}

/// Where a row's summed path costs go: into the buffer a later pass adds to, or straight to the
/// winner-take-all.
enum Sink<'a> {
    Sums(&'a mut [u16]),
    Winners(&'a mut RowWinners),
}

impl Sink<'_> {
    /// Takes pixel `x`'s summed costs.
    #[inline(always)]
    fn take(&mut self, x: usize, total: &[u16], params: &SgmParams) {
        let nd = total.len();
        match self {
            Sink::Sums(out) => out[x * nd..(x + 1) * nd].copy_from_slice(total),
            Sink::Winners(winners) => winners.take(x, total, params),
        }
    }
}

/// One row of one pass: the paths from the previous row (`prev` → `cur`, predecessor offsets
/// `offsets`) and, when `horizontal`, the two in-row ones, added to `base` (the first pass's sums, in
/// two-pass modes) and handed to `sink`. As OpenCV: a left-to-right sweep advances the left-to-right
/// path with the vertical ones into `sums`, then a right-to-left sweep adds the last path and hands
/// each pixel over while its costs are in cache. `N` counts the paths of the first sweep.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn row_paths<const N: usize>(
    cost: &[u16],
    rows: &mut RowBuffers,
    vertical: &mut VerticalPaths,
    horizontal: bool,
    first: bool,
    base: Option<&[u16]>,
    sink: &mut Sink,
    params: &SgmParams,
) {
    let nd = rows.total.len();
    let (x_lo, x_hi) = (rows.columns.start, rows.columns.end);
    let cell = nd + 2;
    let in_row = horizontal as usize;
    let RowBuffers {
        start,
        zeros,
        sums,
        total,
        path,
        next,
        avx2,
        guide,
        row,
        prev_row,
        ..
    } = rows;
    let (row, prev_row) = (*row, *prev_row);
    let avx2 = *avx2;
    let (prev, cur, offsets) = (&vertical.prev, &mut vertical.cur, vertical.offsets);
    // P2 of each path at x (and for the right-to-left path), from the colour step to its predecessor.
    let p2_at = |x: usize, in_row_from: Option<usize>| -> [u16; N] {
        let Some(g) = guide.as_ref() else {
            return [params.p2; N];
        };
        let mut p2 = [params.p2; N];
        if let Some(f) = in_row_from {
            p2[0] = g.p2(row, x, row, f);
        }
        if let Some(prev_row) = prev_row {
            for (j, &offset) in offsets.iter().enumerate() {
                let f = (x as i64 + offset).clamp(0, g.w as i64 - 1) as usize;
                p2[in_row + j] = g.p2(row, x, prev_row, f);
            }
        }
        p2
    };
    let mut least_in_row = 0u16;
    for x in x_lo..x_hi {
        // Path j's predecessor: x − 1 on this row for the in-row path, else on the previous row; a
        // path that has not started (at the matched columns' borders) takes the start cell and
        // minimum 0.
        let mut prev_cells: [&[u16]; N] = [start.as_slice(); N];
        let mut prev_least = [0u16; N];
        if horizontal && x > x_lo {
            (prev_cells[0], prev_least[0]) = (path.as_slice(), least_in_row);
        }
        if !first {
            for (j, (&offset, row)) in offsets.iter().zip(prev).enumerate() {
                let f = x as i64 + offset;
                if (x_lo as i64..x_hi as i64).contains(&f) {
                    let f = f as usize;
                    prev_cells[in_row + j] = &row.values[f * cell..(f + 1) * cell];
                    prev_least[in_row + j] = row.least[f];
                }
            }
        }
        let mut next_in_row = Some(next.as_mut_slice());
        let mut cur_cells = cur.iter_mut().map(|r| &mut r.values[x * cell..(x + 1) * cell]);
        let out: [&mut [u16]; N] = std::array::from_fn(|j| {
            if j < in_row {
                next_in_row.take().expect("one in-row path")
            } else {
                cur_cells.next().expect("a row per vertical path")
            }
        });
        let span = x * nd..(x + 1) * nd;
        let base = base.map_or(zeros.as_slice(), |b| &b[span.clone()]);
        let in_row_from = (horizontal && x > x_lo).then(|| x - 1);
        let least = update::<N>(
            &cost[span.clone()],
            prev_cells,
            prev_least,
            out,
            base,
            &mut sums[span],
            (params.p1, p2_at(x, in_row_from)),
            avx2,
        );
        for (j, l) in least.into_iter().enumerate() {
            if j < in_row {
                least_in_row = l;
            } else {
                cur[j - in_row].least[x] = l;
            }
        }
        if horizontal {
            std::mem::swap(path, next);
        }
    }
    std::mem::swap(&mut vertical.prev, &mut vertical.cur);
    if !horizontal {
        for x in x_lo..x_hi {
            sink.take(x, &sums[x * nd..(x + 1) * nd], params);
        }
        return;
    }
    for x in (x_lo..x_hi).rev() {
        let (from, from_least) = if x + 1 == x_hi {
            (start.as_slice(), 0)
        } else {
            (path.as_slice(), least_in_row)
        };
        let span = x * nd..(x + 1) * nd;
        let p2 = match guide.as_ref() {
            Some(g) if x + 1 < x_hi => g.p2(row, x, row, x + 1),
            _ => params.p2,
        };
        least_in_row = update::<1>(
            &cost[span.clone()],
            [from],
            [from_least],
            [next],
            &sums[span],
            total,
            (params.p1, [p2]),
            avx2,
        )[0];
        std::mem::swap(path, next);
        sink.take(x, total, params);
    }
}

/// A row's working buffers: the cell of a path that has not started, zeros (no base), the first
/// sweep's sums (`w·D`), one pixel's total, and the in-row path's current and next cells.
struct RowBuffers<'a> {
    start: Vec<u16>,
    zeros: Vec<u16>,
    sums: Vec<u16>,
    total: Vec<u16>,
    path: Vec<u16>,
    next: Vec<u16>,
    /// Whether the CPU has AVX2, for the path kernel.
    avx2: Option<Avx2>,
    /// The columns the paths run over (`CostInputs::columns`).
    columns: std::ops::Range<usize>,
    /// With colour-adaptive P2: the left image and the P2 per colour step.
    guide: Option<P2Guide<'a>>,
    /// The row being aggregated and the one its vertical paths come from (none on the first).
    row: usize,
    prev_row: Option<usize>,
}

/// Colour-adaptive P2: the left image's RGB bytes and P2 for each largest channel step 0–255.
struct P2Guide<'a> {
    rgb: &'a [u8],
    w: usize,
    table: [u16; 256],
}

impl<'a> P2Guide<'a> {
    fn new(rgb: &'a [u8], w: usize, params: &SgmParams) -> Self {
        let tau = params.p2_colour_scale as f64;
        let table = std::array::from_fn(|step| {
            let scaled = params.p2 as f64 * tau / (tau + step as f64);
            (scaled.round() as u16).max(params.p1)
        });
        P2Guide { rgb, w, table }
    }

    /// P2 between pixel (x, y) and its predecessor (fx, fy).
    #[inline(always)]
    fn p2(&self, y: usize, x: usize, fy: usize, fx: usize) -> u16 {
        let (a, b) = (3 * (y * self.w + x), 3 * (fy * self.w + fx));
        let step = (0..3)
            .map(|c| self.rgb[a + c].abs_diff(self.rgb[b + c]))
            .max()
            .unwrap_or(0);
        self.table[step as usize]
    }
}

impl<'a> RowBuffers<'a> {
    fn new(inputs: &CostInputs<'a>, params: &SgmParams) -> Self {
        let (w, nd) = (inputs.w, inputs.window.num_disparities);
        RowBuffers {
            start: start_cell(nd),
            zeros: vec![0; nd],
            sums: vec![0; w * nd],
            total: vec![0; nd],
            path: start_cell(nd),
            next: start_cell(nd),
            avx2: inputs.avx2,
            columns: inputs.columns(),
            guide: inputs
                .guide
                .filter(|_| params.p2_colour_scale > 0)
                .map(|rgb| P2Guide::new(rgb, inputs.w, params)),
            row: 0,
            prev_row: None,
        }
    }
}

macro_rules! row_paths_for {
    ($($name:ident = $n:literal),*) => {$(
        crate::simd::multiversion! {
            #[allow(clippy::too_many_arguments)]
            fn $name(cost: &[u16], rows: &mut RowBuffers, vertical: &mut VerticalPaths, horizontal: bool, first: bool, base: Option<&[u16]>, sink: &mut Sink, params: &SgmParams) {
                row_paths::<$n>(cost, rows, vertical, horizontal, first, base, sink, params)
            }
        }
    )*};
}

row_paths_for!(row_paths_1 = 1, row_paths_2 = 2, row_paths_3 = 3, row_paths_4 = 4);

/// The paths that come from the previous row, for a whole row: their current and previous rows of
/// padded cells, and the x offset of each path's predecessor (−1, 0 or 1).
struct VerticalPaths {
    prev: Vec<PathRow>,
    cur: Vec<PathRow>,
    offsets: &'static [i64],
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
}

/// Advances every path of a pass by one row and hands the sums on (see `row_paths`).
#[allow(clippy::too_many_arguments)]
fn advance(
    cost: &[u16],
    rows: &mut RowBuffers,
    vertical: &mut VerticalPaths,
    horizontal: bool,
    first: bool,
    base: Option<&[u16]>,
    sink: &mut Sink,
    params: &SgmParams,
) {
    match vertical.offsets.len() + horizontal as usize {
        1 => row_paths_1(cost, rows, vertical, horizontal, first, base, sink, params),
        2 => row_paths_2(cost, rows, vertical, horizontal, first, base, sink, params),
        3 => row_paths_3(cost, rows, vertical, horizontal, first, base, sink, params),
        4 => row_paths_4(cost, rows, vertical, horizontal, first, base, sink, params),
        n => unreachable!("{n} paths in one sweep: passes have 1 or 3 vertical paths"),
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
const BATCH_ROWS: usize = 1;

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

/// One pass over the image: the rows in the pass's order, each one's costs made on another worker
/// while the rows before it are aggregated (the two halves of the work are about equal, so two threads
/// take about half the time of one). `step(y, cost, rows, paths, first)` advances the paths over a row.
fn run_pass(
    inputs: &CostInputs,
    params: &SgmParams,
    pass: &Pass,
    mut step: impl FnMut(usize, &[u16], &mut RowBuffers, &mut VerticalPaths, bool) + Send,
) {
    let (w, h, nd) = (inputs.w, inputs.h, inputs.window.num_disparities);
    let stride = w * nd;
    let mut rows = RowBuffers::new(inputs, params);
    let mut vertical = VerticalPaths::new(w, nd, pass.offsets);
    let mut stream = CostStream::new(inputs);
    let (mut ready, mut spare) = (Batch::new(stride), Batch::new(stride));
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
                if let Some(next) = batches.get(b + 1) {
                    spare.prepare(&mut stream, next);
                }
            },
            || {
                for (i, &y) in ready.rows.iter().enumerate() {
                    let cost = &ready.cost[i * stride..(i + 1) * stride];
                    rows.row = y;
                    rows.prev_row = match pass.downwards {
                        _ if y == order[0] => None,
                        true => Some(y - 1),
                        false => Some(y + 1),
                    };
                    step(y, cost, &mut rows, &mut vertical, y == order[0]);
                }
            },
        );
        std::mem::swap(&mut ready, &mut spare);
    }
}

/// Aggregates all paths and picks each pixel's winner, calling `finish(y, winners)` for each row once
/// its winners are known.
fn aggregate(inputs: &CostInputs, p: &SgmParams, mut finish: impl FnMut(usize, &mut RowWinners) + Send) {
    match p.paths.passes() {
        [pass] => {
            let mut winners = RowWinners::new(inputs);
            run_pass(inputs, p, pass, |y, cost, rows, vertical, first| {
                winners.clear();
                let mut sink = Sink::Winners(&mut winners);
                advance(cost, rows, vertical, pass.horizontal, first, None, &mut sink, p);
                finish(y, &mut winners);
            });
        }
        [down, up] => aggregate_two_way(inputs, p, (down, up), finish),
        passes => unreachable!("{} passes: modes have one or two", passes.len()),
    }
}

/// The two-pass modes: the downward and the upward pass run side by side, each with its own costs and
/// paths. Of each row, the pass that gets there first keeps its sums (`w·D` u16; at most the whole
/// image's, when the passes meet or on one thread) and the second adds its own and picks the winners.
/// Saturating sums do not depend on the order, so the result is the same either way.
fn aggregate_two_way(
    inputs: &CostInputs,
    p: &SgmParams,
    passes: (&Pass, &Pass),
    finish: impl FnMut(usize, &mut RowWinners) + Send,
) {
    let (w, h, nd) = (inputs.w, inputs.h, inputs.window.num_disparities);
    let kept: Vec<std::sync::Mutex<Option<Vec<u16>>>> = (0..h).map(|_| Default::default()).collect();
    // Rows of sums already used, for the next rows to keep.
    let free: std::sync::Mutex<Vec<Vec<u16>>> = Default::default();
    let fresh = || {
        free.lock()
            .unwrap_or_else(|e| e.into_inner())
            .pop()
            .unwrap_or_else(|| vec![0u16; w * nd])
    };
    let finish = std::sync::Mutex::new(finish);
    let run = |pass: &Pass| {
        let mut winners = RowWinners::new(inputs);
        let mut own = vec![0u16; w * nd];
        let lock = |y: usize| kept[y].lock().unwrap_or_else(|e| e.into_inner());
        run_pass(inputs, p, pass, |y, cost, rows, vertical, first| {
            let horizontal = pass.horizontal;
            winners.clear();
            let other = lock(y).take();
            if let Some(other) = other {
                // Second here: the other pass's sums are the base.
                let mut sink = Sink::Winners(&mut winners);
                advance(
                    cost,
                    rows,
                    vertical,
                    horizontal,
                    first,
                    Some(&other),
                    &mut sink,
                    p,
                );
                free.lock().unwrap_or_else(|e| e.into_inner()).push(other);
            } else {
                let mut sink = Sink::Sums(&mut own);
                advance(cost, rows, vertical, horizontal, first, None, &mut sink, p);
                let mut slot = lock(y);
                match slot.take() {
                    None => {
                        // First here: keep the sums for the other pass.
                        *slot = Some(std::mem::replace(&mut own, fresh()));
                        return;
                    }
                    Some(other) => {
                        // Both passes made this row at once: add them here.
                        drop(slot);
                        for (o, v) in own.iter_mut().zip(&other) {
                            *o = o.saturating_add(*v);
                        }
                        pick_row(&own, &mut winners, p);
                        free.lock().unwrap_or_else(|e| e.into_inner()).push(other);
                    }
                }
            }
            let mut finish = finish.lock().unwrap_or_else(|e| e.into_inner());
            (*finish)(y, &mut winners);
        });
    };
    rayon::join(|| run(passes.0), || run(passes.1));
}

crate::simd::multiversion! {
    /// The winners of one row of path totals (`w·D`).
    fn pick_row(totals: &[u16], winners: &mut RowWinners, params: &SgmParams) {
        let nd = winners.window.num_disparities;
        for x in winners.first..winners.end {
            winners.take(x, &totals[x * nd..(x + 1) * nd], params);
        }
    }
}

/// The winner of one pixel's aggregated costs: its index and cost, or `None` when another disparity
/// (not a neighbour) comes within the uniqueness ratio.
#[inline(always)]
fn winner(s: &[u16], uniqueness_ratio: u32, avx2: Option<Avx2>) -> Option<(usize, u16)> {
    let Pick { best, index, rival } = pick(s, avx2);
    let factor = 100 - uniqueness_ratio.min(100);
    (rival as u32 * factor >= best as u32 * 100).then_some((index, best))
}

/// One row's winner-take-all: per pixel the winning disparity index (−1: none), its cost, and the
/// sub-pixel disparity in pixels and in OpenCV's 1/16 px (for the left-right check to round as it does).
struct RowWinners {
    window: Window,
    /// The matched columns (`CostInputs::columns`): as OpenCV, only those where every disparity of
    /// the window has a right pixel.
    first: usize,
    end: usize,
    index: Vec<i64>,
    cost: Vec<u16>,
    disparity: Vec<f32>,
    fixed: Vec<i64>,
    /// The right image's winners, for the left-right check.
    right_cost: Vec<u16>,
    right_index: Vec<i64>,
    /// Whether the CPU has AVX2, for the winner kernel.
    avx2: Option<Avx2>,
}

impl RowWinners {
    fn new(inputs: &CostInputs) -> Self {
        let (w, columns) = (inputs.w, inputs.columns());
        RowWinners {
            window: inputs.window,
            first: columns.start,
            end: columns.end,
            index: vec![-1; w],
            cost: vec![0; w],
            disparity: vec![f32::NAN; w],
            fixed: vec![0; w],
            right_cost: vec![u16::MAX; w],
            right_index: vec![-1; w],
            avx2: inputs.avx2,
        }
    }

    fn clear(&mut self) {
        self.index.fill(-1);
    }

    /// Pixel `x`'s winner from its aggregated costs `s`, with parabola sub-pixel refinement.
    #[inline(always)]
    fn take(&mut self, x: usize, s: &[u16], p: &SgmParams) {
        if x < self.first {
            return;
        }
        let Some((k, best)) = winner(s, p.uniqueness_ratio, self.avx2) else {
            return;
        };
        let min_d = self.window.min_disparity as i64;
        // Near the left border (full borders) only disparities ≤ x have a right pixel; the others
        // carry the largest cost and win only where nothing matched.
        let feasible = (x as i64 - min_d + 1).clamp(0, s.len() as i64) as usize;
        if k >= feasible {
            return;
        }
        // OpenCV's parabola in its 1/16 px fixed point (integer division truncating): the output
        // and the left-right check both use it.
        let mut fixed = (min_d + k as i64) * 16;
        if k > 0 && k + 1 < feasible {
            let (a, b, c) = (s[k - 1] as i64, best as i64, s[k + 1] as i64);
            let denom = (a + c - 2 * b).max(1);
            fixed += ((a - c) * 16 + denom) / (denom * 2);
        }
        let d = fixed as f32 / 16.0;
        (self.index[x], self.cost[x], self.disparity[x], self.fixed[x]) = (k as i64, best, d, fixed);
    }

    /// The row's disparities into `out` (NaN where none), after the left-right check.
    fn write(&mut self, p: &SgmParams, out: &mut [f32]) {
        let w = out.len();
        let min_d = self.window.min_disparity as i64;
        out.fill(f32::NAN);
        self.right_cost.fill(u16::MAX);
        self.right_index.fill(-1);
        for (x, slot) in out.iter_mut().enumerate().skip(self.first) {
            let k = self.index[x];
            if k < 0 {
                continue;
            }
            // The right image's disparity: the left winner of least cost landing on each right pixel
            // (on a tie the rightmost, as OpenCV, which walks the row right to left).
            let xr = x as i64 - (min_d + k);
            if (0..w as i64).contains(&xr) && self.cost[x] <= self.right_cost[xr as usize] {
                self.right_cost[xr as usize] = self.cost[x];
                self.right_index[xr as usize] = k;
            }
            *slot = self.disparity[x];
        }
        if p.disp12_max_diff < 0 {
            return;
        }
        // Left-right check with the 1/16-px disparity rounded down and up (OpenCV's rule): the pixel is
        // dropped only if the right image disagrees with both.
        let max_diff = p.disp12_max_diff as i64;
        // A right pixel without a winner holds, as in OpenCV's buffer, its scaled invalid value
        // 16·(min − 1), which its check takes for a disparity when it is ≥ min (min ≥ 2): such right
        // pixels then disagree with left disparities far from it.
        let unmatched = Some(16 * (min_d - 1)).filter(|&d| d >= min_d);
        let right_disparity = |xr: usize| match self.right_index[xr] {
            k if k >= 0 => Some(min_d + k),
            _ => unmatched,
        };
        for (x, slot) in out.iter_mut().enumerate().skip(self.first) {
            if self.index[x] < 0 {
                continue;
            }
            let disagrees = |di: i64| {
                let xr = x as i64 - di;
                (0..w as i64).contains(&xr)
                    && right_disparity(xr as usize).is_some_and(|d| (d - di).abs() > max_diff)
            };
            let fixed = self.fixed[x];
            if disagrees(fixed >> 4) && disagrees((fixed + 15) >> 4) {
                *slot = f32::NAN;
            }
        }
    }
}

/// Disparity of the left image by SGM, on the current rayon pool (run it inside `ThreadPool::install`
/// to choose the number of threads). Memory: a few batches of cost rows, plus in the two-pass modes the
/// sums of the rows one pass has reached and the other not yet (at most `w·h·D` u16).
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
    let avx2 = Avx2::detect();
    let mut data = vec![f32::NAN; w * h];
    let mut finish =
        |y: usize, winners: &mut RowWinners| winners.write(params, &mut data[y * w..(y + 1) * w]);
    let inputs = |images| CostInputs {
        images,
        w,
        h,
        window,
        block: params.block_size,
        avx2,
        borders: params.borders,
        guide: Some(left.as_raw().as_slice()),
    };
    match params.cost {
        MatchingCost::BirchfieldTomasi => {
            let ((pl, rl), (pr, rr)) = rayon::join(
                || (prefilter(left, cap), raw(left)),
                || (prefilter(right, cap), raw(right)),
            );
            let images = CostImages::BirchfieldTomasi {
                left: &pl,
                right: &pr,
                left_raw: &rl,
                right_raw: &rr,
                cap,
            };
            aggregate(&inputs(images), params, &mut finish);
        }
        MatchingCost::Census => {
            let (cl, cr) = rayon::join(|| census(left, false), || census(right, true));
            let images = CostImages::Census {
                left: &cl,
                right_reversed: &cr,
            };
            aggregate(&inputs(images), params, &mut finish);
        }
    }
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
        median_row(rows, invalid, out);
    });
}

/// Pixels per step of the row median: one 256-bit vector of f32.
const MEDIAN_LANES: usize = 8;

crate::simd::multiversion! {
    /// One row of the 3×3 median from the rows above, at and below it (`rows`), into `out`: the
    /// interior eight pixels a step, the rest one at a time.
    fn median_row(rows: [&[f32]; 3], invalid: f32, out: &mut [f32]) {
        let w = out.len();
        let finish = |m: f32| if m > invalid { m } else { f32::NAN };
        let mut x = 1;
        while x + MEDIAN_LANES < w {
            let mut v = [[0f32; MEDIAN_LANES]; 9];
            for (i, row) in rows.iter().enumerate() {
                for dx in 0..3 {
                    v[3 * i + dx].copy_from_slice(&row[x + dx - 1..x + dx - 1 + MEDIAN_LANES]);
                }
            }
            let m = median9(v);
            for (o, m) in out[x..x + MEDIAN_LANES].iter_mut().zip(m) {
                *o = finish(m);
            }
            x += MEDIAN_LANES;
        }
        let rest = (x..w).chain(std::iter::once(0));
        for x in rest {
            let (xm, xp) = (x.saturating_sub(1), (x + 1).min(w - 1));
            let mut v = [[0f32; 1]; 9];
            for (i, row) in rows.iter().enumerate() {
                (v[3 * i][0], v[3 * i + 1][0], v[3 * i + 2][0]) = (row[xm], row[x], row[xp]);
            }
            out[x] = finish(median9(v)[0]);
        }
    }
}

/// Lane-wise median of nine values by a fixed exchange network (no branches; no NaN among them).
#[inline(always)]
fn median9<const L: usize>(mut v: [[f32; L]; 9]) -> [f32; L] {
    let mut sort = |a: usize, b: usize| {
        let (p, q) = (v[a], v[b]);
        v[a] = std::array::from_fn(|i| if p[i] < q[i] { p[i] } else { q[i] });
        v[b] = std::array::from_fn(|i| if p[i] < q[i] { q[i] } else { p[i] });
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
    fn adaptive_p2_falls_with_the_colour_step_and_never_below_p1() {
        let params = SgmParams {
            p2_colour_scale: 10,
            ..SgmParams::default()
        };
        // Three pixels of one row: (10, 20, 30), (10, 30, 30), (200, 30, 30): steps 10, then 190.
        let guide = P2Guide::new(&[10, 20, 30, 10, 30, 30, 200, 30, 30], 3, &params);
        assert_eq!(guide.p2(0, 0, 0, 0), 864, "no step: P2 itself");
        assert_eq!(guide.p2(0, 1, 0, 0), 432, "a step of τ halves it");
        assert_eq!(guide.table[90], 216, "P2·10/100 rounds to 86, held at P1");
        assert_eq!(guide.p2(0, 2, 0, 1), 216);
        assert!(guide.table.windows(2).all(|t| t[0] >= t[1]));
    }

    /// A textured pair at disparity `shift` everywhere (left x shows what right x − shift shows),
    /// `w` × 24.
    fn shifted_pair(w: u32, shift: u32) -> (RgbImage, RgbImage) {
        let mut rng = crate::TestRng(99);
        let noise: Vec<u8> = (0..(w + shift) * 24).map(|_| (rng.next() >> 56) as u8).collect();
        let texture = |x: u32, y: u32| {
            let v = noise[(y * (w + shift) + x) as usize];
            image::Rgb([v, v / 2 + 60, 255 - v])
        };
        (
            RgbImage::from_fn(w, 24, texture),
            RgbImage::from_fn(w, 24, |x, y| texture(x + shift, y)),
        )
    }

    #[test]
    fn full_borders_match_the_left_columns_the_right_camera_sees() {
        let (left, right) = shifted_pair(160, 20);
        let window = Window {
            min_disparity: 4,
            num_disparities: 64,
        };
        let run = |borders| {
            let params = SgmParams {
                borders,
                speckle_window_size: 0,
                ..SgmParams::default()
            };
            compute(&left, &right, window, &params).unwrap()
        };
        let (full, opencv) = (run(Borders::Full), run(Borders::OpenCv));
        let rows = 2..22;
        let share = |map: &DisparityMap, xs: std::ops::Range<usize>, ok: &dyn Fn(f32) -> bool| {
            let n = rows.len() * xs.len();
            let hits = rows
                .clone()
                .flat_map(|y| xs.clone().map(move |x| (x, y)))
                .filter(|&(x, y)| ok(map.data[y * map.width + x]))
                .count();
            hits as f64 / n as f64
        };
        let right_20 = |d: f32| (d - 20.0).abs() <= 1.0;
        // Columns 24..68 (the window's first min + D): OpenCV's borders leave them out; full borders
        // match them wherever the right camera sees the point (x ≥ 20), a few columns past it.
        let border = 24..68;
        assert_eq!(share(&opencv, border.clone(), &|d| d.is_finite()), 0.0);
        let recovered = share(&full, border.clone(), &right_20);
        assert!(
            recovered > 0.95,
            "full borders matched {recovered:.3} of the border columns"
        );
        // Inside, both find the disparity.
        assert!(share(&full, 70..150, &right_20) > 0.97 && share(&opencv, 70..150, &right_20) > 0.97);
        // Left of min, nothing is matched by either.
        assert_eq!(share(&full, 0..4, &|d| d.is_finite()), 0.0);
    }

    #[test]
    fn windows_wider_than_the_image_give_no_disparities_not_a_panic() {
        let (left, right) = shifted_pair(40, 5);
        for (min_disparity, num_disparities) in [(0, 64), (40, 16), (60, 8), (-8, 80)] {
            for borders in [Borders::Full, Borders::OpenCv] {
                let window = Window {
                    min_disparity,
                    num_disparities,
                };
                let params = SgmParams {
                    borders,
                    ..SgmParams::default()
                };
                let map = compute(&left, &right, window, &params).unwrap();
                assert_eq!((map.width, map.height), (40, 24));
                if min_disparity >= 40
                    || borders == Borders::OpenCv && min_disparity + num_disparities as i32 >= 40
                {
                    assert_eq!(map.density(), 0.0, "{window:?} {borders:?}");
                }
            }
        }
        // All-invalid input (flat images): no panic, whatever is found.
        let flat = RgbImage::from_pixel(40, 24, image::Rgb([90, 90, 90]));
        let window = Window {
            min_disparity: 0,
            num_disparities: 16,
        };
        for borders in [Borders::Full, Borders::OpenCv] {
            let params = SgmParams {
                borders,
                ..SgmParams::default()
            };
            assert!(compute(&flat, &flat, window, &params).is_ok());
        }
    }

    #[test]
    fn median_network_and_map_median_follow_opencv() {
        let mut rng = crate::TestRng(12345);
        for _ in 0..2000 {
            let v: [f32; 9] = std::array::from_fn(|_| ((rng.next() >> 40) % 7) as f32);
            let mut sorted = v;
            sorted.sort_by(f32::total_cmp);
            assert_eq!(median9(v.map(|x| [x]))[0], sorted[4], "{v:?}");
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

    #[test]
    fn the_path_kernel_agrees_with_the_portable_lanes() {
        let mut rng = crate::TestRng(3);
        let mut next = |range: u64| ((rng.next() >> 33) % range) as u16;
        let avx2 = Avx2::detect();
        for nd in [16usize, 45, 96, 256] {
            for _ in 0..50 {
                let cost: Vec<u16> = (0..nd).map(|_| next(3000)).collect();
                let base: Vec<u16> = (0..nd).map(|_| next(60000)).collect();
                let cells: Vec<Vec<u16>> = (0..4)
                    .map(|_| {
                        let mut c = start_cell(nd);
                        for v in &mut c[1..=nd] {
                            *v = next(5000);
                        }
                        c
                    })
                    .collect();
                let least: [u16; 4] = std::array::from_fn(|j| *cells[j][1..=nd].iter().min().unwrap());
                let prev: [&[u16]; 4] = std::array::from_fn(|j| cells[j].as_slice());
                let run = |vector: Option<Avx2>| {
                    let mut out: Vec<Vec<u16>> = (0..4).map(|_| start_cell(nd)).collect();
                    let mut total = vec![0u16; nd];
                    let [a, b, c, d] = &mut out[..] else {
                        unreachable!()
                    };
                    let minima = update::<4>(
                        &cost,
                        prev,
                        least,
                        [a, b, c, d],
                        &base,
                        &mut total,
                        (216, [864, 216, 500, 864]),
                        vector,
                    );
                    (out, total, minima)
                };
                let (scalar, lanes) = (run(None), run(avx2));
                assert_eq!(scalar, lanes, "nd {nd}");
                assert!(
                    scalar.1.contains(&u16::MAX) || scalar.1.iter().any(|&t| t > 10000),
                    "sums are exercised"
                );
            }
        }
    }
}
