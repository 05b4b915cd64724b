//! Resolves a launch file into the processes `ros2 launch` would start, with its scoping rules:
//! configurations flow into includes (and out of them), `group` scopes them (`scoped`, default true;
//! `forwarding: false` with `keep`), `push-ros-namespace` prefixes relative node namespaces, and
//! `set_parameter` / `set_remap` / `set_env` / `unset_env` apply to the nodes and processes after them.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use serde_yaml::Value;

use crate::ament;
use crate::file::{
    self, Action, ArgDecl, Condition, Entry, ExecutableDecl, NodeDecl, ParamDecl, ProcessAttrs,
};
use crate::substitution::{self, parse_bool, Scope};

/// One process to run.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessSpec {
    /// Shown in front of its log lines.
    pub name: String,
    pub program: PathBuf,
    pub args: Vec<String>,
    /// Set in its environment (over the launch's own).
    pub env: Vec<(String, String)>,
    /// Removed from its environment (`unset_env`).
    pub env_remove: Vec<String>,
    pub cwd: Option<PathBuf>,
    /// Seconds after the launch starts (`timer` periods, summed when nested).
    pub delay: f64,
    /// Restart it when it exits, after `respawn_delay` seconds.
    pub respawn: bool,
    pub respawn_delay: f64,
    /// `on_exit: shutdown`: its end ends the launch.
    pub required: bool,
}

impl ProcessSpec {
    /// The command line as a shell would run it: `cd DIR &&`, `env -u NAME`, `NAME=value`, program, args.
    pub fn command_line(&self) -> String {
        let mut words = Vec::new();
        if self.delay > 0.0 {
            words.extend(["sleep".to_owned(), self.delay.to_string(), "&&".to_owned()]);
        }
        if let Some(cwd) = &self.cwd {
            words.extend([
                "cd".to_owned(),
                quote(&cwd.display().to_string()),
                "&&".to_owned(),
            ]);
        }
        if !self.env_remove.is_empty() {
            words.push("env".into());
            for name in &self.env_remove {
                words.extend(["-u".to_owned(), quote(name)]);
            }
        }
        for (k, v) in &self.env {
            words.push(format!("{k}={}", quote(v)));
        }
        words.push(quote(&self.program.display().to_string()));
        words.extend(self.args.iter().map(|a| quote(a)));
        words.join(" ")
    }
}

/// Single-quotes a word for a POSIX shell when it needs it.
pub fn quote(word: &str) -> String {
    let plain = !word.is_empty()
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-./:=@%+,^".contains(c));
    if plain {
        word.to_owned()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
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

/// What a scope carries (`LaunchContext`'s launch configurations, environment and the launch_ros
/// globals), copied for a scoped group and restored after it.
#[derive(Debug, Clone, Default)]
struct Frame {
    configurations: BTreeMap<String, String>,
    /// `push-ros-namespace` so far (launch_ros's `ros_namespace` configuration).
    ros_namespace: Option<String>,
    /// `set_parameter`: `name:=value` for every later node.
    global_params: Vec<(String, String)>,
    /// `set_remap`: `from:=to` for every later node.
    global_remaps: Vec<(String, String)>,
    /// `set_env` (Some) and `unset_env` (None) over the launch's own environment.
    env: BTreeMap<String, Option<String>>,
    /// Seconds of enclosing `timer`s.
    delay: f64,
}

/// One launch: the processes found so far and what is shared by every file of it.
struct Launch {
    out: Vec<ProcessSpec>,
    /// Every `arg` name seen, for checking the command line's.
    declared: BTreeSet<String>,
    anon: HashMap<String, String>,
    base_env: HashMap<String, String>,
    logs: Vec<String>,
    /// Includes open right now (a cycle stops at 32).
    depth: usize,
}

/// The view substitutions have while one action of one file resolves.
struct Here<'a> {
    launch: &'a mut Launch,
    frame: &'a Frame,
    file: &'a Path,
}

impl Here<'_> {
    fn env_var(&self, name: &str) -> Option<String> {
        match self.frame.env.get(name) {
            Some(v) => v.clone(),
            None => self.launch.base_env.get(name).cloned(),
        }
    }
}

impl Scope for Here<'_> {
    fn configuration(&self, name: &str) -> Option<String> {
        self.frame.configurations.get(name).cloned()
    }
    fn env(&self, name: &str) -> Option<String> {
        self.env_var(name)
    }
    fn package_prefix(&self, package: &str) -> anyhow::Result<PathBuf> {
        ament::package_prefix(package, self.env_var("AMENT_PREFIX_PATH").as_deref())
    }
    fn current_file(&self) -> PathBuf {
        self.file.to_owned()
    }
    fn env_overrides(&self) -> Vec<(String, Option<String>)> {
        self.frame
            .env
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect()
    }
    fn anon(&mut self, name: &str) -> String {
        let next = self.launch.anon.len();
        self.launch
            .anon
            .entry(name.to_owned())
            .or_insert_with(|| {
                // launch's `anon_name`: the name, host and pid made unique (legal in a node name).
                let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
                let raw = format!("{name}_{}_{}_{next}", host.trim(), std::process::id());
                raw.chars()
                    .map(|c| {
                        if c.is_ascii_alphanumeric() || c == '_' {
                            c
                        } else {
                            '_'
                        }
                    })
                    .collect()
            })
            .clone()
    }
}

/// What resolving gives: the processes in file order and the `log` messages.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    pub processes: Vec<ProcessSpec>,
    pub logs: Vec<String>,
}

/// Resolves a launch file with the given `name:=value` arguments into the processes to run.
pub fn resolve(path: &Path, args: &[(String, String)]) -> anyhow::Result<Vec<ProcessSpec>> {
    Ok(resolve_all(path, args)?.processes)
}

/// [`resolve`], with the `log` actions' messages.
pub fn resolve_all(path: &Path, args: &[(String, String)]) -> anyhow::Result<Resolved> {
    let mut launch = Launch {
        out: Vec::new(),
        declared: BTreeSet::new(),
        anon: HashMap::new(),
        base_env: std::env::vars().collect(),
        logs: Vec::new(),
        depth: 0,
    };
    let mut frame = Frame::default();
    for (name, value) in args {
        frame.configurations.insert(name.clone(), value.clone());
    }
    include_file(&mut launch, &mut frame, path, args)?;
    let unknown: Vec<&str> = args
        .iter()
        .map(|(n, _)| n.as_str())
        .filter(|n| !launch.declared.contains(*n))
        .collect();
    anyhow::ensure!(
        unknown.is_empty(),
        "{}: no argument named '{}' (it declares: {})",
        path.display(),
        unknown.join("', '"),
        launch.declared.iter().cloned().collect::<Vec<_>>().join(", ")
    );
    Ok(Resolved {
        processes: launch.out,
        logs: launch.logs,
    })
}

/// `IncludeLaunchDescription`: the file's arguments without a default must be among `given`; the
/// file runs in the including scope (what it sets stays set, as in ros2 launch).
fn include_file(
    launch: &mut Launch,
    frame: &mut Frame,
    path: &Path,
    given: &[(String, String)],
) -> anyhow::Result<()> {
    anyhow::ensure!(
        launch.depth < 32,
        "{}: includes nest more than 32 deep (a cycle?)",
        path.display()
    );
    match path.extension().and_then(|e| e.to_str()) {
        Some("py") => anyhow::bail!(
            "{}: Python launch files are not run here (YAML launch files only)",
            path.display()
        ),
        Some("xml" | "launch") => anyhow::bail!(
            "{}: XML launch files are not run here (YAML launch files only)",
            path.display()
        ),
        _ => {}
    }
    let parsed = file::read(path)?;
    let path = std::path::absolute(path).unwrap_or_else(|_| path.to_owned());
    for (i, entry) in parsed.launch.iter().enumerate() {
        if let Some(ArgDecl {
            name,
            default: None,
            if_: None,
            unless: None,
            ..
        }) = &entry.arg
        {
            anyhow::ensure!(
                given.iter().any(|(n, _)| n == name),
                "{}: launch[{i}]: argument '{name}' has no default and was not given (name:=value; an \
                 included file needs it in the include's own arg list, as in ros2 launch)",
                path.display()
            );
        }
    }
    run_entries(launch, frame, &path, parsed.launch, "launch")
}

fn run_entries(
    launch: &mut Launch,
    frame: &mut Frame,
    path: &Path,
    entries: Vec<Entry>,
    at: &str,
) -> anyhow::Result<()> {
    for (index, entry) in entries.into_iter().enumerate() {
        let location = format!("{at}[{index}]");
        let action = entry.action(&format!("{}: {location}", path.display()))?;
        let here = format!("{}: {location} ({})", path.display(), action.tag());
        run_action(launch, frame, path, action, &location, &here).with_context(|| here.clone())?;
    }
    Ok(())
}

fn text(launch: &mut Launch, frame: &Frame, path: &Path, s: &str) -> anyhow::Result<String> {
    substitution::substitute(
        s,
        &mut Here {
            launch,
            frame,
            file: path,
        },
    )
}

/// A YAML value as launch text: strings substituted, other scalars as YAML writes them.
fn value_text(launch: &mut Launch, frame: &Frame, path: &Path, v: &Value) -> anyhow::Result<String> {
    Ok(match v {
        Value::String(s) => text(launch, frame, path, s)?,
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => n.to_string(),
        Value::Null => String::new(),
        other => text(launch, frame, path, serde_yaml::to_string(other)?.trim_end())?,
    })
}

/// A text attribute: launch_yaml reads it with `get_attr(data_type=str)`, which rejects YAML numbers
/// and booleans (`default: 5`, `if: true` fail in ros2 launch), so they are errors here too.
fn str_attr(launch: &mut Launch, frame: &Frame, path: &Path, v: &Value, key: &str) -> anyhow::Result<String> {
    match v {
        Value::String(s) => text(launch, frame, path, s),
        other => anyhow::bail!(
            "{key}: ros2 launch reads this attribute as text and rejects {}: quote it ('{}')",
            kind(other),
            serde_yaml::to_string(other).unwrap_or_default().trim_end()
        ),
    }
}

/// A boolean attribute (`get_attr(data_type=bool)`): a YAML boolean or text that reads as one.
fn bool_attr(launch: &mut Launch, frame: &Frame, path: &Path, v: &Value, key: &str) -> anyhow::Result<bool> {
    match v {
        Value::Bool(b) => Ok(*b),
        Value::String(s) => parse_bool(&text(launch, frame, path, s)?, key),
        other => anyhow::bail!("{key}: expected a boolean, got {}", kind(other)),
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "an empty value",
        Value::Bool(_) => "a boolean",
        Value::Number(n) if n.is_f64() => "a float",
        Value::Number(_) => "an integer",
        Value::String(_) => "text",
        Value::Sequence(_) => "a list",
        Value::Mapping(_) => "a map",
        Value::Tagged(_) => "a tagged value",
    }
}

/// A parameter value for `-p name:=value`: sequences in YAML flow form, strings substituted.
fn param_text(launch: &mut Launch, frame: &Frame, path: &Path, v: &Value) -> anyhow::Result<String> {
    let text = match v {
        Value::Sequence(items) => {
            let parts = items
                .iter()
                .map(|i| param_text(launch, frame, path, i))
                .collect::<anyhow::Result<Vec<_>>>()?;
            format!("[{}]", parts.join(", "))
        }
        other => value_text(launch, frame, path, other)?,
    };
    // `-p name:=` would read as null: an empty string is passed quoted.
    Ok(if text.is_empty() { "''".into() } else { text })
}

/// `if` / `unless` (`IfCondition`, `UnlessCondition`: true/false/1/0 in any case; not both).
fn holds(launch: &mut Launch, frame: &Frame, path: &Path, c: Condition<'_>) -> anyhow::Result<bool> {
    anyhow::ensure!(
        c.if_.is_none() || c.unless.is_none(),
        "an action takes if or unless, not both"
    );
    if let Some(v) = c.if_ {
        return parse_bool(str_attr(launch, frame, path, v, "if")?.trim(), "if");
    }
    if let Some(v) = c.unless {
        return Ok(!parse_bool(
            str_attr(launch, frame, path, v, "unless")?.trim(),
            "unless",
        )?);
    }
    Ok(true)
}

fn run_action(
    launch: &mut Launch,
    frame: &mut Frame,
    path: &Path,
    action: Action,
    location: &str,
    here: &str,
) -> anyhow::Result<()> {
    if let Action::Arg(d) = &action {
        launch.declared.insert(d.name.clone());
    }
    if !holds(launch, frame, path, action.condition())? {
        return Ok(());
    }
    match action {
        Action::Arg(d) => {
            // DeclareLaunchArgument: a value already set (command line, include, outer file) wins.
            let value = match frame.configurations.get(&d.name) {
                Some(v) => v.clone(),
                None => match &d.default {
                    Some(v) => str_attr(launch, frame, path, v, "default")?,
                    None => anyhow::bail!(
                        "argument '{}' has no default and was not given (name:=value)",
                        d.name
                    ),
                },
            };
            if !d.choice.is_empty() {
                let choices = d
                    .choice
                    .iter()
                    .map(|c| str_attr(launch, frame, path, &c.value, "choice value"))
                    .collect::<anyhow::Result<Vec<_>>>()?;
                anyhow::ensure!(
                    choices.contains(&value),
                    "argument '{}': '{value}' is not one of the choices [{}]",
                    d.name,
                    choices.join(", ")
                );
            }
            frame.configurations.insert(d.name, value);
        }
        Action::Let(d) => {
            let value = str_attr(launch, frame, path, &d.value, "value")?;
            frame.configurations.insert(d.name, value);
        }
        Action::Include(i) => {
            let file = PathBuf::from(text(launch, frame, path, &i.file)?);
            let args = i
                .arg
                .iter()
                .map(|a| {
                    Ok((
                        a.name.clone(),
                        str_attr(launch, frame, path, &a.value, "arg value")?,
                    ))
                })
                .collect::<anyhow::Result<Vec<_>>>()?;
            for (name, value) in &args {
                frame.configurations.insert(name.clone(), value.clone());
            }
            // Relative paths are opened from the working directory, as ros2 launch does.
            launch.depth += 1;
            let included = include_file(launch, frame, &file, &args);
            launch.depth -= 1;
            included.with_context(|| format!("included from {here}"))?;
        }
        Action::Group(g) => {
            let scoped = match &g.scoped {
                Some(v) => bool_attr(launch, frame, path, v, "scoped")?,
                None => true,
            };
            let forwarding = match &g.forwarding {
                Some(v) => bool_attr(launch, frame, path, v, "forwarding")?,
                None => true,
            };
            let mut inner = if scoped { frame.clone() } else { Frame::default() };
            if !forwarding {
                // `GroupAction(forwarding=False)`: nothing flows in but `keep`, the environment reset.
                anyhow::ensure!(scoped, "group: forwarding: false needs scoped: true");
                inner = Frame::default();
            }
            for k in &g.keep {
                let value = str_attr(launch, frame, path, &k.value, "keep value")?;
                inner.configurations.insert(k.name.clone(), value);
            }
            let target = if scoped { &mut inner } else { &mut *frame };
            run_entries(launch, target, path, g.children, &format!("{location}.group"))?;
        }
        Action::PushRosNamespace(p) => {
            let ns = text(launch, frame, path, &p.namespace)?;
            frame.ros_namespace = Some(prefix_namespace(frame.ros_namespace.as_deref(), &ns));
        }
        Action::SetParameter(p) => {
            let value = param_text(launch, frame, path, &p.value)?;
            let name = text(launch, frame, path, &p.name)?;
            frame.global_params.push((name, value));
        }
        Action::SetRemap(r) => {
            let pair = (
                text(launch, frame, path, &r.from)?,
                text(launch, frame, path, &r.to)?,
            );
            frame.global_remaps.push(pair);
        }
        Action::SetEnv(e) => {
            let value = str_attr(launch, frame, path, &e.value, "value")?;
            let name = text(launch, frame, path, &e.name)?;
            frame.env.insert(name, Some(value));
        }
        Action::UnsetEnv(e) => {
            let name = text(launch, frame, path, &e.name)?;
            frame.env.insert(name, None);
        }
        Action::Timer(t) => {
            let period = match &t.period {
                Value::Number(n) => n.as_f64().unwrap_or(f64::NAN),
                other => {
                    let p = value_text(launch, frame, path, other)?;
                    p.parse()
                        .map_err(|_| anyhow::anyhow!("timer: period '{p}' is not a number"))?
                }
            };
            anyhow::ensure!(
                period.is_finite() && period >= 0.0,
                "timer: period must be seconds ≥ 0"
            );
            // TimerAction runs its children in the scope it fires in: only the start moves.
            frame.delay += period;
            let result = run_entries(launch, frame, path, t.children, &format!("{location}.timer"));
            frame.delay -= period;
            result?;
        }
        Action::Log(l) => {
            let message = text(launch, frame, path, &l.message)?;
            launch.logs.push(message);
        }
        Action::Node(n) => {
            let spec = node(launch, frame, path, &n)?;
            launch.out.push(ProcessSpec {
                delay: frame.delay,
                ..spec
            });
        }
        Action::Executable(e) => {
            let spec = executable(launch, frame, path, &e)?;
            launch.out.push(ProcessSpec {
                delay: frame.delay,
                ..spec
            });
        }
    }
    Ok(())
}

/// launch_ros's `prefix_namespace`: an absolute namespace stands, a relative one joins the base.
fn prefix_namespace(base: Option<&str>, ns: &str) -> String {
    let joined = match base {
        _ if ns.starts_with('/') => ns.to_owned(),
        Some(b) if !b.is_empty() && b != "/" => {
            if ns.is_empty() {
                b.to_owned()
            } else {
                format!("{}/{ns}", b.trim_end_matches('/'))
            }
        }
        _ => ns.to_owned(),
    };
    if joined.starts_with('/') {
        joined
    } else {
        format!("/{joined}")
    }
}

/// `respawn`, `respawn_delay`, `on_exit` of a process.
fn flags(
    launch: &mut Launch,
    frame: &Frame,
    path: &Path,
    attrs: ProcessAttrs<'_>,
) -> anyhow::Result<(bool, f64, bool)> {
    let respawn = match attrs.respawn {
        Some(v) => parse_bool(&str_attr(launch, frame, path, v, "respawn")?, "respawn")?,
        None => false,
    };
    let delay = match attrs.respawn_delay {
        Some(Value::Number(n)) if n.is_i64() || n.is_u64() => {
            anyhow::bail!("respawn_delay: ros2 launch reads a float and rejects the integer {n}: write {n}.0")
        }
        Some(v) => {
            let t = value_text(launch, frame, path, v)?;
            t.parse::<f64>()
                .ok()
                .filter(|d| d.is_finite() && *d >= 0.0)
                .with_context(|| format!("respawn_delay: expected seconds, got '{t}'"))?
        }
        None => 0.0,
    };
    let required = match attrs.on_exit {
        None => false,
        Some(v) => match text(launch, frame, path, v)?.as_str() {
            "shutdown" => true,
            other => anyhow::bail!("on_exit: '{other}' is not supported (expected shutdown)"),
        },
    };
    Ok((respawn, delay, required))
}

/// The spec of a process from what `node` and `executable` share: environment, restarts, launch
/// prefix, working directory.
fn process_spec(
    launch: &mut Launch,
    frame: &Frame,
    path: &Path,
    attrs: ProcessAttrs<'_>,
    name: String,
    program: PathBuf,
    args: Vec<String>,
) -> anyhow::Result<ProcessSpec> {
    let (env, env_remove) = env_of(launch, frame, path, attrs.env)?;
    let (respawn, respawn_delay, required) = flags(launch, frame, path, attrs)?;
    let prefix = attrs.launch_prefix.map(str::to_owned);
    let (program, args) = prefixed(launch, frame, path, &prefix, program, args)?;
    let cwd = attrs
        .cwd
        .map(|c| text(launch, frame, path, c).map(PathBuf::from))
        .transpose()?;
    Ok(ProcessSpec {
        name,
        program,
        args,
        env,
        env_remove,
        cwd,
        delay: 0.0,
        respawn,
        respawn_delay,
        required,
    })
}

/// A process's environment over the launch's: variables set, variables removed.
type ProcessEnv = (Vec<(String, String)>, Vec<String>);

fn env_of(
    launch: &mut Launch,
    frame: &Frame,
    path: &Path,
    own: &[file::EnvDecl],
) -> anyhow::Result<ProcessEnv> {
    let mut set: BTreeMap<String, Option<String>> = frame.env.clone();
    for e in own {
        let value = str_attr(launch, frame, path, &e.value, "env value")?;
        set.insert(e.name.clone(), Some(value));
    }
    let remove = set
        .iter()
        .filter(|(_, v)| v.is_none())
        .map(|(k, _)| k.clone())
        .collect();
    let set = set.into_iter().filter_map(|(k, v)| v.map(|v| (k, v))).collect();
    Ok((set, remove))
}

/// A command line as `ExecuteProcess._parse_cmdline` splits it: the literal text shell-split into words,
/// each substitution's result kept whole inside the word it stands in (`--save $(var file)` is two
/// words whatever the file name; `$(var two_words)` stays one).
fn cmdline_words(
    launch: &mut Launch,
    frame: &Frame,
    path: &Path,
    s: &Option<String>,
) -> anyhow::Result<Vec<String>> {
    let Some(s) = s else { return Ok(Vec::new()) };
    let mut words: Vec<Vec<String>> = Vec::new();
    let mut word: Vec<String> = Vec::new();
    let end_word = |word: &mut Vec<String>, words: &mut Vec<Vec<String>>| {
        if !word.is_empty() {
            words.push(std::mem::take(word));
        }
    };
    for part in substitution::parse(s)? {
        match part {
            substitution::Part::Text(t) => {
                let tokens = split_command(&t)?;
                if tokens.is_empty() {
                    end_word(&mut word, &mut words);
                    continue;
                }
                if t.starts_with(char::is_whitespace) {
                    end_word(&mut word, &mut words);
                }
                for (i, token) in tokens.into_iter().enumerate() {
                    if i > 0 {
                        end_word(&mut word, &mut words);
                    }
                    word.push(token);
                }
                if t.ends_with(char::is_whitespace) {
                    end_word(&mut word, &mut words);
                }
            }
            sub => {
                let value = substitution::evaluate(
                    &[sub],
                    &mut Here {
                        launch: &mut *launch,
                        frame,
                        file: path,
                    },
                )?;
                word.push(value);
            }
        }
    }
    end_word(&mut word, &mut words);
    Ok(words.into_iter().map(|w| w.concat()).collect())
}

/// Text substituted first, then shell-split (`launch-prefix`).
fn split_after(
    launch: &mut Launch,
    frame: &Frame,
    path: &Path,
    s: &Option<String>,
) -> anyhow::Result<Vec<String>> {
    match s {
        Some(s) => split_command(&text(launch, frame, path, s)?),
        None => Ok(Vec::new()),
    }
}

/// Flattens node parameters: `-p` for values (nested names joined with dots), `--params-file` for files.
fn params(
    launch: &mut Launch,
    frame: &Frame,
    path: &Path,
    decls: &[ParamDecl],
    prefix: &str,
    out: &mut Vec<String>,
) -> anyhow::Result<()> {
    for p in decls {
        match (&p.name, &p.value, &p.from, &p.param) {
            (Some(name), Some(value), None, None) => {
                let name = format!("{prefix}{}", text(launch, frame, path, name)?);
                let mut value = param_text(launch, frame, path, value)?;
                match p.type_.as_deref() {
                    // `-p` values are YAML: a string is single-quoted so that it stays one.
                    Some("str") => value = format!("'{}'", value.replace('\'', "''")),
                    None | Some("int" | "float" | "bool" | "list_of_str" | "list_of_int"
                        | "list_of_float" | "list_of_bool") => {}
                    Some(other) => anyhow::bail!("param {name}: type '{other}' is not a parameter type"),
                }
                out.extend(["-p".into(), format!("{name}:={value}")]);
            }
            (Some(name), None, None, Some(children)) => {
                let name = format!("{prefix}{}.", text(launch, frame, path, name)?);
                params(launch, frame, path, children, &name, out)?;
            }
            (None, None, Some(from), None) if prefix.is_empty() => {
                let file = text(launch, frame, path, from)?;
                anyhow::ensure!(
                    Path::new(&file).is_file(),
                    "param from '{file}': no such file"
                );
                out.extend(["--params-file".into(), file]);
            }
            _ => anyhow::bail!(
                "param: expected {{name, value}}, {{name, param: [...]}} or {{from: FILE}} (top level), got {p:?}"
            ),
        }
    }
    Ok(())
}

/// launch_ros `Node`: `exec [args] [--ros-args ros_args] --ros-args [-r __node:=] [-r __ns:=]
/// [global and own parameters] [global and own remaps]`, the program from the package's prefix.
fn node(launch: &mut Launch, frame: &Frame, path: &Path, n: &NodeDecl) -> anyhow::Result<ProcessSpec> {
    let pkg = text(launch, frame, path, &n.pkg)?;
    let exec = text(launch, frame, path, &n.exec)?;
    let ament_path = Here {
        launch,
        frame,
        file: path,
    }
    .env_var("AMENT_PREFIX_PATH");
    let program = ament::node_executable(&pkg, &exec, ament_path.as_deref())?;
    let name = n
        .name
        .as_ref()
        .map(|v| text(launch, frame, path, v))
        .transpose()?;
    let own_ns = n
        .namespace
        .as_ref()
        .map(|v| text(launch, frame, path, v))
        .transpose()?;
    let namespace = match (frame.ros_namespace.as_deref(), own_ns.as_deref()) {
        (None, None) => None,
        (base, ns) => Some(prefix_namespace(base, ns.unwrap_or(""))),
    };
    let mut args = cmdline_words(launch, frame, path, &n.args)?;
    let ros_args = cmdline_words(launch, frame, path, &n.ros_args)?;
    if !ros_args.is_empty() {
        args.push("--ros-args".into());
        args.extend(ros_args);
    }
    args.push("--ros-args".into());
    if let Some(name) = &name {
        args.extend(["-r".into(), format!("__node:={name}")]);
    }
    if let Some(ns) = namespace.filter(|ns| ns != "/") {
        args.extend(["-r".into(), format!("__ns:={ns}")]);
    }
    for (k, v) in &frame.global_params {
        args.extend(["-p".into(), format!("{k}:={v}")]);
    }
    params(launch, frame, path, &n.param, "", &mut args)?;
    for (from, to) in &frame.global_remaps {
        args.extend(["-r".into(), format!("{from}:={to}")]);
    }
    for r in &n.remap {
        let pair = format!(
            "{}:={}",
            text(launch, frame, path, &r.from)?,
            text(launch, frame, path, &r.to)?
        );
        args.extend(["-r".into(), pair]);
    }
    let label = match (&name, &n.exec_name) {
        (_, Some(e)) => text(launch, frame, path, e)?,
        (Some(name), None) => name.clone(),
        (None, None) => exec.clone(),
    };
    process_spec(launch, frame, path, n.process(), label, program, args)
}

/// `launch-prefix`: its words go in front of the command.
fn prefixed(
    launch: &mut Launch,
    frame: &Frame,
    path: &Path,
    prefix: &Option<String>,
    program: PathBuf,
    args: Vec<String>,
) -> anyhow::Result<(PathBuf, Vec<String>)> {
    let mut prefix = split_after(launch, frame, path, prefix)?;
    if prefix.is_empty() {
        return Ok((program, args));
    }
    let first = find_program(&prefix.remove(0));
    prefix.push(program.display().to_string());
    prefix.extend(args);
    Ok((first, prefix))
}

/// `ExecuteProcess`: `cmd` split into words as launch splits it (joined for `sh -c` with `shell:
/// true`), `args` appended.
fn executable(
    launch: &mut Launch,
    frame: &Frame,
    path: &Path,
    e: &ExecutableDecl,
) -> anyhow::Result<ProcessSpec> {
    let mut words = cmdline_words(launch, frame, path, &Some(e.cmd.clone()))?;
    words.extend(cmdline_words(launch, frame, path, &e.args)?);
    let shell = match &e.shell {
        Some(v) => bool_attr(launch, frame, path, v, "shell")?,
        None => false,
    };
    let cmd = words.join(" ");
    let (program, args) = if shell {
        (PathBuf::from("/bin/sh"), vec!["-c".to_owned(), cmd.clone()])
    } else {
        let mut words = words.into_iter();
        let program = words.next().context("executable: cmd is empty")?;
        (find_program(&program), words.collect())
    };
    let name = match &e.name {
        Some(n) => text(launch, frame, path, n)?,
        None => program
            .file_name()
            .map_or(cmd.clone(), |n| n.to_string_lossy().into_owned()),
    };
    process_spec(launch, frame, path, e.process(), name, program, args)
}

/// A `cmd` program: a path as given, else beside the `launch` executable, else looked up on PATH at
/// start.
pub fn find_program(name: &str) -> PathBuf {
    if name.contains('/') {
        return PathBuf::from(name);
    }
    ament::beside_launch(name).unwrap_or_else(|| PathBuf::from(name))
}
