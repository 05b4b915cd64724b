//! The launcher on real processes: respawn, a failing required process, SIGINT forwarded to every child,
//! and the main job — `launch_configs/demo.launch.yaml` end to end (simulator → every node over DDS → .rrd,
//! PLY clouds, evaluation summary).

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use plantstereo_e2e::{
    bin, heavy_dds_test, json_lines, json_output, loopback, python, scratch_dir, workspace,
};

fn launch_file(dir: &std::path::Path, text: &str) -> std::path::PathBuf {
    let path = dir.join("test.launch.yaml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn respawn_and_a_failing_required_process() {
    let dir = scratch_dir("launch-faults");
    let counter = dir.join("starts");
    let file = launch_file(
        &dir,
        &format!(
            "launch:\n- executable: {{cmd: sh -c 'echo start >> {c}; exit 3', name: flaky, respawn: 'true', respawn_delay: 0.2}}\n- executable: {{cmd: sh -c 'sleep 1.5; exit 4', name: critical, on_exit: shutdown}}\n",
            c = counter.display()
        ),
    );
    let started = Instant::now();
    let out = Command::new(bin("launch"))
        .arg(&file)
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{log}");
    assert!(
        log.contains("launch: required process critical failed (exit code 4)"),
        "{log}"
    );
    assert!(
        log.contains("respawning in 0.2 s") && log.contains("process=flaky"),
        "{log}"
    );
    let starts = std::fs::read_to_string(&counter).unwrap().lines().count();
    assert!(
        starts >= 3,
        "flaky started {starts} times in {:?}",
        started.elapsed()
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn sigint_reaches_every_child_and_output_is_prefixed() {
    let dir = scratch_dir("launch-sigint");
    let file = launch_file(
        &dir,
        "launch:\n- arg: {name: word, default: hello}\n- executable: {cmd: sh -c 'trap \"echo got-int; exit 0\" INT; echo $0; while true; do sleep 0.1; done' $(var word), name: first}\n- executable: {cmd: sh -c 'trap \"echo second-int; exit 0\" INT; echo second-ready; while true; do sleep 0.1; done', name: second}\n",
    );
    let mut child = Command::new(bin("launch"))
        .arg(&file)
        .arg("word:=bonjour")
        .env("NO_COLOR", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Interrupt once both shells have set their traps (they print after `trap`), however busy the machine.
    let (lines_tx, lines) = std::sync::mpsc::channel::<String>();
    let stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        for line in std::io::BufRead::lines(std::io::BufReader::new(stdout)).map_while(Result::ok) {
            let _ = lines_tx.send(line);
        }
    });
    let mut seen = Vec::new();
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    while !(seen.iter().any(|l: &String| l == "[first] bonjour")
        && seen.iter().any(|l| l == "[second] second-ready"))
    {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        match lines.recv_timeout(left) {
            Ok(line) => seen.push(line),
            Err(_) => panic!("both processes must start: {seen:?}"),
        }
    }
    Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let out = child.wait_with_output().unwrap();
    reader.join().unwrap();
    seen.extend(lines.try_iter());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        seen.iter().any(|l| l == "[first] got-int") && seen.iter().any(|l| l == "[second] second-int"),
        "{seen:?}"
    );
    // A malformed file: the key and line are named, nothing starts.
    let bad = launch_file(
        &dir,
        "launch:\n- node: {pkg: plantstereo, exec: stereo, parm: []}\n",
    );
    let out = Command::new(bin("launch")).arg(&bad).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("unknown field `parm`") && err.contains("line 2"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_killed_node_is_reported_and_respawned() {
    let _serial = heavy_dds_test();
    let dir = scratch_dir("launch-respawn");
    let file = launch_file(
        &dir,
        "launch:\n- node: {pkg: plantstereo, exec: register, name: register, respawn: 'true', respawn_delay: 0.5}\n",
    );
    let launcher = loopback(bin("launch"), 89)
        .arg(&file)
        .env("NO_COLOR", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    // The register node's pid: the launcher's only child.
    let children = Command::new("pgrep")
        .args(["-P", &launcher.id().to_string()])
        .output()
        .unwrap();
    let pid = String::from_utf8_lossy(&children.stdout).trim().to_string();
    assert!(!pid.is_empty(), "no child of the launcher");
    Command::new("kill").args(["-KILL", &pid]).status().unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    Command::new("kill")
        .args(["-INT", &launcher.id().to_string()])
        .status()
        .unwrap();
    let out = launcher.wait_with_output().unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("exited with an error process=register"),
        "{stderr}"
    );
    assert!(
        stderr.contains("respawning in 0.5 s process=register"),
        "{stderr}"
    );
    let starts = format!("{stdout}{stderr}")
        .matches("node started node=/register")
        .count();
    assert_eq!(starts, 2, "the node started again: {stdout}{stderr}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_demo_launch_leaves_a_recording_clouds_and_a_summary() {
    let _serial = heavy_dds_test();
    let dir = scratch_dir("launch-demo");
    let out_dir = dir.join("out");
    let started = Instant::now();
    let out = loopback(bin("launch"), 87)
        .arg(workspace().join("launch_configs/demo.launch.yaml"))
        .arg(format!("out:={}", out_dir.display()))
        // Paced by the stereo output, so the counts below hold however fast this machine matches.
        .args(["frames:=12", "rate:=2", "pace:=/plantstereo/stereo/disparity"])
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stderr}");
    eprintln!("demo took {:.0} s", started.elapsed().as_secs_f64());
    for node in ["register", "stereo", "cloud", "eval", "rerun_node"] {
        assert!(
            stderr.contains(&format!("stopped process={node} code=0"))
                || stderr.contains(&format!("process={node} code=0")),
            "{node} did not stop cleanly: {stderr}"
        );
    }
    let logs = format!("{stdout}{stderr}");
    assert!(
        logs.contains("[eval]") && logs.contains("running summary"),
        "{logs}"
    );
    // The demo matches densely: the summary scores the fill and stereo's matched pixels alone.
    assert!(logs.contains("the disparity as published"), "{logs}");
    assert!(logs.contains("raw: stereo's matched pixels only"), "{logs}");
    let no_errors: Vec<&str> = logs
        .lines()
        .filter(|l| l.contains(" ERROR ") || l.contains("cannot publish"))
        .collect();
    assert!(no_errors.is_empty(), "{no_errors:#?}");
    let entities = json_output(
        Command::new(bin("rerun_node"))
            .arg("inspect")
            .arg(out_dir.join("demo.rrd")),
    );
    assert!(
        entities["/world/zed_left/image"]["rows"].as_u64().unwrap() >= 10,
        "{}",
        entities["/world/zed_left/image"]
    );
    assert!(entities["/disparity/stereo"]["rows"].as_u64().unwrap() >= 8);
    assert!(entities["/disparity/registered"]["rows"].as_u64().unwrap() >= 2);
    // Compact by default: at most 1 MB a frame set (JPEG colour, 16-bit PNG depth and disparity, clouds
    // thinned for viewing), start-up, layout and metrics included.
    let bytes = std::fs::metadata(out_dir.join("demo.rrd")).unwrap().len();
    let frames = entities["/world/zed_left/image"]["rows"].as_u64().unwrap();
    eprintln!(
        "demo.rrd: {bytes} bytes, {frames} frame sets, {:.0} kB each",
        bytes as f64 / frames as f64 / 1e3
    );
    assert!(
        bytes <= frames * 1_000_000,
        "{bytes} bytes for {frames} frame sets"
    );
    assert!(entities["/metrics/bad3_valid_only"]["rows"].as_u64().unwrap() >= 1);
    let heights: Vec<f64> = entities["/traits/plant_height_m"]["scalars"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(
        heights.iter().filter(|h| (**h - 0.17).abs() < 0.01).count() * 2 > heights.len(),
        "{heights:?}"
    );
    // A missing folder means no PLY was written: the same failure, said as such.
    let clouds = out_dir.join("clouds");
    let plys = std::fs::read_dir(&clouds).map(|d| d.count()).unwrap_or(0);
    assert!(plys >= 1, "no PLY written in {}", clouds.display());
    std::fs::remove_dir_all(dir).unwrap();
}

/// The demo chain at the driver's other resolutions (the default half-HD2K runs above, here with whole
/// frames, `roi:=full`): at 2 Hz and unpaced, as a robot sends, nothing is logged as an error, no
/// publish fails, every node stops cleanly, and Rerun shows the disparities over the preset's whole
/// frame (a window placed in it by its camera_info).
#[test]
fn the_demo_chain_runs_clean_at_every_driver_resolution() {
    let _serial = heavy_dds_test();
    for (preset, size, roi) in [
        ("hd1080_half", [960, 540], "auto"),
        ("hd2k_native", [2208, 1242], "auto"),
        ("hd2k_half", [1104, 621], "full"),
        ("paper_crop", [1046, 606], "auto"),
    ] {
        let dir = scratch_dir(&format!("launch-{preset}"));
        let (scene, out_dir) = (dir.join("scene.yaml"), dir.join("out"));
        std::fs::write(
            &scene,
            format!("seed: 7\nscene: {{plant: tomato}}\nframes: {{count: 4}}\nzed: {{publish: {preset}}}\n"),
        )
        .unwrap();
        let started = Instant::now();
        let out = loopback(bin("launch"), 86)
            .arg(workspace().join("launch_configs/demo.launch.yaml"))
            .arg(format!("out:={}", out_dir.display()))
            .arg(format!("scene:={}", scene.display()))
            .arg(format!("roi:={roi}"))
            // 8 s: stereo matches whole frames until register's first window, seconds at HD2K.
            .args(["frames:=16", "rate:=2"])
            .env("NO_COLOR", "1")
            .output()
            .unwrap();
        let logs = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        eprintln!("{preset} (roi {roi}): {:.0} s", started.elapsed().as_secs_f64());
        assert!(out.status.success(), "{preset}: {logs}");
        for node in ["register", "stereo", "cloud", "eval", "rerun_node"] {
            assert!(
                logs.contains(&format!("process={node} code=0")),
                "{preset}: {node}: {logs}"
            );
        }
        let errors: Vec<&str> = logs
            .lines()
            .filter(|l| l.contains(" ERROR ") || l.contains("cannot publish"))
            .collect();
        assert!(errors.is_empty(), "{preset}: {errors:#?}");
        let entities = json_output(
            Command::new(bin("rerun_node"))
                .arg("inspect")
                .arg(out_dir.join("demo.rrd")),
        );
        for path in ["/disparity/stereo", "/disparity/registered"] {
            let sizes = entities[path]["image_sizes"].as_array().unwrap();
            assert!(!sizes.is_empty(), "{preset}: {path}");
            assert!(
                sizes.iter().all(|s| *s == serde_json::json!(size)),
                "{preset}: {path} {sizes:?}"
            );
        }
        // How many pairs stereo matched of the 16 depends on the machine (at HD2K NATIVE on 2 busy
        // cores it skips most, newest first); that it matched and was shown does not.
        assert!(
            entities["/disparity/stereo"]["rows"].as_u64().unwrap() >= 1,
            "{preset}"
        );
        std::fs::remove_dir_all(dir).unwrap();
    }
}

/// `examples/rclpy_subscriber.py`, the README's own-subscriber example, as a user runs it: stock rclpy
/// (Jazzy, Fast DDS) beside the demo chain, reading the stereo disparity with its window and the cloud.
/// What it decodes is checked: valid pixels are those at or above min_disparity and the others are
/// exactly -1, depths lie at the plant's distance, clouds hold points in the ZED-left frame.
#[test]
fn the_rclpy_example_reads_the_demo_chain() {
    let _serial = heavy_dds_test();
    let dir = scratch_dir("launch-rclpy-example");
    let domain = 85;
    let example = loopback(python(), domain)
        .arg(workspace().join("examples/rclpy_subscriber.py"))
        .args(["--count", "3", "--timeout", "150"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let demo = loopback(bin("launch"), domain)
        .arg(workspace().join("launch_configs/demo.launch.yaml"))
        .arg(format!("out:={}", dir.join("out").display()))
        .args(["frames:=10", "rate:=2", "pace:=/plantstereo/stereo/disparity"])
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    assert!(demo.status.success(), "{}", String::from_utf8_lossy(&demo.stderr));
    let out = example.wait_with_output().unwrap();
    let lines = json_lines(&out.stdout);
    assert!(
        out.status.success(),
        "example: {lines:?} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let of = |topic: &str| lines.iter().filter(|l| l["topic"] == topic).collect::<Vec<_>>();
    let (disparities, clouds) = (of("disparity"), of("cloud"));
    assert!(disparities.len() >= 3 && clouds.len() >= 3, "{lines:?}");
    for d in &disparities {
        let (w, h) = (d["width"].as_u64().unwrap(), d["height"].as_u64().unwrap());
        let (valid, invalid) = (d["valid"].as_u64().unwrap(), d["invalid"].as_u64().unwrap());
        let minus_one = d["invalid_minus_one"].as_u64().unwrap();
        assert_eq!(valid + invalid, w * h, "{d}");
        // Every invalid pixel holds -1: dense fills beyond the searched range are emptied, not left
        // below min_disparity.
        assert_eq!(minus_one, invalid, "{d}");
        assert!(valid * 2 > w * h, "{d}");
        let z = d["median_depth_m"].as_f64().unwrap();
        assert!((0.2..1.5).contains(&z), "{d}");
        assert_eq!(d["frame_id"], "zed_left_camera_frame_optical");
        // A window (roi auto) names where it lies in the 1104×621 frame, or the disparity is the frame.
        match d["window"].as_array() {
            Some(win) => {
                let v: Vec<u64> = win.iter().map(|x| x.as_u64().unwrap()).collect();
                assert_eq!((v[2], v[3]), (w, h), "{d}");
                assert!(v[0] + v[2] <= 1104 && v[1] + v[3] <= 621, "{d}");
            }
            None => assert_eq!((w, h), (1104, 621), "{d}"),
        }
    }
    for c in &clouds {
        assert!(c["points"].as_u64().unwrap() > 10_000, "{c}");
        assert!((0.2..1.5).contains(&c["median_z_m"].as_f64().unwrap()), "{c}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}
