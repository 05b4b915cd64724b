//! Two separate processes of this workspace exchange Image and CameraInfo over DDS on loopback;
//! the receiver's messages are compared field by field with what the sender published.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use plantstereo_e2e::{bin, json_lines, loopback, Guard};
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};

/// Starts `topic echo` and then `topic pub`, and returns the echoed JSON lines.
fn exchange(
    domain: u16,
    topic: &str,
    msg_type: &str,
    value: &str,
    qos: &str,
    count: usize,
) -> Vec<serde_json::Value> {
    let echo = loopback(bin("topic"), domain)
        .args([
            "echo",
            topic,
            msg_type,
            "--count",
            &count.to_string(),
            "--timeout",
            "30",
            "--qos",
            qos,
        ])
        .stdout(Stdio::piped())
        .spawn()
        .expect("start topic echo");
    std::thread::sleep(Duration::from_millis(300));
    let _publisher = Guard(
        loopback(bin("topic"), domain)
            .args([
                "pub", topic, msg_type, value, "--rate", "10", "--times", "300", "--qos", qos,
            ])
            .stdout(Stdio::null())
            .spawn()
            .expect("start topic pub"),
    );
    let started = Instant::now();
    let out = echo.wait_with_output().expect("echo output");
    assert!(
        out.status.success(),
        "topic echo failed after {:?}",
        started.elapsed()
    );
    json_lines(&out.stdout)
}

#[test]
fn image_crosses_processes_intact() {
    // 320×240 rgb8 (230 kB) is fragmented by DDS, and rows carry 4 bytes of padding.
    let (width, height, step) = (320u32, 240u32, 964u32);
    let data: Vec<u8> = (0..height * step).map(|i| (i * 7 % 251) as u8).collect();
    let sent = Image {
        header: plantstereo_msgs::std_msgs::Header::new(
            plantstereo_msgs::builtin_interfaces::Time {
                sec: 1_700_000_123,
                nanosec: 456_789,
            },
            "zed_left_camera_frame_optical",
        ),
        height,
        width,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step,
        data,
    };
    let file = std::env::temp_dir().join(format!("plantstereo-image-{}.json", std::process::id()));
    std::fs::write(&file, serde_json::to_string(&sent).unwrap()).unwrap();
    let lines = exchange(
        31,
        "/zed/zed_node/left/color/rect/image",
        "sensor_msgs/msg/Image",
        &format!("@{}", file.display()),
        "sensor",
        2,
    );
    std::fs::remove_file(&file).unwrap();
    assert_eq!(lines.len(), 2);
    for line in lines {
        let got: Image = serde_json::from_value(line).unwrap();
        assert_eq!(got.header, sent.header);
        assert_eq!(
            (got.height, got.width, got.step),
            (sent.height, sent.width, sent.step)
        );
        assert_eq!(got.encoding, "rgb8");
        assert_eq!(got.is_bigendian, 0);
        assert_eq!(got.data.len(), sent.data.len());
        assert!(got.data == sent.data, "image bytes differ");
    }
}

#[test]
fn camera_info_crosses_processes_intact() {
    let value = "{header: {stamp: {sec: 12, nanosec: 34}, frame_id: zed_right}, height: 606, width: 1046, \
                 distortion_model: plumb_bob, d: [0.1, -0.2, 0.0, 0.0, 0.05], \
                 k: [1385.88, 0, 523.5, 0, 1386.0, 303.2, 0, 0, 1], r: [1, 0, 0, 0, 1, 0, 0, 0, 1], \
                 p: [1384.4, 0, 523.5, -168.343, 0, 1384.4, 303.2, 0, 0, 0, 1, 0], binning_x: 1, binning_y: 1, \
                 roi: {x_offset: 3, y_offset: 4, height: 600, width: 1040, do_rectify: true}}";
    let lines = exchange(
        32,
        "/zed/zed_node/right/color/rect/camera_info",
        "sensor_msgs/msg/CameraInfo",
        value,
        "reliable",
        1,
    );
    let got: CameraInfo = serde_json::from_value(lines[0].clone()).unwrap();
    assert_eq!(got.header.stamp.sec, 12);
    assert_eq!(got.header.stamp.nanosec, 34);
    assert_eq!(got.header.frame_id, "zed_right");
    assert_eq!((got.height, got.width), (606, 1046));
    assert_eq!(got.distortion_model, "plumb_bob");
    assert_eq!(got.d, [0.1, -0.2, 0.0, 0.0, 0.05]);
    assert_eq!(got.k, [1385.88, 0.0, 523.5, 0.0, 1386.0, 303.2, 0.0, 0.0, 1.0]);
    assert_eq!(got.r, [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    assert_eq!(got.p[3], -168.343);
    assert_eq!((got.binning_x, got.binning_y), (1, 1));
    assert_eq!(
        (
            got.roi.x_offset,
            got.roi.y_offset,
            got.roi.width,
            got.roi.do_rectify
        ),
        (3, 4, 1040, true)
    );
    let rig = plantstereo_msgs::camera_model::PinholeCamera::from_camera_info(&got).unwrap();
    assert!(
        (-rig.tx() / rig.fx() - 0.1216).abs() < 1e-6,
        "baseline survives the trip"
    );
}

#[test]
fn remapped_names_and_unknown_types() {
    // `-r` on the subscriber moves it onto the publisher's topic.
    let echo = loopback(bin("topic"), 33)
        .args([
            "echo",
            "chatter_in",
            "std_msgs/msg/Header",
            "--count",
            "1",
            "--timeout",
            "30",
        ])
        .args([
            "--ros-args",
            "-r",
            "chatter_in:=/robot/header",
            "-r",
            "__ns:=/robot",
        ])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let _publisher = Guard(
        loopback(bin("topic"), 33)
            .args([
                "pub",
                "header",
                "std_msgs/msg/Header",
                "{frame_id: remapped}",
                "--rate",
                "10",
                "--times",
                "300",
            ])
            .args(["--ros-args", "-r", "__ns:=/robot"])
            .spawn()
            .unwrap(),
    );
    let out = echo.wait_with_output().unwrap();
    assert!(out.status.success());
    assert_eq!(json_lines(&out.stdout)[0]["frame_id"], "remapped");

    let out = Command::new(bin("topic"))
        .args(["echo", "/x", "foo_msgs/msg/Bar", "--count", "1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown message type 'foo_msgs/msg/Bar'"));
    let out = Command::new(bin("topic"))
        .args(["list", "--ros-args", "--bogus"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown ROS argument '--bogus'"));
}

#[test]
fn sigterm_and_sigint_stop_a_node_cleanly() {
    for signal in ["-TERM", "-INT"] {
        let mut echo = loopback(bin("topic"), 34)
            .args(["echo", "/idle", "std_msgs/msg/Header"])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(500));
        let sent = Command::new("kill")
            .args([signal, &echo.id().to_string()])
            .status()
            .unwrap();
        assert!(sent.success());
        let started = Instant::now();
        let status = loop {
            if let Some(status) = echo.try_wait().unwrap() {
                break status;
            }
            assert!(
                started.elapsed() < Duration::from_secs(5),
                "node ignored {signal}"
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        assert!(status.success(), "{signal}: node exited with {status}");
        let mut stderr = String::new();
        std::io::Read::read_to_string(echo.stderr.as_mut().unwrap(), &mut stderr).unwrap();
        assert!(stderr.contains("received, shutting down"), "{stderr}");
    }
}
