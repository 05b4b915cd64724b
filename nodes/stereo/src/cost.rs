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

/// The block-summed cost volume, layout `[(y·w + x)·D + k]` for disparity `min + k`, from the
/// prefiltered (`left`, `right`) and raw (`left_raw`, `right_raw`) images.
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
    // Birchfield–Tomasi per pixel: half-sample minima and maxima of each row, per channel.
    let span = |row: &[[u8; 3]], x: usize, c: usize| {
        let v = row[x][c] as i32;
        let a = (v + row[x.saturating_sub(1)][c] as i32) / 2;
        let b = (v + row[(x + 1).min(w - 1)][c] as i32) / 2;
        (v, v.min(a).min(b), v.max(a).max(b))
    };
    let mut pixel = vec![0u16; w * h * nd];
    for y in 0..h {
        let spans = |row: &[[u8; 3]], x: usize| [span(row, x, 0), span(row, x, 1), span(row, x, 2)];
        let row = y * w..(y + 1) * w;
        let (lrow, rrow) = (&left[row.clone()], &right[row.clone()]);
        let (lraw, rraw) = (&left_raw[row.clone()], &right_raw[row]);
        // Channels 0–2: prefiltered; 3–5: raw, weighted ¼ as OpenCV does.
        let rspans: Vec<[(i32, i32, i32); 6]> = (0..w)
            .map(|x| {
                let (a, b) = (spans(rrow, x), spans(rraw, x));
                [a[0], a[1], a[2], b[0], b[1], b[2]]
            })
            .collect();
        for x in 0..w {
            let (a, b) = (spans(lrow, x), spans(lraw, x));
            let l = [a[0], a[1], a[2], b[0], b[1], b[2]];
            let cell = &mut pixel[(y * w + x) * nd..(y * w + x + 1) * nd];
            // Disparities whose right pixel x − min − k lies inside the image: k in [k_lo, k_hi).
            let base = x as i64 - window.min_disparity as i64;
            let k_lo = (base - (w as i64 - 1)).clamp(0, nd as i64) as usize;
            let k_hi = (base + 1).clamp(0, nd as i64) as usize;
            cell[..k_lo].fill(outside);
            cell[k_hi.max(k_lo)..].fill(outside);
            for (k, c) in cell.iter_mut().enumerate().take(k_hi).skip(k_lo) {
                let r = &rspans[(base - k as i64) as usize];
                let mut sum = 0i32;
                for (ch, (&(lv, lmin, lmax), &(rv, rmin, rmax))) in l.iter().zip(r.iter()).enumerate() {
                    let d1 = 0.max(lv - rmax).max(rmin - lv);
                    let d2 = 0.max(rv - lmax).max(lmin - rv);
                    sum += d1.min(d2) >> if ch < 3 { 0 } else { 2 };
                }
                *c = sum as u16;
            }
        }
    }
    if block <= 1 {
        return pixel;
    }
    // Box sum over the block: horizontally, then vertically (borders replicate).
    let r = (block / 2) as i64;
    let mut horizontal = vec![0u16; w * h * nd];
    for y in 0..h {
        for x in 0..w {
            let out = &mut horizontal[(y * w + x) * nd..(y * w + x + 1) * nd];
            for dx in -r..=r {
                let xs = (x as i64 + dx).clamp(0, w as i64 - 1) as usize;
                let src = &pixel[(y * w + xs) * nd..(y * w + xs + 1) * nd];
                for (o, s) in out.iter_mut().zip(src) {
                    *o += *s;
                }
            }
        }
    }
    let mut summed = vec![0u16; w * h * nd];
    for y in 0..h {
        for dy in -r..=r {
            let ys = (y as i64 + dy).clamp(0, h as i64 - 1) as usize;
            let (dst, src) = (
                &mut summed[y * w * nd..(y + 1) * w * nd],
                &horizontal[ys * w * nd..(ys + 1) * w * nd],
            );
            for (o, s) in dst.iter_mut().zip(src) {
                *o += *s;
            }
        }
    }
    summed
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
