//! Node parameters as rcl resolves them: `--params-file` YAML (`/**`, `/ns/node`, wildcard and nested keys,
//! each with `ros__parameters`), then `-p` overrides; read into a node's serde config struct.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde_yaml::{Mapping, Value};

use crate::args::RosArgs;

/// Why parameters could not be loaded or do not fit the node's config.
#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    #[error("cannot read params file {path}: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("params file {path} is not valid YAML{location}: {message}")]
    Yaml {
        path: PathBuf,
        location: String,
        message: String,
    },
    #[error("params file {path}: {message}")]
    Layout { path: PathBuf, message: String },
    #[error("parameter {name}: {message}")]
    Invalid { name: String, message: String },
}

/// Flat parameter values by dotted name (`sgm.p1`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Parameters {
    values: BTreeMap<String, Value>,
}

impl Parameters {
    /// Resolves the parameters of node `node_fqn` (`/ns/name`): params files in order, then `-p` overrides.
    pub fn resolve(node_fqn: &str, ros: &RosArgs) -> Result<Self, ParamsError> {
        let mut params = Parameters::default();
        for path in &ros.params_files {
            let text = std::fs::read_to_string(path).map_err(|source| ParamsError::Read {
                path: path.clone(),
                source,
            })?;
            params.merge_params_file(&text, path, node_fqn)?;
        }
        let base = node_fqn.rsplit('/').next().unwrap_or(node_fqn);
        for p in &ros.params {
            if p.node.as_deref().is_none_or(|n| n == base || n == node_fqn) {
                params.values.insert(p.name.clone(), p.value.clone());
            }
        }
        Ok(params)
    }

    /// Merges the entries of one params file that apply to `node_fqn`.
    pub fn merge_params_file(&mut self, text: &str, path: &Path, node_fqn: &str) -> Result<(), ParamsError> {
        let doc: Value = serde_yaml::from_str(text).map_err(|e| ParamsError::Yaml {
            path: path.to_owned(),
            location: e
                .location()
                .map(|l| format!(" at line {}, column {}", l.line(), l.column()))
                .unwrap_or_default(),
            message: e.to_string(),
        })?;
        let layout = |message: String| ParamsError::Layout {
            path: path.to_owned(),
            message,
        };
        let root = match doc {
            Value::Mapping(m) => m,
            Value::Null => return Ok(()),
            _ => {
                return Err(layout(
                    "expected a mapping of node names to `ros__parameters`".into(),
                ))
            }
        };
        let mut applicable: Vec<(String, Mapping)> = Vec::new();
        collect_sections(&root, "", &mut applicable).map_err(layout)?;
        applicable.retain(|(pattern, _)| node_matches(pattern, node_fqn));
        // Wildcard entries apply first, so an exact node entry wins regardless of order in the file.
        applicable.sort_by_key(|(pattern, _)| !pattern.contains('*'));
        for (_, params) in applicable {
            flatten(&params, "", &mut self.values).map_err(layout)?;
        }
        Ok(())
    }

    /// The value of a parameter by dotted name.
    pub fn get(&self, name: &str) -> Option<&Value> {
        self.values.get(name)
    }

    /// Sets a parameter (used by tests and by nodes that derive values).
    pub fn set(&mut self, name: &str, value: Value) {
        self.values.insert(name.to_owned(), value);
    }

    /// All parameters, by dotted name.
    pub fn iter(&self) -> impl Iterator<Item = (&String, &Value)> {
        self.values.iter()
    }

    /// Reads the parameters into a config struct (dotted names become nested fields). With
    /// `#[serde(default, deny_unknown_fields)]` on `T`, unset fields keep defaults and typos are errors.
    pub fn deserialize<T: DeserializeOwned>(&self) -> Result<T, ParamsError> {
        let mut root = Mapping::new();
        for (name, value) in &self.values {
            let mut node = &mut root;
            let mut parts = name.split('.').peekable();
            while let Some(part) = parts.next() {
                let key = Value::String(part.to_owned());
                if parts.peek().is_none() {
                    node.insert(key, value.clone());
                    break;
                }
                let entry = node.entry(key).or_insert_with(|| Value::Mapping(Mapping::new()));
                if !entry.is_mapping() {
                    return Err(ParamsError::Invalid {
                        name: name.clone(),
                        message: format!("'{part}' is both a value and a group"),
                    });
                }
                node = entry.as_mapping_mut().expect("checked");
            }
        }
        serde_path_to_error::deserialize(Value::Mapping(root)).map_err(|e| ParamsError::Invalid {
            name: e.path().to_string(),
            message: e.inner().to_string(),
        })
    }
}

impl Parameters {
    /// Reads the parameters into two config structs: names whose first part is a field of `A` go to `A`,
    /// the rest to `B`, so both can deny unknown fields (a typo is an error from `B`). For a node whose
    /// settings are partly its own and partly a library's (the matcher's).
    pub fn deserialize_split<A: DeserializeOwned, B: DeserializeOwned>(&self) -> Result<(A, B), ParamsError> {
        let fields = struct_fields::<A>();
        let (own, rest): (BTreeMap<String, Value>, BTreeMap<String, Value>) = self
            .values
            .clone()
            .into_iter()
            .partition(|(name, _)| fields.contains(&name.split('.').next().unwrap_or_default()));
        let own = Parameters { values: own };
        let rest = Parameters { values: rest };
        Ok((own.deserialize()?, rest.deserialize()?))
    }
}

/// The field names of struct `T` as serde derives them (what its `deserialize_struct` asks for).
pub fn struct_fields<T: DeserializeOwned>() -> &'static [&'static str] {
    #[derive(Debug)]
    struct Fields(&'static [&'static str]);
    impl std::fmt::Display for Fields {
        fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            write!(f, "fields {:?}", self.0)
        }
    }
    impl std::error::Error for Fields {}
    impl serde::de::Error for Fields {
        fn custom<M: std::fmt::Display>(_: M) -> Self {
            Fields(&[])
        }
    }
    struct Probe;
    impl<'de> serde::Deserializer<'de> for Probe {
        type Error = Fields;
        fn deserialize_any<V: serde::de::Visitor<'de>>(self, _: V) -> Result<V::Value, Fields> {
            Err(Fields(&[]))
        }
        fn deserialize_struct<V: serde::de::Visitor<'de>>(
            self,
            _: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, Fields> {
            Err(Fields(fields))
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf option unit
            unit_struct newtype_struct seq tuple tuple_struct map enum identifier ignored_any
        }
    }
    match T::deserialize(Probe) {
        Err(Fields(fields)) => fields,
        Ok(_) => &[],
    }
}

/// Finds every `ros__parameters` mapping; the keys above it joined with '/' form the node pattern.
fn collect_sections(map: &Mapping, prefix: &str, out: &mut Vec<(String, Mapping)>) -> Result<(), String> {
    for (key, value) in map {
        let key = key
            .as_str()
            .ok_or_else(|| format!("node key {key:?} is not a string"))?;
        if key == "ros__parameters" {
            let params = value
                .as_mapping()
                .ok_or_else(|| format!("`ros__parameters` of '{prefix}' is not a mapping"))?;
            out.push((normalise(prefix), params.clone()));
            continue;
        }
        let inner = value.as_mapping().ok_or_else(|| {
            format!(
                "entry '{prefix}/{key}' has no `ros__parameters` (expected a mapping under the node name)"
            )
        })?;
        collect_sections(inner, &format!("{prefix}/{}", key.trim_matches('/')), out)?;
    }
    Ok(())
}

fn normalise(pattern: &str) -> String {
    let tokens: Vec<&str> = pattern.split('/').filter(|t| !t.is_empty()).collect();
    format!("/{}", tokens.join("/"))
}

/// The first message of `checks` whose condition failed: what a node's `Params::validate` returns
/// from its list of (condition, "parameter NAME: need …") pairs.
pub fn first_failed(checks: impl IntoIterator<Item = (bool, String)>) -> Result<(), String> {
    match checks.into_iter().find(|(ok, _)| !ok) {
        Some((_, why)) => Err(why),
        None => Ok(()),
    }
}

/// rcl's node-name wildcards: `*` matches one name token, `**` any number (including none).
pub fn node_matches(pattern: &str, node_fqn: &str) -> bool {
    fn matches(p: &[&str], n: &[&str]) -> bool {
        match (p.first(), n.first()) {
            (None, None) => true,
            (Some(&"**"), _) => matches(&p[1..], n) || (!n.is_empty() && matches(p, &n[1..])),
            (Some(&"*"), Some(_)) => matches(&p[1..], &n[1..]),
            (Some(a), Some(b)) if a == b => matches(&p[1..], &n[1..]),
            _ => false,
        }
    }
    let p: Vec<&str> = pattern.split('/').filter(|t| !t.is_empty()).collect();
    let n: Vec<&str> = node_fqn.split('/').filter(|t| !t.is_empty()).collect();
    matches(&p, &n)
}

fn flatten(map: &Mapping, prefix: &str, out: &mut BTreeMap<String, Value>) -> Result<(), String> {
    for (key, value) in map {
        let key = match key {
            Value::String(s) => s.clone(),
            Value::Number(n) => n.to_string(),
            Value::Bool(b) => b.to_string(),
            other => return Err(format!("parameter name {other:?} is not a string")),
        };
        let name = if prefix.is_empty() {
            key
        } else {
            format!("{prefix}.{key}")
        };
        match value {
            Value::Mapping(inner) => flatten(inner, &name, out)?,
            _ => {
                out.insert(name, value.clone());
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_failed_names_the_first_check_that_failed() {
        assert_eq!(
            first_failed([(true, "a".to_owned()), (true, "b".to_owned())]),
            Ok(())
        );
        assert_eq!(
            first_failed([
                (true, "a".to_owned()),
                (false, "b".to_owned()),
                (false, "c".to_owned())
            ]),
            Err("b".to_owned())
        );
    }
    use crate::args::parse_command_line;
    use serde::Deserialize;

    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(default, deny_unknown_fields)]
    struct Config {
        method: String,
        block_size: u32,
        sgm: Sgm,
    }
    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(default, deny_unknown_fields)]
    struct Sgm {
        p1: u32,
        p2: u32,
    }
    impl Default for Config {
        fn default() -> Self {
            Config {
                method: "sgm".into(),
                block_size: 3,
                sgm: Sgm::default(),
            }
        }
    }
    impl Default for Sgm {
        fn default() -> Self {
            Sgm { p1: 216, p2: 864 }
        }
    }

    #[test]
    fn split_between_two_configs_keeps_typos_errors() {
        #[derive(Debug, Default, Deserialize, PartialEq)]
        #[serde(default, deny_unknown_fields)]
        struct Own {
            window: String,
        }
        assert_eq!(struct_fields::<Config>(), ["method", "block_size", "sgm"]);
        let p = file(
            "/**:\n  ros__parameters:\n    window: auto\n    block_size: 5\n    sgm: {p1: 100}\n",
            "/x",
        )
        .unwrap();
        let (own, config): (Own, Config) = p.deserialize_split().unwrap();
        assert_eq!(own.window, "auto");
        assert_eq!((config.block_size, config.sgm.p1, config.sgm.p2), (5, 100, 864));
        let typo = file("/**:\n  ros__parameters:\n    windw: auto\n", "/x").unwrap();
        let err = typo.deserialize_split::<Own, Config>().unwrap_err().to_string();
        assert!(err.contains("windw"), "{err}");
    }

    fn file(text: &str, node: &str) -> Result<Parameters, ParamsError> {
        let mut p = Parameters::default();
        p.merge_params_file(text, Path::new("test.yaml"), node)?;
        Ok(p)
    }

    #[test]
    fn wildcard_and_exact_sections() {
        let text = "/stereo:\n  ros__parameters:\n    block_size: 5\n/**:\n  ros__parameters:\n    block_size: 9\n    method: bm\n";
        let p = file(text, "/stereo").unwrap();
        assert_eq!(
            p.get("block_size"),
            Some(&Value::from(5)),
            "exact entry wins over /**"
        );
        assert_eq!(p.get("method"), Some(&Value::from("bm")));
        let other = file(text, "/cloud").unwrap();
        assert_eq!(other.get("block_size"), Some(&Value::from(9)));
    }

    #[test]
    fn nested_namespaces_and_relative_names() {
        let text = "robot:\n  stereo:\n    ros__parameters:\n      sgm:\n        p1: 100\nstereo:\n  ros__parameters:\n    method: bm\n";
        let p = file(text, "/robot/stereo").unwrap();
        assert_eq!(p.get("sgm.p1"), Some(&Value::from(100)));
        assert_eq!(p.get("method"), None);
        assert_eq!(
            file(text, "/stereo").unwrap().get("method"),
            Some(&Value::from("bm"))
        );
    }

    #[test]
    fn node_name_wildcards() {
        assert!(node_matches("/**", "/a/b"));
        assert!(node_matches("/**/stereo", "/robot/zed/stereo"));
        assert!(node_matches("/**/stereo", "/stereo"));
        assert!(node_matches("/*/stereo", "/robot/stereo"));
        assert!(!node_matches("/*/stereo", "/stereo"));
        assert!(!node_matches("/cloud", "/stereo"));
    }

    #[test]
    fn overrides_apply_after_files_and_fill_a_config() {
        let dir = std::env::temp_dir().join(format!("plantstereo-params-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("stereo.yaml");
        std::fs::write(
            &path,
            "/**:\n  ros__parameters:\n    sgm: {p1: 10, p2: 40}\n    block_size: 7\n",
        )
        .unwrap();
        let line = format!(
            "stereo --ros-args --params-file {} -p sgm.p2:=900 -p cloud:block_size:=1",
            path.display()
        );
        let cl = parse_command_line(line.split(' ').map(String::from)).unwrap();
        let params = Parameters::resolve("/stereo", &cl.ros).unwrap();
        let config: Config = params.deserialize().unwrap();
        assert_eq!(
            config,
            Config {
                method: "sgm".into(),
                block_size: 7,
                sgm: Sgm { p1: 10, p2: 900 }
            }
        );
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn type_errors_and_typos_name_the_parameter() {
        let mut p = Parameters::default();
        p.set("sgm.p1", Value::from("big"));
        let err = p.deserialize::<Config>().unwrap_err().to_string();
        assert!(err.contains("sgm.p1") && err.contains("invalid type"), "{err}");
        let mut p = Parameters::default();
        p.set("blok_size", Value::from(3));
        let err = p.deserialize::<Config>().unwrap_err().to_string();
        assert!(err.contains("blok_size"), "{err}");
    }

    #[test]
    fn malformed_files_are_explained() {
        let err = file("/**:\n  ros__parameters:\n    a: [1, 2\n", "/n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("test.yaml") && err.contains("line"), "{err}");
        let err = file("/stereo:\n  block_size: 3\n", "/stereo")
            .unwrap_err()
            .to_string();
        assert!(err.contains("no `ros__parameters`"), "{err}");
        let err = file("/stereo:\n  ros__parameters: 3\n", "/stereo")
            .unwrap_err()
            .to_string();
        assert!(err.contains("not a mapping"), "{err}");
        assert!(file("- 1\n- 2\n", "/n").is_err());
        let missing = Parameters::resolve(
            "/n",
            &RosArgs {
                params_files: vec!["/nonexistent/p.yaml".into()],
                ..Default::default()
            },
        );
        assert!(missing.unwrap_err().to_string().contains("/nonexistent/p.yaml"));
    }
}
