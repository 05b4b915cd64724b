//! The registration node over DDS: a simulator bag is played, the node registers each Mech-Mind depth
//! image, and the recorded disparity equals the library's result on the same input; bad input is
//! rejected with a logged reason while the node keeps running.

use std::process::{Command, Stdio};
use std::time::Duration;

use plantstereo_bag::BagReader;
use plantstereo_e2e::{
    bin, heavy_dds_test, loopback, play_bag, record_topics, scratch_with_bag, sim_rig, stop_node,
    stop_recorder, Guard, SimRig,
};
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_register::frame::output_window;
use plantstereo_register::messages::{registration_from_infos, to_messages};
use plantstereo_register::{depth_in_metres, DepthUnit, Mode};
use plantstereo_runtime::roi::Roi;

#[test]
fn registered_disparity_over_dds_matches_the_library() {
    let _serial = heavy_dds_test();
    // The Mech-Mind at 3 Hz (every 5th ZED frame), as the real camera: three depth images.
    let (dir, sim_bag) = scratch_with_bag("register", "frames: {count: 11, mech_every: 5}\n");

    let mut node = Guard(
        loopback(bin("register"), 82)
            .args(["--ros-args", "-p", "roi:=auto"])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let recorded = dir.join("registered");
    let recorder = record_topics(82, &recorded, &["/plantstereo/registered/disparity"]);
    std::thread::sleep(Duration::from_millis(500));
    // The node subscribes to depth once it sees the publisher (to match its QoS): give it time to.
    assert!(play_bag(82, &sim_bag, &["--delay", "4"])
        .wait()
        .unwrap()
        .success());
    // Bad input after the good: an RGB image on the depth topic is rejected, the node goes on.
    let bad = loopback(bin("topic"), 82)
        .args(["pub", "/mechmind/depth_map", "sensor_msgs/msg/Image"])
        .arg("{encoding: rgb8, width: 2, height: 1, step: 6, data: [1, 2, 3, 4, 5, 6]}")
        .args(["--times", "3", "--rate", "5"])
        .status()
        .unwrap();
    assert!(bad.success());
    std::thread::sleep(Duration::from_millis(3000)); // let the last registered frame reach the recorder
    stop_recorder(recorder);
    let log = stop_node(&mut node);
    assert!(
        log.contains("depth image rejected") && log.contains("rgb8 is not a depth encoding"),
        "{log}"
    );

    // The library on the same inputs.
    let SimRig {
        depths,
        depth_info,
        left,
        right,
        mech_to_zed,
    } = sim_rig(&sim_bag);
    let reg = registration_from_infos(&depth_info, &left, &right, mech_to_zed, 0.03).unwrap();
    let got: Vec<(u64, DisparityImage)> = BagReader::open(&recorded)
        .unwrap()
        .decoded("/plantstereo/registered/disparity")
        .unwrap();
    assert_eq!(
        got.len(),
        depths.len(),
        "one disparity per depth image: got stamps {:?} for {:?}",
        got.iter().map(|(_, m)| m.header.stamp).collect::<Vec<_>>(),
        depths.iter().map(|(_, d)| d.header.stamp).collect::<Vec<_>>()
    );
    let mut previous = None;
    for ((_, depth), (_, msg)) in depths.iter().zip(&got) {
        assert_eq!(msg.header.stamp, depth.header.stamp);
        assert_eq!(msg.header.frame_id, "zed_left_camera_frame_optical");
        let out = reg
            .register(
                &depth_in_metres(depth, DepthUnit::Mm, 0.3, 1.5).unwrap(),
                Mode::Mesh,
            )
            .unwrap();
        let window = output_window(&reg, Roi::Auto, (0.3, 1.5), &out.disparity, previous).unwrap();
        previous = Some(window);
        assert!(
            window.area() < (left.width * left.height) as u64,
            "where the depth camera looks: {window}"
        );
        let expected = to_messages(&reg, &out, msg.header.clone(), &left, window, (0.3, 1.5), -1.0);
        assert_eq!((msg.image.width, msg.image.height), (window.width, window.height));
        assert!(
            msg.image.data == expected.disparity.image.data,
            "disparity bytes differ from the library's"
        );
        assert_eq!(
            (msg.f, msg.t, msg.min_disparity, msg.max_disparity),
            (
                expected.disparity.f,
                expected.disparity.t,
                expected.disparity.min_disparity,
                expected.disparity.max_disparity
            )
        );
        assert_eq!(msg.valid_window, expected.disparity.valid_window);
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn calib_and_report_commands() {
    use nalgebra::{Isometry3, Point3, Vector3};
    let dir = std::env::temp_dir().join(format!("plantstereo-calib-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let truth = Isometry3::new(
        Vector3::new(0.03682, -0.05459, -0.02353),
        Vector3::new(0.02, -0.139, 0.019),
    );
    // Board poses seen by both cameras, as Zhang's method prints them (Rodrigues vector, translation).
    let mut poses = String::new();
    for (i, (r, t)) in [
        ([0.3, -0.1, 0.05], [0.05, -0.02, 0.7]),
        ([-0.2, 0.25, 0.0], [-0.08, 0.03, 0.85]),
        ([0.1, 0.1, 0.3], [0.0, 0.0, 0.75]),
    ]
    .iter()
    .enumerate()
    {
        let board_to_zed = Isometry3::new(Vector3::from(*t), Vector3::from(*r));
        let board_to_mech = truth.inverse() * board_to_zed;
        let (mr, mt) = (
            board_to_mech.rotation.scaled_axis(),
            board_to_mech.translation.vector,
        );
        // The Mech-Mind pose as a matrix for the last pair (both forms are accepted).
        let mech_r = if i == 2 {
            let m = board_to_mech.rotation.to_rotation_matrix();
            format!(
                "[{}]",
                (0..9)
                    .map(|k| m.matrix()[(k / 3, k % 3)].to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        } else {
            format!("[{}, {}, {}]", mr.x, mr.y, mr.z)
        };
        poses += &format!(
            "- zed: {{r: [{}, {}, {}], t: [{}, {}, {}]}}\n  mech: {{r: {mech_r}, t: [{}, {}, {}]}}\n",
            r[0], r[1], r[2], t[0], t[1], t[2], mt.x, mt.y, mt.z
        );
    }
    std::fs::write(dir.join("poses.yaml"), poses).unwrap();
    let out = Command::new(bin("register"))
        .arg("calib")
        .arg(dir.join("poses.yaml"))
        .arg("-o")
        .arg(dir.join("calib.yaml"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("3 calibrations averaged"));
    let text = std::fs::read_to_string(dir.join("calib.yaml")).unwrap();
    let file = plantstereo_register::calib::CalibrationFile::parse(&text, "calib.yaml").unwrap();
    assert!(
        (file.transform().to_homogeneous() - truth.to_homogeneous())
            .abs()
            .max()
            < 1e-9
    );
    assert!(file.spread.unwrap().rotation_max_deg < 1e-6);

    // Report: exact correspondences give 0 px.
    let (kd, kz) = (
        [2734.9911, 0.0, 964.9017, 0.0, 2734.7569, 622.0475, 0.0, 0.0, 1.0],
        [1384.4, 0.0, 612.0, 0.0, 1384.4, 287.0, 0.0, 0.0, 1.0],
    );
    let mut points = String::new();
    for (u, v, z) in [(900.0, 600.0, 0.75), (1300.0, 200.0, 0.7)] {
        let p = truth * Point3::new((u - kd[2]) / kd[0] * z, (v - kd[5]) / kd[4] * z, z);
        points += &format!(
            "- {{depth_px: [{u}, {v}], depth_m: {z}, zed_px: [{}, {}]}}\n",
            kz[0] * p.x / p.z + kz[2],
            kz[4] * p.y / p.z + kz[5]
        );
    }
    std::fs::write(dir.join("points.yaml"), points).unwrap();
    let join = |k: &[f64]| k.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(",");
    let out = Command::new(bin("register"))
        .arg("report")
        .arg(dir.join("points.yaml"))
        .arg("--calibration")
        .arg(dir.join("calib.yaml"))
        .args(["--k-depth", &join(&kd), "--k-zed", &join(&kz)])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("mean reprojection error 0.000 px over 2 points"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let bad = Command::new(bin("register"))
        .arg("calib")
        .arg(dir.join("points.yaml"))
        .arg("-o")
        .arg(dir.join("x.yaml"))
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr)
        .contains("points.yaml: expected a list of {zed: {r, t}, mech: {r, t}}"));
    std::fs::remove_dir_all(dir).unwrap();
}
