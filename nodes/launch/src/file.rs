//! The ROS 2 YAML launch format (launch_yaml with the actions of `launch` and `launch_ros`) as serde
//! structs: unknown actions and attributes are errors that name the line and the key.

use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;
use serde_yaml::Value;

/// A launch file: `launch:` and its list of actions.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaunchFile {
    pub launch: Vec<Entry>,
}

/// One `- action: {…}` item (a struct, so that serde reports unknown actions with their line; exactly
/// one field is set). Dashed tags are launch_yaml's names, the underscore forms its aliases.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entry {
    pub arg: Option<ArgDecl>,
    #[serde(rename = "let")]
    pub let_: Option<LetDecl>,
    pub node: Option<NodeDecl>,
    pub executable: Option<ExecutableDecl>,
    pub include: Option<IncludeDecl>,
    pub group: Option<GroupDecl>,
    #[serde(rename = "push-ros-namespace", alias = "push_ros_namespace")]
    pub push_ros_namespace: Option<PushNamespaceDecl>,
    #[serde(rename = "set_parameter", alias = "set-parameter")]
    pub set_parameter: Option<SetParameterDecl>,
    #[serde(rename = "set_remap", alias = "set-remap")]
    pub set_remap: Option<SetRemapDecl>,
    #[serde(rename = "set_env", alias = "set-env")]
    pub set_env: Option<SetEnvDecl>,
    #[serde(rename = "unset_env", alias = "unset-env")]
    pub unset_env: Option<UnsetEnvDecl>,
    pub log: Option<LogDecl>,
    pub timer: Option<TimerDecl>,
}

/// The action of an entry.
#[derive(Debug)]
pub enum Action {
    Arg(ArgDecl),
    Let(LetDecl),
    Node(Box<NodeDecl>),
    Executable(Box<ExecutableDecl>),
    Include(IncludeDecl),
    Group(GroupDecl),
    PushRosNamespace(PushNamespaceDecl),
    SetParameter(SetParameterDecl),
    SetRemap(SetRemapDecl),
    SetEnv(SetEnvDecl),
    UnsetEnv(UnsetEnvDecl),
    Log(LogDecl),
    Timer(TimerDecl),
}

impl Entry {
    /// The one action of the entry (`at` names it in the error).
    pub fn action(self, at: &str) -> anyhow::Result<Action> {
        let found: Vec<Action> = [
            self.arg.map(Action::Arg),
            self.let_.map(Action::Let),
            self.node.map(|n| Action::Node(Box::new(n))),
            self.executable.map(|e| Action::Executable(Box::new(e))),
            self.include.map(Action::Include),
            self.group.map(Action::Group),
            self.push_ros_namespace.map(Action::PushRosNamespace),
            self.set_parameter.map(Action::SetParameter),
            self.set_remap.map(Action::SetRemap),
            self.set_env.map(Action::SetEnv),
            self.unset_env.map(Action::UnsetEnv),
            self.log.map(Action::Log),
            self.timer.map(Action::Timer),
        ]
        .into_iter()
        .flatten()
        .collect();
        anyhow::ensure!(
            found.len() == 1,
            "{at}: an entry holds exactly one action (found {})",
            found.len()
        );
        Ok(found.into_iter().next().expect("one"))
    }
}

/// `if:` / `unless:` of an action.
#[derive(Debug, Default, Clone, Copy)]
pub struct Condition<'a> {
    pub if_: Option<&'a Value>,
    pub unless: Option<&'a Value>,
}

impl Action {
    pub fn condition(&self) -> Condition<'_> {
        match self {
            Action::Arg(d) => d.condition(),
            Action::Let(d) => d.condition(),
            Action::Node(d) => d.condition(),
            Action::Executable(d) => d.condition(),
            Action::Include(d) => d.condition(),
            Action::Group(d) => Condition {
                if_: d.if_.as_ref(),
                unless: d.unless.as_ref(),
            },
            Action::PushRosNamespace(d) => d.condition(),
            Action::SetParameter(d) => d.condition(),
            Action::SetRemap(d) => d.condition(),
            Action::SetEnv(d) => d.condition(),
            Action::UnsetEnv(d) => d.condition(),
            Action::Log(d) => d.condition(),
            Action::Timer(d) => d.condition(),
        }
    }

    /// The action's tag, for messages.
    pub fn tag(&self) -> &'static str {
        match self {
            Action::Arg(_) => "arg",
            Action::Let(_) => "let",
            Action::Node(_) => "node",
            Action::Executable(_) => "executable",
            Action::Include(_) => "include",
            Action::Group(_) => "group",
            Action::PushRosNamespace(_) => "push-ros-namespace",
            Action::SetParameter(_) => "set_parameter",
            Action::SetRemap(_) => "set_remap",
            Action::SetEnv(_) => "set_env",
            Action::UnsetEnv(_) => "unset_env",
            Action::Log(_) => "log",
            Action::Timer(_) => "timer",
        }
    }
}

/// Declares an action's attribute struct (unknown keys rejected) with the `if` / `unless` every
/// action takes (`Action.parse`), and its [`Condition`].
macro_rules! action_decl {
    ($(#[$meta:meta])* pub struct $name:ident { $($(#[$field_meta:meta])* pub $field:ident: $ty:ty,)* }) => {
        $(#[$meta])*
        #[derive(Debug, Deserialize)]
        #[serde(deny_unknown_fields)]
        pub struct $name {
            $($(#[$field_meta])* pub $field: $ty,)*
            #[serde(rename = "if")]
            pub if_: Option<Value>,
            pub unless: Option<Value>,
        }

        impl $name {
            pub fn condition(&self) -> Condition<'_> {
                Condition { if_: self.if_.as_ref(), unless: self.unless.as_ref() }
            }
        }
    };
}

action_decl! {
    pub struct ArgDecl {
        pub name: String,
        pub default: Option<Value>,
        pub description: Option<String>,
        /// `choice: [{value: a}, {value: b}]` (`DeclareLaunchArgument.parse`).
        #[serde(default)]
        pub choice: Vec<ChoiceDecl>,
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChoiceDecl {
    pub value: Value,
}

action_decl! {
    pub struct LetDecl {
        pub name: String,
        pub value: Value,
    }
}

/// `- {name, value}` of an include's `arg` list and of a group's `keep` list.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NameValue {
    pub name: String,
    pub value: Value,
}

/// A node parameter: `{name, value}`, `{from: FILE}`, or `{name, param: [...]}` (nested names join
/// with dots).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamDecl {
    pub name: Option<String>,
    pub value: Option<Value>,
    pub from: Option<String>,
    pub param: Option<Vec<ParamDecl>>,
    pub allow_substs: Option<Value>,
    /// `str`, `int`, `float`, `bool` (or their list forms): how a substituted value is typed.
    #[serde(rename = "type")]
    pub type_: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RemapDecl {
    pub from: String,
    pub to: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvDecl {
    pub name: String,
    pub value: Value,
}

/// Declares a process action (`node`, `executable`): its own attributes, then the ones of
/// `ExecuteProcess` both take, and [`ProcessAttrs`] over them.
macro_rules! process_decl {
    ($(#[$meta:meta])* pub struct $name:ident { $($(#[$field_meta:meta])* pub $field:ident: $ty:ty,)* }) => {
        action_decl! {
            $(#[$meta])*
            pub struct $name {
                $($(#[$field_meta])* pub $field: $ty,)*
                #[serde(default)]
                pub env: Vec<EnvDecl>,
                pub respawn: Option<Value>,
                pub respawn_delay: Option<Value>,
                /// `shutdown`: the whole launch ends when this process does.
                pub on_exit: Option<String>,
                pub output: Option<String>,
                #[serde(rename = "launch-prefix", alias = "launch_prefix")]
                pub launch_prefix: Option<String>,
                pub emulate_tty: Option<Value>,
                pub sigterm_timeout: Option<Value>,
                pub sigkill_timeout: Option<Value>,
                pub cwd: Option<String>,
            }
        }

        impl $name {
            pub fn process(&self) -> ProcessAttrs<'_> {
                ProcessAttrs {
                    env: &self.env,
                    respawn: self.respawn.as_ref(),
                    respawn_delay: self.respawn_delay.as_ref(),
                    on_exit: self.on_exit.as_deref(),
                    launch_prefix: self.launch_prefix.as_deref(),
                    cwd: self.cwd.as_deref(),
                }
            }
        }
    };
}

process_decl! {
    pub struct NodeDecl {
        pub pkg: String,
        pub exec: String,
        pub name: Option<String>,
        #[serde(alias = "ros_namespace")]
        pub namespace: Option<String>,
        pub exec_name: Option<String>,
        #[serde(default)]
        pub param: Vec<ParamDecl>,
        #[serde(default)]
        pub remap: Vec<RemapDecl>,
        /// Arguments before `--ros-args`.
        pub args: Option<String>,
        pub ros_args: Option<String>,
    }
}

process_decl! {
    pub struct ExecutableDecl {
        pub cmd: String,
        pub name: Option<String>,
        pub args: Option<String>,
        pub shell: Option<Value>,
    }
}

action_decl! {
    pub struct IncludeDecl {
        pub file: String,
        #[serde(default)]
        pub arg: Vec<NameValue>,
    }
}

/// What `node` and `executable` share: `ExecuteProcess`'s attributes of the process itself.
#[derive(Debug, Clone, Copy)]
pub struct ProcessAttrs<'a> {
    pub env: &'a [EnvDecl],
    pub respawn: Option<&'a Value>,
    pub respawn_delay: Option<&'a Value>,
    pub on_exit: Option<&'a str>,
    pub launch_prefix: Option<&'a str>,
    pub cwd: Option<&'a str>,
}

/// `group:` as a list of actions, or as a map with `scoped`, `forwarding`, `keep` and `children`.
#[derive(Debug, Default)]
pub struct GroupDecl {
    pub scoped: Option<Value>,
    pub forwarding: Option<Value>,
    pub keep: Vec<NameValue>,
    pub children: Vec<Entry>,
    pub if_: Option<Value>,
    pub unless: Option<Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GroupMap {
    scoped: Option<Value>,
    forwarding: Option<Value>,
    #[serde(default)]
    keep: Vec<NameValue>,
    children: Vec<Entry>,
    #[serde(rename = "if")]
    if_: Option<Value>,
    unless: Option<Value>,
}

impl<'de> Deserialize<'de> for GroupDecl {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct GroupVisitor;
        impl<'de> Visitor<'de> for GroupVisitor {
            type Value = GroupDecl;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a list of actions, or a map with children (and scoped, forwarding, keep, if, unless)",
                )
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<GroupDecl, A::Error> {
                let children = Vec::<Entry>::deserialize(de::value::SeqAccessDeserializer::new(seq))?;
                Ok(GroupDecl {
                    children,
                    ..GroupDecl::default()
                })
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<GroupDecl, A::Error> {
                let g = GroupMap::deserialize(de::value::MapAccessDeserializer::new(map))?;
                Ok(GroupDecl {
                    scoped: g.scoped,
                    forwarding: g.forwarding,
                    keep: g.keep,
                    children: g.children,
                    if_: g.if_,
                    unless: g.unless,
                })
            }
        }
        d.deserialize_any(GroupVisitor)
    }
}

action_decl! {
    pub struct PushNamespaceDecl {
        pub namespace: String,
    }
}

action_decl! {
    pub struct SetParameterDecl {
        pub name: String,
        pub value: Value,
    }
}

action_decl! {
    pub struct SetRemapDecl {
        pub from: String,
        pub to: String,
    }
}

action_decl! {
    pub struct SetEnvDecl {
        pub name: String,
        pub value: Value,
    }
}

action_decl! {
    pub struct UnsetEnvDecl {
        pub name: String,
    }
}

action_decl! {
    pub struct LogDecl {
        pub message: String,
    }
}

action_decl! {
    /// `timer`: its actions after `period` seconds (`TimerAction`).
    pub struct TimerDecl {
        pub period: Value,
        pub children: Vec<Entry>,
    }
}

/// Reads and parses a launch file (errors name the file, the line and the key).
pub fn read(path: &std::path::Path) -> anyhow::Result<LaunchFile> {
    use anyhow::Context as _;
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read launch file {}", path.display()))?;
    parse(&text, &path.display().to_string())
}

/// Parses the text of a launch file read from `name` (errors name it, the line and the key).
pub fn parse(text: &str, name: &str) -> anyhow::Result<LaunchFile> {
    serde_yaml::from_str(text).map_err(|e| anyhow::anyhow!("{name}: {e}"))
}
