//! The matching cost of OpenCV's SGBM family: per colour channel, the Birchfield–Tomasi (sampling-
//! insensitive) dissimilarity of the horizontal Sobel clipped to ±cap, plus a quarter of that of the raw
//! intensities; the per-pixel costs are summed over a square block.

use image::RgbImage;

use crate::Window;

/// x-Sobel of each channel, clipped to [−cap, cap] and shifted by cap (so 0..=2·cap), replicated borders.
pub fn prefilter(image: &RgbImage, cap: i32) -> Vec<[u8; 3]> {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let raw = image.as_raw();
    let px = |x: usize, y: usize, c: usize| raw[(y * w + x) * 3 + c] as i32;
    let mut out = vec![[0u8; 3]; w * h];
    for y in 0..h {
        let (ym, yp) = (y.saturating_sub(1), (y + 1).min(h - 1));
        for x in 0..w {
            let (xm, xp) = (x.saturating_sub(1), (x + 1).min(w - 1));
            for (c, v) in out[y * w + x].iter_mut().enumerate() {
                let sobel = (px(xp, ym, c) + 2 * px(xp, y, c) + px(xp, yp, c))
                    - (px(xm, ym, c) + 2 * px(xm, y, c) + px(xm, yp, c));
                *v = (sobel.clamp(-cap, cap) + cap) as u8;
            }
        }
    }
    out
}

/// Cost of a disparity whose right pixel falls outside the image.
pub fn outside_cost(cap: i32) -> u16 {
    (3 * 2 * cap + 3 * 255 / 4) as u16
}

/// The raw pixels, in the layout `cost_volume` takes.
pub fn raw(image: &RgbImage) -> Vec<[u8; 3]> {
    image.pixels().map(|p| p.0).collect()
}

/// Birchfield–Tomasi inputs of one image row, per channel (0–2 prefiltered, 3–5 raw): the value and the
/// minimum and maximum over its half-sample neighbourhood, structure-of-arrays for vector loops.
struct RowSpans {
    value: [Vec<i16>; 6],
    low: [Vec<i16>; 6],
    high: [Vec<i16>; 6],
}

impl RowSpans {
    /// `reversed` stores the row right-to-left, so that walking disparities up walks memory forwards.
    fn new(filtered: &[[u8; 3]], raw: &[[u8; 3]], reversed: bool) -> Self {
        let w = filtered.len();
        let mut spans = RowSpans {
            value: Default::default(),
            low: Default::default(),
            high: Default::default(),
        };
        for ch in 0..6 {
            let src = |x: usize| if ch < 3 { filtered[x][ch] } else { raw[x][ch - 3] } as i16;
            let (mut v, mut lo, mut hi) = (
                Vec::with_capacity(w),
                Vec::with_capacity(w),
                Vec::with_capacity(w),
            );
            for i in 0..w {
                let x = if reversed { w - 1 - i } else { i };
                let c = src(x);
                let a = (c + src(x.saturating_sub(1))) / 2;
                let b = (c + src((x + 1).min(w - 1))) / 2;
                v.push(c);
                lo.push(c.min(a).min(b));
                hi.push(c.max(a).max(b));
            }
            (spans.value[ch], spans.low[ch], spans.high[ch]) = (v, lo, hi);
        }
        spans
    }
}

/// The per-pixel costs of row `y`, summed horizontally over the block: `w·D` values.
#[allow(clippy::too_many_arguments)]
fn block_row(
    left: &[[u8; 3]],
    right: &[[u8; 3]],
    left_raw: &[[u8; 3]],
    right_raw: &[[u8; 3]],
    w: usize,
    y: usize,
    window: Window,
    block: usize,
    outside: u16,
) -> Vec<u16> {
    let nd = window.num_disparities;
    let row = y * w..(y + 1) * w;
    let l = RowSpans::new(&left[row.clone()], &left_raw[row.clone()], false);
    let r = RowSpans::new(&right[row.clone()], &right_raw[row], true);
    let mut pixel = vec![0u16; w * nd];
    for x in 0..w {
        // Disparities whose right pixel x − min − k lies inside the image: k in [k_lo, k_hi).
        let base = x as i64 - window.min_disparity as i64;
        let k_lo = (base - (w as i64 - 1)).clamp(0, nd as i64) as usize;
        let k_hi = (base + 1).clamp(k_lo as i64, nd as i64) as usize;
        let cell = &mut pixel[x * nd..(x + 1) * nd];
        cell[..k_lo].fill(outside);
        cell[k_hi..].fill(outside);
        if k_lo == k_hi {
            continue;
        }
        // In the reversed right row, right pixel base − k sits at index (w − 1 − base) + k.
        let start = (w as i64 - 1 - base) as usize + k_lo;
        let len = k_hi - k_lo;
        for ch in 0..6 {
            let (lv, llo, lhi) = (l.value[ch][x], l.low[ch][x], l.high[ch][x]);
            let shift = if ch < 3 { 0 } else { 2 };
            let rv = &r.value[ch][start..start + len];
            let rlo = &r.low[ch][start..start + len];
            let rhi = &r.high[ch][start..start + len];
            for (((c, &v), &lo), &hi) in cell[k_lo..k_hi].iter_mut().zip(rv).zip(rlo).zip(rhi) {
                let d1 = 0.max(lv - hi).max(lo - lv);
                let d2 = 0.max(v - lhi).max(llo - v);
                *c += (d1.min(d2) >> shift) as u16;
            }
        }
    }
    if block <= 1 {
        return pixel;
    }
    let half = (block / 2) as i64;
    let mut summed = vec![0u16; w * nd];
    for x in 0..w {
        let out = &mut summed[x * nd..(x + 1) * nd];
        for dx in -half..=half {
            let xs = (x as i64 + dx).clamp(0, w as i64 - 1) as usize;
            for (o, s) in out.iter_mut().zip(&pixel[xs * nd..(xs + 1) * nd]) {
                *o += *s;
            }
        }
    }
    summed
}

/// The block-summed cost volume, layout `[(y·w + x)·D + k]` for disparity `min + k`, from the
/// prefiltered (`left`, `right`) and raw (`left_raw`, `right_raw`) images. Rows are made one at a time
/// and summed vertically from a window of `block` rows, so only the output volume is large.
#[allow(clippy::too_many_arguments)]
pub fn cost_volume(
    left: &[[u8; 3]],
    right: &[[u8; 3]],
    left_raw: &[[u8; 3]],
    right_raw: &[[u8; 3]],
    w: usize,
    h: usize,
    window: Window,
    block: usize,
    cap: i32,
) -> Vec<u16> {
    let nd = window.num_disparities;
    let outside = outside_cost(cap);
    let half = (block.max(1) / 2) as i64;
    let make = |y: usize| block_row(left, right, left_raw, right_raw, w, y, window, block, outside);
    let mut rows: std::collections::BTreeMap<usize, Vec<u16>> = std::collections::BTreeMap::new();
    let mut volume = vec![0u16; w * h * nd];
    for y in 0..h {
        let out = &mut volume[y * w * nd..(y + 1) * w * nd];
        for dy in -half..=half {
            let ys = (y as i64 + dy).clamp(0, h as i64 - 1) as usize;
            let src = rows.entry(ys).or_insert_with(|| make(ys));
            for (o, s) in out.iter_mut().zip(src.iter()) {
                *o += *s;
            }
        }
        // Rows above the window are not needed again.
        let keep_from = (y as i64 + 1 - half).max(0) as usize;
        rows.retain(|&k, _| k >= keep_from);
    }
    volume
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
        let (pl, pr) = (prefilter(&left, 127), prefilter(&right, 127));
        let window = Window {
            min_disparity: 0,
            num_disparities: 8,
        };
        let volume = cost_volume(&pl, &pr, &raw(&left), &raw(&right), w, h, window, 3, 127);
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
        assert_eq!(
            at(1, 5),
            9 * outside_cost(127),
            "right pixels outside the image, over the 3×3 block"
        );
    }
}
