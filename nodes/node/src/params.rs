//! Node parameters: ROS 2 parameter files and `-p` overrides, merged, into a typed struct.
//!
//! Layers, each overriding the ones before it key by key: built-in defaults (if the node has
//! any), each `--params-file` in command-line order, then each `-p` in command-line order.
//!
//! A parameters file is ROS 2 YAML: node keys, which may be nested namespaces and may use the
//! wildcards `*` (one name token) and `**` (any number of tokens), hold `ros__parameters`:
//!
//! ```yaml
//! /**:                 # every node
//!   ros__parameters: {use_sim_time: false}
//! /plant:              # the node /plant ("plant:" is the same)
//!   ros__parameters:
//!     pressure: {tau_s: 0.05}     # nested: the parameter pressure.tau_s
//!     pressure.supply_pa: 6.0e5   # dotted names are the same as nesting
//! /sim:
//!   plant:             # the node /sim/plant
//!     ros__parameters: {}
//! ```
//!
//! Sections that match the node apply in file order. The merged set is then deserialized
//! into the node's struct `T` (use `#[serde(deny_unknown_fields)]` so that a misspelt key is an
//! error); an error names where the offending value came from, the node and the key:
//! `params/plant.yaml: node plant: key pressure.tau_s: expected a number, got "x"`.
//!
//! [`STANDARD_PARAMETERS`] (`use_sim_time`) are accepted by every node and kept out of `T`.

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

use serde::de::DeserializeOwned;
use serde_norway::{Mapping, Value};

use crate::args::{ParamOverride, RosArgs};
use crate::names::NodeIdentity;

/// Parameters every node accepts; they are not part of the node's own struct.
pub const STANDARD_PARAMETERS: &[&str] = &["use_sim_time"];

/// A parameter problem, naming where it came from (file or command line), the node and the
/// key where they are known.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParamError {
    /// The file (as given on the command line), `command line (-p ...)` or `built-in defaults`.
    pub origin: String,
    /// The node, as `plant` or `/ns/plant`.
    pub node: Option<String>,
    /// The dotted parameter name.
    pub key: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.origin)?;
        if let Some(node) = &self.node {
            write!(f, ": node {node}")?;
        }
        if let Some(key) = &self.key {
            write!(f, ": key {key}")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ParamError {}

/// The merged parameters of one node.
#[derive(Debug, Clone)]
pub struct Parameters {
    node: NodeIdentity,
    values: Mapping,
    /// Dotted leaf name -> origin of its current value.
    sources: BTreeMap<String, String>,
    /// Every origin that was layered, in order.
    layers: Vec<String>,
}

impl Parameters {
    /// No parameters yet, for `node`.
    pub fn new(node: &NodeIdentity) -> Parameters {
        Parameters {
            node: node.clone(),
            values: Mapping::new(),
            sources: BTreeMap::new(),
            layers: Vec::new(),
        }
    }

    /// The parameters the command line gives `node`: each `--params-file`, then each `-p`.
    pub fn load(node: &NodeIdentity, args: &RosArgs) -> Result<Parameters, ParamError> {
        let mut p = Parameters::new(node);
        p.add_args(args)?;
        Ok(p)
    }

    /// Like [`Parameters::load`], on top of built-in defaults given as parameters-file text
    /// (`defaults_origin` names them in errors).
    pub fn load_with_defaults(
        node: &NodeIdentity,
        args: &RosArgs,
        defaults_origin: &str,
        defaults_yaml: &str,
    ) -> Result<Parameters, ParamError> {
        let mut p = Parameters::new(node);
        p.add_file_text(defaults_origin, defaults_yaml)?;
        p.add_args(args)?;
        Ok(p)
    }

    /// Layers the `--params-file` files, then the `-p` overrides, of `args`.
    pub fn add_args(&mut self, args: &RosArgs) -> Result<(), ParamError> {
        for file in &args.params_files {
            self.add_file(file)?;
        }
        for o in &args.params {
            self.add_override(o)?;
        }
        Ok(())
    }

    /// Layers a parameters file.
    pub fn add_file(&mut self, path: &Path) -> Result<(), ParamError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ParamError {
            origin: origin.clone(),
            node: None,
            key: None,
            message: format!("cannot read: {e}"),
        })?;
        self.add_file_text(&origin, &text)
    }

    /// Layers parameters-file text; `origin` names it in errors.
    pub fn add_file_text(&mut self, origin: &str, text: &str) -> Result<(), ParamError> {
        let file_error = |key: Option<String>, message: String| ParamError {
            origin: origin.to_string(),
            node: None,
            key,
            message,
        };
        let doc: Value = serde_norway::from_str(text)
            .map_err(|e| file_error(None, format!("not valid YAML: {e}")))?;
        let mut sections = Vec::new();
        match &doc {
            Value::Null => {}
            Value::Mapping(m) => walk_node_keys(m, &mut Vec::new(), &mut sections)
                .map_err(|(key, msg)| file_error(Some(key), msg))?,
            _ => {
                return Err(file_error(
                    None,
                    "expected a mapping of node names to ros__parameters".to_string(),
                ))
            }
        }
        let fqn = self.node.fully_qualified_name();
        let node_tokens: Vec<&str> = fqn.split('/').filter(|t| !t.is_empty()).collect();
        self.layers.push(origin.to_string());
        for (pattern, section) in sections {
            let pattern_tokens: Vec<&str> = pattern.iter().map(String::as_str).collect();
            if !match_tokens(&pattern_tokens, &node_tokens) {
                continue;
            }
            match section {
                Value::Null => {}
                Value::Mapping(m) => self.set_mapping(&[], m, origin)?,
                _ => {
                    return Err(ParamError {
                        origin: origin.to_string(),
                        node: Some(self.node.to_string()),
                        key: None,
                        message: format!(
                            "ros__parameters of /{} is not a mapping",
                            pattern.join("/")
                        ),
                    })
                }
            }
        }
        Ok(())
    }

    /// Layers the content of a `ros__parameters` section directly.
    pub fn add_section(&mut self, origin: &str, section: &Mapping) -> Result<(), ParamError> {
        self.layers.push(origin.to_string());
        self.set_mapping(&[], section, origin)
    }

    /// Layers one `-p` override, if it applies to this node.
    pub fn add_override(&mut self, o: &ParamOverride) -> Result<(), ParamError> {
        if o.node.as_deref().is_some_and(|n| n != self.node.name()) {
            return Ok(());
        }
        let origin = format!("command line (-p {})", o.text);
        self.layers.push(origin.clone());
        let path: Vec<String> = o.name.split('.').map(str::to_string).collect();
        self.set(&path, o.value.clone(), &origin)
    }

    /// Sets the dotted parameter `name` to `value`, as a layer of its own named `origin`
    /// (e.g. a parameter service): for online changes, which are then checked like
    /// start-up values, with errors naming `origin`.
    pub fn set_value(&mut self, name: &str, value: Value, origin: &str) -> Result<(), ParamError> {
        let path: Vec<String> = name.split('.').map(str::to_string).collect();
        if path.iter().any(String::is_empty) {
            return Err(ParamError {
                origin: origin.to_string(),
                node: Some(self.node.to_string()),
                key: Some(name.to_string()),
                message: "bad parameter name".to_string(),
            });
        }
        if !self.layers.iter().any(|l| l == origin) {
            self.layers.push(origin.to_string());
        }
        self.set(&path, value, origin)
    }

    /// The node these parameters are for.
    pub fn node(&self) -> &NodeIdentity {
        &self.node
    }

    /// Every parameter as a nested YAML mapping (standard parameters included).
    pub fn values(&self) -> &Mapping {
        &self.values
    }

    /// The value of the dotted parameter `name`, if set.
    pub fn get(&self, name: &str) -> Option<&Value> {
        let mut cur = &self.values;
        let mut parts = name.split('.').peekable();
        while let Some(part) = parts.next() {
            let v = cur.get(part)?;
            if parts.peek().is_none() {
                return Some(v);
            }
            cur = v.as_mapping()?;
        }
        None
    }

    /// The dotted names of every parameter set, with where each value came from.
    pub fn sources(&self) -> impl Iterator<Item = (&str, &str)> {
        self.sources.iter().map(|(k, v)| (k.as_str(), v.as_str()))
    }

    /// The standard parameter `use_sim_time` (default false).
    pub fn use_sim_time(&self) -> Result<bool, ParamError> {
        match self.values.get("use_sim_time") {
            None => Ok(false),
            Some(Value::Bool(b)) => Ok(*b),
            Some(other) => Err(self.error_at(
                "use_sim_time",
                format!("expected true or false, got {}", describe_value(other)),
            )),
        }
    }

    /// Deserializes the node's own parameters (all but [`STANDARD_PARAMETERS`]) into `T`.
    pub fn typed<T: DeserializeOwned>(&self) -> Result<T, ParamError> {
        self.typed_where(|k| !STANDARD_PARAMETERS.contains(&k))
    }

    /// Deserializes only the top-level parameters named in `keys` into `T`: for a node whose
    /// parameters are two structs, e.g. its own settings and a library's (which cannot be
    /// `#[serde(flatten)]`ed together with `deny_unknown_fields`).
    pub fn typed_only<T: DeserializeOwned>(&self, keys: &[&str]) -> Result<T, ParamError> {
        self.typed_where(|k| keys.contains(&k))
    }

    /// Deserializes the node's own parameters except the top-level ones named in `keys` (and
    /// [`STANDARD_PARAMETERS`]) into `T`; the complement of [`Parameters::typed_only`].
    pub fn typed_except<T: DeserializeOwned>(&self, keys: &[&str]) -> Result<T, ParamError> {
        self.typed_where(|k| !keys.contains(&k) && !STANDARD_PARAMETERS.contains(&k))
    }

    fn typed_where<T: DeserializeOwned>(
        &self,
        keep: impl Fn(&str) -> bool,
    ) -> Result<T, ParamError> {
        let mut own = self.values.clone();
        own.retain(|k, _| k.as_str().is_some_and(&keep));
        serde_path_to_error::deserialize::<_, T>(Value::Mapping(own)).map_err(|e| {
            let path = e.path().to_string();
            let message = humanize(&e.inner().to_string());
            // An unknown key is reported by serde at its parent: name the key itself.
            // serde_path_to_error puts an unknown key in the path already; make sure of it.
            let path = if path == "." { String::new() } else { path };
            let key = match unknown_field(&message) {
                Some(field) if path.is_empty() => field.to_string(),
                Some(field) if path == field || path.ends_with(&format!(".{field}")) => path,
                Some(field) => format!("{path}.{field}"),
                None => path,
            };
            let message = if unknown_field(&message).is_some() {
                format!(
                    "unknown key ({})",
                    message.trim_start_matches("unknown field ")
                )
            } else {
                message
            };
            if key.is_empty() {
                ParamError {
                    origin: self.all_origins(),
                    node: Some(self.node.to_string()),
                    key: None,
                    message,
                }
            } else {
                self.error_at(&key, message)
            }
        })
    }

    /// An error about the parameter `key` (dotted), naming where its value came from: for
    /// checks a node makes after [`Parameters::typed`] (ranges, consistency).
    pub fn error_at(&self, key: &str, message: impl Into<String>) -> ParamError {
        ParamError {
            origin: self.origin_of(key).unwrap_or_else(|| self.all_origins()),
            node: Some(self.node.to_string()),
            key: Some(key.to_string()),
            message: message.into(),
        }
    }

    /// Where the value at dotted `key` (or below it, or the nearest above it) came from.
    fn origin_of(&self, key: &str) -> Option<String> {
        let key = key.split('[').next().unwrap_or(key);
        if let Some(o) = self.sources.get(key) {
            return Some(o.clone());
        }
        let below = format!("{key}.");
        if let Some((_, o)) = self
            .sources
            .iter()
            .rev()
            .find(|(k, _)| k.starts_with(&below))
        {
            return Some(o.clone());
        }
        let mut k = key;
        while let Some((parent, _)) = k.rsplit_once('.') {
            if let Some(o) = self.sources.get(parent) {
                return Some(o.clone());
            }
            k = parent;
        }
        None
    }

    fn all_origins(&self) -> String {
        if self.layers.is_empty() {
            "parameters (none given)".to_string()
        } else {
            let mut seen: Vec<&str> = Vec::new();
            for l in &self.layers {
                if !seen.contains(&l.as_str()) {
                    seen.push(l);
                }
            }
            seen.join(", ")
        }
    }

    fn set_mapping(
        &mut self,
        prefix: &[String],
        m: &Mapping,
        origin: &str,
    ) -> Result<(), ParamError> {
        for (k, v) in m {
            let Some(k) = k.as_str() else {
                return Err(ParamError {
                    origin: origin.to_string(),
                    node: Some(self.node.to_string()),
                    key: Some(prefix.join(".")).filter(|s| !s.is_empty()),
                    message: format!("parameter names must be strings, got {}", describe_value(k)),
                });
            };
            let mut path = prefix.to_vec();
            for part in k.split('.') {
                if part.is_empty() {
                    return Err(ParamError {
                        origin: origin.to_string(),
                        node: Some(self.node.to_string()),
                        key: Some(k.to_string()),
                        message: "bad parameter name".to_string(),
                    });
                }
                path.push(part.to_string());
            }
            self.set(&path, v.clone(), origin)?;
        }
        Ok(())
    }

    fn set(&mut self, path: &[String], value: Value, origin: &str) -> Result<(), ParamError> {
        if let Value::Mapping(m) = &value {
            if !m.is_empty() {
                return self.set_mapping(path, m, origin);
            }
        }
        let dotted = path.join(".");
        // A value replaces whatever was at or below its name.
        let below = format!("{dotted}.");
        self.sources.retain(|k, _| !k.starts_with(&below));
        let mut cur = &mut self.values;
        for (i, part) in path.iter().enumerate() {
            let key = Value::String(part.clone());
            if i + 1 == path.len() {
                cur.insert(key, value);
                break;
            }
            if !cur.get(&key).is_some_and(Value::is_mapping) {
                // A leaf turns into a namespace: its old value goes.
                self.sources.remove(&path[..=i].join("."));
                cur.insert(key.clone(), Value::Mapping(Mapping::new()));
            }
            cur = cur
                .get_mut(&key)
                .and_then(Value::as_mapping_mut)
                .expect("just made a mapping");
        }
        self.sources.insert(dotted, origin.to_string());
        Ok(())
    }
}

/// Collects `(node pattern tokens, ros__parameters value)` from a parameters file.
fn walk_node_keys<'a>(
    m: &'a Mapping,
    path: &mut Vec<String>,
    out: &mut Vec<(Vec<String>, &'a Value)>,
) -> Result<(), (String, String)> {
    for (k, v) in m {
        let Some(k) = k.as_str() else {
            return Err((
                format!("/{}", path.join("/")),
                format!("node names must be strings, got {}", describe_value(k)),
            ));
        };
        if k == "ros__parameters" {
            if path.is_empty() {
                return Err((
                    k.to_string(),
                    "ros__parameters must be under a node name (e.g. /**:)".to_string(),
                ));
            }
            out.push((path.clone(), v));
            continue;
        }
        let tokens: Vec<String> = k
            .split('/')
            .filter(|t| !t.is_empty())
            .map(str::to_string)
            .collect();
        let n = tokens.len();
        path.extend(tokens);
        match v {
            Value::Mapping(inner) => walk_node_keys(inner, path, out)?,
            _ => {
                return Err((
                    format!("/{}", path.join("/")),
                    "expected a node name or namespace holding ros__parameters".to_string(),
                ))
            }
        }
        path.truncate(path.len() - n);
    }
    Ok(())
}

/// Matches node-name tokens against a pattern: `**` any number of tokens, `*` one token, and
/// `*` inside a token any characters.
fn match_tokens(pattern: &[&str], name: &[&str]) -> bool {
    match pattern.split_first() {
        None => name.is_empty(),
        Some((&"**", rest)) => (0..=name.len()).any(|i| match_tokens(rest, &name[i..])),
        Some((p, rest)) => match name.split_first() {
            Some((n, name_rest)) => match_glob(p, n) && match_tokens(rest, name_rest),
            None => false,
        },
    }
}

fn match_glob(pattern: &str, s: &str) -> bool {
    match pattern.split_once('*') {
        None => pattern == s,
        Some((head, tail)) => {
            let Some(rest) = s.strip_prefix(head) else {
                return false;
            };
            (0..=rest.len())
                .filter(|&i| rest.is_char_boundary(i))
                .any(|i| match_glob(tail, &rest[i..]))
        }
    }
}

/// `unknown field `x`, expected ...` → `x`.
fn unknown_field(message: &str) -> Option<&str> {
    let rest = message.strip_prefix("unknown field `")?;
    rest.split_once('`').map(|(f, _)| f)
}

/// Rewrites serde's `invalid type: string "x", expected f64` as `expected a number, got "x"`.
fn humanize(message: &str) -> String {
    let body = message
        .strip_prefix("invalid type: ")
        .or_else(|| message.strip_prefix("invalid value: "));
    let Some((got, expected)) = body.and_then(|b| b.rsplit_once(", expected ")) else {
        return message.to_string();
    };
    let got = if let Some(s) = got.strip_prefix("string ") {
        s.to_string()
    } else if let Some(rest) = ["integer ", "floating point ", "boolean "]
        .iter()
        .find_map(|p| got.strip_prefix(p))
    {
        rest.trim_matches('`').to_string()
    } else {
        match got {
            "map" => "a mapping".to_string(),
            "sequence" => "a list".to_string(),
            "unit value" => "null".to_string(),
            other => other.to_string(),
        }
    };
    let expected = match expected {
        "f64" | "f32" => "a number".to_string(),
        "u8" | "u16" | "u32" | "u64" | "usize" => "a non-negative integer".to_string(),
        "i8" | "i16" | "i32" | "i64" | "isize" => "an integer".to_string(),
        "a boolean" => "true or false".to_string(),
        other => other.to_string(),
    };
    format!("expected {expected}, got {got}")
}

/// A short description of a YAML value for messages.
fn describe_value(v: &Value) -> String {
    match v {
        Value::Null => "null".to_string(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => n.to_string(),
        Value::String(s) => format!("{s:?}"),
        Value::Sequence(_) => "a list".to_string(),
        Value::Mapping(_) => "a mapping".to_string(),
        Value::Tagged(t) => format!("a value tagged {}", t.tag),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn token_matching() {
        assert!(match_tokens(&["**"], &["plant"]));
        assert!(match_tokens(&["**"], &["a", "b", "plant"]));
        assert!(match_tokens(&["**", "plant"], &["plant"]));
        assert!(match_tokens(&["**", "plant"], &["sim", "plant"]));
        assert!(!match_tokens(&["**", "plant"], &["sim", "plants"]));
        assert!(match_tokens(&["*"], &["plant"]));
        assert!(!match_tokens(&["*"], &["sim", "plant"]));
        assert!(match_tokens(&["sim", "*"], &["sim", "plant"]));
        assert!(match_tokens(&["pl*t"], &["plant"]));
        assert!(!match_tokens(&["plant"], &["sim", "plant"]));
    }

    #[test]
    fn humanized_messages() {
        assert_eq!(
            humanize("invalid type: string \"x\", expected f64"),
            "expected a number, got \"x\""
        );
        assert_eq!(
            humanize("invalid type: floating point `1.5`, expected u32"),
            "expected a non-negative integer, got 1.5"
        );
        assert_eq!(humanize("missing field `tau_s`"), "missing field `tau_s`");
    }
}
