//! Chessboard inner corners in a grey image, to sub-pixel, for the paper's corner-based registration
//! error (Sec. IV-C): saddle points of the smoothed image, the lattice of them that is the board, refined
//! by gradient orthogonality (the principle of OpenCV's `cornerSubPix`); pixel centres at integers.

use std::collections::{HashMap, VecDeque};

/// A board's inner-corner grid, rows × columns (the paper's: 8 × 11), written `8x11`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pattern {
    pub rows: usize,
    pub cols: usize,
}

impl std::str::FromStr for Pattern {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let parse = |s: &str| s.trim().parse::<usize>().ok().filter(|n| (2..=100).contains(n));
        match text.split_once(['x', '×']) {
            Some((r, c)) => match (parse(r), parse(c)) {
                (Some(rows), Some(cols)) => Ok(Pattern { rows, cols }),
                _ => Err(format!(
                    "board '{text}': expected ROWSxCOLS inner corners, each 2 to 100 (e.g. 8x11)"
                )),
            },
            None => Err(format!(
                "board '{text}': expected ROWSxCOLS inner corners (e.g. 8x11)"
            )),
        }
    }
}

impl std::fmt::Display for Pattern {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}", self.rows, self.cols)
    }
}

/// Why no board was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoardError {
    #[error("grey image of {width}×{height} has {len} values")]
    Size { width: usize, height: usize, len: usize },
    /// `rows` ≤ `cols`: the lattice's extent, the smaller count first.
    #[error("no {pattern} chessboard: {candidates} saddle points, the largest lattice of them {rows}×{cols} with {corners} corners")]
    NotFound {
        pattern: Pattern,
        candidates: usize,
        rows: usize,
        cols: usize,
        corners: usize,
    },
}

/// A grey image (any scale), row-major.
#[derive(Debug, Clone, Copy)]
pub struct Grey<'a> {
    pub width: usize,
    pub height: usize,
    pub data: &'a [f32],
}

impl Grey<'_> {
    fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }
}

/// Smoothing of the saddle response (px): well below any square the board shows, above the sensor's
/// pixel noise.
const SIGMA: f64 = 2.0;
/// Smoothing before the sub-pixel step (px): the gradients of a pixel-sharp edge, taken by differences,
/// weigh its two sides unequally (0.1 px off); of a smoothed edge they are symmetric about it.
const REFINE_SIGMA: f64 = 1.0;
/// A saddle point is a candidate when its response reaches this share of the strongest: an outer
/// corner of the board (one dark quadrant on white) responds with 1/16 of an inner one.
const RELATIVE_RESPONSE: f32 = 0.2;
/// Radius (px) of the ring around a saddle that must cross its mean four times (dark, light, dark,
/// light) for an inner corner: an outer corner of the board crosses it twice.
const RING: f64 = 5.0;
/// A lattice neighbour must lie within this share of the step from where the last step predicts it.
const STEP_TOLERANCE: f64 = 0.3;

/// The inner corners of `pattern` in `image`, row by row, each row left to right in the image and rows
/// top to bottom (as both cameras of a rig see the board the same way up, their lists correspond).
pub fn detect(image: Grey, pattern: Pattern) -> Result<Vec<[f64; 2]>, BoardError> {
    let Grey { width, height, data } = image;
    if width.checked_mul(height) != Some(data.len()) {
        return Err(BoardError::Size {
            width,
            height,
            len: data.len(),
        });
    }
    let candidates = saddle_points(image);
    let mut best: Option<Lattice> = None;
    // Seeds: the strongest saddles first; the board's corners are among them.
    for seed in 0..candidates.len().min(40) {
        let Some(lattice) = grow_lattice(&candidates, seed) else {
            continue;
        };
        if let Some(corners) = lattice.as_board(&candidates, pattern) {
            let spacing = lattice.spacing(&candidates);
            let radius = (spacing * 0.35).clamp(3.0, 20.0);
            let smooth = blur(image, REFINE_SIGMA);
            let smooth = Grey {
                data: &smooth,
                ..image
            };
            return Ok(corners
                .into_iter()
                .map(|c| refine_corner(smooth, c, radius))
                .collect());
        }
        if best.as_ref().is_none_or(|b| lattice.cells.len() > b.cells.len()) {
            best = Some(lattice);
        }
    }
    let (rows, cols, corners) = best.map_or((0, 0, 0), |b| {
        let (r, c) = b.extent();
        (r.min(c), r.max(c), b.cells.len())
    });
    Err(BoardError::NotFound {
        pattern,
        candidates: candidates.len(),
        rows,
        cols,
        corners,
    })
}

/// Separable Gaussian blur with σ = `sigma`, edges clamped.
fn blur(image: Grey, sigma: f64) -> Vec<f32> {
    let radius = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f32> = (-radius..=radius)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let total: f32 = kernel.iter().sum();
    let kernel: Vec<f32> = kernel.iter().map(|k| k / total).collect();
    let (w, h) = (image.width, image.height);
    let rows = convolve(image.data, w, h, &kernel, true);
    convolve(&rows, w, h, &kernel, false)
}

/// `data` (w×h) convolved with the odd-length `kernel` along its rows (`along_rows`) or columns,
/// edges clamped.
fn convolve(data: &[f32], w: usize, h: usize, kernel: &[f32], along_rows: bool) -> Vec<f32> {
    let radius = (kernel.len() / 2) as isize;
    let mut out = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let (at, n) = if along_rows { (x, w) } else { (y, h) };
            out[y * w + x] = kernel
                .iter()
                .enumerate()
                .map(|(k, weight)| {
                    let moved = (at as isize + k as isize - radius).clamp(0, n as isize - 1) as usize;
                    let index = if along_rows { y * w + moved } else { moved * w + x };
                    weight * data[index]
                })
                .sum();
        }
    }
    out
}

/// A saddle point of the smoothed image: pixel and response.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    x: f64,
    y: f64,
    response: f32,
}

/// Saddle points, strongest first: local maxima of fxy² − fxx·fyy (positive where the smoothed image
/// curves up one way and down the other, as where four squares meet).
fn saddle_points(image: Grey) -> Vec<Candidate> {
    let (w, h) = (image.width, image.height);
    if w < 8 || h < 8 {
        return Vec::new();
    }
    let s = blur(image, SIGMA);
    let mut response = vec![0.0f32; w * h];
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let k = y * w + x;
            let fxx = s[k + 1] - 2.0 * s[k] + s[k - 1];
            let fyy = s[k + w] - 2.0 * s[k] + s[k - w];
            let fxy = (s[k + w + 1] - s[k + w - 1] - s[k - w + 1] + s[k - w - 1]) / 4.0;
            response[k] = (fxy * fxy - fxx * fyy).max(0.0);
        }
    }
    let strongest = response.iter().copied().fold(0.0f32, f32::max);
    if strongest <= 0.0 {
        return Vec::new();
    }
    let threshold = strongest * RELATIVE_RESPONSE;
    let radius = 3usize;
    let mut out = Vec::new();
    for y in radius..h - radius {
        for x in radius..w - radius {
            let r = response[y * w + x];
            if r < threshold {
                continue;
            }
            let is_max = (y - radius..=y + radius).all(|yy| {
                (x - radius..=x + radius).all(|xx| {
                    let o = response[yy * w + xx];
                    // Ties go to the first in row-major order.
                    o < r || (o == r && (yy, xx) >= (y, x))
                })
            });
            if is_max && crosses_four_times(&s, w, h, x, y) {
                out.push(Candidate {
                    x: x as f64,
                    y: y as f64,
                    response: r,
                });
            }
        }
    }
    out.sort_by(|a, b| b.response.total_cmp(&a.response));
    out
}

/// Whether the ring of radius [`RING`] around (x, y) in the smoothed image `s` is dark, light, dark,
/// light: four crossings of its mean, each arc at least two of the 16 samples long.
fn crosses_four_times(s: &[f32], w: usize, h: usize, x: usize, y: usize) -> bool {
    const SAMPLES: usize = 16;
    let ring: Vec<f32> = (0..SAMPLES)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / SAMPLES as f64;
            let sx = (x as f64 + RING * a.cos()).round().clamp(0.0, w as f64 - 1.0) as usize;
            let sy = (y as f64 + RING * a.sin()).round().clamp(0.0, h as f64 - 1.0) as usize;
            s[sy * w + sx]
        })
        .collect();
    let mean = ring.iter().sum::<f32>() / SAMPLES as f32;
    let above: Vec<bool> = ring.iter().map(|v| *v > mean).collect();
    let changes: Vec<usize> = (0..SAMPLES)
        .filter(|&k| above[k] != above[(k + 1) % SAMPLES])
        .collect();
    changes.len() == 4 && (0..4).all(|i| (changes[(i + 1) % 4] + SAMPLES - changes[i]) % SAMPLES >= 2)
}

/// Candidates assigned to integer lattice cells by growing from a seed.
struct Lattice {
    /// (i, j) → candidate index.
    cells: HashMap<(i64, i64), usize>,
}

impl Lattice {
    fn extent(&self) -> (usize, usize) {
        let span = |f: fn(&(i64, i64)) -> i64| {
            let (lo, hi) = self
                .cells
                .keys()
                .map(f)
                .fold((i64::MAX, i64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
            (hi - lo + 1).max(0) as usize
        };
        (span(|c| c.1), span(|c| c.0))
    }

    /// Mean step (px) between lattice neighbours along i and along j.
    fn steps(&self, candidates: &[Candidate]) -> [[f64; 2]; 2] {
        let mut sums = [[0.0; 2]; 2];
        let mut counts = [0usize; 2];
        for (&(i, j), &k) in &self.cells {
            for (axis, next) in [(i + 1, j), (i, j + 1)].into_iter().enumerate() {
                if let Some(&m) = self.cells.get(&next) {
                    sums[axis][0] += candidates[m].x - candidates[k].x;
                    sums[axis][1] += candidates[m].y - candidates[k].y;
                    counts[axis] += 1;
                }
            }
        }
        [0, 1].map(|a| sums[a].map(|v| v / counts[a].max(1) as f64))
    }

    /// The shorter of the two mean steps (px): the refinement's window must stay clear of the
    /// neighbouring corners along both.
    fn spacing(&self, candidates: &[Candidate]) -> f64 {
        let [a, b] = self.steps(candidates);
        a[0].hypot(a[1]).min(b[0].hypot(b[1]))
    }

    /// The corners in the pattern's order when the lattice is exactly the board.
    fn as_board(&self, candidates: &[Candidate], pattern: Pattern) -> Option<Vec<[f64; 2]>> {
        if self.cells.len() != pattern.rows * pattern.cols {
            return None;
        }
        let (i0, j0) = (
            self.cells.keys().map(|c| c.0).min()?,
            self.cells.keys().map(|c| c.1).min()?,
        );
        let (along_j, along_i) = self.extent();
        // The lattice's i axis is the board's columns when it has as many cells as the board has columns;
        // on a square board, when its step is the more horizontal one in the image.
        let i_horizontal = {
            let [i_step, _] = self.steps(candidates);
            i_step[0].abs() >= i_step[1].abs()
        };
        let i_is_cols = match (
            along_i == pattern.cols && along_j == pattern.rows,
            along_i == pattern.rows && along_j == pattern.cols,
        ) {
            (true, true) => i_horizontal,
            (true, false) => true,
            (false, true) => false,
            (false, false) => return None,
        };
        let at = |i: i64, j: i64| {
            let c = &candidates[self.cells[&(i0 + i, j0 + j)]];
            [c.x, c.y]
        };
        let cell = |r: usize, c: usize| {
            if i_is_cols {
                at(c as i64, r as i64)
            } else {
                at(r as i64, c as i64)
            }
        };
        let (rows, cols) = (pattern.rows, pattern.cols);
        // Columns run left to right and rows top to bottom in the image.
        let flip_cols = cell(0, cols - 1)[0] < cell(0, 0)[0];
        let flip_rows = cell(rows - 1, 0)[1] < cell(0, 0)[1];
        let mut out = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            for c in 0..cols {
                let rr = if flip_rows { rows - 1 - r } else { r };
                let cc = if flip_cols { cols - 1 - c } else { c };
                out.push(cell(rr, cc));
            }
        }
        Some(out)
    }
}

fn distance(a: &Candidate, b: &Candidate) -> f64 {
    ((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt()
}

/// Candidates bucketed on a coarse grid for neighbour queries.
struct Buckets {
    size: f64,
    cells: HashMap<(i64, i64), Vec<usize>>,
}

impl Buckets {
    fn new(candidates: &[Candidate], size: f64) -> Self {
        let mut cells: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        for (k, c) in candidates.iter().enumerate() {
            cells
                .entry(((c.x / size).floor() as i64, (c.y / size).floor() as i64))
                .or_default()
                .push(k);
        }
        Buckets { size, cells }
    }

    /// The nearest candidate to (x, y) within `radius` (≤ the bucket size).
    fn nearest(&self, candidates: &[Candidate], x: f64, y: f64, radius: f64) -> Option<usize> {
        let (bx, by) = ((x / self.size).floor() as i64, (y / self.size).floor() as i64);
        let mut best: Option<(f64, usize)> = None;
        for dy in -1..=1 {
            for dx in -1..=1 {
                for &k in self.cells.get(&(bx + dx, by + dy)).into_iter().flatten() {
                    let c = &candidates[k];
                    let d = ((c.x - x).powi(2) + (c.y - y).powi(2)).sqrt();
                    if d <= radius && best.is_none_or(|(bd, _)| d < bd) {
                        best = Some((d, k));
                    }
                }
            }
        }
        best.map(|(_, k)| k)
    }
}

/// The lattice grown from candidate `seed`: its two nearest non-collinear neighbours give the first
/// steps; each cell's neighbours are looked for one measured step away, so the lattice follows the
/// board's perspective.
fn grow_lattice(candidates: &[Candidate], seed: usize) -> Option<Lattice> {
    let s = &candidates[seed];
    let mut near: Vec<(f64, usize)> = candidates
        .iter()
        .enumerate()
        .filter(|&(k, _)| k != seed)
        .map(|(k, c)| (distance(s, c), k))
        .collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0));
    let step = |k: usize| [candidates[k].x - s.x, candidates[k].y - s.y];
    let &(first_d, first) = near.first()?;
    let a = step(first);
    let b = near.iter().take(8).find_map(|&(d, k)| {
        let v = step(k);
        let cos = (a[0] * v[0] + a[1] * v[1]) / (first_d * d);
        (cos.abs() < 0.5 && d < first_d * 2.0).then_some(v)
    })?;
    let reach = first_d.max((b[0] * b[0] + b[1] * b[1]).sqrt()) * 2.0;
    let buckets = Buckets::new(candidates, reach);
    let mut cells = HashMap::from([((0i64, 0i64), seed)]);
    let mut used = vec![false; candidates.len()];
    used[seed] = true;
    let mut queue = VecDeque::from([((0i64, 0i64), a, b)]);
    while let Some(((i, j), a, b)) = queue.pop_front() {
        let here = &candidates[cells[&(i, j)]];
        for (di, dj, v) in [
            (1, 0, a),
            (-1, 0, [-a[0], -a[1]]),
            (0, 1, b),
            (0, -1, [-b[0], -b[1]]),
        ] {
            let cell = (i + di, j + dj);
            if cells.contains_key(&cell) {
                continue;
            }
            let length = (v[0] * v[0] + v[1] * v[1]).sqrt();
            let Some(k) = buckets.nearest(
                candidates,
                here.x + v[0],
                here.y + v[1],
                (length * STEP_TOLERANCE).min(reach),
            ) else {
                continue;
            };
            if used[k] {
                continue;
            }
            used[k] = true;
            cells.insert(cell, k);
            let measured = [candidates[k].x - here.x, candidates[k].y - here.y];
            let (na, nb) = if di != 0 {
                ([measured[0] * di as f64, measured[1] * di as f64], b)
            } else {
                (a, [measured[0] * dj as f64, measured[1] * dj as f64])
            };
            queue.push_back((cell, na, nb));
        }
    }
    Some(Lattice { cells })
}

/// The corner near `start` to sub-pixel: the point q that every image gradient g at p in the window is
/// orthogonal to (gᵀ(p − q) = 0 on the edges between the squares, g = 0 inside them), solved by least
/// squares with Gaussian weights and repeated from the new centre.
fn refine_corner(image: Grey, start: [f64; 2], radius: f64) -> [f64; 2] {
    let (w, h) = (image.width as isize, image.height as isize);
    let r = radius.ceil() as isize;
    let mut q = start;
    for _ in 0..20 {
        let (cx, cy) = (q[0].round() as isize, q[1].round() as isize);
        let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for y in (cy - r).max(1)..=(cy + r).min(h - 2) {
            for x in (cx - r).max(1)..=(cx + r).min(w - 2) {
                let (dx, dy) = (x as f64 - q[0], y as f64 - q[1]);
                let weight = (-(dx * dx + dy * dy) / (2.0 * (radius / 2.0).powi(2))).exp();
                let (xu, yu) = (x as usize, y as usize);
                let gx = (image.at(xu + 1, yu) - image.at(xu - 1, yu)) as f64 / 2.0;
                let gy = (image.at(xu, yu + 1) - image.at(xu, yu - 1)) as f64 / 2.0;
                let (gxx, gxy, gyy) = (gx * gx * weight, gx * gy * weight, gy * gy * weight);
                a11 += gxx;
                a12 += gxy;
                a22 += gyy;
                b1 += gxx * x as f64 + gxy * y as f64;
                b2 += gxy * x as f64 + gyy * y as f64;
            }
        }
        let det = a11 * a22 - a12 * a12;
        if det.abs() < 1e-12 {
            break;
        }
        let next = [(a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det];
        let moved = ((next[0] - q[0]).powi(2) + (next[1] - q[1]).powi(2)).sqrt();
        if moved > radius {
            break; // left the window: keep the last estimate
        }
        q = next;
        if moved < 1e-3 {
            break;
        }
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A board of `pattern` drawn with an affine map (corner (r, c) at o + c·a + r·b), area-sampled
    /// (16 × 16 per pixel), black 0.1 / white 0.9, on grey 0.5; with its true corners.
    fn drawn(
        pattern: Pattern,
        o: [f64; 2],
        a: [f64; 2],
        b: [f64; 2],
        size: (usize, usize),
    ) -> (Vec<f32>, Vec<[f64; 2]>) {
        let det = a[0] * b[1] - a[1] * b[0];
        let mut data = vec![0.5f32; size.0 * size.1];
        for y in 0..size.1 {
            for x in 0..size.0 {
                let mut sum = 0.0;
                for sy in 0..16 {
                    for sx in 0..16 {
                        let px = x as f64 + (sx as f64 + 0.5) / 16.0 - 0.5 - o[0];
                        let py = y as f64 + (sy as f64 + 0.5) / 16.0 - 0.5 - o[1];
                        let c = (px * b[1] - py * b[0]) / det;
                        let r = (a[0] * py - a[1] * px) / det;
                        let board = (-1.5..pattern.cols as f64 + 0.5).contains(&c)
                            && (-1.5..pattern.rows as f64 + 0.5).contains(&r);
                        let squares = (-1.0..pattern.cols as f64).contains(&c)
                            && (-1.0..pattern.rows as f64).contains(&r);
                        sum += if !board {
                            0.5
                        } else if squares && (c.floor() as i64 + r.floor() as i64).rem_euclid(2) == 0 {
                            0.1
                        } else {
                            0.9
                        };
                    }
                }
                data[y * size.0 + x] = sum as f32 / 256.0;
            }
        }
        let corners = (0..pattern.rows)
            .flat_map(|r| (0..pattern.cols).map(move |c| (r, c)))
            .map(|(r, c)| {
                [
                    o[0] + c as f64 * a[0] + r as f64 * b[0],
                    o[1] + c as f64 * a[1] + r as f64 * b[1],
                ]
            })
            .collect();
        (data, corners)
    }

    #[test]
    fn patterns_parse_and_say_what_they_expect() {
        assert_eq!("8x11".parse::<Pattern>(), Ok(Pattern { rows: 8, cols: 11 }));
        assert_eq!("6×9".parse::<Pattern>().unwrap().to_string(), "6x9");
        assert!("8".parse::<Pattern>().unwrap_err().contains("ROWSxCOLS"));
        assert!("1x11".parse::<Pattern>().unwrap_err().contains("each 2 to 100"));
    }

    #[test]
    fn finds_a_rotated_board_in_order_to_sub_pixel() {
        let pattern = Pattern { rows: 8, cols: 11 };
        let angle = 0.2f64;
        let step = 27.3;
        let a = [step * angle.cos(), step * angle.sin()];
        let b = [-step * 0.93 * angle.sin(), step * 0.93 * angle.cos()];
        let (data, truth) = drawn(pattern, [90.37, 61.81], a, b, (460, 360));
        let found = detect(
            Grey {
                width: 460,
                height: 360,
                data: &data,
            },
            pattern,
        )
        .unwrap();
        assert_eq!(found.len(), 88);
        let worst = found
            .iter()
            .zip(&truth)
            .map(|(f, t)| ((f[0] - t[0]).powi(2) + (f[1] - t[1]).powi(2)).sqrt())
            .fold(0.0, f64::max);
        assert!(worst < 0.05, "worst corner {worst:.3} px off");
    }

    #[test]
    fn a_board_upside_down_is_listed_from_its_top_left_corner() {
        let pattern = Pattern { rows: 5, cols: 7 };
        // Columns drawn right to left and rows bottom to top.
        let (data, truth) = drawn(pattern, [250.2, 170.6], [-30.0, 0.0], [0.0, -28.0], (300, 220));
        let found = detect(
            Grey {
                width: 300,
                height: 220,
                data: &data,
            },
            pattern,
        )
        .unwrap();
        let top_left = truth
            .iter()
            .fold([f64::MAX; 2], |m, t| [m[0].min(t[0]), m[1].min(t[1])]);
        assert!(
            (found[0][0] - top_left[0]).abs() < 0.05 && (found[0][1] - top_left[1]).abs() < 0.05,
            "{:?}",
            found[0]
        );
        assert!(found[1][0] > found[0][0] + 25.0 && found[7][1] > found[0][1] + 25.0);
    }

    #[test]
    fn a_square_board_lists_its_rows_along_the_image_rows() {
        let pattern = Pattern { rows: 6, cols: 6 };
        // The board's j axis drawn more horizontal than its i axis: rows must still run along x.
        let (data, truth) = drawn(pattern, [60.3, 40.7], [2.0, 28.0], [29.0, -1.5], (300, 260));
        let found = detect(
            Grey {
                width: 300,
                height: 260,
                data: &data,
            },
            pattern,
        )
        .unwrap();
        for r in 0..6 {
            for c in 1..6 {
                assert!(
                    found[r * 6 + c][0] > found[r * 6 + c - 1][0] + 20.0,
                    "row {r} runs left to right"
                );
            }
        }
        assert!(found
            .iter()
            .all(|f| truth.iter().any(|t| (f[0] - t[0]).hypot(f[1] - t[1]) < 0.05)));
    }

    #[test]
    fn a_wrong_pattern_or_no_board_says_what_it_found() {
        let pattern = Pattern { rows: 5, cols: 7 };
        let (data, _) = drawn(pattern, [40.0, 40.0], [30.0, 0.0], [0.0, 30.0], (300, 220));
        let image = Grey {
            width: 300,
            height: 220,
            data: &data,
        };
        let err = detect(image, Pattern { rows: 8, cols: 11 }).unwrap_err();
        assert!(
            matches!(
                err,
                BoardError::NotFound {
                    rows: 5,
                    cols: 7,
                    corners: 35,
                    ..
                }
            ),
            "{err}"
        );
        assert!(err.to_string().starts_with("no 8x11 chessboard: "), "{err}");
        let flat = vec![0.5f32; 300 * 220];
        let err = detect(
            Grey {
                width: 300,
                height: 220,
                data: &flat,
            },
            pattern,
        )
        .unwrap_err();
        assert!(matches!(err, BoardError::NotFound { candidates: 0, .. }), "{err}");
        let err = detect(
            Grey {
                width: 300,
                height: 220,
                data: &flat[1..],
            },
            pattern,
        )
        .unwrap_err();
        assert_eq!(err.to_string(), "grey image of 300×220 has 65999 values");
    }
}
