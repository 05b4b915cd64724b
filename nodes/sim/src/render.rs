//! Renders one frame set: the ZED pair (shaded, anti-aliased, noisy), the Mech-Mind depth image (with
//! projector shadows, range limits and noise) and, when asked, its 2D image, and the exact ground truth
//! on ZED-left.

use image::RgbImage;
use nalgebra::Vector3;

use crate::config::InvalidDepth;
use crate::mesh::{Label, Material, Mesh};
use crate::raster::{rasterize, Camera, Hit, ZBuffer};
use crate::rng::{hash64, Rng};
use crate::scene::{board_blackness, Scene, DETAIL_TEXEL_M, SOIL_TEXEL_M};

/// Exact ground truth on the ZED-left image, row-major at its size.
#[derive(Debug, Clone)]
pub struct GroundTruth {
    pub width: usize,
    pub height: usize,
    /// d = f·B/Z at each pixel centre; 0 where nothing was hit.
    pub disparity: Vec<f32>,
    /// ZED-left depth Z (m); 0 where nothing was hit.
    pub depth: Vec<f32>,
    /// [`Label`] per pixel.
    pub labels: Vec<u8>,
    /// The surface point is also seen by the right camera (not occluded there).
    pub visible_right: Vec<bool>,
    /// The surface point has a valid Mech-Mind depth (seen by it and lit by its projector).
    pub visible_mech: Vec<bool>,
    /// Height of the plant above the ground (m).
    pub plant_height: f64,
}

impl GroundTruth {
    /// The true disparity where the depth camera has a depth, NaN elsewhere: what registering its
    /// depth exactly gives on ZED-left (and where the register node's `roi: auto` window is).
    pub fn registered_disparity(&self) -> Vec<f32> {
        self.disparity
            .iter()
            .zip(&self.visible_mech)
            .map(|(d, seen)| if *seen { *d } else { f32::NAN })
            .collect()
    }
}

/// One rendered frame of every camera.
#[derive(Debug, Clone)]
pub struct FrameSet {
    pub index: u32,
    pub left: RgbImage,
    pub right: RgbImage,
    /// Mech-Mind depth in millimetres (invalid = 0 or NaN per the scene file), row-major.
    pub mech_depth_mm: Vec<f32>,
    /// The Mech-Mind's 2D image in the depth camera's pixels, when the scene asks for it
    /// (`mech.color_image`).
    pub mech_image: Option<RgbImage>,
    pub truth: GroundTruth,
}

fn interpolate<T: Copy + Into<Vector3<f64>>>(
    mesh: &Mesh,
    hit: Hit,
    attr: impl Fn(usize) -> T,
) -> Vector3<f64> {
    let t = mesh.triangles[hit.triangle as usize];
    let (b1, b2) = (hit.b1 as f64, hit.b2 as f64);
    attr(t[0] as usize).into() * (1.0 - b1 - b2)
        + attr(t[1] as usize).into() * b1
        + attr(t[2] as usize).into() * b2
}

fn world_point(mesh: &Mesh, hit: Hit) -> Vector3<f64> {
    interpolate(mesh, hit, |k| mesh.positions[k])
}

/// Renders frame `index` of `scene`.
pub fn render(scene: &Scene, index: u32) -> FrameSet {
    let mesh = scene.frame_mesh(index);
    let config = &scene.config;
    let rig = &scene.rig;
    let ss = config.zed.supersampling as usize;
    let rng = Rng::new(config.seed).fork(1000 + index as u64);

    let left_samples = rasterize(&rig.left, ss, &mesh.positions, &mesh.triangles);
    let right_samples = rasterize(&rig.right, ss, &mesh.positions, &mesh.triangles);
    let left = shade(scene, &mesh, &rig.left, &left_samples, ss, 1.0, &mut rng.fork(1));
    let right = shade(
        scene,
        &mesh,
        &rig.right,
        &right_samples,
        ss,
        config.imaging.right_gain,
        &mut rng.fork(2),
    );

    let mech = rasterize(&rig.mech, 1, &mesh.positions, &mesh.triangles);
    let projector = rasterize(&rig.projector, 1, &mesh.positions, &mesh.triangles);
    let mech_depth_mm = mech_depth(scene, &mesh, &mech, &projector, &mut rng.fork(3));
    let mech_image = config.mech.color_image.then(|| {
        let samples = rasterize(&rig.mech, ss, &mesh.positions, &mesh.triangles);
        shade(scene, &mesh, &rig.mech, &samples, ss, 1.0, &mut rng.fork(4))
    });

    let truth = ground_truth(scene, &mesh, &mech_depth_mm);
    FrameSet {
        index,
        left,
        right,
        mech_depth_mm,
        mech_image,
        truth,
    }
}

/// Albedo (0–1 RGB) of a surface point; `footprint` is the sample's size on the surface (m), over
/// which sharp prints (the chessboard) are averaged, as a sensor pixel integrates them.
fn albedo(scene: &Scene, material: Material, uv: [f32; 2], tex: &Vector3<f64>, footprint: f64) -> [f32; 3] {
    let detail = scene.detail.sample(
        (tex.x + 0.7 * tex.z) / DETAIL_TEXEL_M,
        (tex.y - 0.4 * tex.z) / DETAIL_TEXEL_M,
    )[0];
    let detail = 0.35 + 1.3 * detail;
    match material {
        Material::Soil => {
            let c = scene.soil.sample(tex.x / SOIL_TEXEL_M, tex.y / SOIL_TEXEL_M);
            c.map(|v| v * detail)
        }
        Material::Pot => [0.62 * detail, 0.33 * detail, 0.21 * detail],
        Material::Stem => [0.30 * detail, 0.45 * detail, 0.16 * detail],
        Material::Board => {
            let board = scene
                .board
                .as_ref()
                .expect("a board material comes with the scene's board");
            let black = board_blackness(board, uv[0] as f64, uv[1] as f64, footprint / board.square);
            [0.85 - 0.79 * black as f32; 3]
        }
        Material::Leaf(i) => {
            let h = hash64(i as u64 ^ scene.config.seed);
            let tone = 0.85 + 0.3 * ((h & 0xFF) as f32 / 255.0);
            let (u, v) = (uv[0], uv[1].abs());
            // Midrib and pinnate secondary veins are lighter than the blade.
            let midrib = (1.0 - v / 0.05).max(0.0);
            let phase = (u * 9.0 - v * 1.6).fract();
            let vein = (1.0 - (phase.min(1.0 - phase)) / 0.05).max(0.0) * (1.0 - v).max(0.0);
            let light = (midrib + 0.6 * vein).min(1.0);
            let base = [0.16 * tone, 0.40 * tone, 0.11 * tone];
            let veined = [0.34, 0.58, 0.24];
            let mut c = [0.0; 3];
            for k in 0..3 {
                c[k] = (base[k] + (veined[k] - base[k]) * light) * detail;
            }
            c
        }
    }
}

/// Lambertian shading of every sample, box-filtered to pixels, with gain and sensor noise.
fn shade(
    scene: &Scene,
    mesh: &Mesh,
    camera: &Camera,
    samples: &ZBuffer,
    ss: usize,
    gain: f64,
    rng: &mut Rng,
) -> RgbImage {
    let imaging = &scene.config.imaging;
    let light = Vector3::from(imaging.light_direction).normalize();
    let ambient = imaging.ambient;
    // Normals face the middle of the rig, so both ZED cameras see the same shading.
    let rig_centre = Vector3::new(scene.rig.baseline / 2.0, 0.0, 0.0);
    let (w, h) = (camera.intrinsics.width, camera.intrinsics.height);
    let mut out = RgbImage::new(w as u32, h as u32);
    let scale = gain as f32 * 255.0 / (ss * ss) as f32;
    for y in 0..h {
        for x in 0..w {
            let mut sum = [0.0f32; 3];
            for sy in 0..ss {
                for sx in 0..ss {
                    let Some(hit) = samples.hit(x * ss + sx, y * ss + sy) else {
                        continue;
                    };
                    let t = hit.triangle as usize;
                    let p = world_point(mesh, hit);
                    let mut n = interpolate(mesh, hit, |k| mesh.normals[k]).normalize();
                    if n.dot(&(rig_centre - p)) < 0.0 {
                        n = -n;
                    }
                    let tri = mesh.triangles[t];
                    let (b1, b2) = (hit.b1, hit.b2);
                    let uv0 = mesh.uvs[tri[0] as usize];
                    let uv1 = mesh.uvs[tri[1] as usize];
                    let uv2 = mesh.uvs[tri[2] as usize];
                    let uv = [
                        uv0[0] * (1.0 - b1 - b2) + uv1[0] * b1 + uv2[0] * b2,
                        uv0[1] * (1.0 - b1 - b2) + uv1[1] * b1 + uv2[1] * b2,
                    ];
                    let tex = interpolate(mesh, hit, |k| Vector3::from(mesh.tex_pos[k].map(|v| v as f64)));
                    let z = (camera.world_to_cam * nalgebra::Point3::from(p)).z;
                    let footprint = z / (camera.intrinsics.fx * ss as f64);
                    let a = albedo(scene, mesh.materials[t], uv, &tex, footprint);
                    let lit = (ambient + (1.0 - ambient) * n.dot(&light).max(0.0)) as f32;
                    for (s, a) in sum.iter_mut().zip(a) {
                        *s += a * lit;
                    }
                }
            }
            let px = out.get_pixel_mut(x as u32, y as u32);
            for (channel, s) in px.0.iter_mut().zip(sum) {
                let v = s * scale + (rng.fast_gaussian() * imaging.noise_sigma) as f32;
                *channel = v.round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    out
}

/// Mech-Mind depth (mm): seen by the camera, lit by the projector, inside the working range, plus noise.
fn mech_depth(scene: &Scene, mesh: &Mesh, mech: &ZBuffer, projector: &ZBuffer, rng: &mut Rng) -> Vec<f32> {
    let config = &scene.config.mech;
    let invalid = match config.invalid {
        InvalidDepth::Zero => 0.0,
        InvalidDepth::Nan => f32::NAN,
    };
    let cam = &scene.rig.projector;
    let mut out = vec![invalid; mech.width * mech.height];
    for (k, depth) in out.iter_mut().enumerate() {
        let z = mech.depth[k] as f64;
        if !z.is_finite() || z < config.min_range_m || z > config.max_range_m {
            continue;
        }
        let p = world_point(mesh, mech.hits[k]);
        let Some((u, v, zp)) = cam.project(&p) else {
            continue;
        };
        let (pu, pv) = (u.round(), v.round());
        if pu < 0.0 || pv < 0.0 || pu >= cam.intrinsics.width as f64 || pv >= cam.intrinsics.height as f64 {
            continue;
        }
        let lit_depth = projector.depth[pv as usize * cam.intrinsics.width + pu as usize] as f64;
        if zp > lit_depth + 0.002 + 0.003 * zp {
            continue; // in the projector's shadow
        }
        let sigma_mm = config.noise_mm_at_0_6m * (z / 0.6).powi(2);
        *depth = (z * 1000.0 + rng.fast_gaussian() * sigma_mm) as f32;
    }
    out
}

fn ground_truth(scene: &Scene, mesh: &Mesh, mech_depth_mm: &[f32]) -> GroundTruth {
    let rig = &scene.rig;
    let left = rasterize(&rig.left, 1, &mesh.positions, &mesh.triangles);
    let right = rasterize(&rig.right, 1, &mesh.positions, &mesh.triangles);
    let (w, h) = (rig.left.intrinsics.width, rig.left.intrinsics.height);
    let fb = (rig.focal * rig.baseline) as f32;
    let mut truth = GroundTruth {
        width: w,
        height: h,
        disparity: vec![0.0; w * h],
        depth: vec![0.0; w * h],
        labels: vec![Label::Nothing as u8; w * h],
        visible_right: vec![false; w * h],
        visible_mech: vec![false; w * h],
        plant_height: scene.plant_height,
    };
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            let Some(hit) = left.hit(x, y) else { continue };
            let z = left.depth[k];
            let d = fb / z;
            truth.depth[k] = z;
            truth.disparity[k] = d;
            truth.labels[k] = mesh.materials[hit.triangle as usize].label() as u8;
            let xr = (x as f32 - d).round();
            if xr >= 0.0 {
                let zr = right.depth[y * w + xr as usize];
                truth.visible_right[k] = (zr - z).abs() < 0.003 * z;
            }
            let p = world_point(mesh, hit);
            if let Some((u, v, zm)) = rig.mech.project(&p) {
                let (mu, mv) = (u.round(), v.round());
                if mu >= 0.0
                    && mv >= 0.0
                    && (mu as usize) < rig.mech.intrinsics.width
                    && (mv as usize) < rig.mech.intrinsics.height
                {
                    let m =
                        mech_depth_mm[mv as usize * rig.mech.intrinsics.width + mu as usize] as f64 * 1e-3;
                    truth.visible_mech[k] = m > 0.0 && (m - zm).abs() < 0.003 * zm;
                }
            }
        }
    }
    truth
}
