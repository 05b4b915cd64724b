//! The measured registration error (`check::misalignment`, registered disparity against our stereo)
//! against the true one (the mean distance in ZED-left between the depth points projected through the
//! true and through a perturbed transform), over a sweep of perturbations of up to 0.5° and 5 mm on
//! two plant presets: #19's "tracks the true error" (rank correlation ≥ 0.9; within a factor of 2
//! above 1 px), and under 1 px for the true transform (0.0 and 0.6 px measured: not yet the
//! sub-pixel floor #19 asks for).

use nalgebra::{Isometry3, Vector3};
use plantstereo_register::check::{misalignment, CheckParams};
use plantstereo_register::register::map_point;
use plantstereo_register::{Mode, Registration};
use plantstereo_sim::{render, PlantKind, Scene, SceneConfig};
use plantstereo_stereo::matcher::MatcherConfig;
use plantstereo_stereo::window::{value_range, window_for};

#[path = "support/mod.rs"]
#[allow(dead_code)] // the straightforward registration is for sim_accuracy and the benchmark
mod support;

/// Mean |Δ(x, y)| (px) between the depth points mapped by `a` and by `b` (every 7th depth pixel).
fn true_error(a: &Registration, b: &Registration, depth: &plantstereo_register::DepthMetres) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (k, z) in depth.data.iter().enumerate().step_by(7) {
        if !z.is_finite() {
            continue;
        }
        let (u, v) = ((k % depth.width) as f64, (k / depth.width) as f64);
        let (pa, pb) = (map_point(a, u, v, *z as f64), map_point(b, u, v, *z as f64));
        sum += (pa.0 - pb.0).hypot(pa.1 - pb.1);
        n += 1;
    }
    sum / n as f64
}

/// Spearman's rank correlation.
fn rank_correlation(pairs: &[(f64, f64)]) -> f64 {
    let ranks = |pick: fn(&(f64, f64)) -> f64| {
        let mut order: Vec<usize> = (0..pairs.len()).collect();
        order.sort_by(|&i, &j| pick(&pairs[i]).total_cmp(&pick(&pairs[j])));
        let mut r = vec![0.0; pairs.len()];
        for (rank, i) in order.into_iter().enumerate() {
            r[i] = rank as f64;
        }
        r
    };
    let (a, b) = (ranks(|p| p.0), ranks(|p| p.1));
    let n = pairs.len() as f64;
    let d2: f64 = a.iter().zip(&b).map(|(x, y)| (x - y).powi(2)).sum();
    1.0 - 6.0 * d2 / (n * (n * n - 1.0))
}

#[test]
fn the_measured_error_tracks_the_true_one() {
    let sgm = MatcherConfig::default_sgm();
    let mut pairs = Vec::new();
    let mut state = 11u64;
    let mut uniform = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for kind in [PlantKind::Tomato, PlantKind::Pumpkin] {
        let mut config = SceneConfig::default();
        config.scene.plant = kind;
        let scene = Scene::build(&config);
        let frames = render(&scene, 0);
        let (reg, depth) = support::registration_and_depth(&scene, &frames);
        let window = window_for(value_range(&frames.truth.disparity).unwrap(), 8.0, 16);
        // The reference: stereo's matches that pass the photometric check (what dense mode marks
        // matched); raw SGM's edges stand out 1–2 px (foreground fattening) and so would the error.
        let mut stereo = plantstereo_stereo::sgm::compute(&frames.left, &frames.right, window, &sgm).unwrap();
        plantstereo_stereo::dense::photometric_check(
            &mut stereo,
            &frames.left,
            &frames.right,
            &Default::default(),
        );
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
            let truth = true_error(&reg, &moved, &depth);
            eprintln!("{kind:?} step {step}: true {truth:.2} px, measured {measured:.2} px ({seconds:.3} s)");
            pairs.push((truth, measured));
        }
    }
    let rho = rank_correlation(&pairs);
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
