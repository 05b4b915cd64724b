//! Triangle rasterisation with a z-buffer for pinhole cameras: for every sample, the nearest triangle and
//! its perspective-correct barycentric coordinates. Sample (i, j) of an `ss`× grid sits at pixel
//! coordinates ((i + ½)/ss − ½, (j + ½)/ss − ½), so with ss = 1 samples are pixel centres.

use nalgebra::{Isometry3, Point3, Vector3};
pub use plantstereo_msgs::camera_model::Pinhole;

/// A pinhole camera looking along +z of its frame (x right, y down), placed in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub intrinsics: Pinhole,
    /// Transform from world (ZED-left) coordinates into this camera's frame.
    pub world_to_cam: Isometry3<f64>,
}

impl Camera {
    /// Pixel coordinates and depth of a world point; `None` behind the camera.
    pub fn project(&self, world: &Vector3<f64>) -> Option<(f64, f64, f64)> {
        self.intrinsics
            .project(&(self.world_to_cam * Point3::from(*world)))
    }

    /// The camera centre in world coordinates.
    pub fn centre(&self) -> Vector3<f64> {
        (self.world_to_cam.inverse() * Point3::origin()).coords
    }
}

/// The triangle seen at a sample and where on it (weights of vertices 1 and 2; vertex 0 gets the rest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub triangle: u32,
    pub b1: f32,
    pub b2: f32,
}

/// The result of rasterising a mesh: depth (camera z, +∞ where nothing) and hits, row-major.
#[derive(Debug, Clone)]
pub struct ZBuffer {
    pub width: usize,
    pub height: usize,
    pub depth: Vec<f32>,
    pub hits: Vec<Hit>,
}

const NONE: u32 = u32::MAX;
/// Triangles with a vertex closer than this (m) are skipped; scenes keep well clear of the cameras.
const NEAR: f32 = 0.05;

impl ZBuffer {
    pub fn hit(&self, x: usize, y: usize) -> Option<Hit> {
        let h = self.hits[y * self.width + x];
        (h.triangle != NONE).then_some(h)
    }
}

/// Rasterises `triangles` of `positions` (world coordinates) for `camera` on an `ss`× sample grid.
pub fn rasterize(camera: &Camera, ss: usize, positions: &[Vector3<f64>], triangles: &[[u32; 3]]) -> ZBuffer {
    let k = &camera.intrinsics;
    let (w, h) = (k.width * ss, k.height * ss);
    let mut depth = vec![f32::INFINITY; w * h];
    let mut hits = vec![
        Hit {
            triangle: NONE,
            b1: 0.0,
            b2: 0.0
        };
        w * h
    ];
    let s = ss as f64;
    // Vertices in sample-grid coordinates with camera depth.
    let screen: Vec<[f32; 3]> = positions
        .iter()
        .map(|p| {
            let c = camera.world_to_cam * Point3::from(*p);
            let x = ((k.fx * c.x / c.z + k.cx) + 0.5) * s - 0.5;
            let y = ((k.fy * c.y / c.z + k.cy) + 0.5) * s - 0.5;
            [x as f32, y as f32, c.z as f32]
        })
        .collect();
    for (index, tri) in triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|k| screen[k as usize]);
        if a[2] < NEAR || b[2] < NEAR || c[2] < NEAR {
            continue;
        }
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if area.abs() < 1e-9 {
            continue;
        }
        let min_x = a[0].min(b[0]).min(c[0]).floor().max(0.0) as i64;
        let max_x = a[0].max(b[0]).max(c[0]).ceil().min(w as f32 - 1.0) as i64;
        let min_y = a[1].min(b[1]).min(c[1]).floor().max(0.0) as i64;
        let max_y = a[1].max(b[1]).max(c[1]).ceil().min(h as f32 - 1.0) as i64;
        if min_x > max_x || min_y > max_y {
            continue;
        }
        let inv_area = 1.0 / area;
        let (iza, izb, izc) = (1.0 / a[2], 1.0 / b[2], 1.0 / c[2]);
        for y in min_y..=max_y {
            let py = y as f32;
            let row = y as usize * w;
            for x in min_x..=max_x {
                let px = x as f32;
                // Edge functions, normalised: barycentric weights of a, b, c in screen space.
                let la = ((c[0] - b[0]) * (py - b[1]) - (c[1] - b[1]) * (px - b[0])) * inv_area;
                let lb = ((a[0] - c[0]) * (py - c[1]) - (a[1] - c[1]) * (px - c[0])) * inv_area;
                let lc = 1.0 - la - lb;
                if la < 0.0 || lb < 0.0 || lc < 0.0 {
                    continue;
                }
                let inv_z = la * iza + lb * izb + lc * izc;
                let z = 1.0 / inv_z;
                let k = row + x as usize;
                if z < depth[k] {
                    depth[k] = z;
                    hits[k] = Hit {
                        triangle: index as u32,
                        b1: lb * izb * z,
                        b2: lc * izc * z,
                    };
                }
            }
        }
    }
    ZBuffer {
        width: w,
        height: h,
        depth,
        hits,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera {
            intrinsics: Pinhole {
                fx: 100.0,
                fy: 100.0,
                cx: 50.0,
                cy: 40.0,
                width: 100,
                height: 80,
            },
            world_to_cam: Isometry3::identity(),
        }
    }

    fn quad(z: f64, half: f64) -> (Vec<Vector3<f64>>, Vec<[u32; 3]>) {
        let p = vec![
            Vector3::new(-half, -half, z),
            Vector3::new(half, -half, z),
            Vector3::new(half, half, z),
            Vector3::new(-half, half, z),
        ];
        (p, vec![[0, 1, 2], [0, 2, 3]])
    }

    #[test]
    fn nearest_surface_wins_and_depth_is_exact() {
        let (mut p, mut t) = quad(2.0, 5.0);
        let (p2, t2) = quad(1.0, 0.1);
        t.extend(t2.iter().map(|tri| tri.map(|k| k + 4)));
        p.extend(p2);
        let zb = rasterize(&camera(), 1, &p, &t);
        assert_eq!(
            zb.depth[40 * 100 + 50],
            1.0,
            "the small near quad covers the centre"
        );
        assert!(zb.hit(50, 40).unwrap().triangle >= 2);
        assert_eq!(zb.depth[5 * 100 + 5], 2.0);
        // The near quad spans ±0.1 m at 1 m: ±10 px around the principal point.
        assert_eq!(zb.depth[40 * 100 + 59], 1.0);
        assert_eq!(zb.depth[40 * 100 + 61], 2.0);
    }

    #[test]
    fn slanted_plane_depth_is_perspective_correct() {
        // Plane z = 1 + 0.5·x: along the row through cy, depth at pixel u solves z = 1 + 0.5·(u−cx)/fx·z.
        let p = vec![
            Vector3::new(-1.0, -1.0, 0.5),
            Vector3::new(1.0, -1.0, 1.5),
            Vector3::new(1.0, 1.0, 1.5),
            Vector3::new(-1.0, 1.0, 0.5),
        ];
        let zb = rasterize(&camera(), 1, &p, &[[0, 1, 2], [0, 2, 3]]);
        for u in [10usize, 50, 90] {
            let r = (u as f64 - 50.0) / 100.0;
            let exact = 1.0 / (1.0 - 0.5 * r);
            assert!((zb.depth[40 * 100 + u] as f64 - exact).abs() < 1e-5, "u={u}");
        }
    }

    #[test]
    fn supersampled_grid_covers_the_same_pixels() {
        let (p, t) = quad(1.0, 0.1);
        let zb = rasterize(&camera(), 2, &p, &t);
        assert_eq!((zb.width, zb.height), (200, 160));
        let covered = zb.depth.iter().filter(|d| d.is_finite()).count();
        assert!((covered as i64 - 4 * 400).abs() <= 4 * 84, "{covered}");
    }
}
