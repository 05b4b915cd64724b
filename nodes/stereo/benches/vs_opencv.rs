//! SGM against OpenCV's StereoSGBM on the same simulated pair, window and parameters, one thread, in one
//! run (OpenCV through ../shared/bench/opencv_baseline.py in the workspace's .venv). Prints time ratios
//! and accuracy side by side. Run: `cargo bench -p plantstereo_stereo`.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use plantstereo_sim::{render, Scene, SceneConfig};
use plantstereo_stereo::sgm::{compute, SgmParams};
use plantstereo_stereo::Window;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let dir = std::env::temp_dir().join(format!("plantstereo-stereo-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = Scene::build(&SceneConfig::default());
    let frames = render(&scene, 0);
    frames.left.save(dir.join("left.png")).unwrap();
    frames.right.save(dir.join("right.png")).unwrap();
    plantstereo_sim::output::write_tiff_f32(&dir.join("gt.tiff"), 1046, 606, &frames.truth.disparity)
        .unwrap();
    let t = &frames.truth;
    println!("1046×606 simulated spinach pair, one thread, median of 3");
    println!(
        "{:<16} {:>10} {:>10} {:>7} | {:>8} {:>8} {:>8} | {:>8} {:>8} {:>8}",
        "window", "ours s", "opencv s", "ratio", "bad-3", "EPE", "density", "cv bad-3", "cv EPE", "cv dens"
    );
    for window in [
        Window {
            min_disparity: 176,
            num_disparities: 96,
        },
        Window {
            min_disparity: 160,
            num_disparities: 128,
        },
    ] {
        let mut times = Vec::new();
        let mut map = None;
        for _ in 0..3 {
            let started = Instant::now();
            map = Some(compute(&frames.left, &frames.right, window, &SgmParams::default()).unwrap());
            times.push(started.elapsed().as_secs_f64());
        }
        times.sort_by(f64::total_cmp);
        let map = map.unwrap();
        let (mut err, mut bad, mut n) = (0.0, 0usize, 0usize);
        for (d, g) in map.data.iter().zip(&t.disparity) {
            if d.is_finite() && *g > 0.0 && *g < 256.0 {
                err += (d - g).abs() as f64;
                bad += ((d - g).abs() > 3.0) as usize;
                n += 1;
            }
        }
        let out = Command::new(root.join(".venv/bin/python"))
            .arg(root.join("../shared/bench/opencv_baseline.py"))
            .args([dir.join("left.png"), dir.join("right.png"), dir.join("gt.tiff")])
            .args(["--method", "sgbm", "--threads", "1", "--repeat", "3"])
            .args([
                "--min-disp",
                &window.min_disparity.to_string(),
                "--num-disp",
                &window.num_disparities.to_string(),
            ])
            .output()
            .expect("run ../shared/bench/opencv_baseline.py (scripts/setup-python installs OpenCV)");
        let text = String::from_utf8_lossy(&out.stdout);
        let json: serde_json::Value = text
            .lines()
            .rev()
            .find_map(|l| serde_json::from_str(l).ok())
            .unwrap_or_else(|| {
                panic!(
                    "no JSON from the OpenCV harness: {}",
                    String::from_utf8_lossy(&out.stderr)
                )
            });
        let number = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
        let cv_time = number(&json["time_s_median"]);
        let valid = &json["metrics"]["valid_only"];
        println!(
            "{:<16} {:>10.3} {:>10.3} {:>7.2} | {:>7.2}% {:>8.3} {:>7.1}% | {:>7.2}% {:>8.3} {:>7.1}%",
            format!(
                "{}..{}",
                window.min_disparity,
                window.min_disparity + window.num_disparities as i32
            ),
            times[1],
            cv_time,
            times[1] / cv_time,
            100.0 * bad as f64 / n as f64,
            err / n as f64,
            100.0 * map.density(),
            number(&valid["bad3"]),
            number(&valid["epe"]),
            number(&json["metrics"]["density"]),
        );
    }
    std::fs::remove_dir_all(dir).unwrap();
}
