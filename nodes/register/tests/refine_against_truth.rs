//! The alignment (`align::align`: stereo's surface, then the views' and the depth camera's 2D image's
//! photometric consistency) and the refinement built on it (`refine::Refiner`) against the simulator's
//! true transform, on all four plant presets. The measured error (mean ZED-left motion to the aligned
//! transform) against the true one (the depth points through the true vs the transform in use);
//! refinement over frames from perturbations of up to 0.5° and 5 mm (random axes), each frame
//! registered, aligned and handed to the refiner as the node does, and 200 steps from the true
//! transform (over the 3 rendered frames of the turning plant, cycled); and what holds the transform
//! (no texture, no depth, a scene change).

use nalgebra::{Isometry3, Vector3};
use plantstereo_register::align::{align, depth_points, AlignError, AlignParams, Alignment, Evidence, Views};
use plantstereo_register::refine::{Hold, RefineParams, Refiner, Step};
use plantstereo_register::{DepthMetres, Mode, Registration};
use plantstereo_sim::{render, PlantKind, Scene, SceneConfig};

#[path = "support/mod.rs"]
#[allow(dead_code)] // each test uses some of it
mod support;

const PRESETS: [PlantKind; 4] = [
    PlantKind::Spinach,
    PlantKind::Tomato,
    PlantKind::Pepper,
    PlantKind::Pumpkin,
];

/// A rendered frame: depth, the checked stereo disparity and the views as grey levels, and the depth
/// camera's 2D image as grey levels.
struct Frame {
    depth: DepthMetres,
    stereo: Vec<f32>,
    left: Vec<f32>,
    right: Vec<f32>,
    texture: Vec<f32>,
}

impl Frame {
    fn views(&self) -> Views<'_> {
        Views {
            left: &self.left,
            right: &self.right,
        }
    }
}

fn grey(image: &image::RgbImage) -> Vec<f32> {
    image
        .pixels()
        .map(|p| plantstereo_msgs::image_view::luma_bt601(p[0], p[1], p[2]) as f32)
        .collect()
}

/// The scene's true registration and `count` frames (the plant turns between them).
fn scene_frames(kind: PlantKind, seed: u64, count: u32) -> (Registration, Vec<Frame>) {
    // Whole HD2K NATIVE frames (the paper's pixels, which these bounds are in), stereo where the depth
    // camera looks (roi auto, as the nodes run). On whole half-HD2K frames (matched whole) two of these
    // tests did not hold (issue "The frames a robot really sends"): a 2.17 px true error measured
    // 1.05 px, and one scene's evidence gathered for one step of three.
    let mut config = SceneConfig::from_yaml("zed: {publish: hd2k_native}", "native.yaml").unwrap();
    config.scene.plant = kind;
    config.seed = seed;
    config.mech.color_image = true;
    let scene = Scene::build(&config);
    let mut truth = None;
    let frames = (0..count)
        .map(|index| {
            let frames = render(&scene, index);
            let (reg, depth) = support::registration_and_depth(&scene, &frames);
            truth.get_or_insert(reg);
            Frame {
                depth,
                stereo: support::checked_stereo(&frames).data,
                left: grey(&frames.left),
                right: grey(&frames.right),
                texture: grey(frames.mech_image.as_ref().expect("rendered")),
            }
        })
        .collect();
    (truth.expect("frames rendered"), frames)
}

fn with_transform(reg: &Registration, transform: Isometry3<f64>) -> Registration {
    Registration {
        mech_to_zed: transform,
        ..reg.clone()
    }
}

fn aligned(reg: &Registration, frame: &Frame) -> Result<Alignment, AlignError> {
    let registered = reg.register(&frame.depth, Mode::Mesh).unwrap().disparity;
    let evidence = Evidence {
        registered: Some(&registered),
        stereo: Some(&frame.stereo),
        views: Some(frame.views()),
        texture: Some(&frame.texture),
    };
    align(reg, &frame.depth, evidence, &AlignParams::default())
}

/// A random perturbation of up to `scale` × (0.5°, 5 mm).
fn perturbation(uniform: &mut impl FnMut() -> f64, scale: f64) -> Isometry3<f64> {
    let mut unit = || {
        let v = Vector3::new(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5);
        v / v.norm()
    };
    let (axis, direction) = (unit(), unit());
    Isometry3::new(direction * 0.005 * scale, axis * 0.5f64.to_radians() * scale)
}

fn generator(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Runs the refiner from `start` over `steps` frames (cycling); the true error after each frame.
fn refine(truth: &Registration, frames: &[Frame], start: Isometry3<f64>, steps: usize) -> Vec<f64> {
    let mut refiner = Refiner::new(start, RefineParams::default());
    (0..steps)
        .map(|k| {
            let frame = &frames[k % frames.len()];
            let reg = with_transform(truth, refiner.transform());
            let alignment = aligned(&reg, frame);
            let probes = depth_points(&reg, &frame.depth, 16);
            refiner.update(&reg, &probes, alignment.as_ref());
            support::true_error(truth, &with_transform(truth, refiner.transform()), &frame.depth)
        })
        .collect()
}

#[test]
fn the_measured_error_tracks_the_true_one_on_every_preset() {
    let mut uniform = generator(5);
    let mut pairs = Vec::new();
    for kind in PRESETS {
        let (truth, frames) = scene_frames(kind, 1, 1);
        for step in 0..6 {
            let moved = with_transform(
                &truth,
                perturbation(&mut uniform, step as f64 / 5.0) * truth.mech_to_zed,
            );
            let started = std::time::Instant::now();
            let measured = aligned(&moved, &frames[0]).expect("plants in view").error_px;
            let seconds = started.elapsed().as_secs_f64();
            let actual = support::true_error(&truth, &moved, &frames[0].depth);
            eprintln!(
                "{kind:?} step {step}: true {actual:.2} px, measured {measured:.2} px ({seconds:.2} s)"
            );
            pairs.push((actual, measured));
        }
    }
    let rho = support::rank_correlation(&pairs);
    eprintln!("rank correlation {rho:.3}");
    assert!(rho >= 0.9, "rank correlation {rho}");
    for &(actual, measured) in &pairs {
        // #19: within a factor of 2 above 1 px; a right calibration reads near zero.
        if actual > 1.0 {
            assert!(
                measured <= 2.0 * actual && measured >= actual / 2.0,
                "true {actual}, measured {measured}"
            );
        } else if actual == 0.0 {
            assert!(measured <= 0.1, "true transform, measured {measured}");
        }
    }
}

#[test]
fn refinement_brings_a_perturbed_transform_close_to_the_true_one_and_stays_there() {
    let mut uniform = generator(19);
    for kind in PRESETS {
        let (truth, frames) = scene_frames(kind, 2, 3);
        let scale = 0.6 + 0.4 * uniform();
        let start = perturbation(&mut uniform, scale) * truth.mech_to_zed;
        let before = support::true_error(&truth, &with_transform(&truth, start), &frames[0].depth);
        let errors = refine(&truth, &frames, start, 30);
        let after = *errors.last().unwrap();
        eprintln!(
            "{kind:?}: {before:.2} px → {}",
            errors
                .iter()
                .map(|e| format!("{e:.2}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
        assert!(
            after <= 0.2,
            "{kind:?}: {before:.2} px → {after:.3} px after 30 frames"
        );
        // From the true transform it stays near it over 200 steps (the 3 frames cycled).
        let started = std::time::Instant::now();
        let errors = refine(&truth, &frames, truth.mech_to_zed, 200);
        let worst = errors.iter().copied().fold(0.0, f64::max);
        eprintln!(
            "{kind:?} from the true transform, 200 steps: worst {worst:.3} px, last {:.3} px ({:.2} s a frame)",
            errors.last().unwrap(),
            started.elapsed().as_secs_f64() / 200.0
        );
        assert!(
            worst <= 0.1,
            "{kind:?}: from the true transform up to {worst:.3} px"
        );
    }
}

#[test]
fn refinement_holds_without_texture_depth_or_a_common_scene() {
    let (truth, frames) = scene_frames(PlantKind::Tomato, 3, 1);
    let (_, other) = scene_frames(PlantKind::Pumpkin, 4, 1);
    let frame = &frames[0];
    let start = truth.mech_to_zed;
    let probes = depth_points(&truth, &frame.depth, 16);
    let mut refiner = Refiner::new(start, RefineParams::default());
    let mut feed =
        |alignment: Result<Alignment, AlignError>| refiner.update(&truth, &probes, alignment.as_ref());

    // Flat grey views: stereo finds nothing, and neither the views nor the depth camera's 2D image
    // against them carry structure.
    let flat = vec![128.0f32; frame.left.len()];
    let nothing = vec![f32::NAN; frame.stereo.len()];
    let grey_views = Views {
        left: &flat,
        right: &flat,
    };
    let evidence = Evidence {
        registered: None,
        stereo: Some(&nothing),
        views: Some(grey_views),
        texture: Some(&frame.texture),
    };
    let step = feed(align(&truth, &frame.depth, evidence, &AlignParams::default()));
    assert!(
        matches!(
            step,
            Step::Held(Hold::NoAlignment(AlignError::FewPoints { found: 0, .. }))
        ),
        "{step:?}"
    );
    // The depth camera dropping out: an image without valid depth.
    let dropped = DepthMetres {
        data: vec![f32::NAN; frame.depth.data.len()],
        ..frame.depth.clone()
    };
    let evidence = Evidence {
        registered: None,
        stereo: Some(&frame.stereo),
        views: Some(frame.views()),
        texture: None,
    };
    let step = feed(align(&truth, &dropped, evidence, &AlignParams::default()));
    assert!(
        matches!(
            step,
            Step::Held(Hold::NoAlignment(AlignError::FewPoints { found: 0, .. }))
        ),
        "{step:?}"
    );
    // A scene change between the depth and the ZED capture: this depth (and its 2D image), another
    // scene's views.
    let registered = truth.register(&frame.depth, Mode::Mesh).unwrap().disparity;
    let evidence = Evidence {
        registered: Some(&registered),
        stereo: Some(&other[0].stereo),
        views: Some(other[0].views()),
        texture: Some(&frame.texture),
    };
    let changed = align(&truth, &frame.depth, evidence, &AlignParams::default());
    let step = feed(changed);
    assert!(matches!(step, Step::Held(Hold::Disagree { .. })), "{step:?}");
    assert_eq!(
        refiner.transform(),
        start,
        "held frames leave the transform as it was"
    );
    assert_eq!(refiner.used, 0);
    eprintln!("last hold: {}", refiner.last_hold.as_ref().unwrap());
}
