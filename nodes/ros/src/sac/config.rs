//! The sac_controller node's configuration: its own command-line arguments and parameters and
//! the SAC's (params/sac.yaml), all checked before the node joins DDS.

use pneumarm_node::params::STANDARD_PARAMETERS;
use pneumarm_node::{ParamError, Parameters};
use pneumarm_sac::{ArmParams, SacConfig, Side};
use serde::Deserialize;
use serde_norway::{Mapping, Value};

/// The usage text for `--help`.
pub const USAGE: &str = "\
usage: sac_controller [--lock-step] [--ros-args ...]

Simple adaptive control (SAC) of one arm's joint subsystems: joint states and the
impedance loop's targets in, a pressure command per twin cylinder out.

  --lock-step          one step per stamp t_k for which both joint_states and
                       impedance_state have arrived, published stamped t_k
                       (default: real time, on a timer of control_period_s of the node's
                       clock, /clock under use_sim_time, with the newest inputs)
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
  use_sim_time         standard

Topics: subscribes /joint_states, impedance_state, /chamber_pressures (the first one presets
the output bumplessly); publishes pressure_command, sac_state.

Parameter services (ros2 param list/get/set/describe): gains change while running, checked as
at start and applied bumplessly at the next period; arm, subsystems, control_period_s,
reference_model and the other arm's gains are read-only. The service mapping follows
RMW_IMPLEMENTATION (rmw_cyclonedds_cpp: Cyclone's; otherwise Fast DDS's).
";

/// The top-level keys of [`ShellParams`].
pub const SHELL_KEYS: &[&str] = &["arm", "subsystems", "input_timeout_s", "input_wait_warn_s"];

/// The parameters that cannot change while the node runs (the parameter services refuse
/// them): which arm and subsystems it hosts, the control period, the reference model (its
/// input u_r would step), and the other arm's gains (not used by this node).
pub fn read_only_keys(arm: Side) -> Vec<&'static str> {
    let other = arm.other().name();
    vec![
        "arm",
        "subsystems",
        "control_period_s",
        "reference_model",
        other,
    ]
}

/// The parameters of the node itself; the rest are the SAC's.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShellParams {
    /// `left` or `right`.
    #[serde(default)]
    pub arm: String,
    /// Hosted subsystems, 1..4.
    #[serde(default = "default_subsystems")]
    pub subsystems: Vec<i64>,
    /// Real time: inputs older than this are stale, s.
    #[serde(default = "default_timeout")]
    pub input_timeout_s: f64,
    /// Warn once when an input is missing this long after start, s of wall time.
    #[serde(default = "default_warn")]
    pub input_wait_warn_s: f64,
}

fn default_subsystems() -> Vec<i64> {
    vec![1, 2, 3, 4]
}

fn default_timeout() -> f64 {
    0.05
}

fn default_warn() -> f64 {
    3.0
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

/// The SAC's parameters from the merged set: the node's own keys are taken out and the rest
/// goes through [`SacConfig::from_yaml`], whose checks name the key; the key is then named
/// with the file (or `-p`) it came from.
fn sac_config(p: &Parameters) -> Result<SacConfig, ParamError> {
    let mut own: Mapping = p.values().clone();
    own.retain(|k, _| {
        k.as_str()
            .is_some_and(|k| !SHELL_KEYS.contains(&k) && !STANDARD_PARAMETERS.contains(&k))
    });
    let mut section = Mapping::new();
    section.insert(Value::from("ros__parameters"), Value::Mapping(own));
    let mut file = Mapping::new();
    file.insert(Value::from("/**"), Value::Mapping(section));
    let text = serde_norway::to_string(&Value::Mapping(file))
        .map_err(|e| p.error_at("", format!("cannot re-serialise the parameters: {e}")))?;
    SacConfig::from_yaml(&text).map_err(|e| match e {
        pneumarm_sac::ParamError::Invalid { key, value, reason } => {
            p.error_at(&key, format!("{value}: {reason}"))
        }
        pneumarm_sac::ParamError::Yaml(y) => yaml_error(p, &y),
    })
}

/// A serde_norway error ("path: message at line …") as an error naming the key (the lines are
/// those of the merged set, not of a file: dropped).
fn yaml_error(p: &Parameters, e: &serde_norway::Error) -> ParamError {
    let text = e.to_string();
    let text = match text.rfind(" at line ") {
        Some(i) => text[..i].to_string(),
        None => text,
    };
    let prefix = "/**.ros__parameters";
    let (path, message) = match text.split_once(": ") {
        Some((path, m)) if path.starts_with(prefix) => {
            (path[prefix.len()..].trim_start_matches('.').to_string(), m)
        }
        _ => (String::new(), text.as_str()),
    };
    let key = match (message.strip_prefix("unknown field `"), path.is_empty()) {
        (Some(rest), empty) => {
            let field = rest.split('`').next().unwrap_or_default();
            if empty {
                field.to_string()
            } else {
                format!("{path}.{field}")
            }
        }
        (None, _) => path,
    };
    let message = if let Some(rest) = message.strip_prefix("missing field `") {
        format!("missing key {}", rest.split('`').next().unwrap_or_default())
    } else {
        message.to_string()
    };
    p.error_at(&key, message)
}

/// The node's and the SAC's parameters from the node's merged parameter set.
pub fn load(p: &Parameters) -> Result<Config, ParamError> {
    let shell: ShellParams = p.typed_only(SHELL_KEYS)?;
    let arm = match Side::from_name(&shell.arm) {
        Some(arm) => arm,
        None if shell.arm.is_empty() => {
            return Err(p.error_at(
                "arm",
                "not set: give -p arm:=left or -p arm:=right".to_string(),
            ))
        }
        None => return Err(p.error_at("arm", format!("{:?}: must be left or right", shell.arm))),
    };
    let mut subsystems = Vec::new();
    for &j in &shell.subsystems {
        if !(1..=4).contains(&j) {
            return Err(p.error_at(
                "subsystems",
                format!("{:?}: each must be 1, 2, 3 or 4", shell.subsystems),
            ));
        }
        if subsystems.contains(&(j as usize)) {
            return Err(p.error_at(
                "subsystems",
                format!("{:?}: subsystem {j} twice", shell.subsystems),
            ));
        }
        subsystems.push(j as usize);
    }
    if subsystems.is_empty() {
        return Err(p.error_at("subsystems", "[]: at least one subsystem"));
    }
    subsystems.sort_unstable();
    let t = shell.input_timeout_s;
    if !(t.is_finite() && t > 0.0 && t <= 10.0) {
        return Err(p.error_at("input_timeout_s", format!("{t}: must be in (0, 10] s")));
    }
    let w = shell.input_wait_warn_s;
    if !(w.is_finite() && w > 0.0) {
        return Err(p.error_at("input_wait_warn_s", format!("{w}: must be positive")));
    }
    let sac = *sac_config(p)?.arm(arm);
    Ok(Config {
        period_s: sac.s1.control_period_s,
        shell,
        arm,
        subsystems,
        sac,
    })
}
