//! Helpers for the end-to-end tests: locate the workspace's executables and the Python venv with the
//! real peers, and start processes confined to loopback DDS in a domain of their own.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};

/// The workspace root.
pub fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ is in the workspace")
        .to_owned()
}

/// An executable of this workspace, from the target directory this test was built into (built by
/// `cargo build --release --bins` first, as scripts/test does).
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/release/deps/<test> → target/release/<name>
    let dir = exe
        .parent()
        .and_then(|deps| deps.parent())
        .expect("test runs from target/<profile>/deps");
    let path = dir.join(name);
    assert!(
        path.exists(),
        "{} is missing: run `cargo build --release --bins` first",
        path.display()
    );
    path
}

/// The Python interpreter with cyclonedds, rosbags and friends (`PLANTSTEREO_PYTHON`, else `.venv`).
pub fn python() -> PathBuf {
    let path = std::env::var_os("PLANTSTEREO_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join(".venv/bin/python"));
    assert!(
        path.exists(),
        "{} is missing: run scripts/setup-python first",
        path.display()
    );
    path
}

/// Cyclone DDS settings that keep it on `lo` with unicast discovery to 127.0.0.1.
pub const CYCLONE_LOOPBACK: &str = "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>";

/// A command that only talks DDS on loopback, in `domain` (one per test so parallel tests never meet).
pub fn loopback(program: impl Into<PathBuf>, domain: u16) -> Command {
    let mut cmd = Command::new(program.into());
    cmd.env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("ROS_LOCALHOST_ONLY", "1")
        .env("CYCLONEDDS_URI", CYCLONE_LOOPBACK)
        .stdin(Stdio::null());
    cmd
}

/// A child process that is killed when the test ends, pass or fail.
pub struct Guard(pub Child);

impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Parses JSON lines printed by `topic echo` or a Python peer.
pub fn json_lines(stdout: &[u8]) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(stdout)
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("bad JSON line {l}: {e}")))
        .collect()
}

/// Starts `bag play DIR ARGS…` in `domain` (loopback only): the helper for end-to-end tests that replay a
/// bag through the nodes over DDS.
pub fn play_bag(domain: u16, dir: &std::path::Path, args: &[&str]) -> Child {
    loopback(bin("bag"), domain)
        .arg("play")
        .arg(dir)
        .args(args)
        .spawn()
        .expect("start bag play")
}

/// Serialises the heavy DDS tests of one test binary (megabyte images at camera rates): on a 2-core
/// machine two of them at once starve each other's transport and lose samples that neither would alone.
pub fn heavy_dds_test() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// A fresh scratch folder for a test, removed first if an earlier run left it.
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plantstereo-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch folder");
    dir
}

/// A fresh scratch folder `name` with a simulator bag of `scene_yaml` in it: (folder, bag).
pub fn scratch_with_bag(name: &str, scene_yaml: &str) -> (PathBuf, PathBuf) {
    let dir = scratch_dir(name);
    let bag = simulated_bag(&dir, scene_yaml);
    (dir, bag)
}

/// A stereo node searching the simulator's disparities (72..=135: whole half-HD2K frames) in `domain`.
pub fn stereo_on_the_sim_window(domain: u16) -> Guard {
    sim_window_stereo(domain, false)
}

/// [`stereo_on_the_sim_window`] in dense mode: it also publishes each pixel's source
/// (`/plantstereo/stereo/confidence`).
pub fn dense_stereo_on_the_sim_window(domain: u16) -> Guard {
    sim_window_stereo(domain, true)
}

fn sim_window_stereo(domain: u16, dense: bool) -> Guard {
    let dense = format!("dense:={dense}");
    spawn_node(
        "stereo",
        domain,
        &[
            "--ros-args",
            "-p",
            "min_disparity:=72",
            "-p",
            "num_disparities:=64",
            "-p",
            &dense,
        ],
    )
}

/// What a simulator bag says of its rig: the depth images, the depth camera's and the ZED's
/// camera_infos, and the true depth camera → ZED-left transform composed from its `/tf_static`.
pub struct SimRig {
    pub depths: Vec<(u64, plantstereo_msgs::sensor_msgs::Image)>,
    pub depth_info: plantstereo_msgs::sensor_msgs::CameraInfo,
    pub left: plantstereo_msgs::sensor_msgs::CameraInfo,
    pub right: plantstereo_msgs::sensor_msgs::CameraInfo,
    pub mech_to_zed: nalgebra::Isometry3<f64>,
}

/// Reads a simulator bag's [`SimRig`] (current driver topic names).
pub fn sim_rig(bag: &std::path::Path) -> SimRig {
    use plantstereo_msgs::sensor_msgs::CameraInfo;
    let input = plantstereo_bag::BagReader::open(bag).expect("open the simulator bag");
    let depths: Vec<(u64, plantstereo_msgs::sensor_msgs::Image)> =
        input.decoded("/mechmind/depth_map").expect("depth images");
    let info = |topic| {
        input
            .decoded::<CameraInfo>(topic)
            .expect("camera_info")
            .remove(0)
            .1
    };
    let (depth_info, left, right) = (
        info("/mechmind/camera_info"),
        info("/zed/zed_node/left/color/rect/camera_info"),
        info("/zed/zed_node/right/color/rect/camera_info"),
    );
    let mut tf = plantstereo_runtime::TfBuffer::new();
    for (_, m) in input
        .decoded::<plantstereo_msgs::tf2_msgs::TFMessage>("/tf_static")
        .expect("/tf_static")
    {
        tf.insert_static(&m);
    }
    let depth_frame = &depths[0].1.header.frame_id;
    let mech_to_zed = tf
        .lookup(&left.header.frame_id, depth_frame, Default::default())
        .expect("the calibration's chain in /tf_static");
    SimRig {
        depths,
        depth_info,
        left,
        right,
        mech_to_zed,
    }
}

/// The registration node and [`stereo_on_the_sim_window`], as the chain tests start them in `domain`;
/// both killed when the guards drop.
pub fn register_and_stereo(domain: u16) -> [Guard; 2] {
    [
        spawn_node("register", domain, &[]),
        stereo_on_the_sim_window(domain),
    ]
}

/// Writes a simulator bag `dir/sim` of the scene described by `scene_yaml` (a scene file's text).
pub fn simulated_bag(dir: &std::path::Path, scene_yaml: &str) -> PathBuf {
    std::fs::write(dir.join("scene.yaml"), scene_yaml).expect("write scene file");
    let bag = dir.join("sim");
    let status = Command::new(bin("sim"))
        .arg("--scene")
        .arg(dir.join("scene.yaml"))
        .args(["bag", "-o"])
        .arg(&bag)
        .status();
    assert!(status.expect("run sim").success(), "sim bag failed");
    bag
}

/// Sends SIGINT, as Ctrl-C would: how our nodes and tools are stopped cleanly.
pub fn interrupt(child: &Child) {
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("run kill");
    assert!(status.success(), "kill -INT {}", child.id());
}

/// `bag record -o out ARGS…` (topics and options) in `domain`, running; stop it with [`stop_recorder`].
pub fn record_topics(domain: u16, out: &std::path::Path, args: &[&str]) -> Child {
    loopback(bin("bag"), domain)
        .args(["record", "-o"])
        .arg(out)
        .args(args)
        .spawn()
        .expect("start bag record")
}

/// Stops a `bag record` and asserts that it finalised the bag.
pub fn stop_recorder(recorder: Child) {
    interrupt(&recorder);
    let out = recorder.wait_with_output().expect("wait for bag record");
    assert!(out.status.success(), "bag record did not finish cleanly");
}

/// Asserts that a node (started with stderr piped) is still running, stops it with SIGINT and returns
/// what it logged.
pub fn stop_node(node: &mut Guard) -> String {
    assert!(
        node.0.try_wait().expect("poll the node").is_none(),
        "the node exited before the end of the test (it must survive bad input)"
    );
    interrupt(&node.0);
    node.0.wait().expect("wait for the node");
    let mut log = String::new();
    if let Some(mut stderr) = node.0.stderr.take() {
        std::io::Read::read_to_string(&mut stderr, &mut log).expect("read the node's log");
    }
    log
}

/// Starts one of our nodes in `domain` (loopback only) with `args`, its log discarded; killed when the
/// guard drops.
pub fn spawn_node(name: &str, domain: u16, args: &[&str]) -> Guard {
    Guard(
        loopback(bin(name), domain)
            .args(args)
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("start {name}: {e}")),
    )
}

/// Runs `command`, fails the test with its stderr unless it succeeds, and parses its stdout as JSON (the
/// Python checkers of tests/python, `rerun_node inspect`).
pub fn json_output(command: &mut Command) -> serde_json::Value {
    let out = command.output().expect("start the command");
    assert!(
        out.status.success(),
        "{command:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "{command:?} printed no JSON ({e}): {}",
            String::from_utf8_lossy(&out.stdout)
        )
    })
}

/// One line of what a `RegistrationCheck` says, for the test logs.
pub fn check_summary(c: &plantstereo_msgs::plantstereo::RegistrationCheck) -> String {
    format!(
        "check {}.{:09}: measured {} error {:.3} px, {} / {} points, {} ({:.2} s)",
        c.header.stamp.sec,
        c.header.stamp.nanosec,
        c.measured,
        c.error_px,
        c.inliers,
        c.points,
        c.status,
        c.seconds
    )
}
