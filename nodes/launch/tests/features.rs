//! Every launch feature against the command lines ros2 launch builds for it: scoping (includes, groups,
//! forwarding), namespaces, global parameters and remaps, environment, conditions, argument choices,
//! nested parameters, package lookup, timers, and the errors for malformed files.

use std::os::unix::fs::PermissionsExt as _;
use std::path::{Path, PathBuf};

use plantstereo_launch::{resolve, resolve_all, ProcessSpec};

struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("plantstereo-launch-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.0.join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, text).unwrap();
        p
    }

    /// An ament prefix holding `package` with executables `execs` and share files.
    fn prefix(&self, package: &str, execs: &[&str], share: &[(&str, &str)]) -> PathBuf {
        let prefix = self.0.join("install");
        let marker = prefix
            .join("share/ament_index/resource_index/packages")
            .join(package);
        std::fs::create_dir_all(marker.parent().unwrap()).unwrap();
        std::fs::write(marker, "").unwrap();
        for exec in execs {
            let path = prefix.join("lib").join(package).join(exec);
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(&path, "#!/bin/sh\nexit 0\n").unwrap();
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
        }
        for (name, text) in share {
            let path = prefix.join("share").join(package).join(name);
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(path, text).unwrap();
        }
        prefix
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// `launch:` with a set_env of AMENT_PREFIX_PATH first (the launch's environment, not the test's).
fn with_prefix(prefix: &Path, body: &str) -> String {
    format!(
        "launch:\n- set_env: {{name: AMENT_PREFIX_PATH, value: '{}'}}\n{body}",
        prefix.display()
    )
}

fn args_of<'a>(specs: &'a [ProcessSpec], name: &str) -> &'a [String] {
    &specs
        .iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| panic!("no process {name} in {specs:#?}"))
        .args
}

#[test]
fn node_command_line_in_launch_ros_order() {
    let s = Scratch::new("order");
    let prefix = s.prefix(
        "demo_pkg",
        &["talker"],
        &[("config/p.yaml", "/**:\n  ros__parameters: {a: 1}\n")],
    );
    let file = s.write(
        "order.launch.yaml",
        &with_prefix(
            &prefix,
            "- set_parameter: {name: use_sim_time, value: true}\n- set_remap: {from: /tf, to: tf}\n- node:\n    pkg: demo_pkg\n    exec: talker\n    name: chatter\n    namespace: robot\n    args: --verbose 'two words'\n    ros_args: --log-level debug\n    param:\n    - {name: rate, value: 2.5}\n    - {from: $(find-pkg-share demo_pkg)/config/p.yaml}\n    - name: camera\n      param:\n      - {name: fps, value: 30}\n      - name: roi\n        param: [{name: size, value: [640, 480]}]\n    - {name: label, value: '007', type: str}\n    remap:\n    - {from: chatter, to: /out}\n",
        ),
    );
    let specs = resolve(&file, &[]).unwrap();
    assert_eq!(specs.len(), 1);
    assert_eq!(specs[0].program, prefix.join("lib/demo_pkg/talker"));
    assert_eq!(specs[0].name, "chatter");
    let p = prefix.join("share/demo_pkg/config/p.yaml").display().to_string();
    assert_eq!(
        specs[0].args,
        [
            "--verbose",
            "two words",
            "--ros-args",
            "--log-level",
            "debug",
            "--ros-args",
            "-r",
            "__node:=chatter",
            "-r",
            "__ns:=/robot",
            "-p",
            "use_sim_time:=true",
            "-p",
            "rate:=2.5",
            "--params-file",
            &p,
            "-p",
            "camera.fps:=30",
            "-p",
            "camera.roi.size:=[640, 480]",
            "-p",
            "label:='007'",
            "-r",
            "/tf:=tf",
            "-r",
            "chatter:=/out",
        ]
    );
    assert!(
        specs[0].command_line().contains("'two words'"),
        "{}",
        specs[0].command_line()
    );
}

#[test]
fn groups_scope_configurations_namespaces_globals_and_environment() {
    let s = Scratch::new("groups");
    let prefix = s.prefix("p", &["n"], &[]);
    let file = s.write(
        "g.launch.yaml",
        &with_prefix(
            &prefix,
            "- arg: {name: robot, default: r1}
- set_env: {name: PLANT, value: tomato}
- group:
  - push-ros-namespace: {namespace: $(var robot)}
  - push_ros_namespace: {namespace: arm}
  - set_remap: {from: a, to: b}
  - set_parameter: {name: x, value: 1}
  - let: {name: robot, value: inner}
  - set_env: {name: PLANT, value: pepper}
  - unset_env: {name: AMENT_PREFIX_PATH_UNUSED}
  - node: {pkg: p, exec: n, name: in_group}
  - node: {pkg: p, exec: n, name: absolute, namespace: /top}
  - node: {pkg: p, exec: n, name: relative, namespace: cam}
- node: {pkg: p, exec: n, name: after_group, namespace: $(var robot)}
- group:
    scoped: 'false'
    children:
    - let: {name: robot, value: leaked}
    - set_env: {name: PLANT, value: leaked_too}
- executable: {cmd: echo $(var robot) $(env PLANT), name: after_unscoped}
- group:
    forwarding: 'false'
    keep: [{name: kept, value: $(var robot)}]
    children:
    - executable: {cmd: echo $(var kept) $(var robot 'not forwarded'), name: forwarded}
",
        ),
    );
    let specs = resolve(&file, &[]).unwrap();
    let grouped = args_of(&specs, "in_group");
    assert_eq!(
        grouped,
        [
            "--ros-args",
            "-r",
            "__node:=in_group",
            "-r",
            "__ns:=/r1/arm",
            "-p",
            "x:=1",
            "-r",
            "a:=b"
        ]
    );
    let g = specs.iter().find(|s| s.name == "in_group").unwrap();
    assert!(g.env.contains(&("PLANT".into(), "pepper".into())), "{:?}", g.env);
    assert_eq!(g.env_remove, ["AMENT_PREFIX_PATH_UNUSED"]);
    assert_eq!(args_of(&specs, "absolute")[4], "__ns:=/top");
    assert_eq!(args_of(&specs, "relative")[4], "__ns:=/r1/arm/cam");
    // Out of the scoped group: namespace, globals, configurations and environment restored.
    assert_eq!(
        args_of(&specs, "after_group"),
        ["--ros-args", "-r", "__node:=after_group", "-r", "__ns:=/r1"]
    );
    let after = specs.iter().find(|s| s.name == "after_group").unwrap();
    assert!(after.env.contains(&("PLANT".into(), "tomato".into())) && after.env_remove.is_empty());
    assert_eq!(args_of(&specs, "after_unscoped"), ["leaked", "leaked_too"]);
    // A substitution's result is one word (launch's _parse_cmdline), literal text is split.
    assert_eq!(args_of(&specs, "forwarded"), ["leaked", "not forwarded"]);
}

#[test]
fn includes_see_and_leak_configurations_and_need_their_required_args() {
    let s = Scratch::new("include");
    let prefix = s.prefix(
        "lib_pkg",
        &[],
        &[
            (
                "launch/inner.launch.yaml",
                "launch:\n- arg: {name: speed}\n- arg: {name: colour, default: green}\n- let: {name: from_inner, value: '$(var outer_only)-$(var speed)'}\n- executable: {cmd: echo $(var speed) $(var colour) $(var outer_only), name: inner}\n",
            ),
            ("launch/needs.launch.yaml", "launch:\n- arg: {name: outer_only}\n"),
        ],
    );
    let file = s.write(
        "top.launch.yaml",
        &with_prefix(
            &prefix,
            "- arg: {name: outer_only, default: seen}
- arg: {name: colour, default: red}
- include:
    file: $(find-pkg-share lib_pkg)/launch/inner.launch.yaml
    arg: [{name: speed, value: '3'}]
- executable: {cmd: echo $(var from_inner) $(var speed), name: outer}
",
        ),
    );
    let specs = resolve(&file, &[]).unwrap();
    // The include sees the including file's colour (an arg keeps a value already set) and outer_only.
    assert_eq!(args_of(&specs, "inner"), ["3", "red", "seen"]);
    // What the include set stays set after it, as in ros2 launch.
    assert_eq!(args_of(&specs, "outer"), ["seen-3", "3"]);
    // An included file's argument without default must come in the include's own arg list.
    let needs = s.write(
        "needs_top.launch.yaml",
        &with_prefix(
            &prefix,
            "- arg: {name: outer_only, default: x}\n- include: {file: $(find-pkg-share lib_pkg)/launch/needs.launch.yaml}\n",
        ),
    );
    let err = format!("{:#}", resolve(&needs, &[]).unwrap_err());
    assert!(
        err.contains("argument 'outer_only' has no default and was not given"),
        "{err}"
    );
    assert!(
        err.contains("needs.launch.yaml") && err.contains("included from"),
        "{err}"
    );
}

#[test]
fn conditions_choices_and_strict_types() {
    let s = Scratch::new("conditions");
    let file = s.write(
        "c.launch.yaml",
        "launch:
- arg: {name: mode, default: sgm, choice: [{value: sgm}, {value: bm}]}
- arg: {name: on, default: 'True'}
- executable: {cmd: echo yes, name: if_true, if: $(var on)}
- executable: {cmd: echo no, name: unless_true, unless: $(var on)}
- executable: {cmd: echo one, name: if_one, if: '1'}
- executable: {cmd: echo zero, name: unless_zero, unless: '0'}
- group:
    if: $(equals $(var mode) bm)
    children:
    - executable: {cmd: echo bm, name: bm_only}
- let: {name: both, value: $(and $(var on) $(not $(equals $(var mode) bm)))}
- let: {name: two, value: two words}
- executable: {cmd: echo $(var both) $(or false $(var on)) $(eval \"'$(var mode)' * 2\") x$(var two)y 'a b', name: logic}
",
    );
    let names = |specs: &[ProcessSpec]| specs.iter().map(|s| s.name.clone()).collect::<Vec<_>>();
    let specs = resolve(&file, &[]).unwrap();
    assert_eq!(names(&specs), ["if_true", "if_one", "unless_zero", "logic"]);
    assert_eq!(
        args_of(&specs, "logic"),
        ["true", "true", "sgmsgm", "xtwo wordsy", "a b"]
    );
    let specs = resolve(
        &file,
        &[("mode".into(), "bm".into()), ("on".into(), "false".into())],
    )
    .unwrap();
    assert_eq!(
        names(&specs),
        ["unless_true", "if_one", "unless_zero", "bm_only", "logic"]
    );
    let err = format!(
        "{:#}",
        resolve(&file, &[("mode".into(), "gwcnet".into())]).unwrap_err()
    );
    assert!(
        err.contains("argument 'mode': 'gwcnet' is not one of the choices [sgm, bm]"),
        "{err}"
    );
    let err = format!(
        "{:#}",
        resolve(&file, &[("on".into(), "maybe".into())]).unwrap_err()
    );
    assert!(
        err.contains("if: expected true, false, 1 or 0, got 'maybe'"),
        "{err}"
    );
    assert!(err.contains("c.launch.yaml: launch[2] (executable)"), "{err}");

    for (text, message) in [
        (
            "- arg: {name: a, default: 5}",
            "default: ros2 launch reads this attribute as text and rejects an integer: quote it",
        ),
        (
            "- executable: {cmd: 'true', if: true}",
            "if: ros2 launch reads this attribute as text and rejects a boolean",
        ),
        (
            "- executable: {cmd: 'true', respawn: 'true', respawn_delay: 2}",
            "respawn_delay: ros2 launch reads a float and rejects the integer 2",
        ),
        (
            "- executable: {cmd: 'true', if: 'true', unless: 'false'}",
            "an action takes if or unless, not both",
        ),
        (
            "- executable: {cmd: 'true', on_exit: restart}",
            "on_exit: 'restart' is not supported",
        ),
        (
            "- let: {name: x, value: $(bogus 1)}",
            "unknown substitution $(bogus)",
        ),
        (
            "- executable: {cmd: echo $(var nope)}",
            "$(var nope): no argument or let named 'nope'",
        ),
    ] {
        let f = s.write("bad.launch.yaml", &format!("launch:\n{text}\n"));
        let err = format!("{:#}", resolve(&f, &[]).unwrap_err());
        assert!(
            err.contains(message) && err.contains("bad.launch.yaml: launch[0]"),
            "{text}: {err}"
        );
    }
}

#[test]
fn malformed_files_name_file_line_and_key() {
    let s = Scratch::new("malformed");
    for (text, line, key) in [
        (
            "launch:\n- node:\n    pkg: p\n    exec: stereo\n    parm: []\n",
            "line 5",
            "unknown field `parm`",
        ),
        (
            "launch:\n- arg: {name: a}\n- composable_node_container: {name: c}\n",
            "line 3",
            "unknown field `composable_node_container`",
        ),
        (
            "launch:\n- group:\n    scopd: 'true'\n    children: []\n",
            "line 3",
            "unknown field `scopd`",
        ),
        (
            "launch:\n- group:\n  - node: {pkg: p, exec: e, nmae: x}\n",
            "line 3",
            "unknown field `nmae`",
        ),
        (
            "launch:\n- arg: {name: a, choices: [a, b]}\n",
            "line 2",
            "unknown field `choices`",
        ),
        // serde_yaml gives no position for the document's own keys: the file and key still come.
        ("lunch: []\n", "", "unknown field `lunch`"),
    ] {
        let f = s.write("m.launch.yaml", text);
        let err = format!("{:#}", resolve(&f, &[]).unwrap_err());
        assert!(
            err.contains("m.launch.yaml") && err.contains(line) && err.contains(key),
            "{text}: {err}"
        );
    }
    let two = s.write(
        "two.launch.yaml",
        "launch:\n- {arg: {name: a, default: '1'}, let: {name: b, value: '2'}}\n",
    );
    let err = format!("{:#}", resolve(&two, &[]).unwrap_err());
    assert!(
        err.contains("two.launch.yaml: launch[0]: an entry holds exactly one action (found 2)"),
        "{err}"
    );
    let cycle = s.write("cycle.launch.yaml", "launch:\n- include: {file: $(filename)}\n");
    let err = format!("{:#}", resolve(&cycle, &[]).unwrap_err());
    assert!(
        err.contains("includes nest more than 32 deep (a cycle?)"),
        "{err}"
    );
    let missing = format!("{:#}", resolve(&s.0.join("none.launch.yaml"), &[]).unwrap_err());
    assert!(missing.contains("cannot read launch file"), "{missing}");
    let args = s.write("args.launch.yaml", "launch:\n- arg: {name: a, default: '1'}\n");
    let err = format!("{:#}", resolve(&args, &[("b".into(), "2".into())]).unwrap_err());
    assert!(err.contains("no argument named 'b' (it declares: a)"), "{err}");
}

#[test]
fn packages_timers_anon_and_logs() {
    let s = Scratch::new("packages");
    let prefix = s.prefix("tools_pkg", &["worker"], &[("data/note.txt", "from the share")]);
    let file = s.write(
        "p.launch.yaml",
        &with_prefix(
            &prefix,
            "- node: {pkg: tools_pkg, exec: worker, name: $(anon worker)}
- node: {pkg: tools_pkg, exec: worker, name: $(anon worker), namespace: second}
- timer:
    period: 2.5
    children:
    - executable: {cmd: $(find-pkg-prefix tools_pkg)/lib/tools_pkg/worker --late, name: late}
    - timer:
        period: '1.0'
        children:
        - executable: {cmd: echo later, name: later}
- executable: {cmd: echo $(exec-in-pkg worker tools_pkg), name: found}
- log: {message: '$(file-content $(find-pkg-share tools_pkg)/data/note.txt)'}
- node: {pkg: tools_pkg, exec: missing_exec}
",
        ),
    );
    let err = format!("{:#}", resolve(&file, &[]).unwrap_err());
    assert!(
        err.contains("node tools_pkg/missing_exec") && err.contains("lib/tools_pkg/missing_exec"),
        "{err}"
    );
    let text = std::fs::read_to_string(&file)
        .unwrap()
        .replace("- node: {pkg: tools_pkg, exec: missing_exec}\n", "");
    std::fs::write(&file, text).unwrap();
    let resolved = resolve_all(&file, &[]).unwrap();
    let specs = &resolved.processes;
    // The same anonymous name within one launch.
    assert_eq!(specs[0].name, specs[1].name);
    assert!(specs[0].name.starts_with("worker_"), "{}", specs[0].name);
    assert_eq!(specs[2].name, "late");
    assert_eq!(specs[2].program, prefix.join("lib/tools_pkg/worker"));
    assert_eq!((specs[2].delay, specs[3].delay, specs[0].delay), (2.5, 3.5, 0.0));
    assert!(
        specs[3].command_line().starts_with("sleep 3.5 && "),
        "{}",
        specs[3].command_line()
    );
    assert_eq!(
        args_of(specs, "found"),
        [prefix.join("lib/tools_pkg/worker").display().to_string()]
    );
    assert_eq!(resolved.logs, ["from the share"]);
    let unknown = s.write(
        "u.launch.yaml",
        "launch:\n- executable: {cmd: echo $(find-pkg-share no_such_pkg)}\n",
    );
    let err = format!("{:#}", resolve(&unknown, &[]).unwrap_err());
    assert!(err.contains("package 'no_such_pkg' not found"), "{err}");
}

#[test]
fn executables_shell_prefix_cwd_and_env() {
    let s = Scratch::new("exec");
    let file = s.write(
        "e.launch.yaml",
        "launch:
- executable:
    cmd: echo a
    args: b c
    name: plain
    cwd: /tmp
    env: [{name: K, value: v}]
    respawn: 'true'
    respawn_delay: 0.5
- executable: {cmd: 'echo $HOME | tr a-z A-Z', shell: true, name: shelled}
- executable: {cmd: echo x, launch-prefix: 'nice -n 5', name: prefixed, on_exit: shutdown}
",
    );
    let specs = resolve(&file, &[]).unwrap();
    assert_eq!(specs[0].args, ["a", "b", "c"]);
    assert_eq!(specs[0].cwd.as_deref(), Some(Path::new("/tmp")));
    assert!(specs[0].respawn && specs[0].respawn_delay == 0.5 && !specs[0].required);
    assert_eq!(specs[0].command_line(), "cd /tmp && K=v echo a b c");
    assert_eq!(specs[1].program, Path::new("/bin/sh"));
    assert_eq!(specs[1].args, ["-c", "echo $HOME | tr a-z A-Z"]);
    assert_eq!(specs[2].program, Path::new("nice"));
    assert_eq!(specs[2].args, ["-n", "5", "echo", "x"]);
    assert!(specs[2].required);
}
