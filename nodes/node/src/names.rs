//! ROS 2 names: node identity, topic name expansion and remapping, as rcl does them.
//!
//! - An absolute name (`/a/b`) stays as it is.
//! - A relative name (`a/b`) is put in the node's namespace (`/ns/a/b`).
//! - `~` is the node's private namespace: `~` is `/ns/node`, `~/a` is `/ns/node/a`.
//! - Remap rules are tried in command-line order after expansion: both sides of a rule are
//!   expanded the same way, the first rule whose left side equals the expanded name wins, and
//!   the name becomes the rule's expanded right side.
//!
//! Substitutions (`{node}`, `{ns}`) are not supported and give an error.

use std::fmt;

use crate::args::{is_valid_base_name, Remap, RosArgs};

/// A name that is not a valid ROS 2 name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid ROS name {name:?}: {reason}")]
pub struct NameError {
    /// The name as given.
    pub name: String,
    /// What is wrong with it.
    pub reason: String,
}

fn name_error(name: &str, reason: impl Into<String>) -> NameError {
    NameError {
        name: name.to_string(),
        reason: reason.into(),
    }
}

/// A node's name and namespace, both valid.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeIdentity {
    name: String,
    namespace: String,
}

impl NodeIdentity {
    /// A node `name` in `namespace`. A relative namespace is made absolute (`ns` → `/ns`), a
    /// trailing slash is removed, an empty namespace is `/`.
    pub fn new(name: &str, namespace: &str) -> Result<NodeIdentity, NameError> {
        if !is_valid_base_name(name) {
            return Err(name_error(
                name,
                "a node name must match [A-Za-z_][A-Za-z0-9_]*",
            ));
        }
        let mut ns = String::new();
        if !namespace.starts_with('/') {
            ns.push('/');
        }
        ns.push_str(namespace);
        while ns.len() > 1 && ns.ends_with('/') {
            ns.pop();
        }
        if ns != "/" {
            validate_absolute(&ns).map_err(|e| name_error(namespace, e.reason))?;
        }
        Ok(NodeIdentity {
            name: name.to_string(),
            namespace: ns,
        })
    }

    /// The node identity that the command line gives a node whose default name is `default`:
    /// `__node` and `__ns` rules applied.
    pub fn from_args(default: &str, args: &RosArgs) -> Result<NodeIdentity, NameError> {
        NodeIdentity::new(
            args.node_name(default),
            args.namespace(default).unwrap_or("/"),
        )
    }

    /// The node's name, e.g. `plant`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The node's absolute namespace, `/` for the root namespace.
    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// The fully qualified name, e.g. `/plant` or `/sim/plant`.
    pub fn fully_qualified_name(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.name)
        } else {
            format!("{}/{}", self.namespace, self.name)
        }
    }
}

impl fmt::Display for NodeIdentity {
    /// The name in messages: `plant` in the root namespace, else `/ns/plant`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.namespace == "/" {
            f.write_str(&self.name)
        } else {
            write!(f, "{}/{}", self.namespace, self.name)
        }
    }
}

/// Expands a topic name for `node`: namespace for relative names, `~` for the node's private
/// namespace. The result is absolute and validated.
pub fn expand_topic_name(name: &str, node: &NodeIdentity) -> Result<String, NameError> {
    if name.is_empty() {
        return Err(name_error(name, "empty name"));
    }
    if name.contains('{') || name.contains('}') {
        return Err(name_error(name, "substitutions ({...}) are not supported"));
    }
    let expanded = if name == "~" {
        node.fully_qualified_name()
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{}/{rest}", node.fully_qualified_name())
    } else if name.starts_with('~') {
        return Err(name_error(name, "~ must be followed by / or stand alone"));
    } else if name.starts_with('/') {
        name.to_string()
    } else if node.namespace == "/" {
        format!("/{name}")
    } else {
        format!("{}/{name}", node.namespace)
    };
    validate_absolute(&expanded).map_err(|e| name_error(name, e.reason))?;
    Ok(expanded)
}

/// Checks an absolute name: `/tok/tok/...`, each token `[A-Za-z_][A-Za-z0-9_]*` without `__`;
/// no empty tokens, no trailing slash.
fn validate_absolute(name: &str) -> Result<(), NameError> {
    let rest = name
        .strip_prefix('/')
        .ok_or_else(|| name_error(name, "not absolute"))?;
    if rest.is_empty() {
        return Err(name_error(name, "no name after /"));
    }
    for tok in rest.split('/') {
        if tok.is_empty() {
            return Err(name_error(name, "empty token (// or trailing /)"));
        }
        if !is_valid_base_name(tok) {
            return Err(name_error(
                name,
                format!("token {tok:?} must match [A-Za-z_][A-Za-z0-9_]*"),
            ));
        }
        if tok.contains("__") {
            return Err(name_error(name, format!("token {tok:?} contains __")));
        }
    }
    Ok(())
}

/// Resolves topic names for one node: expansion, then the command line's remap rules.
#[derive(Debug, Clone)]
pub struct Resolver {
    node: NodeIdentity,
    rules: Vec<Remap>,
}

impl Resolver {
    /// A resolver for `node` with the topic rules of `args`.
    pub fn new(node: NodeIdentity, args: &RosArgs) -> Resolver {
        Resolver {
            node,
            rules: args.topic_remaps().cloned().collect(),
        }
    }

    /// The node this resolver is for.
    pub fn node(&self) -> &NodeIdentity {
        &self.node
    }

    /// Expands `name` and applies the first matching remap rule.
    pub fn resolve(&self, name: &str) -> Result<String, NameError> {
        let expanded = expand_topic_name(name, &self.node)?;
        for rule in &self.rules {
            if rule.node.as_deref().is_some_and(|n| n != self.node.name) {
                continue;
            }
            // As in rcl, a rule whose left side does not expand is skipped.
            let Ok(from) = expand_topic_name(&rule.from, &self.node) else {
                continue;
            };
            if from == expanded {
                return expand_topic_name(&rule.to, &self.node);
            }
        }
        Ok(expanded)
    }
}
