//! Our matchers against OpenCV (tests/python/opencv_stereo.py) on the same simulated pairs,
//! window and parameters: BM must agree with StereoBM and SGM must give StereoSGBM's disparities pixel
//! for pixel, on two pairs and on a 20-pair dataset of all four plants (printed side by side).

use std::path::Path;
use std::process::Command;

use plantstereo_e2e::{bin, python, workspace};

/// valid-only bad-3 (%), EPE (px) and density (%) of a disparity tiff against the truth, by metrics.py.
fn score(estimate: &Path, truth: &Path) -> (f64, f64, f64) {
    let out = Command::new(python())
        .arg(workspace().join("tests/python/disparity_metrics.py"))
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

/// Pixels where two disparity tiffs (0 = none) differ: in having a disparity, or by more than 1e-4 px.
fn differing_pixels(a: &Path, b: &Path) -> usize {
    let (a, b) = (
        plantstereo_msgs::float_tiff::read(a).unwrap(),
        plantstereo_msgs::float_tiff::read(b).unwrap(),
    );
    assert_eq!((a.0, a.1), (b.0, b.1), "sizes");
    a.2.iter()
        .zip(&b.2)
        .filter(|(x, y)| (**x > 0.0) != (**y > 0.0) || (*x - *y).abs() > 1e-4)
        .count()
}

/// The first frame of a seed-5 scene of `plant`, rendered under `dir/plant`; its folder.
fn render(dir: &Path, plant: &str) -> std::path::PathBuf {
    let scene = dir.join(format!("{plant}.yaml"));
    // The paper's crop of HD2K (its disparities of 176..272), as the OpenCV comparison was made on.
    std::fs::write(
        &scene,
        format!("seed: 5\nzed: {{publish: paper_crop}}\nscene: {{plant: {plant}}}\n"),
    )
    .unwrap();
    let frames = dir.join(plant);
    assert!(Command::new(bin("sim"))
        .arg("--scene")
        .arg(&scene)
        .args(["render", "-o"])
        .arg(&frames)
        .status()
        .unwrap()
        .success());
    frames.join("000000")
}

#[test]
fn bm_and_sgm_agree_with_opencv() {
    let dir = std::env::temp_dir().join(format!("plantstereo-stereo-cv-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for plant in ["spinach", "pumpkin"] {
        let f = render(&dir, plant);
        let (left, right, truth) = (f.join("left.png"), f.join("right.png"), f.join("disparity.tiff"));
        for method in ["bm", "sgm"] {
            let ours = f.join(format!("ours_{method}.tiff"));
            let reference = f.join(format!("opencv_{method}.tiff"));
            match_pair(method, By::Ours, &left, &right, &ours);
            match_pair(method, By::OpenCv, &left, &right, &reference);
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
                // Same cost, columns, paths, checks, 1/16 px sub-pixel, median and speckle filter as
                // StereoSGBM: the same disparities.
                assert_eq!(
                    differing_pixels(&ours, &reference),
                    0,
                    "SGM departs from StereoSGBM"
                );
                assert_eq!((ours_bad3, ours_epe, ours_density), (cv_bad3, cv_epe, cv_density));
            }
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// The first and last column of a disparity tiff holding any disparity (0 = none, as both write it).
fn matched_columns(path: &Path) -> (usize, usize) {
    let (w, _, data) = plantstereo_msgs::float_tiff::read(path).unwrap();
    let any = |x: usize| data.chunks_exact(w).any(|row| row[x] != 0.0);
    let first = (0..w).find(|&x| any(x)).expect("no disparity at all");
    let last = (0..w).rev().find(|&x| any(x)).unwrap();
    (first, last)
}

/// BM with a negative minimum disparity matches the columns StereoBM matches: before the fix it
/// matched 16 columns fewer on the left at −16 and 9 more on the right, where StereoBM stops.
#[test]
fn bm_with_a_negative_minimum_matches_opencvs_columns() {
    let dir = std::env::temp_dir().join(format!("plantstereo-stereo-negative-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let f = render(&dir, "spinach");
    // Roll the right image 200 px right (wrapping, so both borders have texture): the scene's 176..272
    // disparities become −24..72.
    let right = image::open(f.join("right.png")).unwrap().to_rgb8();
    let (w, h) = right.dimensions();
    let shifted = image::RgbImage::from_fn(w, h, |x, y| *right.get_pixel((x + w - 200) % w, y));
    shifted.save(f.join("right_shifted.png")).unwrap();
    let (left, right) = (f.join("left.png"), f.join("right_shifted.png"));
    let window = (-16, 96);
    let (ours, reference) = (f.join("ours_bm.tiff"), f.join("opencv_bm.tiff"));
    match_window("bm", By::Ours, &left, &right, &ours, window);
    match_window("bm", By::OpenCv, &left, &right, &reference, window);
    let (ours_cols, cv_cols) = (matched_columns(&ours), matched_columns(&reference));
    eprintln!("BM at −16..80: ours matches columns {ours_cols:?}, OpenCV {cv_cols:?} of {w}");
    assert_eq!(ours_cols, cv_cols);
    // Within them the two agree as BM and StereoBM do at a positive minimum: the same pixels matched
    // (to 0.5 %), the same disparities to a pixel (StereoBM's are 1/16 px steps, ours continuous).
    let (a, b) = (
        plantstereo_msgs::float_tiff::read(&ours).unwrap().2,
        plantstereo_msgs::float_tiff::read(&reference).unwrap().2,
    );
    let matched = b.iter().filter(|d| **d != 0.0).count();
    let validity = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| (**x != 0.0) != (**y != 0.0))
        .count();
    let apart = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| **x != 0.0 && **y != 0.0 && (*x - *y).abs() > 1.0)
        .count();
    eprintln!("OpenCV matched {matched}; matched by one only {validity}; more than 1 px apart {apart}");
    assert!(
        validity * 200 < matched,
        "{validity} of {matched} pixels matched by one only"
    );
    assert!(
        apart * 1000 < matched,
        "{apart} of {matched} pixels more than 1 px apart"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// Who matches a pair: OpenCV (StereoSGBM | StereoBM through the reference harness), or ours with
/// OpenCV's borders or full ones.
#[derive(Clone, Copy, PartialEq)]
enum By {
    OpenCv,
    Ours,
    OursFull,
}

/// `by`'s `method` (sgm | bm) on one pair into `out`, window 176..272.
fn match_pair(method: &str, by: By, left: &Path, right: &Path, out: &Path) {
    match_window(method, by, left, right, out, (176, 96));
}

/// As `match_pair`, with the window (min_disparity, num_disparities).
fn match_window(method: &str, by: By, left: &Path, right: &Path, out: &Path, window: (i32, usize)) {
    let window = [window.0.to_string(), window.1.to_string()];
    let window = [window[0].as_str(), window[1].as_str()];
    let run = if by != By::OpenCv {
        let borders = if by == By::OursFull { "full" } else { "opencv" };
        // The paper's SGM as StereoSGBM runs it: constant P2 and its sample's speckle range (the node's
        // defaults adapt P2 to colour and use 2 px).
        Command::new(bin("stereo"))
            .args(["--method", method, "--borders", borders])
            .args(["--p2-colour-scale", "0", "--speckle-range", "32"])
            .arg(format!("--min-disparity={}", window[0]))
            .args(["--num-disparities", window[1]])
            .arg("--left")
            .arg(left)
            .arg("--right")
            .arg(right)
            .arg("--out")
            .arg(out)
            .output()
    } else {
        let cv_method = if method == "bm" { "bm" } else { "sgbm" };
        Command::new(python())
            .arg(workspace().join("tests/python/opencv_stereo.py"))
            .args([left, right])
            .args(["--method", cv_method, &format!("--min-disp={}", window[0])])
            .args(["--num-disp", window[1]])
            .args(["--threads", "1", "--repeat", "1", "--invalid-value", "0", "--out"])
            .arg(out)
            .output()
    }
    .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
}

#[test]
fn sgm_on_a_twenty_pair_dataset_beside_opencv() {
    let dir = std::env::temp_dir().join(format!("plantstereo-stereo-dataset-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let scene = std::env::temp_dir().join(format!("plantstereo-dataset-{}.yaml", std::process::id()));
    std::fs::write(&scene, "seed: 11\nzed: {publish: paper_crop}\n").unwrap();
    assert!(Command::new(bin("sim"))
        .arg("--scene")
        .arg(&scene)
        .args(["dataset", "--frames", "5", "--split", "0,0,1", "-o"])
        .arg(&dir)
        .status()
        .unwrap()
        .success());
    // Per plant and overall: (bad-3, EPE, density) sums for ours, OpenCV and ours with full borders,
    // and the pair count.
    let mut rows: Vec<(String, [f64; 9], usize)> = Vec::new();
    let mut differing = 0;
    for plant in ["spinach", "tomato", "pepper", "pumpkin"] {
        let split = dir.join(plant).join("testing");
        let mut sums = [0.0f64; 9];
        let mut pairs = 0;
        for entry in std::fs::read_dir(split.join("left_view")).unwrap() {
            let left = entry.unwrap().path();
            let name = left.file_stem().unwrap().to_string_lossy().to_string();
            let right = split.join("right_view").join(left.file_name().unwrap());
            let truth = split.join("disp_high_acc").join(format!("{name}.tiff"));
            for (k, by, tag) in [
                (0, By::Ours, "ours"),
                (3, By::OpenCv, "cv"),
                (6, By::OursFull, "full"),
            ] {
                let out = split.join(format!("{name}_{tag}.tiff"));
                match_pair("sgm", by, &left, &right, &out);
                let (bad3, epe, density) = score(&out, &truth);
                sums[k] += bad3;
                sums[k + 1] += epe;
                sums[k + 2] += density;
            }
            differing += differing_pixels(
                &split.join(format!("{name}_ours.tiff")),
                &split.join(format!("{name}_cv.tiff")),
            );
            pairs += 1;
        }
        rows.push((plant.to_string(), sums, pairs));
    }
    let total = rows.iter().fold(([0.0; 9], 0), |(mut s, n), (_, r, p)| {
        for (a, b) in s.iter_mut().zip(r) {
            *a += b;
        }
        (s, n + p)
    });
    rows.push(("all".into(), total.0, total.1));
    eprintln!("mean over pairs, window 176..272, valid-only | ours bad-3 / EPE / density | OpenCV SGBM bad-3 / EPE / density | ours, full borders");
    for (plant, s, n) in &rows {
        let m: Vec<f64> = s.iter().map(|v| v / *n as f64).collect();
        eprintln!(
            "{plant:8} ({n:2} pairs) | {:.2} % / {:.3} px / {:.2} % | {:.2} % / {:.3} px / {:.2} % | {:.2} % / {:.3} px / {:.2} %",
            m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]
        );
    }
    let (s, n) = (total.0, total.1 as f64);
    assert!(n >= 20.0, "{n} pairs");
    // StereoSGBM's disparities pixel for pixel, so bad-3, EPE and density are OpenCV's.
    eprintln!("pixels differing from OpenCV over the {n} pairs: {differing}");
    assert_eq!(differing, 0, "SGM departs from StereoSGBM");
    let (bad3, cv_bad3) = (s[0] / n, s[3] / n);
    assert!(bad3 <= cv_bad3, "bad-3 {bad3} vs OpenCV {cv_bad3}");
    assert!(s[1] / n <= s[4] / n, "EPE {} vs OpenCV {}", s[1] / n, s[4] / n);
    assert!(
        s[2] / n >= s[5] / n,
        "density {} vs OpenCV {}",
        s[2] / n,
        s[5] / n
    );
    // Full borders add the left columns the right camera sees (this window's first 96 columns
    // hold most of them) without matching worse where they match.
    let (full_density, cv_density) = (s[8] / n, s[5] / n);
    assert!(
        full_density >= cv_density + 2.0,
        "full borders: density {full_density:.2} % vs OpenCV's {cv_density:.2} %"
    );
    assert!(
        s[6] / n <= cv_bad3 + 1.0,
        "full borders: bad-3 {} vs OpenCV {cv_bad3}",
        s[6] / n
    );
    std::fs::remove_dir_all(dir).unwrap();
    std::fs::remove_file(scene).unwrap();
}
