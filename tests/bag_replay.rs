//! Bags over DDS: play a 15 Hz recording of 1046×606 rgb8 images and record it again (same count,
//! identical payloads, original timing), and a recorder killed with SIGKILL whose bag `bag reindex` repairs.

use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use plantstereo_bag::{BagReader, BagWriter, WriterOptions};
use plantstereo_e2e::{
    bin, heavy_dds_test, json_lines, json_output, loopback, play_bag, python, record_topics, stop_recorder,
    workspace, Guard,
};
use plantstereo_msgs::builtin_interfaces::Time;
use plantstereo_msgs::sensor_msgs::Image;
use plantstereo_msgs::std_msgs::Header;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plantstereo-replay-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// A synthetic recording: `frames` rgb8 images at `hz`, each frame's pixels distinct.
fn write_recording(dir: &Path, frames: u32, hz: f64, width: u32, height: u32) {
    let mut bag = BagWriter::create(dir, &WriterOptions::default()).unwrap();
    let start = 1_700_000_000_000_000_000u64;
    for i in 0..frames {
        let t = start + (i as f64 * 1e9 / hz) as u64;
        let image = Image {
            header: Header::new(Time::from_nanos(t as i64), "zed_left_camera_frame_optical"),
            height,
            width,
            encoding: "rgb8".into(),
            is_bigendian: 0,
            step: width * 3,
            data: (0..width * height * 3)
                .map(|p| (p.wrapping_mul(31) ^ i.wrapping_mul(97)) as u8)
                .collect(),
        };
        bag.write("/zed/zed_node/left/color/rect/image", t, &image)
            .unwrap();
    }
    bag.finish().unwrap();
}

/// (log time, payload hash) of every message.
fn fingerprint(dir: &Path) -> Vec<(u64, u64)> {
    let mut out = Vec::new();
    BagReader::open(dir)
        .unwrap()
        .visit(|_, m| {
            let mut h = DefaultHasher::new();
            m.data.hash(&mut h);
            out.push((m.log_time_ns, h.finish()));
            Ok(true)
        })
        .unwrap();
    out
}

fn start_recorder(domain: u16, out: &Path, extra: &[&str]) -> std::process::Child {
    loopback(bin("bag"), domain)
        .args(["record", "-o"])
        .arg(out)
        .arg("/zed/zed_node/left/color/rect/image")
        .args(extra)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Plays `source` over DDS in `domain` while `bag record` writes `target`.
fn play_and_record(domain: u16, source: &Path, target: &Path) {
    let recorder = start_recorder(domain, target, &[]); // QoS adapts to the player's (reliable)
    let played = play_bag(domain, source, &["--delay", "1.5"]).wait().unwrap();
    assert!(played.success());
    std::thread::sleep(Duration::from_millis(800));
    Command::new("kill")
        .args(["-INT", &recorder.id().to_string()])
        .status()
        .unwrap();
    assert!(
        recorder.wait_with_output().unwrap().status.success(),
        "recorder failed"
    );
}

/// Median and max |gap(a) − gap(b)| over consecutive messages, in ns.
fn gap_errors(a: &[(u64, u64)], b: &[(u64, u64)]) -> (i64, i64) {
    let gaps = |v: &[(u64, u64)]| {
        v.windows(2)
            .map(|w| w[1].0 as i64 - w[0].0 as i64)
            .collect::<Vec<i64>>()
    };
    let mut errors: Vec<i64> = gaps(a).iter().zip(gaps(b)).map(|(x, y)| (x - y).abs()).collect();
    errors.sort_unstable();
    (errors[errors.len() / 2], *errors.last().unwrap())
}

#[test]
fn record_play_record_keeps_count_bytes_and_timing() {
    // A 15 Hz camera stream of 1046×606 rgb8 for 10 s, recorded live, played back and recorded again.
    let _serial = heavy_dds_test();
    let source = scratch("source15");
    write_recording(&source, 150, 15.0, 1046, 606);
    let first = scratch("first");
    play_and_record(71, &source, &first);
    let second = scratch("second");
    play_and_record(71, &first, &second);

    let (s, a, b) = (fingerprint(&source), fingerprint(&first), fingerprint(&second));
    assert_eq!((a.len(), b.len()), (s.len(), s.len()), "message counts");
    assert!(
        s.iter().zip(&a).all(|(x, y)| x.1 == y.1),
        "payload bytes differ after the first recording"
    );
    assert!(
        a.iter().zip(&b).all(|(x, y)| x.1 == y.1),
        "payload bytes differ after play → record"
    );
    let (median, max) = gap_errors(&a, &b);
    eprintln!(
        "play → record: median gap error {:.3} ms, max {:.3} ms",
        median as f64 * 1e-6,
        max as f64 * 1e-6
    );
    // Paced sending spreads each 1.9 MB image over ~4 ms (docs/transport.md), which moves its
    // arrival by a few ms from message to message: the gaps stay within 10 ms of a 67 ms period.
    assert!(median <= 10_000_000, "median gap error {median} ns");
    for dir in [source, first, second] {
        std::fs::remove_dir_all(dir).unwrap();
    }
}

/// `bag play` stays until its last image has left, also for a best-effort subscriber (a viewer's
/// sensor-data QoS, which acknowledges nothing): with pacing slowed to 8 MB/s a 2.8 MB image takes
/// ~0.35 s on the wire, and a player that exited after its last write cut that image short.
#[test]
fn the_last_image_reaches_a_best_effort_subscriber() {
    let _serial = heavy_dds_test();
    let source = scratch("last-image");
    let frames = 3;
    write_recording(&source, frames, 15.0, 1280, 720);
    let domain = 74;
    let mut reader = Guard(
        loopback(python(), domain)
            .arg(workspace().join("tests/python/sensor_reader.py"))
            .args([
                "/zed/zed_node/left/color/rect/image",
                "--count",
                &frames.to_string(),
            ])
            .args(["--timeout", "20"])
            .stdout(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let mut ready = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(reader.0.stdout.as_mut().unwrap()),
        &mut ready,
    )
    .unwrap();
    assert!(ready.contains("ready"), "{ready}");
    let played = loopback(bin("bag"), domain)
        .env("PLANTSTEREO_DDS_PACING", "8,64")
        .arg("play")
        .arg(&source)
        .args(["--delay", "2"])
        .status()
        .unwrap();
    assert!(played.success());
    let out = std::mem::replace(&mut reader.0, Command::new("true").spawn().unwrap())
        .wait_with_output()
        .unwrap();
    assert!(out.status.success());
    let summary = json_lines(&out.stdout).pop().expect("the reader's summary");
    let images = summary["images"].as_array().unwrap();
    let stamps: Vec<u64> = images.iter().map(|i| i[0].as_u64().unwrap()).collect();
    let expected: Vec<u64> = fingerprint(&source).iter().map(|(t, _)| *t).collect();
    assert_eq!(stamps, expected, "images received (stamps)");
    assert!(images.iter().all(|i| i[1] == 1280 * 720 * 3), "{images:?}");
    std::fs::remove_dir_all(source).unwrap();
}

#[test]
fn sigkilled_recorder_leaves_a_bag_that_reindex_repairs() {
    let _serial = heavy_dds_test();
    let source = scratch("source");
    write_recording(&source, 240, 40.0, 64, 64); // 12 kB frames: several 768 kB chunks in 6 s
    let cut = scratch("cut");
    let mut recorder = Guard(start_recorder(
        72,
        &cut,
        &["--qos", "reliable", "--compression", "zstd"],
    ));
    let _player = Guard(play_bag(72, &source, &["--delay", "1.5"]));
    std::thread::sleep(Duration::from_millis(6500));
    recorder.0.kill().unwrap(); // SIGKILL: no metadata.yaml, no MCAP footer
    recorder.0.wait().unwrap();
    assert!(!cut.join("metadata.yaml").exists());

    let survivors = BagReader::open(&cut).unwrap().messages().unwrap();
    assert!(
        survivors.len() >= 60,
        "at least one complete chunk survives: {}",
        survivors.len()
    );
    let out = Command::new(bin("bag"))
        .arg("reindex")
        .arg(&cut)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("repaired"));
    let repaired = BagReader::open(&cut).unwrap();
    assert_eq!(
        repaired.info.as_ref().unwrap().message_count,
        survivors.len() as u64
    );

    // Every surviving frame is one of the source's, in order, without gaps.
    let source_frames: Vec<Image> = BagReader::open(&source)
        .unwrap()
        .decoded::<Image>("/zed/zed_node/left/color/rect/image")
        .unwrap()
        .into_iter()
        .map(|(_, img)| img)
        .collect();
    let got = repaired
        .decoded::<Image>("/zed/zed_node/left/color/rect/image")
        .unwrap();
    let first = source_frames
        .iter()
        .position(|f| f == &got[0].1)
        .expect("first frame comes from the source");
    for (k, (_, img)) in got.iter().enumerate() {
        assert!(
            img == &source_frames[first + k],
            "frame {k} differs or is out of order"
        );
    }
    // Independent readers open the repaired bag.
    let check = Command::new(python())
        .arg(workspace().join("tests/python/check_bag.py"))
        .arg(&cut)
        .output()
        .unwrap();
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    // And rosbag2's own reading rules: the repaired file carries the `rosbag2` record.
    let rosbag2 = json_output(
        Command::new(python())
            .arg(workspace().join("tests/python/rosbag2_decode.py"))
            .arg(&cut),
    );
    assert!(
        rosbag2["mcap"].as_object().is_some_and(|files| !files.is_empty()),
        "{rosbag2}"
    );
    for dir in [source, cut] {
        std::fs::remove_dir_all(dir).unwrap();
    }
}

#[test]
fn play_filters_renames_skips_and_publishes_clock() {
    let dir = scratch("options");
    let mut bag = BagWriter::create(&dir, &WriterOptions::default()).unwrap();
    let start = 1_700_000_000_000_000_000u64;
    for i in 0..20u64 {
        let t = start + i * 100_000_000; // 10 Hz for 2 s
        let header = Header::new(Time::from_nanos(t as i64), format!("frame_{i}"));
        bag.write("/a", t, &header).unwrap();
        bag.write("/b", t, &header).unwrap();
    }
    bag.finish().unwrap();
    let echo = |topic: &str, ty: &str, count: &str| {
        loopback(bin("topic"), 73)
            .args([
                "echo",
                topic,
                ty,
                "--count",
                count,
                "--timeout",
                "20",
                "--qos",
                "reliable",
            ])
            .stdout(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let renamed = echo("/renamed", "std_msgs/msg/Header", "10");
    let clock = echo("/clock", "rosgraph_msgs/msg/Clock", "5");
    let other = Guard(echo("/b", "std_msgs/msg/Header", "1"));
    std::thread::sleep(Duration::from_millis(300));
    let args = [
        "--topics",
        "/a",
        "--remap",
        "/a:=/renamed",
        "--start-offset",
        "1.0",
        "--clock",
        "--delay",
        "1.5",
    ];
    assert!(play_bag(73, &dir, &args).wait().unwrap().success());
    let renamed = json_lines(&renamed.wait_with_output().unwrap().stdout);
    let frames: Vec<&str> = renamed.iter().map(|m| m["frame_id"].as_str().unwrap()).collect();
    let expected: Vec<String> = (10..20).map(|i| format!("frame_{i}")).collect();
    assert_eq!(frames, expected, "only /a, renamed, from 1.0 s on");
    let ticks = json_lines(&clock.wait_with_output().unwrap().stdout);
    assert_eq!(ticks.len(), 5);
    for tick in &ticks {
        let ns = tick["clock"]["sec"].as_i64().unwrap() * 1_000_000_000
            + tick["clock"]["nanosec"].as_i64().unwrap();
        assert!(
            (start as i64 + 1_000_000_000..=start as i64 + 2_000_000_000).contains(&ns),
            "clock {ns} outside the played span"
        );
    }
    let mut other = other;
    assert!(
        other.0.try_wait().unwrap().is_none(),
        "/b was filtered out, so its echo is still waiting"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn real_rosbag2_recording_plays_and_records_byte_identically() {
    let fixture = workspace().join("tests/fixtures/rosbag2/talker");
    let out = scratch("talker");
    let recorder = record_topics(74, &out, &["/topic", "--qos", "reliable"]);
    assert!(play_bag(
        74,
        &fixture,
        &["--topics", "/topic", "--rate", "4", "--delay", "1.5"]
    )
    .wait()
    .unwrap()
    .success());
    std::thread::sleep(Duration::from_millis(500));
    stop_recorder(recorder);
    let original: Vec<Vec<u8>> = BagReader::open(&fixture)
        .unwrap()
        .messages()
        .unwrap()
        .into_iter()
        .filter(|m| m.topic == "/topic")
        .map(|m| m.data)
        .collect();
    let recorded = BagReader::open(&out).unwrap().messages().unwrap();
    assert_eq!(recorded.len(), original.len());
    for (m, raw) in recorded.iter().zip(&original) {
        assert_eq!(m.type_name, "std_msgs/msg/String");
        assert_eq!(&m.data, raw, "std_msgs/String bytes changed on the way");
    }
    std::fs::remove_dir_all(out).unwrap();
}

/// A latched /tf_static sample published before `bag record` starts (with `record_args`), recorded
/// into `out` for 2.5 s (ROS_DISTRO=jazzy in the recorder's environment).
fn record_latched_tf(domain: u16, out: &Path, record_args: &[&str]) {
    let publisher = Guard(
        loopback(bin("topic"), domain)
            .args(["pub", "/tf_static", "tf2_msgs/msg/TFMessage"])
            .arg("{transforms: [{header: {frame_id: zed_left}, child_frame_id: mechmind}]}")
            .args(["--qos", "latched", "--rate", "0.1", "--times", "2", "-w", "0"])
            .spawn()
            .unwrap(),
    );
    std::thread::sleep(Duration::from_millis(1500));
    let recorder = loopback(bin("bag"), domain)
        .arg("record")
        .args(record_args)
        .arg("-o")
        .arg(out)
        .arg("/tf_static")
        .env("ROS_DISTRO", "jazzy")
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    stop_recorder(recorder);
    drop(publisher);
}

#[test]
fn recorder_adapts_to_latched_publishers_and_keeps_their_qos() {
    // /tf_static is latched: published once before the recorder starts, it must still be recorded.
    let out = scratch("latched");
    record_latched_tf(75, &out, &[]);
    let bag = BagReader::open(&out).unwrap();
    let tf = bag
        .decoded::<plantstereo_msgs::tf2_msgs::TFMessage>("/tf_static")
        .unwrap();
    assert_eq!(tf.len(), 1, "the latched sample from before the recorder started");
    assert_eq!(tf[0].1.transforms[0].child_frame_id, "mechmind");
    let topic = &bag.info.unwrap().topics_with_message_count[0].topic_metadata;
    let offered: Vec<serde_yaml::Value> = serde_yaml::from_str(&topic.offered_qos_profiles).unwrap();
    assert_eq!(
        offered[0]["durability"],
        serde_yaml::Value::from(1),
        "transient local recorded"
    );
    assert_eq!(
        offered[0]["reliability"],
        serde_yaml::Value::from(1),
        "reliable recorded"
    );
    std::fs::remove_dir_all(out).unwrap();
}

#[test]
fn recorded_bags_open_in_rosbag2s_own_reading_paths() {
    // Both metadata versions `bag record` writes, decoded by rosbag2's rules (tests/python/
    // rosbag2_decode.py: yaml.hpp, qos.cpp, metadata_io.cpp, mcap_storage.cpp), then by rosbags and
    // mcap-ros2-support, and the `.mcap` on its own through `bag info`.
    for (version, domain) in [("5", 76u16), ("9", 77)] {
        let out = scratch(&format!("rosbag2-v{version}"));
        record_latched_tf(domain, &out, &["--metadata-version", version]);

        let report = json_output(
            Command::new(python())
                .arg(workspace().join("tests/python/rosbag2_decode.py"))
                .arg(&out),
        );
        let v: u64 = version.parse().unwrap();
        assert_eq!(report["metadata_yaml"]["version"], v);
        assert_eq!(report["metadata_yaml"]["topics"]["/tf_static"]["count"], 1);
        assert_eq!(report["metadata_yaml"]["topics"]["/tf_static"]["qos_profiles"], 1);
        let file = &report["mcap"][format!("{}_0.mcap", out.file_name().unwrap().to_string_lossy())];
        assert_eq!(
            file["keys"],
            serde_json::json!(["ROS_DISTRO", "serialized_metadata"])
        );
        assert_eq!(file["ros_distro"], "jazzy");
        assert_eq!(file["profile"], "ros2");
        assert_eq!(file["metadata"]["version"], v);
        assert_eq!(file["metadata"]["message_count"], 1);
        assert_eq!(file["statistics_messages"], 1);
        assert_eq!(file["channels"]["/tf_static"]["qos_profiles"], 1);
        // tf2_msgs/msg/TFMessage's RIHS01 (tests/interface_package.rs checks it against rosidl).
        let tf_hash = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087";
        assert_eq!(file["channels"]["/tf_static"]["topic_type_hash"], tf_hash);
        let in_metadata = &report["metadata_yaml"]["topics"]["/tf_static"]["type_description_hash"];
        if v >= 7 {
            assert_eq!(in_metadata, tf_hash);
        } else {
            assert!(in_metadata.is_null(), "{in_metadata}");
        }
        assert_eq!(file["channels"]["/tf_static"]["schema_encoding"], "ros2msg");
        if v == 9 {
            assert_eq!(file["metadata"]["ros_distro"], "jazzy");
        }

        let readers = json_output(
            Command::new(python())
                .arg(workspace().join("tests/python/check_bag.py"))
                .arg(&out),
        );
        assert_eq!(readers["rosbags"]["/tf_static"], 1, "{readers}");
        assert_eq!(readers["mcap_ros2"]["/tf_static"], 1, "{readers}");

        let mcap = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| p.extension().is_some_and(|x| x == "mcap"))
            .unwrap();
        let info = Command::new(bin("bag")).arg("info").arg(&mcap).output().unwrap();
        let text = String::from_utf8_lossy(&info.stdout);
        assert!(info.status.success(), "{}", String::from_utf8_lossy(&info.stderr));
        assert!(
            text.contains("Messages:") && text.contains("/tf_static"),
            "{text}"
        );
        assert_eq!(
            BagReader::open(&mcap).unwrap().messages().unwrap().len(),
            1,
            "the .mcap alone"
        );
        std::fs::remove_dir_all(out).unwrap();
    }
}
