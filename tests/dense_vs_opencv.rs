//! What a phenotyping user gets, side by side in one run on 20 simulated pairs (the four plant presets,
//! five frames each, the paper's crop of HD2K, window 176..272; whole frames: see
//! nodes/eval/tests/scene_acceptance.rs), through `eval sim`: our SGM as the node runs it, SGM + dense
//! fill, OpenCV StereoSGBM and StereoSGBM + ximgproc's WLS filter (tests/python/sgbm_wls.py on the
//! pairs `eval sim --pairs-out` wrote), scored with the paper's counted metrics over the pixels both
//! cameras see, over every surface pixel and over plant pixels, and the clouds against the true
//! surfaces.

use std::process::Command;

use plantstereo_e2e::{bin, json_output, python, scratch_dir, workspace};

const PRESETS: [&str; 4] = ["tomato", "spinach", "pepper", "pumpkin"];

/// `eval sim` over the 20 pairs in the fixed window, with `args`; its JSON rows.
fn eval_sim(args: &[&str]) -> Vec<serde_json::Value> {
    let out = Command::new(bin("eval"))
        .args(["sim", "--frames", "5", "--seed", "3", "--window", "fixed"])
        .args([
            "--zed",
            "paper_crop",
            "--min-disparity",
            "176",
            "--num-disparities",
            "96",
            "--format",
            "json",
        ])
        .args(args)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice::<serde_json::Value>(&out.stdout)
        .unwrap()
        .as_array()
        .unwrap()
        .clone()
}

#[test]
fn dense_beside_opencv_sgbm_and_wls_on_twenty_pairs() {
    let dir = scratch_dir("dense-vs-opencv");
    let pairs = dir.join("pairs");
    let first = eval_sim(&["--method", "sgm", "--pairs-out", pairs.to_str().unwrap()]);
    assert_eq!(first[0]["pairs"], 20);
    for preset in PRESETS {
        for frame in 0..5 {
            let (sgbm, wls) = (dir.join("sgbm").join(preset), dir.join("wls").join(preset));
            std::fs::create_dir_all(&sgbm).unwrap();
            std::fs::create_dir_all(&wls).unwrap();
            json_output(
                Command::new(python())
                    .arg(workspace().join("tests/python/sgbm_wls.py"))
                    .arg(pairs.join(preset).join(format!("{frame}_left.png")))
                    .arg(pairs.join(preset).join(format!("{frame}_right.png")))
                    .args(["--min-disp", "176", "--num-disp", "96", "--sgbm-out"])
                    .arg(sgbm.join(format!("{frame}.tiff")))
                    .arg("--wls-out")
                    .arg(wls.join(format!("{frame}.tiff"))),
            );
        }
    }
    let folder = |name: &str, sub: &str| format!("{name}={}", dir.join(sub).display());
    let (sgbm, wls) = (folder("OpenCV SGBM", "sgbm"), folder("SGBM + WLS", "wls"));
    let rows = eval_sim(&[
        "--method",
        "sgm",
        "--method",
        "dense",
        "--method",
        &sgbm,
        "--method",
        &wls,
        "--by-preset",
    ]);
    let row = |method: &str, presets: &str| {
        rows.iter()
            .find(|r| r["method"].as_str().unwrap().starts_with(method) && r["presets"] == presets)
            .unwrap_or_else(|| panic!("no row for {method} over {presets}"))
    };
    let value = |r: &serde_json::Value, set: &str, key: &str| -> f64 {
        match key {
            "bad3" => r[set]["counted"]["bad"][1].as_f64().unwrap(),
            "density" => r[set]["density"].as_f64().unwrap(),
            other => r[set]["counted"][other].as_f64().unwrap(),
        }
    };
    for r in rows.iter().filter(|r| r["presets"] == "all") {
        eprintln!(
            "{:20} both-visible counted bad-3 {:.2} %, EPE {:.2} px, density {:.2} % | all bad-3 {:.2} % | plant bad-3 {:.2} %, coverage {:.2} % | flying {:.3} %, plant IoU {:.3}, height {:+.1} mm, canopy {:+.1} %",
            r["method"].as_str().unwrap(),
            value(r, "both", "bad3"),
            value(r, "both", "epe"),
            value(r, "both", "density"),
            value(r, "all", "bad3"),
            value(r, "plant", "bad3"),
            value(r, "plant", "density"),
            100.0 * r["flying_mean"].as_f64().unwrap(),
            r["plant_iou_worst"].as_f64().unwrap(),
            1e3 * r["height_error_worst"].as_f64().unwrap(),
            100.0 * r["canopy_error_worst"].as_f64().unwrap(),
        );
    }
    let (raw, dense) = (row("SGM (node", "all"), row("SGM + dense", "all"));
    let (opencv, filtered) = (row("OpenCV SGBM", "all"), row("SGBM + WLS", "all"));
    // #18 over pixels both cameras see: dense ≤ 5 % counted bad-3 at ≥ 99 % density, ahead of raw,
    // OpenCV SGBM and SGBM + WLS; full borders match more than OpenCV.
    assert!(value(dense, "both", "density") >= 99.0 && value(dense, "both", "bad3") <= 5.0);
    for other in [raw, opencv, filtered] {
        assert!(
            value(dense, "both", "bad3") < value(other, "both", "bad3"),
            "{other}"
        );
        assert!(
            value(dense, "plant", "bad3") < value(other, "plant", "bad3"),
            "{other}"
        );
    }
    assert!(value(raw, "both", "density") > value(opencv, "both", "density"));
    for preset in PRESETS {
        let (r, d) = (row("SGM (node", preset), row("SGM + dense", preset));
        assert!(
            value(d, "both", "density") >= 99.0 && value(d, "both", "bad3") <= 5.0,
            "{preset}"
        );
        assert!(
            value(d, "plant", "bad3") <= 3.0,
            "{preset}: plant pixels, counted bad-3"
        );
        assert!(value(d, "both", "bad3") < value(r, "both", "bad3"), "{preset}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}
