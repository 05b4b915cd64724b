//! `--ros-args` parsing with rclcpp's rules: `-r from:=to` (and `__node:=`, `__ns:=`), `-p name:=value`
//! (YAML-typed), `--params-file FILE`, `--log-level`. Everything outside `--ros-args … [--]` is the node's own.

use std::path::PathBuf;

/// Why the command line's ROS arguments are unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArgsError {
    #[error("unknown ROS argument '{0}': expected -r/--remap, -p/--param, --params-file, --log-level, -e/--enclave or --")]
    Unknown(String),
    #[error("ROS argument {flag} needs a value")]
    MissingValue { flag: String },
    #[error("{flag} '{value}' is malformed: expected {expected}")]
    Malformed {
        flag: &'static str,
        value: String,
        expected: &'static str,
    },
}

/// One remapping rule `[node:]from:=to`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// Applies only to the node of this name, when given (`talker:chatter:=hi`).
    pub node: Option<String>,
    pub from: String,
    pub to: String,
}

/// One `-p [node:]name:=value` override, the value parsed as YAML.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamOverride {
    pub node: Option<String>,
    pub name: String,
    pub value: serde_yaml::Value,
}

/// The ROS part of a command line.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    pub remaps: Vec<Remap>,
    /// From `-r __node:=NAME`.
    pub node_name: Option<String>,
    /// From `-r __ns:=/NS`.
    pub namespace: Option<String>,
    pub params: Vec<ParamOverride>,
    pub params_files: Vec<PathBuf>,
    pub log_level: Option<String>,
}

/// The command line split into the node's own arguments and the ROS arguments.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CommandLine {
    /// Program name followed by the node's own arguments, ready for clap.
    pub user_args: Vec<String>,
    pub ros: RosArgs,
}

/// Splits `args` (program name first) the way rcl does: any number of `--ros-args` sections, each
/// ending at `--` or at the end of the line.
pub fn parse_command_line<I: IntoIterator<Item = String>>(args: I) -> Result<CommandLine, ArgsError> {
    let mut out = CommandLine::default();
    let mut it = args.into_iter();
    while let Some(arg) = it.next() {
        if arg != "--ros-args" {
            out.user_args.push(arg);
            continue;
        }
        while let Some(flag) = it.next() {
            if flag == "--" {
                break;
            }
            if flag == "--ros-args" {
                continue;
            }
            let mut value = |flag: &str| {
                it.next().ok_or_else(|| ArgsError::MissingValue {
                    flag: flag.to_owned(),
                })
            };
            match flag.as_str() {
                "-r" | "--remap" => {
                    let v = value(&flag)?;
                    let (node, from, to) = split_rule(&v, "--remap", "[node:]from:=to")?;
                    match from.as_str() {
                        "__node" | "__name" => out.ros.node_name = Some(to),
                        "__ns" => out.ros.namespace = Some(to),
                        _ => out.ros.remaps.push(Remap { node, from, to }),
                    }
                }
                "-p" | "--param" => {
                    let v = value(&flag)?;
                    let (node, name, raw) = split_rule(&v, "--param", "[node:]name:=value")?;
                    let value = parse_param_value(&raw);
                    out.ros.params.push(ParamOverride { node, name, value });
                }
                "--params-file" => out.ros.params_files.push(PathBuf::from(value(&flag)?)),
                "--log-level" => out.ros.log_level = Some(value(&flag)?),
                "-e" | "--enclave" => {
                    value(&flag)?;
                }
                _ => return Err(ArgsError::Unknown(flag)),
            }
        }
    }
    Ok(out)
}

/// A `-p` value is YAML: `3` is an integer, `0.5` a double, `true` a bool, `[1, 2]` a list, else a string.
pub fn parse_param_value(raw: &str) -> serde_yaml::Value {
    serde_yaml::from_str(raw).unwrap_or_else(|_| serde_yaml::Value::String(raw.to_owned()))
}

fn split_rule(
    rule: &str,
    flag: &'static str,
    expected: &'static str,
) -> Result<(Option<String>, String, String), ArgsError> {
    let malformed = || ArgsError::Malformed {
        flag,
        value: rule.to_owned(),
        expected,
    };
    let (lhs, rhs) = rule.split_once(":=").ok_or_else(malformed)?;
    // A node prefix is `name:` before the rule; names themselves have no ':'.
    let (node, lhs) = match lhs.split_once(':') {
        Some((node, rest)) if !node.is_empty() => (Some(node.to_owned()), rest),
        Some(_) => return Err(malformed()),
        None => (None, lhs),
    };
    if lhs.is_empty() || (flag == "--remap" && rhs.is_empty()) {
        return Err(malformed());
    }
    Ok((node, lhs.to_owned(), rhs.to_owned()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_yaml::Value;

    fn parse(line: &str) -> Result<CommandLine, ArgsError> {
        parse_command_line(line.split_whitespace().map(String::from))
    }

    #[test]
    fn user_and_ros_args_are_separated() {
        let cl =
            parse("stereo --method sgm --ros-args -r left:=/zed/left -p block:=3 -- --threads 2").unwrap();
        assert_eq!(cl.user_args, ["stereo", "--method", "sgm", "--threads", "2"]);
        assert_eq!(
            cl.ros.remaps,
            [Remap {
                node: None,
                from: "left".into(),
                to: "/zed/left".into()
            }]
        );
        assert_eq!(cl.ros.params[0].name, "block");
        assert_eq!(cl.ros.params[0].value, Value::from(3));
    }

    #[test]
    fn node_and_namespace_remaps() {
        let cl =
            parse("n --ros-args -r __node:=stereo_left -r __ns:=/robot --remap talker:chatter:=hi").unwrap();
        assert_eq!(cl.ros.node_name.as_deref(), Some("stereo_left"));
        assert_eq!(cl.ros.namespace.as_deref(), Some("/robot"));
        assert_eq!(
            cl.ros.remaps,
            [Remap {
                node: Some("talker".into()),
                from: "chatter".into(),
                to: "hi".into()
            }]
        );
    }

    #[test]
    fn param_values_are_yaml_typed() {
        let cl =
            parse("n --ros-args -p a:=3 -p b:=0.5 -p c:=true -p d:=sgm -p e:=[1,2] -p f:='x' --param g:=")
                .unwrap();
        let values: Vec<&Value> = cl.ros.params.iter().map(|p| &p.value).collect();
        assert_eq!(values[0], &Value::from(3));
        assert_eq!(values[1], &Value::from(0.5));
        assert_eq!(values[2], &Value::from(true));
        assert_eq!(values[3], &Value::from("sgm"));
        assert_eq!(values[4], &serde_yaml::from_str::<Value>("[1, 2]").unwrap());
        assert_eq!(values[5], &Value::from("x"));
        assert_eq!(values[6], &Value::Null);
    }

    #[test]
    fn params_files_and_log_level() {
        let cl = parse("n --ros-args --params-file a.yaml --log-level debug --ros-args --params-file b.yaml")
            .unwrap();
        assert_eq!(
            cl.ros.params_files,
            [PathBuf::from("a.yaml"), PathBuf::from("b.yaml")]
        );
        assert_eq!(cl.ros.log_level.as_deref(), Some("debug"));
    }

    #[test]
    fn malformed_input_is_named() {
        assert_eq!(
            parse("n --ros-args --bogus").unwrap_err(),
            ArgsError::Unknown("--bogus".into())
        );
        assert_eq!(
            parse("n --ros-args -r").unwrap_err(),
            ArgsError::MissingValue { flag: "-r".into() }
        );
        let err = parse("n --ros-args -r chatter=hi").unwrap_err();
        assert!(
            err.to_string().contains("'chatter=hi'") && err.to_string().contains("from:=to"),
            "{err}"
        );
        assert!(matches!(
            parse("n --ros-args -p :=3"),
            Err(ArgsError::Malformed { .. })
        ));
        assert!(matches!(
            parse("n --ros-args -r a:="),
            Err(ArgsError::Malformed { .. })
        ));
        assert!(matches!(
            parse("n --ros-args --params-file"),
            Err(ArgsError::MissingValue { .. })
        ));
    }

    #[test]
    fn no_ros_args_is_fine() {
        let cl = parse("n --left a.png").unwrap();
        assert_eq!(cl.user_args, ["n", "--left", "a.png"]);
        assert_eq!(cl.ros, RosArgs::default());
    }
}
