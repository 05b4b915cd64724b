//! Block matching with OpenCV StereoBM's semantics: grey input prefiltered by a horizontal Sobel capped
//! at ±31, sum of absolute differences over a square block, a texture threshold, a uniqueness ratio and
//! OpenCV's sub-pixel interpolation. Vertical sums slide down the image, so memory is two rows of costs.

use image::RgbImage;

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
    // Per column and disparity: |L − R| summed over the block's rows, slid down the image. The last
    // `block` rows of differences are kept, so leaving rows are subtracted without recomputing them.
    let diff_row = |y: usize, out: &mut [u16]| {
        let reversed: Vec<i16> = (0..w).rev().map(|x| r[y * w + x] as i16).collect();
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
            let lv = l[y * w + x] as i16;
            let start = (w as i64 - 1 - base) as usize + k_lo;
            for (c, &rv) in cell[k_lo..k_hi]
                .iter_mut()
                .zip(&reversed[start..start + (k_hi - k_lo)])
            {
                *c = (lv - rv).unsigned_abs();
            }
        }
    };
    let mut column = vec![0u32; w * nd];
    let mut ring: Vec<Vec<u16>> = (0..params.block_size).map(|_| vec![0u16; w * nd]).collect();
    let mut texture_column = vec![0u32; w];
    let texture = |y: usize, x: usize| (l[y * w + x] as i32 - cap).unsigned_abs();
    for (y, slot) in ring.iter_mut().enumerate() {
        diff_row(y, slot);
        for (c, v) in column.iter_mut().zip(slot.iter()) {
            *c += *v as u32;
        }
        for (x, t) in texture_column.iter_mut().enumerate() {
            *t += texture(y, x);
        }
    }
    let mut sad = vec![0u32; nd];
    for yc in half..h - half {
        if yc > half {
            // Slide the block one row down: add the new bottom row, remove the old top row.
            let (add, sub) = (yc + half, yc - half - 1);
            let slot = &mut ring[sub % params.block_size];
            for (c, v) in column.iter_mut().zip(slot.iter()) {
                *c -= *v as u32;
            }
            diff_row(add, slot);
            for (c, v) in column.iter_mut().zip(slot.iter()) {
                *c += *v as u32;
            }
            for (x, t) in texture_column.iter_mut().enumerate() {
                *t = *t + texture(add, x) - texture(sub, x);
            }
        }
        // Horizontal sums over the block, sliding along the row.
        sad.fill(0);
        let mut tex = 0u32;
        for x in x0 - half..=x0 + half {
            for (s, c) in sad.iter_mut().zip(&column[x * nd..(x + 1) * nd]) {
                *s += *c;
            }
            tex += texture_column[x];
        }
        for xc in x0..x1 {
            if xc > x0 {
                let (add, sub) = (xc + half, xc - half - 1);
                for ((s, a), b) in sad
                    .iter_mut()
                    .zip(&column[add * nd..(add + 1) * nd])
                    .zip(&column[sub * nd..(sub + 1) * nd])
                {
                    *s = *s + *a - *b;
                }
                tex = tex + texture_column[add] - texture_column[sub];
            }
            if tex < params.texture_threshold {
                continue;
            }
            let (mut k, mut best) = (0usize, u32::MAX);
            for (j, &v) in sad.iter().enumerate() {
                if v < best {
                    (k, best) = (j, v);
                }
            }
            let threshold = best + best * params.uniqueness_ratio / 100;
            if params.uniqueness_ratio > 0
                && sad
                    .iter()
                    .enumerate()
                    .any(|(j, &v)| j.abs_diff(k) > 1 && v <= threshold)
            {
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
            data[yc * w + xc] = d;
        }
    }
    Ok(DisparityMap {
        width: w,
        height: h,
        data,
    })
}
