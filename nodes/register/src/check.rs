//! The tile check (#19): per tile of ZED-left, the image shift and the disparity offset that best align
//! the registered disparity with the stereo disparity of the same frame; their mean shift is an error in
//! ZED-left pixels. Its ±24 px search makes it [`crate::align`]'s coarse stage.
//!
//! Why this signal: a wrong depth-camera pose moves every registered point across the image by a
//! smooth field (a rotation shifts it nearly uniformly, a translation by parallax, a roll rotates it),
//! and the plants' depth edges pin that field down wherever stereo sees them; stereo's own errors are
//! sparse outliers, which a truncated cost and a median offset ignore. Tiles keep the field's
//! variation (roll, scale) from averaging out. Only pixels beside stereo's depth edges are compared: on
//! a smooth surface a shift along its slope is matched by a disparity offset (ground-only tiles gave
//! 20 px for a right calibration before this). Measured on the simulator (tomato and pumpkin, 16
//! perturbations up to 0.5° and 5 mm, two of them none, `tests/check_against_truth.rs`), against stereo's matches that
//! pass the photometric check: rank correlation 0.976 with the true error, within a factor of 1.7 of
//! it above 1 px, and 0.0 / 0.6 px for the true transform (raw SGM's fattened edges: 1–2 px).

/// How the shift is searched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckParams {
    /// Largest shift tried (px) in x and y.
    pub reach: i32,
    /// Tiles across and down.
    pub tiles: (usize, usize),
    /// Every `stride`-th pixel of every `stride`-th row is compared.
    pub stride: usize,
    /// A tile needs this many pixels where both disparities are valid.
    pub min_pixels: usize,
    /// Disparity residuals (px) beyond this count as this much (stereo's outliers, occlusions).
    pub truncation: f32,
    /// Pixels compared lie within `edge_reach` px of a disparity step over `edge_step` px.
    pub edge_reach: usize,
    pub edge_step: f32,
}

impl Default for CheckParams {
    fn default() -> Self {
        CheckParams {
            reach: 24,
            tiles: (3, 3),
            stride: 2,
            min_pixels: 200,
            truncation: 2.0,
            edge_reach: 3,
            edge_step: 3.0,
        }
    }
}

/// One tile's best alignment: the registered disparity at (x + dx, y + dy) plus `dd` is the stereo
/// disparity at (x, y).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TileShift {
    pub dx: f32,
    pub dy: f32,
    pub dd: f32,
    /// Mean truncated residual at the best shift (px).
    pub cost: f32,
    pub pixels: usize,
    /// The tile: ZED-left columns `x.0..x.1`, rows `y.0..y.1`.
    pub x: (usize, usize),
    pub y: (usize, usize),
}

/// The measured registration error.
#[derive(Debug, Clone, PartialEq)]
pub struct Misalignment {
    /// Mean over the tiles of |(dx, dy)| (ZED-left px), weighted by their pixels beside depth edges.
    pub error_px: f64,
    pub tiles: Vec<TileShift>,
}

/// Measures how far `registered` lies from `stereo` (both w×h disparities, NaN invalid); None when no
/// tile has enough pixels both cover.
pub fn misalignment(
    registered: &[f32],
    stereo: &[f32],
    w: usize,
    h: usize,
    params: &CheckParams,
) -> Option<Misalignment> {
    assert_eq!(
        (registered.len(), stereo.len()),
        (w * h, w * h),
        "two w×h disparities"
    );
    let (tx, ty) = params.tiles;
    let tiles: Vec<TileShift> = (0..ty)
        .flat_map(|j| (0..tx).map(move |i| (i, j)))
        .filter_map(|(i, j)| {
            let (x0, x1) = (i * w / tx, (i + 1) * w / tx);
            let (y0, y1) = (j * h / ty, (j + 1) * h / ty);
            let pixels: Vec<(i32, i32, f32)> = (y0..y1)
                .step_by(params.stride)
                .flat_map(|y| (x0..x1).step_by(params.stride).map(move |x| (x, y)))
                .filter_map(|(x, y)| {
                    let d = stereo[y * w + x];
                    (d.is_finite() && near_depth_edge(stereo, w, h, x, y, params))
                        .then_some((x as i32, y as i32, d))
                })
                .collect();
            (pixels.len() >= params.min_pixels)
                .then(|| align_tile(registered, w, h, &pixels, ((x0, x1), (y0, y1)), params))
                .flatten()
        })
        .collect();
    if tiles.is_empty() {
        return None;
    }
    let weight: f64 = tiles.iter().map(|t| t.pixels as f64).sum();
    let error_px = tiles
        .iter()
        .map(|t| (t.dx as f64).hypot(t.dy as f64) * t.pixels as f64)
        .sum::<f64>()
        / weight;
    Some(Misalignment { error_px, tiles })
}

/// Whether stereo sees a depth edge at (x, y): the disparity `edge_reach` px away along the row or the
/// column is more than `edge_step` px off (a stem thinner than that may be stepped over). Only such pixels are compared: on a smooth surface a shift along its
/// slope is matched by a disparity offset, so smooth tiles would give any shift.
fn near_depth_edge(stereo: &[f32], w: usize, h: usize, x: usize, y: usize, params: &CheckParams) -> bool {
    let d = stereo[y * w + x];
    let r = params.edge_reach;
    let probes = [
        (x.checked_sub(r), Some(y)),
        ((x + r < w).then_some(x + r), Some(y)),
        (Some(x), y.checked_sub(r)),
        (Some(x), (y + r < h).then_some(y + r)),
    ];
    probes.into_iter().any(|p| match p {
        (Some(px), Some(py)) => (stereo[py * w + px] - d).abs() > params.edge_step,
        _ => false,
    })
}

/// The cost and offset of one shift: residuals registered(x + sx, y + sy) − stereo(x, y) (bilinear
/// between pixels, where all four are valid), offset their median, cost the mean of |residual −
/// offset| truncated over the pixels whose sample lies in the image (one the registered map has no
/// disparity for costs the truncation).
fn shift_cost(
    registered: &[f32],
    w: usize,
    h: usize,
    pixels: &[(i32, i32, f32)],
    (sx, sy): (f32, f32),
    truncation: f32,
    residuals: &mut Vec<f32>,
) -> Option<(f32, f32)> {
    residuals.clear();
    let (ix, iy) = (sx.floor() as i32, sy.floor() as i32);
    let (fx, fy) = (sx - ix as f32, sy - iy as f32);
    // Columns and rows the sample reads: one where the shift is whole.
    let (nx, ny) = (1 + (fx > 0.0) as i32, 1 + (fy > 0.0) as i32);
    let mut inside = 0usize;
    for &(x, y, d) in pixels {
        let (xx, yy) = (x + ix, y + iy);
        if xx < 0 || yy < 0 || xx + nx > w as i32 || yy + ny > h as i32 {
            continue;
        }
        inside += 1;
        let k = yy as usize * w + xx as usize;
        let at = |dx: usize, dy: usize| registered[k + dy * w + dx];
        let row = |dy: usize| {
            if nx == 2 {
                at(0, dy) * (1.0 - fx) + at(1, dy) * fx
            } else {
                at(0, dy)
            }
        };
        let r = if ny == 2 {
            row(0) * (1.0 - fy) + row(1) * fy
        } else {
            row(0)
        };
        if r.is_finite() {
            residuals.push(r - d);
        }
    }
    if inside == 0 || residuals.len() < inside / 4 {
        return None;
    }
    let covered = residuals.len();
    let mid = covered / 2;
    let offset = *residuals.select_nth_unstable_by(mid, f32::total_cmp).1;
    let sum: f32 = residuals.iter().map(|r| (r - offset).abs().min(truncation)).sum();
    let missing = (inside - covered) as f32 * truncation;
    Some(((sum + missing) / inside as f32, offset))
}

/// The best shift of one tile (columns `x`, rows `y`; its compared `pixels`): a search every 2 px over
/// ±reach, then every pixel around the best, then every quarter pixel within one pixel of that.
fn align_tile(
    registered: &[f32],
    w: usize,
    h: usize,
    pixels: &[(i32, i32, f32)],
    (x, y): ((usize, usize), (usize, usize)),
    params: &CheckParams,
) -> Option<TileShift> {
    let mut residuals = Vec::with_capacity(pixels.len());
    let mut best: Option<((f32, f32), f32, f32)> = None;
    let mut consider = |s: (f32, f32), best: &mut Option<((f32, f32), f32, f32)>| {
        if let Some((c, o)) = shift_cost(registered, w, h, pixels, s, params.truncation, &mut residuals) {
            if best.is_none_or(|(_, bc, _)| c < bc) {
                *best = Some((s, c, o));
            }
        }
    };
    let r = params.reach;
    for sy in (-r..=r).step_by(2) {
        for sx in (-r..=r).step_by(2) {
            consider((sx as f32, sy as f32), &mut best);
        }
    }
    for (step, count) in [(1.0f32, 1i32), (0.25, 4)] {
        let ((bx, by), _, _) = best?;
        for j in -count..=count {
            for i in -count..=count {
                if (i, j) != (0, 0) {
                    consider((bx + i as f32 * step, by + j as f32 * step), &mut best);
                }
            }
        }
    }
    let ((dx, dy), cost, offset) = best?;
    Some(TileShift {
        dx,
        dy,
        dd: -offset,
        cost,
        pixels: pixels.len(),
        x,
        y,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A slanted ground with raised square plateaus (plants) whose sides ramp over 3 px (as rendered
    /// edges do, so that a shift between pixels is a shift of the map): d = 100 + x/20 + 30 on top.
    fn scene(w: usize, h: usize, shift: (f32, f32)) -> Vec<f32> {
        // 0 outside a square, 1 on its top: the ramps along one axis.
        let ramp = |t: f32| {
            let m = t.rem_euclid(40.0);
            ((m - 8.0).min(40.0 - m) / 3.0).clamp(0.0, 1.0)
        };
        (0..w * h)
            .map(|k| {
                let (x, y) = ((k % w) as f32 - shift.0, (k / w) as f32 - shift.1);
                let chosen = ((x / 40.0).floor() as i32 + (y / 40.0).floor() as i32).rem_euclid(3) == 0;
                let raised = if chosen { ramp(x) * ramp(y) } else { 0.0 };
                100.0 + x / 20.0 + 30.0 * raised
            })
            .collect()
    }

    #[test]
    fn finds_the_shift_between_two_maps_and_zero_when_they_agree() {
        let (w, h) = (300, 240);
        let stereo = scene(w, h, (0.0, 0.0));
        let same = misalignment(&stereo, &stereo, w, h, &CheckParams::default()).unwrap();
        assert!(same.error_px < 0.05, "{same:?}");
        // The registered map drawn 5.25 px right and 2.75 px up of where stereo sees the scene.
        let moved = scene(w, h, (5.25, -2.75));
        let m = misalignment(&moved, &stereo, w, h, &CheckParams::default()).unwrap();
        for t in &m.tiles {
            assert!((t.dx - 5.25).abs() < 0.1 && (t.dy + 2.75).abs() < 0.1, "{t:?}");
        }
        let expected = 5.25f64.hypot(2.75);
        assert!(
            (m.error_px - expected).abs() < 0.1,
            "{} vs {expected}",
            m.error_px
        );
        // Nothing to compare: no estimate.
        let empty = vec![f32::NAN; w * h];
        assert!(misalignment(&moved, &empty, w, h, &CheckParams::default()).is_none());
    }
}
