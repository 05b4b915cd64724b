//! Our nodes among real ROS 2 DDS peers: a Cyclone DDS process (rmw_cyclonedds's DDS, from PyPI) plays
//! the drivers — ZED images and camera_infos, Mech-Mind depth and camera_info, /tf_static — and reads
//! back what register and cloud publish, decoding stereo_msgs/DisparityImage and sensor_msgs/PointCloud2.
//! Midway the depth camera stops and bad depth images arrive: register says so, stereo and clouds go on.

use std::process::Stdio;

use plantstereo_e2e::{
    bin, heavy_dds_test, json_lines, loopback, python, scratch_with_bag, spawn_node,
    stereo_on_the_sim_window, stop_node, workspace, Guard,
};

#[test]
fn cyclone_drivers_feed_the_chain_and_read_its_outputs() {
    let _serial = heavy_dds_test();
    let (dir, sim_bag) = scratch_with_bag("cyclone-chain", "frames: {count: 11, mech_every: 5}\n");
    let domain = 88;
    let mut register = Guard(
        loopback(bin("register"), domain)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let _stereo = stereo_on_the_sim_window(domain);
    // 4 mm voxels keep the clouds small: the Python peer decodes every byte.
    let _cloud = spawn_node("cloud", domain, &["--ros-args", "-p", "voxel_size:=0.004"]);
    // The Mech-Mind sends one depth image and stops; then bad depth images arrive.
    let out = loopback(python(), domain)
        .arg(workspace().join("tests/python/cyclone_chain.py"))
        .arg(&sim_bag)
        .args([
            "--disparities",
            "1",
            "--clouds",
            "4",
            "--period",
            "0.8",
            "--depth-frames",
            "1",
            "--malformed",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "cyclone peer: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let log = stop_node(&mut register);
    assert!(log.contains("no depth image on /mechmind/depth_map for"), "{log}");
    // The first bad image is logged; the rate limit holds back the second (short data) one.
    assert!(
        log.contains("depth image rejected: depth image encoding rgb8 is not a depth encoding"),
        "{log}"
    );
    let lines = json_lines(&out.stdout);
    let disparities: Vec<_> = lines.iter().filter(|l| l["topic"] == "disparity").collect();
    let clouds: Vec<_> = lines.iter().filter(|l| l["topic"] == "cloud").collect();
    eprintln!("{disparities:?}\n{clouds:?}");
    // The registered disparity of the one depth image, and clouds from stereo before and after the depth
    // camera stopped.
    assert!(!disparities.is_empty() && clouds.len() >= 4);
    for d in &disparities {
        // roi auto: the window of the half-HD2K frame where the depth camera's pixels land.
        let (w, h) = (d["width"].as_u64().unwrap(), d["height"].as_u64().unwrap());
        assert!(w < 1104 && h < 621 && w * h * 2 < 1104 * 621, "{d}");
        assert_eq!(d["encoding"], "32FC1");
        assert!(
            (d["f"].as_f64().unwrap() - 692.2).abs() < 0.01
                && (d["t"].as_f64().unwrap() - 0.1216).abs() < 1e-4
        );
        let mean = d["mean"].as_f64().unwrap();
        assert!(
            // The depth camera sees about a fifth of the whole frame, most of the window.
            d["valid"].as_f64().unwrap() > 0.6 && (75.0..150.0).contains(&mean),
            "{d}"
        );
    }
    for c in &clouds {
        assert_eq!(
            c["fields"],
            serde_json::json!([["x", 0, 7], ["y", 4, 7], ["z", 8, 7], ["rgb", 12, 7]])
        );
        assert_eq!(c["point_step"], 16);
        let z = c["mean_z"].as_f64().unwrap();
        assert!(
            c["points"].as_u64().unwrap() > 5_000 && (0.3..1.0).contains(&z),
            "{c}"
        );
    }
    std::fs::remove_dir_all(dir).unwrap();
}
