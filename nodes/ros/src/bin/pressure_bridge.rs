//! `pressure_bridge`: both arms' pressure commands to chamber set points, as a ROS 2 node.
//!
//! Subscribes `/left_arm/pressure_command` and `/right_arm/pressure_command`
//! (pneumarm_msgs/PressureCommand by cylinder name `{side}_c{n}`), `/chamber_pressures`
//! (pneumarm_msgs/ChamberPressures) and `/emergency_stop` (std_msgs/Bool, reliable).
//! Publishes the set points through the backend chosen by the parameter `backend` (`dds`:
//! `/pressure_setpoints`, pneumarm_msgs/ChamberPressures, chambers `{side}_s{j}_p{k}` in plant
//! order, absolute Pa) and its state on `pressure_bridge/state` (pneumarm_msgs/BridgeState)
//! every update; all QoS "default" of docs/TOPICS.md. What it does with them (the start, the
//! lock-step merge, the real-time forward and tick, the watchdog, the emergency stop) is its
//! loop's: [`pneumarm_ros::bridge`]. This binary is the loop's endpoints, its DDS backend,
//! its waits and `/diagnostics`. Exits on SIGINT/SIGTERM with a one-line report.

#[path = "pressure_bridge/io.rs"]
mod io;

use std::process::ExitCode;
use std::time::{Duration, Instant};

use io::{DdsBackend, Io};
use pneumarm_node::diagnostics::Diagnostics;
use pneumarm_node::runtime::{self, Context, Failure, Mode, Spec};
use pneumarm_node::sync::clock_stamp;
use pneumarm_node::{Clock, Shutdown, WaitSet};
use pneumarm_ros::bridge::config::{self, Backend, Config};
use pneumarm_ros::bridge::{Input, Loop};

const SPEC: Spec = Spec {
    name: "pressure_bridge",
    usage: config::USAGE,
    defaults: Some((
        "built-in params/pressure_bridge.yaml",
        pneumarm_bridge::DEFAULT_YAML,
    )),
    lock_step: runtime::LOCK_STEP,
    follows_clock: true,
    ends_runs: false,
};

fn main() -> ExitCode {
    runtime::main(&SPEC, runtime::no_args, |start| {
        start.run(|p, _| Ok(config::load(p)?), run)
    })
}

fn run(ctx: Context<'_, ()>, cfg: Config) -> Result<(), Failure> {
    let node = ctx.node;
    let io = Io::new(node, ctx.plant_waits())?;
    let _params = ctx.serve_read_only_parameters(config::param_rules())?;
    let backend = match cfg.backend {
        Backend::Dds => DdsBackend::new(node)?,
    };
    let (published, subscribed) = io.topics();
    log::info!(
        "{} on {}; backend {}; {}",
        node.fully_qualified_name(),
        node.dds_config(),
        cfg.shell.backend,
        ctx.describe_mode(
            cfg.shell.control_period_s,
            "lock-step on complete pressure commands"
        ),
    );
    log::info!(
        "publishes {} {}; subscribes {}",
        backend.topic(),
        published.join(" "),
        subscribed.join(" ")
    );
    let mut shell = Shell {
        period: cfg.shell.control_period_s,
        lp: Loop::new(cfg, backend),
        io,
        diagnostics: Diagnostics::new(node)?,
    };
    let result = match ctx.mode {
        Mode::LockStep => shell.run_lock_step(ctx.shutdown, ctx.clock),
        Mode::RealTime => shell.run_real_time(ctx.shutdown, ctx.clock),
    };
    shell.report();
    result.map_err(Failure::run)
}

struct Shell<'n> {
    lp: Loop<DdsBackend<'n>>,
    io: Io<'n>,
    diagnostics: Diagnostics<'n>,
    period: f64,
}

impl Shell<'_> {
    /// Every received input: emergency stops first, then chamber pressures, then both arms'
    /// commands.
    fn take(&mut self, mut f: impl FnMut(&mut Loop<DdsBackend<'_>>, &Input)) {
        while let Some(m) = self.io.emergency_stop.take() {
            f(&mut self.lp, &Input::EmergencyStop(m.data));
        }
        while let Some(m) = self.io.pressures.take() {
            f(&mut self.lp, &Input::Pressures(m));
        }
        for arm in 0..2 {
            while let Some(m) = self.io.commands[arm].take() {
                f(&mut self.lp, &Input::Command(arm, m));
            }
        }
    }

    /// A wait set on every input (both modes wait on the same four).
    fn inputs_waitset(&mut self) -> Result<WaitSet, String> {
        let mut waitset = WaitSet::new().map_err(|e| format!("wait set: {e}"))?;
        for r in [
            waitset.add(&mut self.io.pressures),
            waitset.add(&mut self.io.commands[0]),
            waitset.add(&mut self.io.commands[1]),
            waitset.add(&mut self.io.emergency_stop),
        ] {
            r.map_err(|e| format!("wait set: {e}"))?;
        }
        Ok(waitset)
    }

    fn run_lock_step(&mut self, shutdown: &Shutdown, clock: &Clock<'_>) -> Result<(), String> {
        let mut waitset = self.inputs_waitset()?;
        while !shutdown.requested() {
            self.publish_diagnostics(clock);
            let now = clock_stamp(clock);
            self.take(|lp, m| lp.buffer(m, now));
            for state in self.lp.take_complete() {
                self.io.publish_state(state);
            }
            waitset
                .wait(Duration::from_millis(50))
                .map_err(|e| format!("wait: {e}"))?;
        }
        Ok(())
    }

    fn run_real_time(&mut self, shutdown: &Shutdown, clock: &Clock<'_>) -> Result<(), String> {
        let mut waitset = self.inputs_waitset()?;
        // The watchdog and the rate limit run on the wall clock, whatever /clock does (a
        // frozen plant stops /clock, and the commands with it: the bridge must still hold,
        // then vent). The set points are stamped with the node's clock (sim time).
        let wall0 = Instant::now();
        while !shutdown.requested() {
            self.publish_diagnostics(clock);
            let clock_now = clock_stamp(clock);
            // The commands' arrival: this wake-up, as one moment.
            let now = wall0.elapsed().as_secs_f64();
            self.take(|lp, m| lp.keep_newest(m, clock_now, now));
            let running = !(clock.is_sim() && clock.now_secs() == 0.0);
            if let Some(state) = self.lp.poll(now, running, &clock.now()) {
                self.io.publish_state(state);
            }
            let wait = match self.lp.next_due() {
                Some(due) => (due - wall0.elapsed().as_secs_f64()).clamp(0.0005, self.period),
                None => 0.001,
            };
            waitset
                .wait(Duration::from_secs_f64(wait))
                .map_err(|e| format!("wait: {e}"))?;
        }
        Ok(())
    }

    /// The counters on `/diagnostics`, once a second.
    fn publish_diagnostics(&mut self, clock: &Clock<'_>) {
        if !self.diagnostics.due() {
            return;
        }
        let (core, c) = (self.lp.core_counts(), self.lp.counts());
        let mut sync = self.lp.sync().counts();
        // Real time: the stamps the loop refused itself.
        sync.stale += c.stale_stamps;
        sync.future += c.future_stamps;
        let mut values = vec![
            ("updates".to_string(), c.updates),
            ("commands accepted".to_string(), core.accepted),
            ("commands refused by the core".to_string(), core.rejected),
            ("holds".to_string(), core.holds),
            ("vents".to_string(), core.vents),
            ("emergency stops".to_string(), core.stops),
            ("undecodable".to_string(), self.io.decode_errors()),
        ];
        values.extend(sync.values());
        values.extend(self.lp.rejections().values());
        let rejected =
            self.lp.rejections().total() + core.rejected + sync.future + self.io.decode_errors();
        let mode = self.lp.mode().map_or("not started".to_string(), |m| {
            format!("{m:?}").to_lowercase()
        });
        let message = format!("{mode}, {} updates, {rejected} inputs rejected", c.updates);
        self.diagnostics
            .publish(clock.now(), message, rejected, &values);
    }

    fn report(&self) {
        let (core, c) = (self.lp.core_counts(), self.lp.counts());
        log::info!(
            "stopping: updates {}, commands accepted {}, refused {} (by the core {}, \
             malformed {}), holds {}, vents {}, emergency stops {} (commands ignored {}), \
             link stops {}, \
             backend errors {}, stale stamps {}, rejected chamber pressures {}, undecodable {}, \
             unpublished {}",
            c.updates,
            core.accepted,
            core.rejected + c.rejected_messages,
            core.rejected,
            c.rejected_messages,
            core.holds,
            core.vents,
            core.stops,
            core.ignored_while_stopped,
            core.link_stops,
            core.backend_errors,
            c.stale_stamps + self.lp.sync().counts().total(),
            c.rejected_pressures,
            self.io.decode_errors(),
            self.io.publish_failures(),
        );
    }
}
