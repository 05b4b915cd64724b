//! SGM matching costs, summed over a square block: OpenCV SGBM's (per colour channel, the Birchfield–
//! Tomasi dissimilarity of the x-Sobel clipped to ±cap plus a quarter of that of the raw intensities),
//! or the Hamming distance of census descriptors (robust to gain and offset between the cameras).

use image::RgbImage;
use rayon::prelude::*;

use crate::simd::Avx2;
use crate::{Borders, StereoError, Window};

/// x-Sobel of each channel, clipped to [−cap, cap] and shifted by cap (so 0..=2·cap), replicated borders;
/// rows in parallel on the current rayon pool. `cap` in 1..=63, OpenCV's range.
pub fn prefilter(image: &RgbImage, cap: i32) -> Result<Vec<[u8; 3]>, StereoError> {
    crate::check_pre_filter_cap(cap)?;
    let (w, h) = (image.width() as usize, image.height() as usize);
    let mut out = vec![[0u8; 3]; w * h];
    clipped_sobel(image.as_raw(), w, h, 3, cap, out.as_flattened_mut());
    Ok(out)
}

/// The most one pixel's matching cost can be: three prefiltered channels of range 2·cap plus three raw
/// ones of 255 a quarter each (Birchfield–Tomasi), or the 24 bits of a 5×5 census descriptor.
pub fn max_pixel_cost(cost: crate::sgm::MatchingCost, cap: i32) -> u32 {
    match cost {
        crate::sgm::MatchingCost::BirchfieldTomasi => 3 * 2 * cap.max(0) as u32 + 3 * (255 >> 2),
        crate::sgm::MatchingCost::Census => 24,
    }
}

/// The x-Sobel of `channels`-interleaved samples (`w`×`h` pixels), clipped to [−cap, cap] and shifted by
/// cap, replicated borders, into `out` (same layout); rows in parallel on the current rayon pool. SGM's
/// colour prefilter and BM's grey one.
pub(crate) fn clipped_sobel(samples: &[u8], w: usize, h: usize, channels: usize, cap: i32, out: &mut [u8]) {
    let stride = w * channels;
    out.par_chunks_mut(stride.max(1))
        .enumerate()
        .for_each_init(Vec::new, |column, (y, out)| {
            let row = |y: usize| &samples[y * stride..(y + 1) * stride];
            let rows = (row(y.saturating_sub(1)), row(y), row((y + 1).min(h - 1)));
            sobel_row(rows, channels, cap as i16, column, out);
        });
}

crate::simd::multiversion! {
    /// One row of `clipped_sobel` from the rows above, at and below; `column` is working memory.
    fn sobel_row(rows: (&[u8], &[u8], &[u8]), channels: usize, cap: i16, column: &mut Vec<i16>, out: &mut [u8]) {
        let (above, at, below) = rows;
        let n = at.len();
        // The vertical [1 2 1] of every sample, then its difference two pixels apart.
        column.clear();
        column.extend(
            above
                .iter()
                .zip(at)
                .zip(below)
                .map(|((&a, &b), &c)| a as i16 + 2 * b as i16 + c as i16),
        );
        let clip = |d: i16| (d.clamp(-cap, cap) + cap) as u8;
        if n >= 3 * channels {
            let inner = out[channels..n - channels].iter_mut();
            for ((v, &right), &left) in inner.zip(&column[2 * channels..]).zip(&column[..n - 2 * channels]) {
                *v = clip(right - left);
            }
        }
        // The borders, where the missing neighbour is the pixel itself.
        let w = n / channels.max(1);
        for x in [0, w.saturating_sub(1)] {
            let (xm, xp) = (x.saturating_sub(1), (x + 1).min(w.saturating_sub(1)));
            for c in 0..channels {
                out[channels * x + c] = clip(column[channels * xp + c] - column[channels * xm + c]);
            }
        }
    }
}

/// The raw pixels, in the layout `CostImages::BirchfieldTomasi` takes (`left_raw`, `right_raw`): the
/// image's own bytes, three a pixel.
pub fn raw(image: &RgbImage) -> &[[u8; 3]] {
    let pixels = image.width() as usize * image.height() as usize;
    image.as_raw()[..3 * pixels].as_chunks::<3>().0
}

/// OpenCV's grey conversion (BT.601 weights in fixed point).
pub fn grey(image: &RgbImage) -> Vec<u8> {
    image
        .as_raw()
        .par_chunks_exact(3)
        .map(|p| ((p[0] as u32 * 4899 + p[1] as u32 * 9617 + p[2] as u32 * 1868 + (1 << 13)) >> 14) as u8)
        .collect()
}

/// Half the census window: 5×5 pixels, 24 comparisons.
const CENSUS_HALF: i64 = 2;

/// Census descriptors of the grey image: bit i is set where the i-th pixel of the 5×5 window (centre
/// left out, row-major) is darker than the centre; replicated borders. `reversed` stores each row
/// right-to-left (the right image's layout).
pub fn census(image: &RgbImage, reversed: bool) -> Vec<u32> {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let g = grey(image);
    let mut out = vec![0u32; w * h];
    out.par_chunks_mut(w.max(1)).enumerate().for_each(|(y, out)| {
        let at =
            |x: i64, y: i64| g[y.clamp(0, h as i64 - 1) as usize * w + x.clamp(0, w as i64 - 1) as usize];
        for (i, d) in out.iter_mut().enumerate() {
            let x = if reversed { w - 1 - i } else { i } as i64;
            let centre = at(x, y as i64);
            let mut bits = 0u32;
            for dy in -CENSUS_HALF..=CENSUS_HALF {
                for dx in -CENSUS_HALF..=CENSUS_HALF {
                    if (dx, dy) != (0, 0) {
                        bits = bits << 1 | (at(x + dx, y as i64 + dy) < centre) as u32;
                    }
                }
            }
            *d = bits;
        }
    });
    out
}

/// Birchfield–Tomasi inputs of one image row, per channel (0–2 prefiltered, 3–5 raw): the value and the
/// minimum and maximum over its half-sample neighbourhood, as 18 byte planes of the row's width
/// (structure of arrays, plane 3·channel + 0 value, 1 minimum, 2 maximum), so that the disparity loops
/// run 32 lanes a vector.
#[derive(Default)]
struct RowSpans {
    w: usize,
    planes: Vec<u8>,
}

/// Planes of a `RowSpans`: value, minimum and maximum of six channels.
const PLANES: usize = 18;

impl RowSpans {
    /// Plane `p` (3·channel + part).
    #[inline(always)]
    fn plane(&self, p: usize) -> &[u8] {
        &self.planes[p * self.w..(p + 1) * self.w]
    }

    /// Fills the spans of one row; `reversed` stores it right-to-left, so that walking disparities up
    /// walks memory forwards. The buffer is reused from row to row.
    fn fill(&mut self, filtered: &[[u8; 3]], raw: &[[u8; 3]], reversed: bool, cap: u8) {
        let w = filtered.len();
        assert_eq!(raw.len(), w, "the raw row has the prefiltered one's width");
        self.w = w;
        self.planes.resize(PLANES * w, 0);
        if w == 0 {
            return;
        }
        for ch in 0..6 {
            let (value, spans) = self.planes[3 * ch * w..3 * (ch + 1) * w].split_at_mut(w);
            let (low, high) = spans.split_at_mut(w);
            let (source, c) = if ch < 3 { (filtered, ch) } else { (raw, ch - 3) };
            if reversed {
                for (v, p) in value.iter_mut().zip(source.iter().rev()) {
                    *v = p[c];
                }
            } else {
                for (v, p) in value.iter_mut().zip(source) {
                    *v = p[c];
                }
            }
            // The half-samples towards both neighbours (a border pixel is its own neighbour); the
            // neighbourhood is symmetric, so storage order does not matter.
            let span = |a: u8, c: u8, b: u8| {
                let half = |n: u8| ((c as u16 + n as u16) / 2) as u8;
                let (a, b) = (half(a), half(b));
                (c.min(a).min(b), c.max(a).max(b))
            };
            if w >= 2 {
                let inner = value[..w - 2].iter().zip(&value[1..w - 1]).zip(&value[2..]);
                let spans = low[1..w - 1].iter_mut().zip(high[1..w - 1].iter_mut());
                for (((&a, &c), &b), (lo, hi)) in inner.zip(spans) {
                    (*lo, *hi) = span(a, c, b);
                }
            }
            for i in [0, w - 1] {
                let (a, b) = (value[i.saturating_sub(1)], value[(i + 1).min(w - 1)]);
                (low[i], high[i]) = span(a, value[i], b);
            }
            // As OpenCV: the first and last pixels hold the cap in every channel (a flat Sobel),
            // which their neighbours' half-samples see.
            value[0] = cap;
            value[w - 1] = cap;
            // (A row one pixel wide has no second pixel.)
            for i in [0, 1, w.saturating_sub(2), w - 1].into_iter().filter(|&i| i < w) {
                let (a, b) = (value[i.saturating_sub(1)], value[(i + 1).min(w - 1)]);
                (low[i], high[i]) = span(a, value[i], b);
            }
        }
    }
}

/// One channel's Birchfield–Tomasi dissimilarity: the left pixel's value and half-sample range
/// against a right pixel's. max(0, a − b) is a saturating difference on unsigned values.
#[inline(always)]
fn bt((lv, llo, lhi): (u8, u8, u8), (v, lo, hi): (u8, u8, u8)) -> u8 {
    let d1 = lv.saturating_sub(hi).max(lo.saturating_sub(lv));
    let d2 = v.saturating_sub(lhi).max(llo.saturating_sub(v));
    d1.min(d2)
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use super::{RowSpans, PLANES};

    /// Disparities per step: one 256-bit vector of bytes.
    pub const STEP: usize = 32;

    /// The costs of `steps · STEP` consecutive right pixels from `start` (of the reversed right row)
    /// against left pixel `x`'s planes into `cell`, 32 at a time over all six channels. Two
    /// Sobel channels, and the three quartered raw ones, stay below 256 (4·63 and 189), so bytes hold
    /// their sums; the third Sobel channel and the sums are widened to 16 bits.
    ///
    /// # Safety
    /// The CPU must support AVX2. Every load and store is inside `left`, `right` and `cell`: the
    /// asserts at the top check that for any arguments (with overflow-checked arithmetic).
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn cost_steps(
        (left, x): (&RowSpans, usize),
        right: &RowSpans,
        start: usize,
        cell: &mut [u16],
        steps: usize,
    ) {
        let w = right.w;
        let n = steps.checked_mul(STEP).expect("steps of 32 bytes fit in memory");
        // Every load and store below is within these bounds.
        let fits = |len: usize, w: usize| PLANES.checked_mul(w).is_some_and(|all| len >= all);
        assert!(start.checked_add(n).is_some_and(|end| end <= w) && cell.len() >= n);
        assert!(fits(right.planes.len(), w) && x < left.w && fits(left.planes.len(), left.w));
        let splat = |v: u8| _mm256_set1_epi8(v as i8);
        let mut l = [_mm256_setzero_si256(); PLANES];
        for (p, l) in l.iter_mut().enumerate() {
            // SAFETY: p < PLANES and x < left.w, asserted above.
            *l = splat(unsafe { *left.planes.as_ptr().add(p * left.w + x) });
        }
        let base = right.planes.as_ptr().wrapping_add(start);
        let quarter_mask = splat(0x3f);
        for step in 0..steps {
            let i = step * STEP;
            let channel = |ch: usize| {
                // SAFETY: plane p's bytes start..start + n are inside `planes` (asserted above), and
                // i + STEP ≤ n; unaligned loads are allowed.
                let load = |p: usize| unsafe { _mm256_loadu_si256(base.add(p * w + i).cast()) };
                let (v, lo, hi) = (load(3 * ch), load(3 * ch + 1), load(3 * ch + 2));
                let (lv, llo, lhi) = (l[3 * ch], l[3 * ch + 1], l[3 * ch + 2]);
                let d1 = _mm256_max_epu8(_mm256_subs_epu8(lv, hi), _mm256_subs_epu8(lo, lv));
                let d2 = _mm256_max_epu8(_mm256_subs_epu8(v, lhi), _mm256_subs_epu8(llo, v));
                _mm256_min_epu8(d1, d2)
            };
            // Bytes ÷ 4: a 16-bit shift, then dropping the bits that crossed from the upper byte.
            let quarter = |v: __m256i| _mm256_and_si256(_mm256_srli_epi16::<2>(v), quarter_mask);
            let sobel = _mm256_adds_epu8(channel(0), channel(1));
            let raw = _mm256_adds_epu8(
                _mm256_adds_epu8(quarter(channel(3)), quarter(channel(4))),
                quarter(channel(5)),
            );
            let third = channel(2);
            let widen = |v: __m256i, upper: bool| {
                let half = if upper {
                    _mm256_extracti128_si256::<1>(v)
                } else {
                    _mm256_castsi256_si128(v)
                };
                _mm256_cvtepu8_epi16(half)
            };
            for (h, upper) in [false, true].into_iter().enumerate() {
                let sum = _mm256_add_epi16(
                    _mm256_add_epi16(widen(sobel, upper), widen(third, upper)),
                    widen(raw, upper),
                );
                // SAFETY: i + 16·h + 16 ≤ n ≤ cell.len(); unaligned stores are allowed.
                unsafe { _mm256_storeu_si256(cell.as_mut_ptr().add(i + h * 16).cast(), sum) };
            }
        }
    }
}

/// The per-pixel costs of matched left column `x` into `cell` (`D` values): the Sobel channels'
/// dissimilarities plus a quarter of the raw ones', 32 disparities a step with AVX2, the rest one at a
/// time.
#[inline(always)]
fn pixel_cell(inputs: &CostInputs, (l, r): (&RowSpans, &RowSpans), x: usize, cell: &mut [u16]) {
    let CostInputs { w, window, .. } = *inputs;
    let nd = window.num_disparities;
    // In the matched columns the right pixels x − min − k of the first `len` disparities are inside
    // the image (all of them but near the left border with full borders); in the reversed right row
    // they sit at index (w − 1 − x + min) + k.
    // Checked (not only in debug builds): the right pixels' index below is in the row only then.
    assert!(inputs.columns().contains(&x), "column {x} is not matched");
    let start = (w as i64 - 1 - x as i64 + window.min_disparity as i64) as usize;
    let len = inputs.feasible(x);
    cell[len..nd].fill(inputs.infeasible_cost());
    let cell = &mut cell[..len];
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if inputs.avx2.is_some() && len >= avx2::STEP {
        let steps = len / avx2::STEP;
        // SAFETY: an `Avx2` exists only where the CPU supports AVX2.
        unsafe { avx2::cost_steps((l, x), r, start, cell, steps) };
        // The disparities left over: one more step ending at the last one (the overlap is rewritten
        // with the same values).
        if !len.is_multiple_of(avx2::STEP) {
            let last = len - avx2::STEP;
            // SAFETY: as above.
            unsafe { avx2::cost_steps((l, x), r, start + last, &mut cell[last..], 1) };
        }
        done = len;
    }
    if done == len {
        return;
    }
    let left: [u8; PLANES] = std::array::from_fn(|p| l.plane(p)[x]);
    for (i, c) in cell.iter_mut().enumerate().skip(done) {
        let mut sum = 0u16;
        for ch in 0..6 {
            let at = |part: usize| r.plane(3 * ch + part)[start + i];
            let lp = |part: usize| left[3 * ch + part];
            let d = bt((lp(0), lp(1), lp(2)), (at(0), at(1), at(2)));
            sum += if ch < 3 { d } else { d >> 2 } as u16;
        }
        *c = sum;
    }
}

/// The census costs of matched left column `x` into `cell` (`D` values): the Hamming distance to the
/// right pixels of the row (`right` reversed).
#[inline(always)]
fn census_cell(inputs: &CostInputs, (left, right): (&[u32], &[u32]), x: usize, cell: &mut [u16]) {
    let CostInputs { w, window, .. } = *inputs;
    let nd = window.num_disparities;
    debug_assert!(inputs.columns().contains(&x));
    let start = (w as i64 - 1 - x as i64 + window.min_disparity as i64) as usize;
    let len = inputs.feasible(x);
    let descriptor = left[x];
    for (c, &r) in cell[..len].iter_mut().zip(&right[start..start + len]) {
        *c = (descriptor ^ r).count_ones() as u16;
    }
    cell[len..nd].fill(inputs.infeasible_cost());
}

/// What one row's pixel costs are made from.
#[derive(Clone, Copy)]
enum RowSource<'a> {
    /// Both rows' Birchfield–Tomasi spans.
    Spans(&'a RowSpans, &'a RowSpans),
    /// Both rows' census descriptors (the right row reversed).
    Census(&'a [u32], &'a [u32]),
}

impl RowSource<'_> {
    #[inline(always)]
    fn cell(self, inputs: &CostInputs, x: usize, cell: &mut [u16]) {
        match self {
            RowSource::Spans(l, r) => pixel_cell(inputs, (l, r), x, cell),
            RowSource::Census(l, r) => census_cell(inputs, (l, r), x, cell),
        }
    }
}

/// The pixel costs of the row `source` describes, summed horizontally over the block, for the columns
/// from `x0` on into `out` (a whole number of `D`-value cells): the pixel costs of every column the
/// block sums read are made once into `cells`, the working memory of one task of a row.
#[inline(always)]
fn block_columns(inputs: &CostInputs, source: RowSource, x0: usize, out: &mut [u16], cells: &mut Vec<u16>) {
    let nd = inputs.window.num_disparities;
    let n = out.len() / nd;
    if n == 0 {
        return;
    }
    let block = inputs.block.max(1);
    if block == 1 {
        for (i, cell) in out.chunks_exact_mut(nd).enumerate() {
            source.cell(inputs, x0 + i, cell);
        }
        return;
    }
    // The block's columns, the matched range's border ones repeated (as OpenCV).
    let columns = inputs.columns();
    let half = block / 2;
    let (first, last) = (columns.start, columns.end - 1);
    let lo = x0.saturating_sub(half).max(first);
    let hi = (x0 + n - 1 + half).min(last);
    cells.resize((hi - lo + 1) * nd, 0);
    for (c, cell) in (lo..=hi).zip(cells.chunks_exact_mut(nd)) {
        source.cell(inputs, c, cell);
    }
    let cell_of = |x: isize| {
        let c = x.clamp(first as isize, last as isize) as usize - lo;
        &cells[c * nd..(c + 1) * nd]
    };
    let half = half as isize;
    let mut sources = Vec::with_capacity(block);
    for (i, out) in out.chunks_exact_mut(nd).enumerate() {
        let x = (x0 + i) as isize;
        if block == 3 {
            // The common block without the list of sources.
            sum_into(&[cell_of(x - 1), cell_of(x), cell_of(x + 1)], out);
            continue;
        }
        sources.clear();
        sources.extend((-half..=half).map(|dx| cell_of(x + dx)));
        sum_into(&sources, out);
    }
}

/// `out` = the element-wise sum of `sources` (each `out.len()` values), three of them (a block of 3)
/// in one pass. Block sums stay below 2¹⁶: `sgm::compute` rejects the blocks whose sums could reach it
/// (block² · `max_pixel_cost` > 65535).
#[inline(always)]
fn sum_into(sources: &[&[u16]], out: &mut [u16]) {
    match sources {
        [a, b, c] => {
            for (((o, a), b), c) in out.iter_mut().zip(*a).zip(*b).zip(*c) {
                *o = a + b + c;
            }
        }
        [first, rest @ ..] => {
            out.copy_from_slice(first);
            for s in rest {
                for (o, s) in out.iter_mut().zip(*s) {
                    *o += s;
                }
            }
        }
        [] => out.fill(0),
    }
}

/// Columns per task when a row is split between workers.
const COLUMNS_PER_TASK: usize = 128;

/// Row `y`'s horizontally summed costs into `out`, in column tasks on the current rayon pool (an idle
/// worker takes some: the aggregation of the previous rows runs beside).
fn block_row(inputs: &CostInputs, y: usize, spans: &mut (RowSpans, RowSpans), out: &mut [u16]) {
    let (w, nd) = (inputs.w, inputs.window.num_disparities);
    let row = y * w..(y + 1) * w;
    let source = match inputs.images {
        CostImages::BirchfieldTomasi {
            left,
            right,
            left_raw,
            right_raw,
            cap,
        } => {
            spans
                .0
                .fill(&left[row.clone()], &left_raw[row.clone()], false, cap as u8);
            spans
                .1
                .fill(&right[row.clone()], &right_raw[row], true, cap as u8);
            RowSource::Spans(&spans.0, &spans.1)
        }
        CostImages::Census { left, right_reversed } => {
            RowSource::Census(&left[row.clone()], &right_reversed[row])
        }
    };
    let columns = inputs.columns();
    out[columns.start * nd..columns.end * nd]
        .par_chunks_mut(COLUMNS_PER_TASK * nd)
        .enumerate()
        .for_each_init(Vec::new, |cells, (task, out)| {
            block_columns_fast(
                inputs,
                source,
                columns.start + task * COLUMNS_PER_TASK,
                out,
                cells,
            )
        });
}

/// The images a cost is made from.
#[derive(Clone, Copy)]
pub enum CostImages<'a> {
    /// Birchfield–Tomasi: the prefiltered (`prefilter`) and raw (`raw`) images, and the prefilter cap.
    BirchfieldTomasi {
        left: &'a [[u8; 3]],
        right: &'a [[u8; 3]],
        left_raw: &'a [[u8; 3]],
        right_raw: &'a [[u8; 3]],
        cap: i32,
    },
    /// Census: both images' descriptors (`census`), the right one with its rows reversed.
    Census {
        left: &'a [u32],
        right_reversed: &'a [u32],
    },
}

/// What the cost of a pair depends on: the images of size `w`×`h`, the disparity window and the block
/// size.
pub struct CostInputs<'a> {
    pub images: CostImages<'a>,
    pub w: usize,
    pub h: usize,
    pub window: Window,
    pub block: usize,
    /// `Some` when the CPU has AVX2 (`Avx2::detect`), for the byte-wide cost kernel.
    pub avx2: Option<Avx2>,
    /// Which left-border columns are matched.
    pub borders: Borders,
    /// The left image's RGB bytes, for colour-adaptive P2 (`SgmParams::p2_colour_scale`).
    pub guide: Option<&'a [u8]>,
}

impl CostInputs<'_> {
    /// The columns SGM matches and aggregates over: with OpenCV's borders those whose every
    /// disparity of the window has a right pixel (x ≥ min + D), with full borders every x ≥ min;
    /// x < w + min(min, 0) either way; empty when the window is too wide for the image. Paths start
    /// at the first and end at the last.
    pub fn columns(&self) -> std::ops::Range<usize> {
        let (min, nd) = (
            self.window.min_disparity as i64,
            self.window.num_disparities as i64,
        );
        let first = match self.borders {
            Borders::OpenCv => min + nd,
            Borders::Full => min,
        };
        let start = first.clamp(0, self.w as i64) as usize;
        let end = (self.w as i64 + min.min(0)).clamp(start as i64, self.w as i64) as usize;
        start..end
    }

    /// How many disparities of the window have a right pixel at column `x` of the matched columns:
    /// all of them, except near the left border with full borders (x − min + 1 there).
    #[inline(always)]
    pub fn feasible(&self, x: usize) -> usize {
        let nd = self.window.num_disparities;
        (x as i64 - self.window.min_disparity as i64 + 1).clamp(0, nd as i64) as usize
    }

    /// The pixel cost given to disparities without a right pixel: the largest a real match can
    /// cost, so that a path never prefers them and the winner is always a feasible disparity.
    pub fn infeasible_cost(&self) -> u16 {
        match self.images {
            CostImages::BirchfieldTomasi { cap, .. } => {
                max_pixel_cost(crate::sgm::MatchingCost::BirchfieldTomasi, cap) as u16
            }
            CostImages::Census { .. } => max_pixel_cost(crate::sgm::MatchingCost::Census, 0) as u16,
        }
    }
}

crate::simd::multiversion! {
    fn block_columns_fast(inputs: &CostInputs, source: RowSource, x0: usize, out: &mut [u16], cells: &mut Vec<u16>) {
        block_columns(inputs, source, x0, out, cells)
    }
}

crate::simd::multiversion! {
    fn vertical_sum(sources: &[&[u16]], out: &mut [u16]) {
        sum_into(sources, out)
    }
}

/// Block-summed cost rows, asked for in walking order (down or up the image): each horizontally summed
/// row is made once and kept while the block still needs it, so memory is a block of rows.
pub struct CostStream<'a> {
    inputs: &'a CostInputs<'a>,
    /// Horizontally summed rows and the row each holds (`usize::MAX`: none yet).
    ring: Vec<(usize, Vec<u16>)>,
    /// The spans of the row being made, left and right.
    spans: (RowSpans, RowSpans),
}

impl<'a> CostStream<'a> {
    pub fn new(inputs: &'a CostInputs<'a>) -> Self {
        let stride = inputs.w * inputs.window.num_disparities;
        CostStream {
            inputs,
            ring: (0..inputs.block.max(1))
                .map(|_| (usize::MAX, vec![0u16; stride]))
                .collect(),
            spans: Default::default(),
        }
    }

    /// The block-summed costs of row `y` into `out` (`w·D`, layout `[x·D + k]` for disparity `min + k`),
    /// replicating the border rows.
    pub fn row(&mut self, y: usize, out: &mut [u16]) {
        let (h, half) = (self.inputs.h, self.inputs.block.max(1) / 2);
        let needed: Vec<usize> = (0..=2 * half)
            .map(|j| (y + j).saturating_sub(half).min(h - 1))
            .collect();
        for &ys in &needed {
            if self.ring.iter().any(|(row, _)| *row == ys) {
                continue;
            }
            let slot = self
                .ring
                .iter_mut()
                .find(|(row, _)| !needed.contains(row))
                .expect("the ring holds a block of rows");
            block_row(self.inputs, ys, &mut self.spans, &mut slot.1);
            slot.0 = ys;
        }
        let sources: Vec<&[u16]> = needed
            .iter()
            .map(|ys| {
                self.ring
                    .iter()
                    .find(|(row, _)| row == ys)
                    .map(|(_, v)| v.as_slice())
                    .expect("made above")
            })
            .collect();
        let nd = self.inputs.window.num_disparities;
        let (chunk, columns) = (COLUMNS_PER_TASK * nd, self.inputs.columns());
        let offset = columns.start * nd;
        out[offset..columns.end * nd]
            .par_chunks_mut(chunk)
            .enumerate()
            .for_each(|(task, out)| {
                let span = offset + task * chunk..offset + task * chunk + out.len();
                let parts: Vec<&[u16]> = sources.iter().map(|s| &s[span.clone()]).collect();
                vertical_sum(&parts, out);
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matching_pixels_cost_nothing() {
        // A textured row shifted by 3 px: disparity 3 costs 0 away from the border, others more.
        let (w, h) = (32usize, 3usize);
        let texture =
            |x: usize| (100.0 + 15.0 * (x as f64 * 0.7).sin() + 8.0 * (x as f64 * 0.23).sin()).round() as u8;
        let left = RgbImage::from_fn(w as u32, h as u32, |x, _| {
            image::Rgb([texture(x as usize + 3); 3])
        });
        let right = RgbImage::from_fn(w as u32, h as u32, |x, _| {
            image::Rgb([texture(x as usize + 6); 3])
        });
        let window = Window {
            min_disparity: 0,
            num_disparities: 8,
        };
        let volume = volume(&left, &right, window, 63, 3, Avx2::detect());
        let at = |x: usize, k: usize| volume[(w + x) * 8 + k];
        for x in 8..24 {
            assert_eq!(at(x, 3), 0, "x={x}");
            // Birchfield–Tomasi tolerates half a pixel, so only disparities ≥ 2 px off must cost more.
            let all: Vec<u16> = (0..8).map(|k| at(x, k)).collect();
            assert!(
                (0..8usize).filter(|&k| k.abs_diff(3) >= 2).all(|k| at(x, k) > 0),
                "x={x}: {all:?}"
            );
        }
        // Columns left of the matched ones (x < min + D) are not made.
        assert!((0..8).all(|k| at(7, k) == 0));
    }

    /// The whole cost volume of a pair through the stream, with or without the AVX2 kernel.
    fn volume(
        left: &RgbImage,
        right: &RgbImage,
        window: Window,
        cap: i32,
        block: usize,
        avx2: Option<Avx2>,
    ) -> Vec<u16> {
        let (w, h) = (left.width() as usize, left.height() as usize);
        let (pl, pr) = (prefilter(left, cap).unwrap(), prefilter(right, cap).unwrap());
        let (rl, rr) = (raw(left), raw(right));
        let images = CostImages::BirchfieldTomasi {
            left: &pl,
            right: &pr,
            left_raw: rl,
            right_raw: rr,
            cap,
        };
        streamed(images, (w, h), window, block, avx2)
    }

    /// Every row of `images` (`w`×`h`) through a cost stream, top to bottom.
    fn streamed(
        images: CostImages,
        (w, h): (usize, usize),
        window: Window,
        block: usize,
        avx2: Option<Avx2>,
    ) -> Vec<u16> {
        let inputs = CostInputs {
            images,
            w,
            h,
            window,
            block,
            avx2,
            borders: Borders::OpenCv,
            guide: None,
        };
        let stride = w * window.num_disparities;
        let mut out = vec![0u16; h * stride];
        let mut stream = CostStream::new(&inputs);
        for (y, row) in out.chunks_exact_mut(stride).enumerate() {
            stream.row(y, row);
        }
        out
    }

    #[test]
    fn the_vector_kernel_computes_what_the_scalar_one_does() {
        if Avx2::detect().is_none() {
            eprintln!("no AVX2 on this CPU: only the scalar kernel runs");
            return;
        }
        // Noise over the full byte range (saturation at 0 and 255, the largest raw sums) and the
        // largest cap (the largest Sobel sums), with windows whose sizes leave a scalar tail.
        let mut rng = crate::TestRng(99);
        let mut noise = || {
            let state = rng.next();
            match (state >> 33) % 4 {
                0 => 0,
                1 => 255,
                _ => (state >> 41) as u8,
            }
        };
        let (w, h) = (161u32, 5u32);
        let left = RgbImage::from_fn(w, h, |_, _| image::Rgb([noise(), noise(), noise()]));
        let right = RgbImage::from_fn(w, h, |_, _| image::Rgb([noise(), noise(), noise()]));
        let mut largest = 0;
        for (min_disparity, num_disparities, cap, block) in
            [(0, 64, 63, 3), (-7, 45, 15, 1), (20, 33, 1, 5), (3, 96, 40, 3)]
        {
            let window = Window {
                min_disparity,
                num_disparities,
            };
            let vector = volume(&left, &right, window, cap, block, Avx2::detect());
            let scalar = volume(&left, &right, window, cap, block, None);
            assert_eq!(vector.len(), (w * h) as usize * num_disparities);
            let first_diff = vector.iter().zip(&scalar).position(|(a, b)| a != b);
            assert_eq!(first_diff, None, "window {window:?}, cap {cap}, block {block}");
            largest = largest.max(*vector.iter().max().unwrap());
        }
        assert!(largest > 255, "sums beyond a byte are exercised");
    }

    #[test]
    fn census_descriptors_match_shifted_texture_exactly() {
        // A textured pair shifted by 4 px: the census cost of disparity 4 is 0 away from the borders,
        // every other disparity costs bits.
        let (w, h) = (40usize, 7usize);
        let texture = |x: usize, y: usize| {
            (100.0 + 60.0 * ((x as f64 * 0.9).sin() * (y as f64 * 1.7 + 0.3).cos())) as u8
        };
        let left = RgbImage::from_fn(w as u32, h as u32, |x, y| {
            image::Rgb([texture(x as usize + 4, y as usize); 3])
        });
        let right = RgbImage::from_fn(w as u32, h as u32, |x, y| {
            image::Rgb([texture(x as usize + 8, y as usize); 3])
        });
        let (cl, cr) = (census(&left, false), census(&right, true));
        // Reversed storage: right pixel x of row y sits at y·w + (w − 1 − x).
        assert_eq!(cr[3 * w + (w - 1 - 10)], census(&right, false)[3 * w + 10]);
        let window = Window {
            min_disparity: 0,
            num_disparities: 8,
        };
        let images = CostImages::Census {
            left: &cl,
            right_reversed: &cr,
        };
        let volume = streamed(images, (w, h), window, 1, Avx2::detect());
        let at = |x: usize, k: usize| volume[(3 * w + x) * 8 + k];
        for x in 10..30 {
            assert_eq!(at(x, 4), 0, "x={x}");
            assert!((0..8).filter(|&k| k != 4).all(|k| at(x, k) > 0), "x={x}");
        }
    }
}
