//! Our nodes among ROS 2 Jazzy itself: rclpy on rmw_fastrtps_cpp (the PyPI wheels) plays today's ZED and
//! Mech-Eye drivers — names, QoS, frames, bgra8, 32FC1 depth at a lower rate with publish-time stamps, a
//! 2D camera_info on the shared topic, `/tf_static` from two publishers through a chain — into
//! `launch_configs/robot.launch.yaml` as it is, and decodes what comes out with ROS 2's own type support;
//! with `check:=true`, the registration check pairs depth stamped at publish time with the ZED frame of
//! its exposure and takes the 2D image rclpy publishes.

use std::process::Stdio;
use std::time::Duration;

use plantstereo_bag::BagReader;
use plantstereo_e2e::{
    bin, check_summary, heavy_dds_test, interrupt, json_lines, loopback, python, record_topics, scratch_dir,
    scratch_with_bag, stop_recorder, workspace, Guard,
};
use plantstereo_msgs::plantstereo::RegistrationCheck;

/// The launcher running `launch_configs/robot.launch.yaml` with `args`, in `dir` (PLY files land there).
fn robot_launch(dir: &std::path::Path, domain: u16, args: &[&str]) -> Guard {
    Guard(
        loopback(bin("launch"), domain)
            .current_dir(dir)
            .arg(workspace().join("launch_configs/robot.launch.yaml"))
            .args(args)
            .env("NO_COLOR", "1")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    )
}

/// An eval node renamed and moved by remapping (`/field/judge`): ROS 2's graph must show it so. Started
/// beside the launch, which it gives two seconds to come up.
fn renamed_node(domain: u16) -> Guard {
    let node = Guard(
        loopback(bin("eval"), domain)
            .args(["--ros-args", "-r", "__node:=judge", "-r", "__ns:=/field"])
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    std::thread::sleep(Duration::from_secs(2));
    node
}

/// Runs the rclpy driver peer over `bag` and returns its JSON lines.
fn drivers_peer(domain: u16, bag: &std::path::Path, args: &[&str]) -> Vec<serde_json::Value> {
    let out = loopback(python(), domain)
        .arg(workspace().join("tests/python/ros2_drivers.py"))
        .arg(bag)
        .args(args)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "rclpy peer: {stderr}");
    eprintln!("rclpy peer:\n{stderr}");
    json_lines(&out.stdout)
}

fn stop(mut launch: Guard) -> String {
    interrupt(&launch.0);
    let _ = launch.0.wait();
    let mut log = String::new();
    if let Some(mut stderr) = launch.0.stderr.take() {
        std::io::Read::read_to_string(&mut stderr, &mut log).unwrap();
    }
    log
}

/// roi auto: a registered disparity's window (its camera_info's roi) is inside the frame and holds every
/// ZED-left pixel the depth camera sees, but for a stray few (at most 1 %, unregistered ones).
fn assert_window(r: &serde_json::Value, width: u64, height: u64) {
    let roi: Vec<u64> = serde_json::from_value(r["roi"].clone()).unwrap_or_else(|_| panic!("no roi: {r}"));
    assert!(roi[0] + roi[2] <= width && roi[1] + roi[3] <= height, "{r}");
    assert!(
        roi[2] * roi[3] < width * height,
        "auto: less than the frame where the depth camera looks: {r}"
    );
    let (outside, seen) = (
        r["seen_outside"].as_u64().unwrap(),
        r["seen_pixels"].as_u64().unwrap(),
    );
    assert!(
        outside * 100 <= seen,
        "{outside} of {seen} seen pixels outside the window: {r}"
    );
}

/// Stereo matches the frame until the register node's first window, then that window (it follows
/// /plantstereo/registered/camera_info); each disparity's size is its camera_info's window.
fn assert_stereo_follows(
    stereo: &[&serde_json::Value],
    registered: &[&serde_json::Value],
    width: u64,
    height: u64,
) {
    let windows: Vec<&serde_json::Value> = registered.iter().map(|r| &r["roi"]).collect();
    let whole = serde_json::json!([0, 0, width, height]);
    for s in stereo {
        assert!(
            s["roi"] == whole || windows.contains(&&s["roi"]),
            "{s} vs {windows:?}"
        );
        assert_eq!(s["width"], s["roi"][2], "{s}");
    }
    assert!(
        stereo.iter().any(|s| s["roi"] != whole),
        "stereo follows the registered window: {stereo:?}"
    );
}

fn of_kind<'a>(lines: &'a [serde_json::Value], kind: &str) -> Vec<&'a serde_json::Value> {
    lines.iter().filter(|l| l["kind"] == kind).collect()
}

/// What every run must show: registered disparity of the analytic plane at f·B/Z, stereo disparity,
/// clouds, and our nodes in rclpy's graph.
/// `roi` is the launch's: auto (windows where the depth camera looks) or full (whole frames).
fn assert_chain(lines: &[serde_json::Value], optical: &str, log: &str, roi: &str) {
    let sent = of_kind(lines, "sent")[0];
    assert_eq!(
        sent["rmw"], "rmw_fastrtps_cpp",
        "the peer is ROS 2's default middleware"
    );
    let registered = of_kind(lines, "registered");
    eprintln!("registered: {registered:?}");
    let with_tf = sent["depth_with_tf"].as_u64().unwrap() as usize;
    assert!(with_tf >= 2, "{sent}");
    assert!(
        registered.len() >= with_tf,
        "one registered disparity per depth image with a calibration: {registered:?} for {sent}\n{log}"
    );
    for r in &registered {
        assert_eq!(r["frame"], optical);
        assert!(r["density"].as_f64().unwrap() >= 0.95, "{r}");
        assert!(r["max_error"].as_f64().unwrap() <= 0.05, "f·B/Z to 0.05 px: {r}");
        match roi {
            "full" => assert_eq!(r["roi"], serde_json::json!([0, 0, 1104, 621]), "{r}"),
            _ => assert_window(r, 1104, 621),
        }
    }
    let stereo = of_kind(lines, "stereo");
    assert!(!stereo.is_empty(), "stereo disparity arrives\n{log}");
    assert!(stereo.iter().all(|s| s["frame"] == optical));
    match roi {
        "full" => assert!(
            stereo
                .iter()
                .all(|s| s["roi"] == serde_json::json!([0, 0, 1104, 621]) && s["width"] == 1104),
            "{stereo:?}"
        ),
        _ => assert_stereo_follows(&stereo, &registered, 1104, 621),
    }
    let clouds = of_kind(lines, "cloud");
    assert!(!clouds.is_empty(), "clouds arrive\n{log}");
    assert!(
        clouds.iter().all(|c| c["points"].as_u64().unwrap() > 10_000),
        "{clouds:?}"
    );
    let graph: Vec<&str> = of_kind(lines, "graph")[0]["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    for node in [
        "/register",
        "/stereo",
        "/cloud",
        "/eval",
        "/rerun_node",
        "/field/judge",
    ] {
        assert!(graph.contains(&node), "{node} in rclpy's graph: {graph:?}");
    }
    // The 2D camera's camera_info on the shared topic was set aside, never applied to depth.
    assert!(log.contains("ignoring a depth camera_info of 2048×1536"), "{log}");
}

#[test]
fn current_drivers_into_the_robot_launch_file() {
    let _serial = heavy_dds_test();
    let (dir, bag) = scratch_with_bag("ros2-current", "frames: {count: 4}\n");
    let domain = 91;
    let (launch, _judge) = (robot_launch(&dir, domain, &[]), renamed_node(domain));
    // The calibration comes first and late (depth images before it are not registered), and moves
    // by 1 cm halfway: the registration follows it.
    let lines = drivers_peer(
        domain,
        &bag,
        &[
            "--frames",
            "24",
            "--tf-order",
            "calibration-first",
            "--late-calibration",
            "2",
            "--move-calibration",
        ],
    );
    let log = stop(launch);
    assert_chain(&lines, "zed_left_camera_frame_optical", &log, "auto");
    let registered = of_kind(&lines, "registered");
    assert!(
        registered.iter().any(|r| r["after_move"] == true),
        "a frame registered after the calibration moved: {registered:?}"
    );
    assert!(
        log.contains("depth_unit auto: the depth image's values are in Mm"),
        "{log}"
    );
    assert!(log.contains("no depth → ZED-left transform"), "{log}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_registration_check_on_the_drivers_stamps_and_2d_image() {
    let _serial = heavy_dds_test();
    // The bag's own plants, depth every 3rd ZED frame with the depth camera's 2D image: rclpy plays
    // them as the interface does, 0.8 s after their exposure and stamped then (the ZED frames paced by
    // stereo's disparities, so that no pair is skipped on a slow machine).
    // Whole HD2K NATIVE frames, checked where the depth camera looks (roi auto). On whole half-HD2K
    // frames the third capture measures 3.1 px at the true calibration (the first two 0.004 and
    // 0.008 px; issue "The frames a robot really sends").
    let (dir, bag) = scratch_with_bag(
        "ros2-check",
        "zed: {publish: hd2k_native}\nframes: {count: 9, mech_every: 3}\nmech: {color_image: true}\n",
    );
    let domain = 94;
    let launch = robot_launch(
        &dir,
        domain,
        &["check:=true", "depth_delay:=0.8", "check_slop:=0.2"],
    );
    let recorded = dir.join("checks");
    let recorder = record_topics(domain, &recorded, &["/plantstereo/registered/check"]);
    let lines = drivers_peer(
        domain,
        &bag,
        &[
            "--scene-depth",
            "--color-image",
            "--depth-lag",
            "0.8",
            "--pace-by-stereo",
            "--rate",
            "1",
            "--frames",
            "9",
        ],
    );
    // The checks run off the event loop (0.2–2 s each on one core).
    std::thread::sleep(Duration::from_secs(6));
    stop_recorder(recorder);
    let log = stop(launch);
    let sent = of_kind(&lines, "sent")[0];
    eprintln!(
        "rclpy sent {sent}; received {} registered, {} stereo, {} clouds",
        of_kind(&lines, "registered").len(),
        of_kind(&lines, "stereo").len(),
        of_kind(&lines, "cloud").len()
    );
    assert_eq!(
        (&sent["depth"], &sent["color_images"]),
        (&serde_json::json!(3), &serde_json::json!(3)),
        "{sent}"
    );
    let checks: Vec<(u64, RegistrationCheck)> = BagReader::open(&recorded)
        .unwrap()
        .decoded("/plantstereo/registered/check")
        .unwrap();
    for (_, c) in &checks {
        eprintln!("{}", check_summary(c));
    }
    // Each check pairs a capture with the ZED frame of its exposure, so it measures the true calibration
    // as right; every capture is checked (stereo's disparities reach rclpy within a frame period, where
    // before the transport was paced they took 2–14 s and a capture now and then went unchecked).
    eprintln!("{} of 3 captures checked", checks.len());
    assert_eq!(checks.len(), 3, "every capture checked\n{log}");
    let depth_stamps = sent["depth_stamps"].as_array().unwrap();
    for (_, c) in &checks {
        let stamp = serde_json::json!([c.header.stamp.sec, c.header.stamp.nanosec]);
        assert!(depth_stamps.contains(&stamp), "stamped as a depth image: {stamp}");
        assert!(c.measured && c.error_px < 0.5, "{c:?}");
    }
    // rclpy's 2D images (bgr8 on /mechmind/color_image) reached the checks, each its own depth's.
    assert!(
        log.contains("first check with the depth camera's 2D image (1920×1200 bgr8"),
        "{log}"
    );
    assert!(!log.contains("checked without it"), "{log}");
    assert!(!log.contains("without the 2D image"), "{log}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn legacy_drivers_with_the_one_switch() {
    let _serial = heavy_dds_test();
    let (dir, bag) = scratch_with_bag(
        "ros2-legacy",
        "frames: {count: 4}\ndrivers: {zed: zed4, depth: mecheye2.0}\n",
    );
    let domain = 92;
    let (launch, _judge) = (
        // And whole frames (roi: full) through the chain.
        robot_launch(&dir, domain, &["drivers:=zed4,mecheye2.0", "roi:=full"]),
        renamed_node(domain),
    );
    // Depth in metres this time: auto decides, and the registration is the same.
    let lines = drivers_peer(
        domain,
        &bag,
        &[
            "--zed",
            "zed4",
            "--depth",
            "mecheye2.0",
            "--depth-unit",
            "m",
            "--frames",
            "12",
        ],
    );
    let log = stop(launch);
    assert_chain(&lines, "zed_left_camera_optical_frame", &log, "full");
    assert!(
        log.contains("depth_unit auto: the depth image's values are in M"),
        "{log}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn rclpy_messages_round_trip_through_bag_record_and_play() {
    let _serial = heavy_dds_test();
    let dir = scratch_dir("ros2-bag");
    let domain = 93;
    let bag = dir.join("recorded");
    let recorder = record_topics(
        domain,
        &bag,
        &[
            "/zed/zed_node/left/color/rect/image",
            "/zed/zed_node/left/color/rect/camera_info",
        ],
    );
    let script = workspace().join("tests/python/ros2_roundtrip.py");
    let published = loopback(python(), domain)
        .arg(&script)
        .args(["publish", "--count", "5"])
        .output()
        .unwrap();
    assert!(
        published.status.success(),
        "{}",
        String::from_utf8_lossy(&published.stderr)
    );
    std::thread::sleep(Duration::from_secs(1));
    interrupt(&recorder);
    assert!(recorder.wait_with_output().unwrap().status.success());
    // rclpy listens while our player plays the recording back.
    let receiver = loopback(python(), domain)
        .arg(&script)
        .args(["receive", "--count", "5"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(3));
    let played = loopback(bin("bag"), domain)
        .arg("play")
        .arg(&bag)
        .args(["--delay", "2"])
        .status()
        .unwrap();
    assert!(played.success());
    let received = receiver.wait_with_output().unwrap();
    assert!(
        received.status.success(),
        "{}",
        String::from_utf8_lossy(&received.stderr)
    );
    let sent = json_lines(&published.stdout);
    let got = json_lines(&received.stdout);
    assert_eq!(sent.len(), 10, "{sent:?}");
    assert_eq!(
        got, sent,
        "the same messages, field for field, after record and play"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// The launch's node processes (its children) by name, with their peak resident memory (kB).
fn node_processes(launch_pid: u32) -> Vec<(String, u64)> {
    let children = std::fs::read_to_string(format!("/proc/{launch_pid}/task/{launch_pid}/children")).unwrap();
    children
        .split_whitespace()
        .filter_map(|pid| std::fs::read_to_string(format!("/proc/{pid}/status")).ok())
        .map(|status| {
            let field = |name: &str| {
                status
                    .lines()
                    .find_map(|l| l.strip_prefix(name))
                    .map(|v| v.trim().trim_end_matches(" kB").to_owned())
                    .unwrap_or_default()
            };
            (field("Name:"), field("VmHWM:").parse().unwrap_or(0))
        })
        .collect()
}

/// docs/bad-input.md, through the running chain: stock rclpy (and Cyclone DDS for /tf_static) sends
/// malformed messages of every kind on every input `robot.launch.yaml` reads — CDR cut short, data
/// shorter than claimed, claimed sizes of 200000² pixels, a bad step, unknown and wrong encodings,
/// mismatched and 1-pixel pairs, f = 0 and NaN camera_infos, zero and far-future stamps, a zero
/// quaternion and a NaN translation for the depth camera on /tf_static — then good frames whose depth
/// holds NaN, negative and infinite bands. No node dies or grows past 1.5 GB; each problem is logged,
/// rate-limited, naming what was wrong; the good frames come out right.
#[test]
fn malformed_driver_messages_then_good_frames() {
    let _serial = heavy_dds_test();
    let (dir, bag) = scratch_with_bag("ros2-bad-input", "frames: {count: 4}\n");
    let domain = 98;
    let launch = robot_launch(&dir, domain, &[]);
    let lines = drivers_peer(domain, &bag, &["--frames", "10", "--bad-input"]);
    let nodes = node_processes(launch.0.id());
    let log = stop(launch);
    eprintln!("nodes: {nodes:?}");
    let mut names: Vec<&str> = nodes.iter().map(|(n, _)| n.as_str()).collect();
    names.sort_unstable();
    assert_eq!(
        names,
        ["cloud", "eval", "register", "rerun_node", "stereo"],
        "every node still runs\n{log}"
    );
    for (name, peak_kb) in &nodes {
        assert!(*peak_kb < 1_500_000, "{name} peaked at {peak_kb} kB");
    }
    assert!(
        !log.contains("panicked") && !log.contains("exited with an error"),
        "{log}"
    );
    let bad = of_kind(&lines, "bad")[0];
    assert_eq!(bad["sent"].as_array().unwrap().len(), 19, "{bad}");
    for problem in [
        // CDR cut short, on a ZED image topic and the depth topic
        "dropped a depth image that does not decode",
        "that does not decode",
        // data shorter than claimed, claimed sizes, step
        "image data is 1000 bytes but height 621",
        "image data is 64 bytes but height",
        "height 200000",
        "height 300000",
        "is smaller than width 1104 × 4 bytes per pixel",
        // encodings
        "unknown image encoding 'bgra9'",
        "unknown image encoding '32FC9'",
        "depth image encoding rgb8 is not a depth encoding",
        // camera_infos
        "is uncalibrated: K has fx = 0",
        "that is not finite",
        // tf
        "is not a unit quaternion (|q|² = 0.0000",
        "ignoring the transform 'zed_camera_link' → 'mechmind_camera/depth_map': a value is not finite",
    ] {
        assert!(log.contains(problem), "the log names «{problem}»\n{log}");
    }
    // Rate-limited: 19 bad messages on 6 topics, a few lines each, not one per message and node.
    let warnings: Vec<&str> = log.lines().filter(|l| l.contains("WARN")).collect();
    eprintln!("{} warnings:\n{}", warnings.len(), warnings.join("\n"));
    assert!(warnings.len() < 80, "{} warnings\n{log}", warnings.len());
    // The good frames after it, right: registered to f·B/Z wherever the depth is valid.
    let good_from = bad["good_from"][0].as_i64().unwrap();
    let registered: Vec<_> = of_kind(&lines, "registered")
        .into_iter()
        .filter(|r| r["stamp"][0].as_i64().unwrap() >= good_from)
        .collect();
    assert!(registered.len() >= 2, "{registered:?}\n{log}");
    for r in &registered {
        assert!(r["density"].as_f64().unwrap() >= 0.85, "{r}");
        assert!(r["max_error"].as_f64().unwrap() <= 0.05, "f·B/Z to 0.05 px: {r}");
    }
    // Stereo goes on after the far-future pair: disparities of the good frames, stamped as they are.
    let stereo: Vec<_> = of_kind(&lines, "stereo")
        .into_iter()
        .filter(|s| (good_from..good_from + 600).contains(&s["stamp"][0].as_i64().unwrap()))
        .collect();
    // (Their density is the analytic depth's business: its plane is not the bag's plants, so the auto
    // window it gives stereo fits them badly; the other tests check stereo's values.)
    assert!(stereo.len() >= 5, "{stereo:?}\n{log}");
    assert_stereo_follows(&stereo, &of_kind(&lines, "registered"), 1104, 621);
    assert!(!of_kind(&lines, "cloud").is_empty(), "clouds arrive\n{log}");
    std::fs::remove_dir_all(dir).unwrap();
}
