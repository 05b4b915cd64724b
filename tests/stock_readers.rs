//! Every frame reaches every subscriber: a user's own rclpy (Fast DDS) and Cyclone DDS subscribers, with
//! stock settings (no XML profile, no socket buffer asked for: the kernel's rmem_default), read the demo
//! chain's stereo disparities and clouds; and a 32 MB cloud goes between our own nodes without an error.

use std::io::{BufRead, BufReader};
use std::process::{Child, Stdio};

use plantstereo_e2e::{
    bin, heavy_dds_test, json_lines, loopback, python, spawn_node, stereo_on_the_sim_window, workspace,
};

/// A stock subscriber (tests/python/stock_readers.py) for `count` frames, started and subscribed.
fn stock_reader(backend: &str, domain: u16, count: usize) -> Child {
    let mut child = loopback(python(), domain)
        .arg(workspace().join("tests/python/stock_readers.py"))
        .args([backend, "--count", &count.to_string(), "--timeout", "150"])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.as_mut().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.contains("ready"), "{backend} reader: {first}");
    child
}

#[test]
fn stock_rclpy_and_cyclone_subscribers_get_every_disparity_and_cloud_of_the_chain() {
    let _serial = heavy_dds_test();
    let domain = 96;
    let frames = 30;
    let _stereo = stereo_on_the_sim_window(domain);
    let _cloud = spawn_node("cloud", domain, &[]);
    let rclpy = stock_reader("rclpy", domain, frames);
    let cyclone = stock_reader("cyclone", domain, frames);
    // The demo's rate; each frame set waits for its cloud, so the chain processes every one.
    let sim = loopback(bin("sim"), domain)
        .args([
            "live",
            "--frames",
            "3",
            "--count",
            &frames.to_string(),
            "--rate",
            "2",
        ])
        .args(["--pace", "/plantstereo/cloud", "--pace-timeout", "10"])
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(sim.success());
    let mut stamps = None;
    for (name, child) in [("rclpy", rclpy), ("cyclone", cyclone)] {
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "{name} reader failed");
        let last = json_lines(&out.stdout).pop().expect("the reader's summary");
        for topic in ["disparity", "cloud"] {
            let got: Vec<(i64, f64, u64)> = last[topic]
                .as_array()
                .unwrap()
                .iter()
                .map(|e| {
                    (
                        e[0].as_i64().unwrap(),
                        e[1].as_f64().unwrap(),
                        e[2].as_u64().unwrap(),
                    )
                })
                .collect();
            let worst = got.iter().map(|g| g.1).fold(0.0, f64::max);
            eprintln!(
                "{name} {topic}: {} of {frames}, latency max {worst:.0} ms",
                got.len()
            );
            assert_eq!(got.len(), frames, "{name} {topic}: every frame");
            assert!(worst < 2000.0, "{name} {topic}: a frame {worst:.0} ms late");
            let min_bytes = if topic == "disparity" {
                1046 * 606 * 4
            } else {
                1_000_000
            };
            assert!(
                got.iter().all(|g| g.2 >= min_bytes),
                "{name} {topic}: sizes {got:?}"
            );
            let these: Vec<i64> = got.iter().map(|g| g.0).collect();
            // Both readers got the same frames (the disparity and cloud of one frame share its stamp).
            match &stamps {
                None => stamps = Some(these),
                Some(first) => assert_eq!(first, &these, "{name} {topic}: other frames"),
            }
        }
    }
}

#[test]
fn a_32_mb_cloud_between_our_nodes_logs_no_error() {
    let _serial = heavy_dds_test();
    let domain = 97;
    let sink = loopback(bin("topic"), domain)
        .args(["sink", "cloud32", "/big", "--count", "5", "--timeout", "60"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let flood = loopback(bin("topic"), domain)
        .args(["flood", "cloud32", "/big", "--rate", "2", "--count", "5"])
        .output()
        .unwrap();
    let sink = sink.wait_with_output().unwrap();
    let (flood_log, sink_log) = (
        String::from_utf8_lossy(&flood.stderr),
        String::from_utf8_lossy(&sink.stderr),
    );
    assert!(
        flood.status.success() && sink.status.success(),
        "{flood_log}\n{sink_log}"
    );
    let got = json_lines(&sink.stdout).pop().unwrap();
    eprintln!("{got}");
    assert_eq!(got["received"], 5, "{sink_log}");
    assert_eq!(got["first_bytes_ok"], true);
    for (who, log) in [("flood", &flood_log), ("sink", &sink_log)] {
        assert!(!log.contains("ERROR"), "{who} logged an error:\n{log}");
    }
}
