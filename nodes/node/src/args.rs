//! The ROS 2 command line: `NODE_ARGS... --ros-args ROS_ARGS... [-- NODE_ARGS...]`.
//!
//! As in rcl, the ROS arguments begin at `--ros-args` and run to a lone `--` or to the end;
//! everything outside them belongs to the node. Several `--ros-args` sections may appear.
//! Inside a section:
//!
//! | argument | meaning |
//! |---|---|
//! | `-r`, `--remap [NODE:]FROM:=TO` | topic remap (`FROM`, `TO` resolved as topic names) |
//! | `-r [NODE:]__node:=NAME` (or `__name`) | node name |
//! | `-r [NODE:]__ns:=NAMESPACE` | node namespace |
//! | `-p`, `--param [NODE:]NAME:=VALUE` | parameter override; `VALUE` is YAML (`1`, `1.5`, `true`, `[1, 2]`, `x`) |
//! | `--params-file FILE` | a ROS 2 parameters file; later files override earlier ones, `-p` overrides all |
//! | `--log-level [LOGGER:=]LEVEL` | `debug`, `info`, `warn`, `error` or `fatal`; with a logger name, for that logger only |
//! | `-e`, `--enclave VALUE` | accepted and kept (security enclaves are not used) |
//! | `--log-config-file FILE`, `--log-file-name NAME` | accepted and ignored |
//! | `--enable-/--disable-rosout-logs`, `-stdout-logs`, `-external-lib-logs` | accepted and ignored |
//!
//! Anything else inside a section is an error, as rclcpp makes it.

use std::ffi::OsString;
use std::fmt;
use std::path::PathBuf;

use serde_norway::Value;

/// A remap rule `[NODE:]FROM:=TO` from `-r`.
#[derive(Debug, Clone, PartialEq)]
pub struct Remap {
    /// The node the rule is limited to (`NODE:` prefix), if any.
    pub node: Option<String>,
    /// What to match: a topic name, or `__node` / `__ns`.
    pub from: String,
    /// The replacement.
    pub to: String,
}

/// A parameter override `[NODE:]NAME:=VALUE` from `-p`.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamOverride {
    /// The node the override is limited to, if any.
    pub node: Option<String>,
    /// The parameter name, dotted for nested parameters (`pressure.tau_s`).
    pub name: String,
    /// The value, parsed as YAML.
    pub value: Value,
    /// The argument as written, for error messages.
    pub text: String,
}

/// Severity for `--log-level`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum LogLevel {
    /// `debug`.
    Debug,
    /// `info`.
    Info,
    /// `warn`.
    Warn,
    /// `error`, and `fatal`, which the `log` crate does not have.
    Error,
}

impl LogLevel {
    /// Parses `debug`, `info`, `warn`/`warning`, `error`, `fatal` (any case).
    pub fn parse(s: &str) -> Option<LogLevel> {
        match s.to_ascii_lowercase().as_str() {
            "debug" => Some(LogLevel::Debug),
            "info" => Some(LogLevel::Info),
            "warn" | "warning" => Some(LogLevel::Warn),
            "error" | "fatal" => Some(LogLevel::Error),
            _ => None,
        }
    }

    /// The matching `log` crate filter.
    pub fn to_filter(self) -> log::LevelFilter {
        match self {
            LogLevel::Debug => log::LevelFilter::Debug,
            LogLevel::Info => log::LevelFilter::Info,
            LogLevel::Warn => log::LevelFilter::Warn,
            LogLevel::Error => log::LevelFilter::Error,
        }
    }
}

/// A `--log-level` argument: for every logger, or for one (`LOGGER:=LEVEL`).
#[derive(Debug, Clone, PartialEq)]
pub struct LogLevelArg {
    /// The logger name (a `log` target prefix, e.g. `rustdds`), or `None` for the default.
    pub logger: Option<String>,
    /// The level.
    pub level: LogLevel,
}

/// A command line that is not a valid ROS 2 command line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArgsError {
    /// An option without its value.
    #[error("command line: {0} needs a value")]
    MissingValue(String),
    /// An argument inside `--ros-args` that ROS 2 does not know.
    #[error("command line: unknown ROS argument {0:?} (after --ros-args)")]
    Unknown(String),
    /// A malformed remap, parameter or log level.
    #[error("command line: {option} {value:?}: {reason}")]
    Malformed {
        /// `-r`, `-p`, `--log-level`.
        option: String,
        /// The value as given.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An argument that is not valid UTF-8.
    #[error("command line: argument {0:?} is not valid UTF-8")]
    NotUtf8(OsString),
}

/// The parsed command line of a node.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// The node's own arguments (outside `--ros-args` sections), without the program name.
    pub node_args: Vec<String>,
    /// Remap rules in command-line order, `__node` and `__ns` rules included.
    pub remaps: Vec<Remap>,
    /// `-p` overrides in command-line order.
    pub params: Vec<ParamOverride>,
    /// `--params-file` files in command-line order.
    pub params_files: Vec<PathBuf>,
    /// `--log-level` arguments in command-line order.
    pub log_levels: Vec<LogLevelArg>,
    /// `--enclave`, if given.
    pub enclave: Option<String>,
}

impl RosArgs {
    /// Parses this process's command line (the program name is skipped).
    pub fn from_env() -> Result<RosArgs, ArgsError> {
        let args = std::env::args_os()
            .skip(1)
            .map(|a| a.into_string().map_err(ArgsError::NotUtf8))
            .collect::<Result<Vec<String>, _>>()?;
        RosArgs::parse(args)
    }

    /// Parses a command line given without the program name.
    pub fn parse<I, S>(args: I) -> Result<RosArgs, ArgsError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut out = RosArgs::default();
        let mut in_ros = false;
        let mut it = args.into_iter().map(Into::into);
        while let Some(arg) = it.next() {
            if arg == "--ros-args" {
                in_ros = true;
                continue;
            }
            if !in_ros {
                out.node_args.push(arg);
                continue;
            }
            let mut value = |opt: &str| {
                it.next()
                    .ok_or_else(|| ArgsError::MissingValue(opt.to_string()))
            };
            match arg.as_str() {
                "--" => in_ros = false,
                "-r" | "--remap" => {
                    let v = value(&arg)?;
                    out.remaps.push(parse_remap(&arg, &v)?);
                }
                "-p" | "--param" => {
                    let v = value(&arg)?;
                    out.params.push(parse_param(&arg, &v)?);
                }
                "--params-file" => out.params_files.push(PathBuf::from(value(&arg)?)),
                "--log-level" => {
                    let v = value(&arg)?;
                    out.log_levels.push(parse_log_level(&arg, &v)?);
                }
                "-e" | "--enclave" => out.enclave = Some(value(&arg)?),
                "--log-config-file" | "--log-file-name" => {
                    value(&arg)?;
                }
                "--enable-rosout-logs"
                | "--disable-rosout-logs"
                | "--enable-stdout-logs"
                | "--disable-stdout-logs"
                | "--enable-external-lib-logs"
                | "--disable-external-lib-logs" => {}
                _ => return Err(ArgsError::Unknown(arg)),
            }
        }
        Ok(out)
    }

    /// The node name: the first `__node` rule that applies (an unprefixed one, or one prefixed
    /// with `default`), else `default`.
    pub fn node_name<'a>(&'a self, default: &'a str) -> &'a str {
        self.first_special(&["__node", "__name"], default)
            .unwrap_or(default)
    }

    /// The namespace as given by the first `__ns` rule that applies to the node of original
    /// name `default_name`, if any (not yet made absolute).
    pub fn namespace(&self, default_name: &str) -> Option<&str> {
        self.first_special(&["__ns"], default_name)
    }

    fn first_special(&self, keys: &[&str], node: &str) -> Option<&str> {
        self.remaps
            .iter()
            .find(|r| {
                keys.contains(&r.from.as_str()) && r.node.as_deref().is_none_or(|n| n == node)
            })
            .map(|r| r.to.as_str())
    }

    /// The topic remap rules (all rules but `__node`, `__name`, `__ns`).
    pub fn topic_remaps(&self) -> impl Iterator<Item = &Remap> {
        self.remaps
            .iter()
            .filter(|r| !matches!(r.from.as_str(), "__node" | "__name" | "__ns"))
    }
}

impl fmt::Display for RosArgs {
    /// The ROS part as a command line again (`--ros-args ...`), for logs.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "--ros-args")?;
        for r in &self.remaps {
            match &r.node {
                Some(n) => write!(f, " -r {n}:{}:={}", r.from, r.to)?,
                None => write!(f, " -r {}:={}", r.from, r.to)?,
            }
        }
        for p in &self.params_files {
            write!(f, " --params-file {}", p.display())?;
        }
        for p in &self.params {
            write!(f, " -p {}", p.text)?;
        }
        Ok(())
    }
}

/// Splits `[NODE:]LHS:=RHS`.
fn split_rule<'a>(
    option: &str,
    text: &'a str,
) -> Result<(Option<&'a str>, &'a str, &'a str), ArgsError> {
    let malformed = |reason: &str| ArgsError::Malformed {
        option: option.to_string(),
        value: text.to_string(),
        reason: reason.to_string(),
    };
    let (lhs, rhs) = text
        .split_once(":=")
        .ok_or_else(|| malformed("expected FROM:=TO"))?;
    let (node, lhs) = match lhs.split_once(':') {
        Some((node, rest)) => (Some(node), rest),
        None => (None, lhs),
    };
    if let Some(node) = node {
        if !is_valid_base_name(node) {
            return Err(malformed("the node-name prefix is not a valid node name"));
        }
    }
    if lhs.is_empty() {
        return Err(malformed("empty left-hand side"));
    }
    Ok((node, lhs, rhs))
}

fn parse_remap(option: &str, text: &str) -> Result<Remap, ArgsError> {
    let (node, from, to) = split_rule(option, text)?;
    if to.is_empty() {
        return Err(ArgsError::Malformed {
            option: option.to_string(),
            value: text.to_string(),
            reason: "empty replacement".to_string(),
        });
    }
    Ok(Remap {
        node: node.map(str::to_string),
        from: from.to_string(),
        to: to.to_string(),
    })
}

fn parse_param(option: &str, text: &str) -> Result<ParamOverride, ArgsError> {
    let (node, name, value) = split_rule(option, text)?;
    let malformed = |reason: String| ArgsError::Malformed {
        option: option.to_string(),
        value: text.to_string(),
        reason,
    };
    if name.split('.').any(str::is_empty) {
        return Err(malformed("bad parameter name".to_string()));
    }
    if value.trim().is_empty() {
        return Err(malformed("empty value".to_string()));
    }
    let value: Value =
        serde_norway::from_str(value).map_err(|e| malformed(format!("value is not YAML: {e}")))?;
    Ok(ParamOverride {
        node: node.map(str::to_string),
        name: name.to_string(),
        value,
        text: text.to_string(),
    })
}

fn parse_log_level(option: &str, text: &str) -> Result<LogLevelArg, ArgsError> {
    let (logger, level) = match text.split_once(":=") {
        Some((logger, level)) => (Some(logger.to_string()), level),
        None => (None, text),
    };
    let level = LogLevel::parse(level).ok_or_else(|| ArgsError::Malformed {
        option: option.to_string(),
        value: text.to_string(),
        reason: "expected debug, info, warn, error or fatal".to_string(),
    })?;
    Ok(LogLevelArg { logger, level })
}

/// A valid node name / name token: `[A-Za-z_][A-Za-z0-9_]*`.
pub(crate) fn is_valid_base_name(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}
