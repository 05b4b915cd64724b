//! Our messages as a ROS 2 user links against them: `scripts/install PREFIX` builds the interface
//! package (msgs/ros/plantstereo_msgs: rosidl_generate_interfaces under ament_cmake, as colcon builds it)
//! with the ROS 2 it finds, here PyPI's Jazzy rosidl and ament_cmake wheels in the .venv (an ament
//! prefix); rclpy, after `. PREFIX/setup.sh`, imports the generated Python messages and subscribes to
//! `PlantTraits`, `RegistrationCheck` and `EvalMetrics` from the demo chain (with the registration check
//! on), and every field of every message it received equals what our nodes published, recorded beside it
//! by `bag record` and decoded by our own types.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use plantstereo_bag::BagReader;
use plantstereo_e2e::{
    bin, heavy_dds_test, json_lines, loopback, python, record_topics, scratch_dir, stop_recorder, workspace,
};
use plantstereo_msgs::plantstereo::{EvalMetrics, PlantTraits, RegistrationCheck};
use serde_json::Value;

const TRAITS: &str = "/plantstereo/traits";
const CHECK: &str = "/plantstereo/registered/check";
const METRICS: &str = "/plantstereo/eval/metrics";

/// JSON values equal field for field; numbers to the last bit but one (JSON text of a double read back).
fn same(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| same(v, w)))
        }
        (Value::Array(x), Value::Array(y)) => x.len() == y.len() && x.iter().zip(y).all(|(v, w)| same(v, w)),
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            x == y || (x - y).abs() <= 2.0 * f64::EPSILON * x.abs().max(y.abs())
        }
        _ => a == b,
    }
}

/// Our recorded messages of `topic` as JSON (serde field names are the .msg names).
fn recorded<M: plantstereo_msgs::RosMessage + serde::Serialize>(bag: &BagReader, topic: &str) -> Vec<Value> {
    bag.decoded::<M>(topic)
        .unwrap()
        .into_iter()
        .map(|(_, m)| serde_json::to_value(m).unwrap())
        .collect()
}

/// Every message type we define or speak has the RIHS01 hash rosidl computes for it: the one in its
/// package's type description (`share/<pkg>/msg/<Name>.json`), from PyPI's Jazzy wheels for ROS's own
/// packages and from the build above for ours; for a package PyPI has no wheel of (tf2_msgs), what
/// rosidl's own `rosidl hash` computes from the .msg text, its dependencies from the wheels.
fn type_hashes_are_rosidls(prefix: &Path, venv: &Path, scratch: &Path) {
    for def in plantstereo_msgs::all_definitions() {
        let root = if def.package() == "plantstereo_msgs" {
            prefix
        } else {
            venv
        };
        let mut file = root.join(format!("share/{}/msg/{}.json", def.package(), def.name()));
        if !file.exists() {
            file = rosidl_hash(def, venv, scratch);
        }
        let text = std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let description: Value = serde_json::from_str(&text).unwrap();
        let rosidl = description["type_hashes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|h| h["type_name"] == def.type_name)
            .unwrap_or_else(|| panic!("{}: no hash of {}", file.display(), def.type_name));
        let ours = plantstereo_msgs::type_hash::type_hash(def).unwrap();
        assert_eq!(ours, rosidl["hash_string"].as_str().unwrap(), "{}", def.type_name);
        eprintln!("{}: {ours} (rosidl's, {})", def.type_name, file.display());
    }
}

/// `rosidl hash` of a definition's .msg text: the type description JSON it writes.
fn rosidl_hash(def: &plantstereo_msgs::MsgDef, venv: &Path, scratch: &Path) -> PathBuf {
    let pkg = scratch.join(format!("hash-{}", def.package()));
    std::fs::create_dir_all(pkg.join("msg")).unwrap();
    std::fs::write(pkg.join(format!("msg/{}.msg", def.name())), def.text).unwrap();
    let mut cmd = Command::new(venv.join("bin/rosidl"));
    cmd.args(["hash", "-o"])
        .arg(pkg.join("out"))
        .env("AMENT_PREFIX_PATH", venv);
    for dep in ["builtin_interfaces", "std_msgs", "geometry_msgs"] {
        cmd.arg("-I").arg(venv.join("share").join(dep));
    }
    let out = cmd
        .arg(def.package())
        .arg(format!("{}:msg/{}.msg", pkg.display(), def.name()))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "rosidl hash {}: {}",
        def.type_name,
        String::from_utf8_lossy(&out.stderr)
    );
    let found = walk(&pkg.join("out"))
        .into_iter()
        .find(|p| p.ends_with(format!("{}.json", def.name())));
    found.unwrap_or_else(|| panic!("rosidl hash wrote no {}.json", def.name()))
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let path = entry.path();
        if path.is_dir() {
            out.extend(walk(&path));
        } else {
            out.push(path);
        }
    }
    out
}

#[test]
fn rclpy_receives_our_messages_field_for_field_from_the_installed_interface_package() {
    let _serial = heavy_dds_test();
    let dir = scratch_dir("interface-package");
    let prefix = dir.join("install");
    let venv = workspace().join(".venv");
    let path = format!(
        "{}:{}",
        venv.join("bin").display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let install = Command::new(workspace().join("scripts/install"))
        .arg(&prefix)
        .arg("--no-build")
        .env("PATH", &path)
        .env("AMENT_PREFIX_PATH", &venv)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&install.stdout);
    assert!(
        install.status.success() && said.contains("plantstereo_msgs built"),
        "{said}{}",
        String::from_utf8_lossy(&install.stderr)
    );
    let share = prefix.join("share/plantstereo_msgs");
    for name in ["PlantTraits", "EvalMetrics", "RegistrationCheck"] {
        assert!(
            share.join(format!("msg/{name}.msg")).is_file(),
            "{name}.msg installed"
        );
    }
    type_hashes_are_rosidls(&prefix, &venv, &dir);

    let domain = 83;
    let reader_cmd = format!(
        ". '{}/setup.sh' && exec '{}' '{}' --traits 3 --checks 1 --timeout 150",
        prefix.display(),
        python().display(),
        workspace().join("tests/python/interface_reader.py").display()
    );
    let mut reader = loopback("sh", domain)
        .args(["-c", &reader_cmd])
        .env("AMENT_PREFIX_PATH", &venv)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = BufReader::new(reader.stdout.take().unwrap());
    let mut first = String::new();
    stdout.read_line(&mut first).unwrap();
    assert!(first.contains("ready"), "rclpy reader: {first}");
    let rec = dir.join("ours");
    let recorder = record_topics(domain, &rec, &[TRAITS, CHECK, METRICS]);
    std::thread::sleep(Duration::from_secs(2));
    let demo = loopback(bin("launch"), domain)
        .arg(workspace().join("launch_configs/demo.launch.yaml"))
        .arg(format!("out:={}", dir.join("out").display()))
        .args([
            "frames:=12",
            "rate:=2",
            "pace:=/plantstereo/stereo/disparity",
            "check:=true",
        ])
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    assert!(demo.status.success(), "{}", String::from_utf8_lossy(&demo.stderr));
    let mut rest = Vec::new();
    std::io::Read::read_to_end(&mut stdout, &mut rest).unwrap();
    let status = reader.wait().unwrap();
    std::thread::sleep(Duration::from_secs(1));
    stop_recorder(recorder);
    let mut err = String::new();
    std::io::Read::read_to_string(&mut reader.stderr.take().unwrap(), &mut err).unwrap();
    assert!(status.success(), "rclpy reader: {err}");
    let lines = json_lines(&rest);

    let bag = BagReader::open(&rec).unwrap();
    let ours = [
        (TRAITS, recorded::<PlantTraits>(&bag, TRAITS)),
        (CHECK, recorded::<RegistrationCheck>(&bag, CHECK)),
        (METRICS, recorded::<EvalMetrics>(&bag, METRICS)),
    ];
    for (topic, published) in &ours {
        let got: Vec<&Value> = lines
            .iter()
            .filter(|l| l["topic"] == *topic)
            .map(|l| &l["msg"])
            .collect();
        eprintln!(
            "{topic}: rclpy received {}, we published {}",
            got.len(),
            published.len()
        );
        let least = if *topic == TRAITS { 3 } else { 1 };
        assert!(got.len() >= least, "{topic}: {got:?}\n{err}");
        for m in &got {
            let twin = published.iter().find(|p| p["header"] == m["header"]);
            let twin = twin.unwrap_or_else(|| panic!("{topic}: rclpy's {m} was not published"));
            assert!(same(m, twin), "{topic}: rclpy read\n{m}\nwe published\n{twin}");
        }
    }
    // The check measured (the demo's calibration is the true one): its fields carry real values.
    let check = lines.iter().find(|l| l["topic"] == CHECK).unwrap();
    assert_eq!(check["msg"]["measured"], true, "{check}");
    std::fs::remove_dir_all(dir).unwrap();
}

/// colcon, as in a user's workspace: `colcon build` over `msgs/ros` finds the package by its package.xml
/// and builds it with the ROS 2 on AMENT_PREFIX_PATH; after `. install/local_setup.sh` rclpy's Python
/// imports the messages with the fields of our definitions, in their order.
#[test]
fn colcon_builds_the_interface_package_in_a_workspace() {
    let _serial = heavy_dds_test();
    let dir = scratch_dir("interface-colcon");
    let venv = workspace().join(".venv");
    let path = format!(
        "{}:{}",
        venv.join("bin").display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let built = Command::new(venv.join("bin/colcon"))
        .current_dir(&dir)
        .arg("build")
        .arg("--base-paths")
        .arg(workspace().join("msgs/ros"))
        .args(["--cmake-args", "-DBUILD_TESTING=OFF"])
        .arg(format!("-DPython3_EXECUTABLE={}", python().display()))
        .env("PATH", &path)
        .env("AMENT_PREFIX_PATH", &venv)
        .env("CMAKE_PREFIX_PATH", &venv)
        .output()
        .unwrap();
    assert!(
        built.status.success(),
        "colcon build: {}{}",
        String::from_utf8_lossy(&built.stdout),
        String::from_utf8_lossy(&built.stderr)
    );
    let fields = Command::new("sh")
        .current_dir(&dir)
        .arg("-c")
        .arg(format!(
            ". install/local_setup.sh && exec '{}' -c 'import json; from plantstereo_msgs import msg; \
             print(json.dumps({{n: list(getattr(msg, n).get_fields_and_field_types()) \
             for n in (\"PlantTraits\", \"EvalMetrics\", \"RegistrationCheck\")}}))'",
            python().display()
        ))
        .env("AMENT_PREFIX_PATH", &venv)
        .output()
        .unwrap();
    assert!(
        fields.status.success(),
        "{}",
        String::from_utf8_lossy(&fields.stderr)
    );
    let fields: Value = serde_json::from_slice(&fields.stdout).unwrap();
    for def in plantstereo_msgs::all_definitions()
        .into_iter()
        .filter(|d| d.package() == "plantstereo_msgs")
    {
        let ours = plantstereo_msgs::type_hash::field_names(def).unwrap();
        assert_eq!(fields[def.name()], serde_json::json!(ours), "{}", def.type_name);
    }
    std::fs::remove_dir_all(dir).unwrap();
}
