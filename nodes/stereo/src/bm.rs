//! Block matching with OpenCV StereoBM's semantics: grey input prefiltered by a horizontal Sobel capped
//! at ±31, sum of absolute differences over a square block, a texture threshold, a uniqueness ratio and
//! OpenCV's sub-pixel interpolation. Column sums slide down the image (the entering and leaving rows'
//! differences made on the fly, as OpenCV), so memory is a row of sums per thread.

use image::RgbImage;
use rayon::prelude::*;

use crate::simd::{pick, Avx2, U16s, LANES};
use crate::{DisparityMap, StereoError, Window};

/// BM parameters; defaults are OpenCV's with the paper's block of 15.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BmParams {
    pub block_size: usize,
    pub pre_filter_cap: i32,
    /// Minimum summed |prefiltered − cap| over the block (flat regions are not matched).
    pub texture_threshold: u32,
    /// Percent by which the best SAD must beat every non-neighbouring one.
    pub uniqueness_ratio: u32,
}

impl Default for BmParams {
    fn default() -> Self {
        BmParams {
            block_size: 15,
            pre_filter_cap: 31,
            texture_threshold: 10,
            uniqueness_ratio: 15,
        }
    }
}

/// x-Sobel of a grey image clipped to ±cap and shifted by cap, replicated borders; rows in parallel.
fn prefilter(g: &[u8], w: usize, h: usize, cap: i32) -> Vec<u8> {
    let mut out = vec![0u8; w * h];
    crate::cost::clipped_sobel(g, w, h, 1, cap, &mut out);
    out
}

/// Disparity of the left image by block matching.
pub fn compute(
    left: &RgbImage,
    right: &RgbImage,
    window: Window,
    params: &BmParams,
) -> Result<DisparityMap, StereoError> {
    let (w, h, nd) = crate::check_inputs(left, right, window, params.block_size)?;
    let cap = crate::check_pre_filter_cap(params.pre_filter_cap)?;
    let l = prefilter(&crate::cost::grey(left), w, h, cap);
    let r = prefilter(&crate::cost::grey(right), w, h, cap);
    let half = params.block_size / 2;
    let mut data = vec![f32::NAN; w * h];
    // The columns StereoBM matches (stereobm.cpp: lofs = max(ndisp − 1 + mindisp, 0)): on the left
    // those whose right block x − d for the largest d lies inside the image; on the right those whose
    // block lies inside and, with a negative minimum, whose right pixel x − min does (measured against
    // OpenCV 4: its last column is w − 1 − max(half, −min)).
    let largest = window.min_disparity as i64 + nd as i64 - 1;
    let x0 = (largest.max(0) as usize + half).min(w);
    let x1 = w.saturating_sub(half.max(window.min_disparity.min(0).unsigned_abs() as usize));
    if h < params.block_size || x0 >= x1 {
        return Ok(DisparityMap {
            width: w,
            height: h,
            data,
        });
    }
    // A pixel's absolute difference of prefiltered values is at most 2·cap.
    if crate::block_sums_fit(params.block_size, 2 * cap as u32).is_err() {
        return Err(StereoError::BlockTooLarge {
            block_size: params.block_size,
            pre_filter_cap: cap,
        });
    }
    // Horizontal strips of centre rows, one or more per thread, each sliding its own block down.
    let strips = rayon::current_num_threads();
    let rows = half..h - half;
    let per_strip = rows.len().div_ceil(strips);
    let mut parts = Vec::new();
    let mut rest = &mut data[rows.start * w..rows.end * w];
    let mut y0 = rows.start;
    while !rest.is_empty() {
        let take = (per_strip * w).min(rest.len());
        let (part, tail) = rest.split_at_mut(take);
        parts.push((y0, part));
        y0 += take / w;
        rest = tail;
    }
    // The right image with each row reversed, so that walking disparities up walks memory forwards.
    let r: Vec<u8> = r
        .chunks_exact(w)
        .flat_map(|row| row.iter().rev().copied())
        .collect();
    let strip = Strip {
        l: &l,
        r: &r,
        w,
        window,
        params,
        x_range: (x0, x1),
        avx2: Avx2::detect(),
    };
    parts
        .into_par_iter()
        .for_each(|(y0, out)| match_rows(&strip, y0, out));
    Ok(DisparityMap {
        width: w,
        height: h,
        data,
    })
}

/// Moves the block sums one column on: `sad` + `add` − `sub`.
#[inline(always)]
fn slide(sad: &mut [u16], add: &[u16], sub: &[u16]) {
    let nd = sad.len();
    let (add, sub) = (&add[..nd], &sub[..nd]);
    let vectors = nd / LANES * LANES;
    for k in (0..vectors).step_by(LANES) {
        let s = U16s::load(&sad[k..])
            .wrapping_add(U16s::load(&add[k..]))
            .wrapping_sub(U16s::load(&sub[k..]));
        s.store(&mut sad[k..]);
    }
    for k in vectors..nd {
        sad[k] = sad[k].wrapping_add(add[k]).wrapping_sub(sub[k]);
    }
}

/// Adds row `add`'s absolute differences to the column sums (`w·D`, layout `[x·D + k]`) and, when
/// given, takes row `sub`'s away: the block's column sums one row further down.
#[inline(always)]
fn shift_columns(strip: &Strip, column: &mut [u16], add: usize, sub: Option<usize>) {
    let Strip { l, r, w, window, .. } = *strip;
    let nd = window.num_disparities;
    let rows = |y: usize| (&l[y * w..(y + 1) * w], &r[y * w..(y + 1) * w]);
    let (l_add, r_add) = rows(add);
    let (l_sub, r_sub) = rows(sub.unwrap_or(add));
    for (x, cell) in column.chunks_exact_mut(nd).enumerate() {
        // Disparities whose right pixel x − min − k lies inside the image: k in [k_lo, k_hi); the
        // others stay 0.
        let base = x as i64 - window.min_disparity as i64;
        let k_lo = (base - (w as i64 - 1)).clamp(0, nd as i64) as usize;
        let k_hi = (base + 1).clamp(k_lo as i64, nd as i64) as usize;
        if k_lo == k_hi {
            continue;
        }
        // In a reversed right row, right pixel base − k sits at index (w − 1 − base) + k.
        let span = (w as i64 - 1 - base) as usize + k_lo..(w as i64 - 1 - base) as usize + k_hi;
        let cell = &mut cell[k_lo..k_hi];
        let lv = l_add[x];
        if sub.is_none() {
            for (c, &rv) in cell.iter_mut().zip(&r_add[span]) {
                *c = c.wrapping_add(lv.abs_diff(rv) as u16);
            }
            continue;
        }
        let (entering, leaving) = ((lv, &r_add[span.clone()]), (l_sub[x], &r_sub[span]));
        let mut done = 0;
        #[cfg(target_arch = "x86_64")]
        if strip.avx2.is_some() {
            // SAFETY: an `Avx2` exists only where the CPU supports AVX2.
            done = unsafe { avx2::shift_cell(cell, entering, leaving) };
        }
        let (lv_sub, r_sub) = leaving;
        for ((c, &rv), &rv_sub) in cell.iter_mut().zip(entering.1).zip(r_sub).skip(done) {
            // The entering difference is added before the leaving one is taken: no underflow.
            *c = c
                .wrapping_add(lv.abs_diff(rv) as u16)
                .wrapping_sub(lv_sub.abs_diff(rv_sub) as u16);
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    /// Disparities per step: one 256-bit vector of bytes.
    const STEP: usize = 32;

    /// `cell` + |entering left value − right values| − |leaving ones|, 32 disparities a step on bytes
    /// (|a − b| = (a ⊖ b) | (b ⊖ a) with saturating ⊖), widened to the 16-bit sums. Returns how many
    /// disparities it did (whole steps).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn shift_cell(cell: &mut [u16], (lv, add): (u8, &[u8]), (lv_sub, sub): (u8, &[u8])) -> usize {
        let n = cell.len() / STEP * STEP;
        assert!(add.len() >= n && sub.len() >= n);
        let (lv, lv_sub) = (_mm256_set1_epi8(lv as i8), _mm256_set1_epi8(lv_sub as i8));
        let abs_diff =
            |a: __m256i, b: __m256i| _mm256_or_si256(_mm256_subs_epu8(a, b), _mm256_subs_epu8(b, a));
        for i in (0..n).step_by(STEP) {
            // SAFETY (loads and stores): i + STEP ≤ n ≤ every length, as asserted.
            let (a, s) = unsafe {
                (
                    _mm256_loadu_si256(add.as_ptr().add(i).cast()),
                    _mm256_loadu_si256(sub.as_ptr().add(i).cast()),
                )
            };
            let (da, ds) = (abs_diff(lv, a), abs_diff(lv_sub, s));
            let halves = [
                (_mm256_castsi256_si128(da), _mm256_castsi256_si128(ds)),
                (
                    _mm256_extracti128_si256::<1>(da),
                    _mm256_extracti128_si256::<1>(ds),
                ),
            ];
            for (h, (da, ds)) in halves.into_iter().enumerate() {
                let at = unsafe { cell.as_mut_ptr().add(i + 16 * h) };
                let c = unsafe { _mm256_loadu_si256(at.cast()) };
                let c = _mm256_sub_epi16(
                    _mm256_add_epi16(c, _mm256_cvtepu8_epi16(da)),
                    _mm256_cvtepu8_epi16(ds),
                );
                unsafe { _mm256_storeu_si256(at.cast(), c) };
            }
        }
        n
    }
}

/// What every strip of rows shares: the prefiltered images (the right one with its rows reversed), the
/// window and the matchable columns.
struct Strip<'a> {
    l: &'a [u8],
    r: &'a [u8],
    w: usize,
    window: Window,
    params: &'a BmParams,
    x_range: (usize, usize),
    /// Whether the CPU has AVX2, for the vector kernels.
    avx2: Option<Avx2>,
}

crate::simd::multiversion! {
    /// Matches centre rows `y0 .. y0 + out.len() / w` into `out`. Per column and disparity: |L − R|
    /// summed over the block's rows, slid down the strip, then over the block's columns, slid along
    /// the row. Sums fit u16 (checked).
    fn match_rows(strip: &Strip, y0: usize, out: &mut [f32]) {
        let Strip { l, w, window, params, x_range: (x0, x1), avx2, .. } = *strip;
        let nd = window.num_disparities;
        let half = params.block_size / 2;
        let cap = params.pre_filter_cap;
        let y1 = y0 + out.len() / w;
        let mut column = vec![0u16; w * nd];
        let mut texture_column = vec![0u32; w];
        let texture = |y: usize, x: usize| (l[y * w + x] as i32 - cap).unsigned_abs();
        for y in y0 - half..=y0 + half {
            shift_columns(strip, &mut column, y, None);
            for (x, t) in texture_column.iter_mut().enumerate() {
                *t += texture(y, x);
            }
        }
        let mut sad = vec![0u16; nd];
        for yc in y0..y1 {
            if yc > y0 {
                // Slide the block one row down: add the new bottom row, remove the old top row.
                let (add, sub) = (yc + half, yc - half - 1);
                shift_columns(strip, &mut column, add, Some(sub));
                for (x, t) in texture_column.iter_mut().enumerate() {
                    *t = *t + texture(add, x) - texture(sub, x);
                }
            }
            let row = &mut out[(yc - y0) * w..(yc - y0 + 1) * w];
            // Horizontal sums over the block, sliding along the row.
            sad.fill(0);
            let mut tex = 0u32;
            for x in x0 - half..=x0 + half {
                for (s, c) in sad.iter_mut().zip(&column[x * nd..(x + 1) * nd]) {
                    *s += *c;
                }
                tex += texture_column[x];
            }
            for (xc, slot) in row.iter_mut().enumerate().take(x1).skip(x0) {
                if xc > x0 {
                    let (add, sub) = (xc + half, xc - half - 1);
                    slide(&mut sad, &column[add * nd..(add + 1) * nd], &column[sub * nd..(sub + 1) * nd]);
                    tex = tex + texture_column[add] - texture_column[sub];
                }
                if tex < params.texture_threshold {
                    continue;
                }
                let crate::simd::Pick { best, index: k, rival } = pick(&sad, avx2);
                let threshold = best as u32 + best as u32 * params.uniqueness_ratio / 100;
                if params.uniqueness_ratio > 0 && rival as u32 <= threshold {
                    continue;
                }
                let mut d = window.min_disparity as f32 + k as f32;
                if k > 0 && k + 1 < nd {
                    // OpenCV's interpolation: (s₋ − s₊) / (s₋ + s₊ − 2s + |s₋ − s₊|).
                    let (n, s, p) = (sad[k - 1] as f32, best as f32, sad[k + 1] as f32);
                    let denom = n + p - 2.0 * s + (n - p).abs();
                    if denom > 0.0 {
                        d += (n - p) / denom;
                    }
                }
                *slot = d;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_pixel_and_two_pixel_images_are_matched_without_a_panic() {
        for (w, h) in [(1, 7), (7, 1), (1, 1), (2, 2), (3, 3)] {
            let image = RgbImage::from_fn(w, h, |x, y| image::Rgb([(x * 40 + y * 7) as u8, 90, 30]));
            for block_size in [1, 3, 15] {
                for (min_disparity, num_disparities) in [(0, 16), (-16, 32), (-1, 2)] {
                    let window = Window {
                        min_disparity,
                        num_disparities,
                    };
                    let params = BmParams {
                        block_size,
                        ..BmParams::default()
                    };
                    let map = compute(&image, &image, window, &params).unwrap();
                    assert_eq!((map.width, map.height), (w as usize, h as usize));
                    // Whatever is matched lies in the window (the same image both sides: at 0 if inside).
                    let (lo, hi) = (
                        min_disparity as f32,
                        (min_disparity + num_disparities as i32 - 1) as f32,
                    );
                    assert!(
                        map.data
                            .iter()
                            .all(|d| d.is_nan() || (lo - 1.0..=hi + 1.0).contains(d)),
                        "{w}×{h} block {block_size} window {window:?}: {:?}",
                        map.data
                    );
                }
            }
        }
    }

    #[test]
    fn the_column_kernel_computes_what_the_scalar_one_does() {
        if Avx2::detect().is_none() {
            eprintln!("no AVX2 on this CPU: only the scalar kernel runs");
            return;
        }
        let mut rng = crate::TestRng(5);
        let mut noise = || (rng.next() >> 40) as u8 % 63;
        let (w, h) = (90usize, 4usize);
        let l: Vec<u8> = (0..w * h).map(|_| noise()).collect();
        let r: Vec<u8> = (0..w * h).map(|_| noise()).collect();
        let params = BmParams::default();
        for (min_disparity, num_disparities) in [(0, 64), (-5, 45), (10, 33)] {
            let window = Window {
                min_disparity,
                num_disparities,
            };
            let columns = |avx2: Option<Avx2>| {
                let strip = Strip {
                    l: &l,
                    r: &r,
                    w,
                    window,
                    params: &params,
                    x_range: (0, w),
                    avx2,
                };
                let mut column = vec![0u16; w * num_disparities];
                shift_columns(&strip, &mut column, 0, None);
                shift_columns(&strip, &mut column, 1, None);
                shift_columns(&strip, &mut column, 2, Some(0));
                shift_columns(&strip, &mut column, 3, Some(1));
                column
            };
            let (vector, scalar) = (columns(Avx2::detect()), columns(None));
            assert_eq!(vector, scalar, "window {window:?}");
            assert!(scalar.iter().filter(|&&c| c > 0).count() > w * num_disparities / 2);
        }
    }
}
