//! The sac_controller node's configuration: its own command-line arguments and parameters and
//! the SAC's (params/sac.yaml), all checked before the node joins DDS.

use pneumarm_node::{ParamError, ParamRules, Parameters};
use pneumarm_sac::{ArmParams, SacConfig, SacParams, Side};

/// The usage text for `--help`.
pub const USAGE: &str = "\
usage: sac_controller [--lock-step [--no-clock]] [--ros-args ...]

Simple adaptive control (SAC) of one arm's joint subsystems: joint states and the
impedance loop's targets in, a pressure command per twin cylinder out.

  --lock-step          one step per stamp t_k for which both joint_states and
                       impedance_state have arrived, published stamped t_k
                       (default: real time, on a timer of control_period_s of the node's
                       clock, /clock under use_sim_time, with the newest inputs)
  --no-clock           with --lock-step: no /clock reader; the inputs' stamps are the
                       node's time (a stamp more than 1 s after the newest taken is
                       refused as from the future): for a chain whose plant waits for
                       it, as the launcher's lock-step experiment
  --ros-args ...       -r __node:=, -r __ns:=, -r FROM:=TO, -p NAME:=VALUE,
                       --params-file FILE (e.g. params/sac.yaml), --log-level LEVEL

e.g. sac_controller --ros-args -r __ns:=/left_arm -p arm:=left

Parameters of the node itself (besides the SAC's, see params/sac.yaml):
  arm                  left or right (required): which joints, cylinders and gains
  subsystems           the subsystems this process runs, a list of 1..4 (default
                       [1, 2, 3, 4]); it commands only their cylinders
  input_timeout_s      real time: a joint state stamped older than this is stale and no
                       step is made; an impedance state older than this is held (the
                       joints kept at its theta_m, at rest) (default 0.05)
  input_wait_warn_s    warn once when an input has not come this long (wall time) after
                       the start (default 3.0)
  wait_for_bridge      step only while the pressure bridge follows the commands (its state
                       ACTIVE); otherwise command its set points, integrating and adapting
                       nothing, and take over bumplessly when it follows (default true;
                       not with --no-clock, where the plant waits for every set point)
  bridge_state_timeout_s
                       a bridge state stamped longer ago than this does not say it
                       follows (default 0.25)
  use_sim_time         standard

Topics: subscribes /joint_states, impedance_state, /chamber_pressures (the first one presets
the output bumplessly), /pressure_bridge/state (with wait_for_bridge); publishes
pressure_command, sac_state (not while tracking the bridge).

Parameter services (ros2 param list/get/set/describe): gains change while running, checked as
at start and applied bumplessly at the next period; arm, subsystems, control_period_s,
reference_model and the other arm's gains are read-only. The service mapping follows
RMW_IMPLEMENTATION (rmw_cyclonedds_cpp: Cyclone's; otherwise Fast DDS's).
";

/// The parameters of the node itself, declared in the library; the rest are the SAC's.
pub use pneumarm_sac::params::NodeParams as ShellParams;

/// The rules of the node's parameter service: every declared parameter, the SAC's and the
/// node's own, with its description and range; read-only as declared (the arm and
/// subsystems it hosts, the control period, the reference model, whose input u_r would
/// step) and the other arm's gains (not used by this node).
pub fn param_rules(arm: Side) -> ParamRules {
    let mut tables = SacParams::tables();
    tables.push(ShellParams::PARAMS);
    ParamRules::read_only(&[arm.other().name()]).declared(&tables)
}

/// Everything the node needs, checked.
#[derive(Debug, Clone)]
pub struct Config {
    /// The node's own parameters.
    pub shell: ShellParams,
    /// The arm.
    pub arm: Side,
    /// Hosted subsystems, ascending, each 1..=4 once.
    pub subsystems: Vec<usize>,
    /// The arm's SAC parameters, validated.
    pub sac: ArmParams,
    /// The control period (the SAC's `control_period_s`), s.
    pub period_s: f64,
}

/// The SAC's parameters from the merged set: the node's own keys are taken out, the rest
/// read as declared ([`SacParams`]) and checked by [`SacConfig::from_params`]; a refused
/// key is named with the file (or `-p`) it came from.
fn sac_config(p: &Parameters) -> Result<SacConfig, ParamError> {
    let core: SacParams = p.typed_except(&ShellParams::keys())?;
    SacConfig::from_params(&core)
        .map_err(|e| p.error_at(&e.parameter().unwrap_or_default(), e.reason()))
}

/// The node's and the SAC's parameters from the node's merged parameter set.
pub fn load(p: &Parameters) -> Result<Config, ParamError> {
    let shell: ShellParams = p.typed_only(&ShellParams::keys())?;
    if shell.arm.is_empty() {
        return Err(p.error_at(
            "arm",
            "not set: give -p arm:=left or -p arm:=right".to_string(),
        ));
    }
    let (arm, subsystems) = shell
        .checked()
        .map_err(|e| p.error_at(e.parameter(), e.element_reason()))?;
    let sac = *sac_config(p)?.arm(arm);
    Ok(Config {
        period_s: sac.s1.control_period_s,
        shell,
        arm,
        subsystems,
        sac,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_read_only_parameters_are_the_declared_ones_and_the_other_arms_gains() {
        let rules = param_rules(Side::Left);
        for name in [
            "arm",
            "subsystems",
            "control_period_s",
            "reference_model.hold",
            "right.s2.sigma_per_s",
            "use_sim_time",
        ] {
            assert!(rules.is_read_only(name), "{name}");
        }
        for name in [
            "left.s2.sigma_per_s",
            "compensator.s1.k",
            "nominal_plant.s4.inertia_kg_m2",
            "friction_compensation.gain.s4",
            "sigma_leak_target",
            "input_timeout_s",
        ] {
            assert!(!rules.is_read_only(name), "{name}");
            assert!(rules.declaration(name).is_some(), "{name}");
        }
        assert!(param_rules(Side::Right).is_read_only("left.s1.sigma_per_s"));
    }
}
