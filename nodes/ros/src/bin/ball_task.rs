//! `ball_task`: the ball-handling task of the paper as a ROS 2 node.
//!
//! Publishes `left_arm/impedance_reference`, `right_arm/impedance_reference`
//! (pneumarm_msgs/ImpedanceReference, base_link) and `task_phase` (pneumarm_msgs/TaskPhase);
//! subscribes `joint_states`, and watches `pressure_bridge/state` and both impedance states.
//! What it does with them is its loop's: [`pneumarm_ros::task`]. Real time (default): every
//! `control_period_s` of the node's clock; `--lock-step`: on each joint state. Exits 0 once
//! DONE has been published for `done_hold_s` (with `--linger`, once stopped after that:
//! [`pneumarm_node::runtime::LINGER`]), or on SIGINT/SIGTERM.

#[path = "ball_task/io.rs"]
mod io;

use std::process::ExitCode;
use std::time::Duration;

use io::Io;
use pneumarm_node::runtime::{self, Context, Failure, Mode, Spec, Tick, Ticker};
use pneumarm_node::sync::clock_stamp;
use pneumarm_node::time::secs_from_time;
use pneumarm_node::{Clock, Shutdown, WaitSet};
use pneumarm_ros::task::{config, Loop, Watched};

const SPEC: Spec = Spec {
    name: "ball_task",
    usage: config::USAGE,
    defaults: Some((
        "built-in params/ball_task.yaml",
        pneumarm_task::params::DEFAULT_YAML,
    )),
    lock_step: runtime::LOCK_STEP,
    follows_clock: true,
    ends_runs: true,
};

fn main() -> ExitCode {
    runtime::main(&SPEC, runtime::no_args, |start| {
        start.run(
            |p, _| Loop::new(config::load(p)?).map_err(Failure::run),
            run,
        )
    })
}

fn run(ctx: Context<'_, ()>, lp: Loop) -> Result<(), Failure> {
    let node = ctx.node;
    let cfg = lp.config();
    let io = Io::new(node, ctx.plant_waits())?;
    let _params = ctx.serve_read_only_parameters(config::param_rules())?;
    log::info!(
        "{} on {}; {}; ball at [{:.3}, {:.3}, {:.3}] m, radius {} m",
        node.fully_qualified_name(),
        node.dds_config(),
        ctx.describe_mode(cfg.shell.control_period_s, "lock-step on joint_states"),
        cfg.ball.centre.x,
        cfg.ball.centre.y,
        cfg.ball.centre.z,
        cfg.ball.radius_m,
    );
    log::info!(
        "publishes {}; subscribes {}",
        io.published_topics().join(" "),
        io.joint_states.topic()
    );
    log::info!(
        "structure: {}; load feedforward share {}",
        if cfg.task.is_paper_structure() {
            "the paper's (no load feedforward)"
        } else {
            "pneumarm's (the load fed forward, not in the paper)"
        },
        cfg.task.load_feedforward.share,
    );
    let mut shell = Shell {
        lp,
        io,
        missed: 0,
        last_answered: None,
    };
    let result = match ctx.mode {
        Mode::LockStep => shell.run_lock_step(ctx.shutdown, ctx.clock),
        Mode::RealTime => shell.run_real_time(ctx.shutdown, ctx.clock),
    };
    if let (Ok(()), Some(last)) = (&result, &shell.last_answered) {
        ctx.finished(last);
    }
    let c = shell.lp.counts();
    log::info!(
        "stopping: references published {}, joint states rejected {}, stale {}, future {}, \
         undecodable {}, unpublished {}; waited for the valves {} times, {:.3} s in all; \
         missed periods {}",
        c.published,
        c.rejected,
        c.sync.stale,
        c.sync.future,
        shell.io.joint_states.decode_errors(),
        shell.io.publish_failures(),
        c.waits,
        c.paused_s,
        shell.missed,
    );
    result.map_err(Failure::run)
}

struct Shell<'n> {
    lp: Loop,
    io: Io<'n>,
    /// Real time: the periods missed.
    missed: u64,
    /// The last stamp answered (the end's, once the task is over).
    last_answered: Option<pneumarm_interfaces::builtin_interfaces::Time>,
}

impl Shell<'_> {
    /// The watched states that came, then the answer for `t_s` stamped `stamp` published;
    /// whether the task is over.
    fn answer(&mut self, t_s: f64, stamp: &pneumarm_interfaces::builtin_interfaces::Time) -> bool {
        self.watch();
        if let Some(out) = self.lp.answer(t_s, stamp) {
            self.io.publish(out);
        }
        self.lp.over_at(t_s)
    }

    fn watch(&mut self) {
        while let Some(s) = self.io.bridge_state.take() {
            self.lp.watch(&Watched::Bridge(s));
        }
        for arm in 0..2 {
            while let Some(s) = self.io.impedance_states[arm].take() {
                self.lp.watch(&Watched::Impedance(arm, s.header.stamp));
            }
        }
    }

    fn run_lock_step(&mut self, shutdown: &Shutdown, clock: &Clock<'_>) -> Result<(), String> {
        let mut waitset = WaitSet::new().map_err(|e| format!("wait set: {e}"))?;
        waitset
            .add(&mut self.io.joint_states)
            .map_err(|e| format!("wait set: {e}"))?;
        while !shutdown.requested() {
            while let Some(js) = self.io.joint_states.take() {
                self.watch();
                if let Some(out) = self.lp.lock_step(&js, clock_stamp(clock)) {
                    self.io.publish(out);
                    self.last_answered = Some(js.header.stamp.clone());
                    if self.lp.over_at(secs_from_time(&js.header.stamp)) {
                        return Ok(());
                    }
                }
            }
            // The plant stopped sending after DONE: the hold runs out in wall time.
            if self.lp.held_in_wall_time() {
                return Ok(());
            }
            waitset
                .wait(Duration::from_millis(50))
                .map_err(|e| format!("wait: {e}"))?;
        }
        Ok(())
    }

    fn run_real_time(&mut self, shutdown: &Shutdown, clock: &Clock<'_>) -> Result<(), String> {
        // Until the first good joint state.
        let mut waitset = WaitSet::new().map_err(|e| format!("wait set: {e}"))?;
        waitset
            .add(&mut self.io.joint_states)
            .map_err(|e| format!("wait set: {e}"))?;
        let t0 = loop {
            if shutdown.requested() {
                return Ok(());
            }
            while let Some(js) = self.io.joint_states.take() {
                let now = clock.now_secs();
                // Under sim time before the first /clock, the message's own stamp.
                let t0 = if clock.is_sim() && now == 0.0 {
                    secs_from_time(&js.header.stamp)
                } else {
                    now
                };
                if self.lp.start(&js, t0) {
                    break;
                }
            }
            if let Some(t0) = self.lp.started_at() {
                break t0;
            }
            waitset
                .wait(Duration::from_millis(50))
                .map_err(|e| format!("wait: {e}"))?;
        };
        drop(waitset);
        let mut ticker = Ticker::starting_at(self.lp.config().shell.control_period_s, t0);
        while !shutdown.requested() {
            // Joint states are not needed any more; keep the queue empty.
            while self.io.joint_states.take().is_some() {}
            if let Tick::Due(stamp) = ticker.poll(clock) {
                self.missed = ticker.missed();
                let over = self.answer(secs_from_time(&stamp), &stamp);
                self.last_answered = Some(stamp);
                if over {
                    return Ok(());
                }
            }
            if self.lp.held_in_wall_time() {
                return Ok(());
            }
            ticker.sleep(clock);
        }
        Ok(())
    }
}
