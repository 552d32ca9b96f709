//! `pneumarm_launch`: the paper's ball-handling experiment with every node a separate process.
//!
//! Starts the recorder, the ball task, both impedance controllers, both SAC controllers and
//! the pressure bridge, waits until DDS discovery shows every endpoint of the graph in
//! docs/TOPICS.md, then starts the plant. Lock-step (default): the plant advances one control
//! period when the set points for its last state arrive, so the run takes seconds and repeats
//! exactly; a node that stays silent stalls the chain, and the launcher names it and fails the
//! run. `--real-time`: the plant paced by the wall clock, the controllers stepping on each
//! measurement as it comes (docs/TOPICS.md).
//!
//! DDS stays on this host: every child gets `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`, or with
//! `--two-hosts` SUBNET inside two network namespaces of its own joined by a veth pair
//! ([`twohosts`]). Each
//! child runs in its own process group with its output in `RUN/logs/NAME.log`; Ctrl-C, a
//! failing node or the end of the task stops them all (SIGINT, then SIGKILL after a grace
//! period), the recorder last. Then `report` turns the bag into plots and a summary.
//!
//! The terminal gets the launcher's own messages; those of its DDS layer (RustDDS,
//! ros2-client) go to `RUN/logs/pneumarm_launch.log` with the rest of its log, and to the
//! terminal too with `--verbose` or for the targets `RUST_LOG` names
//! ([`pneumarm_node::logging`]).
//!
//! `--paper-structure` runs the paper's controller exactly: every addition of ours is
//! switched off by parameter overrides on the node processes (the shipped YAML stays as it
//! is), from the lists the node crates keep (`pneumarm_sac::params::PAPER_STRUCTURE_OVERRIDES`,
//! `pneumarm_impedance::params::…`, `pneumarm_task::params::…`), the same lists the
//! in-process `paper_structure()` methods are tested against. `--plant-params FILE` gives
//! the plant, the task (the ball and its stand) and the report (the ball's radius) FILE
//! instead of the built-in params/plant.yaml. Either way the configuration is written to
//! `RUN/run_config.json` before any node starts and recorded in `summary.json`.

mod cpu;
mod placement;
mod progress;
mod twohosts;

use std::collections::{BTreeMap, HashMap};
use std::fs::{self, File};
use std::os::fd::RawFd;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::time::{Duration, Instant, SystemTime};

use nix::sys::signal::{killpg, Signal};
use nix::unistd::Pid;
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::diagnostic_msgs::DiagnosticArray;
use pneumarm_interfaces::geometry_msgs::PoseStamped;
use pneumarm_interfaces::pneumarm_msgs::{BridgeState, TaskPhase};
use pneumarm_interfaces::rosgraph_msgs::Clock;
use pneumarm_interfaces::topics;
use pneumarm_node::graph::GraphWatcher;
use pneumarm_node::{qos, DdsConfig, Node, NodeError, RosArgs, Shutdown, Subscription};
use pneumarm_plant::Side as Arm;

const USAGE: &str = "\
usage: pneumarm_launch [options]

Runs the paper's ball-handling experiment on the simulated plant, every node a process.

  --real-time          the plant paced by the wall clock (the controllers step on each
                       measurement as it comes)
                       (default: lock-step, as fast as the chain allows, repeatable)
  --run-dir DIR        where the run's outputs go (default runs/YYYYmmdd-HHMMSS)
  --task-params FILE   a parameter file for ball_task (e.g. a shortened experiment)
  --paper-structure    the paper's controller exactly: every addition of ours off (the
                       joint torque feedforward, the gravity feedforward, the load
                       feedforward and its take-on before the lift, the friction
                       compensation, the leak towards K(0), eq. (2) on the error's
                       acceleration instead of the printed y_m'', the null-space motion,
                       our 60 ms lead of H(s) for the paper's 1 and 10 ms), as parameter
                       overrides on the nodes (the YAML files stay as shipped)
  --plant-params FILE  the plant's parameter file instead of the built-in
                       params/plant.yaml (a whole file like it); also gives the task its
                       ball and stand and the report its ball radius
  --duration SECONDS   stop the plant after this much simulated time (default: when the
                       task is done)
  --domain N           ROS_DOMAIN_ID for the run (default: $ROS_DOMAIN_ID or 0)
  --bin-dir DIR        where the node binaries are (default: beside this one)
  --stall-timeout S    lock-step: fail when simulated time stands still this long (default 10)
  --progress-every S   when the output is not a terminal, a progress line every S seconds of
                       wall time (default 10; on a terminal the line updates in place)
  --two-hosts          the plant and the pressure bridge in one network namespace (host
                       A, the robot), the task, the controllers, the recorder and this
                       launcher's participant in another (host B, the control computer),
                       joined by a veth pair (10.77.0.1/24 and .2) and nothing else; DDS with
                       ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET inside them. Needs ip(8)
                       (iproute2) and root or unprivileged user namespaces; the link's
                       interface counters go to RUN/two_hosts.json
  --loss PERCENT       with --two-hosts: drop this fraction of the packets crossing the
                       link, each direction (an nftables rule, nft(8); 0.1 % resolution;
                       default 0)
  --link-delay MS      with --two-hosts: add this delay on each veth end (netem; refused
                       where the kernel has no sch_netem, which every two-host run probes
                       and reports)
  --respawn N          real time: start a controller or the bridge that exits (killed,
                       crashed, or stopped and continued) again, up to N times per node, as
                       ros2 launch's respawn does (default 3; 0: a node that exits fails
                       the run)
  --no-report          skip the plots and the summary
  --no-pin             lock-step: let the scheduler place the nodes freely (default: with two
                       CPUs or more, the plant, the recorder and the left arm's controllers
                       on the first half of the CPUs this launcher may use, the task, the
                       right arm's controllers and the bridge on the other; faster, and no
                       message changes)
  --foxglove [PORT]    also start the Foxglove bridge: the whole graph live in Foxglove or
                       Lichtblick at ws://127.0.0.1:PORT (default 8765; layout
                       launch_scripts/foxglove_layout.json); it subscribes only to what a
                       Foxglove client asks for, and nothing before the plant's first state
  --foxglove-address ADDR
                       the address the bridge listens on (default 127.0.0.1, this host only)
  --verbose            also print the DDS layer's log messages (RustDDS, ros2-client) here;
                       they always go to RUN/logs/pneumarm_launch.log (RUST_LOG=rustdds=debug,
                       TARGET=LEVEL comma separated, prints those targets at those levels)
  -h, --help

The run's configuration (structure, plant parameters, overrides) goes to RUN/run_config.json
and into summary.json; each node's user and system CPU seconds, with the run's wall and
simulated seconds, to RUN/cpu.json. Exit status: 0 when the run completed and the experiment passed (the
task reached DONE, the ball was held: the last line says RESULT: passed); 3 when the run
completed but the experiment failed (the ball fell or left the hands during the carry, or
the task did not complete: RESULT: FAILED and why; summary.json has the details), and
when the bridge stopped for a lost link (RESULT: FAILED: safe stop, 4 s after it); 1 when a
node failed for good (RESULT: FAILED names it; the plots and the summary are still made;
RUN/faults.json lists the nodes started again and the failure), the chain stalled or the
run was interrupted; 2 for bad usage or a bad
--plant-params file (before any node starts). With --no-report there is no verdict: 0.
";

/// Whether a bag directory's recording was not finished: no metadata.yaml, or an `.mcap`
/// file that does not end with the MCAP magic (no footer: its writer was killed).
fn bag_unfinished(dir: &Path) -> bool {
    use std::io::{Read, Seek, SeekFrom};
    const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
    if !dir.join("metadata.yaml").exists() {
        return true;
    }
    let Ok(entries) = fs::read_dir(dir) else {
        return false;
    };
    entries.flatten().map(|e| e.path()).any(|p| {
        if p.extension().is_none_or(|x| x != "mcap") {
            return false;
        }
        let mut tail = [0u8; 8];
        let ok = fs::File::open(&p).and_then(|mut f| {
            f.seek(SeekFrom::End(-8))?;
            f.read_exact(&mut tail)
        });
        ok.is_err() || &tail != MAGIC
    })
}

/// The Foxglove bridge's default port (Foxglove's default for a WebSocket connection).
const FOXGLOVE_PORT: u16 = 8765;

/// The Foxglove bridge's name among the launched processes (and its log, `logs/NAME.log`).
const FOXGLOVE_NODE: &str = "foxglove_bridge";

/// The nodes `--respawn` starts again when they exit during a real-time run: each takes up
/// from the measurements and references it receives (the task and the plant carry the
/// experiment's state and are not; the recorder's bag would end).
const RESPAWNABLE: &[&str] = &[
    "left_impedance",
    "right_impedance",
    "left_sac",
    "right_sac",
    "pressure_bridge",
];

/// How long a real-time suite runs on after a node failed for good: the bridge's watchdog
/// holds, then vents (params/pressure_bridge.yaml), and the bag records it.
const SAFE_STOP: Duration = Duration::from_secs(4);

/// How a run that went to its end, or lost a node for good, ended.
struct Outcome {
    wall_s: f64,
    sim_s: f64,
    /// The node that exited and was not started again, and how.
    node_failure: Option<String>,
    /// The suite stopped safely before the task's end (the bridge's stop on a lost link), why.
    safe_stop: Option<String>,
    /// The nodes started again during the run (`--respawn`).
    respawned: Vec<serde_json::Value>,
}

/// The node binaries, in start order; the plant comes last, once the graph stands.
const NODES: &[&str] = &[
    "recorder",
    "ball_task",
    "left_impedance",
    "right_impedance",
    "left_sac",
    "right_sac",
    "pressure_bridge",
];

struct Options {
    real_time: bool,
    run_dir: Option<PathBuf>,
    task_params: Option<PathBuf>,
    paper_structure: bool,
    plant_params: Option<PathBuf>,
    duration_s: Option<f64>,
    domain: Option<u16>,
    bin_dir: Option<PathBuf>,
    stall_timeout: Duration,
    /// `--progress-every`: the plain progress line's period.
    progress_every: Duration,
    respawn: u32,
    report: bool,
    verbose: bool,
    /// `--foxglove [PORT]`: the Foxglove bridge's port.
    foxglove: Option<u16>,
    foxglove_address: String,
    help: bool,
    two_hosts: bool,
    loss_percent: f64,
    link_delay_ms: f64,
    /// Lock-step: keep each node on its half of the CPUs (`placement`).
    pin: bool,
}

/// The value `v` of `flag`: seconds, finite and > 0.
fn seconds(flag: &str, v: &str) -> Result<f64, String> {
    v.parse::<f64>()
        .ok()
        .filter(|d| d.is_finite() && *d > 0.0)
        .ok_or(format!("{flag} {v:?}: expected seconds > 0"))
}

fn parse(args: &[String]) -> Result<Options, String> {
    let mut o = Options {
        real_time: false,
        run_dir: None,
        task_params: None,
        paper_structure: false,
        plant_params: None,
        duration_s: None,
        domain: None,
        bin_dir: None,
        stall_timeout: Duration::from_secs(10),
        progress_every: progress::PLAIN_PERIOD,
        respawn: 3,
        report: true,
        verbose: false,
        foxglove: None,
        foxglove_address: "127.0.0.1".to_string(),
        help: false,
        two_hosts: false,
        loss_percent: 0.0,
        link_delay_ms: 0.0,
        pin: true,
    };
    let mut it = args.iter().peekable();
    while let Some(a) = it.next() {
        let mut value = |what: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| format!("{a} needs {what}"))
        };
        match a.as_str() {
            "--real-time" => o.real_time = true,
            "--run-dir" => o.run_dir = Some(value("a directory")?.into()),
            "--task-params" => o.task_params = Some(value("a file")?.into()),
            "--paper-structure" => o.paper_structure = true,
            "--plant-params" => o.plant_params = Some(value("a file")?.into()),
            "--bin-dir" => o.bin_dir = Some(value("a directory")?.into()),
            "--duration" => o.duration_s = Some(seconds(a, &value("seconds")?)?),
            "--stall-timeout" => {
                o.stall_timeout = Duration::from_secs_f64(seconds(a, &value("seconds")?)?);
            }
            "--progress-every" => {
                o.progress_every = Duration::from_secs_f64(seconds(a, &value("seconds")?)?);
            }
            "--respawn" => {
                let v = value("a count")?;
                o.respawn = v
                    .parse::<u32>()
                    .map_err(|_| format!("--respawn {v:?}: expected a count >= 0"))?;
            }
            "--domain" => {
                let v = value("a domain id")?;
                o.domain = Some(
                    v.parse::<u16>()
                        .ok()
                        .filter(|d| *d <= 232)
                        .ok_or(format!("--domain {v:?}: expected 0..232"))?,
                );
            }
            "--two-hosts" => o.two_hosts = true,
            "--loss" => {
                let v = value("a percentage")?;
                o.loss_percent = v
                    .parse::<f64>()
                    .ok()
                    .filter(|p| (0.0..=100.0).contains(p))
                    .ok_or(format!("--loss {v:?}: expected a percentage from 0 to 100"))?;
            }
            "--link-delay" => {
                let v = value("milliseconds")?;
                o.link_delay_ms = v
                    .parse::<f64>()
                    .ok()
                    .filter(|d| d.is_finite() && (0.0..=10_000.0).contains(d))
                    .ok_or(format!("--link-delay {v:?}: expected 0 to 10000 ms"))?;
            }
            "--no-report" => o.report = false,
            "--no-pin" => o.pin = false,
            "--verbose" => o.verbose = true,
            "--foxglove" => {
                // The port is optional: a number next, or the default.
                let port = it.peek().and_then(|v| v.parse::<u16>().ok());
                if port.is_some() {
                    it.next();
                }
                o.foxglove = Some(port.unwrap_or(FOXGLOVE_PORT));
            }
            "--foxglove-address" => {
                let v = value("an IP address")?;
                v.parse::<std::net::IpAddr>()
                    .map_err(|_| format!("--foxglove-address {v:?}: expected an IP address"))?;
                o.foxglove_address = v;
            }
            "-h" | "--help" => o.help = true,
            other => return Err(format!("unknown argument {other:?} (see --help)")),
        }
    }
    if !o.two_hosts && (o.loss_percent > 0.0 || o.link_delay_ms > 0.0) {
        return Err("--loss and --link-delay need --two-hosts".into());
    }
    if o.two_hosts && o.foxglove.is_some() {
        // It would run on host B, whose namespace nothing outside can reach.
        return Err(
            "--foxglove and --two-hosts do not go together: the Foxglove bridge would \
                    listen inside host B's network namespace, out of a browser's reach"
                .into(),
        );
    }
    Ok(o)
}

/// The paper's structure: the parameter overrides of each node program, as the node crates
/// keep them (each crate tests its list against its in-process `paper_structure()`).
const PAPER_STRUCTURE: &[(&str, &[(&str, &str)])] = &[
    (
        "ball_task",
        pneumarm_task::params::PAPER_STRUCTURE_OVERRIDES,
    ),
    (
        "impedance_controller",
        pneumarm_impedance::params::PAPER_STRUCTURE_OVERRIDES,
    ),
    (
        "sac_controller",
        pneumarm_sac::params::PAPER_STRUCTURE_OVERRIDES,
    ),
];

/// The shipped plant parameter file, built into the plant and the task.
const SHIPPED_PLANT_PARAMS: &str = "params/plant.yaml";

/// A plant parameter file given with `--plant-params`, checked.
struct PlantFile {
    /// As given.
    given: PathBuf,
    /// Absolute, as the nodes get it.
    absolute: PathBuf,
    /// The ball's radius in it, for the report.
    ball_radius_m: f64,
}

impl PlantFile {
    /// Reads and checks `path` as the task does (a whole plant parameter file, every key
    /// validated); errors are one line naming the file.
    fn load(path: &Path) -> Result<PlantFile, String> {
        let name = path.display();
        let text = fs::read_to_string(path)
            .map_err(|e| format!("--plant-params {name}: cannot read: {e}"))?;
        let params = pneumarm_plant::PlantParams::from_yaml(&text).map_err(|e| {
            let e = e.to_string().replace('\n', "; ");
            format!(
                "--plant-params {name}: not a valid plant parameter file (a whole file like \
                 {SHIPPED_PLANT_PARAMS}): {e}"
            )
        })?;
        let absolute = fs::canonicalize(path).map_err(|e| format!("--plant-params {name}: {e}"))?;
        Ok(PlantFile {
            given: path.to_path_buf(),
            absolute,
            ball_radius_m: params.ball.radius_m,
        })
    }
}

/// What the run is: the structure, the plant parameters, and so the overrides each node
/// gets. Written to RUN/run_config.json; the report records it in summary.json.
struct Configuration {
    paper_structure: bool,
    plant: Option<PlantFile>,
}

impl Configuration {
    /// The structure's `-p NAME:=VALUE` overrides for `program` (none for pneumarm's).
    fn overrides(&self, program: &str) -> &'static [(&'static str, &'static str)] {
        if !self.paper_structure {
            return &[];
        }
        PAPER_STRUCTURE
            .iter()
            .find(|(p, _)| *p == program)
            .map_or(&[], |(_, list)| list)
    }

    /// `--ros-args` items for `program`: the structure's overrides, and where it reads the
    /// plant's parameters (the plant its parameters file, the task its ball and stand).
    fn ros_args(&self, program: &str) -> Vec<String> {
        let mut v = Vec::new();
        for (name, value) in self.overrides(program) {
            v.push("-p".to_string());
            v.push(format!("{name}:={value}"));
        }
        if let Some(f) = &self.plant {
            let path = f.absolute.display().to_string();
            match program {
                "plant" => {
                    v.push("--params-file".into());
                    v.push(path);
                }
                "ball_task" => {
                    // A YAML single-quoted string: any path, quotes doubled.
                    v.push("-p".into());
                    v.push(format!("plant_params_file:='{}'", path.replace('\'', "''")));
                }
                _ => {}
            }
        }
        v
    }

    fn structure(&self) -> &'static str {
        if self.paper_structure {
            "paper"
        } else {
            "pneumarm"
        }
    }

    fn plant_params(&self) -> String {
        self.plant
            .as_ref()
            .map_or(SHIPPED_PLANT_PARAMS.to_string(), |f| {
                f.given.display().to_string()
            })
    }

    /// The record of run_config.json.
    fn json(&self, o: &Options) -> serde_json::Value {
        let mut overrides = serde_json::Map::new();
        for (program, _) in PAPER_STRUCTURE {
            let list = self.overrides(program);
            if list.is_empty() {
                continue;
            }
            let values: serde_json::Map<String, serde_json::Value> = list
                .iter()
                .map(|(name, value)| {
                    let v = serde_norway::from_str::<serde_json::Value>(value)
                        .unwrap_or_else(|_| serde_json::Value::String(value.to_string()));
                    (name.to_string(), v)
                })
                .collect();
            overrides.insert(program.to_string(), values.into());
        }
        let readers: BTreeMap<&str, String> = match &self.plant {
            None => BTreeMap::new(),
            Some(f) => [
                ("plant", "--params-file FILE".to_string()),
                ("ball_task", "-p plant_params_file:=FILE".to_string()),
                ("report", format!("--ball-radius {}", f.ball_radius_m)),
            ]
            .into_iter()
            .collect(),
        };
        serde_json::json!({
            "structure": self.structure(),
            "plant_params": self.plant_params(),
            "plant_params_file": self.plant.as_ref().map(|f| f.absolute.display().to_string()),
            "plant_params_readers": readers,
            "task_params": o.task_params.as_ref().map(|p| p.display().to_string()),
            "mode": if o.real_time { "real-time" } else { "lock-step" },
            "layout": if o.two_hosts { "two-hosts" } else { "one-host" },
            "link_loss_percent": o.two_hosts.then_some(o.loss_percent),
            "link_delay_ms": o.two_hosts.then_some(o.link_delay_ms),
            "overrides": overrides,
        })
    }

    /// One line for the console and the log.
    fn describe(&self) -> String {
        let structure = if self.paper_structure {
            let mut parts = Vec::new();
            for (program, list) in PAPER_STRUCTURE {
                let items: Vec<String> = list.iter().map(|(n, v)| format!("{n}:={v}")).collect();
                parts.push(format!("{program} {}", items.join(" ")));
            }
            format!(
                "the paper's structure, every addition of ours off (overrides: {})",
                parts.join("; ")
            )
        } else {
            "pneumarm's structure (the shipped parameters, with our additions to the paper)"
                .to_string()
        };
        format!(
            "configuration: {structure}; plant parameters {}",
            self.plant_params()
        )
    }
}

/// A started node process.
struct Proc {
    name: &'static str,
    program: String,
    args: Vec<String>,
    child: Child,
    status: Option<std::process::ExitStatus>,
    /// Restarted once already because it hung in its start-up.
    restarted: bool,
    /// Times it was started again after it exited during the run (`--respawn`).
    respawns: u32,
    /// The CPU it used, once reaped.
    cpu: Option<cpu::Cpu>,
}

impl Proc {
    fn pgid(&self) -> Pid {
        Pid::from_raw(self.child.id() as i32)
    }

    fn poll(&mut self) -> Option<std::process::ExitStatus> {
        if self.status.is_none() {
            let before = cpu::Cpu::children();
            self.status = self.child.try_wait().ok().flatten();
            if self.status.is_some() {
                self.cpu = Some(cpu::Cpu::children().since(&before));
            }
        }
        self.status
    }

    /// Waits for the process to end (after a SIGKILL).
    fn reap(&mut self) {
        let before = cpu::Cpu::children();
        if let Ok(s) = self.child.wait() {
            self.status = Some(s);
            self.cpu = Some(cpu::Cpu::children().since(&before));
        }
    }
}

struct Launch {
    bin_dir: PathBuf,
    run_dir: PathBuf,
    domain: u16,
    procs: Vec<Proc>,
    /// `--two-hosts`: the network namespaces of host A and host B (open files the Link
    /// holds); each node runs in its host's with discovery range SUBNET, which there reaches
    /// only the veth pair.
    netns: Option<(RawFd, RawFd)>,
    /// Lock-step: the CPUs of each half (`placement`), when the nodes are kept on them.
    halves: Option<(Vec<usize>, Vec<usize>)>,
}

impl Launch {
    fn spawn(&mut self, name: &'static str, program: &str, args: &[String]) -> Result<(), String> {
        let child = self.start(name, program, args, None)?;
        self.procs.push(Proc {
            name,
            program: program.to_string(),
            args: args.to_vec(),
            child,
            status: None,
            restarted: false,
            respawns: 0,
            cpu: None,
        });
        Ok(())
    }

    /// The log file of node `name`.
    fn log_path(&self, name: &str) -> PathBuf {
        self.run_dir.join("logs").join(format!("{name}.log"))
    }

    /// Kills process `i` (its whole group) and starts it again with the same arguments and
    /// a fresh log: for a node that hung in its start-up, before the experiment began.
    fn restart(&mut self, i: usize) -> Result<(), String> {
        let p = &mut self.procs[i];
        let _ = killpg(p.pgid(), Signal::SIGKILL);
        let _ = p.child.wait();
        let (name, program, args) = (p.name, p.program.clone(), p.args.clone());
        let child = self.start(name, &program, &args, None)?;
        let p = &mut self.procs[i];
        p.child = child;
        p.status = None;
        p.restarted = true;
        Ok(())
    }

    /// Starts process `i`, which exited during the run (`why`), again with the same
    /// arguments; its log goes on in the same file after a line that says why.
    fn respawn(&mut self, i: usize, why: &str) -> Result<(), String> {
        let p = &mut self.procs[i];
        if p.status.is_none() {
            p.reap();
        }
        let (name, program, args) = (p.name, p.program.clone(), p.args.clone());
        let child = self.start(name, &program, &args, Some(why))?;
        let p = &mut self.procs[i];
        p.child = child;
        p.status = None;
        p.respawns += 1;
        Ok(())
    }

    fn start(
        &mut self,
        name: &'static str,
        program: &str,
        args: &[String],
        respawned_after: Option<&str>,
    ) -> Result<Child, String> {
        let exe = self.bin_dir.join(program);
        if !exe.is_file() {
            return Err(format!(
                "{}: no such binary (build with `cargo build --release`)",
                exe.display()
            ));
        }
        let path = self.log_path(name);
        let log = match respawned_after {
            None => File::create(&path),
            Some(why) => fs::OpenOptions::new()
                .append(true)
                .create(true)
                .open(&path)
                .and_then(|mut f| {
                    use std::io::Write;
                    writeln!(f, "--- pneumarm_launch: {why}; started again ---")?;
                    Ok(f)
                }),
        }
        .map_err(|e| format!("log file for {name}: {e}"))?;
        let err = log.try_clone().map_err(|e| e.to_string())?;
        use std::os::unix::process::CommandExt;
        // One host: DDS on loopback only. Two hosts: SUBNET inside a namespace that holds
        // nothing but lo and the veth end.
        let mut cmd = Command::new(&exe);
        let range = match self.netns {
            None => "LOCALHOST",
            Some((a, b)) => {
                let ns = match twohosts::Host::of(name) {
                    twohosts::Host::A => a,
                    twohosts::Host::B => b,
                };
                twohosts::join_netns(&mut cmd, ns);
                "SUBNET"
            }
        };
        if let Some(cpus) = self.halves.as_ref().and_then(|(a, b)| {
            placement::half(name).map(|h| match h {
                placement::Half::First => a.as_slice(),
                placement::Half::Second => b.as_slice(),
            })
        }) {
            placement::keep_on(&mut cmd, cpus);
        }
        let child = cmd
            .args(args)
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", range)
            .env("ROS_DOMAIN_ID", self.domain.to_string())
            .env_remove("ROS_STATIC_PEERS")
            .stdin(Stdio::null())
            .stdout(log)
            .stderr(err)
            // Its own process group: the terminal's Ctrl-C reaches only the launcher, which
            // then stops the nodes in order.
            .process_group(0)
            .spawn()
            .map_err(|e| format!("starting {name}: {e}"))?;
        match &self.netns {
            None => log::info!("started {name} (pid {})", child.id()),
            Some(_) => log::info!(
                "started {name} (pid {}) on host {:?}",
                child.id(),
                twohosts::Host::of(name)
            ),
        }
        Ok(child)
    }

    /// Stops every node still running, in reverse start order except the recorder, which
    /// goes last so that it records everything the others sent.
    fn stop_all(&mut self) {
        let mut order: Vec<usize> = (0..self.procs.len()).rev().collect();
        if let Some(pos) = order.iter().position(|&i| self.procs[i].name == "recorder") {
            let r = order.remove(pos);
            order.push(r);
        }
        for i in order {
            let p = &mut self.procs[i];
            if p.poll().is_some() {
                continue;
            }
            let _ = killpg(p.pgid(), Signal::SIGINT);
            let deadline = Instant::now() + Duration::from_secs(10);
            while p.poll().is_none() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(10));
            }
            if p.poll().is_none() {
                log::warn!("{} did not stop within 10 s of SIGINT; killing it", p.name);
                let _ = killpg(p.pgid(), Signal::SIGKILL);
                p.reap();
            }
        }
        // Anything a node left in its group goes too.
        for p in &self.procs {
            let _ = killpg(p.pgid(), Signal::SIGKILL);
        }
    }
}

impl Drop for Launch {
    fn drop(&mut self) {
        self.stop_all();
    }
}

/// What the launcher watches, without subscribing to the chain's own topics (each reader
/// there would cost every period a datagram and its acknowledgement): `/clock` for the
/// progress (in real time; in lock-step the phase's stamps are the simulated time, one reader
/// fewer), and the recorder's `/diagnostics`, which hold the newest stamp it received on
/// each topic of the lock-step chain.
struct Monitor<'n> {
    /// The ROS graph, for another run's nodes on the domain.
    graph: GraphWatcher<'n>,
    clock: Option<Subscription<'n, Clock>>,
    diagnostics: Subscription<'n, DiagnosticArray>,
    /// For the progress line: best effort, newest only (`/clock`'s QoS: no acknowledgements
    /// to send).
    phase: Subscription<'n, TaskPhase>,
    ball: Subscription<'n, PoseStamped>,
    /// The bridge's mode, for its stop on a lost link: best effort too (the stop is latched
    /// and its state sent every period).
    bridge: Subscription<'n, BridgeState>,
    /// When the bridge stopped for a lost link (its state's stamp), s.
    link_lost_s: Option<f64>,
    status: progress::Status,
    /// The newest `/clock` (lock-step: the newest phase stamp), ns.
    clock_ns: Option<i128>,
    /// Per recorded topic (as the recorder names it), the newest stamp it reported, ns: how
    /// far each link of the chain has come, and at the end whether the recorder has it all.
    recorded: HashMap<String, i128>,
    /// The newest phase stamp received: the task's own time, ns.
    phase_ns: Option<i128>,
    /// A node that ends the run (`--linger`) said it has finished: its name as the launcher
    /// knows it and its last stamp, ns.
    finished: Option<(&'static str, i128)>,
}

/// The chain in order: the topic as the recorder names it in `/diagnostics`, and the node
/// that publishes it.
const CHAIN_TOPICS: [(&str, &str); 8] = [
    (topics::JOINT_STATES.name(), "plant"),
    (topics::IMPEDANCE_REFERENCE.name(Arm::Left), "ball_task"),
    (topics::IMPEDANCE_REFERENCE.name(Arm::Right), "ball_task"),
    (topics::IMPEDANCE_STATE.name(Arm::Left), "left_impedance"),
    (topics::IMPEDANCE_STATE.name(Arm::Right), "right_impedance"),
    (topics::PRESSURE_COMMAND.name(Arm::Left), "left_sac"),
    (topics::PRESSURE_COMMAND.name(Arm::Right), "right_sac"),
    (topics::PRESSURE_SETPOINTS.name(), "pressure_bridge"),
];

fn ns(t: &Time) -> i128 {
    i128::from(t.sec) * 1_000_000_000 + i128::from(t.nanosec)
}

/// `12.340000000` (seconds) → ns.
fn parse_stamp(s: &str) -> Option<i128> {
    let (sec, frac) = s.split_once('.').unwrap_or((s, "0"));
    let sec: i128 = sec.parse().ok()?;
    let frac = format!("{frac:0<9}");
    let nanos: i128 = frac.get(..9)?.parse().ok()?;
    Some(sec * 1_000_000_000 + nanos)
}

impl<'n> Monitor<'n> {
    fn new(node: &'n Node, real_time: bool) -> Result<Monitor<'n>, NodeError> {
        Ok(Monitor {
            graph: GraphWatcher::new(node)?,
            clock: if real_time {
                Some(node.subscription(topics::CLOCK.name(), qos::clock())?)
            } else {
                None
            },
            diagnostics: node.subscription(topics::DIAGNOSTICS.name(), qos::reliable(10))?,
            phase: node.subscription(topics::TASK_PHASE.name(), qos::clock())?,
            ball: node.subscription(topics::BALL_POSE.name(), qos::clock())?,
            bridge: node.subscription(topics::BRIDGE_STATE.name(), qos::clock())?,
            link_lost_s: None,
            status: progress::Status::default(),
            clock_ns: None,
            recorded: HashMap::new(),
            phase_ns: None,
            finished: None,
        })
    }

    /// The simulated time seen reaches `t`, ns.
    fn reached(&mut self, t: i128) {
        self.clock_ns = self.clock_ns.max(Some(t));
    }

    fn drain(&mut self) {
        if let Some(clock) = &self.clock {
            let newest = clock.take_all().iter().map(|m| ns(&m.clock)).max();
            if let Some(t) = newest {
                self.reached(t);
            }
        }
        if let Some(m) = self.phase.take_all().pop() {
            let t = ns(&m.header.stamp);
            self.phase_ns = self.phase_ns.max(Some(t));
            if self.clock.is_none() {
                self.reached(t);
            }
            self.status.phase = Some(m.label);
        }
        if let Some(t) = self.clock_ns {
            self.status.sim_s = t as f64 * 1e-9;
        }
        for m in self.ball.take_all() {
            let t = ns(&m.header.stamp) as f64 * 1e-9;
            self.status.ball(t, m.pose.position.z);
        }
        for m in self.bridge.take_all() {
            if m.mode == BridgeState::LINK_LOST && self.link_lost_s.is_none() {
                self.link_lost_s = Some(ns(&m.header.stamp) as f64 * 1e-9);
            }
        }
        for m in self.diagnostics.take_all() {
            for status in &m.status {
                let Some(who) = ["ball_task", "plant"]
                    .into_iter()
                    .find(|n| status.name.strip_prefix('/') == Some(*n))
                else {
                    continue;
                };
                let at = status
                    .values
                    .iter()
                    .find(|kv| kv.key == pneumarm_node::runtime::FINISHED_AT)
                    .and_then(|kv| parse_stamp(&kv.value));
                if let (Some(t), None) = (at, self.finished) {
                    self.finished = Some((who, t));
                }
            }
            for status in m.status.iter().filter(|s| s.name.ends_with("recorder")) {
                for kv in &status.values {
                    let Some(topic) = kv.key.strip_suffix(" newest_stamp") else {
                        continue;
                    };
                    let Some(t) = parse_stamp(&kv.value) else {
                        continue;
                    };
                    let e = self.recorded.entry(topic.to_string()).or_insert(t);
                    *e = (*e).max(t);
                    // Lock-step: the plant's time also when the task never answers.
                    if self.clock.is_none() && topic == topics::JOINT_STATES.name() {
                        self.reached(t);
                    }
                }
            }
        }
    }

    /// The first link of the chain that has not answered the newest state: its topic and the
    /// node that publishes it.
    fn silent(&self) -> Option<(&'static str, &'static str, f64)> {
        let t = *self.recorded.get(CHAIN_TOPICS[0].0)?;
        // After the states, each link answers the one before it.
        CHAIN_TOPICS[1..].iter().find_map(|&(topic, node)| {
            let seen = self.recorded.get(topic).copied().unwrap_or(i128::MIN);
            (seen < t).then_some((topic, node, t as f64 * 1e-9))
        })
    }
}

/// Of the recorder's newest stamps per topic, those it has not yet received up to `t`, ns,
/// with the newest stamp it has of each, sorted. Only the table's reliable, volatile topics
/// count: every one of them is published at least once per period up to the task's last
/// stamp, while a latched topic's only sample is older and a best-effort one (`/clock`) may
/// lose its last by design.
fn behind(recorded: &HashMap<String, i128>, t: i128) -> Vec<(&str, i128)> {
    let mut behind: Vec<(&str, i128)> = recorded
        .iter()
        .filter(|(name, &newest)| {
            newest < t && topics::find(name).is_some_and(|info| info.qos.is_reliable_volatile())
        })
        .map(|(name, &newest)| (name.as_str(), newest))
        .collect();
    behind.sort();
    behind
}

/// How long a run that ended normally waits for the recorder to receive everything.
const RECORDER_CATCH_UP: Duration = Duration::from_secs(10);

/// At a normal end, before any node is stopped: waits until the recorder has received every
/// recorded topic up to `target`, the finished node's last stamp, ns ([`behind`]), at most
/// [`RECORDER_CATCH_UP`]. The node that ended the
/// run is still there ([`pneumarm_node::runtime::LINGER`]).
///
/// A node stopped while the recorder is behind takes with it what it sent and the recorder has
/// not yet received: its reliable writer is gone and can repair nothing, and the bag ends
/// early without a gap to show for it. The recorder falls behind when it is short of CPU;
/// starved for 1.5 s at the end of a lock-step run, it had 429 of 9302 messages per topic still
/// to come when the nodes were stopped (and, once, 74 on a loaded CI machine).
fn await_recorder(monitor: &mut Monitor, launch: &mut Launch, shutdown: &Shutdown, target: i128) {
    let start = Instant::now();
    loop {
        monitor.drain();
        let lagging = behind(&monitor.recorded, target);
        if lagging.is_empty() && !monitor.recorded.is_empty() {
            log::info!(
                "the recorder has every topic up to t = {:.2} s ({:.2} s after the end)",
                target as f64 * 1e-9,
                start.elapsed().as_secs_f64()
            );
            return;
        }
        let recorder_gone = launch
            .procs
            .iter_mut()
            .find(|p| p.name == "recorder")
            .is_none_or(|p| p.poll().is_some());
        if recorder_gone || shutdown.requested() {
            return;
        }
        if start.elapsed() > RECORDER_CATCH_UP {
            let list: Vec<String> = lagging
                .iter()
                .map(|(topic, t)| format!("{topic} up to {:.2} s", *t as f64 * 1e-9))
                .collect();
            let why = format!(
                "the recorder had not received everything {:.0} s after the end at t = {:.2} s \
                 ({}); the bag ends early",
                RECORDER_CATCH_UP.as_secs_f64(),
                target as f64 * 1e-9,
                if list.is_empty() {
                    "no report from it".to_string()
                } else {
                    list.join(", ")
                }
            );
            log::warn!("{why}");
            println!("warning: {why}");
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// How long the launcher looks for another run's nodes on its domain before it starts its own.
const GRAPH_LOOK: Duration = Duration::from_millis(300);

/// The graph the plant needs before its first state: (topic, writers, readers) as DDS
/// discovery must show them (other participants only: not the launcher's own monitor).
const GRAPH: &[(&str, usize, usize, &str)] = &[
    (
        topics::JOINT_STATES.name(),
        0,
        6,
        "ball_task, impedance, sac, recorder",
    ),
    (
        topics::WRENCH.name(Arm::Left),
        0,
        2,
        "left impedance_controller, recorder",
    ),
    (
        topics::WRENCH.name(Arm::Right),
        0,
        2,
        "right impedance_controller, recorder",
    ),
    (
        topics::CHAMBER_PRESSURES.name(),
        0,
        4,
        "sac_controller x2, pressure_bridge, recorder",
    ),
    (topics::AIR_SUPPLY.name(), 0, 1, "recorder"),
    (
        topics::IMPEDANCE_REFERENCE.name(Arm::Left),
        1,
        2,
        "ball_task -> left impedance",
    ),
    (
        topics::IMPEDANCE_REFERENCE.name(Arm::Right),
        1,
        2,
        "ball_task -> right impedance",
    ),
    (topics::TASK_PHASE.name(), 1, 1, "ball_task -> recorder"),
    (
        topics::IMPEDANCE_STATE.name(Arm::Left),
        1,
        2,
        "left impedance -> left sac",
    ),
    (
        topics::IMPEDANCE_STATE.name(Arm::Right),
        1,
        2,
        "right impedance -> right sac",
    ),
    (
        topics::PRESSURE_COMMAND.name(Arm::Left),
        1,
        2,
        "left sac -> bridge",
    ),
    (
        topics::PRESSURE_COMMAND.name(Arm::Right),
        1,
        2,
        "right sac -> bridge",
    ),
    (
        topics::PRESSURE_SETPOINTS.name(),
        1,
        1,
        "pressure_bridge -> recorder",
    ),
];

/// How long a node may take to join DDS before it counts as hung in its start-up.
const STARTUP_HANG: Duration = Duration::from_secs(15);

/// Whether the node's log shows it joined DDS: every node's first line then names its
/// domain (`/plant on domain 0, discovery LOCALHOST …`).
fn announced(log: &Path) -> bool {
    std::fs::read_to_string(log).is_ok_and(|text| text.contains(" on domain "))
}

fn await_graph(node: &Node, shutdown: &Shutdown, launch: &mut Launch) -> Result<(), String> {
    let start = Instant::now();
    loop {
        let mut missing = Vec::new();
        for (topic, w, r, who) in GRAPH {
            let pubs = node
                .discovered_publishers(topic)
                .map_err(|e| e.to_string())?;
            let subs = node
                .discovered_subscriptions(topic)
                .map_err(|e| e.to_string())?;
            if pubs < *w || subs < *r {
                missing.push(format!(
                    "{topic}: {pubs}/{w} writers, {subs}/{r} readers ({who})"
                ));
            }
        }
        if missing.is_empty() {
            log::info!("graph formed after {:.2} s", start.elapsed().as_secs_f64());
            return Ok(());
        }
        if shutdown.requested() {
            return Err("interrupted while waiting for the graph".into());
        }
        for p in launch.procs.iter_mut() {
            p.poll();
        }
        if let Some(p) = launch.procs.iter().find(|p| p.status.is_some()) {
            return Err(format!(
                "{} exited ({}) before the graph formed; see logs/{}.log",
                p.name,
                p.status.map(|s| s.to_string()).unwrap_or_default(),
                p.name
            ));
        }
        if start.elapsed() > Duration::from_secs(60) {
            return Err(format!(
                "the graph did not form within 60 s: {}",
                missing.join("; ")
            ));
        }
        // A node that has not announced itself (`… on domain N …`, every node's first log
        // line once it has joined DDS) this long after its start hung in its DDS start-up
        // (seen about once in 200 starts, inside RustDDS's entity creation): restart it once.
        // Nothing has happened yet: the plant starts only once the graph has formed.
        if start.elapsed() > STARTUP_HANG {
            for i in 0..launch.procs.len() {
                let p = &launch.procs[i];
                if p.restarted || p.status.is_some() || announced(&launch.log_path(p.name)) {
                    continue;
                }
                log::warn!(
                    "{} has not joined DDS {:.0} s after its start; restarting it once",
                    p.name,
                    STARTUP_HANG.as_secs_f64()
                );
                launch.restart(i)?;
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn default_run_dir() -> PathBuf {
    let secs = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    // UTC civil time from the Unix day count (Howard Hinnant's days-to-civil algorithm).
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    PathBuf::from("runs").join(format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    ))
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err((code, message)) => {
            eprintln!("pneumarm_launch: error: {message}");
            ExitCode::from(code)
        }
    }
}

fn run() -> Result<(), (u8, String)> {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let o = parse(&argv).map_err(|e| (2, e))?;
    if o.help {
        print!("{USAGE}");
        return Ok(());
    }
    // First, while this process has one thread: a user namespace, if network namespaces
    // need one (not root).
    let privileges = o
        .two_hosts
        .then(twohosts::enter_user_namespace)
        .transpose()
        .map_err(|e| (1, e))?;
    // Checked before anything starts: a bad file is a usage error.
    let plant = o
        .plant_params
        .as_deref()
        .map(PlantFile::load)
        .transpose()
        .map_err(|e| (2, e))?;
    let config = Configuration {
        paper_structure: o.paper_structure,
        plant,
    };
    pneumarm_node::logging::init_console("pneumarm_launch", &[], o.verbose);
    let shutdown = Shutdown::install().map_err(|e| (1, format!("signal handlers: {e}")))?;
    let bin_dir = match o.bin_dir.clone() {
        Some(d) => d,
        None => std::env::current_exe()
            .ok()
            .and_then(|p| p.parent().map(Path::to_path_buf))
            .ok_or((1, "cannot find the node binaries".to_string()))?,
    };
    let run_dir = o.run_dir.clone().unwrap_or_else(default_run_dir);
    if run_dir.join("bag").exists() {
        return Err((2, format!("{} already holds a run", run_dir.display())));
    }
    fs::create_dir_all(run_dir.join("logs"))
        .map_err(|e| (1, format!("{}: {e}", run_dir.display())))?;
    pneumarm_node::logging::set_log_file(run_dir.join("logs").join("pneumarm_launch.log"));
    let run_config = run_dir.join("run_config.json");
    let record = serde_json::to_string_pretty(&config.json(&o)).expect("JSON") + "\n";
    fs::write(&run_config, record).map_err(|e| (1, format!("{}: {e}", run_config.display())))?;
    log::info!("{}", config.describe());
    println!("{}", config.describe());
    let domain = match o.domain {
        Some(d) => d,
        None => std::env::var("ROS_DOMAIN_ID")
            .ok()
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or(0),
    };
    // Made before the nodes and dropped after them; the namespaces end with their last node.
    let link = if let Some(privileges) = privileges {
        let link = twohosts::Link::create(privileges, o.loss_percent, o.link_delay_ms)
            .map_err(|e| (1, e))?;
        log::info!("{}", link.describe());
        println!("{}", link.describe());
        // The launcher's own participant (the graph, the progress) on the control computer.
        link.enter(twohosts::Host::B).map_err(|e| (1, e))?;
        Some(link)
    } else {
        None
    };
    let mut launch = Launch {
        bin_dir,
        run_dir: run_dir.clone(),
        domain,
        procs: Vec::new(),
        netns: link.as_ref().map(|l| (l.a.netns_fd(), l.b.netns_fd())),
        halves: (o.pin && !o.real_time)
            .then(|| placement::split(&placement::allowed_cpus()))
            .flatten(),
    };
    if let Some((a, b)) = &launch.halves {
        log::info!("lock-step: nodes on CPUs {a:?} and {b:?} (placement; --no-pin to leave it to the scheduler)");
    }
    let result = experiment(&o, &config, &mut launch, &shutdown);
    launch.stop_all();
    if let Some(link) = &link {
        let stats = link.statistics();
        let path = run_dir.join("two_hosts.json");
        let text = serde_json::to_string_pretty(&stats).expect("JSON") + "\n";
        if let Err(e) = fs::write(&path, text) {
            log::warn!("{}: {e}", path.display());
        }
        println!("{}", link_line(&stats));
        // The loop's delay as the plant saw it (its last log line has it).
        let plant_log = fs::read_to_string(launch.log_path("plant")).unwrap_or_default();
        if let Some(l) = plant_log.lines().rfind(|l| l.contains("set point delay")) {
            let from = l.find("set point delay").unwrap_or(0);
            println!("plant: {}", &l[from..]);
        }
    }
    for p in &mut launch.procs {
        if let Some(s) = p.poll() {
            log::info!("{} exited: {s}", p.name);
        }
    }
    let mut used: Vec<(&str, cpu::Cpu)> = launch
        .procs
        .iter()
        .filter_map(|p| p.cpu.map(|c| (p.name, c)))
        .collect();
    used.push(("pneumarm_launch", cpu::Cpu::own()));
    let cpu_line = cpu::summary(&used);
    let outcome = result.map_err(|e| (1, e))?;
    // A recorder that was killed left its MCAP file without its summary and footer (and
    // metadata.yaml behind): the file's complete chunks are rewritten into a complete file
    // and metadata.yaml to match (the cut file kept as `<file>.truncated`), so that the
    // report and every outside reader, rosbags included, open it.
    let bag = run_dir.join("bag");
    if bag.is_dir() && bag_unfinished(&bag) {
        match pneumarm_recorder::recover(&bag) {
            Ok(r) => {
                let msg = format!(
                    "the recorder did not finish its bag: its {} messages up to the last \
                     complete chunk rewritten into a complete file, metadata.yaml with them{}",
                    r.message_count,
                    r.kept_original
                        .map(|k| format!(" (the cut file kept as {})", k.display()))
                        .unwrap_or_default()
                );
                log::warn!("{msg}");
                println!("{msg}");
            }
            Err(e) => log::error!("the recorder did not finish its bag, and recover failed: {e}"),
        }
    }
    let (wall, sim) = (outcome.wall_s, outcome.sim_s);
    println!(
        "run finished: {sim:.2} s simulated in {wall:.2} s wall ({}); outputs in {}",
        if o.real_time {
            "real time"
        } else {
            "lock-step"
        },
        run_dir.display()
    );
    println!("{cpu_line}");
    let events = serde_json::json!({
        "respawned": outcome.respawned,
        "node_failure": outcome.node_failure,
        "safe_stop": outcome.safe_stop,
    });
    let cpu_path = run_dir.join("cpu.json");
    fs::write(
        &cpu_path,
        serde_json::to_string_pretty(&cpu::json(&used, wall, sim)).expect("JSON") + "\n",
    )
    .map_err(|e| (1, format!("{}: {e}", cpu_path.display())))?;
    let events_path = run_dir.join("faults.json");
    fs::write(
        &events_path,
        serde_json::to_string_pretty(&events).expect("JSON") + "\n",
    )
    .map_err(|e| (1, format!("{}: {e}", events_path.display())))?;
    for r in &outcome.respawned {
        println!(
            "respawned: {} at t = {:.2} s ({})",
            r["node"].as_str().unwrap_or("?"),
            r["t_s"].as_f64().unwrap_or(f64::NAN),
            r["why"].as_str().unwrap_or("?")
        );
    }
    if o.report {
        let mut report = Command::new(launch.bin_dir.join("report"));
        report
            .arg(run_dir.join("bag"))
            .arg("--out")
            .arg(&run_dir)
            .arg("--run-config")
            .arg(&run_config);
        if let Some(f) = &config.plant {
            report.arg("--ball-radius").arg(f.ball_radius_m.to_string());
        }
        let status = report.status().map_err(|e| (1, format!("report: {e}")))?;
        if !status.success() {
            return Err((1, format!("report failed ({status})")));
        }
        println!(
            "bag: {}\nplots and summary: {}",
            run_dir.join("bag").display(),
            run_dir.display()
        );
        if let Some(why) = &outcome.node_failure {
            println!("RESULT: FAILED: {why}");
            return Err((1, format!("a node failed: {why}")));
        }
        if let Some(why) = &outcome.safe_stop {
            println!("RESULT: FAILED: safe stop: {why}");
            return Err((3, format!("the experiment stopped safely: {why}")));
        }
        match experiment_failure(&run_dir.join("summary.json")) {
            Ok(None) => println!("RESULT: passed (the task completed, the ball was held)"),
            Ok(Some(why)) => {
                println!("RESULT: FAILED: {why}");
                return Err((3, format!("the experiment failed: {why}")));
            }
            Err(e) => return Err((1, e)),
        }
    }
    if let Some(why) = &outcome.node_failure {
        return Err((1, format!("a node failed: {why}")));
    }
    Ok(())
}

/// One line on what crossed the link: packets each way and what the loss rules dropped.
fn link_line(stats: &serde_json::Value) -> String {
    let side = |h: &str| {
        let s = &stats["hosts"][h];
        let veth = s["veth"].as_str().unwrap_or("");
        let i = &s["interfaces"][veth];
        (
            i["tx_packets"].as_u64().unwrap_or(0),
            s["dropped_by_loss_rule"].as_u64().unwrap_or(0),
        )
    };
    let ((tx_a, drop_b), (tx_b, drop_a)) = ((side("a").0, side("b").1), (side("b").0, side("a").1));
    format!(
        "link: {tx_a} packets A -> B ({drop_b} dropped by the loss rule), {tx_b} packets B -> A \
         ({drop_a} dropped)"
    )
}

/// Why the run's summary says the experiment failed, if it does: the ball left the hands
/// during the carry or fell (the report's drop verdict, which counts falling back onto the
/// stand while carrying), `/clock` jumped (the report's clock check), or the task did not
/// reach DONE.
fn experiment_failure(summary: &Path) -> Result<Option<String>, String> {
    let text = fs::read_to_string(summary).map_err(|e| format!("{}: {e}", summary.display()))?;
    let s: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", summary.display()))?;
    let clock = &s["clock"];
    if clock["jumped"].as_bool() == Some(true) {
        let first = &clock["first_jump"];
        return Ok(Some(format!(
            "the clock jumped ({} steps back, {} forward by more than 1 s; first from {:.3} s \
             to {:.3} s): a second writer of /clock, or the plant started again",
            clock["backwards"],
            clock["jumps_forward"],
            first[0].as_f64().unwrap_or(f64::NAN),
            first[1].as_f64().unwrap_or(f64::NAN)
        )));
    }
    let ball = &s["ball"];
    let verdict = ball["verdict"].as_str().unwrap_or("without a verdict");
    if verdict != "held" {
        let v = &ball["first_violation"];
        return Ok(Some(match (v["t_s"].as_f64(), v["reason"].as_str()) {
            (Some(t), Some(r)) => format!("ball {verdict} at t = {t:.2} s: {r}"),
            _ => format!("ball {verdict}"),
        }));
    }
    let last = s["phases"]
        .as_array()
        .and_then(|p| p.last())
        .and_then(|p| p["label"].as_str());
    if last != Some("done") {
        return Ok(Some(format!(
            "the task did not complete (last phase {})",
            last.unwrap_or("none")
        )));
    }
    Ok(None)
}

/// Runs the nodes until the task is done; the wall and simulated seconds of the run proper.
fn experiment(
    o: &Options,
    config: &Configuration,
    launch: &mut Launch,
    shutdown: &Shutdown,
) -> Result<Outcome, String> {
    // The controllers and the task step on each complete stamp of their inputs in both modes
    // (`--lock-step`): in real time, on their own timers, each would add up to a period of
    // delay to the loop (three nodes, up to 30 ms), which is more than SAC's delay margin
    // (docs/TOPICS.md, real time). The bridge in real time forwards each complete command at once
    // and keeps its own tick for the watchdog; only the plant is paced by the wall clock.
    // The launcher's own participant watches the graph and the chain (with two hosts, from
    // host B, where `run` has put this thread).
    let dds = match launch.netns {
        None => DdsConfig::localhost(launch.domain),
        Some(_) => DdsConfig {
            domain_id: launch.domain,
            range: pneumarm_node::DiscoveryRange::Subnet,
        },
    };
    let node = Node::builder("pneumarm_launch")
        .args(RosArgs::parse(Vec::<String>::new()).map_err(|e| e.to_string())?)
        .dds(dds)
        .build()
        .map_err(|e| e.to_string())?;
    let mut monitor = Monitor::new(&node, o.real_time).map_err(|e| e.to_string())?;
    let second_run = |name: &str, domain: u16| {
        format!(
            "another node {name} is on DDS domain {domain} (another run of the suite?): two \
             runs on one domain mix their messages; give each its own --domain"
        )
    };
    // Before any node starts: another run's nodes on this domain (its participants answer
    // ours within a few tens of milliseconds; each of its writers would feed our nodes).
    let look = Instant::now();
    while look.elapsed() < GRAPH_LOOK {
        monitor.graph.update();
        if let Some(name) = ["/plant", "/ball_task", "/recorder"]
            .into_iter()
            .find(|n| monitor.graph.participants_with_node(n) > 0)
        {
            log::info!(
                "{name} seen {:.3} s after the launcher joined domain {}",
                look.elapsed().as_secs_f64(),
                launch.domain
            );
            return Err(second_run(name, launch.domain));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let lock = Some("--lock-step".to_string());
    let bridge_mode = (!o.real_time).then(|| "--lock-step".to_string());
    let sim = ["-p".to_string(), "use_sim_time:=true".to_string()];
    // In a lock-step experiment the plant waits for the chain, so no input can run ahead of
    // a node: the chain's nodes keep no clock (`--no-clock`, no `/clock` reader each) and
    // judge future stamps by the newest they have taken. Not in real time, where the plant
    // runs on while a node is stopped.
    let with = |mode: &Option<String>, ros: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = mode.iter().cloned().collect();
        if mode.is_some() && !o.real_time {
            v.push(pneumarm_node::runtime::NO_CLOCK.into());
        }
        v.push("--ros-args".into());
        v.extend(sim.iter().cloned());
        v.extend(ros.iter().map(|s| s.to_string()));
        v
    };
    let bag = launch.run_dir.join("bag");
    let mut rec = vec!["--output".to_string(), bag.display().to_string()];
    rec.extend(with(&None, &[]));
    launch.spawn("recorder", "recorder", &rec)?;
    let mut task = with(&lock, &[]);
    // Done, it stays on DDS until stopped, and is stopped once the recorder has everything
    // (`await_recorder`).
    task.insert(0, pneumarm_node::runtime::LINGER.into());
    if let Some(f) = &o.task_params {
        task.push("--params-file".into());
        task.push(f.display().to_string());
    }
    // -p overrides apply after every --params-file, wherever they stand.
    task.extend(config.ros_args("ball_task"));
    launch.spawn("ball_task", "ball_task", &task)?;
    for side in ["left", "right"] {
        let ns = format!("__ns:=/{side}_arm");
        let mut args = with(&lock, &["-r", &ns]);
        args.extend(config.ros_args("impedance_controller"));
        launch.spawn(
            if side == "left" {
                "left_impedance"
            } else {
                "right_impedance"
            },
            "impedance_controller",
            &args,
        )?;
    }
    for side in ["left", "right"] {
        let ns = format!("__ns:=/{side}_arm");
        let arm = format!("arm:={side}");
        let mut args = with(&lock, &["-r", &ns, "-p", &arm]);
        args.extend(config.ros_args("sac_controller"));
        launch.spawn(
            if side == "left" {
                "left_sac"
            } else {
                "right_sac"
            },
            "sac_controller",
            &args,
        )?;
    }
    launch.spawn(
        "pressure_bridge",
        "pressure_bridge",
        &with(&bridge_mode, &[]),
    )?;
    debug_assert_eq!(launch.procs.len(), NODES.len());
    if let Some(port) = o.foxglove {
        // Not part of the chain: it subscribes to nothing before the plant's first /clock,
        // so the plant's --await-subscribers never counts it.
        let mut args = vec![
            "--port".to_string(),
            port.to_string(),
            "--address".to_string(),
            o.foxglove_address.clone(),
        ];
        args.extend(with(&None, &[]));
        launch.spawn(FOXGLOVE_NODE, "foxglove_bridge", &args)?;
        let host = if o.foxglove_address.contains(':') {
            format!("[{}]", o.foxglove_address)
        } else {
            o.foxglove_address.clone()
        };
        println!(
            "Foxglove: open ws://{host}:{port} (Open connection, Foxglove WebSocket; layout \
             launch_scripts/foxglove_layout.json)"
        );
    }

    await_graph(&node, shutdown, launch)?;
    // Our plant starts only now: any /plant seen is another run's.
    monitor.graph.update();
    if monitor.graph.participants_with_node("/plant") > 0 {
        return Err(second_run("/plant", launch.domain));
    }

    let mut plant = Vec::new();
    if !o.real_time {
        plant.push("--stepped".to_string());
        // Task, two impedance controllers, two SAC and the recorder.
        plant.push("--await-subscribers".into());
        plant.push("6".into());
    }
    if let Some(d) = o.duration_s {
        plant.push("--duration".into());
        plant.push(d.to_string());
        plant.push(pneumarm_node::runtime::LINGER.into());
    }
    plant.push("--ros-args".into());
    plant.extend(config.ros_args("plant"));
    let start = Instant::now();
    launch.spawn("plant", "plant", &plant)?;
    let mut progress = progress::Progress::new(o.duration_s, o.progress_every);

    let mut last_t = i128::MIN;
    let mut last_progress = Instant::now();
    let mut respawned = Vec::new();
    let mut viewer_gone = false;
    loop {
        std::thread::sleep(Duration::from_millis(20));
        monitor.drain();
        if monitor.clock_ns.is_some() {
            progress.update(&monitor.status);
        }
        let t = monitor.clock_ns.unwrap_or(i128::MIN);
        if t > last_t {
            last_t = t;
            last_progress = Instant::now();
        }
        if let Some(t) = monitor.link_lost_s {
            progress.finish();
            let why = format!(
                "the pressure bridge stopped for a lost link at t = {t:.2} s and vented (too \
                 many periods without a new command; see {})",
                launch.log_path("pressure_bridge").display()
            );
            log::error!(
                "{why}; the suite runs on {:.0} s, then stops",
                SAFE_STOP.as_secs_f64()
            );
            println!("warning: {why}");
            let until = Instant::now() + SAFE_STOP;
            while Instant::now() < until && !shutdown.requested() {
                std::thread::sleep(Duration::from_millis(50));
                monitor.drain();
            }
            return Ok(Outcome {
                wall_s: start.elapsed().as_secs_f64(),
                sim_s: monitor.clock_ns.map_or(t, |c| c as f64 * 1e-9),
                node_failure: None,
                safe_stop: Some(why),
                respawned,
            });
        }
        let sim_s = if last_t == i128::MIN {
            0.0
        } else {
            last_t as f64 * 1e-9
        };
        if let Some((who, t_end)) = monitor.finished {
            // The task done (or the plant's duration up), the node stays until stopped.
            progress.finish();
            let t_s = t_end as f64 * 1e-9;
            log::info!("{who} finished at t = {t_s:.2} s");
            let wall_s = start.elapsed().as_secs_f64();
            await_recorder(&mut monitor, launch, shutdown, t_end);
            return Ok(Outcome {
                wall_s,
                sim_s: sim_s.max(t_s),
                node_failure: None,
                safe_stop: None,
                respawned,
            });
        }
        if shutdown.requested() {
            if !shutdown.stop_requested() && shutdown.take_continued() {
                return Err(format!(
                    "the launcher was stopped and continued at t = {sim_s:.2} s: {}",
                    "its DDS participant's threads ended on EINTR (pneumarm_node::shutdown); \
                     stopping the run"
                ));
            }
            return Err(format!("interrupted at t = {sim_s:.2} s"));
        }
        for i in 0..launch.procs.len() {
            let p = &mut launch.procs[i];
            let Some(status) = p.poll() else { continue };
            let name = p.name;
            if name == FOXGLOVE_NODE {
                // The viewer's bridge is no part of the experiment: the run goes on without it.
                if !viewer_gone {
                    viewer_gone = true;
                    progress.finish();
                    let why = format!(
                        "{name} exited ({status}) at t = {sim_s:.2} s; the run goes on without \
                         the live view; see {}",
                        launch.log_path(name).display()
                    );
                    log::warn!("{why}");
                    println!("warning: {why}");
                }
                continue;
            }
            let normal = status.success() && (name == "ball_task" || name == "plant");
            if normal {
                progress.finish();
                log::info!("{name} finished at t = {sim_s:.2} s");
                let wall_s = start.elapsed().as_secs_f64();
                if let Some(t) = monitor.phase_ns {
                    await_recorder(&mut monitor, launch, shutdown, t);
                }
                return Ok(Outcome {
                    wall_s,
                    sim_s,
                    node_failure: None,
                    safe_stop: None,
                    respawned,
                });
            }
            let why = format!("{name} exited ({status}) at t = {sim_s:.2} s");
            if o.real_time && RESPAWNABLE.contains(&name) && p.respawns < o.respawn {
                let n = p.respawns + 1;
                progress.finish();
                log::warn!("{why}; starting it again ({n} of at most {})", o.respawn);
                launch.respawn(i, &why)?;
                respawned.push(
                    serde_json::json!({"node": name, "t_s": sim_s, "why": status.to_string()}),
                );
                continue;
            }
            progress.finish();
            let why = format!("{why}; see {}", launch.log_path(name).display());
            if o.real_time {
                // The rest of the suite goes on for a while, so that the bridge's watchdog
                // brings the arms to rest as it would on the robot, and the bag shows it.
                log::error!(
                    "{why}; the suite runs on {:.0} s for the bridge's safe stop, then stops",
                    SAFE_STOP.as_secs_f64()
                );
                let until = Instant::now() + SAFE_STOP;
                while Instant::now() < until && !shutdown.requested() {
                    std::thread::sleep(Duration::from_millis(50));
                    monitor.drain();
                }
            }
            return Ok(Outcome {
                wall_s: start.elapsed().as_secs_f64(),
                sim_s,
                node_failure: Some(why),
                safe_stop: None,
                respawned,
            });
        }
        if !o.real_time && last_t != i128::MIN && last_progress.elapsed() > o.stall_timeout {
            return Err(match monitor.silent() {
                Some((topic, who, t)) => format!(
                    "lock-step stalled at t = {t:.2} s: {who} sent nothing on {topic} for that \
                     state within {:.0} s; see its log",
                    o.stall_timeout.as_secs_f64()
                ),
                None => format!(
                    "lock-step stalled at t = {sim_s:.2} s: the plant took no step although every \
                     node answered; see logs/plant.log"
                ),
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// At the end the launcher waits for the reliable, volatile topics only: a latched
    /// topic's one sample is from the start, and `/clock` (best effort) may lose its last.
    #[test]
    fn the_recorder_is_behind_on_the_reliable_topics_it_has_not_received_to_the_end() {
        let end = 93_000_000_000;
        let mut recorded: HashMap<String, i128> = [
            ("/joint_states", end),
            ("/task_phase", end - 10_000_000),
            ("/left_arm/pressure_command", end + 10_000_000),
            ("/tf_static", 0),
            ("/robot_description", 0),
            ("/clock", end - 500_000_000),
            ("/not_in_the_table", 0),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        assert_eq!(
            behind(&recorded, end),
            vec![("/task_phase", end - 10_000_000)]
        );
        recorded.insert("/task_phase".into(), end);
        assert_eq!(behind(&recorded, end), vec![]);
        recorded.insert("/air_supply".into(), 1);
        recorded.insert("/ball/pose".into(), 2);
        assert_eq!(
            behind(&recorded, end),
            vec![("/air_supply", 1), ("/ball/pose", 2)]
        );
    }

    /// A node counts as joined once its log names its domain; a log with only the DDS
    /// layer's start-up warnings, or none, does not.
    #[test]
    fn the_recorders_stamps_parse_to_nanoseconds() {
        assert_eq!(parse_stamp("12.340000000"), Some(12_340_000_000));
        assert_eq!(parse_stamp("0.000000001"), Some(1));
        assert_eq!(parse_stamp("7.5"), Some(7_500_000_000));
        assert_eq!(parse_stamp("3"), Some(3_000_000_000));
        assert_eq!(parse_stamp("x.1"), None);
    }

    #[test]
    fn a_node_has_joined_once_its_log_names_its_domain() {
        let dir =
            std::env::temp_dir().join(format!("pneumarm_launch_announced_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let log = dir.join("node.log");
        assert!(!announced(&log), "no log yet");
        std::fs::write(
            &log,
            "[WARN] [1.0] [sac_controller] [rustdds::network::udp_listener]: No multicast joins\n",
        )
        .unwrap();
        assert!(!announced(&log));
        std::fs::write(
            &log,
            "[INFO] [1.1] [sac_controller]: /left_arm/sac_controller on domain 77, discovery \
             LOCALHOST (127.0.0.1 only)\n",
        )
        .unwrap();
        assert!(announced(&log));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    fn config(paper: bool, plant: Option<&str>) -> Configuration {
        Configuration {
            paper_structure: paper,
            plant: plant.map(|p| PlantFile {
                given: PathBuf::from(p),
                absolute: PathBuf::from(p),
                ball_radius_m: 0.11,
            }),
        }
    }

    #[test]
    fn options_parse() {
        let args = |s: &str| s.split_whitespace().map(String::from).collect::<Vec<_>>();
        let o = parse(&args("--paper-structure --plant-params f.yaml")).unwrap();
        assert!(o.paper_structure);
        assert_eq!(o.plant_params, Some(PathBuf::from("f.yaml")));
        let o = parse(&args("")).unwrap();
        assert!(!o.paper_structure && o.plant_params.is_none() && !o.verbose);
        assert!(parse(&args("--verbose")).unwrap().verbose);
        assert!(parse(&args("--plant-params")).is_err());
        assert!(USAGE.contains("--paper-structure") && USAGE.contains("--plant-params FILE"));
    }

    /// `--two-hosts` and its link options; the link options alone, or Foxglove beside it,
    /// refused.
    #[test]
    fn two_hosts_options() {
        let args = |s: &str| s.split_whitespace().map(String::from).collect::<Vec<_>>();
        let o = parse(&args("--two-hosts --loss 2.5 --link-delay 3 --real-time")).unwrap();
        assert!(o.two_hosts);
        assert_eq!((o.loss_percent, o.link_delay_ms), (2.5, 3.0));
        let o = parse(&args("--two-hosts")).unwrap();
        assert_eq!((o.loss_percent, o.link_delay_ms), (0.0, 0.0));
        for bad in [
            "--loss 2",
            "--link-delay 1",
            "--two-hosts --loss 101",
            "--two-hosts --loss -1",
            "--two-hosts --loss x",
            "--two-hosts --link-delay 20000",
            "--two-hosts --foxglove",
        ] {
            assert!(parse(&args(bad)).is_err(), "{bad}");
        }
    }

    /// `--foxglove` takes an optional port; the bridge listens on this host only unless told.
    #[test]
    fn foxglove_port_is_optional() {
        let args = |s: &str| s.split_whitespace().map(String::from).collect::<Vec<_>>();
        assert_eq!(parse(&args("")).unwrap().foxglove, None);
        let o = parse(&args("--foxglove --real-time")).unwrap();
        assert_eq!(o.foxglove, Some(8765));
        assert!(o.real_time);
        assert_eq!(o.foxglove_address, "127.0.0.1");
        let o = parse(&args("--foxglove 9001 --foxglove-address 0.0.0.0")).unwrap();
        assert_eq!(o.foxglove, Some(9001));
        assert_eq!(o.foxglove_address, "0.0.0.0");
        assert!(parse(&args("--foxglove-address localhost")).is_err());
        assert!(
            parse(&args("--foxglove 70000")).is_err(),
            "not a port: an unknown argument"
        );
    }

    /// Each node program gets its crate's list, as `-p` overrides that the node's own
    /// argument parser reads back to the same names and values; pneumarm's structure gets
    /// none.
    #[test]
    fn paper_structure_overrides_reach_each_program() {
        let paper = config(true, None);
        for (program, list) in PAPER_STRUCTURE {
            assert!(!list.is_empty(), "{program}");
            let mut argv = vec!["--ros-args".to_string()];
            argv.extend(paper.ros_args(program));
            let parsed = RosArgs::parse(argv).unwrap();
            assert_eq!(parsed.params.len(), list.len(), "{program}");
            for (o, (name, value)) in parsed.params.iter().zip(list.iter()) {
                assert_eq!(o.name, *name);
                let v: serde_norway::Value = serde_norway::from_str(value).unwrap();
                assert_eq!(o.value, v, "{program} {name}");
            }
            assert!(config(false, None).ros_args(program).is_empty());
        }
        assert!(paper.ros_args("plant").is_empty());
        assert!(paper.ros_args("pressure_bridge").is_empty());
        let json = paper.json(&parse(&[]).unwrap());
        assert_eq!(json["structure"], "paper");
        assert_eq!(json["plant_params"], SHIPPED_PLANT_PARAMS);
        assert_eq!(
            json["overrides"]["sac_controller"]["joint_torque_feedforward_gain"],
            0.0
        );
        assert_eq!(
            json["overrides"]["impedance_controller"]["gravity_feedforward"],
            false
        );
        assert_eq!(
            json["overrides"]["ball_task"]["load_feedforward.share"],
            0.0
        );
        let ours = config(false, None).json(&parse(&[]).unwrap());
        assert_eq!(ours["structure"], "pneumarm");
        assert_eq!(ours["overrides"], serde_json::json!({}));
    }

    /// The plant file reaches the plant as a parameters file and the task as
    /// `plant_params_file`, quoted so that any path reads back as itself.
    #[test]
    fn plant_params_reach_the_plant_and_the_task() {
        let path = "/tmp/it's: a #plant file.yaml";
        let c = config(false, Some(path));
        assert_eq!(
            c.ros_args("plant"),
            vec!["--params-file".to_string(), path.into()]
        );
        let mut argv = vec!["--ros-args".to_string()];
        argv.extend(c.ros_args("ball_task"));
        let parsed = RosArgs::parse(argv).unwrap();
        assert_eq!(parsed.params.len(), 1);
        assert_eq!(parsed.params[0].name, "plant_params_file");
        assert_eq!(parsed.params[0].value, serde_norway::Value::from(path));
        assert!(c.ros_args("sac_controller").is_empty());
        let json = c.json(&parse(&[]).unwrap());
        assert_eq!(json["plant_params"], path);
        assert_eq!(json["plant_params_readers"]["report"], "--ball-radius 0.11");
    }
}
