//! The simulator from the outside: OpenCV's SGBM (tests/python/opencv_stereo.py, the paper
//! parameters) matches its pairs about as well as real ones, and the live node serves the driver topics.

use std::process::{Command, Stdio};
use std::time::Duration;

use plantstereo_e2e::{bin, json_lines, loopback, python, workspace, Guard};

#[test]
fn opencv_sgbm_matches_simulated_pairs() {
    let out = std::env::temp_dir().join(format!("plantstereo-sim-sgbm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    for plant in ["spinach", "tomato", "pepper", "pumpkin"] {
        let scene = out.join(format!("{plant}.yaml"));
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(&scene, format!("seed: 3\nscene: {{plant: {plant}}}\n")).unwrap();
        let rendered = Command::new(bin("sim"))
            .arg("--scene")
            .arg(&scene)
            .args(["render", "--out"])
            .arg(out.join(plant))
            .status()
            .unwrap();
        assert!(rendered.success());
        let frame = out.join(plant).join("000000");
        let result = Command::new(python())
            .arg(workspace().join("tests/python/opencv_stereo.py"))
            .args([
                frame.join("left.png"),
                frame.join("right.png"),
                frame.join("disparity.tiff"),
            ])
            .args([
                "--method",
                "sgbm",
                "--min-disp",
                "0",
                "--num-disp",
                "256",
                "--threads",
                "1",
                "--repeat",
                "1",
            ])
            .output()
            .unwrap();
        assert!(
            result.status.success(),
            "{}",
            String::from_utf8_lossy(&result.stderr)
        );
        let line = json_lines(&result.stdout).pop().expect("one JSON line");
        let valid = &line["metrics"]["valid_only"];
        let (epe, bad3, density) = (
            valid["epe"].as_f64().unwrap(),
            valid["bad3"].as_f64().unwrap(),
            line["metrics"]["density"].as_f64().unwrap(),
        );
        eprintln!(
            "{plant}: OpenCV SGBM valid-only EPE {epe:.2} px, bad-3 {bad3:.1} %, density {density:.1} %"
        );
        assert!(epe < 1.5, "{plant}: EPE {epe} — the scene is unmatchable");
        assert!(
            epe > 0.05 && bad3 > 0.1,
            "{plant}: EPE {epe}, bad-3 {bad3} — the scene is trivial"
        );
        assert!(density > 50.0, "{plant}: density {density}");
    }
    std::fs::remove_dir_all(out).unwrap();
}

#[test]
fn live_simulator_serves_the_driver_topics() {
    let _sim = Guard(
        loopback(bin("sim"), 81)
            .args(["live", "--frames", "2", "--rate", "5"])
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let echo = |topic: &str, ty: &str, qos: &str| {
        loopback(bin("topic"), 81)
            .args(["echo", topic, ty, "--count", "2", "--timeout", "60", "--qos", qos])
            .stdout(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let info = echo(
        "/zed/zed_node/right/color/rect/camera_info",
        "sensor_msgs/msg/CameraInfo",
        "sensor",
    );
    let mech_info = echo("/mechmind/camera_info", "sensor_msgs/msg/CameraInfo", "sensor");
    let infos = json_lines(&info.wait_with_output().unwrap().stdout);
    assert_eq!(infos.len(), 2);
    assert_eq!(infos[0]["header"]["frame_id"], "zed_right_camera_frame_optical");
    assert_eq!(
        (infos[0]["width"].as_u64(), infos[0]["height"].as_u64()),
        (Some(1104), Some(621))
    );
    let tx = infos[0]["p"][3].as_f64().unwrap();
    assert!(
        (tx + 692.2 * 0.1216).abs() < 1e-6,
        "right P carries the baseline: {tx}"
    );
    let mech = json_lines(&mech_info.wait_with_output().unwrap().stdout);
    assert_eq!(mech[0]["width"].as_u64(), Some(1920));
    assert!((mech[0]["k"][0].as_f64().unwrap() - 2734.9911).abs() < 1e-9);
    // /tf_static is latched by two publishers (the ZED's tree, the calibration): a late subscriber
    // gets both, and the depth camera's pose in ZED-left follows through the chain.
    std::thread::sleep(Duration::from_millis(500));
    let tf = loopback(bin("topic"), 81)
        .args([
            "echo",
            "/tf_static",
            "tf2_msgs/msg/TFMessage",
            "--count",
            "2",
            "--timeout",
            "30",
            "--qos",
            "latched",
        ])
        .output()
        .unwrap();
    let mut buffer = plantstereo_runtime::TfBuffer::new();
    let messages = json_lines(&tf.stdout);
    assert_eq!(messages.len(), 2, "{messages:?}");
    for m in messages {
        let msg: plantstereo_msgs::tf2_msgs::TFMessage = serde_json::from_value(m).unwrap();
        buffer.insert_static(&msg);
    }
    let pose = buffer
        .lookup(
            "zed_left_camera_frame_optical",
            "mechmind_camera/depth_map",
            Default::default(),
        )
        .unwrap();
    let x = pose.translation.vector.x;
    assert!((x - 0.03682).abs() < 1e-9, "{x}");
}
