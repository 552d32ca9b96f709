//! The pressure_bridge node's configuration: its own command-line arguments and parameters and
//! the bridge core's (params/pressure_bridge.yaml), all checked before the node joins DDS.

use pneumarm_bridge::BridgeParams;
use pneumarm_node::{ParamError, Parameters};
use serde::Deserialize;

/// The usage text for `--help`.
pub const USAGE: &str = "\
usage: pressure_bridge [--lock-step] [--ros-args ...]

The pressure-driver bridge: both arms' pressure commands dPc per twin cylinder to chamber
set points P1 = P0 - dPc, P2 = P0 + dPc (eq. 13), within the valves' range and rate, with a
watchdog that holds, then vents to P0, when commands stop.

  --lock-step          one update per stamp t_k once commands for all 14 cylinders
                       stamped t_k have arrived (from one or several SAC processes),
                       published stamped t_k (default: real time, on a timer of
                       control_period_s of the node's clock, /clock under use_sim_time,
                       with the newest commands)
  --ros-args ...       -r __node:=, -r __ns:=, -r FROM:=TO, -p NAME:=VALUE,
                       --params-file FILE (e.g. params/pressure_bridge.yaml),
                       --log-level LEVEL

Parameters of the node itself (besides the bridge's, see params/pressure_bridge.yaml):
  backend              where set points go: dds (/pressure_setpoints; default)
  control_period_s     real time: the update period, s (default 0.01)
  use_sim_time         standard

Topics: subscribes /left_arm/pressure_command, /right_arm/pressure_command,
/chamber_pressures (the first one gives the initial set points: nothing is published
before it) and /emergency_stop (std_msgs/Bool: true stops, latched: set points ramp to P0,
commands are ignored; false releases, restarting from the measured pressures); publishes
/pressure_setpoints (backend dds) and pressure_bridge/state.
";

/// Which valve backend the set points go to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// `/pressure_setpoints` over DDS (the simulated plant).
    Dds,
}

/// The backends known, as the parameter spells them.
pub const BACKENDS: &[&str] = &["dds"];

/// The top-level keys of [`ShellParams`].
pub const SHELL_KEYS: &[&str] = &["backend", "control_period_s"];

/// The parameters of the node itself; the rest are the bridge core's.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShellParams {
    /// The backend's name.
    #[serde(default = "default_backend")]
    pub backend: String,
    /// The real-time update period, s.
    #[serde(default = "default_period")]
    pub control_period_s: f64,
}

fn default_backend() -> String {
    "dds".to_string()
}

fn default_period() -> f64 {
    0.01
}

/// Everything the node needs, checked.
#[derive(Debug, Clone)]
pub struct Config {
    /// The node's own parameters.
    pub shell: ShellParams,
    /// The backend.
    pub backend: Backend,
    /// The core's parameters, validated.
    pub bridge: BridgeParams,
}

/// The node's and the core's parameters from the node's merged parameter set.
pub fn load(p: &Parameters) -> Result<Config, ParamError> {
    let shell: ShellParams = p.typed_only(SHELL_KEYS)?;
    let bridge: BridgeParams = p.typed_except(SHELL_KEYS).map_err(|mut e| {
        if e.message.starts_with("unknown key") && e.key.as_ref().is_some_and(|k| !k.contains('.'))
        {
            e.message.push_str(&format!(
                "; the node's own are {} and use_sim_time",
                SHELL_KEYS.join(", ")
            ));
        }
        e
    })?;
    let bridge = bridge.validated().map_err(|e| match e {
        pneumarm_bridge::ParamError::Invalid(key, reason) => p.error_at(key, reason),
        other => p.error_at("", other.to_string()),
    })?;
    let backend = match shell.backend.as_str() {
        "dds" => Backend::Dds,
        other => {
            return Err(p.error_at(
                "backend",
                format!(
                    "{other:?}: unknown backend (known: {})",
                    BACKENDS.join(", ")
                ),
            ))
        }
    };
    let period = shell.control_period_s;
    if !(period.is_finite() && period > 0.0 && period <= 1.0) {
        return Err(p.error_at("control_period_s", format!("{period}: must be in (0, 1] s")));
    }
    Ok(Config {
        shell,
        backend,
        bridge,
    })
}
