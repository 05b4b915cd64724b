//! RIHS01 type hashes (REP 2011): the `RIHS01_<sha256>` that rosidl computes for every interface and
//! that Jazzy and later put in bag metadata (`type_description_hash`) and in the DDS discovery data of
//! each endpoint.
//!
//! The hash is the SHA-256 of the type description as JSON, exactly as
//! `rosidl_generator_type_description.calculate_type_hash` writes it: `{"type_description": …,
//! "referenced_type_descriptions": […]}` with every nested type the message reaches, sorted by name,
//! each `{"type_name": "pkg/msg/Name", "fields": [{"name": …, "type": {"type_id": …, "capacity": …,
//! "string_capacity": …, "nested_type_name": …}}]}` (no default values), separators `", "` and `": "`.
//! A field's `type_id` is `type_description_interfaces/msg/FieldType`'s constant, from the `.msg` type
//! as rosidl_adapter translates it to IDL (`char` is `uint8`, `byte` is `octet`).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use sha2::{Digest, Sha256};

use crate::MsgDef;

/// Why a definition has no hash.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TypeHashError {
    #[error("{type_name}: line «{line}» is not a .msg field or constant")]
    Line { type_name: String, line: String },
    #[error("{type_name}: field type «{field_type}» is not a .msg type")]
    Type { type_name: String, field_type: String },
    #[error("{type_name}: refers to {nested}, which is not among its definition's dependencies")]
    Missing { type_name: String, nested: String },
}

/// One field of an individual type description.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Field {
    name: String,
    type_id: u8,
    capacity: u64,
    string_capacity: u64,
    nested_type_name: String,
}

/// The RIHS01 hash of `def` (its fields and every type it refers to, through [`MsgDef::deps`]).
pub fn type_hash(def: &MsgDef) -> Result<String, TypeHashError> {
    let mut descriptions = BTreeMap::new();
    describe(def, &mut descriptions)?;
    let own = descriptions.remove(def.type_name).expect("described above");
    let mut json = String::from("{\"type_description\": ");
    write_description(&mut json, def.type_name, &own);
    json.push_str(", \"referenced_type_descriptions\": [");
    for (k, (name, fields)) in descriptions.iter().enumerate() {
        if k > 0 {
            json.push_str(", ");
        }
        write_description(&mut json, name, fields);
    }
    json.push_str("]}");
    let digest = Sha256::digest(json.as_bytes());
    let mut out = String::from("RIHS01_");
    for b in digest {
        let _ = write!(out, "{b:02x}");
    }
    Ok(out)
}

/// The field names of `def` in order, as rosidl reads its `.msg` text (constants and comments left
/// out): what the generated message classes have.
pub fn field_names(def: &MsgDef) -> Result<Vec<String>, TypeHashError> {
    Ok(fields(def)?.into_iter().map(|f| f.name).collect())
}

/// Adds the individual descriptions of `def` and of every type it reaches, by full type name.
fn describe(def: &MsgDef, out: &mut BTreeMap<String, Vec<Field>>) -> Result<(), TypeHashError> {
    if out.contains_key(def.type_name) {
        return Ok(());
    }
    let fields = fields(def)?;
    for f in &fields {
        if f.nested_type_name.is_empty() {
            continue;
        }
        let dep = def
            .deps
            .iter()
            .find(|d| d.type_name == f.nested_type_name)
            .ok_or_else(|| TypeHashError::Missing {
                type_name: def.type_name.into(),
                nested: f.nested_type_name.clone(),
            })?;
        describe(dep, out)?;
    }
    out.insert(def.type_name.into(), fields);
    Ok(())
}

/// The fields of a `.msg` text (constants and comments left out; rosidl gives an empty message one
/// `uint8 structure_needs_at_least_one_member`).
fn fields(def: &MsgDef) -> Result<Vec<Field>, TypeHashError> {
    let mut out = Vec::new();
    for raw in def.text.lines() {
        let line = strip_comment(raw).trim();
        if line.is_empty() {
            continue;
        }
        let bad_line = || TypeHashError::Line {
            type_name: def.type_name.into(),
            line: raw.into(),
        };
        let field_type = line.split_whitespace().next().unwrap_or_default();
        let rest = line[field_type.len()..].trim_start();
        let name_len = rest
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        let (name, after) = rest.split_at(name_len);
        if name.is_empty()
            || !(after.is_empty() || after.starts_with(char::is_whitespace) || after.starts_with('='))
        {
            return Err(bad_line());
        }
        // `TYPE NAME=VALUE` is a constant, not part of the description; `TYPE NAME VALUE` a default.
        if after.trim_start().starts_with('=') {
            continue;
        }
        out.push(field(def, name, field_type)?);
    }
    if out.is_empty() {
        out.push(Field {
            name: "structure_needs_at_least_one_member".into(),
            type_id: 3,
            capacity: 0,
            string_capacity: 0,
            nested_type_name: String::new(),
        });
    }
    Ok(out)
}

/// A `#` outside a quoted default value starts a comment.
fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    for (i, c) in line.char_indices() {
        match (c, quote) {
            ('"' | '\'', None) => quote = Some(c),
            (q, Some(open)) if q == open => quote = None,
            ('#', None) => return &line[..i],
            _ => {}
        }
    }
    line
}

/// `type_description_interfaces/msg/FieldType`'s value type ids of the .msg primitive types.
fn primitive_id(name: &str) -> Option<u8> {
    Some(match name {
        "int8" => 2,
        "uint8" | "char" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        "wstring" => 18,
        _ => return None,
    })
}

fn field(def: &MsgDef, name: &str, field_type: &str) -> Result<Field, TypeHashError> {
    let bad = || TypeHashError::Type {
        type_name: def.type_name.into(),
        field_type: field_type.into(),
    };
    let number = |s: &str| s.parse::<u64>().map_err(|_| bad());
    // The array suffix: FieldType's ids step by 48 (array), 96 (bounded sequence), 144 (sequence).
    let (base, offset, capacity) = match field_type.find('[') {
        None => (field_type, 0, 0),
        Some(open) => {
            let inner = field_type[open + 1..].strip_suffix(']').ok_or_else(bad)?;
            let base = &field_type[..open];
            if inner.is_empty() {
                (base, 144, 0)
            } else if let Some(max) = inner.strip_prefix("<=") {
                (base, 96, number(max)?)
            } else {
                (base, 48, number(inner)?)
            }
        }
    };
    let (id, string_capacity, nested) = if let Some(max) = base.strip_prefix("string<=") {
        (21, number(max)?, String::new())
    } else if let Some(max) = base.strip_prefix("wstring<=") {
        (22, number(max)?, String::new())
    } else if let Some(id) = primitive_id(base) {
        (id, 0, String::new())
    } else {
        // A message: `pkg/Name` (or `pkg/msg/Name`), or `Name` of the same package.
        let parts: Vec<&str> = base.split('/').collect();
        let valid = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        let nested = match parts.as_slice() {
            [n] if valid(n) => format!("{}/msg/{n}", def.package()),
            [p, n] if valid(p) && valid(n) => format!("{p}/msg/{n}"),
            [p, "msg", n] if valid(p) && valid(n) => format!("{p}/msg/{n}"),
            _ => return Err(bad()),
        };
        (1, 0, nested)
    };
    Ok(Field {
        name: name.into(),
        type_id: id + offset,
        capacity,
        string_capacity,
        nested_type_name: nested,
    })
}

fn write_description(out: &mut String, type_name: &str, fields: &[Field]) {
    let _ = write!(out, "{{\"type_name\": {}, \"fields\": [", quoted(type_name));
    for (k, f) in fields.iter().enumerate() {
        if k > 0 {
            out.push_str(", ");
        }
        let _ = write!(
            out,
            "{{\"name\": {}, \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \
             \"nested_type_name\": {}}}}}",
            quoted(&f.name),
            f.type_id,
            f.capacity,
            f.string_capacity,
            quoted(&f.nested_type_name)
        );
    }
    out.push_str("]}");
}

/// A JSON string as Python's `json.dumps(ensure_ascii=True)` writes it.
fn quoted(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c if (' '..='~').contains(&c) => out.push(c),
            c => {
                let mut buf = [0u16; 2];
                for unit in c.encode_utf16(&mut buf) {
                    let _ = write!(out, "\\u{unit:04x}");
                }
            }
        }
    }
    out.push('"');
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RosMessage;

    // What rosidl (Jazzy, rosidl_generator_type_description 4.6.6) wrote into the .json type
    // descriptions of these packages' wheels (share/<pkg>/msg/<Name>.json, "type_hashes").
    #[test]
    fn hashes_are_rosidls() {
        assert_eq!(
            type_hash(crate::builtin_interfaces::Time::DEF).unwrap(),
            "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197"
        );
        assert_eq!(
            type_hash(crate::plantstereo::PlantTraits::DEF).unwrap(),
            "RIHS01_4b942b2d2eb591510652a84e9515550c2cfd7c847aff9c0fc9073d6401dcaa0f"
        );
    }

    #[test]
    fn field_types_map_to_field_type_ids() {
        let def = MsgDef {
            type_name: "p/msg/T",
            text: "# a comment\nint32 A=1\nstring S = \"x#y\"\nchar c\nbyte b\nfloat32[3] f # tail\nstring<=5[<=2] s\nwstring w\nT2[] t\nq/U u\n",
            deps: &[],
        };
        let got: Vec<(String, u8, u64, u64, String)> = fields(&def)
            .unwrap()
            .into_iter()
            .map(|f| {
                (
                    f.name,
                    f.type_id,
                    f.capacity,
                    f.string_capacity,
                    f.nested_type_name,
                )
            })
            .collect();
        let want = [
            ("c", 3, 0, 0, ""),
            ("b", 16, 0, 0, ""),
            ("f", 58, 3, 0, ""),
            ("s", 117, 2, 5, ""),
            ("w", 18, 0, 0, ""),
            ("t", 145, 0, 0, "p/msg/T2"),
            ("u", 1, 0, 0, "q/msg/U"),
        ];
        let want: Vec<(String, u8, u64, u64, String)> = want
            .iter()
            .map(|w| (w.0.into(), w.1, w.2, w.3, w.4.into()))
            .collect();
        assert_eq!(got, want);
        // Its nested types are not among its dependencies: named in the error.
        assert!(
            matches!(type_hash(&def), Err(TypeHashError::Missing { nested, .. }) if nested == "p/msg/T2")
        );
    }

    #[test]
    fn bad_definitions_are_named() {
        for (text, what) in [
            ("int32\n", "is not a .msg field"),
            ("flaot32 x\n", "flaot32"),
            ("int32[x] a\n", "int32[x]"),
        ] {
            let def = MsgDef {
                type_name: "p/msg/Bad",
                text,
                deps: &[],
            };
            let err = type_hash(&def).unwrap_err().to_string();
            assert!(err.contains("p/msg/Bad") && err.contains(what), "{err}");
        }
    }

    #[test]
    fn an_empty_message_has_rosidls_placeholder_member() {
        let empty = MsgDef {
            type_name: "std_msgs/msg/Empty",
            text: "",
            deps: &[],
        };
        // std_msgs/msg/Empty's hash in Jazzy's std_msgs.
        assert_eq!(
            type_hash(&empty).unwrap(),
            "RIHS01_20b625256f32d5dbc0d04fee44f43c41e51c70d3502f84b4a08e7a9c26a96312"
        );
    }
}

#[cfg(test)]
mod doc {
    /// docs/topics.md lists our own types' hashes (what `ros2 topic info -v` and rosbag2 show): each
    /// row is what [`super::type_hash`] computes.
    #[test]
    fn the_topics_reference_lists_our_types_hashes() {
        let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/topics.md")).unwrap();
        for def in crate::all_definitions() {
            if def.package() != "plantstereo_msgs" {
                continue;
            }
            let hash = super::type_hash(def).unwrap();
            let row = format!("| `{}` | `{hash}` |", def.type_name);
            assert!(doc.contains(&row), "docs/topics.md lacks the row {row}");
        }
    }
}
