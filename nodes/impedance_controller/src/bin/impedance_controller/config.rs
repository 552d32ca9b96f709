//! The impedance_controller node's configuration: its own command-line arguments and
//! parameters, and the core's, all checked before the node joins DDS.

use pneumarm_impedance::ImpedanceParams;
use pneumarm_node::{ParamError, Parameters};
use serde::Deserialize;

/// The usage text for `--help`.
pub const USAGE: &str = "\
usage: impedance_controller [--lock-step] [--ros-args ...]

Position-based impedance control of one hand (eq. 2 of the paper): one instance per arm,
chosen by the namespace, e.g. `--ros-args -r __ns:=/left_arm` loads the
/left_arm/impedance_controller section of the built-in params/impedance.yaml.

Subscribes /joint_states, wrench, impedance_reference; publishes impedance_state
(relative names follow the namespace).

  --lock-step          one step per stamp t_k, once joint states, wrench and reference
                       stamped t_k have all arrived; the state is stamped t_k
                       (default: real time, every control_period_s of the node's clock,
                       /clock under use_sim_time, with the newest inputs)
  --ros-args ...       -r __node:=, -r __ns:=, -r FROM:=TO, -p NAME:=VALUE,
                       --params-file FILE (e.g. params/impedance.yaml), --log-level LEVEL

Parameters: the controller's, see params/impedance.yaml; of the node itself:
  input_timeout_s      real time: an input stamped longer ago than this (on the node's
                       clock) is stale, and the controller does not step (default 0.1)
  use_sim_time         standard
";

/// How the node is driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// On its own timer.
    RealTime,
    /// One step per complete set of inputs stamped alike.
    LockStep,
}

/// The node's own command-line arguments (before `--ros-args`).
#[derive(Debug, Clone, PartialEq)]
pub struct OwnArgs {
    /// `--lock-step`.
    pub mode: Mode,
    /// `--help`.
    pub help: bool,
}

impl OwnArgs {
    /// Parses the node's own arguments.
    pub fn parse(args: &[String]) -> Result<OwnArgs, String> {
        let mut out = OwnArgs {
            mode: Mode::RealTime,
            help: false,
        };
        for a in args {
            match a.as_str() {
                "--lock-step" => out.mode = Mode::LockStep,
                "-h" | "--help" => out.help = true,
                other => return Err(format!("unknown argument {other:?} (see --help)")),
            }
        }
        Ok(out)
    }
}

/// The parameters of the node itself; the rest are the controller's.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShellParams {
    /// Real time: inputs older than this on the node's clock are stale, s.
    #[serde(default = "default_input_timeout")]
    pub input_timeout_s: f64,
}

/// The top-level keys of [`ShellParams`].
pub const SHELL_KEYS: &[&str] = &["input_timeout_s"];

/// The parameters that cannot change while the node runs (the parameter services refuse
/// them): the arm, the control period (the model's discretisation) and the input timeout
/// (read once by the real-time loop).
pub const READ_ONLY_KEYS: &[&str] = &["arm", "control_period_s", "input_timeout_s"];

fn default_input_timeout() -> f64 {
    0.1
}

/// Everything the node needs, checked.
#[derive(Debug, Clone)]
pub struct Config {
    /// The node's own parameters.
    pub shell: ShellParams,
    /// The controller's parameters, validated.
    pub core: ImpedanceParams,
}

impl Config {
    /// The arm the parameters are for.
    pub fn side(&self) -> pneumarm_description::Side {
        self.core.arm
    }
}

/// The node's and the controller's parameters from the node's merged parameter set.
pub fn load(p: &Parameters) -> Result<Config, ParamError> {
    let shell: ShellParams = p.typed_only(SHELL_KEYS)?;
    let own_keys = p
        .values()
        .keys()
        .filter_map(|k| k.as_str())
        .filter(|k| {
            !SHELL_KEYS.contains(k) && !pneumarm_node::params::STANDARD_PARAMETERS.contains(k)
        })
        .count();
    if own_keys == 0 {
        // No section of any parameters file matched the node: most likely no namespace.
        return Err(ParamError {
            origin: "built-in params/impedance.yaml, --params-file and -p".to_string(),
            node: Some(p.node().to_string()),
            key: None,
            message: "no controller parameters for this node: run it in an arm's namespace \
                      (--ros-args -r __ns:=/left_arm or /right_arm), or give a \
                      --params-file with a section for it"
                .to_string(),
        });
    }
    let core: ImpedanceParams = p.typed_except(SHELL_KEYS).map_err(|mut e| {
        // The controller's struct lists only its own keys: name the node's too.
        if e.message.starts_with("unknown key") && e.key.as_ref().is_some_and(|k| !k.contains('.'))
        {
            e.message.push_str(&format!(
                "; the node's own are {} and use_sim_time",
                SHELL_KEYS.join(", ")
            ));
        }
        e
    })?;
    let core = core.validated().map_err(|e| match e {
        pneumarm_impedance::params::ParamError::Invalid { key, value, reason } => {
            p.error_at(key, format!("{value}: {reason}"))
        }
        other => ParamError {
            origin: "impedance parameters".to_string(),
            node: Some(p.node().to_string()),
            key: None,
            message: other.to_string(),
        },
    })?;
    let timeout = shell.input_timeout_s;
    if !(timeout.is_finite() && timeout > 0.0 && timeout <= 60.0) {
        return Err(p.error_at(
            "input_timeout_s",
            format!("{timeout}: must be in (0, 60] s"),
        ));
    }
    Ok(Config { shell, core })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn own(s: &str) -> Result<OwnArgs, String> {
        OwnArgs::parse(&s.split_whitespace().map(String::from).collect::<Vec<_>>())
    }

    #[test]
    fn own_arguments() {
        let a = own("").unwrap();
        assert_eq!((a.mode, a.help), (Mode::RealTime, false));
        assert_eq!(own("--lock-step").unwrap().mode, Mode::LockStep);
        assert!(own("--help").unwrap().help);
        assert!(own("--fast").is_err());
    }
}
