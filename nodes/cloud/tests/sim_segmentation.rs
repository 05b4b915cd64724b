//! Plant/ground labels and plant height against the simulator's truth, for every plant preset, from the
//! registered Mech-Mind disparity (the ground truth the paper builds) and from our SGM disparity; and
//! clouds from SGM with and without the dense fill against the true surfaces (flying points, plant IoU,
//! height, canopy area).

use plantstereo_cloud::{plant_traits, points_from_disparity, segment, CloudParams, Label, SegmentParams};
use plantstereo_cloud::{StereoGeometry, TraitParams};
use plantstereo_register::Mode;
use plantstereo_sim::{render, PlantKind, Scene, SceneConfig};
use plantstereo_stereo::window::{value_range, window_for};

/// The registration and depth of a simulated scene, shared with the registration tests.
#[path = "../../register/tests/support/mod.rs"]
mod support;

/// Registered disparity of frame 0 through the registration library (the scene's true extrinsics).
fn registered(scene: &Scene, frames: &plantstereo_sim::FrameSet) -> Vec<f32> {
    let (reg, depth) = support::registration_and_depth(scene, frames);
    reg.register(&depth, Mode::Mesh).unwrap().disparity
}

/// (plant IoU, ground IoU, height error m, plant height m) of the labels made from `disparity`.
/// The cloud of a disparity map over the scene's ZED-left camera.
fn cloud_of(
    scene: &Scene,
    frames: &plantstereo_sim::FrameSet,
    disparity: &[f32],
) -> plantstereo_cloud::Cloud {
    let rig = &scene.rig;
    let geometry = StereoGeometry {
        fx: rig.left.intrinsics.fx,
        fy: rig.left.intrinsics.fy,
        cx: rig.left.intrinsics.cx,
        cy: rig.left.intrinsics.cy,
        baseline: rig.baseline,
    };
    let (w, h) = (rig.left.intrinsics.width, rig.left.intrinsics.height);
    points_from_disparity(disparity, w, h, &frames.left, &geometry, &CloudParams::default()).unwrap()
}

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

/// For each point of `cloud`: is it farther than 5 mm from every true surface point (the truth's own
/// cloud, hashed in 5 mm cells)?
fn flying_of(cloud: &plantstereo_cloud::Cloud, truth: &plantstereo_cloud::Cloud) -> Vec<bool> {
    const R: f32 = 0.005;
    let cell = |p: [f32; 3]| p.map(|v| (v / R).floor() as i64);
    let mut grid: std::collections::HashMap<[i64; 3], Vec<[f32; 3]>> = std::collections::HashMap::new();
    for p in &truth.xyz {
        grid.entry(cell(*p)).or_default().push(*p);
    }
    let near = |p: [f32; 3]| {
        let c = cell(p);
        (-1..=1).any(|dx| {
            (-1..=1).any(|dy| {
                (-1..=1).any(|dz| {
                    grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz])
                        .is_some_and(|points| {
                            points
                                .iter()
                                .any(|q| (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f32>() <= R * R)
                        })
                })
            })
        })
    };
    cloud.xyz.iter().map(|p| !near(*p)).collect()
}

/// Labels of the simulator's classes for the pixels of `cloud`.
fn true_labels(frames: &plantstereo_sim::FrameSet, cloud: &plantstereo_cloud::Cloud) -> Vec<Label> {
    cloud
        .pixel
        .iter()
        .map(|&k| match frames.truth.labels[k as usize] {
            1 => Label::Ground,
            2 => Label::Plant,
            _ => Label::Other,
        })
        .collect()
}

/// #18's cloud acceptance on 20 pairs (the four presets, five frames each, the scenes of
/// tests/dense_vs_opencv.rs): from dense stereo as the node runs it, flying points ≤ 1 %, plant IoU
/// ≥ 0.95, height error ≤ 3 mm, canopy area within 3 % of what both cameras see. The true canopy
/// counts every plant pixel of the left image, also those the right camera cannot see (hidden behind
/// leaves, left of the matched columns): no stereo pair measures those, and they are 2–9 % of the
/// canopy here, so the area is compared with the canopy of the pixels both cameras see and printed
/// beside the whole.
#[test]
fn clouds_from_dense_stereo_against_the_simulator_surfaces() {
    use plantstereo_stereo::dense::{densify, DenseParams};
    use plantstereo_stereo::matcher::{Matcher, MatcherConfig};
    let Ok(Matcher::Sgm(params)) = MatcherConfig::default().matcher() else {
        panic!("SGM by default")
    };
    let (mut pairs, mut failures) = (0, Vec::new());
    for plant in PlantKind::ALL {
        let mut config = SceneConfig::default();
        config.scene.plant = plant;
        config.seed = 3;
        let scene = Scene::build(&config);
        for frame in 0..5 {
            let frames = render(&scene, frame);
            let t = &frames.truth;
            let cloud_of = |d: &[f32]| cloud_of(&scene, &frames, d);
            let truth = cloud_of(&t.disparity);
            let (true_plane, _) = segment(&truth, &SegmentParams::default());
            let traits_of = |cloud: &plantstereo_cloud::Cloud| {
                plant_traits(
                    cloud,
                    &true_labels(&frames, cloud),
                    true_plane.as_ref(),
                    &TraitParams::default(),
                )
            };
            let window = window_for(value_range(&t.disparity).unwrap(), 8.0, 16);
            // The surfaces both cameras see: right-visible, in the matched columns.
            let seen: Vec<f32> = (0..t.disparity.len())
                .map(|k| {
                    let matched_column = (k % t.width) as i32 >= window.min_disparity;
                    if t.visible_right[k] && matched_column {
                        t.disparity[k]
                    } else {
                        f32::NAN
                    }
                })
                .collect();
            let (whole, visible) = (traits_of(&truth), traits_of(&cloud_of(&seen)));

            let raw = plantstereo_stereo::sgm::compute(&frames.left, &frames.right, window, &params).unwrap();
            let dense = densify(&raw, &frames.left, &frames.right, &DenseParams::default());
            let mut results = Vec::new();
            for (name, disparity) in [("raw", &raw.data), ("dense", &dense.map.data)] {
                let cloud = cloud_of(disparity);
                let (plane, labels) = segment(&cloud, &SegmentParams::default());
                let traits = plant_traits(&cloud, &labels, plane.as_ref(), &TraitParams::default());
                let (plant_iou, _, _, _) = score(&scene, &frames, disparity);
                // Against the true surfaces' height by the same estimator (their 99.9th percentile,
                // itself 0–4 mm below the tallest leaf tip of the scene).
                let height_error = traits.plant_height - whole.plant_height;
                let flying = flying_of(&cloud, &truth);
                let share = flying.iter().filter(|f| **f).count() as f64 / cloud.len() as f64;
                let area_error = traits.canopy_area / visible.canopy_area - 1.0;
                eprintln!(
                    "{:<8} {frame} {name:5}: {} points, flying {:.3} %, plant IoU {plant_iou:.3}, height error {:+.1} mm, canopy {:.1} cm² vs {:.1} cm² seen by both ({:+.1} %), {:.1} cm² in all ({:+.1} %)",
                    plant.name(),
                    cloud.len(),
                    100.0 * share,
                    height_error * 1e3,
                    traits.canopy_area * 1e4,
                    visible.canopy_area * 1e4,
                    100.0 * area_error,
                    whole.canopy_area * 1e4,
                    100.0 * (traits.canopy_area / whole.canopy_area - 1.0)
                );
                results.push((cloud.len(), share, plant_iou, height_error, area_error));
            }
            let (raw_r, dense_r) = (results[0], results[1]);
            let at = format!("{plant:?} frame {frame}");
            for (ok, what) in [
                (dense_r.0 > raw_r.0, "dense adds points"),
                (
                    dense_r.1 <= 0.01 && dense_r.1 <= raw_r.1 + 0.0005,
                    "flying ≤ 1 % and ≤ raw",
                ),
                (dense_r.2 >= 0.95, "plant IoU ≥ 0.95"),
                (dense_r.3.abs() <= 0.003, "height error ≤ 3 mm"),
                (dense_r.4.abs() <= 0.03, "canopy area within 3 %"),
            ] {
                if !ok {
                    failures.push(format!("{at}: {what} ({dense_r:?}, raw {raw_r:?})"));
                }
            }
            pairs += 1;
        }
    }
    assert_eq!(pairs, 20);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
