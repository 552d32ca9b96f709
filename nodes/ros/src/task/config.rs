//! The ball_task node's configuration: its own command-line arguments and parameters, the
//! task's, and the ball from the plant's parameters, all checked before the node starts.

use pneumarm_node::{ParamError, ParamRules, Parameters};
use pneumarm_task::params::SHELL_KEYS;
use pneumarm_task::{Ball, BallOnStand, TaskParams};

/// The usage text for `--help`.
pub const USAGE: &str = "\
usage: ball_task [--lock-step [--no-clock]] [--linger] [--ros-args ...]

The ball-handling task of the paper: publishes both hands' impedance references and the
task phase until the task is done, then exits.

  --lock-step          one reference per message on /joint_states, stamped as it
                       (default: real time, on a timer of control_period_s of the node's
                       clock, /clock under use_sim_time)
  --no-clock           with --lock-step: no /clock reader; the inputs' stamps are the
                       node's time (a stamp more than 1 s after the newest taken is
                       refused as from the future): for a chain whose plant waits for
                       it, as the launcher's lock-step experiment
  --linger             when the task is done, say so on /diagnostics (status
                       /ball_task, key finished_at: the last stamp answered) and stay
                       on DDS until SIGINT/SIGTERM instead of exiting, so that a slow
                       reader (a recorder) still gets the last messages; the launcher
                       stops it once the recorder has everything
  --ros-args ...       -r __node:=, -r __ns:=, -r FROM:=TO, -p NAME:=VALUE,
                       --params-file FILE (e.g. params/ball_task.yaml), --log-level LEVEL

The task starts at the first /joint_states received: the hands' measured poses there are
where it starts from. Parameters: see params/ball_task.yaml; the ball and its stand come
from the plant's parameter file (plant_params_file, default the built-in params/plant.yaml).
";

/// The parameters of the node itself, declared in the library; the rest are the task's.
pub use pneumarm_task::params::NodeParams as ShellParams;

/// The rules of the node's parameter service: every declared parameter, the task's and the
/// node's own, with its description and range; all read-only (the node applies nothing
/// online).
pub fn param_rules() -> ParamRules {
    let mut tables = TaskParams::TABLES.to_vec();
    tables.push(ShellParams::PARAMS);
    ParamRules::all_read_only().declared(&tables)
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
    let check =
        |e: pneumarm_task::params::CheckError| p.error_at(e.parameter(), e.element_reason());
    let task = task.validated().map_err(check)?;
    shell.check_ranges().map_err(check)?;
    let ball = if shell.plant_params_file.is_empty() {
        BallOnStand::shipped()
    } else {
        let path = &shell.plant_params_file;
        let text = std::fs::read_to_string(path)
            .map_err(|e| p.error_at("plant_params_file", format!("{path}: cannot read: {e}")))?;
        BallOnStand::from_plant_yaml(&text)
            .map_err(|e| p.error_at("plant_params_file", format!("{path}: {e}")))?
    };
    Ok(Config {
        shell,
        task,
        ball: Ball::resting(&ball),
    })
}
