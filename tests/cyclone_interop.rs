//! Interop with Eclipse Cyclone DDS (PyPI `cyclonedds`, the DDS of rmw_cyclonedds_cpp) using ROS 2 names
//! (`rt/...`, `sensor_msgs::msg::dds_::Image_`): a Python peer publishes and our node receives, and back.

use std::process::Stdio;
use std::time::Duration;

use plantstereo_e2e::{bin, json_lines, loopback, python, workspace, Guard};
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image, RegionOfInterest};
use plantstereo_msgs::std_msgs::Header;
use serde::de::DeserializeOwned;

fn peer() -> std::process::Command {
    let mut cmd = std::process::Command::new(python());
    cmd.arg(workspace().join("tests/python/cyclone_peer.py"));
    cmd
}

/// Python publishes `kind` on `topic`; `topic echo` receives; every echoed message equals one sent.
fn cyclone_to_rust<M: DeserializeOwned + PartialEq + std::fmt::Debug>(
    domain: u16,
    topic: &str,
    kind: &str,
    msg_type: &str,
) {
    let echo = loopback(bin("topic"), domain)
        .args(["echo", topic, msg_type, "--count", "3", "--timeout", "30"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let cmd = peer();
    let mut publisher = loopback(cmd.get_program(), domain)
        .args(cmd.get_args())
        .args(["pub", topic, kind, "--count", "200", "--rate", "10"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let received = echo.wait_with_output().unwrap();
    let _ = publisher.kill();
    let sent_out = publisher.wait_with_output().unwrap();
    assert!(
        received.status.success(),
        "topic echo got fewer than 3 messages from Cyclone"
    );
    let sent: Vec<M> = json_lines(&sent_out.stdout)
        .into_iter()
        .map(|v| serde_json::from_value(v).unwrap())
        .collect();
    let got: Vec<M> = json_lines(&received.stdout)
        .into_iter()
        .map(|v| serde_json::from_value(v).unwrap())
        .collect();
    assert_eq!(got.len(), 3);
    for msg in &got {
        assert!(sent.contains(msg), "received {msg:?} which Cyclone never sent");
    }
}

/// `topic pub` publishes `msg`; the Python peer receives and prints it; the values are identical.
fn rust_to_cyclone<M: serde::Serialize + DeserializeOwned + PartialEq + std::fmt::Debug>(
    domain: u16,
    topic: &str,
    kind: &str,
    msg_type: &str,
    msg: &M,
) {
    let file = std::env::temp_dir().join(format!(
        "plantstereo-cyclone-{domain}-{}.json",
        std::process::id()
    ));
    std::fs::write(&file, serde_json::to_string(msg).unwrap()).unwrap();
    let cmd = peer();
    let subscriber = loopback(cmd.get_program(), domain)
        .args(cmd.get_args())
        .args(["sub", topic, kind, "--count", "2", "--timeout", "30"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let _publisher = Guard(
        loopback(bin("topic"), domain)
            .args([
                "pub",
                topic,
                msg_type,
                &format!("@{}", file.display()),
                "--rate",
                "10",
                "--times",
                "300",
            ])
            .stdout(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let out = subscriber.wait_with_output().unwrap();
    std::fs::remove_file(&file).unwrap();
    assert!(
        out.status.success(),
        "Cyclone peer received fewer than 2 messages"
    );
    let got = json_lines(&out.stdout);
    assert_eq!(got.len(), 2);
    for value in got {
        assert_eq!(&serde_json::from_value::<M>(value).unwrap(), msg);
    }
}

#[test]
fn cyclone_image_reaches_rust() {
    cyclone_to_rust::<Image>(
        51,
        "/zed/zed_node/left/color/rect/image",
        "image",
        "sensor_msgs/msg/Image",
    );
}

#[test]
fn cyclone_camera_info_reaches_rust() {
    cyclone_to_rust::<CameraInfo>(
        52,
        "/mechmind/camera_info",
        "camera_info",
        "sensor_msgs/msg/CameraInfo",
    );
}

#[test]
fn rust_image_reaches_cyclone() {
    let img = Image {
        header: Header::new(
            Time {
                sec: 1_700_000_001,
                nanosec: 999,
            },
            "zed_left_camera_frame_optical",
        ),
        height: 6,
        width: 10,
        encoding: "mono8".into(),
        is_bigendian: 0,
        step: 12,
        data: (0..72u8).map(|i| i.wrapping_mul(37)).collect(),
    };
    rust_to_cyclone(
        53,
        "/plantstereo/test/image",
        "image",
        "sensor_msgs/msg/Image",
        &img,
    );
}

#[test]
fn rust_camera_info_reaches_cyclone() {
    let info = CameraInfo {
        header: Header::new(Time { sec: 7, nanosec: 8 }, "zed_right_camera_frame_optical"),
        height: 606,
        width: 1046,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0, 0.25, -0.5, 0.0, 1.0],
        k: [1385.8813, 0.0, 523.5, 0.0, 1386.0066, 303.5, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [
            1384.4, 0.0, 523.5, -168.343, 0.0, 1384.4, 303.5, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
        binning_x: 2,
        binning_y: 2,
        roi: RegionOfInterest {
            x_offset: 1,
            y_offset: 2,
            height: 3,
            width: 4,
            do_rectify: true,
        },
    };
    rust_to_cyclone(
        54,
        "/zed/zed_node/right/color/rect/camera_info",
        "camera_info",
        "sensor_msgs/msg/CameraInfo",
        &info,
    );
}
