//! `impedance_controller`: position-based impedance control of one hand as a ROS 2 node, one
//! instance per arm, chosen by the namespace (`-r __ns:=/left_arm` loads the
//! `/left_arm/impedance_controller` section of params/impedance.yaml; its `arm` key says
//! which arm the parameters are for).
//!
//! Subscribes `/joint_states` (this arm's seven joints picked by name), `wrench` (the wrist
//! sensor's reading in `{side}_ft_sensor`) and `impedance_reference`; publishes
//! `impedance_state` (base_link). Keep last 10, reliable; the inputs best effort in real time
//! (docs/TOPICS.md). What it does with them, in lock-step (`--lock-step`) and in real time,
//! is its loop's: [`pneumarm_ros::impedance`]. This binary is the loop's endpoints, its wait
//! (lock-step) or its ticker (real time), its parameter services and `/diagnostics`.
//!
//! Exits 0 on SIGINT/SIGTERM with a one-line report of counts; 2 on a bad configuration
//! (naming the file, node and key); 1 on a failure at run time.

#[path = "impedance_controller/io.rs"]
mod io;

use std::process::ExitCode;
use std::time::Duration;

use io::Io;
use pneumarm_node::diagnostics::Diagnostics;
use pneumarm_node::runtime::{self, Context, Failure, Mode, Spec, Tick, Ticker};
use pneumarm_node::sync::clock_stamp;
use pneumarm_node::{Clock, ParamServer, Shutdown, WaitSet};
use pneumarm_ros::impedance::config::{self, Config};
use pneumarm_ros::impedance::{Input, Loop};

const SPEC: Spec = Spec {
    name: "impedance_controller",
    usage: config::USAGE,
    defaults: Some((
        "built-in params/impedance.yaml",
        pneumarm_impedance::params::DEFAULT_YAML,
    )),
    lock_step: runtime::LOCK_STEP,
    follows_clock: true,
    ends_runs: false,
};

/// In lock-step, waiting this long (wall time) for the inputs of one stamp is worth a
/// warning.
const STALL_WARNING: Duration = Duration::from_secs(3);

fn main() -> ExitCode {
    runtime::main(&SPEC, runtime::no_args, |start| {
        start.run(
            |p, _| Loop::new(config::load(p)?).map_err(Failure::config),
            run,
        )
    })
}

fn run(ctx: Context<'_, ()>, mut lp: Loop) -> Result<(), Failure> {
    let (node, clock) = (ctx.node, ctx.clock);
    // The plant waits for the set points in a lock-step experiment (--no-clock): the valves
    // follow every command there.
    let wait_for_bridge = lp.config().shell.wait_for_bridge && !ctx.no_clock;
    lp.set_wait_for_bridge(wait_for_bridge);
    let cfg = lp.config();
    let io = Io::new(node, ctx.plant_waits(), wait_for_bridge)?;
    let params = ctx.serve_parameters(config::param_rules(), config::load)?;
    log::info!(
        "{} on {}; {:?} arm; {}",
        node.fully_qualified_name(),
        node.dds_config(),
        cfg.core.arm,
        match ctx.mode {
            Mode::RealTime => format!(
                "{}, inputs stale after {} s",
                ctx.describe_mode(cfg.core.control_period_s, ""),
                cfg.shell.input_timeout_s,
            ),
            Mode::LockStep => format!(
                "lock-step on stamps, steps of {} s",
                cfg.core.control_period_s
            ),
        },
    );
    log::info!(
        "publishes {}; subscribes {}",
        io.state_topic(),
        io.subscribed_topics().join(" ")
    );
    log::info!(
        "structure: {}; gravity feedforward {}, acceleration of error {}, null-space gain {} /s",
        if cfg.core.is_paper_structure() {
            "the paper's (every addition of ours off)"
        } else {
            "pneumarm's (with additions not in the paper)"
        },
        cfg.core.gravity_feedforward,
        cfg.core.acceleration_of_error,
        cfg.core.null_space_gain_per_s,
    );
    let mut shell = Shell {
        diagnostics: Diagnostics::new(node)?,
        ticker: Ticker::new(cfg.core.control_period_s),
        lp,
        io,
        params,
    };
    let result = match ctx.mode {
        Mode::LockStep => shell.run_lock_step(ctx.shutdown, clock),
        Mode::RealTime => shell.run_real_time(ctx.shutdown, clock),
    };
    shell.report();
    result.map_err(Failure::run)
}

struct Shell<'n> {
    lp: Loop,
    io: Io<'n>,
    diagnostics: Diagnostics<'n>,
    /// The parameter services; accepted changes are applied between two steps.
    params: ParamServer<'n, Config>,
    /// Real time: the period.
    ticker: Ticker,
}

impl Shell<'_> {
    fn apply_parameter_changes(&mut self) {
        if let Some(change) = self.params.take_change() {
            self.lp.apply(change.value, &change.names);
        }
    }

    /// Every received input, in the order of the subscriptions.
    fn take(&mut self, mut f: impl FnMut(&mut Loop, &Input)) {
        while let Some(m) = self.io.joint_states.take() {
            f(&mut self.lp, &Input::Joints(m));
        }
        while let Some(m) = self.io.wrench.take() {
            f(&mut self.lp, &Input::Wrench(m));
        }
        while let Some(m) = self.io.reference.take() {
            f(&mut self.lp, &Input::Reference(m));
        }
    }

    /// The counters on `/diagnostics`, once a second.
    fn publish_diagnostics(&mut self, clock: &Clock<'_>) {
        if !self.diagnostics.due() {
            return;
        }
        let (c, rejections) = (self.lp.counts(), self.lp.rejections());
        let mut sync = self.lp.sync().counts();
        // Real time: inputs older than the newest of their kind.
        sync.stale += c.out_of_order;
        let mut values = vec![
            ("steps".to_string(), c.steps),
            ("holds".to_string(), c.holds),
            ("restarts for the bridge".to_string(), self.lp.restarts()),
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
            "stopping: steps {}, published {}, repeated {}, holds {}, rejected joint_states {} \
             wrench {} reference {}, out of order {}, future {}, dropped {}, pinv damped steps {} (max \
             lambda^2 {:.3e}), limit holds {}, started again for the bridge {}, undecodable {}, \
             unpublished {}, parameter changes {}, incomplete stamps {}, missed periods {}",
            c.steps,
            c.published,
            c.repeats,
            c.holds,
            r.of("joint_states"),
            r.of("wrench"),
            r.of("impedance_reference"),
            c.out_of_order + sync.stale,
            sync.future,
            sync.overflow,
            c.damped_steps,
            c.max_damping,
            c.limit_held_steps,
            self.lp.restarts(),
            self.io.decode_errors(),
            self.io.publish_failures(),
            c.parameter_changes,
            sync.incomplete,
            self.ticker.missed(),
        );
    }

    /// The bridge's states received (when waiting for it).
    fn take_bridge_states(&mut self) {
        if let Some(b) = &mut self.io.bridge {
            while let Some(m) = b.take() {
                self.lp.keep_bridge_state(&m);
            }
        }
    }

    fn run_lock_step(&mut self, shutdown: &Shutdown, clock: &Clock<'_>) -> Result<(), String> {
        let mut waitset = WaitSet::new().map_err(|e| format!("wait set: {e}"))?;
        for r in [
            waitset.add(&mut self.io.joint_states),
            waitset.add(&mut self.io.wrench),
            waitset.add(&mut self.io.reference),
        ] {
            r.map_err(|e| format!("wait set: {e}"))?;
        }
        let mut warned_stall = false;
        while !shutdown.requested() {
            self.apply_parameter_changes();
            let now = clock_stamp(clock);
            self.take(|lp, m| lp.buffer(m, now));
            self.take_bridge_states();
            for msg in self.lp.take_complete() {
                self.io.publish(msg);
            }
            if let Some((t, missing, waited)) = self.lp.stalled() {
                if !warned_stall && waited > STALL_WARNING {
                    log::warn!(
                        "waiting {:.1} s for {} stamped {}.{:09} (further waits are not \
                         reported)",
                        waited.as_secs_f64(),
                        missing.join(" and "),
                        t.0,
                        t.1
                    );
                    warned_stall = true;
                }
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
            if let Tick::Due(now) = self.ticker.poll(clock) {
                if let Some(msg) = self.lp.tick(&now) {
                    self.io.publish(msg);
                }
            }
            self.ticker.sleep(clock);
        }
        Ok(())
    }
}
