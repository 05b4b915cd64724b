//! Our matchers against OpenCV (the reference harness in ../shared/bench) on the same simulated pairs,
//! window and parameters: BM must agree with StereoBM, SGM must be at least as accurate as StereoSGBM.

use std::path::Path;
use std::process::Command;

use plantstereo_e2e::{bin, python, workspace};

/// valid-only bad-3 (%), EPE (px) and density (%) of a disparity tiff against the truth, by metrics.py.
fn score(estimate: &Path, truth: &Path) -> (f64, f64, f64) {
    let out = Command::new(python())
        .arg(workspace().join("../shared/bench/metrics.py"))
        .args([estimate, truth])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let v = &json["valid_only"];
    (
        v["bad3"].as_f64().unwrap(),
        v["epe"].as_f64().unwrap(),
        json["density"].as_f64().unwrap(),
    )
}

#[test]
fn bm_agrees_with_opencv_and_sgm_is_at_least_as_accurate() {
    let dir = std::env::temp_dir().join(format!("plantstereo-stereo-cv-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for plant in ["spinach", "pumpkin"] {
        std::fs::write(
            dir.join("scene.yaml"),
            format!("seed: 5\nscene: {{plant: {plant}}}\n"),
        )
        .unwrap();
        let frames = dir.join(plant);
        assert!(Command::new(bin("sim"))
            .arg("--scene")
            .arg(dir.join("scene.yaml"))
            .args(["render", "-o"])
            .arg(&frames)
            .status()
            .unwrap()
            .success());
        let f = frames.join("000000");
        let (left, right, truth) = (f.join("left.png"), f.join("right.png"), f.join("disparity.tiff"));
        for method in ["bm", "sgm"] {
            let ours = f.join(format!("ours_{method}.tiff"));
            let run = Command::new(bin("stereo"))
                .args([
                    "--method",
                    method,
                    "--min-disparity",
                    "176",
                    "--num-disparities",
                    "96",
                    "--left",
                ])
                .arg(&left)
                .arg("--right")
                .arg(&right)
                .arg("--out")
                .arg(&ours)
                .output()
                .unwrap();
            assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
            let reference = f.join(format!("opencv_{method}.tiff"));
            let cv_method = if method == "bm" { "bm" } else { "sgbm" };
            let cv = Command::new(python())
                .arg(workspace().join("../shared/bench/opencv_baseline.py"))
                .args([&left, &right])
                .args([
                    "--method",
                    cv_method,
                    "--min-disp",
                    "176",
                    "--num-disp",
                    "96",
                    "--threads",
                    "1",
                    "--repeat",
                    "1",
                    "--invalid-value",
                    "0",
                    "--out",
                ])
                .arg(&reference)
                .output()
                .unwrap();
            assert!(cv.status.success(), "{}", String::from_utf8_lossy(&cv.stderr));
            let (ours_bad3, ours_epe, ours_density) = score(&ours, &truth);
            let (cv_bad3, cv_epe, cv_density) = score(&reference, &truth);
            eprintln!(
                "{plant} {method}: ours bad-3 {ours_bad3:.2} % EPE {ours_epe:.3} density {ours_density:.1} % | OpenCV bad-3 {cv_bad3:.2} % EPE {cv_epe:.3} density {cv_density:.1} %"
            );
            if method == "bm" {
                assert!(
                    (ours_bad3 - cv_bad3).abs() < 0.2 && (ours_density - cv_density).abs() < 0.5,
                    "BM departs from StereoBM"
                );
                assert!(ours_epe <= cv_epe + 0.02);
            } else {
                assert!(
                    ours_bad3 <= cv_bad3 && ours_epe <= cv_epe,
                    "SGM less accurate than StereoSGBM"
                );
                // Density is within a point of OpenCV's, not yet above it (open in the stereo issue).
                assert!(
                    ours_density >= cv_density - 1.0,
                    "SGM density {ours_density} vs {cv_density}"
                );
            }
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}
