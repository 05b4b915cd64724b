//! Dense disparity from a matched map: what matching rejected is filled without inventing surfaces —
//! holes between two sides of one surface interpolated, occlusions filled from the background (far)
//! side, never across a depth edge — then filled pixels refined by a colour-guided weighted median of
//! their neighbours; each pixel keeps its [`Source`], so users can keep only the matched ones.

use image::RgbImage;

use crate::DisparityMap;

/// Where a pixel's disparity came from (the values of the published mono8 source image).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Source {
    /// No disparity.
    None = 0,
    /// Found by matching.
    Matched = 1,
    /// Filled from the background side of an occlusion (a far surface hidden from the right camera).
    Occlusion = 2,
    /// Interpolated between matched pixels of one surface (weak texture, rejected matches).
    Interpolated = 3,
}

/// How holes are filled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DenseParams {
    /// Two sides of a hole closer than this (px) are one surface: interpolated between; farther apart
    /// they are a depth edge: filled from the far side.
    pub edge_step: f32,
    /// Matched pixels of the background side used for its slope (0: constant fill).
    pub slope_pixels: usize,
    /// Half size of the colour-guided median window over filled pixels (0: none).
    pub refine_radius: usize,
    /// Colour distance (0–255 per channel, Euclidean) at which a neighbour's weight falls to e^-½.
    pub colour_sigma: f32,
}

impl Default for DenseParams {
    fn default() -> Self {
        DenseParams {
            edge_step: 2.0,
            slope_pixels: 8,
            refine_radius: 2,
            colour_sigma: 14.0,
        }
    }
}

/// A dense disparity map and each pixel's [`Source`] (row-major, as the map).
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    pub map: DisparityMap,
    pub source: Vec<u8>,
}

/// Fills the invalid pixels of `matched` (NaN) guided by the left image. Rows are independent: a hole
/// is a run of invalid pixels; with matched pixels on both sides that differ by less than
/// `edge_step` it is interpolated; at a depth edge it splits where its colours turn from one side's
/// to the other's, and each part continues its side along that side's slope (the far part — the
/// occlusion — capped behind the near side); at the image border it continues the one side. Then
/// every filled pixel takes the colour-weighted median of the matched and filled pixels around it —
/// for occlusions only of those no nearer than itself.
pub fn fill(matched: &DisparityMap, left: &RgbImage, params: &DenseParams) -> Dense {
    let (w, h) = (matched.width, matched.height);
    assert_eq!(
        (left.width() as usize, left.height() as usize),
        (w, h),
        "the guide image has the map's size"
    );
    let mut data = matched.data.clone();
    let mut source: Vec<u8> = matched
        .data
        .iter()
        .map(|d| if d.is_finite() { Source::Matched } else { Source::None } as u8)
        .collect();
    let pixels = left.as_raw();
    for y in 0..h {
        let row = y * w..(y + 1) * w;
        let guide = &pixels[3 * row.start..3 * row.end];
        fill_row(&mut data[row.clone()], &mut source[row], guide, params);
    }
    if params.refine_radius > 0 {
        data = refine(&data, &source, left, w, h, params);
    }
    Dense {
        map: DisparityMap {
            width: w,
            height: h,
            data,
        },
        source,
    }
}

/// One row's holes (`guide`: the row's RGB bytes).
fn fill_row(row: &mut [f32], source: &mut [u8], guide: &[u8], params: &DenseParams) {
    let w = row.len();
    let mut x = 0;
    while x < w {
        if row[x].is_finite() {
            x += 1;
            continue;
        }
        let start = x;
        while x < w && !row[x].is_finite() {
            x += 1;
        }
        let end = x; // the hole is start..end
        let left = start.checked_sub(1).map(|i| row[i]);
        let right = (end < w).then(|| row[end]);
        match (left, right) {
            (Some(a), Some(b)) if (a - b).abs() < params.edge_step => {
                let n = (end - start + 1) as f32;
                for (i, x) in (start..end).enumerate() {
                    let t = (i + 1) as f32 / n;
                    row[x] = a + (b - a) * t;
                    source[x] = Source::Interpolated as u8;
                }
            }
            (None, None) => {}
            (Some(a), Some(b)) => {
                // A depth edge: the left-right check rejected the occluded far surface and the near
                // surface's border. The split is where the hole's colours turn from one side's to the
                // other's; each part continues its own side.
                let split = colour_split(guide, start, end);
                let (from_left, from_right) = if a < b {
                    (Side::far(start - 1, -1, b), Side::near(end, 1))
                } else {
                    (Side::near(start - 1, -1), Side::far(end, 1, a))
                };
                extend(row, source, start..split, from_left, params);
                extend(row, source, split..end, from_right, params);
            }
            // The border: what the right camera cannot see continues the one side there is.
            (Some(_), None) => extend(row, source, start..end, Side::border(start - 1, -1), params),
            (None, Some(_)) => extend(row, source, start..end, Side::border(end, 1), params),
        }
    }
}

/// The matched side a part of a hole continues: its last pixel `anchor` (the side lies `dir` steps
/// away from the hole), and for a far surface the near side's disparity it must stay behind.
#[derive(Debug, Clone, Copy)]
struct Side {
    anchor: usize,
    dir: i64,
    behind: Option<f32>,
    source: Source,
}

impl Side {
    fn far(anchor: usize, dir: i64, near: f32) -> Self {
        Side {
            anchor,
            dir,
            behind: Some(near),
            source: Source::Occlusion,
        }
    }
    fn near(anchor: usize, dir: i64) -> Self {
        Side {
            anchor,
            dir,
            behind: None,
            source: Source::Interpolated,
        }
    }
    fn border(anchor: usize, dir: i64) -> Self {
        Side {
            anchor,
            dir,
            behind: None,
            source: Source::Occlusion,
        }
    }
}

/// Fills `span` continuing `side` along its slope (a far surface capped behind the near one).
fn extend(
    row: &mut [f32],
    source: &mut [u8],
    span: std::ops::Range<usize>,
    side: Side,
    params: &DenseParams,
) {
    let step = slope(row, source, side.anchor, side.dir, params.slope_pixels);
    let base = row[side.anchor];
    for x in span {
        let mut d = base + step * (x as f32 - side.anchor as f32);
        if let Some(near) = side.behind {
            d = d.min(near - params.edge_step * 0.5);
        }
        row[x] = d.max(0.0);
        source[x] = side.source as u8;
    }
}

/// Where a depth-edge hole `start..end` splits between its left and right sides: the position that
/// best separates the pixels like the left side's colour from those like the right side's (up to
/// four pixels of each side), a least-cost split over the run.
fn colour_split(guide: &[u8], start: usize, end: usize) -> usize {
    let w = guide.len() / 3;
    let colour = |x: usize| {
        let p = &guide[3 * x..3 * x + 3];
        [p[0] as f32, p[1] as f32, p[2] as f32]
    };
    let mean = |xs: &mut dyn Iterator<Item = usize>| {
        let (mut sum, mut n) = ([0.0f32; 3], 0.0f32);
        for x in xs {
            let c = colour(x);
            for i in 0..3 {
                sum[i] += c[i];
            }
            n += 1.0;
        }
        sum.map(|v| v / n.max(1.0))
    };
    let (l, r) = (
        mean(&mut (start.saturating_sub(4)..start)),
        mean(&mut (end..(end + 4).min(w))),
    );
    let dist = |c: [f32; 3], m: [f32; 3]| (0..3).map(|i| (c[i] - m[i]).powi(2)).sum::<f32>().sqrt();
    // cost(s) = Σ_{x<s} d(x, left) + Σ_{x≥s} d(x, right); s from start to end.
    let mut cost: f32 = (start..end).map(|x| dist(colour(x), r)).sum();
    let (mut best, mut best_cost) = (start, cost);
    for x in start..end {
        let c = colour(x);
        cost += dist(c, l) - dist(c, r);
        if cost < best_cost {
            (best, best_cost) = (x + 1, cost);
        }
    }
    best
}

/// The disparity change per pixel towards the hole of the matched pixels behind `anchor` (going
/// `dir` away from the hole): a least-squares line over up to `n` of them, 0 when too few.
fn slope(row: &[f32], source: &[u8], anchor: usize, dir: i64, n: usize) -> f32 {
    let mut points = Vec::with_capacity(n);
    let mut x = anchor as i64;
    while points.len() < n && (0..row.len() as i64).contains(&x) {
        let i = x as usize;
        if source[i] != Source::Matched as u8 {
            break;
        }
        points.push((x as f32 - anchor as f32, row[i]));
        x += dir;
    }
    if points.len() < 4 {
        return 0.0;
    }
    let m = points.len() as f32;
    let (sx, sy) = points.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / m, sy / m);
    let (num, den) = points.iter().fold((0.0, 0.0), |(n, d), (x, y)| {
        (n + (x - mx) * (y - my), d + (x - mx) * (x - mx))
    });
    if den <= 0.0 {
        0.0
    } else {
        num / den
    }
}

/// The colour-guided weighted median over the filled pixels.
fn refine(
    data: &[f32],
    source: &[u8],
    left: &RgbImage,
    w: usize,
    h: usize,
    params: &DenseParams,
) -> Vec<f32> {
    use rayon::prelude::*;
    let r = params.refine_radius as i64;
    let inv = 1.0 / (2.0 * params.colour_sigma * params.colour_sigma);
    // exp(−dist²/2σ²) by table over dist² / 16 (3·255² / 16 + 1 entries).
    let weights: Vec<f32> = (0..=(3 * 255 * 255) / 16 + 1)
        .map(|q| (-((q * 16) as f32) * inv).exp())
        .collect();
    let pixels = left.as_raw();
    let colour = |k: usize| {
        let p = &pixels[3 * k..3 * k + 3];
        [p[0] as i32, p[1] as i32, p[2] as i32]
    };
    let mut out = data.to_vec();
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let mut samples: Vec<(f32, f32)> = Vec::with_capacity(((2 * r + 1) * (2 * r + 1)) as usize);
        for (x, slot) in row.iter_mut().enumerate() {
            let k = y * w + x;
            let kind = source[k];
            if kind != Source::Occlusion as u8 && kind != Source::Interpolated as u8 {
                continue;
            }
            let (own, c) = (data[k], colour(k));
            samples.clear();
            for dy in -r..=r {
                let yy = y as i64 + dy;
                if !(0..h as i64).contains(&yy) {
                    continue;
                }
                for dx in -r..=r {
                    let xx = x as i64 + dx;
                    if !(0..w as i64).contains(&xx) {
                        continue;
                    }
                    let j = yy as usize * w + xx as usize;
                    let d = data[j];
                    if !d.is_finite() || source[j] == Source::None as u8 {
                        continue;
                    }
                    // An occlusion is a far surface: nothing nearer than it may pull it forward.
                    if kind == Source::Occlusion as u8 && d > own + 0.5 {
                        continue;
                    }
                    let q = colour(j);
                    let dist2 = (c[0] - q[0]).pow(2) + (c[1] - q[1]).pow(2) + (c[2] - q[2]).pow(2);
                    samples.push((d, weights[dist2 as usize / 16]));
                }
            }
            if samples.is_empty() {
                continue;
            }
            samples.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
            let half = samples.iter().map(|s| s.1).sum::<f32>() / 2.0;
            let mut acc = 0.0;
            for (d, weight) in &samples {
                acc += weight;
                if acc >= half {
                    *slot = *d;
                    break;
                }
            }
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(width: usize, rows: &[Vec<f32>]) -> DisparityMap {
        DisparityMap {
            width,
            height: rows.len(),
            data: rows.concat(),
        }
    }

    const N: f32 = f32::NAN;

    #[test]
    fn holes_of_one_surface_interpolate_and_occlusions_take_the_far_side() {
        let params = DenseParams {
            refine_radius: 0,
            slope_pixels: 0,
            ..DenseParams::default()
        };
        let rows = vec![
            // One surface: 10 → 11 across the hole.
            vec![10.0, 10.0, N, N, N, 11.0, 11.0],
            // A leaf (40) in front of the ground (10): the hole beside it is ground.
            vec![10.0, 10.0, N, N, 40.0, 40.0, 40.0],
            vec![40.0, 40.0, N, N, N, 10.0, 10.0],
            // The left border: what the right camera cannot see is the row's first surface.
            vec![N, N, 12.0, 12.0, 12.0, 12.0, 12.0],
            vec![N, N, N, N, N, N, N],
        ];
        // The guide: ground brown, leaf green, as the disparities say (40 is the leaf).
        let guide = RgbImage::from_fn(7, 5, |x, y| {
            let leaf = match y {
                1 => x >= 4,
                2 => x <= 1,
                _ => false,
            };
            if leaf {
                image::Rgb([40, 200, 40])
            } else {
                image::Rgb([120, 80, 40])
            }
        });
        let dense = fill(&map(7, &rows), &guide, &params);
        let row = |y: usize| dense.map.data[y * 7..(y + 1) * 7].to_vec();
        assert_eq!(row(0), [10.0, 10.0, 10.25, 10.5, 10.75, 11.0, 11.0]);
        assert_eq!(&dense.source[2..5], [3, 3, 3]);
        assert_eq!(row(1)[2..4], [10.0, 10.0]);
        assert_eq!(row(2)[2..5], [10.0, 10.0, 10.0]);
        assert_eq!(&dense.source[7 + 2..7 + 4], [2, 2]);
        assert_eq!(row(3)[..2], [12.0, 12.0]);
        assert!(row(4).iter().all(|d| d.is_nan()) && dense.source[28..].iter().all(|&s| s == 0));
        // Matched pixels are kept as they are.
        assert_eq!(row(1)[4..], [40.0, 40.0, 40.0]);
        assert_eq!(dense.source[0], Source::Matched as u8);
    }

    #[test]
    fn the_far_side_continues_along_its_slope_and_stays_behind_the_near_one() {
        let params = DenseParams {
            refine_radius: 0,
            ..DenseParams::default()
        };
        // A slanted ground (1 px per column) left of a leaf at 60.
        let ground_then_leaf = |w: u32, leaf_from: u32| {
            RgbImage::from_fn(w, 1, move |x, _| {
                if x >= leaf_from {
                    image::Rgb([40, 200, 40])
                } else {
                    image::Rgb([120, 80, 40])
                }
            })
        };
        let mut row: Vec<f32> = (0..12).map(|x| 20.0 + x as f32).collect();
        row.extend([N, N, N, N]);
        row.extend([60.0; 4]);
        let dense = fill(&map(20, &[row]), &ground_then_leaf(20, 16), &params);
        let filled = &dense.map.data[12..16];
        for (i, d) in filled.iter().enumerate() {
            assert!((d - (32.0 + i as f32)).abs() < 1e-3, "{filled:?}");
        }
        // A slope that would run into the leaf is capped below it.
        let mut row: Vec<f32> = (0..12).map(|x| 40.0 + 2.0 * x as f32).collect();
        row.extend([N; 8]);
        row.extend([70.0; 4]);
        let dense = fill(&map(24, &[row]), &ground_then_leaf(24, 20), &params);
        let filled = &dense.map.data[12..20];
        assert_eq!(filled[..3], [64.0, 66.0, 68.0], "{filled:?}");
        assert!(filled[3..].iter().all(|d| *d == 69.0), "{filled:?}");
    }

    #[test]
    fn a_depth_edge_hole_splits_where_the_colours_turn() {
        let params = DenseParams {
            refine_radius: 0,
            slope_pixels: 0,
            ..DenseParams::default()
        };
        // Ground (10) | hole of 6 | leaf (40); the hole's first 2 pixels look like the ground, the
        // other 4 like the leaf: the leaf's rejected border is given back to the leaf.
        let row = vec![10.0, 10.0, 10.0, 10.0, N, N, N, N, N, N, 40.0, 40.0, 40.0, 40.0];
        let guide = RgbImage::from_fn(14, 1, |x, _| {
            if x >= 6 {
                image::Rgb([40, 200, 40])
            } else {
                image::Rgb([120, 80, 40])
            }
        });
        let dense = fill(&map(14, &[row]), &guide, &params);
        assert_eq!(dense.map.data[4..10], [10.0, 10.0, 40.0, 40.0, 40.0, 40.0]);
        assert_eq!(dense.source[4..10], [2, 2, 3, 3, 3, 3]);
    }

    #[test]
    fn the_colour_guided_median_keeps_occlusions_behind() {
        // Two rows: an occlusion hole whose first row pixel is nearer-coloured; refinement may only
        // use neighbours no nearer than the fill.
        let rows = vec![vec![10.0, N, N, 40.0], vec![10.0, 11.0, 39.0, 40.0]];
        // The hole's pixels look like the ground (left): both are the occluded ground.
        let left = RgbImage::from_fn(4, 2, |x, _| {
            if x < 3 {
                image::Rgb([90, 60, 30])
            } else {
                image::Rgb([30, 200, 40])
            }
        });
        let dense = fill(&map(4, &rows), &left, &DenseParams::default());
        assert_eq!(&dense.source[..4], [1, 2, 2, 1]);
        assert!(
            dense.map.data[1] <= 11.0 && dense.map.data[2] <= 11.0,
            "{:?}",
            dense.map.data
        );
    }
}
