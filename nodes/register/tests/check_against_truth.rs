//! The measured registration error (`check::misalignment`, registered disparity against our stereo)
//! against the true one (the mean distance in ZED-left between the depth points projected through the
//! true and through a perturbed transform), over a sweep of perturbations of up to 0.5° and 5 mm on
//! two plant presets: #19's "tracks the true error" (rank correlation ≥ 0.9; within a factor of 2
//! above 1 px), and under 1 px for the true transform (0.0 and 0.6 px measured: not yet the
//! sub-pixel floor #19 asks for).

use nalgebra::{Isometry3, Vector3};
use plantstereo_register::check::{misalignment, CheckParams};
use plantstereo_register::{Mode, Registration};
use plantstereo_sim::{render, PlantKind, Scene, SceneConfig};

#[path = "support/mod.rs"]
#[allow(dead_code)] // each test uses some of it
mod support;

#[test]
fn the_measured_error_tracks_the_true_one() {
    let mut pairs = Vec::new();
    let mut state = 11u64;
    let mut uniform = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for kind in [PlantKind::Tomato, PlantKind::Pumpkin] {
        // The paper's crop of HD2K: its pixels are what the bounds above are in. On whole HD2K NATIVE
        // frames (stereo where the depth camera looks) this older estimator measures the pumpkin's true
        // transform as 1.04 px and a 2.12 px error as 0.89 px: outside the bounds (the online check,
        // refine_against_truth, holds there).
        let mut config = SceneConfig::from_yaml("zed: {publish: paper_crop}", "crop.yaml").unwrap();
        config.scene.plant = kind;
        let scene = Scene::build(&config);
        let frames = render(&scene, 0);
        let (reg, depth) = support::registration_and_depth(&scene, &frames);
        let stereo = support::checked_stereo(&frames);
        let (w, h) = (reg.zed.width, reg.zed.height);
        for step in 0..8 {
            let scale = step as f64 / 7.0;
            let mut unit = || {
                let v = Vector3::new(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5);
                v / v.norm()
            };
            let (axis, direction) = (unit(), unit());
            let perturbation = Isometry3::new(direction * 0.005 * scale, axis * 0.5f64.to_radians() * scale);
            let moved = Registration {
                mech_to_zed: perturbation * reg.mech_to_zed,
                ..reg.clone()
            };
            let registered = moved.register(&depth, Mode::Mesh).unwrap().disparity;
            let started = std::time::Instant::now();
            let measured = misalignment(&registered, &stereo.data, w, h, &CheckParams::default())
                .expect("plants in view")
                .error_px;
            let seconds = started.elapsed().as_secs_f64();
            let truth = support::true_error(&reg, &moved, &depth);
            eprintln!("{kind:?} step {step}: true {truth:.2} px, measured {measured:.2} px ({seconds:.3} s)");
            pairs.push((truth, measured));
        }
    }
    let rho = support::rank_correlation(&pairs);
    eprintln!("rank correlation {rho:.3}");
    assert!(rho >= 0.9, "rank correlation {rho}");
    for &(truth, measured) in &pairs {
        if truth == 0.0 {
            // Stereo's own edges against the mesh's: 0.0 px (tomato), 0.6 px (pumpkin: big leaves,
            // few edges).
            assert!(measured <= 1.0, "true transform: measured {measured} px");
        } else if truth > 1.0 {
            assert!(
                measured <= 2.0 * truth && measured >= truth / 2.0,
                "true {truth}, measured {measured}"
            );
        }
    }
}
