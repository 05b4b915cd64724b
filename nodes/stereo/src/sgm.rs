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

    /// The parameter value naming this cost: `bt` or `census`.
    pub fn name(self) -> &'static str {
        match self {
            MatchingCost::BirchfieldTomasi => "bt",
            MatchingCost::Census => "census",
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

/// One path's costs over a row: `w + 2` padded cells of `D + 2` values, and each cell's minimum. Cell
/// x + 1 holds column x. Cells never written (the two at the ends, and columns outside the matched
/// ones) stay start cells: the predecessor of a path that has not started, of minimum 0, whose update
/// gives the cost itself. So no pixel of a sweep is a border case. (`PathRow::new(0, D)`: the two
/// cells of an in-row path's ring, `PathIo::InRow`.)
struct PathRow {
    values: Vec<u16>,
    least: Vec<u16>,
}

impl PathRow {
    fn new(w: usize, nd: usize) -> Self {
        let mut values = vec![0u16; (w + 2) * (nd + 2)];
        for cell in values.chunks_exact_mut(nd + 2) {
            (cell[0], cell[nd + 1]) = (PAD, PAD);
        }
        PathRow {
            values,
            least: vec![0u16; w + 2],
        }
    }

    /// Whether this is a row of `w + 2` cells for `nd` disparities (overflow-checked: the sweep kernel
    /// indexes by it).
    fn fits(&self, w: usize, nd: usize) -> bool {
        let cells = w.checked_add(2);
        let values = cells.and_then(|c| nd.checked_add(2).and_then(|cell| c.checked_mul(cell)));
        values == Some(self.values.len()) && cells == Some(self.least.len())
    }
}

/// The cells of pixel x's predecessor (offset −1, 0, 1) and its own: in a row of cells column + 1, in
/// an in-row path's ring (mod 2).
#[inline(always)]
fn path_slots(x: usize, offset: isize, ring: bool) -> (usize, usize) {
    let (from, at) = ((x as isize + 1 + offset) as usize, x + 1);
    if ring {
        (from & 1, at & 1)
    } else {
        (from, at)
    }
}

/// One disparity of the path recurrence, from the predecessor's costs at d − 1, d, d + 1:
/// C + min(L'(d), min(L'(d − 1), L'(d + 1)) + P1, jump) − floor, where jump = min L' + P2 and
/// floor = min L' (best ≥ floor, so the difference never underflows). The vector kernels do the same
/// lane by lane.
#[inline(always)]
fn path_cost(c: u16, (lo, mid, hi): (u16, u16, u16), p1: u16, jump: u16, floor: u16) -> u16 {
    let best = mid.min(lo.min(hi).saturating_add(p1)).min(jump);
    c.saturating_add(best - floor)
}

/// Where one path of a sweep reads its predecessors and writes its costs.
enum PathIo<'a> {
    /// A path from the previous row: pixel x's predecessor is column x + `offset` (−1, 0, 1) of `prev`.
    Rows {
        prev: &'a PathRow,
        cur: &'a mut PathRow,
        offset: isize,
    },
    /// An in-row path: the predecessor is the pixel the sweep did just before (`offset` −1 going
    /// right, +1 going left), in a ring of two cells (`PathRow::new(0, D)`): pixel x's cell is
    /// (x + 1) mod 2. The sweep makes its first predecessor a start cell.
    InRow { ring: &'a mut PathRow, offset: isize },
}

impl PathIo<'_> {
    fn offset(&self) -> isize {
        match self {
            PathIo::Rows { offset, .. } | PathIo::InRow { offset, .. } => *offset,
        }
    }

    /// The cells of pixel x's predecessor and its own (`path_slots`).
    #[inline(always)]
    fn slots(&self, x: usize) -> (usize, usize) {
        path_slots(x, self.offset(), matches!(self, PathIo::InRow { .. }))
    }

    /// Pixel x's predecessor cell and minimum, and its own cell and minimum to write (`nd` values a
    /// cell plus padding).
    #[inline(always)]
    fn cells(&mut self, x: usize, nd: usize) -> (&[u16], u16, &mut [u16], &mut u16) {
        let (cell, (from, at)) = (nd + 2, self.slots(x));
        match self {
            PathIo::Rows { prev, cur, .. } => (
                &prev.values[from * cell..(from + 1) * cell],
                prev.least[from],
                &mut cur.values[at * cell..(at + 1) * cell],
                &mut cur.least[at],
            ),
            PathIo::InRow { ring, .. } => {
                let PathRow { values, least } = &mut **ring;
                let from_least = least[from];
                if from < at {
                    let (before, rest) = values.split_at_mut(at * cell);
                    let prev = &before[from * cell..(from + 1) * cell];
                    (prev, from_least, &mut rest[..cell], &mut least[at])
                } else {
                    let (before, rest) = values.split_at_mut(from * cell);
                    let own = &mut before[at * cell..(at + 1) * cell];
                    (&rest[..cell], from_least, own, &mut least[at])
                }
            }
        }
    }
}

/// One sweep of `N` paths over a row's matched columns, left to right or right to left: for each
/// pixel x and path j with predecessor p, L_j(x, d) = C(x, d) + min(L_j(p, d), L_j(p, d ± 1) + P1,
/// min L_j(p) + P2) − min L_j(p), and `out`(x, d) = `base`(x, d) + Σ_j L_j(x, d), saturating.
struct Sweep<'s, 'g, const N: usize> {
    w: usize,
    nd: usize,
    columns: std::ops::Range<usize>,
    leftwards: bool,
    /// Pixel costs, base and output of the row: `[x·D + k]`.
    cost: &'s [u16],
    base: Option<&'s [u16]>,
    out: &'s mut [u16],
    /// `out` is one cell, rewritten for every pixel (for an `each` that takes each pixel at once).
    out_cell: bool,
    paths: [PathIo<'s>; N],
    p1: u16,
    p2: u16,
    /// With colour-adaptive P2: the left image; the row and the one the vertical paths come from.
    guide: Option<&'s P2Guide<'g>>,
    row: usize,
    prev_row: usize,
}

impl<const N: usize> Sweep<'_, '_, N> {
    /// Asserts that every cell the sweep touches is inside its buffers: the kernels index by it.
    fn check(&self) {
        let (w, nd) = (self.w, self.nd);
        let span = self
            .columns
            .end
            .checked_mul(nd)
            .expect("a row of costs fits in memory");
        assert!(self.columns.end <= w && nd > 0);
        assert!(self.cost.len() >= span && self.out.len() >= if self.out_cell { nd } else { span });
        assert!(self.base.is_none_or(|b| b.len() >= span));
        for path in &self.paths {
            match path {
                PathIo::Rows { prev, cur, offset } => {
                    assert!(prev.fits(w, nd) && cur.fits(w, nd) && (-1..=1).contains(offset))
                }
                PathIo::InRow { ring, offset } => {
                    assert!(ring.fits(0, nd) && *offset == if self.leftwards { 1 } else { -1 })
                }
            }
        }
        if let Some(g) = self.guide {
            assert!(g.rgb.len() >= 3 * g.w * (self.row.max(self.prev_row) + 1) && g.w == w);
        }
    }

    /// The `i`-th column of the sweep (i < the number of matched columns).
    #[inline(always)]
    fn column(&self, i: usize) -> usize {
        match self.leftwards {
            true => self.columns.end - 1 - i,
            false => self.columns.start + i,
        }
    }

    /// Each path's P2 at x: from the colour step to its predecessor with a guide, else constant (where
    /// the predecessor is a start cell P2 does not matter).
    #[inline(always)]
    fn p2_at(&self, x: usize, from: &[(isize, usize); N]) -> [u16; N] {
        let Some(g) = self.guide else {
            return [self.p2; N];
        };
        from.map(|(offset, row)| {
            let f = (x as isize + offset).clamp(0, self.w as isize - 1) as usize;
            g.p2(self.row, x, row, f)
        })
    }

    /// Each path's predecessor offset and row (for `p2_at`).
    fn predecessors(&self) -> [(isize, usize); N] {
        std::array::from_fn(|j| match &self.paths[j] {
            PathIo::Rows { offset, .. } => (*offset, self.prev_row),
            PathIo::InRow { offset, .. } => (*offset, self.row),
        })
    }

    /// Runs the sweep, calling `each(x, out of x)` after every pixel: with the AVX2 kernel when the
    /// CPU has it, else in portable lanes (the same values).
    #[inline(always)]
    fn run(&mut self, avx2: Option<Avx2>, each: impl FnMut(usize, &[u16])) {
        self.check();
        // An in-row path starts afresh: its first pixel's predecessor is a start cell.
        let first = if self.leftwards {
            self.columns.end.checked_sub(1)
        } else {
            Some(self.columns.start)
        };
        let nd = self.nd;
        for path in &mut self.paths {
            if let (Some(x), PathIo::InRow { .. }) = (first, &*path) {
                let (from, _) = path.slots(x);
                let PathIo::InRow { ring, .. } = path else {
                    unreachable!()
                };
                ring.values[from * (nd + 2) + 1..(from + 1) * (nd + 2) - 1].fill(0);
                ring.least[from] = 0;
            }
        }
        #[cfg(target_arch = "x86_64")]
        if avx2.is_some() {
            // SAFETY: an `Avx2` exists only where the CPU supports AVX2; `check` passed.
            unsafe { sweep_avx2::run(self, each) };
            return;
        }
        let _ = avx2;
        self.run_portable(each);
    }

    /// The sweep in portable lanes and safe indexing.
    fn run_portable(&mut self, mut each: impl FnMut(usize, &[u16])) {
        let nd = self.nd;
        let vectors = nd / LANES * LANES;
        let from = self.predecessors();
        let p1 = U16s::splat(self.p1);
        for i in 0..self.columns.len() {
            let x = self.column(i);
            let p2 = self.p2_at(x, &from);
            let span = x * nd..(x + 1) * nd;
            let cost = &self.cost[span.clone()];
            let base = self.base.map(|b| &b[span.clone()]);
            let out = match self.out_cell {
                true => &mut self.out[..nd],
                false => &mut self.out[span],
            };
            let mut cells = self.paths.each_mut().map(|p| p.cells(x, nd));
            let mut least = [u16::MAX; N];
            for k in (0..vectors).step_by(LANES) {
                let c = U16s::load(&cost[k..]);
                let mut sum = base.map_or(U16s::splat(0), |b| U16s::load(&b[k..]));
                for (j, (prev, prev_least, cur, _)) in cells.iter_mut().enumerate() {
                    let (lo, mid, hi) = (
                        U16s::load(&prev[k..]),
                        U16s::load(&prev[k + 1..]),
                        U16s::load(&prev[k + 2..]),
                    );
                    // min(lo + P1, hi + P1) = min(lo, hi) + P1, saturating.
                    let jump = U16s::splat(prev_least.saturating_add(p2[j]));
                    let best = mid.min(lo.min(hi).saturating_add(p1)).min(jump);
                    // best ≥ min L', so the difference never underflows.
                    let v = c.saturating_add(best.wrapping_sub(U16s::splat(*prev_least)));
                    v.store(&mut cur[k + 1..]);
                    least[j] = least[j].min(v.reduce_min());
                    sum = sum.saturating_add(v);
                }
                sum.store(&mut out[k..]);
            }
            for k in vectors..nd {
                let mut sum = base.map_or(0, |b| b[k]);
                for (j, (prev, prev_least, cur, _)) in cells.iter_mut().enumerate() {
                    let jump = prev_least.saturating_add(p2[j]);
                    let around = (prev[k], prev[k + 1], prev[k + 2]);
                    let v = path_cost(cost[k], around, self.p1, jump, *prev_least);
                    cur[k + 1] = v;
                    least[j] = least[j].min(v);
                    sum = sum.saturating_add(v);
                }
                out[k] = sum;
            }
            for ((.., own_least), l) in cells.iter_mut().zip(least) {
                **own_least = l;
            }
            each(x, out);
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod sweep_avx2 {
    use std::arch::x86_64::*;

    use super::{path_cost, path_slots, PathIo, Sweep};
    use crate::simd::avx2::lane_min;
    use crate::simd::LANES;

    /// `Sweep::run` with AVX2 intrinsics over raw pointers into the sweep's buffers.
    ///
    /// # Safety
    /// The CPU must support AVX2, and `sweep.check()` must have passed: every cell read or written
    /// below (columns x of the matched range, predecessors x ± 1, `D + 2` values a cell, `D` a pixel)
    /// is then inside its buffer.
    #[target_feature(enable = "avx2")]
    pub unsafe fn run<const N: usize>(sweep: &mut Sweep<N>, mut each: impl FnMut(usize, &[u16])) {
        let nd = sweep.nd;
        let cell = nd + 2;
        let vectors = nd / LANES * LANES;
        let from = sweep.predecessors();
        let (cost, base, out) = (
            sweep.cost.as_ptr(),
            sweep.base.map(|b| b.as_ptr()),
            sweep.out.as_mut_ptr(),
        );
        // Each path's predecessor and own cells and minima. An in-row path reads and writes one row,
        // through pointers from its one mutable borrow (different cells: x ± 1 and x).
        let mut prev_values = [std::ptr::null::<u16>(); N];
        let mut prev_least = [std::ptr::null::<u16>(); N];
        let mut cur_values = [std::ptr::null_mut::<u16>(); N];
        let mut cur_least = [std::ptr::null_mut::<u16>(); N];
        let ring: [bool; N] = std::array::from_fn(|j| matches!(sweep.paths[j], PathIo::InRow { .. }));
        let out_cell = sweep.out_cell;
        for (j, path) in sweep.paths.iter_mut().enumerate() {
            (cur_values[j], cur_least[j]) = match path {
                PathIo::Rows { prev, cur, .. } => {
                    (prev_values[j], prev_least[j]) = (prev.values.as_ptr(), prev.least.as_ptr());
                    (cur.values.as_mut_ptr(), cur.least.as_mut_ptr())
                }
                PathIo::InRow { ring, .. } => {
                    let (values, least) = (ring.values.as_mut_ptr(), ring.least.as_mut_ptr());
                    (prev_values[j], prev_least[j]) = (values.cast_const(), least.cast_const());
                    (values, least)
                }
            };
        }
        let splat = |v: u16| _mm256_set1_epi16(v as i16);
        let p1 = splat(sweep.p1);
        for i in 0..sweep.columns.len() {
            let x = sweep.column(i);
            let p2 = sweep.p2_at(x, &from);
            // SAFETY (every pointer below): x is a matched column and its predecessor within x ± 1,
            // so cells x + 1 and x + 1 + offset are among the w + 2 of each row; the pixel's D values
            // and the cells' D + 2 are inside the buffers, as `check` asserted.
            unsafe {
                let (c, o) = (cost.add(x * nd), out.add(if out_cell { 0 } else { x * nd }));
                let b = base.map(|b| b.add(x * nd));
                let mut prev = [std::ptr::null::<u16>(); N];
                let mut own = [std::ptr::null_mut::<u16>(); N];
                let mut at = [0usize; N];
                let (mut jump, mut floor) = ([splat(0); N], [splat(0); N]);
                let mut floor_scalar = [0u16; N];
                for j in 0..N {
                    let (f, a) = path_slots(x, from[j].0, ring[j]);
                    at[j] = a;
                    prev[j] = prev_values[j].add(f * cell);
                    own[j] = cur_values[j].add(a * cell);
                    floor_scalar[j] = *prev_least[j].add(f);
                    floor[j] = splat(floor_scalar[j]);
                    jump[j] = splat(floor_scalar[j].saturating_add(p2[j]));
                }
                let load = |p: *const u16| _mm256_loadu_si256(p.cast());
                let mut least = [splat(u16::MAX); N];
                for k in (0..vectors).step_by(LANES) {
                    let cv = load(c.add(k));
                    let mut sum = match b {
                        Some(b) => load(b.add(k)),
                        None => _mm256_setzero_si256(),
                    };
                    for j in 0..N {
                        let p = prev[j].add(k);
                        let (lo, mid, hi) = (load(p), load(p.add(1)), load(p.add(2)));
                        let best = _mm256_min_epu16(
                            _mm256_min_epu16(mid, _mm256_adds_epu16(_mm256_min_epu16(lo, hi), p1)),
                            jump[j],
                        );
                        // best ≥ min L', so the difference never underflows.
                        let v = _mm256_adds_epu16(cv, _mm256_sub_epi16(best, floor[j]));
                        _mm256_storeu_si256(own[j].add(k + 1).cast(), v);
                        least[j] = _mm256_min_epu16(least[j], v);
                        sum = _mm256_adds_epu16(sum, v);
                    }
                    _mm256_storeu_si256(o.add(k).cast(), sum);
                }
                let mut minima = [u16::MAX; N];
                if vectors > 0 {
                    for (m, &l) in minima.iter_mut().zip(&least) {
                        *m = lane_min(l);
                    }
                }
                for k in vectors..nd {
                    let mut sum = b.map_or(0, |b| *b.add(k));
                    for j in 0..N {
                        let p = prev[j].add(k);
                        let jump = floor_scalar[j].saturating_add(p2[j]);
                        let around = (*p, *p.add(1), *p.add(2));
                        let v = path_cost(*c.add(k), around, sweep.p1, jump, floor_scalar[j]);
                        *own[j].add(k + 1) = v;
                        minima[j] = minima[j].min(v);
                        sum = sum.saturating_add(v);
                    }
                    *o.add(k) = sum;
                }
                for j in 0..N {
                    *cur_least[j].add(at[j]) = minima[j];
                }
                each(x, std::slice::from_raw_parts(o, nd));
            }
        }
    }
}

/// Where a row's summed path costs go: into the buffer a later pass adds to, or straight to the
/// winner-take-all.
enum Sink<'a> {
    Sums(&'a mut [u16]),
    Winners(&'a mut RowWinners),
}

/// One row of one pass: the paths from the previous row (`vertical`) and, when `horizontal`, the two
/// in-row ones, added to `base` (the first pass's sums, in two-pass modes) and handed to `sink`. As
/// OpenCV: a left-to-right sweep advances the left-to-right path with the vertical ones into `sums`,
/// then a right-to-left sweep adds the last path and hands each pixel over while its costs are in
/// cache. `N` counts the paths of the first sweep.
fn row_paths<const N: usize>(
    cost: &[u16],
    rows: &mut RowBuffers,
    vertical: &mut VerticalPaths,
    horizontal: bool,
    base: Option<&[u16]>,
    sink: &mut Sink,
    params: &SgmParams,
) {
    let RowBuffers {
        w,
        nd,
        sums,
        total,
        in_row,
        avx2,
        columns,
        guide,
        row,
        prev_row,
    } = rows;
    let (w, nd, avx2, row) = (*w, *nd, *avx2, *row);
    let prev_row = prev_row.unwrap_or(row);
    let guide = guide.as_ref();
    let (mut winners, mut sums_out) = match sink {
        Sink::Sums(out) => (None, Some(&mut **out)),
        Sink::Winners(winners) => (Some(&mut **winners), None),
    };
    let mut take = |x: usize, total: &[u16]| {
        if let Some(w) = winners.as_deref_mut() {
            w.take(x, total, params)
        }
    };
    let VerticalPaths { prev, cur, offsets } = vertical;
    {
        let mut in_row_path = horizontal.then_some(&mut *in_row);
        let mut vertical_paths = prev.iter().zip(cur.iter_mut()).zip(offsets.iter());
        let paths = std::array::from_fn(|_| match in_row_path.take() {
            Some(ring) => PathIo::InRow { ring, offset: -1 },
            None => {
                let ((prev, cur), &offset) = vertical_paths.next().expect("a row per vertical path");
                PathIo::Rows { prev, cur, offset }
            }
        });
        // Without in-row paths this sweep is the last: it writes where the sink wants the sums.
        let (out, out_cell): (&mut [u16], bool) = match (horizontal, sums_out.as_deref_mut()) {
            (false, Some(own)) => (own, false),
            (false, None) => (total, true),
            (true, _) => (sums, false),
        };
        let mut sweep = Sweep::<N> {
            w,
            nd,
            columns: columns.clone(),
            leftwards: false,
            cost,
            base,
            out,
            out_cell,
            paths,
            p1: params.p1,
            p2: params.p2,
            guide,
            row,
            prev_row,
        };
        if horizontal {
            sweep.run(avx2, |_, _| {});
        } else {
            sweep.run(avx2, &mut take);
        }
    }
    std::mem::swap(prev, cur);
    if !horizontal {
        return;
    }
    let (out, out_cell): (&mut [u16], bool) = match sums_out {
        Some(own) => (own, false),
        None => (total, true),
    };
    Sweep::<1> {
        w,
        nd,
        columns: columns.clone(),
        leftwards: true,
        cost,
        base: Some(sums),
        out,
        out_cell,
        paths: [PathIo::InRow {
            ring: in_row,
            offset: 1,
        }],
        p1: params.p1,
        p2: params.p2,
        guide,
        row,
        prev_row: row,
    }
    .run(avx2, take);
}

/// A row's working buffers: the first sweep's sums (`w·D`), the cell of one pixel's totals, and the
/// in-row paths' ring of two cells (both directions use it).
struct RowBuffers<'a> {
    w: usize,
    nd: usize,
    sums: Vec<u16>,
    total: Vec<u16>,
    in_row: PathRow,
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
        let pixel = |y: usize, x: usize| -> &[u8; 3] {
            let at = 3 * (y * self.w + x);
            self.rgb[at..at + 3].try_into().expect("three bytes")
        };
        let (a, b) = (pixel(y, x), pixel(fy, fx));
        let step = a[0]
            .abs_diff(b[0])
            .max(a[1].abs_diff(b[1]))
            .max(a[2].abs_diff(b[2]));
        self.table[step as usize]
    }
}

impl<'a> RowBuffers<'a> {
    fn new(inputs: &CostInputs<'a>, params: &SgmParams) -> Self {
        let (w, nd) = (inputs.w, inputs.window.num_disparities);
        RowBuffers {
            w,
            nd,
            sums: vec![0; w * nd],
            total: vec![0; nd],
            in_row: PathRow::new(0, nd),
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

/// The paths that come from the previous row, for a whole row: their current and previous rows of
/// padded cells, and the x offset of each path's predecessor (−1, 0 or 1). Made fresh for each pass:
/// the first row's predecessors are start cells.
struct VerticalPaths {
    prev: Vec<PathRow>,
    cur: Vec<PathRow>,
    offsets: &'static [isize],
}

impl VerticalPaths {
    fn new(w: usize, nd: usize, offsets: &'static [isize]) -> Self {
        let rows = || offsets.iter().map(|_| PathRow::new(w, nd)).collect();
        VerticalPaths {
            prev: rows(),
            cur: rows(),
            offsets,
        }
    }
}

/// Advances every path of a pass by one row and hands the sums on (see `row_paths`).
fn advance(
    cost: &[u16],
    rows: &mut RowBuffers,
    vertical: &mut VerticalPaths,
    horizontal: bool,
    base: Option<&[u16]>,
    sink: &mut Sink,
    params: &SgmParams,
) {
    match vertical.offsets.len() + horizontal as usize {
        1 => row_paths::<1>(cost, rows, vertical, horizontal, base, sink, params),
        2 => row_paths::<2>(cost, rows, vertical, horizontal, base, sink, params),
        3 => row_paths::<3>(cost, rows, vertical, horizontal, base, sink, params),
        4 => row_paths::<4>(cost, rows, vertical, horizontal, base, sink, params),
        n => unreachable!("{n} paths in one sweep: passes have 1 or 3 vertical paths"),
    }
}

/// One sweep over the image: downwards or upwards, with the in-row paths or not, and the x offsets of
/// the paths from the previous row.
struct Pass {
    downwards: bool,
    horizontal: bool,
    offsets: &'static [isize],
}

impl Paths {
    fn passes(self) -> &'static [Pass] {
        const DIAGONALS: &[isize] = &[-1, 0, 1];
        const VERTICAL: &[isize] = &[0];
        const fn pass(downwards: bool, offsets: &'static [isize]) -> Pass {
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
/// take about half the time of one). `step(y, cost, rows, paths)` advances the paths over a row.
fn run_pass(
    inputs: &CostInputs,
    params: &SgmParams,
    pass: &Pass,
    mut step: impl FnMut(usize, &[u16], &mut RowBuffers, &mut VerticalPaths) + Send,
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
                    step(y, cost, &mut rows, &mut vertical);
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
            run_pass(inputs, p, pass, |y, cost, rows, vertical| {
                winners.clear();
                let mut sink = Sink::Winners(&mut winners);
                advance(cost, rows, vertical, pass.horizontal, None, &mut sink, p);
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
        run_pass(inputs, p, pass, |y, cost, rows, vertical| {
            let horizontal = pass.horizontal;
            winners.clear();
            let other = lock(y).take();
            if let Some(other) = other {
                // Second here: the other pass's sums are the base.
                let mut sink = Sink::Winners(&mut winners);
                advance(cost, rows, vertical, horizontal, Some(&other), &mut sink, p);
                free.lock().unwrap_or_else(|e| e.into_inner()).push(other);
            } else {
                let mut sink = Sink::Sums(&mut own);
                advance(cost, rows, vertical, horizontal, None, &mut sink, p);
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
    let cap = crate::check_pre_filter_cap(params.pre_filter_cap.max(1))?;
    // Block sums are u16: the largest a block can sum to must fit.
    let max_pixel = crate::cost::max_pixel_cost(params.cost, cap);
    if let Err(largest) = crate::block_sums_fit(params.block_size, max_pixel) {
        return Err(StereoError::SgmBlockTooLarge {
            block_size: params.block_size,
            cost: params.cost.name(),
            pre_filter_cap: cap,
            largest,
        });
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
            let (pl, pr) = (pl?, pr?);
            let images = CostImages::BirchfieldTomasi {
                left: &pl,
                right: &pr,
                left_raw: rl,
                right_raw: rr,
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
    let (w, n) = (map.width, map.width * map.height);
    let mut seen = vec![false; n];
    // Pixels to visit with their column (no division per pixel), and the region's pixels while it is
    // small enough to be removed.
    let mut stack: Vec<(usize, usize)> = Vec::new();
    let mut region = Vec::new();
    for start in 0..n {
        if seen[start] || !map.data[start].is_finite() {
            continue;
        }
        seen[start] = true;
        stack.push((start, start % w));
        region.clear();
        let mut size = 0usize;
        while let Some((p, x)) = stack.pop() {
            size += 1;
            if size <= max_size {
                region.push(p);
            }
            let d = map.data[p];
            let mut visit = |q: usize, qx: usize| {
                let e = map.data[q];
                if !seen[q] && e.is_finite() && (e - d).abs() <= range {
                    seen[q] = true;
                    stack.push((q, qx));
                }
            };
            if x > 0 {
                visit(p - 1, x - 1);
            }
            if x + 1 < w {
                visit(p + 1, x + 1);
            }
            if p >= w {
                visit(p - w, x);
            }
            if p + w < n {
                visit(p + w, x);
            }
        }
        if size <= max_size {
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
    fn one_pixel_and_two_pixel_images_are_matched_without_a_panic() {
        let window = Window {
            min_disparity: 0,
            num_disparities: 16,
        };
        for (w, h) in [(1, 7), (7, 1), (1, 1), (2, 2)] {
            let image = RgbImage::from_fn(w, h, |x, y| image::Rgb([(x * 40 + y * 7) as u8, 90, 30]));
            for cost in [MatchingCost::BirchfieldTomasi, MatchingCost::Census] {
                for paths in [Paths::Three, Paths::Four, Paths::Five, Paths::Eight] {
                    let params = SgmParams {
                        cost,
                        paths,
                        ..SgmParams::default()
                    };
                    let map = compute(&image, &image, window, &params).unwrap();
                    assert_eq!(
                        (map.width, map.height),
                        (w as usize, h as usize),
                        "{cost:?} {paths:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn blocks_whose_sums_could_overflow_are_rejected_at_the_limit() {
        let (left, right) = shifted_pair(40, 5);
        let window = Window {
            min_disparity: 0,
            num_disparities: 16,
        };
        // (cost, cap, largest block whose sums fit 16 bits): 9² · 567 = 45 927 but 11² · 567 = 68 607;
        // 15² · 279 = 62 775 but 17² · 279 = 80 631; 51² · 24 = 62 424 but 53² · 24 = 67 416.
        for (cost, cap, largest) in [
            (MatchingCost::BirchfieldTomasi, 63, 9),
            (MatchingCost::BirchfieldTomasi, 15, 15),
            (MatchingCost::Census, 15, 51),
        ] {
            let params = |block_size| SgmParams {
                cost,
                pre_filter_cap: cap,
                block_size,
                ..SgmParams::default()
            };
            let map = compute(&left, &right, window, &params(largest)).unwrap();
            assert_eq!((map.width, map.height), (40, 24));
            let err = compute(&left, &right, window, &params(largest + 2)).unwrap_err();
            assert_eq!(
                err,
                StereoError::SgmBlockTooLarge {
                    block_size: largest + 2,
                    cost: cost.name(),
                    pre_filter_cap: cap,
                    largest,
                }
            );
            assert!(err
                .to_string()
                .contains(&format!("the largest block for these settings is {largest}")));
        }
    }

    #[test]
    fn empty_images_and_bad_caps_are_errors() {
        let window = Window {
            min_disparity: 0,
            num_disparities: 16,
        };
        for (w, h) in [(0, 5), (5, 0), (0, 0)] {
            let image = RgbImage::new(w, h);
            let err = compute(&image, &image, window, &SgmParams::default()).unwrap_err();
            assert_eq!(err, StereoError::Empty { w, h });
            let err = crate::bm::compute(&image, &image, window, &crate::bm::BmParams::default());
            assert_eq!(err.unwrap_err(), StereoError::Empty { w, h });
        }
        let image = RgbImage::new(4, 4);
        for cap in [0, -1, 64] {
            assert_eq!(
                crate::cost::prefilter(&image, cap).unwrap_err(),
                StereoError::PreFilterCap(cap)
            );
        }
        assert!(crate::cost::prefilter(&image, 63).is_ok());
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

    /// A row of random path costs over `columns` (start cells elsewhere).
    fn random_path_row(
        rng: &mut crate::TestRng,
        w: usize,
        nd: usize,
        columns: std::ops::Range<usize>,
    ) -> PathRow {
        let mut row = PathRow::new(w, nd);
        for x in columns {
            let cell = &mut row.values[(x + 1) * (nd + 2)..(x + 2) * (nd + 2)];
            for v in &mut cell[1..=nd] {
                *v = ((rng.next() >> 33) % 5000) as u16;
            }
            row.least[x + 1] = *cell[1..=nd].iter().min().unwrap();
        }
        row
    }

    /// The matched columns of `random_sweep`'s 40-pixel row: inside it, or (every third seed) all of it.
    fn sweep_columns(seed: u64) -> std::ops::Range<usize> {
        if seed % 3 == 2 {
            0..40
        } else {
            3..37
        }
    }

    /// One sweep of `N` paths (an in-row one first when `in_row`) on random rows: the output row, the
    /// paths' new rows and what `each` saw, in order.
    #[allow(clippy::type_complexity)]
    fn random_sweep<const N: usize>(
        seed: u64,
        nd: usize,
        in_row: bool,
        leftwards: bool,
        avx2: Option<Avx2>,
    ) -> (Vec<u16>, Vec<(Vec<u16>, Vec<u16>)>, Vec<(usize, Vec<u16>)>) {
        let (w, columns) = (40, sweep_columns(seed));
        let mut rng = crate::TestRng(seed);
        let mut next = |range: u64| ((rng.next() >> 33) % range) as u16;
        let cost: Vec<u16> = (0..w * nd).map(|_| next(3000)).collect();
        let base: Vec<u16> = (0..w * nd).map(|_| next(60000)).collect();
        let rgb: Vec<u8> = (0..3 * w * 3).map(|_| next(256) as u8).collect();
        let params = SgmParams {
            p2_colour_scale: 10,
            ..SgmParams::default()
        };
        let guide = P2Guide::new(&rgb, w, &params);
        let mut rng = crate::TestRng(seed + 1);
        let prev: Vec<PathRow> = (0..N)
            .map(|_| random_path_row(&mut rng, w, nd, columns.clone()))
            .collect();
        let mut cur: Vec<PathRow> = (0..N)
            .map(|_| random_path_row(&mut rng, w, nd, columns.clone()))
            .collect();
        // The ring holds whatever the last sweep left: the sweep must start it afresh.
        let mut own = PathRow::new(0, nd);
        for cell in own.values.chunks_exact_mut(nd + 2) {
            cell[1..=nd]
                .iter_mut()
                .for_each(|v| *v = ((rng.next() >> 33) % 5000) as u16);
        }
        let out_cell = seed % 4 == 1;
        let mut out = vec![0u16; if out_cell { nd } else { w * nd }];
        let mut seen = Vec::new();
        {
            let mut own = in_row.then_some(&mut own);
            let mut rows = prev
                .iter()
                .zip(cur.iter_mut())
                .zip([-1isize, 0, 1].into_iter().cycle());
            let paths = std::array::from_fn(|_| match own.take() {
                Some(ring) => PathIo::InRow {
                    ring,
                    offset: if leftwards { 1 } else { -1 },
                },
                None => {
                    let ((prev, cur), offset) = rows.next().unwrap();
                    PathIo::Rows { prev, cur, offset }
                }
            });
            Sweep::<N> {
                w,
                nd,
                columns,
                leftwards,
                cost: &cost,
                base: seed.is_multiple_of(2).then_some(base.as_slice()),
                out: &mut out,
                out_cell,
                paths,
                p1: 216,
                p2: 864,
                guide: (!seed.is_multiple_of(3)).then_some(&guide),
                row: 2,
                prev_row: 1,
            }
            .run(avx2, |x, total| seen.push((x, total.to_vec())));
        }
        let mut rows: Vec<(Vec<u16>, Vec<u16>)> = cur.into_iter().map(|r| (r.values, r.least)).collect();
        rows.push((own.values, own.least));
        (out, rows, seen)
    }

    #[test]
    fn the_sweep_kernel_agrees_with_the_portable_lanes() {
        let avx2 = Avx2::detect();
        for nd in [5usize, 16, 45, 96, 256] {
            for seed in 0..6 {
                let forward = |a| random_sweep::<4>(seed, nd, true, false, a);
                let backward = |a| random_sweep::<1>(seed, nd, true, true, a);
                let vertical = |a| random_sweep::<3>(seed, nd, false, false, a);
                let (portable, lanes) = (forward(None), forward(avx2));
                assert_eq!(portable, lanes, "4 paths, nd {nd}, seed {seed}");
                assert_eq!(backward(None), backward(avx2), "leftwards, nd {nd}, seed {seed}");
                assert_eq!(vertical(None), vertical(avx2), "vertical, nd {nd}, seed {seed}");
                // Every matched column was handed over once, in order, and the sums saturate somewhere.
                let xs: Vec<usize> = portable.2.iter().map(|(x, _)| *x).collect();
                let columns = sweep_columns(seed);
                assert_eq!(xs, columns.clone().collect::<Vec<_>>());
                let (_, _, back_seen) = backward(None);
                assert_eq!(back_seen.first().map(|s| s.0), Some(columns.end - 1));
                if seed % 2 == 0 {
                    assert!(portable.0.contains(&u16::MAX), "sums saturate with a large base");
                }
            }
        }
    }

    #[test]
    fn a_sweep_step_is_the_sgm_recurrence() {
        // One pixel, two disparities, a vertical path whose predecessor holds (10, 50) of minimum 10:
        // L(0) = C(0) + min(10, 50 + P1, 10 + P2) − 10, L(1) = C(1) + min(50, 10 + P1, 10 + P2) − 10.
        let (w, nd) = (1, 2);
        let mut prev = PathRow::new(w, nd);
        prev.values[(nd + 2) + 1..(nd + 2) + 3].copy_from_slice(&[10, 50]);
        prev.least[1] = 10;
        let mut cur = PathRow::new(w, nd);
        let mut out = vec![0u16; 2];
        Sweep::<1> {
            w,
            nd,
            columns: 0..1,
            leftwards: false,
            cost: &[7, 3],
            base: Some(&[100, 200]),
            out: &mut out,
            out_cell: false,
            paths: [PathIo::Rows {
                prev: &prev,
                cur: &mut cur,
                offset: 0,
            }],
            p1: 20,
            p2: 30,
            guide: None,
            row: 0,
            prev_row: 0,
        }
        .run(Avx2::detect(), |_, _| {});
        assert_eq!(&cur.values[(nd + 2)..2 * (nd + 2)], &[PAD, 7, 3 + 20, PAD]);
        assert_eq!(cur.least[1], 7);
        assert_eq!(out, vec![107, 223]);
    }

    #[test]
    fn an_in_row_path_starts_at_the_first_pixel_and_follows_the_one_before() {
        // Two pixels, two disparities, costs (5, 9) and (8, 1), the ring full of stale values: pixel 0
        // starts the path (L = C), pixel 1 follows it: L(0) = 8 + min(5, 9 + P1, 5 + P2) − 5 = 8,
        // L(1) = 1 + min(9, 5 + P1, 5 + P2) − 5 = 1 + 9 − 5 = 5 (P1 20, P2 30).
        let nd = 2;
        for avx2 in [None, Avx2::detect()] {
            let mut ring = PathRow::new(0, nd);
            for cell in ring.values.chunks_exact_mut(nd + 2) {
                cell[1..=nd].fill(3);
            }
            ring.least.fill(3);
            let mut out = vec![0u16; 4];
            let mut seen = Vec::new();
            Sweep::<1> {
                w: 2,
                nd,
                columns: 0..2,
                leftwards: false,
                cost: &[5, 9, 8, 1],
                base: None,
                out: &mut out,
                out_cell: false,
                paths: [PathIo::InRow {
                    ring: &mut ring,
                    offset: -1,
                }],
                p1: 20,
                p2: 30,
                guide: None,
                row: 0,
                prev_row: 0,
            }
            .run(avx2, |x, total| seen.push((x, total.to_vec())));
            assert_eq!(out, vec![5, 9, 8, 5]);
            assert_eq!(seen, vec![(0, vec![5, 9]), (1, vec![8, 5])]);
        }
    }
}
