//! The cloud node over DDS and the cloud CLI on files: clouds, labels and PLY files are checked by
//! independent readers (rosbags + numpy, plyfile) against points computed from the same disparity;
//! bad input is rejected with a logged reason while the node keeps running.

use std::process::{Command, Stdio};
use std::time::Duration;

use plantstereo_bag::BagReader;
use plantstereo_e2e::{
    bin, dense_stereo_on_the_sim_window, heavy_dds_test, json_lines, loopback, play_bag, python,
    record_topics, scratch_dir, scratch_with_bag, spawn_node, stop_node, stop_recorder, workspace, Guard,
};
use plantstereo_msgs::plantstereo::PlantTraits;

fn check_cloud(args: &[&std::path::Path], mode: &str) -> serde_json::Value {
    let out = Command::new(python())
        .arg(workspace().join("tests/python/check_cloud.py"))
        .arg(mode)
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "check_cloud.py: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    json_lines(&out.stdout).pop().expect("one JSON line")
}

#[test]
fn cli_writes_a_ply_that_plyfile_reads_back() {
    let dir = scratch_dir("cloud-cli");
    std::fs::write(dir.join("scene.yaml"), "scene: {plant: pepper}\n").unwrap();
    let frames = dir.join("frames");
    let status = Command::new(bin("sim"))
        .arg("--scene")
        .arg(dir.join("scene.yaml"))
        .args(["render", "--out"])
        .arg(&frames)
        .status()
        .unwrap();
    assert!(status.success());
    let f = frames.join("000000");
    let ply = dir.join("cloud.ply");
    let out = Command::new(bin("cloud"))
        .arg("--disparity")
        .arg(f.join("disparity.tiff"))
        .arg("--image")
        .arg(f.join("left.png"))
        .arg("--camera")
        .arg(f.join("camera.yaml"))
        .arg("--out")
        .arg(&ply)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary = json_lines(&out.stdout).pop().unwrap();
    let check = check_cloud(
        &[
            &ply,
            &f.join("disparity.tiff"),
            &f.join("left.png"),
            &f.join("camera.yaml"),
        ],
        "ply",
    );
    eprintln!("cli: {summary}\nplyfile: {check}");
    let vertices = check["vertices"].as_u64().unwrap();
    assert!(vertices > 100_000, "{check}");
    assert_eq!(vertices, check["expected"].as_u64().unwrap());
    assert_eq!(vertices, summary["points"].as_u64().unwrap());
    assert!(check["max_xyz_error"].as_f64().unwrap() < 1e-6, "{check}");
    assert_eq!(check["rgb_differences"], 0);
    assert_eq!(check["labels"]["2"], summary["plant_points"]);
    assert!(summary["plant_height_m"].as_f64().unwrap() > 0.15, "{summary}");

    // A camera file without a baseline is named in the error.
    std::fs::write(dir.join("bad.yaml"), "fx: 1000\nfy: 1000\ncx: 500\ncy: 300\n").unwrap();
    let out = Command::new(bin("cloud"))
        .arg("--disparity")
        .arg(f.join("disparity.tiff"))
        .arg("--image")
        .arg(f.join("left.png"))
        .arg("--camera")
        .arg(dir.join("bad.yaml"))
        .arg("--out")
        .arg(dir.join("bad.ply"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("bad.yaml: expected fx, fy, cx, cy (px) and baseline (m)"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn cloud_node_over_dds_publishes_what_numpy_recomputes() {
    let _serial = heavy_dds_test();
    let (dir, sim_bag) = scratch_with_bag("cloud-node", "frames: {count: 3, rate_hz: 2}\n");
    let plys = dir.join("plys");
    let mut node = Guard(
        loopback(bin("cloud"), 84)
            .args([
                "--ros-args",
                "-r",
                "/plantstereo/stereo/disparity:=/sim/disparity",
            ])
            // Every point published, as numpy recomputes them (max_points thins by default).
            .args([
                "-p",
                "organised:=true",
                "-p",
                "max_points:=0",
                "-p",
                "ply_every:=1",
                "-p",
            ])
            .arg(format!("ply_dir:={}", plys.display()))
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let recorded = dir.join("clouds");
    let recorder = record_topics(
        84,
        &recorded,
        &[
            "/plantstereo/cloud",
            "/plantstereo/cloud/plant",
            "/plantstereo/cloud/ground",
            "/plantstereo/traits",
        ],
    );
    std::thread::sleep(Duration::from_millis(500));
    assert!(play_bag(84, &sim_bag, &["--delay", "1.5"])
        .wait()
        .unwrap()
        .success());
    std::thread::sleep(Duration::from_millis(2000));
    // Bad input: a 2×2 disparity with a 4×4 image of the same stamp.
    let publish = |topic: &str, kind: &str, value: String| {
        loopback(bin("topic"), 84)
            .args(["pub", topic, kind])
            .arg(value)
            .args(["--times", "3", "--rate", "5"])
            .spawn()
            .unwrap()
    };
    let stamp = "{stamp: {sec: 5, nanosec: 0}}";
    let mut a = publish(
        "/sim/disparity",
        "stereo_msgs/msg/DisparityImage",
        format!("{{header: {stamp}, f: 1000, t: 0.12, image: {{header: {stamp}, encoding: 32FC1, width: 2, height: 2, step: 8, data: [{}]}}}}", vec!["0"; 16].join(",")),
    );
    let mut b = publish(
        "/zed/zed_node/left/color/rect/image",
        "sensor_msgs/msg/Image",
        format!(
            "{{header: {stamp}, encoding: mono8, width: 4, height: 4, step: 4, data: [{}]}}",
            vec!["9"; 16].join(",")
        ),
    );
    a.wait().unwrap();
    b.wait().unwrap();
    std::thread::sleep(Duration::from_millis(800));
    stop_recorder(recorder);
    let log = stop_node(&mut node);
    assert!(
        log.contains("a 2×2 disparity and an image received but no camera_info of that size yet"),
        "{log}"
    );

    let check = check_cloud(&[&recorded, &sim_bag], "ros");
    eprintln!("{check}");
    let frames = check["frames"].as_array().unwrap();
    assert!(frames.len() >= 2, "{check}");
    let traits: Vec<(u64, PlantTraits)> = BagReader::open(&recorded)
        .unwrap()
        .decoded("/plantstereo/traits")
        .unwrap();
    for frame in frames {
        assert!(frame["points"].as_u64().unwrap() > 100_000, "{frame}");
        assert_eq!(frame["mask_differences"], 0, "{frame}");
        assert!(frame["max_xyz_error"].as_f64().unwrap() < 1e-5, "{frame}");
        assert_eq!(frame["rgb_differences"], 0, "{frame}");
        assert_eq!(frame["plant_and_ground"], 0, "{frame}");
        assert_eq!(frame["labelled_outside_cloud"], 0, "{frame}");
        let stamp = (
            frame["stamp"][0].as_i64().unwrap() as i32,
            frame["stamp"][1].as_u64().unwrap() as u32,
        );
        let t = &traits
            .iter()
            .find(|(_, t)| (t.header.stamp.sec, t.header.stamp.nanosec) == stamp)
            .expect("traits of every cloud")
            .1;
        assert_eq!(t.plant_points as u64, frame["plant"].as_u64().unwrap());
        assert_eq!(t.ground_points as u64, frame["ground"].as_u64().unwrap());
        assert!(t.ground_found && (t.plant_height - 0.17).abs() < 0.01, "{t:?}");
    }
    // One PLY per frame (named by its stamp), with as many vertices as its cloud has points.
    let mut written: Vec<_> = std::fs::read_dir(&plys)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    written.sort();
    assert_eq!(written.len(), frames.len(), "{written:?}");
    for (path, frame) in written.iter().zip(frames) {
        let bytes = std::fs::read(path).unwrap();
        let header = String::from_utf8_lossy(&bytes[..bytes.len().min(600)]);
        let vertices: u64 = header
            .lines()
            .find_map(|l| l.strip_prefix("element vertex "))
            .expect("a vertex element")
            .parse()
            .unwrap();
        assert_eq!(vertices, frame["points"].as_u64().unwrap(), "{}", path.display());
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// x of each point of an organised cloud (NaN where the pixel has none).
fn organised_x(cloud: &plantstereo_msgs::sensor_msgs::PointCloud2) -> Vec<f32> {
    let step = cloud.point_step as usize;
    cloud
        .data
        .chunks_exact(step)
        .map(|p| f32::from_le_bytes([p[0], p[1], p[2], p[3]]))
        .collect()
}

#[test]
fn cloud_keeps_only_the_disparity_sources_asked_for() {
    use plantstereo_msgs::sensor_msgs::{Image, PointCloud2};
    let _serial = heavy_dds_test();
    let (dir, sim_bag) = scratch_with_bag("cloud-sources", "frames: {count: 3, rate_hz: 1}\n");
    let stereo = dense_stereo_on_the_sim_window(85);
    // Every source, and only the matched pixels (its outputs renamed).
    let all = spawn_node(
        "cloud",
        85,
        &["--ros-args", "-p", "organised:=true", "-p", "max_points:=0"],
    );
    let mut matched = Guard(
        loopback(bin("cloud"), 85)
            .args([
                "--ros-args",
                "-r",
                "__node:=cloud_matched",
                "-p",
                "organised:=true",
                "-p",
                "max_points:=0",
                "-p",
                "sources:=matched",
            ])
            .args([
                "-r",
                "/plantstereo/cloud:=/matched/cloud",
                "-r",
                "/plantstereo/traits:=/matched/traits",
            ])
            .args([
                "-r",
                "/plantstereo/cloud/plant:=/matched/plant",
                "-r",
                "/plantstereo/cloud/ground:=/matched/ground",
            ])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let recorded = dir.join("clouds");
    let recorder = record_topics(
        85,
        &recorded,
        &[
            "/plantstereo/cloud",
            "/matched/cloud",
            "/plantstereo/stereo/confidence",
        ],
    );
    std::thread::sleep(Duration::from_millis(800));
    assert!(play_bag(85, &sim_bag, &["--delay", "1.5"])
        .wait()
        .unwrap()
        .success());
    std::thread::sleep(Duration::from_millis(4000));
    stop_recorder(recorder);
    let log = stop_node(&mut matched);
    drop((all, stereo));
    let bag = BagReader::open(&recorded).unwrap();
    let clouds: Vec<(u64, PointCloud2)> = bag.decoded("/plantstereo/cloud").unwrap();
    let kept: Vec<(u64, PointCloud2)> = bag.decoded("/matched/cloud").unwrap();
    let sources: Vec<(u64, Image)> = bag.decoded("/plantstereo/stereo/confidence").unwrap();
    let mut compared = 0;
    for (_, k) in &kept {
        let Some((_, a)) = clouds.iter().find(|(_, a)| a.header.stamp == k.header.stamp) else {
            continue;
        };
        let s = &sources
            .iter()
            .find(|(_, s)| s.header.stamp == k.header.stamp)
            .expect("source of the frame")
            .1;
        let (xa, xk) = (organised_x(a), organised_x(k));
        assert_eq!(
            (xa.len(), xk.len(), s.data.len()),
            (xk.len(), s.data.len(), s.data.len())
        );
        let (mut filled_dropped, mut matched_kept) = (0, 0);
        for i in 0..xa.len() {
            if s.data[i] == 1 {
                // A matched pixel: the same point in both clouds.
                assert_eq!(xa[i].is_finite(), xk[i].is_finite(), "pixel {i}");
                matched_kept += xk[i].is_finite() as usize;
            } else {
                assert!(xk[i].is_nan(), "pixel {i} of source {} kept", s.data[i]);
                filled_dropped += xa[i].is_finite() as usize;
            }
        }
        assert!(
            matched_kept > 100_000 && filled_dropped > 1_000,
            "{matched_kept} matched, {filled_dropped} filled"
        );
        compared += 1;
    }
    assert!(
        compared >= 1,
        "{} clouds, {} kept, {} sources\n{log}",
        clouds.len(),
        kept.len(),
        sources.len()
    );
    std::fs::remove_dir_all(dir).unwrap();
}
