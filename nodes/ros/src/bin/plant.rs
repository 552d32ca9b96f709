//! `plant`: the simulated pneumarm robot as a ROS 2 node.
//!
//! Paced by the wall clock (default): steps of `dt_s`, the state published every
//! `publish_period_s`. With `--stepped`: one publish period per message received on
//! `pressure_setpoints`, so that a controller and the plant run in lock-step.
//!
//! Publishes `joint_states`, `{left,right}_arm/wrench`, `chamber_pressures`, `air_supply`
//! (supply pressure, air drawn, mean flow, with the chamber pressures), `ball/pose`,
//! `/tf` (the moving joints and the ball), `/clock` (with `publish_clock`), and once, transient
//! local, `robot_description` and `/tf_static` (the URDF's fixed joints); subscribes
//! `pressure_setpoints`. Relative names follow `-r __ns:=`. See `--help`.

#[path = "plant/config.rs"]
mod config;
#[path = "plant/io.rs"]
mod io;

use std::process::ExitCode;
use std::time::{Duration, Instant};

use config::{Config, OwnArgs};
use io::Io;
use pneumarm_node::runtime::{self, Context, Failure, Mode, Spec};
use pneumarm_node::{Node, Parameters, Shutdown, WaitSet};
use pneumarm_plant::tf_tree::TfTree;
use pneumarm_plant::{Plant, CHAMBERS};
use pneumarm_ros::plant::setpoints::{self, check_age, Delays, SetpointMap};

const SPEC: Spec = Spec {
    name: "plant",
    usage: config::USAGE,
    defaults: Some((
        "built-in params/plant.yaml",
        pneumarm_plant::params::DEFAULT_YAML,
    )),
    lock_step: Some("--stepped"),
    // The plant makes the simulated time.
    follows_clock: false,
    ends_runs: true,
};

/// In stepped mode, the state is re-published this often until the first set point comes,
/// for a controller that subscribes late.
const STEPPED_HEARTBEAT: Duration = Duration::from_millis(500);

/// When the wall-clock pacing falls this far behind (a slow machine, a debugger), it gives
/// up catching up and counts an overrun.
const MAX_LAG: Duration = Duration::from_millis(100);

/// How long `--await-subscribers` waits for the graph.
const AWAIT_TIMEOUT: Duration = Duration::from_secs(60);

fn main() -> ExitCode {
    runtime::main(&SPEC, OwnArgs::parse, |start| {
        start.run_rejoining(configure, run)
    })
}

/// Everything checked before the node joins DDS.
fn configure(p: &Parameters, _: &OwnArgs) -> Result<(Config, TfTree, Kept), Failure> {
    let cfg = config::load(p)?;
    let plant = Plant::new(cfg.plant.clone()).map_err(Failure::of("plant"))?;
    let tree = TfTree::from_urdf(pneumarm_description::URDF, &plant.joint_names())
        .map_err(Failure::run)?;
    let kept = Kept::new(plant, &cfg);
    Ok((cfg, tree, kept))
}

/// The node on one DDS participant; `again` on a new one after a stop and continue, the
/// simulation going on from where it was.
fn run(
    ctx: Context<'_, OwnArgs>,
    (cfg, tree, kept): &mut (Config, TfTree, Kept),
    again: bool,
) -> Result<(), Failure> {
    let node = ctx.node;
    let io = Io::new(node, cfg.shell.publish_clock, tree.clone())?;
    let _params = ctx.serve_read_only_parameters(config::param_rules())?;
    if again {
        log::info!(
            "{} on {} again, with a new DDS participant",
            node.fully_qualified_name(),
            node.dds_config()
        );
    } else {
        log::info!(
            "{} on {}; {}, dt {} s, state every {} s{}",
            node.fully_qualified_name(),
            node.dds_config(),
            match ctx.mode {
                Mode::RealTime => "paced by the wall clock",
                Mode::LockStep => "stepped by set points",
            },
            cfg.plant.dt_s,
            cfg.shell.publish_period_s,
            ctx.own
                .duration_s
                .map(|d| format!(", for {d} s"))
                .unwrap_or_default(),
        );
        log::info!(
            "publishes {}; subscribes {}",
            io.published_topics().join(" "),
            io.setpoints.topic()
        );
    }
    let mut shell = Shell { k: kept, io };
    let duration_s = ctx.own.duration_s;
    let result = match ctx.mode {
        Mode::RealTime => shell.run_paced(ctx.shutdown, duration_s),
        Mode::LockStep => shell.run_stepped(
            node,
            ctx.shutdown,
            duration_s,
            ctx.own.await_subscribers.filter(|_| !again),
        ),
    };
    if result.is_ok() {
        // The duration is up (the call returns at once after a stop): stay with every
        // endpoint alive until stopped, with --linger.
        ctx.finished(&pneumarm_node::time::time_from_secs(shell.k.plant.time_s()));
    }
    // Stopped and continued (SIGSTOP, a debugger): RustDDS's threads have ended on EINTR
    // (pneumarm_node::shutdown). The simulation is this process's state: it goes on, on a
    // new participant, from where it was.
    if result.is_ok() && ctx.continued() {
        log::warn!(
            "stopped and continued at t = {:.3} s: the DDS layer's threads ended on EINTR; \
             joining DDS again, the simulation goes on",
            shell.k.plant.time_s()
        );
    } else {
        shell.report();
    }
    result.map_err(Failure::run)
}

/// Bad set points the node itself rejected (the core counts its own).
#[derive(Debug, Default)]
struct Rejected {
    names: u64,
    stale: u64,
}

/// The plant, its topics and the loop state.
struct Shell<'n, 'k> {
    k: &'k mut Kept,
    io: Io<'n>,
}

/// What the node keeps over a new DDS participant: everything but its endpoints.
struct Kept {
    plant: Plant,
    map: SetpointMap,
    buffer: [f64; CHAMBERS],
    steps_per_publish: u64,
    timeout_s: f64,
    rejected: Rejected,
    accepted: u64,
    overruns: u64,
    out_of_step: u64,
    delays: Delays,
}

impl Kept {
    fn new(plant: Plant, cfg: &Config) -> Kept {
        let map = SetpointMap::new(plant.chamber_names());
        Kept {
            plant,
            map,
            buffer: [0.0; CHAMBERS],
            steps_per_publish: cfg.steps_per_publish,
            timeout_s: cfg.shell.setpoint_timeout_s,
            rejected: Rejected::default(),
            accepted: 0,
            overruns: 0,
            out_of_step: 0,
            delays: Delays::default(),
        }
    }
}

impl Shell<'_, '_> {
    /// Handles one set-point message: the plant takes it, or it is rejected and counted and
    /// the last valid set points stay.
    fn apply(&mut self, msg: &pneumarm_interfaces::pneumarm_msgs::ChamberPressures) {
        let result =
            self.k.map.reorder(msg, &mut self.k.buffer).and_then(|()| {
                check_age(&msg.header.stamp, self.k.plant.time_s(), self.k.timeout_s)
            });
        match result {
            Ok(()) => match self.k.plant.set_pressure_setpoints(&self.k.buffer) {
                Ok(()) => {
                    self.k.accepted += 1;
                    self.k.delays.record(
                        self.k.plant.time_s()
                            - pneumarm_node::time::secs_from_time(&msg.header.stamp),
                    );
                }
                Err(e) => {
                    if self.k.plant.counters().rejected_setpoints == 1 {
                        log::warn!("rejected a set point: {e} (further ones are counted)");
                    }
                }
            },
            Err(e) => {
                let first = self.k.rejected.names + self.k.rejected.stale == 0;
                match e {
                    setpoints::Rejection::Names(_) => self.k.rejected.names += 1,
                    setpoints::Rejection::Stale { .. } => self.k.rejected.stale += 1,
                }
                if first {
                    log::warn!("rejected a set point: {e} (further ones are counted)");
                }
            }
        }
    }

    /// Takes every waiting set-point message; how many there were.
    fn take_setpoints(&mut self) -> usize {
        let mut n = 0;
        while let Some(msg) = self.io.setpoints.take() {
            self.apply(&msg);
            n += 1;
        }
        n
    }

    fn done(&self, shutdown: &Shutdown, duration_s: Option<f64>) -> bool {
        // Half a step of slack against rounding of the accumulated time.
        shutdown.requested()
            || duration_s.is_some_and(|d| self.k.plant.time_s() >= d - 0.5 * self.k.plant.dt_s())
    }

    /// Steps of dt against the wall clock; the state every publish period.
    fn run_paced(&mut self, shutdown: &Shutdown, duration_s: Option<f64>) -> Result<(), String> {
        let dt = Duration::from_secs_f64(self.k.plant.dt_s());
        self.io
            .publish_description(pneumarm_description::URDF, self.k.plant.time_s());
        self.io.publish_state(&self.k.plant);
        let mut start = Instant::now();
        let mut steps: u32 = 0;
        while !self.done(shutdown, duration_s) {
            self.take_setpoints();
            self.k.plant.step();
            steps += 1;
            if self
                .k
                .plant
                .step_count()
                .is_multiple_of(self.k.steps_per_publish)
            {
                self.io.publish_state(&self.k.plant);
            }
            let target = start + dt * steps;
            let now = Instant::now();
            if target > now {
                std::thread::sleep(target - now);
            } else if now - target > MAX_LAG {
                self.k.overruns += 1;
                if self.k.overruns == 1 {
                    log::warn!(
                        "fell {:?} behind the wall clock; not catching up",
                        now - target
                    );
                }
                start = now;
                steps = 0;
            }
        }
        Ok(())
    }

    /// One publish period per set-point message.
    /// Waits until `n` readers of the joint states and a writer of set points have been
    /// discovered, so that no node misses the first state of a lock-step run.
    fn await_subscribers(&self, node: &Node, n: usize, shutdown: &Shutdown) -> Result<(), String> {
        let start = Instant::now();
        let js = self.io.joint_states_topic();
        let sp = self.io.setpoints.topic().to_string();
        loop {
            let readers = node
                .discovered_subscriptions(&js)
                .map_err(|e| e.to_string())?;
            let writers = node.discovered_publishers(&sp).map_err(|e| e.to_string())?;
            if readers >= n && writers >= 1 {
                log::info!(
                    "{readers} readers of {js} and {writers} writer(s) of {sp} after {:.2} s",
                    start.elapsed().as_secs_f64()
                );
                // Discovery seen here runs ahead of matching in the peers: the other nodes'
                // writers must also have matched the recorder's readers, or a loaded machine
                // records a node's first messages in one run and not in the next (seen with
                // 300 ms here, on a CI machine).
                std::thread::sleep(Duration::from_millis(1000));
                return Ok(());
            }
            if shutdown.requested() {
                return Ok(());
            }
            if start.elapsed() > AWAIT_TIMEOUT {
                return Err(format!(
                    "after {} s only {readers} of {n} readers of {js} and {writers} writers of {sp}",
                    AWAIT_TIMEOUT.as_secs()
                ));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn run_stepped(
        &mut self,
        node: &Node,
        shutdown: &Shutdown,
        duration_s: Option<f64>,
        await_subscribers: Option<usize>,
    ) -> Result<(), String> {
        let mut waitset = WaitSet::new().map_err(|e| format!("wait set: {e}"))?;
        waitset
            .add(&mut self.io.setpoints)
            .map_err(|e| format!("wait set: {e}"))?;
        self.io
            .publish_description(pneumarm_description::URDF, self.k.plant.time_s());
        if let Some(n) = await_subscribers {
            self.await_subscribers(node, n, shutdown)?;
        }
        self.io.publish_state(&self.k.plant);
        let mut last_publish = Instant::now();
        let mut started = false;
        while !self.done(shutdown, duration_s) {
            let mut advanced = false;
            while let Some(msg) = self.io.setpoints.take() {
                // Lock-step: only the set points for the state just published move the plant;
                // a repeat for an earlier state (after a heartbeat) is counted and ignored.
                let age =
                    self.k.plant.time_s() - pneumarm_node::time::secs_from_time(&msg.header.stamp);
                if age.abs() > 0.5 * self.k.plant.dt_s() {
                    self.k.out_of_step += 1;
                    continue;
                }
                self.apply(&msg);
                for _ in 0..self.k.steps_per_publish {
                    self.k.plant.step();
                }
                self.io.publish_state(&self.k.plant);
                advanced = true;
                if self.done(shutdown, duration_s) {
                    break;
                }
            }
            if advanced {
                started = true;
                last_publish = Instant::now();
                continue;
            }
            if !started && last_publish.elapsed() >= STEPPED_HEARTBEAT {
                self.io.publish_state(&self.k.plant);
                last_publish = Instant::now();
            }
            waitset
                .wait(Duration::from_millis(100))
                .map_err(|e| format!("wait: {e}"))?;
        }
        Ok(())
    }

    fn report(&self) {
        let c = self.k.plant.counters();
        log::info!(
            "stopping at t = {:.3} s: set points accepted {}, rejected {} (names {}, stale {}, values {}), \
             clamped values {}, undecodable {}, unpublished {}, overruns {}, out of step {}",
            self.k.plant.time_s(),
            self.k.accepted,
            self.k.rejected.names + self.k.rejected.stale + c.rejected_setpoints,
            self.k.rejected.names,
            self.k.rejected.stale,
            c.rejected_setpoints,
            c.clamped_setpoints,
            self.io.setpoints.decode_errors(),
            self.io.publish_failures(),
            self.k.overruns,
            self.k.out_of_step,
        );
        log::info!("{}", self.k.delays.describe());
    }
}
