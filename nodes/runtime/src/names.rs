//! Topic name resolution as rcl does it: relative names join the node namespace, `~` is the node's own
//! name, and `-r` remap rules (themselves resolved) replace a whole resolved name; first match wins.

use crate::args::Remap;

/// Why a topic name is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("topic name '{name}' is invalid: {reason}")]
pub struct NameError {
    pub name: String,
    pub reason: &'static str,
}

/// Who is resolving: the node's namespace and name, and the remap rules of its command line.
#[derive(Debug, Clone, PartialEq)]
pub struct NameResolver {
    pub namespace: String,
    pub node_name: String,
    pub remaps: Vec<Remap>,
}

impl NameResolver {
    pub fn new(namespace: &str, node_name: &str, remaps: Vec<Remap>) -> Self {
        let namespace = if namespace.is_empty() {
            "/".to_owned()
        } else {
            namespace.to_owned()
        };
        let namespace = if namespace.starts_with('/') {
            namespace
        } else {
            format!("/{namespace}")
        };
        NameResolver {
            namespace,
            node_name: node_name.to_owned(),
            remaps,
        }
    }

    /// Fully qualified node name, `/ns/node`.
    pub fn node_fqn(&self) -> String {
        join(&self.namespace, &self.node_name)
    }

    /// Expands a name (absolute, relative or `~`) without remapping.
    pub fn expand(&self, name: &str) -> Result<String, NameError> {
        let bad = |reason| NameError {
            name: name.to_owned(),
            reason,
        };
        if name.is_empty() {
            return Err(bad("empty"));
        }
        let expanded = if let Some(rest) = name.strip_prefix('~') {
            match rest {
                "" => self.node_fqn(),
                r if r.starts_with('/') => format!("{}{r}", self.node_fqn()),
                _ => return Err(bad("'~' must be followed by '/'")),
            }
        } else if name.starts_with('/') {
            name.to_owned()
        } else {
            join(&self.namespace, name)
        };
        if expanded.contains("//") || expanded.ends_with('/') && expanded != "/" {
            return Err(bad("repeated or trailing '/'"));
        }
        if !expanded
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/')
        {
            return Err(bad("only letters, digits, '_' and '/' are allowed"));
        }
        if expanded
            .split('/')
            .any(|t| t.starts_with(|c: char| c.is_ascii_digit()))
        {
            return Err(bad("a name token must not start with a digit"));
        }
        Ok(expanded)
    }

    /// Expands `name` and applies the first matching remap rule for this node.
    pub fn resolve(&self, name: &str) -> Result<String, NameError> {
        let expanded = self.expand(name)?;
        for rule in &self.remaps {
            if rule.node.as_deref().is_some_and(|n| n != self.node_name) {
                continue;
            }
            if self.expand(&rule.from)? == expanded {
                return self.expand(&rule.to);
            }
        }
        Ok(expanded)
    }
}

fn join(namespace: &str, name: &str) -> String {
    if namespace == "/" {
        format!("/{name}")
    } else {
        format!("{}/{name}", namespace.trim_end_matches('/'))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn remap(node: Option<&str>, from: &str, to: &str) -> Remap {
        Remap {
            node: node.map(String::from),
            from: from.into(),
            to: to.into(),
        }
    }

    #[test]
    fn expansion() {
        let r = NameResolver::new("/zed/zed_node", "stereo", vec![]);
        assert_eq!(
            r.expand("left/image_rect_color").unwrap(),
            "/zed/zed_node/left/image_rect_color"
        );
        assert_eq!(
            r.expand("/mechmind/depth_image").unwrap(),
            "/mechmind/depth_image"
        );
        assert_eq!(r.expand("~/disparity").unwrap(), "/zed/zed_node/stereo/disparity");
        let root = NameResolver::new("", "stereo", vec![]);
        assert_eq!(root.expand("chatter").unwrap(), "/chatter");
        assert_eq!(root.node_fqn(), "/stereo");
    }

    #[test]
    fn remaps_match_resolved_names() {
        let rules = vec![
            remap(Some("cloud"), "disparity", "/never"),
            remap(None, "left/image", "/zed/zed_node/left/image_rect_color"),
            remap(None, "/plantstereo/stereo/disparity", "stereo_disparity"),
        ];
        let r = NameResolver::new("/robot", "stereo", rules);
        assert_eq!(
            r.resolve("left/image").unwrap(),
            "/zed/zed_node/left/image_rect_color"
        );
        assert_eq!(
            r.resolve("/robot/left/image").unwrap(),
            "/zed/zed_node/left/image_rect_color"
        );
        assert_eq!(
            r.resolve("/plantstereo/stereo/disparity").unwrap(),
            "/robot/stereo_disparity"
        );
        assert_eq!(
            r.resolve("disparity").unwrap(),
            "/robot/disparity",
            "rule for another node ignored"
        );
    }

    #[test]
    fn invalid_names_are_rejected() {
        let r = NameResolver::new("/", "n", vec![]);
        for bad in ["", "a//b", "a/", "~x", "a-b", "3d/points", "a b"] {
            let err = r.expand(bad).unwrap_err();
            assert!(err.to_string().contains(&format!("'{bad}'")), "{err}");
        }
    }
}
