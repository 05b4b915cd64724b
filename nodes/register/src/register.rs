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
    /// Millimetres, as the Mech-Eye driver publishes.
    Mm,
    /// Metres (REP 118).
    M,
}

/// A pinhole camera (no distortion: the images are rectified or the driver undistorts).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: usize,
    pub height: usize,
}

/// Why a depth image cannot be registered.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RegisterError {
    #[error("depth image: {0}")]
    Image(#[from] ImageError),
    #[error("depth image encoding {0} is not a depth encoding: expected 32FC1 (mm or m) or 16UC1 (mm)")]
    NotDepth(&'static str),
    #[error("depth image is {got_w}×{got_h} but the depth camera_info says {want_w}×{want_h}")]
    SizeMismatch { got_w: usize, got_h: usize, want_w: usize, want_h: usize },
}

/// A depth image in metres, NaN where invalid (NaN, 0, or outside `[min, max]`).
#[derive(Debug, Clone, PartialEq)]
pub struct DepthMetres {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

/// Reads a depth image: 32FC1 in `unit`, or 16UC1 in millimetres; invalid values become NaN.
pub fn depth_in_metres(image: &Image, unit: DepthUnit, min: f32, max: f32) -> Result<DepthMetres, RegisterError> {
    let view = ImageView::new(image)?;
    let data: Vec<f32> = match view.encoding {
        Encoding::F32 => {
            let scale = if unit == DepthUnit::Mm { 1e-3 } else { 1.0 };
            view.to_f32()?.into_raw().into_iter().map(|v| v * scale).collect()
        }
        Encoding::U16 => view.to_u16()?.into_raw().into_iter().map(|v| v as f32 * 1e-3).collect(),
        other => return Err(RegisterError::NotDepth(other.as_str())),
    };
    let data = data.into_iter().map(|z| if z > 0.0 && z >= min && z <= max { z } else { f32::NAN }).collect();
    Ok(DepthMetres { width: view.width, height: view.height, data })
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

/// Everything registration needs; build once per camera setup (it caches the depth camera's rays).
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
    /// R·K⁻¹·(u, v, 1) for every depth pixel: P_zed = ray·Z + t.
    rays: Vec<[f32; 3]>,
}

impl Registration {
    pub fn new(depth_camera: Pinhole, zed: Pinhole, mech_to_zed: Isometry3<f64>, focal: f64, baseline: f64, max_jump: f64) -> Self {
        let r = mech_to_zed.rotation;
        let mut rays = Vec::with_capacity(depth_camera.width * depth_camera.height);
        for v in 0..depth_camera.height {
            for u in 0..depth_camera.width {
                let ray = Vector3::new((u as f64 - depth_camera.cx) / depth_camera.fx, (v as f64 - depth_camera.cy) / depth_camera.fy, 1.0);
                let d = r * ray;
                rays.push([d.x as f32, d.y as f32, d.z as f32]);
            }
        }
        Registration { depth_camera, zed, mech_to_zed, focal, baseline, max_jump, rays }
    }

    /// Registers `depth` onto the ZED-left grid.
    pub fn register(&self, depth: &DepthMetres, mode: Mode) -> Result<Registered, RegisterError> {
        let cam = &self.depth_camera;
        if (depth.width, depth.height) != (cam.width, cam.height) {
            return Err(RegisterError::SizeMismatch { got_w: depth.width, got_h: depth.height, want_w: cam.width, want_h: cam.height });
        }
        let (w, h) = (self.zed.width, self.zed.height);
        let mut zbuf = vec![f32::INFINITY; w * h];
        // Eqs. 2–4 for every valid depth pixel: ZED-left pixel coordinates and depth (NaN if invalid).
        let t = self.mech_to_zed.translation.vector.map(|v| v as f32);
        let (fx, fy, cx, cy) = (self.zed.fx as f32, self.zed.fy as f32, self.zed.cx as f32, self.zed.cy as f32);
        let projected: Vec<[f32; 3]> = depth
            .data
            .iter()
            .zip(&self.rays)
            .map(|(&z, ray)| {
                let p = [ray[0] * z + t.x, ray[1] * z + t.y, ray[2] * z + t.z];
                if z.is_nan() || p[2] <= 0.0 {
                    return [f32::NAN; 3];
                }
                let inv = 1.0 / p[2];
                [fx * p[0] * inv + cx, fy * p[1] * inv + cy, p[2]]
            })
            .collect();
        match mode {
            Mode::Nearest => {
                for p in &projected {
                    if p[2].is_nan() {
                        continue;
                    }
                    let (x, y) = (p[0].round(), p[1].round());
                    if x >= 0.0 && y >= 0.0 && (x as usize) < w && (y as usize) < h {
                        let k = y as usize * w + x as usize;
                        zbuf[k] = zbuf[k].min(p[2]);
                    }
                }
            }
            Mode::Mesh => self.rasterize_mesh(&projected, &mut zbuf),
        }
        let fb = (self.focal * self.baseline) as f32;
        let depth: Vec<f32> = zbuf.into_iter().map(|z| if z.is_finite() { z } else { f32::NAN }).collect();
        let disparity = depth.iter().map(|&z| fb / z).collect();
        Ok(Registered { width: w, height: h, depth, disparity })
    }

    fn rasterize_mesh(&self, projected: &[[f32; 3]], zbuf: &mut [f32]) {
        let (dw, dh) = (self.depth_camera.width, self.depth_camera.height);
        let (w, h) = (self.zed.width as i64, self.zed.height as i64);
        let max_ratio = 1.0 + self.max_jump as f32;
        for v in 0..dh - 1 {
            for u in 0..dw - 1 {
                let k = v * dw + u;
                let quad = [projected[k], projected[k + 1], projected[k + dw], projected[k + dw + 1]];
                // Most quads are smaller than a ZED pixel and hold no pixel centre: reject them first.
                let (mut min_x, mut max_x, mut min_y, mut max_y) = (f32::INFINITY, f32::NEG_INFINITY, f32::INFINITY, f32::NEG_INFINITY);
                let mut valid = 0;
                for p in &quad {
                    if !p[2].is_nan() {
                        valid += 1;
                        min_x = min_x.min(p[0]);
                        max_x = max_x.max(p[0]);
                        min_y = min_y.min(p[1]);
                        max_y = max_y.max(p[1]);
                    }
                }
                if valid < 3 || min_x.ceil() > max_x.floor() || min_y.ceil() > max_y.floor() {
                    continue;
                }
                let [a, b, c, d] = quad;
                let triangles: [Option<[[f32; 3]; 3]>; 2] = match (a[2].is_nan(), b[2].is_nan(), c[2].is_nan(), d[2].is_nan()) {
                    (false, false, false, false) => [Some([a, b, d]), Some([a, d, c])],
                    (true, _, _, _) => [Some([b, d, c]), None],
                    (_, true, _, _) => [Some([a, d, c]), None],
                    (_, _, true, _) => [Some([a, b, d]), None],
                    _ => [Some([a, b, c]), None],
                };
                for tri in triangles.into_iter().flatten() {
                    let (zmin, zmax) = (tri[0][2].min(tri[1][2]).min(tri[2][2]), tri[0][2].max(tri[1][2]).max(tri[2][2]));
                    if zmax > zmin * max_ratio {
                        continue; // spans a depth discontinuity: would stretch across the gap
                    }
                    draw_triangle(tri, w, h, zbuf);
                }
            }
        }
    }
}

/// Fills the pixel centres inside a triangle (screen x, y and depth z per vertex) with its
/// perspective-correct depth where it is nearer than what the z-buffer holds.
fn draw_triangle(tri: [[f32; 3]; 3], w: i64, h: i64, zbuf: &mut [f32]) {
    let [a, b, c] = tri;
    let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    if area.abs() < 1e-12 {
        return;
    }
    let x0 = (a[0].min(b[0]).min(c[0]).ceil() as i64).max(0);
    let x1 = (a[0].max(b[0]).max(c[0]).floor() as i64).min(w - 1);
    let y0 = (a[1].min(b[1]).min(c[1]).ceil() as i64).max(0);
    let y1 = (a[1].max(b[1]).max(c[1]).floor() as i64).min(h - 1);
    let inv_area = 1.0 / area;
    // A little slack keeps pixel centres on shared edges from falling between two triangles.
    const EDGE: f32 = -1e-5;
    for y in y0..=y1 {
        let py = y as f32;
        for x in x0..=x1 {
            let px = x as f32;
            let la = ((c[0] - b[0]) * (py - b[1]) - (c[1] - b[1]) * (px - b[0])) * inv_area;
            let lb = ((a[0] - c[0]) * (py - c[1]) - (a[1] - c[1]) * (px - c[0])) * inv_area;
            let lc = 1.0 - la - lb;
            if la < EDGE || lb < EDGE || lc < EDGE {
                continue;
            }
            // 1/Z is linear in screen space for a planar triangle: interpolate it, invert.
            let z = 1.0 / (la / a[2] + lb / b[2] + lc / c[2]);
            let k = (y * w + x) as usize;
            if z < zbuf[k] {
                zbuf[k] = z;
            }
        }
    }
}

/// Eq. 2–4 for one point (used by tests and the calibration report): depth pixel (u, v) at depth z (m)
/// → ZED-left pixel and depth.
pub fn map_point(reg: &Registration, u: f64, v: f64, z: f64) -> (f64, f64, f64) {
    let c = &reg.depth_camera;
    let p = reg.mech_to_zed * Point3::new((u - c.cx) / c.fx * z, (v - c.cy) / c.fy * z, z);
    (reg.zed.fx * p.x / p.z + reg.zed.cx, reg.zed.fy * p.y / p.z + reg.zed.cy, p.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use plantstereo_msgs::image_view::{from_f32, from_u16, FloatImage, U16Image};
    use plantstereo_msgs::std_msgs::Header;

    fn setup_at(tx: f64) -> Registration {
        let depth = Pinhole { fx: 200.0, fy: 200.0, cx: 40.0, cy: 30.0, width: 80, height: 60 };
        let zed = Pinhole { fx: 100.0, fy: 100.0, cx: 20.0, cy: 15.0, width: 40, height: 30 };
        Registration::new(depth, zed, Isometry3::translation(tx, 0.0, 0.0), 100.0, 0.12, 0.03)
    }

    fn setup() -> Registration {
        setup_at(0.01)
    }

    fn plane(z: f32) -> DepthMetres {
        DepthMetres { width: 80, height: 60, data: vec![z; 80 * 60] }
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
        assert!(zs.iter().all(|z| (z - 0.5).abs() < 1e-5 || (z - 0.8).abs() < 1e-5), "no stretched triangle in between");
        assert!(zs.iter().any(|z| (z - 0.5).abs() < 1e-5) && zs.iter().any(|z| (z - 0.8).abs() < 1e-5));
        // Seen from 5 cm to the other side, leaf and soil overlap in ZED-left: the leaf must win there.
        let occluding = setup_at(0.05).register(&depth, Mode::Mesh).unwrap();
        for x in 27..=29 {
            assert!((occluding.depth[15 * 40 + x] - 0.5).abs() < 1e-5, "x={x}: {}", occluding.depth[15 * 40 + x]);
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
        let mm = from_f32(header.clone(), &FloatImage::from_raw(2, 2, vec![650.0, 0.0, f32::NAN, 1200.0]).unwrap());
        let m = from_f32(header.clone(), &FloatImage::from_raw(2, 2, vec![0.65, 0.0, f32::NAN, 1.2]).unwrap());
        let u16mm = from_u16(header.clone(), &U16Image::from_raw(2, 2, vec![650, 0, 0, 1200]).unwrap());
        let a = depth_in_metres(&mm, DepthUnit::Mm, 0.3, 1.0).unwrap();
        let b = depth_in_metres(&m, DepthUnit::M, 0.3, 1.0).unwrap();
        let c = depth_in_metres(&u16mm, DepthUnit::Mm, 0.3, 1.0).unwrap();
        for d in [&a, &b, &c] {
            assert!((d.data[0] - 0.65).abs() < 1e-6);
            assert!(d.data[1].is_nan() && d.data[2].is_nan(), "0 and NaN are invalid");
            assert!(d.data[3].is_nan(), "beyond max range");
        }
        let rgb = Image { encoding: "rgb8".into(), width: 1, height: 1, step: 3, data: vec![0; 3], ..Default::default() };
        assert_eq!(depth_in_metres(&rgb, DepthUnit::Mm, 0.0, 9.0).unwrap_err(), RegisterError::NotDepth("rgb8"));
        let weird = Image { encoding: "64FC1".into(), ..rgb };
        assert!(depth_in_metres(&weird, DepthUnit::Mm, 0.0, 9.0).unwrap_err().to_string().contains("'64FC1'"));
    }

    #[test]
    fn wrong_size_is_an_error() {
        let err = setup().register(&DepthMetres { width: 10, height: 10, data: vec![1.0; 100] }, Mode::Mesh).unwrap_err();
        assert_eq!(err, RegisterError::SizeMismatch { got_w: 10, got_h: 10, want_w: 80, want_h: 60 });
    }
}
