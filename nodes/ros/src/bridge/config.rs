//! The pressure_bridge node's configuration: its own command-line arguments and parameters and
//! the bridge core's (params/pressure_bridge.yaml), all checked before the node joins DDS.

use pneumarm_bridge::BridgeParams;
use pneumarm_node::{ParamError, ParamRules, Parameters};

/// The usage text for `--help`.
pub const USAGE: &str = "\
usage: pressure_bridge [--lock-step [--no-clock]] [--ros-args ...]

The pressure-driver bridge: both arms' pressure commands dPc per twin cylinder to chamber
set points P1 = P0 - dPc, P2 = P0 + dPc (eq. 13), within the valves' range and rate, with a
watchdog that holds, then vents to P0, when commands stop (before the first command it
holds the starting set points and does not vent).

  --lock-step          one update per stamp t_k once commands for all 14 cylinders
                       stamped t_k have arrived (from one or several SAC processes),
                       published stamped t_k (default: real time, on a timer of
                       control_period_s of the node's clock, /clock under use_sim_time,
                       with the newest commands)
  --no-clock           with --lock-step: no /clock reader; the inputs' stamps are the
                       node's time (a stamp more than 1 s after the newest taken is
                       refused as from the future): for a chain whose plant waits for
                       it, as the launcher's lock-step experiment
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

/// The parameters of the node itself, declared in the library; the rest are the bridge
/// core's.
pub use pneumarm_bridge::NodeParams as ShellParams;

/// The top-level keys of [`ShellParams`].
pub fn shell_keys() -> Vec<&'static str> {
    ShellParams::PARAMS.iter().map(|p| p.name).collect()
}

/// The rules of the node's parameter service: every declared parameter, the core's and the
/// node's own, with its description and range; all read-only (the node applies nothing
/// online).
pub fn param_rules() -> ParamRules {
    ParamRules::all_read_only().declared(&[BridgeParams::PARAMS, ShellParams::PARAMS])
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
    let shell_keys = shell_keys();
    let shell: ShellParams = p.typed_only(&shell_keys)?;
    let bridge: BridgeParams = p.typed_except(&shell_keys).map_err(|mut e| {
        if e.message.starts_with("unknown key") && e.key.as_ref().is_some_and(|k| !k.contains('.'))
        {
            e.message.push_str(&format!(
                "; the node's own are {} and use_sim_time",
                shell_keys.join(", ")
            ));
        }
        e
    })?;
    let check = |e: pneumarm_bridge::CheckError| p.error_at(e.parameter(), e.element_reason());
    let bridge = bridge.validated().map_err(check)?;
    shell.check_ranges().map_err(check)?;
    let backend = match shell.backend.as_str() {
        "dds" => Backend::Dds,
        other => unreachable!("{other:?} is not among the declared backends"),
    };
    Ok(Config {
        shell,
        backend,
        bridge,
    })
}
