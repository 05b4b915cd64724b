//! Plant/ground labels and plant height against the simulator's truth, for every plant preset, from the
//! registered Mech-Mind disparity (the ground truth the paper builds) and from our SGM disparity. The
//! clouds of dense stereo against the true surfaces are scored by `plantstereo_eval::scene`
//! (nodes/eval/tests/scene_acceptance.rs).

use plantstereo_cloud::{plant_traits, points_from_disparity, segment, CloudParams, Label, SegmentParams};
use plantstereo_cloud::{StereoGeometry, TraitParams};
use plantstereo_register::Mode;
use plantstereo_sim::{render, PlantKind, Scene, SceneConfig};
use plantstereo_stereo::window::{value_range, window_for};

/// The registration and depth of a simulated scene, shared with the registration tests.
#[path = "../../register/tests/support/mod.rs"]
#[allow(dead_code)] // the straightforward registration is for the register crate's own tests
mod support;

/// Registered disparity of frame 0 through the registration library (the scene's true extrinsics).
fn registered(scene: &Scene, frames: &plantstereo_sim::FrameSet) -> Vec<f32> {
    let (reg, depth) = support::registration_and_depth(scene, frames);
    reg.register(&depth, Mode::Mesh).unwrap().disparity
}

/// The cloud of a disparity map over the scene's ZED-left camera.
fn cloud_of(
    scene: &Scene,
    frames: &plantstereo_sim::FrameSet,
    disparity: &[f32],
) -> plantstereo_cloud::Cloud {
    let rig = &scene.rig;
    let geometry = StereoGeometry::of_pair(&rig.left.intrinsics, rig.baseline);
    let (w, h) = (rig.left.intrinsics.width, rig.left.intrinsics.height);
    points_from_disparity(disparity, w, h, &frames.left, &geometry, &CloudParams::default()).unwrap()
}

/// (plant IoU, ground IoU, height error m, plant height m) of the labels made from `disparity`.
fn score(scene: &Scene, frames: &plantstereo_sim::FrameSet, disparity: &[f32]) -> (f64, f64, f64, f64) {
    let cloud = cloud_of(scene, frames, disparity);
    let (plane, labels) = segment(&cloud, &SegmentParams::default());
    let truth = |i: usize| match frames.truth.labels[cloud.pixel[i] as usize] {
        1 => Label::Ground,
        2 => Label::Plant,
        _ => Label::Other,
    };
    let iou = |class: Label| {
        let (mut both, mut either) = (0usize, 0usize);
        for (i, l) in labels.iter().enumerate() {
            let (a, b) = (*l == class, truth(i) == class);
            both += (a && b) as usize;
            either += (a || b) as usize;
        }
        both as f64 / either.max(1) as f64
    };
    let traits = plant_traits(&cloud, &labels, plane.as_ref(), &TraitParams::default());
    (
        iou(Label::Plant),
        iou(Label::Ground),
        traits.plant_height - scene.plant_height,
        traits.plant_height,
    )
}

#[test]
fn labels_and_height_match_the_simulator() {
    for plant in PlantKind::ALL {
        let mut config = SceneConfig::default();
        config.scene.plant = plant;
        let scene = Scene::build(&config);
        let frames = render(&scene, 0);
        let disparity = registered(&scene, &frames);
        let (plant_iou, ground_iou, height_error, height) = score(&scene, &frames, &disparity);

        let window = window_for(value_range(&frames.truth.disparity).unwrap(), 8.0, 16);
        let sgm = plantstereo_stereo::sgm::compute(&frames.left, &frames.right, window, &Default::default())
            .unwrap();
        let (sgm_plant, sgm_ground, sgm_error, _) = score(&scene, &frames, &sgm.data);
        eprintln!(
            "{:<8} registered: plant IoU {plant_iou:.3}, ground IoU {ground_iou:.3}, height {:.1} mm (error {:+.1} mm) | SGM: plant IoU {sgm_plant:.3}, ground IoU {sgm_ground:.3}, height error {:+.1} mm",
            plant.name(),
            height * 1e3,
            height_error * 1e3,
            sgm_error * 1e3
        );
        assert!(plant_iou >= 0.9, "{plant:?}: plant IoU {plant_iou}");
        assert!(ground_iou >= 0.9, "{plant:?}: ground IoU {ground_iou}");
        assert!(
            height_error.abs() <= 0.005,
            "{plant:?}: height error {height_error}"
        );
    }
}
