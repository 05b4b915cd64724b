//! The ROS 2 YAML launch format, parsed with serde (errors name the line and the key) and resolved into
//! the processes to start: substitutions evaluated, includes expanded, node parameters and remappings
//! turned into `--ros-args`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LaunchFile {
    launch: Vec<Entry>,
}

/// One `- key: {...}` item of the `launch:` list (a struct, so that serde reports unknown keys with
/// their line; exactly one field is set).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    arg: Option<ArgDecl>,
    #[serde(rename = "let")]
    let_: Option<LetDecl>,
    node: Option<NodeDecl>,
    executable: Option<ExecutableDecl>,
    include: Option<IncludeDecl>,
}

#[derive(Debug)]
enum Action {
    Arg(ArgDecl),
    Let(LetDecl),
    Node(NodeDecl),
    Executable(ExecutableDecl),
    Include(IncludeDecl),
}

impl Entry {
    fn action(self, at: &str) -> anyhow::Result<Action> {
        let mut found = Vec::new();
        if let Some(a) = self.arg {
            found.push(Action::Arg(a));
        }
        if let Some(a) = self.let_ {
            found.push(Action::Let(a));
        }
        if let Some(a) = self.node {
            found.push(Action::Node(a));
        }
        if let Some(a) = self.executable {
            found.push(Action::Executable(a));
        }
        if let Some(a) = self.include {
            found.push(Action::Include(a));
        }
        anyhow::ensure!(
            found.len() == 1,
            "{at}: expected exactly one of arg, let, node, executable, include"
        );
        Ok(found.pop().expect("one"))
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArgDecl {
    name: String,
    default: Option<serde_yaml::Value>,
    #[allow(dead_code)]
    description: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LetDecl {
    name: String,
    value: serde_yaml::Value,
}

#[derive(Debug, Deserialize)]
#[serde(untagged, deny_unknown_fields)]
enum ParamDecl {
    Value { name: String, value: serde_yaml::Value },
    File { from: String },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RemapDecl {
    from: String,
    to: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EnvDecl {
    name: String,
    value: serde_yaml::Value,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct NodeDecl {
    pkg: String,
    exec: String,
    name: Option<String>,
    namespace: Option<String>,
    #[serde(default)]
    param: Vec<ParamDecl>,
    #[serde(default)]
    remap: Vec<RemapDecl>,
    /// Arguments before `--ros-args`.
    args: Option<String>,
    ros_args: Option<String>,
    #[serde(default)]
    env: Vec<EnvDecl>,
    respawn: Option<serde_yaml::Value>,
    respawn_delay: Option<f64>,
    /// `shutdown`: the whole launch ends when this process does.
    on_exit: Option<String>,
    #[allow(dead_code)]
    output: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ExecutableDecl {
    cmd: String,
    name: Option<String>,
    #[serde(default)]
    env: Vec<EnvDecl>,
    respawn: Option<serde_yaml::Value>,
    respawn_delay: Option<f64>,
    on_exit: Option<String>,
    #[allow(dead_code)]
    output: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct IncludeDecl {
    file: String,
    #[serde(default)]
    arg: Vec<LetDecl>,
}

/// One process to run.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessSpec {
    /// Shown in front of its log lines.
    pub name: String,
    pub program: PathBuf,
    pub args: Vec<String>,
    pub env: Vec<(String, String)>,
    /// Restart it when it exits, after `respawn_delay` seconds.
    pub respawn: bool,
    pub respawn_delay: f64,
    /// `on_exit: shutdown`: its end ends the launch.
    pub required: bool,
}

/// Splits a command line into words as a POSIX shell would, without running one: whitespace separates,
/// 'single' and "double" quotes group (backslash escapes inside double quotes and outside quotes).
pub fn split_command(line: &str) -> anyhow::Result<Vec<String>> {
    let (mut words, mut word, mut in_word) = (Vec::new(), String::new(), false);
    let mut chars = line.chars();
    while let Some(c) = chars.next() {
        match c {
            '\'' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some('\'') => break,
                        Some(c) => word.push(c),
                        None => anyhow::bail!("unterminated ' quote in: {line}"),
                    }
                }
            }
            '"' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some('"') => break,
                        Some('\\') => word.push(
                            chars
                                .next()
                                .ok_or_else(|| anyhow::anyhow!("trailing \\ in: {line}"))?,
                        ),
                        Some(c) => word.push(c),
                        None => anyhow::bail!("unterminated \" quote in: {line}"),
                    }
                }
            }
            '\\' => {
                in_word = true;
                word.push(
                    chars
                        .next()
                        .ok_or_else(|| anyhow::anyhow!("trailing \\ in: {line}"))?,
                );
            }
            c if c.is_whitespace() => {
                if in_word {
                    words.push(std::mem::take(&mut word));
                    in_word = false;
                }
            }
            c => {
                in_word = true;
                word.push(c);
            }
        }
    }
    if in_word {
        words.push(word);
    }
    Ok(words)
}

/// Where executables are looked for: next to the `launch` executable, then PATH.
pub fn find_program(name: &str) -> PathBuf {
    if name.contains('/') {
        return PathBuf::from(name);
    }
    let beside = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(|d| d.join(name)))
        .filter(|p| p.exists());
    beside.unwrap_or_else(|| PathBuf::from(name))
}

struct Scope {
    vars: HashMap<String, String>,
    dir: PathBuf,
    file: PathBuf,
}

impl Scope {
    /// Evaluates `$(var x)`, `$(env X)`, `$(env X default)` and `$(dirname)` in `text`.
    fn substitute(&self, text: &str) -> anyhow::Result<String> {
        let mut out = String::new();
        let mut rest = text;
        while let Some(start) = rest.find("$(") {
            out.push_str(&rest[..start]);
            let end = rest[start..]
                .find(')')
                .map(|e| start + e)
                .with_context(|| format!("{}: unclosed substitution in '{text}'", self.file.display()))?;
            let inner: Vec<&str> = rest[start + 2..end].split_whitespace().collect();
            let value = match inner.as_slice() {
                ["var", name] => self.vars.get(*name).cloned().with_context(|| {
                    format!(
                        "{}: $(var {name}): no argument or let named '{name}'",
                        self.file.display()
                    )
                })?,
                ["env", name] => std::env::var(name).with_context(|| {
                    format!("{}: $(env {name}): the variable is not set", self.file.display())
                })?,
                ["env", name, default @ ..] => std::env::var(name).unwrap_or_else(|_| default.join(" ")),
                ["dirname"] => self.dir.display().to_string(),
                other => anyhow::bail!(
                    "{}: unsupported substitution $({}) (supported: var, env, dirname)",
                    self.file.display(),
                    other.join(" ")
                ),
            };
            out.push_str(&value);
            rest = &rest[end + 1..];
        }
        out.push_str(rest);
        Ok(out)
    }

    fn value(&self, v: &serde_yaml::Value) -> anyhow::Result<String> {
        Ok(match v {
            serde_yaml::Value::String(s) => self.substitute(s)?,
            serde_yaml::Value::Bool(b) => b.to_string(),
            serde_yaml::Value::Number(n) => n.to_string(),
            serde_yaml::Value::Null => String::new(),
            other => self.substitute(serde_yaml::to_string(other)?.trim_end())?,
        })
    }

    fn flag(&self, v: &Option<serde_yaml::Value>, key: &str) -> anyhow::Result<bool> {
        match v {
            None => Ok(false),
            Some(v) => match self.value(v)?.as_str() {
                "true" | "True" => Ok(true),
                "false" | "False" => Ok(false),
                other => anyhow::bail!(
                    "{}: {key}: expected true or false, got '{other}'",
                    self.file.display()
                ),
            },
        }
    }

    fn required(&self, on_exit: &Option<String>) -> anyhow::Result<bool> {
        match on_exit.as_deref() {
            None => Ok(false),
            Some("shutdown") => Ok(true),
            Some(other) => anyhow::bail!(
                "{}: on_exit: '{other}' is not supported (expected shutdown)",
                self.file.display()
            ),
        }
    }
}

/// Resolves a launch file with the given argument values into the processes to run, in file order.
pub fn resolve(path: &Path, args: &[(String, String)]) -> anyhow::Result<Vec<ProcessSpec>> {
    let mut out = Vec::new();
    resolve_into(path, args, &mut out, 0)?;
    Ok(out)
}

fn resolve_into(
    path: &Path,
    given: &[(String, String)],
    out: &mut Vec<ProcessSpec>,
    depth: usize,
) -> anyhow::Result<()> {
    anyhow::ensure!(
        depth < 16,
        "{}: includes nest more than 16 deep (a cycle?)",
        path.display()
    );
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read launch file {}", path.display()))?;
    let file: LaunchFile =
        serde_yaml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let actions = file
        .launch
        .into_iter()
        .enumerate()
        .map(|(i, e)| e.action(&format!("{}: launch[{i}]", path.display())))
        .collect::<anyhow::Result<Vec<Action>>>()?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let dir = std::fs::canonicalize(&dir).unwrap_or(dir);
    let mut cx = Scope {
        vars: HashMap::new(),
        dir,
        file: path.to_owned(),
    };
    let declared: Vec<&str> = actions
        .iter()
        .filter_map(|a| {
            if let Action::Arg(d) = a {
                Some(d.name.as_str())
            } else {
                None
            }
        })
        .collect();
    for (name, _) in given {
        anyhow::ensure!(
            declared.contains(&name.as_str()),
            "{}: no argument named '{name}' (it declares: {})",
            path.display(),
            declared.join(", ")
        );
    }
    for (index, action) in actions.iter().enumerate() {
        let at = || format!("{}: launch[{index}]", path.display());
        match action {
            Action::Arg(d) => {
                let value = match given.iter().rev().find(|(n, _)| *n == d.name) {
                    Some((_, v)) => v.clone(),
                    None => match &d.default {
                        Some(v) => cx.value(v)?,
                        None => anyhow::bail!(
                            "{}: argument '{}' has no default and was not given (name:=value)",
                            at(),
                            d.name
                        ),
                    },
                };
                cx.vars.insert(d.name.clone(), value);
            }
            Action::Let(d) => {
                let value = cx.value(&d.value)?;
                cx.vars.insert(d.name.clone(), value);
            }
            Action::Node(n) => {
                let _ = &n.pkg;
                let exec = cx.substitute(&n.exec)?;
                let name = match &n.name {
                    Some(v) => cx.substitute(v)?,
                    None => exec.clone(),
                };
                let mut args: Vec<String> = match &n.args {
                    Some(a) => split_command(&cx.substitute(a)?).with_context(at)?,
                    None => Vec::new(),
                };
                args.extend(["--ros-args".into(), "-r".into(), format!("__node:={name}")]);
                if let Some(ns) = &n.namespace {
                    args.extend(["-r".into(), format!("__ns:={}", cx.substitute(ns)?)]);
                }
                for p in &n.param {
                    match p {
                        ParamDecl::Value { name, value } => {
                            // `-p name:=` would read as null: an empty string is passed quoted.
                            let text = cx.value(value)?;
                            let text = if text.is_empty() { "''".to_string() } else { text };
                            args.extend(["-p".into(), format!("{name}:={text}")]);
                        }
                        ParamDecl::File { from } => {
                            let file = cx.substitute(from)?;
                            anyhow::ensure!(
                                Path::new(&file).is_file(),
                                "{}: param from '{file}': no such file",
                                at()
                            );
                            args.extend(["--params-file".into(), file]);
                        }
                    }
                }
                for r in &n.remap {
                    args.extend([
                        "-r".into(),
                        format!("{}:={}", cx.substitute(&r.from)?, cx.substitute(&r.to)?),
                    ]);
                }
                if let Some(extra) = &n.ros_args {
                    args.extend(split_command(&cx.substitute(extra)?).with_context(at)?);
                }
                out.push(ProcessSpec {
                    name,
                    program: find_program(&exec),
                    args,
                    env: n
                        .env
                        .iter()
                        .map(|e| Ok((e.name.clone(), cx.value(&e.value)?)))
                        .collect::<anyhow::Result<_>>()?,
                    respawn: cx.flag(&n.respawn, "respawn")?,
                    respawn_delay: n.respawn_delay.unwrap_or(1.0),
                    required: cx.required(&n.on_exit)?,
                });
            }
            Action::Executable(e) => {
                let cmd = cx.substitute(&e.cmd)?;
                let mut words = split_command(&cmd).with_context(at)?.into_iter();
                let program = words
                    .next()
                    .with_context(|| format!("{}: executable: cmd is empty", at()))?;
                let name = match &e.name {
                    Some(n) => cx.substitute(n)?,
                    None => Path::new(&program)
                        .file_name()
                        .map_or(program.clone(), |n| n.to_string_lossy().into_owned()),
                };
                out.push(ProcessSpec {
                    name,
                    program: find_program(&program),
                    args: words.collect(),
                    env: e
                        .env
                        .iter()
                        .map(|v| Ok((v.name.clone(), cx.value(&v.value)?)))
                        .collect::<anyhow::Result<_>>()?,
                    respawn: cx.flag(&e.respawn, "respawn")?,
                    respawn_delay: e.respawn_delay.unwrap_or(1.0),
                    required: cx.required(&e.on_exit)?,
                });
            }
            Action::Include(i) => {
                let file = PathBuf::from(cx.substitute(&i.file)?);
                let file = if file.is_relative() {
                    cx.dir.join(file)
                } else {
                    file
                };
                let args = i
                    .arg
                    .iter()
                    .map(|a| Ok((a.name.clone(), cx.value(&a.value)?)))
                    .collect::<anyhow::Result<Vec<_>>>()?;
                resolve_into(&file, &args, out, depth + 1)
                    .with_context(|| format!("included from {}", at()))?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("plantstereo-launch-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn nodes_args_includes_and_substitutions() {
        let d = scratch("resolve");
        write(&d, "stereo.yaml", "/**:\n  ros__parameters:\n    p1: 216\n");
        write(
            &d,
            "inner.yaml",
            "launch:\n- arg: {name: method}\n- node:\n    pkg: plantstereo\n    exec: stereo\n    name: matcher\n    namespace: /robot\n    param:\n    - {name: method, value: $(var method)}\n    - {name: num_disparities, value: 96}\n    - from: $(dirname)/stereo.yaml\n    remap:\n    - {from: /a, to: /b}\n    respawn: true\n    respawn_delay: 0.5\n",
        );
        let top = write(
            &d,
            "top.yaml",
            "launch:\n- arg: {name: bag, default: /data/run1}\n- let: {name: out, value: $(var bag)/out}\n- executable: {cmd: bag play $(var bag) --rate 2, name: player, on_exit: shutdown}\n- include:\n    file: inner.yaml\n    arg:\n    - {name: method, value: bm}\n- executable: {cmd: echo $(env PLANTSTEREO_LAUNCH_TEST fallback here) $(var out)}\n",
        );
        let specs = resolve(&top, &[("bag".into(), "/tmp/b".into())]).unwrap();
        assert_eq!(specs.len(), 3);
        assert_eq!(specs[0].name, "player");
        assert_eq!(specs[0].args, ["play", "/tmp/b", "--rate", "2"]);
        assert!(specs[0].required && !specs[0].respawn);
        let n = &specs[1];
        assert_eq!(n.name, "matcher");
        let dir = std::fs::canonicalize(&d).unwrap();
        assert_eq!(
            n.args,
            [
                "--ros-args",
                "-r",
                "__node:=matcher",
                "-r",
                "__ns:=/robot",
                "-p",
                "method:=bm",
                "-p",
                "num_disparities:=96",
                "--params-file",
                &format!("{}/stereo.yaml", dir.display()),
                "-r",
                "/a:=/b",
            ]
        );
        assert!(n.respawn && n.respawn_delay == 0.5 && !n.required);
        assert_eq!(specs[2].args, ["fallback", "here", "/tmp/b/out"]);
        std::fs::remove_dir_all(d).unwrap();
    }

    #[test]
    fn commands_split_like_a_shell() {
        let words = split_command(r#"sh -c 'echo a b; exit 3' "x \"y\"" z\ w ''"#).unwrap();
        assert_eq!(words, ["sh", "-c", "echo a b; exit 3", "x \"y\"", "z w", ""]);
        assert!(split_command("echo 'open")
            .unwrap_err()
            .to_string()
            .contains("unterminated ' quote"));
    }

    #[test]
    fn malformed_files_name_line_and_key() {
        let d = scratch("errors");
        let bad = write(
            &d,
            "bad.yaml",
            "launch:\n- node:\n    pkg: p\n    exec: stereo\n    parm: []\n",
        );
        let err = resolve(&bad, &[]).unwrap_err().to_string();
        assert!(
            err.contains("bad.yaml") && err.contains("unknown field `parm`") && err.contains("line"),
            "{err}"
        );
        let var = write(&d, "var.yaml", "launch:\n- executable: {cmd: echo $(var nope)}\n");
        let err = resolve(&var, &[]).unwrap_err().to_string();
        assert!(
            err.contains("$(var nope): no argument or let named 'nope'"),
            "{err}"
        );
        let arg = write(&d, "arg.yaml", "launch:\n- arg: {name: a, default: 1}\n");
        let err = resolve(&arg, &[("b".into(), "2".into())])
            .unwrap_err()
            .to_string();
        assert!(err.contains("no argument named 'b' (it declares: a)"), "{err}");
        let exit = write(
            &d,
            "exit.yaml",
            "launch:\n- executable: {cmd: true, on_exit: restart}\n",
        );
        assert!(resolve(&exit, &[])
            .unwrap_err()
            .to_string()
            .contains("on_exit: 'restart' is not supported"));
        assert!(resolve(&d.join("missing.yaml"), &[])
            .unwrap_err()
            .to_string()
            .contains("cannot read launch file"));
        std::fs::remove_dir_all(d).unwrap();
    }
}
