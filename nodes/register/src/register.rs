//! Registration (PlantStereo Sec. III-C): Mech-Mind depth pixels → 3-D (eq. 2) → ZED-left frame (eq. 3)
//! → ZED-left pixels (eq. 4), depth → disparity d = b·f/Z (eq. 5). Two ways to fill the ZED grid:
//! `nearest` splats each point to its nearest pixel with a z-buffer; `mesh` rasterises the depth image's
//! triangle mesh with perspective-correct depth, skipping triangles across depth discontinuities.

use nalgebra::{Isometry3, Point3, Vector3};
use plantstereo_msgs::image_view::{Encoding, ImageError, ImageView};
use plantstereo_msgs::sensor_msgs::Image;

/// How registered pixels are filled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Dense and sub-pixel: the depth image's triangles rasterised into ZED-left.
    Mesh,
    /// Each depth pixel to its nearest ZED-left pixel (depth_image_proc/register semantics).
    Nearest,
}

/// Unit of 32FC1 depth images (16UC1 is always millimetres).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DepthUnit {
    /// Decided from the values ([`detect_unit`]): Mech-Eye interfaces have published both.
    Auto,
    /// Millimetres (the Mech-Eye SDK's default unit).
    Mm,
    /// Metres (REP 118; the Mech-Eye ROS 2 interface sets the SDK's unit to metres).
    M,
}

/// Median valid depth above which a 32FC1 image is taken as millimetres: no structured-light camera
/// measures 20 m, and none measures closer than 20 mm, so the two units cannot be confused.
pub const MM_THRESHOLD: f32 = 20.0;

/// The unit of a depth image's values: 16UC1 is millimetres; 32FC1 is millimetres when the median of
/// its finite positive values exceeds [`MM_THRESHOLD`], else metres. `None`: no valid value to decide by.
pub fn detect_unit(image: &Image) -> Result<Option<DepthUnit>, RegisterError> {
    let view = ImageView::new(image)?;
    match view.encoding {
        Encoding::U16 => Ok(Some(DepthUnit::Mm)),
        Encoding::F32 => {
            // Every 16th value is plenty for a median and keeps this cheap on 2.3 M pixels.
            let mut sample: Vec<f32> = view
                .to_f32()?
                .into_raw()
                .into_iter()
                .step_by(16)
                .filter(|v| v.is_finite() && *v > 0.0)
                .collect();
            if sample.is_empty() {
                return Ok(None);
            }
            let mid = sample.len() / 2;
            let (_, median, _) = sample.select_nth_unstable_by(mid, f32::total_cmp);
            Ok(Some(if *median > MM_THRESHOLD {
                DepthUnit::Mm
            } else {
                DepthUnit::M
            }))
        }
        other => Err(RegisterError::NotDepth(other.as_str())),
    }
}

/// The cameras are pinholes without distortion (the images are rectified or the driver undistorts).
pub use plantstereo_msgs::camera_model::Pinhole;

/// Why a depth image cannot be registered.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RegisterError {
    #[error("depth image: {0}")]
    Image(#[from] ImageError),
    #[error("depth image encoding {0} is not a depth encoding: expected 32FC1 (mm or m) or 16UC1 (mm)")]
    NotDepth(&'static str),
    #[error("the {camera}'s intrinsics cannot register: {pinhole:?} (expected a non-zero size and finite values with 0 < fx, fy ≤ 1e7 px)")]
    Camera { camera: &'static str, pinhole: Pinhole },
    #[error("depth image is {got_w}×{got_h} but the depth camera_info says {want_w}×{want_h}")]
    SizeMismatch {
        got_w: usize,
        got_h: usize,
        want_w: usize,
        want_h: usize,
    },
}

/// A depth image in metres, NaN where invalid (NaN, 0, or outside `[min, max]`).
#[derive(Debug, Clone, PartialEq)]
pub struct DepthMetres {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

/// Reads a depth image: 32FC1 in `unit`, or 16UC1 in millimetres; invalid values become NaN.
pub fn depth_in_metres(
    image: &Image,
    unit: DepthUnit,
    min: f32,
    max: f32,
) -> Result<DepthMetres, RegisterError> {
    let view = ImageView::new(image)?;
    let data: Vec<f32> = match view.encoding {
        Encoding::F32 => {
            let unit = match unit {
                DepthUnit::Auto => detect_unit(image)?.unwrap_or(DepthUnit::M),
                unit => unit,
            };
            let scale = if unit == DepthUnit::Mm { 1e-3 } else { 1.0 };
            view.to_f32()?.into_raw().into_iter().map(|v| v * scale).collect()
        }
        Encoding::U16 => view
            .to_u16()?
            .into_raw()
            .into_iter()
            .map(|v| v as f32 * 1e-3)
            .collect(),
        other => return Err(RegisterError::NotDepth(other.as_str())),
    };
    let data = data
        .into_iter()
        .map(|z| {
            if z > 0.0 && z >= min && z <= max {
                z
            } else {
                f32::NAN
            }
        })
        .collect();
    Ok(DepthMetres {
        width: view.width,
        height: view.height,
        data,
    })
}

/// The result on the ZED-left grid: depth (m) and disparity (px), NaN where nothing registered.
#[derive(Debug, Clone, PartialEq)]
pub struct Registered {
    pub width: usize,
    pub height: usize,
    pub depth: Vec<f32>,
    pub disparity: Vec<f32>,
}

impl Registered {
    /// Share of the image with a value.
    pub fn density(&self) -> f64 {
        self.depth.iter().filter(|z| z.is_finite()).count() as f64 / self.depth.len().max(1) as f64
    }
}

/// Everything registration needs for one camera setup.
#[derive(Debug, Clone)]
pub struct Registration {
    pub depth_camera: Pinhole,
    pub zed: Pinhole,
    pub mech_to_zed: Isometry3<f64>,
    /// f and B of d = b·f/Z.
    pub focal: f64,
    pub baseline: f64,
    /// Triangles whose vertex depths differ by more than this fraction are not drawn (`mesh` mode).
    pub max_jump: f64,
}

/// A depth pixel mapped into ZED-left: pixel coordinates and 1/Z (0 where the depth is invalid).
#[derive(Debug, Clone, Copy, Default)]
struct Mapped {
    x: f32,
    y: f32,
    inv_z: f32,
}

/// A depth row mapped into ZED-left, as arrays (so the per-pixel loops vectorise): pixel coordinates
/// and 1/Z, 0 where the depth is invalid.
#[derive(Debug, Clone)]
struct MappedRow {
    x: Vec<f32>,
    y: Vec<f32>,
    inv_z: Vec<f32>,
}

impl MappedRow {
    fn new(n: usize) -> Self {
        MappedRow {
            x: vec![0.0; n],
            y: vec![0.0; n],
            inv_z: vec![0.0; n],
        }
    }

    #[inline(always)]
    fn at(&self, u: usize) -> Mapped {
        Mapped {
            x: self.x[u],
            y: self.y[u],
            inv_z: self.inv_z[u],
        }
    }
}

impl Registration {
    pub fn new(
        depth_camera: Pinhole,
        zed: Pinhole,
        mech_to_zed: Isometry3<f64>,
        focal: f64,
        baseline: f64,
        max_jump: f64,
    ) -> Self {
        Registration {
            depth_camera,
            zed,
            mech_to_zed,
            focal,
            baseline,
            max_jump,
        }
    }

    /// Eqs. 2–4 for depth row `v` into `out`: P = R·K⁻¹·(u, v, 1)·Z + t, the ray of column u being the
    /// row's first ray plus u steps. Branch-free, so it vectorises.
    fn map_row(&self, depth: &[f32], v: usize, out: &mut MappedRow) {
        let c = &self.depth_camera;
        let r = self.mech_to_zed.rotation.to_rotation_matrix();
        let start = r * Vector3::new(-c.cx / c.fx, (v as f64 - c.cy) / c.fy, 1.0);
        let step = r * Vector3::new(1.0 / c.fx, 0.0, 0.0);
        let t = self.mech_to_zed.translation.vector;
        let (fx, fy, cx, cy) = (
            self.zed.fx as f32,
            self.zed.fy as f32,
            self.zed.cx as f32,
            self.zed.cy as f32,
        );
        let depth = &depth[v * c.width..(v + 1) * c.width];
        let rays = RowRays {
            start: start.cast::<f32>().into(),
            step: step.cast::<f32>().into(),
            translation: t.cast::<f32>().into(),
        };
        map_depth_row(depth, &rays, [fx, fy, cx, cy], out);
    }

    /// Registers `depth` onto the ZED-left grid.
    pub fn register(&self, depth: &DepthMetres, mode: Mode) -> Result<Registered, RegisterError> {
        for (camera, c) in [
            ("depth camera", &self.depth_camera),
            ("ZED-left camera", &self.zed),
        ] {
            if !c.is_usable() {
                return Err(RegisterError::Camera { camera, pinhole: *c });
            }
        }
        let cam = &self.depth_camera;
        if (depth.width, depth.height) != (cam.width, cam.height) {
            return Err(RegisterError::SizeMismatch {
                got_w: depth.width,
                got_h: depth.height,
                want_w: cam.width,
                want_h: cam.height,
            });
        }
        let (w, h) = (self.zed.width, self.zed.height);
        // The z-buffer holds 1/Z (0 = empty): the nearest surface has the largest value.
        // Past the image, `SPARE_SLOTS` that `mesh_rows` writes its quads without a pixel to.
        let mut zbuf = vec![0.0f32; w * h + SPARE_SLOTS];
        let (mut above, mut below) = (MappedRow::new(cam.width), MappedRow::new(cam.width));
        let (mut scratch, mut pixels) = (QuadScratch::default(), Vec::new());
        self.map_row(&depth.data, 0, &mut above);
        for v in 0..cam.height {
            match mode {
                Mode::Nearest => splat_row(&above, (w, h), &mut pixels, &mut zbuf),
                Mode::Mesh if v + 1 < cam.height => {
                    self.map_row(&depth.data, v + 1, &mut below);
                    self.mesh_rows(&above, &below, &mut scratch, &mut zbuf);
                    std::mem::swap(&mut above, &mut below);
                    continue;
                }
                Mode::Mesh => {}
            }
            if v + 1 < cam.height {
                self.map_row(&depth.data, v + 1, &mut above);
            }
        }
        zbuf.truncate(w * h);
        let fb = (self.focal * self.baseline) as f32;
        let depth: Vec<f32> = zbuf
            .iter()
            .map(|&iz| if iz > 0.0 { 1.0 / iz } else { f32::NAN })
            .collect();
        // The z-buffer becomes the disparity (its pages are already there).
        let mut disparity = zbuf;
        for d in &mut disparity {
            *d = if *d > 0.0 { fb * *d } else { f32::NAN };
        }
        Ok(Registered {
            width: w,
            height: h,
            depth,
            disparity,
        })
    }

    /// The triangles of the quads between two mapped depth rows (`scratch`: working memory).
    fn mesh_rows(&self, above: &MappedRow, below: &MappedRow, scratch: &mut QuadScratch, zbuf: &mut [f32]) {
        let (w, h) = (self.zed.width as i64, self.zed.height as i64);
        let max_ratio = 1.0 + self.max_jump as f32;
        let n = above.x.len().saturating_sub(1);
        scratch.pixel.resize(n, 0);
        scratch.value.resize(n, 0.0);
        let (pixel, value) = (&mut scratch.pixel[..n], &mut scratch.value[..n]);
        classify_quads(above, below, (w, h), max_ratio, pixel, value);
        // One pass writes every quad's value (those without a pixel to a spare slot) and sends the
        // few for the general rasteriser there (~1.5 %: a predictable branch).
        let general = (w * h) as i32 + GENERAL_SPARE as i32;
        for (u, (&k, &inv_z)) in pixel.iter().zip(&*value).enumerate() {
            keep_nearer(&mut zbuf[k as usize], inv_z);
            if k >= general {
                let quad = [above.at(u), above.at(u + 1), below.at(u), below.at(u + 1)];
                draw_general_quad(quad, max_ratio, (w, h), zbuf);
            }
        }
    }
}

/// A quad `classify_quads` left to the general rasteriser (a, b, c, d: the corners above, then below):
/// whole where its four corners are valid without a depth jump, else triangle by triangle, leaving out
/// those with an invalid corner or a depth jump.
fn draw_general_quad([a, b, c, d]: [Mapped; 4], max_ratio: f32, (w, h): (i64, i64), zbuf: &mut [f32]) {
    let triangles: [Option<[Mapped; 3]>; 2] =
        match (a.inv_z > 0.0, b.inv_z > 0.0, c.inv_z > 0.0, d.inv_z > 0.0) {
            (true, true, true, true) => {
                let near = max4(a.inv_z, b.inv_z, c.inv_z, d.inv_z);
                let far = min4(a.inv_z, b.inv_z, c.inv_z, d.inv_z);
                if near <= far * max_ratio {
                    // A whole quad over several pixel centres (or clipped at the border).
                    draw_quad([a, b, c, d], w, h, zbuf);
                    return;
                }
                [Some([a, b, d]), Some([a, d, c])]
            }
            (false, true, true, true) => [Some([b, d, c]), None],
            (true, false, true, true) => [Some([a, d, c]), None],
            (true, true, false, true) => [Some([a, b, d]), None],
            (true, true, true, false) => [Some([a, b, c]), None],
            _ => [None, None],
        };
    // An invalid corner or a depth jump across the quad: triangle by triangle.
    for tri in triangles.into_iter().flatten() {
        let near = tri[0].inv_z.max(tri[1].inv_z).max(tri[2].inv_z);
        let far = tri[0].inv_z.min(tri[1].inv_z).min(tri[2].inv_z);
        if near > far * max_ratio {
            continue; // spans a depth discontinuity: would stretch across the gap
        }
        draw_triangle(tri, w, h, zbuf);
    }
}

/// One depth row's rays in ZED-left's frame: column u's ray is `start + u·step`; `translation` the
/// depth camera's origin there.
struct RowRays {
    start: [f32; 3],
    step: [f32; 3],
    translation: [f32; 3],
}

plantstereo_runtime::multiversion! {
    avx512;
    /// Eqs. 2–4 along one depth row into `out` (`zed`: fx, fy, cx, cy). Branch-free, so it vectorises.
    fn map_depth_row(depth: &[f32], rays: &RowRays, zed: [f32; 4], out: &mut MappedRow) {
        let ([r0x, r0y, r0z], [sx, sy, sz], [tx, ty, tz]) = (rays.start, rays.step, rays.translation);
        let [fx, fy, cx, cy] = zed;
        let n = depth.len();
        let (xs, ys, inv_zs) = (&mut out.x[..n], &mut out.y[..n], &mut out.inv_z[..n]);
        for u in 0..n {
            let (z, k) = (depth[u], u as i32 as f32);
            let (rx, ry, rz) = (r0x + k * sx, r0y + k * sy, r0z + k * sz);
            let pz = rz * z + tz;
            let inv = 1.0 / pz;
            // NaN depth gives pz = NaN, which fails the test too.
            let valid = pz > 0.0;
            xs[u] = if valid { fx * (rx * z + tx) * inv + cx } else { 0.0 };
            ys[u] = if valid { fy * (ry * z + ty) * inv + cy } else { 0.0 };
            inv_zs[u] = if valid { inv } else { 0.0 };
        }
    }
}

/// Working memory of `mesh_rows`, kept from row to row: per quad, what `classify_quads` found.
#[derive(Default)]
struct QuadScratch {
    pixel: Vec<i32>,
    value: Vec<f32>,
}

/// Pixel indices are computed in f32 (exact below 2²³) and taken to i32 by `pixel_index`.
const PIXEL_INDEX_END: f32 = 8_388_608.0;

/// An integer-valued `0 ≤ k < 2²³` as i32, by its bits: `k + 2²³` has k in its mantissa. A bit cast
/// and a subtraction in every lane, where `as i32`'s saturating conversion does not vectorise well.
#[inline(always)]
fn pixel_index(k: f32) -> i32 {
    (k + PIXEL_INDEX_END).to_bits() as i32 - PIXEL_INDEX_END.to_bits() as i32
}

/// Slots past the image in the z-buffer, never read: a point or quad that writes no pixel writes one of
/// these instead, the slot turning with its column so that no chain of writes waits on one address
/// (`nearest_pixels`: w·h + u mod `SPARE_SLOTS`; `classify_quads`: w·h + u mod `GENERAL_SPARE`, and a
/// quad for the general rasteriser w·h + `GENERAL_SPARE` + u mod `GENERAL_SPARE`).
const SPARE_SLOTS: usize = 64;
/// Where the second half of the spare slots starts (past w·h): `classify_quads`' quads for the general
/// rasteriser.
const GENERAL_SPARE: usize = SPARE_SLOTS / 2;

/// The least of four mapped values (finite: a valid point's coordinate or 1/Z, or 0).
#[inline(always)]
fn min4(a: f32, b: f32, c: f32, d: f32) -> f32 {
    let lo = |p: f32, q: f32| if p < q { p } else { q };
    lo(lo(a, b), lo(c, d))
}

/// The largest of four mapped values.
#[inline(always)]
fn max4(a: f32, b: f32, c: f32, d: f32) -> f32 {
    let hi = |p: f32, q: f32| if p > q { p } else { q };
    hi(hi(a, b), hi(c, d))
}

plantstereo_runtime::multiversion! {
    avx512;
    /// Sorts the quads between two mapped rows (quad u: columns u and u + 1) by what they hold, into
    /// `pixel` and `value` (one per quad):
    /// - most quads are smaller than a ZED pixel: one of four valid corners, no depth jump and one pixel
    ///   centre in its bounding box (inside the image) is rasterised here: both triangles tested at that
    ///   centre, the first holding it gives the 1/Z in `value`, the pixel's index (y·w + x, `pixel_index`)
    ///   is in `pixel`;
    /// - a quad that may hold a centre otherwise (three or more valid corners, x and y ranges each
    ///   holding an integer: ⌊max⌋ ≥ min) goes to the second half of the spare slots (`SPARE_SLOTS`),
    ///   for the general rasteriser;
    /// - the rest, and single-centre quads whose triangles miss it, go to the first half.
    ///
    /// No branch, so it vectorises (which triangle holds a centre is a coin toss).
    fn classify_quads(
        above: &MappedRow,
        below: &MappedRow,
        dims: (i64, i64),
        max_ratio: f32,
        pixel: &mut [i32],
        value: &mut [f32],
    ) {
        let n = pixel.len();
        assert!(value.len() == n && above.x.len() > n && below.x.len() > n);
        let (w, h) = (dims.0 as f32, dims.1 as f32);
        assert!(w * h <= PIXEL_INDEX_END, "a {w}×{h} image is past f32 pixel indices");
        let image_end = (dims.0 * dims.1) as i32;
        let (ax, bx, cx, dx) = (&above.x[..n], &above.x[1..=n], &below.x[..n], &below.x[1..=n]);
        let (ay, by, cy, dy) = (&above.y[..n], &above.y[1..=n], &below.y[..n], &below.y[1..=n]);
        let (az, bz, cz, dz) = (
            &above.inv_z[..n],
            &above.inv_z[1..=n],
            &below.inv_z[..n],
            &below.inv_z[1..=n],
        );
        let value = &mut value[..n];
        for u in 0..n {
            let (va, vb, vc, vd) = (az[u] > 0.0, bz[u] > 0.0, cz[u] > 0.0, dz[u] > 0.0);
            let all_valid = va & vb & vc & vd;
            let three_valid = (va & vb & (vc | vd)) | (vc & vd & (va | vb));
            // Invalid corners are at (0, 0); the ranges then span from there, which keeps the quad. Far
            // outside the image max is clamped to ±FAR, which keeps a quad on the far side (clipped later).
            let (min_x, max_x) = (min4(ax[u], bx[u], cx[u], dx[u]), max4(ax[u], bx[u], cx[u], dx[u]));
            let (min_y, max_y) = (min4(ay[u], by[u], cy[u], dy[u]), max4(ay[u], by[u], cy[u], dy[u]));
            let (px, py) = (floor_f(max_x.clamp(-FAR, FAR)), floor_f(max_y.clamp(-FAR, FAR)));
            let (holds_x, holds_y) = (px >= min_x, py >= min_y);
            // ⌈min⌉ = ⌊max⌋ inside the image: the one centre.
            let one_x = holds_x & (px - 1.0 < min_x) & (px >= 0.0) & (px < w);
            let one_y = holds_y & (py - 1.0 < min_y) & (py >= 0.0) & (py < h);
            let near = max4(az[u], bz[u], cz[u], dz[u]);
            let far = min4(az[u], bz[u], cz[u], dz[u]);
            let single = all_valid & one_x & one_y & (near <= far * max_ratio);
            let at = |x: &[f32], y: &[f32], z: &[f32]| Mapped {
                x: x[u],
                y: y[u],
                inv_z: z[u],
            };
            let (a, b, c, d) = (at(ax, ay, az), at(bx, by, bz), at(cx, cy, cz), at(dx, dy, dz));
            let (in_first, first) = cover([a, b, d], px, py);
            let (in_second, second) = cover([a, d, c], px, py);
            value[u] = if in_first { first } else { second };
            let other = three_valid & holds_x & holds_y & !single;
            let spare = image_end + (u % GENERAL_SPARE) as i32;
            pixel[u] = if single & (in_first | in_second) {
                pixel_index(py * w + px)
            } else if other {
                spare + GENERAL_SPARE as i32
            } else {
                spare
            };
        }
    }
}

/// The perspective-correct 1/Z at (px, py) if that point lies in the triangle (1/Z is linear in screen
/// space for a planar triangle). A little slack keeps points on shared edges from falling between two.
#[inline(always)]
fn inside(tri: [Mapped; 3], px: f32, py: f32) -> Option<f32> {
    let (hit, inv_z) = cover(tri, px, py);
    hit.then_some(inv_z)
}

/// `inside` without a branch: whether (px, py) lies in the triangle, and the interpolated 1/Z (any
/// value where it does not).
#[inline(always)]
fn cover(tri: [Mapped; 3], px: f32, py: f32) -> (bool, f32) {
    const EDGE: f32 = -1e-5;
    let [a, b, c] = tri;
    let area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    let inv_area = 1.0 / area;
    let la = ((c.x - b.x) * (py - b.y) - (c.y - b.y) * (px - b.x)) * inv_area;
    let lb = ((a.x - c.x) * (py - c.y) - (a.y - c.y) * (px - c.x)) * inv_area;
    let lc = 1.0 - la - lb;
    // A degenerate triangle (area ≈ 0) holds nothing; its NaN or infinite weights are never used.
    let hit = (area.abs() >= 1e-12) & (la >= EDGE) & (lb >= EDGE) & (lc >= EDGE);
    (hit, la * a.inv_z + lb * b.inv_z + lc * c.inv_z)
}

/// Beyond this (px) a coordinate is far outside any image: clamping to it keeps every ⌊⌋ that matters
/// exact in f32.
const FAR: f32 = (1 << 20) as f32;

/// ⌊x⌋ in f32 arithmetic for |x| ≤ `FAR`: adding and removing 1.5·2²³ rounds to the nearest integer
/// (the FPU's mode), then one down where that rounded up. No libm call (`f32::floor` is one on
/// baseline x86-64) and no branch, so loops over it vectorise.
#[inline(always)]
fn floor_f(x: f32) -> f32 {
    const ROUND: f32 = 12_582_912.0;
    let r = (x + ROUND) - ROUND;
    // Arithmetic, not a select: half the points round up, and a branch would guess wrong that often.
    r - (r > x) as u8 as f32
}

/// Where `floor_i` and `ceil_i` clamp their argument: far past any image, and far from where `as i64`
/// saturates (at ±2⁶³, where the ±1 below would overflow and wrap a point far right to far left).
const PIXEL_RANGE: f32 = 1e9;

/// ⌊x⌋ without a libm call (`f32::floor` is one on baseline x86-64), x clamped to ±[`PIXEL_RANGE`]
/// (NaN → 0).
#[inline(always)]
fn floor_i(x: f32) -> i64 {
    let x = x.clamp(-PIXEL_RANGE, PIXEL_RANGE);
    let i = x as i64;
    i - ((x < i as f32) as i64)
}

/// ⌈x⌉, likewise.
#[inline(always)]
fn ceil_i(x: f32) -> i64 {
    let x = x.clamp(-PIXEL_RANGE, PIXEL_RANGE);
    let i = x as i64;
    i + ((x > i as f32) as i64)
}

/// `nearest`: each mapped point into its nearest pixel, the nearest surface winning (`pixels`: working
/// memory, `nearest_pixels`).
fn splat_row(row: &MappedRow, (w, h): (usize, usize), pixels: &mut Vec<i32>, zbuf: &mut [f32]) {
    pixels.resize(row.x.len(), 0);
    nearest_pixels(row, (w, h), pixels);
    scatter_nearer(pixels, &row.inv_z, zbuf);
}

/// Each `inv_z` into the z-buffer at its `pixel`, where it is nearer (points without a pixel carry a
/// spare slot past the image, `SPARE_SLOTS`). Mesh writes its quads the same way in `mesh_rows`' own
/// loop, which also hands the general ones on.
fn scatter_nearer(pixel: &[i32], inv_z: &[f32], zbuf: &mut [f32]) {
    for (&k, &inv_z) in pixel.iter().zip(inv_z) {
        keep_nearer(&mut zbuf[k as usize], inv_z);
    }
}

plantstereo_runtime::multiversion! {
    avx512;
    /// Each mapped point's nearest pixel (y·w + x, `pixel_index`); an invalid point or one outside the
    /// image gets a spare slot (w·h + u mod `SPARE_SLOTS`). No branch, so it vectorises.
    fn nearest_pixels(row: &MappedRow, dims: (usize, usize), pixels: &mut [i32]) {
        let image_end = (dims.0 * dims.1) as i32;
        let (w, h) = (dims.0 as f32, dims.1 as f32);
        assert!(w * h <= PIXEL_INDEX_END, "a {w}×{h} image is past f32 pixel indices");
        let n = pixels.len();
        let (xs, ys, inv_zs) = (&row.x[..n], &row.y[..n], &row.inv_z[..n]);
        for u in 0..n {
            let x = floor_f((xs[u] + 0.5).clamp(-FAR, FAR));
            let y = floor_f((ys[u] + 0.5).clamp(-FAR, FAR));
            let seen = (inv_zs[u] > 0.0) & (x >= 0.0) & (x < w) & (y >= 0.0) & (y < h);
            let spare = image_end + (u % SPARE_SLOTS) as i32;
            pixels[u] = if seen { pixel_index(y * w + x) } else { spare };
        }
    }
}

/// Fills the pixel centres inside a quad (a, b, c, d: the corners above, then below) with the 1/Z of
/// the first of its triangles (a, b, d), (a, d, c) holding each, where that is nearer than the
/// z-buffer's.
fn draw_quad([a, b, c, d]: [Mapped; 4], w: i64, h: i64, zbuf: &mut [f32]) {
    let x = (min4(a.x, b.x, c.x, d.x), max4(a.x, b.x, c.x, d.x));
    let y = (min4(a.y, b.y, c.y, d.y), max4(a.y, b.y, c.y, d.y));
    fill_box(x, y, (w, h), zbuf, |px, py| {
        inside([a, b, d], px, py).or_else(|| inside([a, d, c], px, py))
    });
}

/// Fills the pixel centres inside a triangle with its 1/Z where that is nearer than the z-buffer's.
fn draw_triangle(tri: [Mapped; 3], w: i64, h: i64, zbuf: &mut [f32]) {
    let [a, b, c] = tri;
    let x = (a.x.min(b.x).min(c.x), a.x.max(b.x).max(c.x));
    let y = (a.y.min(b.y).min(c.y), a.y.max(b.y).max(c.y));
    fill_box(x, y, (w, h), zbuf, |px, py| inside(tri, px, py));
}

/// Each pixel centre within the (min, max) ranges `x`, `y`, clipped to the image, takes the 1/Z `hit`
/// gives there where that is nearer than the z-buffer's.
fn fill_box(
    x: (f32, f32),
    y: (f32, f32),
    (w, h): (i64, i64),
    zbuf: &mut [f32],
    hit: impl Fn(f32, f32) -> Option<f32>,
) {
    let (x0, x1) = (ceil_i(x.0).max(0), floor_i(x.1).min(w - 1));
    let (y0, y1) = (ceil_i(y.0).max(0), floor_i(y.1).min(h - 1));
    for y in y0..=y1 {
        for x in x0..=x1 {
            if let Some(inv_z) = hit(x as f32, y as f32) {
                keep_nearer(&mut zbuf[(y * w + x) as usize], inv_z);
            }
        }
    }
}

/// The z-buffer keeps the nearer surface: the larger 1/Z (a select, not a branch, in the hot loops).
#[inline(always)]
fn keep_nearer(z: &mut f32, inv_z: f32) {
    *z = if inv_z > *z { inv_z } else { *z };
}

/// Eq. 2–4 for one point (used by tests and the calibration report): depth pixel (u, v) at depth z (m)
/// → ZED-left pixel and depth.
pub fn map_point(reg: &Registration, u: f64, v: f64, z: f64) -> (f64, f64, f64) {
    let c = &reg.depth_camera;
    let p = reg.mech_to_zed * Point3::new((u - c.cx) / c.fx * z, (v - c.cy) / c.fy * z, z);
    (
        reg.zed.fx * p.x / p.z + reg.zed.cx,
        reg.zed.fy * p.y / p.z + reg.zed.cy,
        p.z,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use plantstereo_msgs::image_view::{from_f32, from_u16, FloatImage, U16Image};
    use plantstereo_msgs::std_msgs::Header;

    fn setup_at(tx: f64) -> Registration {
        let depth = Pinhole {
            fx: 200.0,
            fy: 200.0,
            cx: 40.0,
            cy: 30.0,
            width: 80,
            height: 60,
        };
        let zed = Pinhole {
            fx: 100.0,
            fy: 100.0,
            cx: 20.0,
            cy: 15.0,
            width: 40,
            height: 30,
        };
        Registration::new(
            depth,
            zed,
            Isometry3::translation(tx, 0.0, 0.0),
            100.0,
            0.12,
            0.03,
        )
    }

    fn setup() -> Registration {
        setup_at(0.01)
    }

    #[test]
    fn cameras_without_pixels_or_with_absurd_focal_lengths_are_errors() {
        let depth = |w: usize, h: usize| DepthMetres {
            width: w,
            height: h,
            data: vec![0.5; w * h],
        };
        let mut reg = setup();
        reg.depth_camera.height = 0;
        let err = reg.register(&depth(80, 0), Mode::Mesh).unwrap_err();
        assert!(
            matches!(
                err,
                RegisterError::Camera {
                    camera: "depth camera",
                    ..
                }
            ),
            "{err}"
        );
        let mut reg = setup();
        reg.zed.width = 0;
        let err = reg.register(&plane(0.5), Mode::Nearest).unwrap_err();
        assert!(
            matches!(
                err,
                RegisterError::Camera {
                    camera: "ZED-left camera",
                    ..
                }
            ),
            "{err}"
        );
        for fx in [1e20, 0.0, f64::NAN, f64::INFINITY] {
            let mut reg = setup();
            reg.depth_camera.fx = fx;
            let err = reg.register(&plane(0.5), Mode::Mesh).unwrap_err();
            assert!(err.to_string().contains("0 < fx, fy ≤ 1e7"), "{err}");
        }
    }

    #[test]
    fn floor_and_ceil_stay_exact_inside_and_clamped_far_outside() {
        for x in [-3.5f32, -3.0, -0.25, 0.0, 0.25, 2.0, 2.5, 1.0e6 + 0.5] {
            assert_eq!(floor_i(x), x.floor() as i64, "{x}");
            assert_eq!(ceil_i(x), x.ceil() as i64, "{x}");
        }
        // Past `as i64`'s saturation the ±1 wrapped: ceil_i(1e20) was i64::MIN, floor_i(-1e20) i64::MAX,
        // so a triangle far off the image was scanned across all of it.
        for x in [1e20f32, f32::INFINITY] {
            assert_eq!(ceil_i(x), PIXEL_RANGE as i64);
            assert_eq!(floor_i(x), PIXEL_RANGE as i64);
            assert_eq!(ceil_i(-x), -(PIXEL_RANGE as i64));
            assert_eq!(floor_i(-x), -(PIXEL_RANGE as i64));
        }
        assert_eq!((floor_i(f32::NAN), ceil_i(f32::NAN)), (0, 0));
        // fill_box with a triangle entirely right of the image touches nothing.
        let mut zbuf = vec![0.0f32; 40 * 30];
        let calls = std::cell::Cell::new(0);
        fill_box((1e20, 2e20), (0.0, 10.0), (40, 30), &mut zbuf, |_, _| {
            calls.set(calls.get() + 1);
            Some(1.0)
        });
        assert_eq!(calls.get(), 0);
        assert!(zbuf.iter().all(|z| *z == 0.0));
    }

    fn plane(z: f32) -> DepthMetres {
        DepthMetres {
            width: 80,
            height: 60,
            data: vec![z; 80 * 60],
        }
    }

    #[test]
    fn flat_wall_registers_densely_and_exactly() {
        let reg = setup();
        let out = reg.register(&plane(0.8), Mode::Mesh).unwrap();
        // The wall covers the ZED view except a strip the 1 cm offset uncovers.
        assert!(out.density() > 0.85, "{}", out.density());
        for (z, d) in out.depth.iter().zip(&out.disparity) {
            if z.is_finite() {
                assert!((z - 0.8).abs() < 1e-5);
                assert!((d - 100.0 * 0.12 / 0.8).abs() < 1e-3);
            }
        }
        let nearest = reg.register(&plane(0.8), Mode::Nearest).unwrap();
        assert!(nearest.density() > 0.8);
    }

    #[test]
    fn nearer_surface_wins_and_discontinuities_are_not_bridged() {
        // The ZED sits 5 cm to the side: it sees soil right of the leaf that the depth camera could not.
        let reg = setup_at(-0.05);
        // A "leaf" at 0.5 m over the left half of the depth image, "ground" at 0.8 m elsewhere.
        let mut depth = plane(0.8);
        for v in 0..60 {
            for u in 0..40 {
                depth.data[v * 80 + u] = 0.5;
            }
        }
        let out = reg.register(&depth, Mode::Mesh).unwrap();
        let zs: Vec<f32> = out.depth.iter().copied().filter(|z| z.is_finite()).collect();
        assert!(
            zs.iter()
                .all(|z| (z - 0.5).abs() < 1e-5 || (z - 0.8).abs() < 1e-5),
            "no stretched triangle in between"
        );
        assert!(zs.iter().any(|z| (z - 0.5).abs() < 1e-5) && zs.iter().any(|z| (z - 0.8).abs() < 1e-5));
        // Seen from 5 cm to the other side, leaf and soil overlap in ZED-left: the leaf must win there.
        let occluding = setup_at(0.05).register(&depth, Mode::Mesh).unwrap();
        for x in 27..=29 {
            assert!(
                (occluding.depth[15 * 40 + x] - 0.5).abs() < 1e-5,
                "x={x}: {}",
                occluding.depth[15 * 40 + x]
            );
        }
        let nearest = setup_at(0.05).register(&depth, Mode::Nearest).unwrap();
        assert!((nearest.depth[15 * 40 + 28] - 0.5).abs() < 1e-5);
        // With no discontinuity threshold, the gap would be bridged by values in between.
        let mut bridging = setup_at(-0.05);
        bridging.max_jump = 10.0;
        let bridged = bridging.register(&depth, Mode::Mesh).unwrap();
        assert!(bridged.depth.iter().any(|z| *z > 0.51 && *z < 0.79));
    }

    #[test]
    fn units_and_encodings_agree() {
        let header = Header::default();
        let mm = from_f32(
            header.clone(),
            &FloatImage::from_raw(2, 2, vec![650.0, 0.0, f32::NAN, 1200.0]).unwrap(),
        );
        let m = from_f32(
            header.clone(),
            &FloatImage::from_raw(2, 2, vec![0.65, 0.0, f32::NAN, 1.2]).unwrap(),
        );
        let u16mm = from_u16(
            header.clone(),
            &U16Image::from_raw(2, 2, vec![650, 0, 0, 1200]).unwrap(),
        );
        let a = depth_in_metres(&mm, DepthUnit::Mm, 0.3, 1.0).unwrap();
        let b = depth_in_metres(&m, DepthUnit::M, 0.3, 1.0).unwrap();
        let c = depth_in_metres(&u16mm, DepthUnit::Mm, 0.3, 1.0).unwrap();
        // auto decides by the values: the same metres from mm and m images.
        assert_eq!(detect_unit(&mm).unwrap(), Some(DepthUnit::Mm));
        assert_eq!(detect_unit(&m).unwrap(), Some(DepthUnit::M));
        assert_eq!(detect_unit(&u16mm).unwrap(), Some(DepthUnit::Mm));
        let empty = from_f32(
            header.clone(),
            &FloatImage::from_raw(1, 1, vec![f32::NAN]).unwrap(),
        );
        assert_eq!(detect_unit(&empty).unwrap(), None, "nothing to decide by");
        let auto_mm = depth_in_metres(&mm, DepthUnit::Auto, 0.3, 1.0).unwrap();
        let auto_m = depth_in_metres(&m, DepthUnit::Auto, 0.3, 1.0).unwrap();
        assert_eq!(auto_mm.data[0].to_bits(), a.data[0].to_bits());
        assert_eq!(auto_m.data[0].to_bits(), b.data[0].to_bits());
        for d in [&a, &b, &c, &auto_mm, &auto_m] {
            assert!((d.data[0] - 0.65).abs() < 1e-6);
            assert!(d.data[1].is_nan() && d.data[2].is_nan(), "0 and NaN are invalid");
            assert!(d.data[3].is_nan(), "beyond max range");
        }
        let rgb = Image {
            encoding: "rgb8".into(),
            width: 1,
            height: 1,
            step: 3,
            data: vec![0; 3],
            ..Default::default()
        };
        assert_eq!(
            depth_in_metres(&rgb, DepthUnit::Mm, 0.0, 9.0).unwrap_err(),
            RegisterError::NotDepth("rgb8")
        );
        let weird = Image {
            encoding: "64FC1".into(),
            ..rgb
        };
        assert!(depth_in_metres(&weird, DepthUnit::Mm, 0.0, 9.0)
            .unwrap_err()
            .to_string()
            .contains("'64FC1'"));
    }

    #[test]
    fn wrong_size_is_an_error() {
        let err = setup()
            .register(
                &DepthMetres {
                    width: 10,
                    height: 10,
                    data: vec![1.0; 100],
                },
                Mode::Mesh,
            )
            .unwrap_err();
        assert_eq!(
            err,
            RegisterError::SizeMismatch {
                got_w: 10,
                got_h: 10,
                want_w: 80,
                want_h: 60
            }
        );
    }
}
