//! The stereo node over DDS: a simulator bag is played, the node matches ZED pairs (the newest when it
//! falls behind), and each published disparity equals the library's on the same pair; mismatched input
//! is rejected with a logged reason while the node keeps running.

use std::process::Stdio;
use std::time::Duration;

use plantstereo_bag::BagReader;
use plantstereo_e2e::{
    bin, heavy_dds_test, loopback, play_bag, scratch_dir, simulated_bag, stop_node, stop_recorder, Guard,
};
use plantstereo_msgs::sensor_msgs::{CameraInfo, Image};
use plantstereo_msgs::stereo_msgs::DisparityImage;
use plantstereo_stereo::messages::{pair_from_messages, to_message};
use plantstereo_stereo::sgm::{compute, SgmParams};
use plantstereo_stereo::Window;

#[test]
fn stereo_disparity_over_dds_matches_the_library() {
    let _serial = heavy_dds_test();
    let dir = scratch_dir("stereo-node");
    let sim_bag = simulated_bag(&dir, "frames: {count: 4, rate_hz: 2}\n");

    let mut node = Guard(
        loopback(bin("stereo"), 83)
            .args([
                "--ros-args",
                "-p",
                "min_disparity:=176",
                "-p",
                "num_disparities:=96",
            ])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let recorded = dir.join("stereo");
    let recorder = loopback(bin("bag"), 83)
        .args(["record", "-o"])
        .arg(&recorded)
        .arg("/plantstereo/stereo/disparity")
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    assert!(play_bag(83, &sim_bag, &["--delay", "1.5"])
        .wait()
        .unwrap()
        .success());
    std::thread::sleep(Duration::from_millis(2500));
    // Mismatched pair: same stamp, different sizes.
    let bad = |topic: &str, size: u32| {
        loopback(bin("topic"), 83)
            .args(["pub", topic, "sensor_msgs/msg/Image"])
            .arg(format!("{{header: {{stamp: {{sec: 5, nanosec: 0}}}}, encoding: mono8, width: {size}, height: {size}, step: {size}, data: [{}]}}", vec!["7"; (size * size) as usize].join(",")))
            .args(["--times", "3", "--rate", "5"])
            .spawn()
            .unwrap()
    };
    let (mut a, mut b) = (
        bad("/zed/zed_node/left/image_rect_color", 2),
        bad("/zed/zed_node/right/image_rect_color", 4),
    );
    a.wait().unwrap();
    b.wait().unwrap();
    std::thread::sleep(Duration::from_millis(800));
    stop_recorder(recorder);
    let log = stop_node(&mut node);
    assert!(
        log.contains("rejected: left image is 2×2 but right is 4×4"),
        "{log}"
    );

    let input = BagReader::open(&sim_bag).unwrap();
    let lefts: Vec<(u64, Image)> = input.decoded("/zed/zed_node/left/image_rect_color").unwrap();
    let rights: Vec<(u64, Image)> = input.decoded("/zed/zed_node/right/image_rect_color").unwrap();
    let info = |topic| input.decoded::<CameraInfo>(topic).unwrap().remove(0).1;
    let (li, ri) = (
        info("/zed/zed_node/left/camera_info"),
        info("/zed/zed_node/right/camera_info"),
    );
    let got: Vec<(u64, DisparityImage)> = BagReader::open(&recorded)
        .unwrap()
        .decoded("/plantstereo/stereo/disparity")
        .unwrap();
    assert!(got.len() >= 2, "{} disparities", got.len());
    let window = Window {
        min_disparity: 176,
        num_disparities: 96,
    };
    for (_, msg) in &got {
        let k = lefts
            .iter()
            .position(|(_, l)| l.header.stamp == msg.header.stamp)
            .expect("stamp of a played frame");
        let (l, r, rig) = pair_from_messages(&lefts[k].1, &rights[k].1, &li, &ri).unwrap();
        let map = compute(&l, &r, window, &SgmParams::default()).unwrap();
        let expected = to_message(&map, lefts[k].1.header.clone(), &rig, window, -1.0);
        assert!(
            msg.image.data == expected.image.data,
            "disparity bytes differ from the library's"
        );
        assert_eq!(
            (msg.f, msg.t, msg.min_disparity, msg.max_disparity),
            (expected.f, expected.t, 176.0, 271.0)
        );
    }
    std::fs::remove_dir_all(dir).unwrap();
}
