//! The ball_task node's configuration: its own command-line arguments and parameters, the
//! task's, and the ball from the plant's parameters, all checked before the node starts.

use pneumarm_node::{ParamError, Parameters};
use pneumarm_plant::PlantParams;
use pneumarm_task::params::SHELL_KEYS;
use pneumarm_task::{Ball, TaskParams};
use serde::Deserialize;

/// The usage text for `--help`.
pub const USAGE: &str = "\
usage: ball_task [--lock-step] [--ros-args ...]

The ball-handling task of the paper: publishes both hands' impedance references and the
task phase until the task is done, then exits.

  --lock-step          one reference per message on /joint_states, stamped as it
                       (default: real time, on a timer of control_period_s of the node's
                       clock, /clock under use_sim_time)
  --ros-args ...       -r __node:=, -r __ns:=, -r FROM:=TO, -p NAME:=VALUE,
                       --params-file FILE (e.g. params/ball_task.yaml), --log-level LEVEL

The task starts at the first /joint_states received: the hands' measured poses there are
where it starts from. Parameters: see params/ball_task.yaml; the ball and its stand come
from the plant's parameter file (plant_params_file, default the built-in params/plant.yaml).
";

/// The parameters of the node itself; the rest are the task's.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShellParams {
    /// The real-time timer's period, s.
    #[serde(default = "default_period")]
    pub control_period_s: f64,
    /// How long to keep publishing after DONE before exiting, s.
    #[serde(default = "default_hold")]
    pub done_hold_s: f64,
    /// The plant's parameter file ("" = built in).
    #[serde(default)]
    pub plant_params_file: String,
}

fn default_period() -> f64 {
    0.01
}

fn default_hold() -> f64 {
    1.0
}

/// Everything the node needs, checked.
#[derive(Debug, Clone)]
pub struct Config {
    /// The node's own parameters.
    pub shell: ShellParams,
    /// The task's parameters, validated.
    pub task: TaskParams,
    /// The ball at rest on its stand, from the plant's parameters.
    pub ball: Ball,
}

/// The node's and the task's parameters from the node's merged parameter set.
pub fn load(p: &Parameters) -> Result<Config, ParamError> {
    let shell: ShellParams = p.typed_only(SHELL_KEYS)?;
    let task: TaskParams = p.typed_except(SHELL_KEYS).map_err(|mut e| {
        if e.message.starts_with("unknown key") && e.key.as_ref().is_some_and(|k| !k.contains('.'))
        {
            e.message.push_str(&format!(
                "; the node's own are {} and use_sim_time",
                SHELL_KEYS.join(", ")
            ));
        }
        e
    })?;
    let task = task.validated().map_err(|e| match e {
        pneumarm_task::params::ParamError::Invalid { key, value, reason } => {
            p.error_at(&key, format!("{value}: {reason}"))
        }
        other => p.error_at("", other.to_string()),
    })?;
    let period = shell.control_period_s;
    if !(period.is_finite() && period > 0.0 && period <= 1.0) {
        return Err(p.error_at("control_period_s", format!("{period}: must be in (0, 1] s")));
    }
    let hold = shell.done_hold_s;
    if !(hold.is_finite() && (0.0..=600.0).contains(&hold)) {
        return Err(p.error_at("done_hold_s", format!("{hold}: must be in [0, 600] s")));
    }
    let plant = if shell.plant_params_file.is_empty() {
        PlantParams::shipped()
    } else {
        let path = &shell.plant_params_file;
        let text = std::fs::read_to_string(path)
            .map_err(|e| p.error_at("plant_params_file", format!("{path}: cannot read: {e}")))?;
        PlantParams::from_yaml(&text)
            .map_err(|e| p.error_at("plant_params_file", format!("{path}: {e}")))?
    };
    Ok(Config {
        shell,
        task,
        ball: Ball::from_plant(&plant),
    })
}
