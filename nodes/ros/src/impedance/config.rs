//! The impedance_controller node's configuration: its own command-line arguments and
//! parameters, and the core's, all checked before the node joins DDS.

use pneumarm_impedance::ImpedanceParams;
use pneumarm_node::{ParamError, ParamRules, Parameters};

/// The usage text for `--help`.
pub const USAGE: &str = "\
usage: impedance_controller [--lock-step [--no-clock]] [--ros-args ...]

Position-based impedance control of one hand (eq. 2 of the paper): one instance per arm,
chosen by the namespace, e.g. `--ros-args -r __ns:=/left_arm` loads the
/left_arm/impedance_controller section of the built-in params/impedance.yaml.

Subscribes /joint_states, wrench, impedance_reference, /pressure_bridge/state (with
wait_for_bridge); publishes impedance_state (relative names follow the namespace).

  --lock-step          one step per stamp t_k, once joint states, wrench and reference
                       stamped t_k have all arrived; the state is stamped t_k
                       (default: real time, every control_period_s of the node's clock,
                       /clock under use_sim_time, with the newest inputs)
  --no-clock           with --lock-step: no /clock reader; the inputs' stamps are the
                       node's time (a stamp more than 1 s after the newest taken is
                       refused as from the future): for a chain whose plant waits for
                       it, as the launcher's lock-step experiment
  --ros-args ...       -r __node:=, -r __ns:=, -r FROM:=TO, -p NAME:=VALUE,
                       --params-file FILE (e.g. params/impedance.yaml), --log-level LEVEL

Parameters: the controller's, see params/impedance.yaml; of the node itself:
  input_timeout_s      real time: an input stamped longer ago than this (on the node's
                       clock) is stale, and the controller does not step (default 0.1)
  wait_for_bridge      while the pressure bridge does not follow the commands (its state
                       not ACTIVE), start from the measured arm each period, so that
                       theta_m does not run ahead of an arm whose valves hold (default
                       true; not with --no-clock, where the plant waits for every set point)
  bridge_state_timeout_s
                       a bridge state stamped longer ago than this does not say it
                       follows (default 0.25)
  use_sim_time         standard
";

/// The parameters of the node itself, declared in the library; the rest are the
/// controller's.
pub use pneumarm_impedance::params::{NodeParams as ShellParams, SHELL_KEYS};

/// The rules of the node's parameter service: every declared parameter, the controller's and
/// the node's own, with its description and range; read-only as declared (the arm, the
/// control period, which is the model's discretisation, and the input timeout, read once by
/// the real-time loop), the rest changes online.
pub fn param_rules() -> ParamRules {
    ParamRules::read_only(&[]).declared(&[ImpedanceParams::PARAMS, ShellParams::PARAMS])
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
    let check =
        |e: pneumarm_impedance::params::CheckError| p.error_at(e.parameter(), e.element_reason());
    let core = core.validated().map_err(check)?;
    shell.check_ranges().map_err(check)?;
    Ok(Config { shell, core })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_read_only_parameters_are_the_declared_ones() {
        let rules = param_rules();
        for name in ["arm", "control_period_s", "input_timeout_s", "use_sim_time"] {
            assert!(rules.is_read_only(name), "{name}");
        }
        for name in ["mass", "damping", "clik_gain_per_s", "gravity_feedforward"] {
            assert!(!rules.is_read_only(name), "{name}");
        }
        assert_eq!(
            ShellParams::PARAMS
                .iter()
                .map(|p| p.name)
                .collect::<Vec<_>>(),
            SHELL_KEYS
        );
    }
}
