//! The paper's corner-based registration error (Sec. IV-C) on the simulator's chessboard: the board's
//! corners found in ZED-left and in the depth camera's 2D image lie where the scene puts them, and the
//! error through the true transform is the detection's floor while a wrong transform's is its true
//! displacement of the corners.

use image::DynamicImage;
use nalgebra::{Isometry3, Matrix3, Vector3};
use plantstereo_register::calib::{board_correspondences, reprojection_errors};
use plantstereo_register::chessboard::{detect, Grey, Pattern};
use plantstereo_register::DepthMetres;
use plantstereo_sim::{render, Scene, SceneConfig};

fn board_scene() -> Scene {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../launch_configs/config/board_scene.yaml"
    );
    let text = std::fs::read_to_string(path).unwrap();
    Scene::build(&SceneConfig::from_yaml(&text, path).unwrap())
}

fn corners(image: &image::RgbImage, pattern: Pattern) -> Vec<[f64; 2]> {
    let grey = DynamicImage::ImageRgb8(image.clone()).to_luma32f();
    let (width, height) = grey.dimensions();
    detect(
        Grey {
            width: width as usize,
            height: height as usize,
            data: grey.as_raw(),
        },
        pattern,
    )
    .unwrap()
}

fn worst_and_mean(found: &[[f64; 2]], truth: &[[f64; 2]]) -> (f64, f64) {
    let d: Vec<f64> = found
        .iter()
        .zip(truth)
        .map(|(f, t)| ((f[0] - t[0]).powi(2) + (f[1] - t[1]).powi(2)).sqrt())
        .collect();
    (
        d.iter().copied().fold(0.0, f64::max),
        d.iter().sum::<f64>() / d.len() as f64,
    )
}

fn k_of(camera: &plantstereo_sim::raster::Camera) -> Matrix3<f64> {
    let k = &camera.intrinsics;
    Matrix3::new(k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0)
}

#[test]
fn the_board_error_is_the_papers_measure_of_the_transform() {
    let scene = board_scene();
    let board = scene.board.expect("the scene has a board");
    let frames = render(&scene, 0);
    let pattern = Pattern { rows: 8, cols: 11 };
    let rig = &scene.rig;
    let project = |camera: &plantstereo_sim::raster::Camera| -> Vec<[f64; 2]> {
        board
            .corners()
            .iter()
            .map(|p| {
                let (u, v, _) = camera.project(p).unwrap();
                [u, v]
            })
            .collect()
    };

    // Both views find all 88 corners, in the same order, where the scene has them.
    let zed = corners(&frames.left, pattern);
    let mech = corners(
        frames
            .mech_image
            .as_ref()
            .expect("the scene renders the 2D image"),
        pattern,
    );
    let (zed_worst, zed_mean) = worst_and_mean(&zed, &project(&rig.left));
    let (mech_worst, mech_mean) = worst_and_mean(&mech, &project(&rig.mech));
    eprintln!("corner detection: ZED-left {zed_mean:.3} px mean, {zed_worst:.3} worst; depth camera {mech_mean:.3} / {mech_worst:.3}");
    assert!(
        zed_worst < 0.08 && mech_worst < 0.08,
        "{zed_worst:.3} / {mech_worst:.3} px"
    );

    let m = &rig.mech.intrinsics;
    let depth = DepthMetres {
        width: m.width,
        height: m.height,
        data: frames.mech_depth_mm.iter().map(|z| z * 1e-3).collect(),
    };
    let points = board_correspondences(&mech, &depth, &zed).unwrap();
    let (k_mech, k_zed) = (k_of(&rig.mech), k_of(&rig.left));
    let mean_error = |t: &Isometry3<f64>| {
        let e = reprojection_errors(&points, &k_mech, &k_zed, t);
        e.iter().sum::<f64>() / e.len() as f64
    };
    let at_truth = mean_error(&rig.mech_to_zed);
    eprintln!("board error through the true transform: {at_truth:.3} px");
    assert!(at_truth < 0.05, "{at_truth:.3} px");

    // A transform 0.3° and 3 mm off: the error is how far it moves the corners in ZED-left.
    let wrong = Isometry3::new(
        Vector3::new(0.002, -0.002, 0.001),
        Vector3::new(0.3, -0.5, 0.8).normalize() * 0.3f64.to_radians(),
    ) * rig.mech_to_zed;
    let moved: f64 = board
        .corners()
        .iter()
        .map(|p| {
            let in_mech = rig.mech_to_zed.inverse() * nalgebra::Point3::from(*p);
            let (a, b) = (rig.mech_to_zed * in_mech, wrong * in_mech);
            let uv = |q: nalgebra::Point3<f64>| (k_zed * (q.coords / q.z)).xy();
            (uv(a) - uv(b)).norm()
        })
        .sum::<f64>()
        / 88.0;
    let off = mean_error(&wrong);
    eprintln!("board error through a transform that moves the corners {moved:.2} px: {off:.2} px");
    assert!(
        moved > 3.0 && (off - moved).abs() < 0.05,
        "{off:.2} px for {moved:.2} px"
    );
}
