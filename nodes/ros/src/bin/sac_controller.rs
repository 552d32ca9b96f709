//! `sac_controller`: simple adaptive control of one arm's joint subsystems as a ROS 2 node.
//!
//! One process per arm (`-r __ns:=/left_arm -p arm:=left`), or per subsystem
//! (`-p subsystems:=[2]`): each process commands only the cylinders of its subsystems.
//!
//! Subscribes `/joint_states` (sensor_msgs/JointState, the arm's seven joints picked by
//! name), `impedance_state` (pneumarm_msgs/ImpedanceState: θ_m, θ̇_m by joint name) and
//! `/chamber_pressures` (pneumarm_msgs/ChamberPressures: the first good one presets each
//! subsystem's output). Publishes `pressure_command` (pneumarm_msgs/PressureCommand,
//! cylinders `{side}_c{n}`) and `sac_state` (pneumarm_msgs/SacState, one entry per hosted
//! subsystem); all QoS "default" of docs/TOPICS.md. What it does with them, in lock-step
//! (`--lock-step`) and in real time, is its loop's: [`pneumarm_ros::sac`]. This binary is the
//! loop's endpoints, its wait or its ticker, its parameter services and `/diagnostics`.
//! Exits on SIGINT/SIGTERM with a one-line report.

#[path = "sac_controller/io.rs"]
mod io;

use std::process::ExitCode;
use std::time::{Duration, Instant};

use io::Io;
use pneumarm_node::diagnostics::Diagnostics;
use pneumarm_node::runtime::{self, Context, Failure, Mode, Spec, Tick, Ticker};
use pneumarm_node::sync::clock_stamp;
use pneumarm_node::{Clock, ParamServer, Shutdown, WaitSet};
use pneumarm_ros::sac::config::{self, Config};
use pneumarm_ros::sac::{Input, Loop, INPUTS};

const SPEC: Spec = Spec {
    name: "sac_controller",
    usage: config::USAGE,
    defaults: Some((
        "built-in params/sac.yaml",
        pneumarm_sac::params::DEFAULT_YAML,
    )),
    lock_step: runtime::LOCK_STEP,
    follows_clock: true,
    ends_runs: false,
};

fn main() -> ExitCode {
    runtime::main(&SPEC, runtime::no_args, |start| {
        start.run(
            |p, _| Loop::new(config::load(p)?).map_err(Failure::config),
            run,
        )
    })
}

fn run(ctx: Context<'_, ()>, mut lp: Loop) -> Result<(), Failure> {
    let node = ctx.node;
    let cfg = lp.config().clone();
    // The plant waits for the set points in a lock-step experiment (--no-clock): the valves
    // follow every command there.
    let wait_for_bridge = cfg.shell.wait_for_bridge && !ctx.no_clock;
    lp.set_wait_for_bridge(wait_for_bridge);
    let io = Io::new(node, ctx.plant_waits(), wait_for_bridge)?;
    let params = ctx.serve_parameters(config::param_rules(cfg.arm), config::load)?;
    let (published, subscribed) = io.topics();
    lp.set_topics([subscribed[0], subscribed[1], subscribed[2]]);
    log::info!(
        "{} on {}; {} arm, subsystems {:?}; {}",
        node.fully_qualified_name(),
        node.dds_config(),
        cfg.arm.name(),
        cfg.subsystems,
        ctx.describe_mode(cfg.period_s, "lock-step on joint_states + impedance_state"),
    );
    log::info!(
        "publishes {}; subscribes {}",
        published.join(" "),
        subscribed.join(" ")
    );
    let s = &cfg.sac;
    log::info!(
        "structure: {}; joint torque feedforward gain {}, friction compensation gain s1..s4 \
         {:?}, sigma leak target {:?}, H lead d1 s1..s4 {:?} s",
        if s.is_paper_structure() {
            "the paper's (every addition of ours off)"
        } else {
            "pneumarm's (with additions not in the paper)"
        },
        s.s1.torque_feedforward_gain,
        [
            s.s1.friction_compensation_gain,
            s.s2_to_s4[0].friction_compensation_gain,
            s.s2_to_s4[1].friction_compensation_gain,
            s.s2_to_s4[2].friction_compensation_gain,
        ],
        s.s1.adaptation.leak_target,
        [
            s.s1.compensator.d_s[(0, 0)],
            s.s2_to_s4[0].compensator.d_s[(0, 0)],
            s.s2_to_s4[1].compensator.d_s[(0, 0)],
            s.s2_to_s4[2].compensator.d_s[(0, 0)],
        ],
    );

    let mut shell = Shell {
        ticker: Ticker::new(cfg.period_s),
        diagnostics: Diagnostics::new(node)?,
        lp,
        io,
        params,
    };
    let result = match ctx.mode {
        Mode::LockStep => shell.run_lock_step(ctx.shutdown, ctx.clock),
        Mode::RealTime => shell.run_real_time(ctx.shutdown, ctx.clock),
    };
    shell.report();
    result.map_err(Failure::run)
}

struct Shell<'n> {
    lp: Loop,
    io: Io<'n>,
    /// The parameter services; accepted changes are applied between two steps.
    params: ParamServer<'n, Config>,
    diagnostics: Diagnostics<'n>,
    /// Real time: the period.
    ticker: Ticker,
}

impl Shell<'_> {
    fn apply_parameter_changes(&mut self) {
        if let Some(change) = self.params.take_change() {
            self.lp.apply(change.value, &change.names);
        }
    }

    /// The bridge's states received (when waiting for it).
    fn take_bridge_states(&mut self) {
        if let Some(b) = &mut self.io.bridge {
            while let Some(m) = b.take() {
                self.lp.keep_bridge_state(&m);
            }
        }
    }

    /// Every received input: the chamber pressures first (the preset), then the joint and
    /// the impedance states.
    fn take(&mut self, mut f: impl FnMut(&mut Loop, &Input)) {
        while let Some(m) = self.io.pressures.take() {
            f(&mut self.lp, &Input::Pressures(m));
        }
        while let Some(m) = self.io.joint_states.take() {
            f(&mut self.lp, &Input::Joints(m));
        }
        while let Some(m) = self.io.impedance.take() {
            f(&mut self.lp, &Input::Impedance(m));
        }
    }

    fn run_lock_step(&mut self, shutdown: &Shutdown, clock: &Clock<'_>) -> Result<(), String> {
        let mut waitset = WaitSet::new().map_err(|e| format!("wait set: {e}"))?;
        for r in [
            waitset.add(&mut self.io.joint_states),
            waitset.add(&mut self.io.impedance),
            waitset.add(&mut self.io.pressures),
        ] {
            r.map_err(|e| format!("wait set: {e}"))?;
        }
        let warn_after = |lp: &Loop| lp.config().shell.input_wait_warn_s;
        let mut last_progress = Instant::now();
        let mut warned_unmatched = false;
        while !shutdown.requested() {
            self.apply_parameter_changes();
            let now = clock_stamp(clock);
            self.take(|lp, m| lp.buffer(m, now));
            self.take_bridge_states();
            let out = self.lp.take_complete();
            if !out.is_empty() {
                last_progress = Instant::now();
                warned_unmatched = false;
            }
            for (command, state) in out {
                self.io.publish(command, state);
            }
            match self.lp.lacking() {
                Some(lacking)
                    if !warned_unmatched
                        && last_progress.elapsed().as_secs_f64() >= warn_after(&self.lp) =>
                {
                    warned_unmatched = true;
                    log::warn!(
                        "waited {} s for {lacking} to match the buffered stamps",
                        warn_after(&self.lp)
                    );
                }
                Some(_) => {}
                None => last_progress = Instant::now(),
            }
            self.publish_diagnostics(clock);
            waitset
                .wait(Duration::from_millis(50))
                .map_err(|e| format!("wait: {e}"))?;
        }
        Ok(())
    }

    fn run_real_time(&mut self, shutdown: &Shutdown, clock: &Clock<'_>) -> Result<(), String> {
        while !shutdown.requested() {
            self.apply_parameter_changes();
            self.take(|lp, m| lp.keep_newest(m));
            self.take_bridge_states();
            match self.ticker.poll(clock) {
                Tick::Due(stamp) => {
                    if let Some((command, state)) = self.lp.tick(&stamp) {
                        self.io.publish(command, state);
                    }
                }
                Tick::ClockWentBack => self.lp.clock_went_back(),
                Tick::Wait => {}
            }
            self.ticker.sleep(clock);
        }
        Ok(())
    }

    /// The counters on `/diagnostics`, once a second.
    fn publish_diagnostics(&mut self, clock: &Clock<'_>) {
        if !self.diagnostics.due() {
            return;
        }
        let (c, rejections) = (self.lp.counts(), self.lp.rejections());
        let sync = self.lp.sync().counts();
        let mut values = vec![
            ("steps".to_string(), c.steps),
            ("skipped periods".to_string(), c.skipped_periods),
            ("reference holds".to_string(), c.reference_holds),
            ("tracking periods".to_string(), c.tracking_periods),
            ("take-overs".to_string(), self.lp.take_overs()),
            ("missed periods".to_string(), self.ticker.missed()),
            ("undecodable".to_string(), self.io.decode_errors()),
        ];
        values.extend(sync.values());
        values.extend(rejections.values());
        let rejected = rejections.total() + sync.refused() + self.io.decode_errors();
        let message = format!("{} steps, {rejected} inputs rejected", c.steps);
        self.diagnostics
            .publish(clock.now(), message, rejected, &values);
    }

    fn report(&self) {
        let (c, r) = (self.lp.counts(), self.lp.rejections());
        let sync = self.lp.sync().counts();
        log::info!(
            "stopping: steps {}, rejected joint states {}, impedance states {}, chamber \
             pressures {}; stale stamps {}, future stamps {}, skipped periods {}, reference \
             holds {} periods in {}, tracking the bridge {} periods, take-overs {}, core holds \
             {}, undecodable {}, unpublished {}, parameter changes {}, missed periods {}",
            c.steps,
            r.of(INPUTS[0]),
            r.of(INPUTS[1]),
            r.of(INPUTS[2]),
            sync.total() - sync.future,
            sync.future,
            c.skipped_periods,
            c.reference_holds,
            c.reference_hold_count,
            c.tracking_periods,
            self.lp.take_overs(),
            self.lp.core_holds(),
            self.io.decode_errors(),
            self.io.publish_failures(),
            c.parameter_changes,
            self.ticker.missed(),
        );
    }
}
