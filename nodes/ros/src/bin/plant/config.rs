//! The plant node's configuration: its own command-line arguments and parameters, and the
//! core's parameters, all checked before the node starts.

use pneumarm_node::{ParamError, ParamRules, Parameters};
use pneumarm_plant::PlantParams;

/// The usage text for `--help`.
pub const USAGE: &str = "\
usage: plant [--stepped] [--duration SECONDS [--linger]] [--ros-args ...]

The simulated pneumarm robot as a ROS 2 node.

  --stepped            advance one publish period per message on pressure_setpoints
                       stamped with the state just published (default: paced by the
                       wall clock)
  --await-subscribers N
                       with --stepped: publish the first state only once N readers of
                       joint_states and a writer of pressure_setpoints are discovered
  --duration SECONDS   stop after this much simulated time (default: run until stopped)
  --linger             when the duration is up, say so on /diagnostics (status /plant,
                       key finished_at) and stay on DDS until SIGINT/SIGTERM, so that a
                       slow reader (a recorder) still gets the last states; the launcher
                       stops it once the recorder has everything
  --ros-args ...       -r __node:=, -r __ns:=, -r FROM:=TO, -p NAME:=VALUE,
                       --params-file FILE (e.g. params/plant.yaml), --log-level LEVEL

Parameters of the node itself (besides the plant's, see params/plant.yaml):
  publish_period_s     state publishing period, a multiple of dt_s (default 0.01)
  publish_clock        publish /clock, i.e. own the simulated time (default true)
  setpoint_timeout_s   set points stamped further than this from the simulated time are
                       stale and rejected (default 0.1)
  use_sim_time         standard; the plant's time is its own either way
";

/// The node's own command-line arguments (before `--ros-args`) past `--help` and
/// `--stepped`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OwnArgs {
    /// `--duration SECONDS`.
    pub duration_s: Option<f64>,
    /// `--await-subscribers N` (stepped mode): wait for N joint-state readers first.
    pub await_subscribers: Option<usize>,
}

impl OwnArgs {
    /// Parses the node's own arguments.
    pub fn parse(args: &[String]) -> Result<OwnArgs, String> {
        let mut out = OwnArgs::default();
        let mut it = args.iter();
        while let Some(a) = it.next() {
            match a.as_str() {
                "--duration" => {
                    let v = it.next().ok_or("--duration needs a value (seconds)")?;
                    match v.parse::<f64>() {
                        Ok(d) if d.is_finite() && d >= 0.0 => out.duration_s = Some(d),
                        _ => return Err(format!("--duration {v:?}: expected seconds >= 0")),
                    }
                }
                "--await-subscribers" => {
                    let v = it.next().ok_or("--await-subscribers needs a count")?;
                    match v.parse::<usize>() {
                        Ok(n) => out.await_subscribers = Some(n),
                        _ => return Err(format!("--await-subscribers {v:?}: expected a count")),
                    }
                }
                other => return Err(format!("unknown argument {other:?} (see --help)")),
            }
        }
        Ok(out)
    }
}

/// The parameters of the node itself, declared in the library; the rest are the plant's.
pub use pneumarm_plant::params::NodeParams as ShellParams;

/// The rules of the node's parameter service: every declared parameter, the plant's and the
/// node's own, with its description and range; all read-only (the node applies nothing
/// online).
pub fn param_rules() -> ParamRules {
    let mut tables = PlantParams::tables();
    tables.push(ShellParams::PARAMS);
    ParamRules::all_read_only().declared(&tables)
}

/// Everything the node needs, checked.
#[derive(Debug, Clone)]
pub struct Config {
    /// The node's own parameters.
    pub shell: ShellParams,
    /// The core's parameters, validated.
    pub plant: PlantParams,
    /// Plant steps per publish period.
    pub steps_per_publish: u64,
}

/// The node's and the plant's parameters from the node's merged parameter set.
pub fn load(p: &Parameters) -> Result<Config, ParamError> {
    let shell_keys = ShellParams::keys();
    let shell: ShellParams = p.typed_only(&shell_keys)?;
    let plant: PlantParams = p.typed_except(&shell_keys).map_err(|mut e| {
        // The plant's struct lists only its own keys: name the node's too.
        if e.message.starts_with("unknown key") && e.key.as_ref().is_some_and(|k| !k.contains('.'))
        {
            e.message.push_str(&format!(
                "; the node's own are {} and use_sim_time",
                shell_keys.join(", ")
            ));
        }
        e
    })?;
    let check = |e: pneumarm_plant::CheckError| p.error_at(e.parameter(), e.element_reason());
    let plant = plant.validated().map_err(check)?;
    let steps = shell.steps_per_publish(plant.dt_s).map_err(check)?;
    Ok(Config {
        shell,
        plant,
        steps_per_publish: steps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_parameter_service_describes_the_declared_parameters() {
        let rules = param_rules();
        for name in [
            "actuators.s3.bore_m",
            "pneumatics.board.kp_per_kpa",
            "publish_period_s",
        ] {
            let d = rules.declaration(name).unwrap_or_else(|| panic!("{name}"));
            assert!(d.read_only && !d.description().is_empty(), "{name}");
        }
        assert_eq!(
            rules
                .declaration("actuators.s3.bore_m")
                .unwrap()
                .float_range(),
            Some((0.0, 0.2))
        );
        assert!(rules.is_read_only("use_sim_time"));
    }

    fn own(s: &str) -> Result<OwnArgs, String> {
        OwnArgs::parse(&s.split_whitespace().map(String::from).collect::<Vec<_>>())
    }

    #[test]
    fn own_arguments() {
        assert_eq!(own("").unwrap(), OwnArgs::default());
        let a = own("--duration 2.5 --await-subscribers 6").unwrap();
        assert_eq!((a.duration_s, a.await_subscribers), (Some(2.5), Some(6)));
        assert!(own("--duration").is_err());
        assert!(own("--duration -1").is_err());
        assert!(own("--duration nan").is_err());
        assert!(own("--fast").is_err());
    }
}
