//! What a phenotyping user gets, side by side in one run on 20 simulated pairs (the four plant presets,
//! five frames each, window 176..272): our SGM as the node runs it (raw), raw + dense fill, OpenCV
//! StereoSGBM and StereoSGBM + ximgproc's WLS filter (tests/python/sgbm_wls.py), scored with the paper's
//! counted metrics (an invalid pixel counts as disparity 0) over the pixels both cameras see and over
//! every pixel with a surface, plus plant-pixel coverage and counted bad-3 on plant pixels.

use std::process::Command;

use plantstereo_e2e::{json_output, python, scratch_dir, workspace};
use plantstereo_sim::{render, PlantKind, Scene, SceneConfig};
use plantstereo_stereo::dense::{densify, DenseParams};
use plantstereo_stereo::matcher::{Matcher, MatcherConfig};
use plantstereo_stereo::sgm::compute;
use plantstereo_stereo::{Borders, Window};

/// Sums over pixels for one method: counted bad-1/3/5, |error|, error², count; and density.
#[derive(Default, Clone, Copy)]
struct Sums {
    n: f64,
    bad: [f64; 3],
    abs: f64,
    sq: f64,
    valid: f64,
}

impl Sums {
    fn add(&mut self, estimate: f32, truth: f32) {
        let valid = estimate.is_finite();
        let e = (if valid { estimate } else { 0.0 } - truth).abs() as f64;
        self.n += 1.0;
        for (b, t) in self.bad.iter_mut().zip([1.0, 3.0, 5.0]) {
            *b += (e > t) as u8 as f64;
        }
        self.abs += e;
        self.sq += e * e;
        self.valid += valid as u8 as f64;
    }

    fn row(&self) -> String {
        let p = |v: f64| 100.0 * v / self.n;
        format!(
            "{:6.2} {:6.2} {:6.2} {:7.2} {:7.2} {:7.2}",
            p(self.bad[0]),
            p(self.bad[1]),
            p(self.bad[2]),
            self.abs / self.n,
            (self.sq / self.n).sqrt(),
            p(self.valid)
        )
    }

    fn bad3(&self) -> f64 {
        100.0 * self.bad[1] / self.n
    }

    fn density(&self) -> f64 {
        100.0 * self.valid / self.n
    }
}

const METHODS: [&str; 4] = ["raw (node defaults)", "dense", "OpenCV SGBM", "SGBM + WLS"];

#[test]
fn dense_beside_opencv_sgbm_and_wls_on_twenty_pairs() {
    let dir = scratch_dir("dense-vs-opencv");
    let window = Window {
        min_disparity: 176,
        num_disparities: 96,
    };
    // The node's and the CLI's SGM: the paper's parameters over the full width, P2 adapted to colour.
    let Ok(Matcher::Sgm(params)) = MatcherConfig::default().matcher() else {
        panic!("SGM by default")
    };
    assert_eq!((params.borders, params.p2_colour_scale), (Borders::Full, 10));
    // [method] over both-visible pixels, over every surface pixel, over both-visible plant pixels.
    let mut both = [Sums::default(); 4];
    let mut all = [Sums::default(); 4];
    let mut plant = [Sums::default(); 4];
    let mut pairs = 0;
    // Per preset, over both-visible pixels: raw and dense over all pixels, then over plant pixels.
    let mut presets = Vec::new();
    for kind in [
        PlantKind::Tomato,
        PlantKind::Spinach,
        PlantKind::Pepper,
        PlantKind::Pumpkin,
    ] {
        let mut preset = [Sums::default(); 4];
        let mut config = SceneConfig::default();
        config.scene.plant = kind;
        config.seed = 3;
        let scene = Scene::build(&config);
        for frame in 0..5 {
            let frames = render(&scene, frame);
            let t = &frames.truth;
            let raw = compute(&frames.left, &frames.right, window, &params).unwrap();
            let dense = densify(&raw, &frames.left, &frames.right, &DenseParams::default());
            let (left, right) = (dir.join("left.png"), dir.join("right.png"));
            frames.left.save(&left).unwrap();
            frames.right.save(&right).unwrap();
            let (sgbm, wls) = (dir.join("sgbm.tiff"), dir.join("wls.tiff"));
            json_output(
                Command::new(python())
                    .arg(workspace().join("tests/python/sgbm_wls.py"))
                    .args([&left, &right])
                    .args(["--min-disp", "176", "--num-disp", "96", "--sgbm-out"])
                    .arg(&sgbm)
                    .arg("--wls-out")
                    .arg(&wls),
            );
            let read = |p: &std::path::Path| plantstereo_msgs::float_tiff::read(p).unwrap().2;
            let estimates = [raw.data, dense.map.data, read(&sgbm), read(&wls)];
            for k in 0..t.disparity.len() {
                let truth = t.disparity[k];
                if truth <= 0.0 {
                    continue;
                }
                let seen_by_both = t.visible_right[k] && (k % t.width) as i32 >= window.min_disparity;
                for (m, estimate) in estimates.iter().enumerate() {
                    all[m].add(estimate[k], truth);
                    if seen_by_both {
                        both[m].add(estimate[k], truth);
                        if m < 2 {
                            preset[m].add(estimate[k], truth);
                        }
                        if t.labels[k] == 2 {
                            plant[m].add(estimate[k], truth);
                            if m < 2 {
                                preset[2 + m].add(estimate[k], truth);
                            }
                        }
                    }
                }
            }
            pairs += 1;
        }
        presets.push((kind, preset));
    }
    eprintln!("{pairs} pairs, window 176..272, counted (invalid = 0): bad-1 bad-3 bad-5 (%)  EPE  RMSE (px)  density (%)");
    for (title, sums) in [
        ("pixels both cameras see", &both),
        ("every surface pixel", &all),
        ("plant pixels both cameras see", &plant),
    ] {
        eprintln!("{title}:");
        for (m, s) in sums.iter().enumerate() {
            eprintln!("  {:20} {}", METHODS[m], s.row());
        }
    }
    eprintln!("per preset, both-visible, counted bad-3 / density: raw → dense | plant pixels raw → dense");
    for (kind, [raw, dense, raw_plant, dense_plant]) in &presets {
        eprintln!(
            "  {kind:?}: {:.2} % / {:.2} % → {:.2} % / {:.2} % | {:.2} % → {:.2} % / {:.2} %",
            raw.bad3(),
            raw.density(),
            dense.bad3(),
            dense.density(),
            raw_plant.bad3(),
            dense_plant.bad3(),
            dense_plant.density()
        );
        assert!(dense.density() >= 99.0 && dense.bad3() <= 5.0, "{kind:?}");
        assert!(dense_plant.bad3() <= 3.0, "{kind:?}: plant pixels, counted bad-3");
        assert!(
            dense.bad3() < raw.bad3() && dense_plant.bad3() <= raw_plant.bad3(),
            "{kind:?}"
        );
    }
    assert_eq!(pairs, 20);
    let [raw, dense, sgbm, wls] = both;
    // Dense: #18's targets over pixels both cameras see, and ahead of OpenCV's answers.
    assert!(dense.density() >= 99.0, "dense density {:.2} %", dense.density());
    assert!(dense.bad3() <= 5.0, "dense counted bad-3 {:.2} %", dense.bad3());
    assert!(
        dense.bad3() < sgbm.bad3() && dense.bad3() < wls.bad3() && dense.bad3() < raw.bad3(),
        "dense {:.2} % vs SGBM {:.2} %, WLS {:.2} %, raw {:.2} %",
        dense.bad3(),
        sgbm.bad3(),
        wls.bad3(),
        raw.bad3()
    );
    // Full borders match at least what OpenCV matches, plus the border columns.
    assert!(
        raw.density() > sgbm.density(),
        "raw {:.2} % vs SGBM {:.2} %",
        raw.density(),
        sgbm.density()
    );
    assert!(plant[1].density() >= 99.0 && plant[1].bad3() < plant[2].bad3());
    std::fs::remove_dir_all(dir).unwrap();
}
