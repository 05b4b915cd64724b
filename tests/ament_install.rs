//! `scripts/install PREFIX` makes an ament prefix that ROS 2's own lookup code finds (ament_index_python
//! from PyPI, and ros2run's rule for executables), whose setup files extend the environment, and from
//! which the installed demo launch file runs the demo (its includes and configs through
//! `$(find-pkg-share plantstereo)`, its nodes from `PREFIX/lib/plantstereo`).

use std::process::Command;

use plantstereo_e2e::{bin, json_output, loopback, python, scratch_dir, workspace};

/// ament_index_python's lookups and ros2run's executable rule (`ros2run/api/__init__.py`
/// `get_executable_path`: files with the execute bit in `get_package_prefix(pkg)/lib/pkg`), and the
/// package.xml as `catkin_pkg` reads its basics (format 3, name, version, exec_depend).
const AMENT_CHECK: &str = r#"
import json, os, sys
import xml.etree.ElementTree as ET
from ament_index_python.packages import (get_package_prefix, get_package_share_directory,
                                         get_packages_with_prefixes)
from ament_index_python.resources import get_resource
prefix = get_package_prefix("plantstereo")
share = get_package_share_directory("plantstereo")
content, where = get_resource("packages", "plantstereo")
lib = os.path.join(prefix, "lib", "plantstereo")
executables = sorted(f for f in os.listdir(lib)
                     if os.path.isfile(os.path.join(lib, f)) and os.access(os.path.join(lib, f), os.X_OK))
root = ET.parse(os.path.join(share, "package.xml")).getroot()
print(json.dumps({
    "prefix": prefix, "share": share, "resource_prefix": where, "resource": content,
    "listed": get_packages_with_prefixes().get("plantstereo"),
    "executables": executables,
    "format": root.get("format"), "name": root.findtext("name"), "version": root.findtext("version"),
    "exec_depend": [e.text for e in root.findall("exec_depend")],
    "build_type": root.findtext("export/build_type"),
    "launch": sorted(os.listdir(os.path.join(share, "launch"))),
    "config": sorted(os.listdir(os.path.join(share, "config"))),
}))
"#;

#[test]
fn the_install_is_an_ament_package_and_runs_the_demo() {
    let dir = scratch_dir("ament-install");
    let prefix = dir.join("install");
    let out = Command::new(workspace().join("scripts/install"))
        .arg(&prefix)
        .arg("--no-build")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // A copy, not links into the checkout.
    let launch = prefix.join("lib/plantstereo/launch");
    assert!(!std::fs::symlink_metadata(&launch)
        .unwrap()
        .file_type()
        .is_symlink());

    let found = json_output(Command::new(python()).args(["-c", AMENT_CHECK]).env(
        "AMENT_PREFIX_PATH",
        format!("{}:/opt/ros/absent", prefix.display()),
    ));
    let p = prefix.display().to_string();
    assert_eq!(found["prefix"], p);
    assert_eq!(found["share"], format!("{p}/share/plantstereo"));
    assert_eq!(found["resource_prefix"], p);
    assert_eq!(found["listed"], p);
    assert_eq!(
        found["executables"],
        serde_json::json!([
            "bag",
            "cloud",
            "eval",
            "launch",
            "register",
            "rerun_node",
            "sim",
            "stereo",
            "topic"
        ])
    );
    assert_eq!(
        (found["format"].as_str(), found["name"].as_str()),
        (Some("3"), Some("plantstereo"))
    );
    assert_eq!(found["version"], env!("CARGO_PKG_VERSION"));
    assert!(found["exec_depend"]
        .as_array()
        .unwrap()
        .iter()
        .any(|d| d == "stereo_msgs"));
    assert_eq!(
        found["launch"],
        serde_json::json!([
            "demo.launch.yaml",
            "nodes.launch.yaml",
            "replay.launch.yaml",
            "robot.launch.yaml"
        ])
    );
    assert_eq!(
        found["config"],
        serde_json::json!(["board_scene.yaml", "demo_scene.yaml", "nodes.yaml"])
    );

    // The setup file puts the prefix on AMENT_PREFIX_PATH and bin/ on PATH, once however often sourced.
    let env = Command::new("sh")
        .arg("-c")
        .arg(format!(
            ". {p}/setup.sh; . {p}/local_setup.sh; echo \"$AMENT_PREFIX_PATH\"; command -v launch"
        ))
        .env("AMENT_PREFIX_PATH", "/opt/ros/jazzy")
        .output()
        .unwrap();
    let lines: Vec<String> = String::from_utf8_lossy(&env.stdout)
        .lines()
        .map(str::to_owned)
        .collect();
    assert_eq!(lines, [format!("{p}:/opt/ros/jazzy"), format!("{p}/bin/launch")]);

    // The installed launch files find the install by themselves: every program and config path in it,
    // with AMENT_PREFIX_PATH unset (the launcher knows its own prefix) and with it set.
    let demo = prefix.join("share/plantstereo/launch/demo.launch.yaml");
    for ament in [None, Some(p.as_str())] {
        let mut print = Command::new(&launch);
        print.arg(&demo).arg("--print").env_remove("AMENT_PREFIX_PATH");
        if let Some(a) = ament {
            print.env("AMENT_PREFIX_PATH", a);
        }
        let out = print.output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 6, "{text}");
        for node in ["register", "stereo", "cloud", "eval", "rerun_node", "sim"] {
            assert!(
                lines
                    .iter()
                    .any(|l| l.starts_with(&format!("{node}: {p}/lib/plantstereo/{node} "))),
                "{node}: {text}"
            );
        }
        assert!(
            text.contains(&format!("--params-file {p}/share/plantstereo/config/nodes.yaml")),
            "{text}"
        );
        assert!(
            text.contains(&format!("--scene {p}/share/plantstereo/config/demo_scene.yaml")),
            "{text}"
        );
        assert!(
            !text.contains(&workspace().display().to_string()),
            "the checkout leaked in: {text}"
        );
    }

    // And it runs the demo: a few paced frames through every node into a recording with clouds.
    let out_dir = dir.join("out");
    let run = loopback(&launch, 88)
        .arg(&demo)
        .arg(format!("out:={}", out_dir.display()))
        .args(["frames:=6", "rate:=2", "pace:=/plantstereo/stereo/disparity"])
        .env("NO_COLOR", "1")
        .env_remove("AMENT_PREFIX_PATH")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    let entities = json_output(
        Command::new(bin("rerun_node"))
            .arg("inspect")
            .arg(out_dir.join("demo.rrd")),
    );
    let rows = |entity: &str| entities[entity]["rows"].as_u64().unwrap_or(0);
    assert!(rows("/disparity/stereo") >= 4, "{entities}\n{stderr}");
    assert!(rows("/disparity/registered") >= 1, "{entities}\n{stderr}");
    let clouds = entities["/world/cloud/rgb"]["points"]
        .as_array()
        .map_or(0, Vec::len);
    assert!(
        clouds >= 1,
        "no cloud in the installed demo's recording: {entities}\n{stderr}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}
