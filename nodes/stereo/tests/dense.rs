//! Dense mode on simulated plants: what SGM (full borders) leaves and what the fill gives, scored
//! with the paper's counted metrics (an invalid pixel counts as disparity 0) over the pixels both
//! cameras see, and the fills' own error by source.

use plantstereo_sim::{render, PlantKind, Scene, SceneConfig};
use plantstereo_stereo::dense::{fill, DenseParams, Source};
use plantstereo_stereo::sgm::{compute, SgmParams};
use plantstereo_stereo::{Borders, Window};

/// counted bad-3 (%), density (%) over `mask`.
fn counted(data: &[f32], truth: &[f32], mask: &[bool]) -> (f64, f64) {
    let (mut n, mut bad, mut valid) = (0usize, 0usize, 0usize);
    for k in 0..data.len() {
        if !mask[k] {
            continue;
        }
        n += 1;
        let d = if data[k].is_finite() { data[k] } else { 0.0 };
        valid += data[k].is_finite() as usize;
        bad += ((d - truth[k]).abs() > 3.0) as usize;
    }
    (100.0 * bad as f64 / n as f64, 100.0 * valid as f64 / n as f64)
}

#[test]
fn dense_fills_what_sgm_rejects_from_the_right_side() {
    for plant in [
        PlantKind::Tomato,
        PlantKind::Spinach,
        PlantKind::Pepper,
        PlantKind::Pumpkin,
    ] {
        let mut config = SceneConfig::default();
        config.scene.plant = plant;
        let frames = render(&Scene::build(&config), 0);
        let t = &frames.truth;
        let window = Window {
            min_disparity: 176,
            num_disparities: 96,
        };
        let params = SgmParams {
            borders: Borders::Full,
            ..SgmParams::default()
        };
        let raw = compute(&frames.left, &frames.right, window, &params).unwrap();
        let dense = fill(&raw, &frames.left, &DenseParams::default());
        // Pixels both cameras see, inside the searched range of columns.
        let both: Vec<bool> = (0..t.disparity.len())
            .map(|k| {
                t.disparity[k] > 0.0 && t.visible_right[k] && (k % t.width) as i32 >= window.min_disparity
            })
            .collect();
        let plant_both: Vec<bool> = (0..both.len()).map(|k| both[k] && t.labels[k] == 2).collect();
        let (raw_bad3, raw_density) = counted(&raw.data, &t.disparity, &both);
        let (dense_bad3, dense_density) = counted(&dense.map.data, &t.disparity, &both);
        let (raw_plant_bad3, _) = counted(&raw.data, &t.disparity, &plant_both);
        let (dense_plant_bad3, plant_density) = counted(&dense.map.data, &t.disparity, &plant_both);
        // The fills' own error, by source.
        let mut by_source = [(0usize, 0usize); 5];
        for (k, _) in both.iter().enumerate().filter(|(_, b)| **b) {
            if dense.map.data[k].is_finite() {
                let s = dense.source[k] as usize;
                by_source[s].0 += 1;
                by_source[s].1 += ((dense.map.data[k] - t.disparity[k]).abs() > 3.0) as usize;
            }
        }
        let share = |(n, bad): (usize, usize)| 100.0 * bad as f64 / n.max(1) as f64;
        eprintln!(
            "{plant:?}: counted bad-3 / density over both-visible pixels: raw {raw_bad3:.2} % / {raw_density:.2} %, dense {dense_bad3:.2} % / {dense_density:.2} %; plant pixels: raw {raw_plant_bad3:.2} %, dense {dense_plant_bad3:.2} % / {plant_density:.2} %; bad-3 of occlusion fills {:.1} % ({} px), interpolated {:.1} % ({} px)",
            share(by_source[Source::Occlusion as usize]),
            by_source[Source::Occlusion as usize].0,
            share(by_source[Source::Interpolated as usize]),
            by_source[Source::Interpolated as usize].0,
        );
        // Over pixels both cameras see: #18's overall target (≤ 5 %, ≥ 99 % dense), and better than
        // matching alone overall and on plant pixels (#18 asks ≤ 3 % there: not yet on every preset).
        assert!(
            dense_density >= 99.0,
            "{plant:?}: dense density {dense_density:.2} %"
        );
        assert!(dense_bad3 <= 5.0, "{plant:?}: counted bad-3 {dense_bad3:.2} %");
        assert!(
            dense_bad3 < raw_bad3 && dense_plant_bad3 < raw_plant_bad3,
            "{plant:?}: counted bad-3 {dense_bad3:.2} % / plant {dense_plant_bad3:.2} % dense vs {raw_bad3:.2} % / {raw_plant_bad3:.2} % raw"
        );
        assert!(dense.source.iter().all(|&s| s <= Source::Plane as u8));
    }
}
