//! Evaluation end to end: `eval pair` against the reference harness's metrics.py, `eval dataset` on a
//! simulated PlantStereo-layout dataset, the online node (register + stereo + eval over DDS) against
//! `eval pair` on the same recorded frames, and the dataset recorder read back by `eval dataset`.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use plantstereo_bag::BagReader;
use plantstereo_e2e::{
    bin, heavy_dds_test, json_lines, loopback, play_bag, python, record_topics, register_and_stereo,
    scratch_dir, scratch_with_bag, stop_recorder, workspace, Guard,
};
use plantstereo_eval::metrics::common_part;
use plantstereo_msgs::plantstereo::EvalMetrics;
use plantstereo_msgs::roi::Window;
use plantstereo_msgs::sensor_msgs::CameraInfo;
use plantstereo_msgs::stereo_msgs::DisparityImage;

/// Runs `eval ARGS`, asserts success and returns stdout.
fn eval(args: &[&str]) -> String {
    let out = Command::new(bin("eval")).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "eval {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Runs `eval ARGS`, asserts failure and returns stderr.
fn eval_fails(args: &[&str]) -> String {
    let out = Command::new(bin("eval")).args(args).output().unwrap();
    assert!(!out.status.success(), "eval {args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn close(a: &serde_json::Value, b: &serde_json::Value, what: &str) {
    let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
    assert!((a - b).abs() <= 1e-6 * b.abs().max(1.0), "{what}: {a} vs {b}");
}

#[test]
fn pair_metrics_equal_the_reference_harness() {
    let dir = scratch_dir("eval-pair");
    let frames = dir.join("frames");
    assert!(Command::new(bin("sim"))
        .args(["render", "--out", path(&frames)])
        .status()
        .unwrap()
        .success());
    let f = frames.join("000000");
    let est = dir.join("sgm.tiff");
    let out = Command::new(bin("stereo"))
        .args([
            "--left",
            path(&f.join("left.png")),
            "--right",
            path(&f.join("right.png")),
            "--out",
            path(&est),
        ])
        .args(["--min-disparity", "72", "--num-disparities", "64"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let gt = f.join("disparity.tiff");
    let ours = json_lines(eval(&["pair", path(&est), path(&gt)]).as_bytes())
        .pop()
        .unwrap();
    let reference = Command::new(python())
        .arg(workspace().join("tests/python/disparity_metrics.py"))
        .args([&est, &gt])
        .output()
        .unwrap();
    assert!(
        reference.status.success(),
        "{}",
        String::from_utf8_lossy(&reference.stderr)
    );
    let reference = json_lines(&reference.stdout).pop().unwrap();
    eprintln!("ours: {ours}\nmetrics.py: {reference}");
    assert_eq!(ours["gt_pixels"], reference["n_gt_valid"]);
    close(&ours["density"], &reference["density"], "density");
    for (block, theirs) in [("counted", "all"), ("valid_only", "valid_only")] {
        let (a, b) = (&ours[block], &reference[theirs]);
        assert_eq!(a["pixels"], b["n"], "{block} pixels");
        for (k, name) in ["bad1", "bad3", "bad5"].iter().enumerate() {
            close(&a["bad"][k], &b[*name], &format!("{block} {name}"));
        }
        close(&a["epe"], &b["epe"], &format!("{block} EPE"));
        close(&a["rmse"], &b["rmse"], &format!("{block} RMSE"));
    }
    let err = eval_fails(&["pair", path(&est), path(&dir.join("missing.tiff"))]);
    assert!(
        err.contains("cannot open") && err.contains("missing.tiff"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn dataset_tables_for_sgm_and_bm() {
    let dir = scratch_dir("eval-dataset");
    let root = dir.join("plantstereo");
    let status = Command::new(bin("sim"))
        .args([
            "dataset",
            "--out",
            path(&root),
            "--frames",
            "2",
            "--plants",
            "pepper",
            "--split",
            "1,0,1",
        ])
        .status()
        .unwrap();
    assert!(status.success());
    let out = dir.join("results");
    let json = eval(&[
        "dataset",
        path(&root),
        "--method",
        "sgm",
        "--method",
        "bm",
        "--window",
        "auto",
        "--truth",
        "high-accuracy,integer",
        "--format",
        "json",
        "--out",
        path(&out),
    ]);
    let rows: Vec<serde_json::Value> = serde_json::from_str(&json).unwrap();
    // 2 methods × 2 truths × (training, testing, all).
    assert_eq!(rows.len(), 12, "{json}");
    for method in ["SGM", "BM"] {
        let all = rows
            .iter()
            .find(|r| r["method"] == method && r["subset"] == "all" && r["truth"] == "disp_high_acc")
            .unwrap();
        assert_eq!(all["images"], 2);
        let m = &all["pixel_weighted"];
        let valid_bad3 = m["valid_only"]["bad"][1].as_f64().unwrap();
        assert!(
            valid_bad3 < 5.0 && m["density"].as_f64().unwrap() > 60.0,
            "{method}: {m}"
        );
        // Invalid estimates counted as 0 make every error at least as large.
        assert!(m["counted"]["epe"].as_f64().unwrap() > m["valid_only"]["epe"].as_f64().unwrap());
    }
    let markdown = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(
        markdown.contains("### Per subset and split") && markdown.contains("### Methods over all images")
    );
    assert!(
        markdown.contains("| SGM | disp_high_acc | pepper | training | 1 |"),
        "{markdown}"
    );
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 12 * 2, "{csv}");
    // The written estimates, scored again as a folder, give the SGM numbers back.
    let again = eval(&[
        "dataset",
        path(&root),
        "--method",
        path(&out.join("SGM")),
        "--format",
        "json",
    ]);
    let again: Vec<serde_json::Value> = serde_json::from_str(&again).unwrap();
    let pick = |rows: &[serde_json::Value], method: &str| {
        rows.iter()
            .find(|r| r["method"] == method && r["subset"] == "all" && r["truth"] == "disp_high_acc")
            .unwrap()["pixel_weighted"]
            .clone()
    };
    assert_eq!(pick(&again, "SGM"), pick(&rows, "SGM"));
    let err = eval_fails(&["dataset", path(&dir.join("nowhere")), "--method", "sgm"]);
    assert!(err.contains("nowhere: no such dataset folder"), "{err}");
    let err = eval_fails(&["dataset", path(&root), "--method", "sgm", "--subsets", "cactus"]);
    assert!(
        err.contains("no PlantStereo entries for subsets [\"cactus\"]"),
        "{err}"
    );
    let err = eval_fails(&["dataset", path(&root), "--method", "sift"]);
    assert!(
        err.contains("method 'sift': expected sgm, bm, or a folder"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// Writes disparity values (0 where invalid) as a TIFF for `eval pair`.
fn values_tiff(values: &[f32], w: u32, h: u32, path: &Path) {
    let zeroed: Vec<f32> = values
        .iter()
        .map(|d| if d.is_finite() { *d } else { 0.0 })
        .collect();
    plantstereo_msgs::float_tiff::write(path, w, h, &zeroed).unwrap();
}

#[test]
fn online_metrics_equal_the_offline_cli_and_the_recorder_round_trips() {
    let _serial = heavy_dds_test();
    // Three Mech-Mind frames (every 5th ZED frame), played slowly so the stereo node matches every pair.
    let (dir, sim_bag) = scratch_with_bag("eval-online", "frames: {count: 11, mech_every: 5}\n");
    let domain = 85;
    let _register_and_stereo = register_and_stereo(domain);
    let mut eval_node = Guard(
        loopback(bin("eval"), domain)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    // The recorder on the live topics too.
    let live_root = dir.join("live-dataset");
    let live = loopback(bin("eval"), domain)
        .args([
            "record",
            "--out",
            path(&live_root),
            "--subset",
            "tomato",
            "--min-density",
            "0.1",
        ])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let recorded = dir.join("run");
    let recorder = record_topics(
        domain,
        &recorded,
        &[
            "/plantstereo/eval/metrics",
            "/plantstereo/stereo/disparity",
            "/plantstereo/stereo/camera_info",
            "/plantstereo/registered/disparity",
            "/plantstereo/registered/camera_info",
            "/zed/zed_node/left/color/rect/image",
            "/zed/zed_node/right/color/rect/image",
        ],
    );
    std::thread::sleep(Duration::from_millis(500));
    assert!(play_bag(domain, &sim_bag, &["--delay", "4", "--rate", "0.15"])
        .wait()
        .unwrap()
        .success());
    std::thread::sleep(Duration::from_millis(3000));
    stop_recorder(recorder);
    Command::new("kill")
        .args(["-INT", &live.id().to_string()])
        .status()
        .unwrap();
    let live = live.wait_with_output().unwrap();
    assert!(live.status.success());
    let live = json_lines(&live.stdout).pop().unwrap();
    Command::new("kill")
        .args(["-INT", &eval_node.0.id().to_string()])
        .status()
        .unwrap();
    eval_node.0.wait().unwrap();
    let mut log = String::new();
    std::io::Read::read_to_string(&mut eval_node.0.stderr.take().unwrap(), &mut log).unwrap();
    assert!(log.contains("running summary"), "{log}");

    let bag = BagReader::open(&recorded).unwrap();
    let metrics: Vec<(u64, EvalMetrics)> = bag.decoded("/plantstereo/eval/metrics").unwrap();
    let stereo: Vec<(u64, DisparityImage)> = bag.decoded("/plantstereo/stereo/disparity").unwrap();
    let registered: Vec<(u64, DisparityImage)> = bag.decoded("/plantstereo/registered/disparity").unwrap();
    let stereo_infos: Vec<(u64, CameraInfo)> = bag.decoded("/plantstereo/stereo/camera_info").unwrap();
    let registered_infos: Vec<(u64, CameraInfo)> =
        bag.decoded("/plantstereo/registered/camera_info").unwrap();
    assert!(metrics.len() >= 2, "{} metrics messages", metrics.len());
    for (_, m) in &metrics {
        let (_, est) = stereo
            .iter()
            .find(|(_, s)| s.header.stamp == m.header.stamp)
            .expect("the scored stereo frame");
        let (_, gt) = registered
            .iter()
            .min_by_key(|(_, r)| (r.header.stamp.as_nanos() - m.header.stamp.as_nanos()).abs())
            .unwrap();
        // Both where they overlap in the frame (roi), each placed by the camera_info of its stamp.
        let window = |infos: &[(u64, CameraInfo)], d: &DisparityImage| {
            let (_, info) = infos
                .iter()
                .find(|(_, i)| i.header.stamp == d.header.stamp)
                .expect("the camera_info published with the disparity");
            Window::of_info(info).unwrap()
        };
        let (we, wg) = (window(&stereo_infos, est), window(&registered_infos, gt));
        let values = |d: &DisparityImage| plantstereo_eval::record::disparity_values(d).unwrap().2;
        let (est_part, gt_part) = common_part(&values(est), we, &values(gt), wg).expect("they overlap");
        let part = we.intersection(&wg).unwrap();
        let (e, g) = (dir.join("e.tiff"), dir.join("g.tiff"));
        values_tiff(&est_part, part.width, part.height, &e);
        values_tiff(&gt_part, part.width, part.height, &g);
        let offline = json_lines(eval(&["pair", path(&e), path(&g)]).as_bytes())
            .pop()
            .unwrap();
        let f = |v: &serde_json::Value| v.as_f64().unwrap();
        assert_eq!(m.gt_pixels as u64, offline["gt_pixels"].as_u64().unwrap());
        assert!((m.density - f(&offline["density"])).abs() < 1e-9);
        assert!((m.epe_valid_only - f(&offline["valid_only"]["epe"])).abs() < 1e-9);
        assert!((m.rmse_counted - f(&offline["counted"]["rmse"])).abs() < 1e-9);
        for k in 0..3 {
            assert!((m.bad_valid_only[k] - f(&offline["valid_only"]["bad"][k])).abs() < 1e-9);
            assert!((m.bad_counted[k] - f(&offline["counted"]["bad"][k])).abs() < 1e-9);
        }
        assert!(m.epe_valid_only < 1.5 && m.density > 50.0, "{m:?}");
    }

    // The recorder: bag → dataset, twice (numbering resumes), read back by `eval dataset`.
    let root = dir.join("dataset");
    let record = || {
        json_lines(
            eval(&[
                "record",
                "--bag",
                path(&recorded),
                "--out",
                path(&root),
                "--subset",
                "spinach",
                "--ratios",
                "1,0,1",
                // The depth camera sees a fifth of the whole frame.
                "--min-density",
                "0.1",
            ])
            .as_bytes(),
        )
        .pop()
        .unwrap()
    };
    let first = record();
    let second = record();
    let written = first["written"].as_u64().unwrap();
    assert_eq!(written, registered.len() as u64, "{first}");
    assert_eq!(first["first_number"], 0);
    assert_eq!(second["first_number"].as_u64().unwrap(), written);
    let rows: Vec<serde_json::Value> = serde_json::from_str(&eval(&[
        "dataset",
        path(&root),
        "--method",
        "bm",
        "--window",
        "auto",
        "--subsets",
        "spinach",
        "--format",
        "json",
    ]))
    .unwrap();
    let all = rows.iter().find(|r| r["subset"] == "all").unwrap();
    assert_eq!(all["images"].as_u64().unwrap(), 2 * written);
    // Live: every registered frame made an entry (the same ones the bag gave).
    assert_eq!(live["written"].as_u64().unwrap(), written, "{live}");
    let live_rows: Vec<serde_json::Value> = serde_json::from_str(&eval(&[
        "dataset",
        path(&live_root),
        "--method",
        "bm",
        "--window",
        "auto",
        "--subsets",
        "tomato",
        "--format",
        "json",
    ]))
    .unwrap();
    let live_all = live_rows.iter().find(|r| r["subset"] == "all").unwrap();
    assert_eq!(live_all["images"].as_u64().unwrap(), written);
    let err = eval_fails(&["record", "--bag", path(&dir.join("no-bag")), "--out", path(&root)]);
    assert!(
        err.contains("no-bag is neither a bag folder nor an .mcap file"),
        "{err}"
    );
    let err = eval_fails(&[
        "record",
        "--bag",
        path(&recorded),
        "--out",
        path(&root),
        "--left",
        "/wrong/topic",
    ]);
    assert!(err.contains("no messages on /wrong/topic"), "{err}");
    let err = eval_fails(&[
        "record",
        "--bag",
        path(&recorded),
        "--out",
        path(&root),
        "--subset",
        "a/b",
    ]);
    assert!(
        err.contains("subset 'a/b': expected a plain folder name"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}
