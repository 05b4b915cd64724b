//! The registration node over DDS: a simulator bag is played, the node registers each Mech-Mind depth
//! image, and the recorded disparity equals the library's result on the same input; bad input is
//! rejected with a logged reason while the node keeps running.

use std::io::Read;
use std::process::{Command, Stdio};
use std::time::Duration;

use plantstereo_bag::BagReader;
use plantstereo_e2e::{bin, heavy_dds_test, loopback, play_bag, Guard};
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_msgs::tf2_msgs::TFMessage;
use plantstereo_register::messages::{registration_from_infos, to_messages};
use plantstereo_register::{depth_in_metres, DepthUnit, Mode};

#[test]
fn registered_disparity_over_dds_matches_the_library() {
    let _serial = heavy_dds_test();
    let dir = std::env::temp_dir().join(format!("plantstereo-register-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("scene.yaml"), "frames: {count: 6, mech_every: 2}\n").unwrap();
    let sim_bag = dir.join("sim");
    assert!(Command::new(bin("sim"))
        .arg("--scene")
        .arg(dir.join("scene.yaml"))
        .args(["bag", "-o"])
        .arg(&sim_bag)
        .status()
        .unwrap()
        .success());

    let mut node = Guard(
        loopback(bin("register"), 82)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let recorded = dir.join("registered");
    let recorder = loopback(bin("bag"), 82)
        .args(["record", "-o"])
        .arg(&recorded)
        .arg("/plantstereo/registered/disparity")
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    assert!(play_bag(82, &sim_bag, &["--delay", "1.5"])
        .wait()
        .unwrap()
        .success());
    // Bad input after the good: an RGB image on the depth topic is rejected, the node goes on.
    let bad = loopback(bin("topic"), 82)
        .args(["pub", "/mechmind/depth_image", "sensor_msgs/msg/Image"])
        .arg("{encoding: rgb8, width: 2, height: 1, step: 6, data: [1, 2, 3, 4, 5, 6]}")
        .args(["--times", "3", "--rate", "5"])
        .status()
        .unwrap();
    assert!(bad.success());
    std::thread::sleep(Duration::from_millis(1000));
    Command::new("kill")
        .args(["-INT", &recorder.id().to_string()])
        .status()
        .unwrap();
    assert!(recorder.wait_with_output().unwrap().status.success());
    assert!(
        node.0.try_wait().unwrap().is_none(),
        "the node survived bad input"
    );
    Command::new("kill")
        .args(["-INT", &node.0.id().to_string()])
        .status()
        .unwrap();
    node.0.wait().unwrap();
    let mut log = String::new();
    node.0.stderr.take().unwrap().read_to_string(&mut log).unwrap();
    assert!(
        log.contains("depth image rejected") && log.contains("rgb8 is not a depth encoding"),
        "{log}"
    );

    // The library on the same inputs.
    let input = BagReader::open(&sim_bag).unwrap();
    let depths: Vec<(u64, Image)> = input.decoded("/mechmind/depth_image").unwrap();
    let info = |topic| input.decoded::<CameraInfo>(topic).unwrap().remove(0).1;
    let (depth_info, left, right) = (
        info("/mechmind/camera_info"),
        info("/zed/zed_node/left/camera_info"),
        info("/zed/zed_node/right/camera_info"),
    );
    let tf = input.decoded::<TFMessage>("/tf_static").unwrap().remove(0).1;
    let mech_to_zed = tf.transforms[0].transform.to_isometry();
    let reg = registration_from_infos(&depth_info, &left, &right, mech_to_zed, 0.03).unwrap();
    let got: Vec<(u64, DisparityImage)> = BagReader::open(&recorded)
        .unwrap()
        .decoded("/plantstereo/registered/disparity")
        .unwrap();
    assert_eq!(
        got.len(),
        depths.len(),
        "one disparity per depth image ({} depth images)",
        depths.len()
    );
    for ((_, depth), (_, msg)) in depths.iter().zip(&got) {
        assert_eq!(msg.header.stamp, depth.header.stamp);
        assert_eq!(msg.header.frame_id, "zed_left_camera_optical_frame");
        let out = reg
            .register(
                &depth_in_metres(depth, DepthUnit::Mm, 0.3, 1.5).unwrap(),
                Mode::Mesh,
            )
            .unwrap();
        let expected = to_messages(&reg, &out, msg.header.clone(), &left, (0.3, 1.5), -1.0);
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
