//! Real YAML launch files of public ROS 2 projects (tests/launch_corpus, origins and licences in
//! SOURCES.md), resolved by `launch --print` inside an ament prefix the test lays out
//! (tests/launch_corpus/prefix.yaml: stub executables, share files), compared with the command lines
//! ros2 launch builds for them (tests/launch_corpus/expected/, `$PREFIX` for the prefix). Files that use
//! what this launcher does not run (composable node containers, other packages' actions, Python launch
//! files) must fail naming the file, line and key. `PLANTSTEREO_BLESS=1` rewrites the expected files.

use std::collections::BTreeMap;
use std::os::unix::fs::PermissionsExt as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use plantstereo_e2e::{bin, scratch_dir, workspace};

#[derive(serde::Deserialize)]
struct Manifest {
    packages: BTreeMap<String, Package>,
    commands: BTreeMap<String, String>,
}

#[derive(serde::Deserialize, Default)]
#[serde(default)]
struct Package {
    exec: Vec<String>,
    /// share path → corpus file
    launch: BTreeMap<String, String>,
    /// share path → text
    files: BTreeMap<String, String>,
}

fn executable(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755)).unwrap();
}

/// Lays out the prefix and the stub commands; returns (prefix, bin dir).
fn lay_out(root: &Path) -> (PathBuf, PathBuf) {
    let corpus = workspace().join("tests/launch_corpus");
    let manifest: Manifest =
        serde_yaml::from_str(&std::fs::read_to_string(corpus.join("prefix.yaml")).unwrap()).unwrap();
    let prefix = root.join("install");
    for (name, package) in &manifest.packages {
        let marker = prefix
            .join("share/ament_index/resource_index/packages")
            .join(name);
        std::fs::create_dir_all(marker.parent().unwrap()).unwrap();
        std::fs::write(&marker, "").unwrap();
        std::fs::create_dir_all(prefix.join("share").join(name)).unwrap();
        for exec in &package.exec {
            executable(
                &prefix.join("lib").join(name).join(exec),
                "#!/bin/sh\necho \"$0\" \"$@\"\n",
            );
        }
        for (share_path, source) in &package.launch {
            let to = prefix.join("share").join(name).join(share_path);
            std::fs::create_dir_all(to.parent().unwrap()).unwrap();
            std::fs::copy(corpus.join(source), &to).unwrap_or_else(|e| panic!("{source}: {e}"));
        }
        for (share_path, text) in &package.files {
            let to = prefix.join("share").join(name).join(share_path);
            std::fs::create_dir_all(to.parent().unwrap()).unwrap();
            std::fs::write(&to, text).unwrap();
        }
    }
    let stubs = root.join("bin");
    for (name, text) in &manifest.commands {
        executable(&stubs.join(name), text);
    }
    (prefix, stubs)
}

/// `launch --print` of a share file, in a clean environment: (success, stdout, stderr).
fn print(prefix: &Path, stubs: &Path, file: &str, args: &[&str]) -> (bool, String, String) {
    let out = Command::new(bin("launch"))
        .arg(prefix.join("share").join(file))
        .args(args)
        .arg("--print")
        .env_clear()
        .env("PATH", format!("{}:/usr/bin:/bin", stubs.display()))
        .env("HOME", "/home/robot")
        .env("AMENT_PREFIX_PATH", prefix)
        .current_dir(prefix)
        .output()
        .unwrap();
    let normalise = |b: &[u8]| String::from_utf8_lossy(b).replace(&prefix.display().to_string(), "$PREFIX");
    (
        out.status.success(),
        normalise(&out.stdout),
        normalise(&out.stderr),
    )
}

/// (case name, share file, launch arguments)
const RESOLVED: &[(&str, &str, &[&str])] = &[
    (
        "talker_listener",
        "demo_nodes_cpp_launch/launch/talker_listener_launch.yaml",
        &[],
    ),
    (
        "dummy_robot_bringup",
        "dummy_robot_bringup/launch/dummy_robot_bringup_launch.yaml",
        &[],
    ),
    ("executable", "launch_yaml_tests/launch/executable.yaml", &[]),
    (
        "hydra",
        "hydra_ros/launch/hydra.launch.yaml",
        &["dataset:=uhumans2", "labelspace:=uhumans2_office"],
    ),
    (
        "hydra_uhumans2",
        "hydra_ros/launch/datasets/uhumans2.launch.yaml",
        &[],
    ),
    (
        "hydra_uhumans2_zmq",
        "hydra_ros/launch/datasets/uhumans2.launch.yaml",
        &["use_zmq:=true"],
    ),
    (
        "khronos_uhumans2",
        "khronos_ros/launch/uhumans2_khronos.launch.yaml",
        &[],
    ),
    (
        "khronos_jackal",
        "khronos_ros/launch/jackal_khronos.launch.yaml",
        &[],
    ),
    ("habitat_rviz", "habitat_ros/launch/habitat_rviz.launch.yaml", &[]),
    (
        "habitat_rviz_teleop",
        "habitat_ros/launch/habitat_rviz.launch.yaml",
        &["teleop:=true"],
    ),
    ("rosboard", "rosboard/launch/launch.yaml", &[]),
    (
        "stella_tf_monitor",
        "stella_tf_monitor/launch/example.launch.yaml",
        &[],
    ),
    ("amcl", "tutorial_pkg/launch/amcl.launch.yaml", &[]),
    (
        "laser_filter",
        "tutorial_pkg/launch/laser_filter.launch.yaml",
        &[],
    ),
    ("rviz", "tutorial_pkg/launch/rviz.launch.yaml", &[]),
    (
        "kobuki",
        "easynav_playground_kobuki/launch/kobuki.launch.yaml",
        &["namespace:=r1"],
    ),
    (
        "easynav_gazebo_sim",
        "easynav_playground_kobuki/launch/easynav_gazebo_sim.launch.yaml",
        &[],
    ),
    (
        "easynav_multirobot",
        "easynav_playground_kobuki/launch/easynav_multirobot.launch.yaml",
        &[],
    ),
    (
        "collaboration",
        "easyfleet_fake_collaboration_deployment/launch/collaboration_launch.yaml",
        &[],
    ),
];

/// (share file, what the error must name)
const REJECTED: &[(&str, &[&str])] = &[
    (
        "semantic_inference_ros/launch/closed_set.launch.yaml",
        &["closed_set.launch.yaml", "line", "unknown field `node_container`"],
    ),
    (
        "apriltag_ros/launch/camera_36h11.launch.yml",
        &[
            "camera_36h11.launch.yml",
            "line",
            "unknown field `node_container`",
        ],
    ),
    (
        "tracetools_launch/launch/example_dual_session.launch.yaml",
        &[
            "example_dual_session.launch.yaml",
            "line",
            "unknown field `trace`",
        ],
    ),
    (
        "semantic_inference_ros/launch/open_set.launch.yaml",
        &["open_set.launch.yaml", "line", "unknown field `configured_node`"],
    ),
    (
        "tutorial_pkg/launch/navigation.launch.yaml",
        &[
            "bringup_launch.py: Python launch files are not run here",
            "navigation.launch.yaml: launch[",
            "(include)",
        ],
    ),
];

#[test]
fn public_launch_files_resolve_to_ros2_launch_command_lines() {
    let root = scratch_dir("launch-corpus");
    let (prefix, stubs) = lay_out(&root);
    let expected_dir = workspace().join("tests/launch_corpus/expected");
    let bless = std::env::var_os("PLANTSTEREO_BLESS").is_some();
    let mut failures = Vec::new();
    for (case, file, args) in RESOLVED {
        let (ok, stdout, stderr) = print(&prefix, &stubs, file, args);
        if !ok {
            failures.push(format!("{case}: launch failed: {stderr}"));
            continue;
        }
        let path = expected_dir.join(format!("{case}.txt"));
        if bless {
            std::fs::create_dir_all(&expected_dir).unwrap();
            std::fs::write(&path, &stdout).unwrap();
        }
        let expected = std::fs::read_to_string(&path).unwrap_or_default();
        if stdout != expected {
            failures.push(format!(
                "{case}: resolved differently from {}\n--- expected\n{expected}--- got\n{stdout}",
                path.display()
            ));
        }
    }
    for (file, needles) in REJECTED {
        let (ok, _, stderr) = print(&prefix, &stubs, file, &[]);
        if ok || !needles.iter().all(|n| stderr.contains(n)) {
            failures.push(format!(
                "{file}: expected an error naming {needles:?}, got ok={ok}: {stderr}"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    assert!(RESOLVED.len() >= 8);
    std::fs::remove_dir_all(root).unwrap();
}
