//! The registration check and online refinement over DDS (#19): a simulator bag is played into the
//! stereo node (dense, for its per-pixel sources) and the register node with `refine: true` and a
//! calibration file off by 0.4° and 4 mm; the node publishes a `RegistrationCheck` for the depth frames
//! it could pair with stereo, measuring the misplacement, and a latched refined transform that lies
//! closer to the true one than the file's (with the depth camera's 2D image, within 0.2 px), which
//! rclpy reads, latched; offline, `register refine --bag`, and the paper's chessboard test before and
//! after.

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;

use nalgebra::{Isometry3, Vector3};
use plantstereo_bag::BagReader;
use plantstereo_e2e::{
    bin, check_summary, dense_stereo_on_the_sim_window, heavy_dds_test, json_lines, loopback, play_bag,
    python, record_topics, scratch_with_bag, sim_rig, stop_node, stop_recorder, workspace, Guard, SimRig,
};
use plantstereo_msgs::geometry_msgs::TransformStamped;
use plantstereo_msgs::plantstereo::RegistrationCheck;
use plantstereo_register::align::{depth_points, image_motion};
use plantstereo_register::calib::CalibrationFile;
use plantstereo_register::messages::registration_from_infos;
use plantstereo_register::{depth_in_metres, DepthUnit};

/// Writes a calibration file of `wrong` into `dir`; with it the true registration error of any
/// transform (the mean ZED-left distance of the first depth image's points from where the true
/// transform puts them).
fn misplaced(dir: &Path, rig: &SimRig, wrong: &Isometry3<f64>) -> (PathBuf, impl Fn(&Isometry3<f64>) -> f64) {
    let calibration = dir.join("wrong.yaml");
    std::fs::write(
        &calibration,
        CalibrationFile::from_transform(wrong, None).to_yaml(),
    )
    .unwrap();
    let reg = registration_from_infos(&rig.depth_info, &rig.left, &rig.right, rig.mech_to_zed, 0.03).unwrap();
    let depth = depth_in_metres(&rig.depths[0].1, DepthUnit::Mm, 0.3, 1.5).unwrap();
    let points = depth_points(&reg, &depth, 8);
    let truth = rig.mech_to_zed;
    (calibration, move |t: &Isometry3<f64>| {
        image_motion(&reg, &points, &truth, t)
    })
}

#[test]
fn the_register_node_measures_and_refines_a_wrong_calibration() {
    let _serial = heavy_dds_test();
    // 2 Hz so that stereo matches every pair; the Mech-Mind every 3rd frame: 10 depth images.
    let (dir, sim_bag) = scratch_with_bag(
        "register_check",
        "frames: {count: 28, rate_hz: 2, mech_every: 3}\nmech: {color_image: true}\n",
    );
    let rig = sim_rig(&sim_bag);
    let (depths, truth) = (&rig.depths, rig.mech_to_zed);
    let wrong = Isometry3::new(
        Vector3::new(0.003, -0.002, 0.002),
        Vector3::new(0.4, -0.5, 0.3).normalize() * 0.4f64.to_radians(),
    ) * truth;
    let (calibration, error_of) = misplaced(&dir, &rig, &wrong);
    let before = error_of(&wrong);
    assert!(
        before > 3.0,
        "the perturbation misplaces the depth by {before} px"
    );

    let domain = 86;
    let mut register = Guard(
        loopback(bin("register"), domain)
            .args(["--ros-args", "-p", "refine:=true", "-p"])
            .arg(format!("calibration_file:={}", calibration.display()))
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let _stereo = dense_stereo_on_the_sim_window(domain);
    let recorded = dir.join("checks");
    let recorder = record_topics(
        domain,
        &recorded,
        &[
            "/plantstereo/registered/check",
            "/plantstereo/registered/refined_transform",
        ],
    );
    std::thread::sleep(Duration::from_millis(500));
    // Paced by the checks: each depth frame (with its 2D image) is checked before the next is played,
    // however fast this machine matches.
    let paced = [
        "--delay",
        "4",
        "--pace-after",
        "/mechmind/color_image",
        "--pace-by",
        "/plantstereo/registered/check",
    ];
    assert!(play_bag(domain, &sim_bag, &paced).wait().unwrap().success());
    std::thread::sleep(Duration::from_millis(1000));
    stop_recorder(recorder);
    // ROS 2 itself (rclpy on Fast DDS), joining late, reads the latched refined transform.
    let peer = loopback(python(), domain)
        .arg(workspace().join("tests/python/latched_transform.py"))
        .arg("/plantstereo/registered/refined_transform")
        .output()
        .unwrap();
    let log = stop_node(&mut register);
    assert!(peer.status.success(), "{}", String::from_utf8_lossy(&peer.stderr));
    let from_rclpy = json_lines(&peer.stdout).remove(0);
    eprintln!(
        "rclpy, joining late, received {} latched sample(s)",
        from_rclpy["received"]
    );

    let bag = BagReader::open(&recorded).unwrap();
    let checks: Vec<(u64, RegistrationCheck)> = bag.decoded("/plantstereo/registered/check").unwrap();
    let refined: Vec<(u64, TransformStamped)> =
        bag.decoded("/plantstereo/registered/refined_transform").unwrap();
    eprintln!(
        "{}",
        log.lines()
            .filter(|l| l.contains("WARN"))
            .take(5)
            .collect::<Vec<_>>()
            .join("\n")
    );
    for (_, c) in &checks {
        eprintln!(
            "{}, true error of its transform {:.2} px",
            check_summary(c),
            error_of(&c.transform.to_isometry())
        );
    }
    assert_eq!(checks.len(), depths.len(), "a check for every depth frame: {log}");
    let depth_stamps: Vec<_> = depths.iter().map(|(_, d)| d.header.stamp).collect();
    for (_, c) in &checks {
        assert!(
            depth_stamps.contains(&c.header.stamp),
            "checks are stamped as their depth image"
        );
        assert_eq!(c.header.frame_id, "zed_left_camera_frame_optical");
        assert!(c.refining);
    }
    // The first check measures the file's misplacement (within a factor of 2).
    let first = &checks[0].1;
    assert!(first.measured, "{first:?}");
    assert!(
        first.error_px > before / 2.0 && first.error_px < before * 2.0,
        "measured {} px for a true {before:.2} px",
        first.error_px
    );
    // Refinement moved, published the transform it uses, and that lies closer to the truth.
    let (_, last) = refined.last().expect("a refined transform was published");
    assert_eq!(last.child_frame_id, depths[0].1.header.frame_id);
    assert_eq!(last.header.frame_id, "zed_left_camera_frame_optical");
    let after = error_of(&last.transform.to_isometry());
    eprintln!("true error: calibration file {before:.2} px, refined {after:.2} px");
    // With the depth camera's 2D image (the scene renders it) the refinement reaches the truth.
    assert!(after < 0.2, "refined {after:.2} px from {before:.2} px");
    // The paper's chessboard test through the online refined transform.
    let refined_file = dir.join("refined_online.yaml");
    std::fs::write(
        &refined_file,
        CalibrationFile::from_transform(&last.transform.to_isometry(), None).to_yaml(),
    )
    .unwrap();
    let board = board_report(&board_frame(&dir), &refined_file, &rig);
    eprintln!("chessboard error (paper: 2.5 px) through the online refined transform: {board:.3} px");
    assert!(board < 0.1, "{board:.3} px");
    let (t, r) = (&last.transform.translation, &last.transform.rotation);
    assert_eq!(
        (&from_rclpy["stamp"], &from_rclpy["frame"], &from_rclpy["child"]),
        (
            &serde_json::json!([last.header.stamp.sec, last.header.stamp.nanosec]),
            &serde_json::json!("zed_left_camera_frame_optical"),
            &serde_json::json!(last.child_frame_id),
        ),
        "rclpy reads the last refined transform, latched: {from_rclpy}"
    );
    // The same doubles (JSON text parsed back may differ in the last bit).
    let values = |key: &str| -> Vec<f64> {
        from_rclpy[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    for (got, sent) in values("translation")
        .into_iter()
        .chain(values("rotation"))
        .zip([t.x, t.y, t.z, r.x, r.y, r.z, r.w])
    {
        assert!(
            (got - sent).abs() < 1e-12,
            "rclpy read {got}, the node sent {sent}"
        );
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// Renders the chessboard scene (the same rig) into `dir/board`; its frame's directory.
fn board_frame(dir: &Path) -> PathBuf {
    let out = std::process::Command::new(bin("sim"))
        .arg("--scene")
        .arg(workspace().join("launch_configs/config/board_scene.yaml"))
        .args(["render", "-o"])
        .arg(dir.join("board"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    dir.join("board/000000")
}

/// `register report --board 8x11` on a rendered board frame through `calibration`: the mean error (px).
fn board_report(frame: &Path, calibration: &Path, rig: &SimRig) -> f64 {
    let k = |k: &[f64; 9]| k.map(|v| v.to_string()).join(",");
    let out = std::process::Command::new(bin("register"))
        .args(["report", "--board", "8x11", "--depth-image"])
        .arg(frame.join("mech_color.png"))
        .arg("--depth-map")
        .arg(frame.join("mech_depth_mm.tiff"))
        .arg("--zed-image")
        .arg(frame.join("left.png"))
        .arg("--calibration")
        .arg(calibration)
        .args(["--k-depth", &k(&rig.depth_info.k), "--k-zed", &k(&rig.left.k)])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        stdout.lines().filter(|l| l.contains("→ error")).count(),
        88,
        "{stdout}"
    );
    let last = stdout.lines().last().unwrap();
    let mean = last
        .strip_prefix("mean reprojection error ")
        .and_then(|rest| rest.split_once(" px over 88 8x11 board corners"))
        .unwrap_or_else(|| panic!("{last}"))
        .0;
    mean.parse().unwrap()
}

#[test]
fn register_refine_on_a_recording_writes_a_closer_calibration() {
    let (dir, sim_bag) = scratch_with_bag("register_refine_bag", "frames: {count: 20, mech_every: 2}\n");
    let rig = sim_rig(&sim_bag);
    let (depths, truth) = (&rig.depths, rig.mech_to_zed);
    let wrong = Isometry3::new(
        Vector3::new(-0.002, 0.003, 0.001),
        Vector3::new(-0.2, 0.6, 0.4).normalize() * 0.35f64.to_radians(),
    ) * truth;
    let (calibration, error_of) = misplaced(&dir, &rig, &wrong);

    let refined = dir.join("refined.yaml");
    let out = std::process::Command::new(bin("register"))
        .args(["refine", "--bag"])
        .arg(&sim_bag)
        .arg("--calibration")
        .arg(&calibration)
        .arg("-o")
        .arg(&refined)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{stdout}");
    let file = CalibrationFile::parse(&std::fs::read_to_string(&refined).unwrap(), "refined.yaml").unwrap();
    let (before, after) = (error_of(&wrong), error_of(&file.transform()));
    eprintln!("true error: {before:.2} px → {after:.2} px");
    assert!(
        stdout.contains(&format!("of {}); transform moved by", depths.len())),
        "every depth frame was used: {stdout}"
    );
    assert_eq!(
        stdout.lines().filter(|l| l.contains(" ns  measured ")).count(),
        depths.len(),
        "a line per frame: {stdout}"
    );
    assert!(after < before / 2.0, "{before:.2} px → {after:.2} px");

    // The paper's chessboard test on the same rig, through the file refined from and the refined one.
    let board = board_frame(&dir);
    let board_error = |calibration: &Path| board_report(&board, calibration, &rig);
    let (board_before, board_after) = (board_error(&calibration), board_error(&refined));
    let board_truth = {
        let truth_file = dir.join("truth.yaml");
        std::fs::write(
            &truth_file,
            CalibrationFile::from_transform(&truth, None).to_yaml(),
        )
        .unwrap();
        board_error(&truth_file)
    };
    eprintln!(
        "chessboard error (paper: 2.5 px): true calibration {board_truth:.2} px, start {board_before:.2} px, refined {board_after:.2} px"
    );
    assert!(board_truth < 0.1, "{board_truth:.3} px");
    assert!(
        board_before > 3.0 && board_after < board_before / 2.0,
        "{board_before:.2} → {board_after:.2} px"
    );

    // A recording without the depth topic says what it lacks.
    let out = std::process::Command::new(bin("register"))
        .args(["refine", "--drivers", "mecheye2.0", "--bag"])
        .arg(&sim_bag)
        .arg("-o")
        .arg(dir.join("none.yaml"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("nothing to refine on: no depth image on /mechmind/depth_image"),
        "{stderr}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}
