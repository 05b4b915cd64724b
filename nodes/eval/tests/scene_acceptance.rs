//! #18's acceptance for dense stereo on 20 simulated pairs (the four presets, five frames each, seed 3,
//! whole HD2K frames matched where the depth camera looks, the auto window), through the scene scores
//! `eval sim` prints: over the pixels both cameras see counted bad-3 ≤ 5 % at ≥ 99 % density and ≤ 3 % on plant pixels; clouds with ≤ 1 % flying points,
//! plant IoU ≥ 0.95, height error ≤ 3 mm and canopy area within 3 % — every pair of every preset.
//!
//! Height is measured against the true surfaces' height by the same estimator (their 99.9th
//! percentile, 0–4 mm below the scene's tallest leaf tip); the canopy against the canopy of the pixels
//! both cameras see: the rest of the true canopy (hidden from the right camera, left of the matched
//! columns) is 2–9 % here and no stereo pair measures it (`canopy_error_whole` reports it).

use plantstereo_eval::scene::{run_scenes, SceneMethod, SceneRow, SceneRun};
use plantstereo_sim::PlantKind;

#[test]
fn dense_stereo_meets_the_pixel_and_cloud_targets_on_every_preset() {
    let run = SceneRun {
        presets: PlantKind::ALL.to_vec(),
        frames: 5,
        seed: 3,
        // Whole frames as the ZED wrapper publishes them at HD2K NATIVE, matched where the depth
        // camera looks (`roi: auto`, the nodes' default). At HD2K CUSTOM/2 (1104×621, half the
        // resolution) dense stereo with `roi: auto` meets the pixel targets and flying points (0.21 %,
        // worst 0.37 %) and height (≤ 2.4 mm) but not the tomato's thin leaves: plant IoU 0.936,
        // canopy +4.2 % (`eval sim --zed hd2k_half --roi auto --by-preset`).
        zed: plantstereo_sim::ZedPublish::Hd2kNative,
        window: None,
        roi: plantstereo_runtime::roi::Roi::Auto,
        pairs_out: None,
        by_preset: true,
    };
    let rows = run_scenes(&run, &[SceneMethod::Sgm, SceneMethod::Dense], |_, _| {}).unwrap();
    eprintln!("{}", plantstereo_eval::scene::markdown(&rows));
    let row = |method: &SceneMethod, presets: &str| -> &SceneRow {
        rows.iter()
            .find(|r| r.method == method.name() && r.presets == presets)
            .unwrap()
    };
    assert_eq!(row(&SceneMethod::Dense, "all").pairs, 20);
    for preset in PlantKind::ALL.map(|p| p.name()) {
        let (raw, dense) = (row(&SceneMethod::Sgm, preset), row(&SceneMethod::Dense, preset));
        assert_eq!(dense.pairs, 5);
        let at = |what: &str| format!("{preset}: {what}");
        assert!(dense.both.density >= 99.0, "{}", at("density"));
        assert!(dense.both.counted.bad[1] <= 5.0, "{}", at("counted bad-3"));
        assert!(dense.plant.counted.bad[1] <= 3.0, "{}", at("plant counted bad-3"));
        assert!(dense.flying_worst <= 0.01, "{}", at("flying points"));
        assert!(
            dense.flying_mean <= raw.flying_mean,
            "{}",
            at("flying beside raw")
        );
        assert!(dense.plant_iou_worst >= 0.95, "{}", at("plant IoU"));
        assert!(dense.height_error_worst.abs() <= 0.003, "{}", at("height"));
        assert!(dense.canopy_error_worst.abs() <= 0.03, "{}", at("canopy area"));
        assert!(
            dense.both.density > raw.both.density,
            "{}",
            at("dense adds pixels")
        );
    }
}
