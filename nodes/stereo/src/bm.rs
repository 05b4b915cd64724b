//! Block matching with OpenCV StereoBM's semantics: grey input prefiltered by a horizontal Sobel capped
//! at ±31, sum of absolute differences over a square block, a texture threshold, a uniqueness ratio and
//! OpenCV's sub-pixel interpolation. Vertical sums slide down the image, so memory is two rows of costs.

use image::RgbImage;

use crate::simd::{min_of, U16s, LANES};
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

/// OpenCV's grey conversion (BT.601 weights in fixed point).
fn grey(image: &RgbImage) -> Vec<i32> {
    image
        .pixels()
        .map(|p| (p[0] as i32 * 4899 + p[1] as i32 * 9617 + p[2] as i32 * 1868 + (1 << 13)) >> 14)
        .collect()
}

/// x-Sobel of a grey image clipped to ±cap and shifted by cap, replicated borders.
fn prefilter(g: &[i32], w: usize, h: usize, cap: i32) -> Vec<u8> {
    let mut out = vec![0u8; w * h];
    for y in 0..h {
        let (ym, yp) = (y.saturating_sub(1), (y + 1).min(h - 1));
        for x in 0..w {
            let (xm, xp) = (x.saturating_sub(1), (x + 1).min(w - 1));
            let at = |xx: usize, yy: usize| g[yy * w + xx];
            let sobel = (at(xp, ym) + 2 * at(xp, y) + at(xp, yp)) - (at(xm, ym) + 2 * at(xm, y) + at(xm, yp));
            out[y * w + x] = (sobel.clamp(-cap, cap) + cap) as u8;
        }
    }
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
    let cap = params.pre_filter_cap;
    if !(1..=63).contains(&cap) {
        return Err(StereoError::PreFilterCap(cap));
    }
    let l = prefilter(&grey(left), w, h, cap);
    let r = prefilter(&grey(right), w, h, cap);
    let half = params.block_size / 2;
    let mut data = vec![f32::NAN; w * h];
    // Columns that can be matched for every disparity with the whole block inside the image.
    let x0 = (window.min_disparity.max(0) as usize + nd - 1 + half).min(w);
    let x1 = w.saturating_sub(half);
    if h < params.block_size || x0 >= x1 {
        return Ok(DisparityMap {
            width: w,
            height: h,
            data,
        });
    }
    let max_sum = params.block_size * params.block_size * 2 * cap.max(0) as usize;
    if max_sum > u16::MAX as usize {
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
    let strip = Strip {
        l: &l,
        r: &r,
        w,
        window,
        params,
        x_range: (x0, x1),
    };
    use rayon::prelude::*;
    parts
        .into_par_iter()
        .for_each(|(y0, out)| match_rows(&strip, y0, out));
    Ok(DisparityMap {
        width: w,
        height: h,
        data,
    })
}

/// Moves the block sums one column on (`sad` + `add` − `sub`) and returns their minimum, in one pass.
#[inline(always)]
fn slide(sad: &mut [u16], add: &[u16], sub: &[u16]) -> u16 {
    let nd = sad.len();
    let (add, sub) = (&add[..nd], &sub[..nd]);
    let vectors = nd / LANES * LANES;
    let mut least = U16s::splat(u16::MAX);
    for k in (0..vectors).step_by(LANES) {
        let s = U16s::load(&sad[k..])
            .wrapping_add(U16s::load(&add[k..]))
            .wrapping_sub(U16s::load(&sub[k..]));
        s.store(&mut sad[k..]);
        least = least.min(s);
    }
    let mut least = least.reduce_min();
    for k in vectors..nd {
        sad[k] = sad[k].wrapping_add(add[k]).wrapping_sub(sub[k]);
        least = least.min(sad[k]);
    }
    least
}

/// What every strip of rows shares: the prefiltered images, the window and the matchable columns.
struct Strip<'a> {
    l: &'a [u8],
    r: &'a [u8],
    w: usize,
    window: Window,
    params: &'a BmParams,
    x_range: (usize, usize),
}

crate::simd::multiversion! {
    /// Matches centre rows `y0 .. y0 + out.len() / w` into `out`. Per column and disparity: |L − R|
    /// summed over the block's rows, slid down the strip. The last `block` rows of differences are
    /// kept, so leaving rows are subtracted without recomputing them. Sums fit u16 (checked).
    fn match_rows(strip: &Strip, y0: usize, out: &mut [f32]) {
        let Strip { l, r, w, window, params, x_range: (x0, x1) } = *strip;
        let nd = window.num_disparities;
        let half = params.block_size / 2;
        let cap = params.pre_filter_cap;
        let y1 = y0 + out.len() / w;
        let diff_row = |y: usize, out: &mut [u16]| {
            let reversed: Vec<u16> = (0..w).rev().map(|x| r[y * w + x] as u16).collect();
            for x in 0..w {
                let cell = &mut out[x * nd..(x + 1) * nd];
                let base = x as i64 - window.min_disparity as i64;
                let k_lo = (base - (w as i64 - 1)).clamp(0, nd as i64) as usize;
                let k_hi = (base + 1).clamp(k_lo as i64, nd as i64) as usize;
                cell[..k_lo].fill(0);
                cell[k_hi..].fill(0);
                if k_lo == k_hi {
                    continue;
                }
                let lv = l[y * w + x] as u16;
                let start = (w as i64 - 1 - base) as usize + k_lo;
                for (c, &rv) in cell[k_lo..k_hi]
                    .iter_mut()
                    .zip(&reversed[start..start + (k_hi - k_lo)])
                {
                    *c = lv.abs_diff(rv);
                }
            }
        };
        let mut column = vec![0u16; w * nd];
        let mut ring: Vec<Vec<u16>> = (0..params.block_size).map(|_| vec![0u16; w * nd]).collect();
        let mut texture_column = vec![0u32; w];
        let texture = |y: usize, x: usize| (l[y * w + x] as i32 - cap).unsigned_abs();
        for (i, slot) in ring.iter_mut().enumerate() {
            let y = y0 - half + i;
            diff_row(y, slot);
            for (c, v) in column.iter_mut().zip(slot.iter()) {
                *c += *v;
            }
            for (x, t) in texture_column.iter_mut().enumerate() {
                *t += texture(y, x);
            }
        }
        let mut sad = vec![0u16; nd];
        for yc in y0..y1 {
            if yc > y0 {
                // Slide the block one row down: add the new bottom row, remove the old top row.
                let (add, sub) = (yc + half, yc - half - 1);
                let slot = &mut ring[(sub + half - y0) % params.block_size];
                for (c, v) in column.iter_mut().zip(slot.iter()) {
                    *c -= *v;
                }
                diff_row(add, slot);
                for (c, v) in column.iter_mut().zip(slot.iter()) {
                    *c += *v;
                }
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
            let mut best = min_of(&sad);
            for (xc, slot) in row.iter_mut().enumerate().take(x1).skip(x0) {
                if xc > x0 {
                    let (add, sub) = (xc + half, xc - half - 1);
                    best = slide(&mut sad, &column[add * nd..(add + 1) * nd], &column[sub * nd..(sub + 1) * nd]);
                    tex = tex + texture_column[add] - texture_column[sub];
                }
                if tex < params.texture_threshold {
                    continue;
                }
                let k = sad.iter().position(|&v| v == best).unwrap_or(0);
                let threshold = best as u32 + best as u32 * params.uniqueness_ratio / 100;
                if params.uniqueness_ratio > 0 {
                    let others = min_of(&sad[..k.saturating_sub(1)]).min(min_of(sad.get(k + 2..).unwrap_or(&[])));
                    if others as u32 <= threshold {
                        continue;
                    }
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
