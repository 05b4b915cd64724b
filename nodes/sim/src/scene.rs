//! A scene: the camera rig (ZED left/right, Mech-Mind and its projector), the soil plane with an optional
//! pot, one plant, an optional calibration chessboard, and the textures they are painted with; frames
//! turn the plant about its base.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::config::{BoardConfig, SceneConfig, ZedPublish, HD2K};
use crate::mesh::{Material, Mesh};
use crate::noise::{fbm, value_noise, Texture};
use crate::raster::{Camera, Pinhole};
use crate::rng::{hash64, Rng};

/// The cameras, all in ZED-left (world) coordinates.
#[derive(Debug, Clone)]
pub struct Rig {
    pub left: Camera,
    pub right: Camera,
    pub mech: Camera,
    /// The Mech-Mind's structured-light projector: what it does not light has no depth.
    pub projector: Camera,
    pub focal: f64,
    pub baseline: f64,
    /// With `publish: paper_crop`, the crop's top-left corner in the HD2K image.
    pub crop: Option<[u32; 2]>,
    /// The ray (ZED-left, unit) through the centre of the paper's crop: where the scene is laid out,
    /// whatever the driver publishes of it.
    pub view_centre: Vector3<f64>,
    /// P_zed = mech_to_zed · P_mech.
    pub mech_to_zed: Isometry3<f64>,
}

impl Rig {
    pub fn new(config: &SceneConfig) -> Self {
        let z = &config.zed;
        let mech_to_zed = config.mech_to_zed();
        let k = Matrix3::from_row_slice(&config.mech.k);
        let crop = z.crop.unwrap_or_else(|| {
            // Centre the paper's crop on where the Mech-Mind's optical axis meets the scene.
            let (w, h) = z.crop_size();
            let centre = mech_to_zed * Point3::new(0.0, 0.0, config.scene.ground_distance_m);
            let u = z.f * centre.x / centre.z + z.cx_full - w as f64 / 2.0;
            let v = z.f * centre.y / centre.z + z.cy_full - h as f64 / 2.0;
            let clamp = |x: f64, max: u32| x.round().clamp(0.0, max as f64) as u32;
            [clamp(u, HD2K.0 - w), clamp(v, HD2K.1 - h)]
        });
        let imaging = z.imaging(crop);
        let (w, h) = z.crop_size();
        let view_centre = Vector3::new(
            (crop[0] as f64 + w as f64 / 2.0 - z.cx_full) / z.f,
            (crop[1] as f64 + h as f64 / 2.0 - z.cy_full) / z.f,
            1.0,
        )
        .normalize();
        let zed = |offset: f64| Camera {
            intrinsics: Pinhole {
                fx: imaging.f,
                fy: imaging.f,
                cx: imaging.cx,
                cy: imaging.cy,
                width: imaging.width as usize,
                height: imaging.height as usize,
            },
            world_to_cam: Isometry3::translation(-offset, 0.0, 0.0),
        };
        let mech = Camera {
            intrinsics: Pinhole {
                fx: k[(0, 0)],
                fy: k[(1, 1)],
                cx: k[(0, 2)],
                cy: k[(1, 2)],
                width: config.mech.width as usize,
                height: config.mech.height as usize,
            },
            world_to_cam: mech_to_zed.inverse(),
        };
        // The projector sits beside the Mech-Mind camera and aims at the same working distance.
        let from = Vector3::from(config.mech.projector_offset_mm) * 1e-3;
        let target = Vector3::new(0.0, 0.0, config.scene.ground_distance_m);
        let forward = (target - from).normalize();
        let right = Vector3::y().cross(&forward).normalize();
        let down = forward.cross(&right);
        let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[right, down, forward]));
        let projector_in_mech = Isometry3::from_parts(
            Translation3::from(from),
            UnitQuaternion::from_rotation_matrix(&rotation),
        );
        let projector = Camera {
            intrinsics: Pinhole {
                fx: 1100.0,
                fy: 1100.0,
                cx: 640.0,
                cy: 400.0,
                width: 1280,
                height: 800,
            },
            world_to_cam: (mech_to_zed * projector_in_mech).inverse(),
        };
        Rig {
            left: zed(0.0),
            right: zed(z.baseline),
            mech,
            projector,
            focal: imaging.f,
            baseline: z.baseline,
            crop: (z.publish == ZedPublish::PaperCrop).then_some(crop),
            view_centre,
            mech_to_zed,
        }
    }
}

/// The soil plane: a point on it (the plant's base) and an orthonormal frame with `up` towards the cameras.
#[derive(Debug, Clone, Copy)]
pub struct Ground {
    pub base: Vector3<f64>,
    pub up: Vector3<f64>,
    pub e1: Vector3<f64>,
    pub e2: Vector3<f64>,
}

impl Ground {
    /// World coordinates of plant/ground-frame coordinates (x, y on the ground, z up).
    pub fn to_world(&self, local: &Vector3<f64>) -> Vector3<f64> {
        self.base + self.e1 * local.x + self.e2 * local.y + self.up * local.z
    }

    /// Signed height of a world point above the plane.
    pub fn height_of(&self, world: &Vector3<f64>) -> f64 {
        (world - self.base).dot(&self.up)
    }
}

/// A chessboard placed in the scene: its inner corner (0, 0) and the world directions of its columns
/// and rows; corner (row r, column c) lies at `origin + (c·x + r·y)·square`.
#[derive(Debug, Clone, Copy)]
pub struct Board {
    pub rows: usize,
    pub cols: usize,
    pub square: f64,
    pub origin: Vector3<f64>,
    pub x: Vector3<f64>,
    pub y: Vector3<f64>,
}

impl Board {
    /// White margin beyond the outer squares, in squares.
    const MARGIN: f64 = 0.75;

    fn place(config: &BoardConfig, rig: &Rig) -> Self {
        let to_world = rig.mech_to_zed;
        let (x0, y0) = (to_world.rotation * Vector3::x(), to_world.rotation * Vector3::y());
        let tilt = Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(x0),
            config.tilt_deg[0].to_radians(),
        ) * Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(y0),
            config.tilt_deg[1].to_radians(),
        );
        let (x, y) = (tilt * x0, tilt * y0);
        let centre = to_world * Point3::new(0.0, 0.0, config.distance_m);
        let [rows, cols] = config.inner_corners.map(|n| n as usize);
        let square = config.square_mm * 1e-3;
        let origin =
            centre.coords - x * square * (cols - 1) as f64 / 2.0 - y * square * (rows - 1) as f64 / 2.0;
        Board {
            rows,
            cols,
            square,
            origin,
            x,
            y,
        }
    }

    /// The inner corners in world coordinates, row by row.
    pub fn corners(&self) -> Vec<Vector3<f64>> {
        (0..self.rows)
            .flat_map(|r| (0..self.cols).map(move |c| (r, c)))
            .map(|(r, c)| self.origin + (self.x * c as f64 + self.y * r as f64) * self.square)
            .collect()
    }

    /// The board as a flat sheet: texture coordinates are board coordinates in squares (corner (0, 0) at
    /// the origin), which the renderer turns into black and white.
    fn mesh(&self) -> Mesh {
        let (x_min, y_min) = (-1.0 - Self::MARGIN, -1.0 - Self::MARGIN);
        let (x_max, y_max) = (self.cols as f64 + Self::MARGIN, self.rows as f64 + Self::MARGIN);
        let mut mesh = Mesh::default();
        mesh.add_sheet(Material::Board, 4, 4, |u, v| {
            let (bx, by) = (x_min + u * (x_max - x_min), y_min + v * (y_max - y_min));
            (
                self.origin + (self.x * bx + self.y * by) * self.square,
                [bx as f32, by as f32],
            )
        });
        mesh
    }
}

/// How black the board is over a square of side `width` (in squares) centred on board coordinates
/// (bx, by) (in squares, corner (0, 0) at the origin): the squares inside the outer corners ±1
/// alternate, square (−1, −1) black, and the margin beyond is white. The checker is the product of two
/// square waves, so its box average is the product of theirs, each a difference of triangle waves.
pub fn board_blackness(board: &Board, bx: f64, by: f64, width: f64) -> f64 {
    let inside = (-1.0..board.cols as f64).contains(&bx) && (-1.0..board.rows as f64).contains(&by);
    if !inside {
        return 0.0;
    }
    // The primitive of the square wave that is +1 on [0, 1) and −1 on [1, 2).
    let triangle = |x: f64| 1.0 - (x.rem_euclid(2.0) - 1.0).abs();
    let h = (width / 2.0).max(1e-9);
    let wave = |x: f64| (triangle(x + h) - triangle(x - h)) / (2.0 * h);
    (1.0 + wave(bx) * wave(by)) / 2.0
}

/// Everything needed to render any frame of the scene.
#[derive(Debug, Clone)]
pub struct Scene {
    pub config: SceneConfig,
    pub rig: Rig,
    pub ground: Ground,
    /// Soil and pot, in world coordinates.
    statics: Mesh,
    /// The plant in its own frame (base at the origin, z up).
    plant: Mesh,
    /// Soil colour: 1024² texels of 1.2 mm.
    pub soil: Texture,
    /// Fine detail shared by every surface: 1024² texels of 0.35 mm (period 36 cm, beyond any disparity).
    pub detail: Texture,
    /// The plant's true height above the ground (m).
    pub plant_height: f64,
    /// The calibration chessboard, when the scene has one.
    pub board: Option<Board>,
}

pub const SOIL_TEXEL_M: f64 = 0.0012;
pub const DETAIL_TEXEL_M: f64 = 0.00035;

impl Scene {
    pub fn build(config: &SceneConfig) -> Self {
        let rig = Rig::new(config);
        let rng = Rng::new(config.seed);
        let layout = &config.scene;
        // The ground meets the view centre (the paper crop's, at HD2K) at `ground_distance_m`, tilted so
        // the top of the image is farther: one world, whatever the ZED publishes of it.
        let centre_ray = rig.view_centre;
        let base = centre_ray * layout.ground_distance_m;
        let tilt = layout.ground_tilt_deg.to_radians();
        let facing = -centre_ray;
        let up = Rotation3::from_axis_angle(&Vector3::x_axis(), -tilt) * facing;
        let e1 = (Vector3::x() - up * up.x).normalize();
        let e2 = up.cross(&e1);
        let ground = Ground { base, up, e1, e2 };

        let mut statics = Mesh::default();
        let half = 0.75;
        statics.add_sheet(Material::Soil, 24, 24, |u, v| {
            let (x, y) = ((u * 2.0 - 1.0) * half, (v * 2.0 - 1.0) * half);
            (ground.to_world(&Vector3::new(x, y, 0.0)), [x as f32, y as f32])
        });
        let mut plant_base_height = 0.0;
        if layout.pot {
            let (radius, height) = (0.09, 0.07);
            statics.add_sheet(Material::Pot, 48, 4, |u, v| {
                let a = u * std::f64::consts::TAU;
                let r = radius * (0.82 + 0.18 * v);
                (
                    ground.to_world(&Vector3::new(r * a.cos(), r * a.sin(), height * v)),
                    [u as f32, v as f32],
                )
            });
            statics.add_sheet(Material::Soil, 48, 6, |u, v| {
                let a = u * std::f64::consts::TAU;
                let r = radius * 0.97 * v;
                let local = Vector3::new(r * a.cos(), r * a.sin(), height - 0.012);
                (ground.to_world(&local), [local.x as f32, local.y as f32])
            });
            plant_base_height = height - 0.012;
        }
        // Solid textures follow the surfaces: soil in ground coordinates, so overwrite build positions.
        for (tex, uv) in statics.tex_pos.iter_mut().zip(&statics.uvs) {
            *tex = [uv[0], uv[1], 0.0];
        }
        let board = layout.board.as_ref().map(|b| Board::place(b, &rig));
        if let Some(board) = &board {
            statics.append(&board.mesh());
        }
        let mut plant_rng = rng.fork(1);
        let mut plant = crate::plants::build(
            layout.plant,
            layout.plant_height_m - plant_base_height,
            &mut plant_rng,
        );
        for p in &mut plant.positions {
            p.z += plant_base_height;
        }
        for t in &mut plant.tex_pos {
            t[2] += plant_base_height as f32;
        }
        let plant_height = plant.positions.iter().map(|p| p.z).fold(f64::MIN, f64::max);

        let soil_seed = rng.fork(2).next_u64();
        let pebbles = layout.pebbles;
        let soil = Texture::from_fn(1024, |x, y| {
            soil_colour(
                soil_seed,
                x as f64 * SOIL_TEXEL_M,
                y as f64 * SOIL_TEXEL_M,
                pebbles,
            )
        });
        let detail_seed = rng.fork(3).next_u64();
        let detail = Texture::from_fn(1024, |x, y| {
            // Energy down to the pixel scale (≈ 0.6 mm at the leaves): stereo needs it, as on real leaves.
            let (u, v) = (x as f64 / 3.0, y as f64 / 3.0);
            let fine = value_noise(detail_seed, u, v) * 0.45
                + value_noise(detail_seed ^ 1, u * 2.1, v * 2.1) * 0.35
                + fbm(detail_seed ^ 2, u / 3.0, v / 3.0, 2) * 0.2;
            let n = fine as f32;
            [n, n, n]
        });
        Scene {
            config: config.clone(),
            rig,
            ground,
            statics,
            plant,
            soil,
            detail,
            plant_height,
            board,
        }
    }

    /// The scene's mesh at frame `index`: the plant turned by `rotation_deg_per_frame · index` about its base.
    pub fn frame_mesh(&self, index: u32) -> Mesh {
        let angle = (self.config.frames.rotation_deg_per_frame * index as f64).to_radians();
        let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), angle);
        let mut plant = self.plant.clone();
        for (p, n) in plant.positions.iter_mut().zip(plant.normals.iter_mut()) {
            *p = self.ground.to_world(&(turn * *p));
            let local_n = turn * *n;
            *n = self.ground.e1 * local_n.x + self.ground.e2 * local_n.y + self.ground.up * local_n.z;
        }
        let mut mesh = self.statics.clone();
        mesh.append(&plant);
        mesh
    }
}

/// Soil: brown with large and small variations, grain, and scattered pebbles; (x, y) in metres.
fn soil_colour(seed: u64, x: f64, y: f64, pebbles: bool) -> [f32; 3] {
    let large = fbm(seed, x / 0.05, y / 0.05, 3);
    let medium = fbm(seed ^ 1, x / 0.008, y / 0.008, 3);
    let grain = value_noise(seed ^ 2, x / 0.0015, y / 0.0015);
    let shade = 0.55 + 0.35 * large + 0.25 * (medium - 0.5) + 0.3 * (grain - 0.5);
    let mut colour = [0.42 * shade, 0.30 * shade, 0.20 * shade];
    if pebbles {
        let cell = 0.012;
        let (cx, cy) = ((x / cell).floor(), (y / cell).floor());
        for dy in -1..=1 {
            for dx in -1..=1 {
                let (i, j) = (cx as i64 + dx, cy as i64 + dy);
                let h = hash64(
                    seed ^ 0xABCD
                        ^ (i as u64).wrapping_mul(0x9E37_79B9)
                        ^ (j as u64).wrapping_mul(0x85EB_CA6B_0000_0001),
                );
                if h % 100 >= 22 {
                    continue;
                }
                let px = (i as f64 + ((h >> 8) & 0xFFFF) as f64 / 65536.0) * cell;
                let py = (j as f64 + ((h >> 24) & 0xFFFF) as f64 / 65536.0) * cell;
                let r = 0.0015 + 0.0035 * ((h >> 40) & 0xFF) as f64 / 255.0;
                let d = ((x - px).powi(2) + (y - py).powi(2)).sqrt() / r;
                if d < 1.0 {
                    let tone = 0.28 + 0.3 * ((h >> 48) & 0xFF) as f64 / 255.0;
                    let dome = (1.0 - d * d).sqrt() * 0.35 + 0.65;
                    let grit = 0.85 + 0.3 * grain;
                    let v = tone * dome * grit;
                    colour = [v * 1.05, v, v * 0.85];
                }
            }
        }
    }
    colour.map(|c| c as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rig_matches_the_papers_geometry() {
        let config = SceneConfig::from_yaml("zed: {publish: paper_crop}", "crop.yaml").unwrap();
        let scene = Scene::build(&config);
        let rig = &scene.rig;
        // Plants at 0.65–0.85 m give disparities of ~200–260 px at HD2K.
        let d = |z: f64| rig.focal * rig.baseline / z;
        assert!((d(0.65) - 259.0).abs() < 1.0 && (d(0.85) - 198.0).abs() < 1.0);
        assert_eq!(rig.right.centre(), Vector3::new(0.1216, 0.0, 0.0));
        // The crop lies inside the HD2K image and the Mech-Mind sees the crop centre.
        let [x, y] = rig.crop.unwrap();
        assert!(x + 1046 <= HD2K.0 && y + 606 <= HD2K.1);
        let (u, v, _) = rig.left.project(&scene.ground.base).unwrap();
        assert!((u - 523.0).abs() < 60.0 && (v - 303.0).abs() < 60.0, "({u}, {v})");
        // The whole half-HD2K frame (the default): half the focal length, the depth camera inside it.
        let whole = Scene::build(&SceneConfig::default());
        assert!((whole.rig.focal - 692.2).abs() < 1e-9 && whole.rig.crop.is_none());
        assert_eq!(
            (whole.ground.base, whole.plant_height),
            (scene.ground.base, scene.plant_height),
            "one world"
        );
        let (u, v, _) = whole.rig.left.project(&scene.ground.base).unwrap();
        assert!(
            (0.0..1104.0).contains(&u) && (0.0..621.0).contains(&v),
            "({u}, {v})"
        );
        let (u, v, _) = rig.mech.project(&scene.ground.base).unwrap();
        assert!(
            (0.0..1920.0).contains(&u) && (0.0..1200.0).contains(&v),
            "({u}, {v})"
        );
        assert!((scene.plant_height - 0.17).abs() < 1e-9);
        assert!(scene.ground.up.z < 0.0, "ground faces the cameras");
    }

    #[test]
    fn the_board_is_a_chessboard_averaged_over_the_footprint() {
        let config: SceneConfig = SceneConfig::from_yaml("scene: {board: {}}", "b.yaml").unwrap();
        let scene = Scene::build(&config);
        let board = scene.board.unwrap();
        assert_eq!(board.corners().len(), 88);
        // Corner (0, 0) on the depth camera's axis side, 15 mm steps along rows and columns.
        let c = board.corners();
        assert!(
            ((c[1] - c[0]).norm() - 0.015).abs() < 1e-12 && ((c[11] - c[0]).norm() - 0.015).abs() < 1e-12
        );
        let black = |x, y, width| board_blackness(&board, x, y, width);
        let near = |a: f64, b: f64| (a - b).abs() < 1e-9;
        assert!(
            near(black(-0.5, -0.5, 0.01), 1.0)
                && near(black(0.5, -0.5, 0.01), 0.0)
                && near(black(0.5, 0.5, 0.01), 1.0)
        );
        assert_eq!(
            (black(-1.2, 0.5, 0.01), black(11.3, 3.5, 0.01)),
            (0.0, 0.0),
            "the margin is white"
        );
        // At a corner a footprint covers two black and two white quarters; across an edge, its share
        // (three quarters of this one on black square (0, 0), one on white (−1, 0)).
        assert!(near(black(0.0, 0.0, 0.2), 0.5));
        assert!(near(black(0.05, 0.5, 0.2), 0.75));
    }

    #[test]
    fn frames_turn_the_plant_but_not_the_soil() {
        let scene = Scene::build(&SceneConfig::default());
        let (a, b) = (scene.frame_mesh(0), scene.frame_mesh(5));
        assert_eq!(a.positions.len(), b.positions.len());
        let soil = a.materials.iter().position(|m| *m == Material::Soil).unwrap();
        let leaf = a.triangles[a
            .materials
            .iter()
            .position(|m| matches!(m, Material::Leaf(_)))
            .unwrap()][0] as usize;
        assert_eq!(
            a.positions[a.triangles[soil][0] as usize],
            b.positions[b.triangles[soil][0] as usize]
        );
        assert!((a.positions[leaf] - b.positions[leaf]).norm() > 1e-3);
        let h = |m: &Mesh| {
            m.positions[leaf..]
                .iter()
                .map(|p| scene.ground.height_of(p))
                .fold(f64::MIN, f64::max)
        };
        assert!((h(&a) - h(&b)).abs() < 1e-9, "turning keeps the height");
    }
}
