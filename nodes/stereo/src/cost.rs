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
    value: [Vec<u16>; 6],
    low: [Vec<u16>; 6],
    high: [Vec<u16>; 6],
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
            let src = |x: usize| if ch < 3 { filtered[x][ch] } else { raw[x][ch - 3] } as u16;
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

/// The per-pixel costs of row `y` into `pixel` (`w·D` values).
#[inline(always)]
fn pixel_row(inputs: &CostInputs, y: usize, pixel: &mut [u16]) {
    let CostInputs { w, window, .. } = *inputs;
    let nd = window.num_disparities;
    let outside = outside_cost(inputs.cap);
    let row = y * w..(y + 1) * w;
    let l = RowSpans::new(&inputs.left[row.clone()], &inputs.left_raw[row.clone()], false);
    let r = RowSpans::new(&inputs.right[row.clone()], &inputs.right_raw[row], true);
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
            let costs = cell[k_lo..k_hi].iter_mut().zip(rv).zip(rlo).zip(rhi);
            // max(0, a − b) is a saturating difference on unsigned values.
            let bt = |v: u16, lo: u16, hi: u16| {
                let d1 = lv.saturating_sub(hi).max(lo.saturating_sub(lv));
                let d2 = v.saturating_sub(lhi).max(llo.saturating_sub(v));
                d1.min(d2) >> shift
            };
            // The first channel starts the sum, so the cell needs no clearing.
            if ch == 0 {
                for (((c, &v), &lo), &hi) in costs {
                    *c = bt(v, lo, hi);
                }
            } else {
                for (((c, &v), &lo), &hi) in costs {
                    *c += bt(v, lo, hi);
                }
            }
        }
    }
}

/// The per-pixel costs of row `y`, summed horizontally over the block, into `out` (`w·D` values).
#[inline(always)]
fn block_row(inputs: &CostInputs, y: usize, pixel: &mut [u16], out: &mut [u16]) {
    let CostInputs { w, window, block, .. } = *inputs;
    let nd = window.num_disparities;
    if block <= 1 {
        pixel_row(inputs, y, out);
        return;
    }
    pixel_row(inputs, y, pixel);
    let half = (block / 2) as i64;
    for x in 0..w {
        let sources: Vec<&[u16]> = (-half..=half)
            .map(|dx| {
                let xs = (x as i64 + dx).clamp(0, w as i64 - 1) as usize;
                &pixel[xs * nd..(xs + 1) * nd]
            })
            .collect();
        sum_into(&sources, &mut out[x * nd..(x + 1) * nd]);
    }
}

/// `out` = the element-wise sum of `sources` (at least two), in as few passes as it takes.
#[inline(always)]
fn sum_into(sources: &[&[u16]], out: &mut [u16]) {
    for ((o, a), b) in out.iter_mut().zip(sources[0]).zip(sources[1]) {
        *o = a + b;
    }
    for src in &sources[2..] {
        for (o, s) in out.iter_mut().zip(src.iter()) {
            *o += *s;
        }
    }
}

/// What the cost of a pair depends on: the prefiltered (`left`, `right`) and raw images of size `w`×`h`,
/// the disparity window, the block size and the prefilter cap.
pub struct CostInputs<'a> {
    pub left: &'a [[u8; 3]],
    pub right: &'a [[u8; 3]],
    pub left_raw: &'a [[u8; 3]],
    pub right_raw: &'a [[u8; 3]],
    pub w: usize,
    pub h: usize,
    pub window: Window,
    pub block: usize,
    pub cap: i32,
}

crate::simd::multiversion! {
    fn block_row_fast(inputs: &CostInputs, y: usize, pixel: &mut [u16], out: &mut [u16]) {
        block_row(inputs, y, pixel, out)
    }
}

crate::simd::multiversion! {
    fn vertical_sum(sources: &[&[u16]], out: &mut [u16]) {
        if sources.len() == 1 {
            out.copy_from_slice(sources[0]);
        } else {
            sum_into(sources, out);
        }
    }
}

/// Block-summed cost rows, asked for in walking order (down or up the image): each horizontally summed
/// row is made once and kept while the block still needs it, so memory is a block of rows.
pub struct CostStream<'a> {
    inputs: &'a CostInputs<'a>,
    /// Horizontally summed rows and the row each holds (`usize::MAX`: none yet).
    ring: Vec<(usize, Vec<u16>)>,
    pixel: Vec<u16>,
}

impl<'a> CostStream<'a> {
    pub fn new(inputs: &'a CostInputs<'a>) -> Self {
        let stride = inputs.w * inputs.window.num_disparities;
        CostStream {
            inputs,
            ring: (0..inputs.block.max(1))
                .map(|_| (usize::MAX, vec![0u16; stride]))
                .collect(),
            pixel: vec![0u16; stride],
        }
    }

    pub fn width(&self) -> usize {
        self.inputs.w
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
            block_row_fast(self.inputs, ys, &mut self.pixel, &mut slot.1);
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
        vertical_sum(&sources, out);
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
        let (pl, pr) = (prefilter(&left, 127), prefilter(&right, 127));
        let window = Window {
            min_disparity: 0,
            num_disparities: 8,
        };
        let (rl, rr) = (raw(&left), raw(&right));
        let inputs = CostInputs {
            left: &pl,
            right: &pr,
            left_raw: &rl,
            right_raw: &rr,
            w,
            h,
            window,
            block: 3,
            cap: 127,
        };
        let mut volume = vec![0u16; w * h * 8];
        let mut stream = CostStream::new(&inputs);
        for (y, row) in volume.chunks_exact_mut(w * 8).enumerate() {
            stream.row(y, row);
        }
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
