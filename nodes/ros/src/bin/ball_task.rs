//! `ball_task`: the ball-handling task of the paper as a ROS 2 node.
//!
//! Publishes `left_arm/impedance_reference`, `right_arm/impedance_reference`
//! (pneumarm_msgs/ImpedanceReference, base_link) and `task_phase` (pneumarm_msgs/TaskPhase);
//! subscribes `joint_states`. The task starts at the first joint-state message, from the
//! hands' poses there (forward kinematics of the measured joints).
//!
//! Real time (default): every `control_period_s` of the node's clock (the system clock, or
//! `/clock` under `use_sim_time`), stamped with that clock. `--lock-step`: on each
//! joint-state message stamped t_k, the references and the phase for t_k, stamped t_k.
//! Exits 0 once DONE has been published for `done_hold_s`, or on SIGINT/SIGTERM.

#[path = "ball_task/config.rs"]
mod config;
#[path = "ball_task/io.rs"]
mod io;

use std::process::ExitCode;
use std::time::{Duration, Instant};

use config::Config;
use io::{Io, JointPicker};
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::BridgeState;
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_model::plausible::Plausibility;
use pneumarm_model::ArmModel;
use pneumarm_node::runtime::{self, Context, Failure, Mode, Spec, Tick, Ticker};
use pneumarm_node::sync::{clock_stamp, stamp_key, stamp_time, ExactTime, Refused, SyncCounts};
use pneumarm_node::time::secs_from_time;
use pneumarm_node::{Clock, Shutdown, WaitSet};
use pneumarm_task::{BallTask, Phase, Side, TaskSample};

const SPEC: Spec = Spec {
    name: "ball_task",
    usage: config::USAGE,
    defaults: Some((
        "built-in params/ball_task.yaml",
        pneumarm_task::params::DEFAULT_YAML,
    )),
    lock_step: runtime::LOCK_STEP,
    follows_clock: true,
};

/// A joint state stamped more than this after the node's clock is refused as from the
/// future, s.
const MAX_AHEAD_S: f64 = 1.0;

fn main() -> ExitCode {
    runtime::main(&SPEC, runtime::no_args, |start| start.run(configure, run))
}

/// Everything checked before the node joins DDS.
fn configure(p: &pneumarm_node::Parameters, _: &()) -> Result<(Config, [ArmModel; 2]), Failure> {
    let cfg = config::load(p)?;
    let [left, right] = [Side::Left, Side::Right]
        .map(|s| ArmModel::from_description(s).map_err(Failure::of("arm model")));
    Ok((cfg, [left?, right?]))
}

fn run(ctx: Context<'_, ()>, (cfg, arms): (Config, [ArmModel; 2])) -> Result<(), Failure> {
    let node = ctx.node;
    let io = Io::new(node, ctx.mode.lock_step())?;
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
        cfg,
        arms,
        picker: JointPicker::new(),
        io,
        task: None,
        rejected: 0,
        sync: SyncCounts::default(),
        published: 0,
        done_since: None,
        last_answer: None,
        waiting: Waiting::default(),
        missed: 0,
    };
    let result = match ctx.mode {
        Mode::LockStep => shell.run_lock_step(ctx.shutdown, ctx.clock),
        Mode::RealTime => shell.run_real_time(ctx.shutdown, ctx.clock),
    };
    log::info!(
        "stopping: references published {}, joint states rejected {}, stale {}, future {}, \
         undecodable {}, unpublished {}; waited for the valves {} times, {:.3} s in all; \
         missed periods {}",
        shell.published,
        shell.rejected,
        shell.sync.stale,
        shell.sync.future,
        shell.io.joint_states.decode_errors(),
        shell.io.publish_failures(),
        shell.waiting.count,
        shell.task.as_ref().map_or(0.0, |t| t.paused_s),
        shell.missed,
    );
    result.map_err(Failure::run)
}

/// The task, once started, with its start time on the node's clock.
struct Started {
    task: BallTask,
    t0_s: f64,
    /// The time it waited for the valves (see [`Waiting`]), s.
    paused_s: f64,
    /// The time of the last references, s.
    last_s: Option<f64>,
}

/// The task waits (its references stand still, its time stops) while the pressure bridge
/// says the valves do not follow the controllers: HOLDING or VENTING (a SAC controller is
/// silent: killed, restarting, frozen), STOPPED (emergency stop), or no bridge state for
/// `SILENT_S` once there was one (the bridge itself is gone); and while an impedance
/// controller is silent (no impedance state for `SILENT_S` once there was one:
/// the SAC controllers then hold its arm at its last θ_m). Without this, the references
/// would run on while the arms stand, and the arms would leap after them when the
/// controllers take over again. Each source's first message starts its rule, so the task
/// needs neither to run (tests, the in-process stack).
#[derive(Debug, Default)]
struct Waiting {
    /// The newest bridge state: its stamp, s, and whether it was ACTIVE.
    newest: Option<(f64, bool)>,
    /// The newest impedance state's stamp of each arm, s.
    controllers: [Option<f64>; 2],
    /// Whether the task waits now.
    now: bool,
    /// Times it began to wait.
    count: u64,
}

/// No bridge state, or no impedance state of an arm, for this long of the node's clock: the
/// bridge or that controller is gone, s (ten periods).
const SILENT_S: f64 = 0.1;

impl Waiting {
    fn take(&mut self, io: &io::Io<'_>) {
        while let Some(s) = io.bridge_state.take() {
            let t = secs_from_time(&s.header.stamp);
            if self.newest.is_none_or(|(n, _)| t >= n) && t.is_finite() {
                self.newest = Some((t, s.mode == BridgeState::ACTIVE));
            }
        }
        for (newest, sub) in self.controllers.iter_mut().zip(io.impedance_states.iter()) {
            while let Some(s) = sub.take() {
                let t = secs_from_time(&s.header.stamp);
                if newest.is_none_or(|n| t >= n) && t.is_finite() {
                    *newest = Some(t);
                }
            }
        }
    }

    /// Why the task waits at `t_s`, if it does.
    fn why(&self, t_s: f64) -> Option<String> {
        for (side, newest) in ["left", "right"].iter().zip(self.controllers) {
            if let Some(stamp) = newest.filter(|s| t_s - s > SILENT_S) {
                return Some(format!("no {side} impedance state since t = {stamp:.3} s"));
            }
        }
        match self.newest {
            None => None,
            Some((stamp, true)) if t_s - stamp > SILENT_S => {
                Some(format!("no bridge state since t = {stamp:.3} s"))
            }
            Some((_, true)) => None,
            Some((_, false)) => Some("the bridge holds, vents or is stopped".to_string()),
        }
    }

    /// Whether the task waits at `t_s`; logs each change.
    fn update(&mut self, t_s: f64) -> bool {
        let why = self.why(t_s);
        let wait = why.is_some();
        if wait != self.now {
            self.now = wait;
            if let Some(why) = why {
                self.count += 1;
                log::warn!(
                    "waiting at t = {t_s:.3} s: the arms do not follow the references ({why}); \
                     the references stand still"
                );
            } else {
                log::info!(
                    "going on at t = {t_s:.3} s: the controllers and the bridge follow again"
                );
            }
        }
        wait
    }
}

struct Shell<'n> {
    cfg: Config,
    arms: [ArmModel; 2],
    picker: JointPicker,
    io: Io<'n>,
    task: Option<Started>,
    rejected: u64,
    /// Lock-step: the joint states refused for their stamps.
    sync: SyncCounts,
    published: u64,
    /// The stamp DONE was first published with.
    done_since: Option<f64>,
    /// When the last joint state was answered (wall time).
    last_answer: Option<Instant>,
    waiting: Waiting,
    /// Real time: the periods missed.
    missed: u64,
}

impl Shell<'_> {
    /// Starts the task from a joint-state message at `t0_s` (if not started and the message
    /// is good); whether the task runs.
    fn start(&mut self, js: &JointState, t0_s: f64) -> bool {
        if self.task.is_some() {
            return true;
        }
        let q = match self.picker.pick(js) {
            Ok(q) => q,
            Err(e) => {
                self.reject(&e);
                return false;
            }
        };
        // A start from nonsense would put the whole task there.
        for (k, q) in q.iter().enumerate() {
            let a: [f64; 7] = std::array::from_fn(|i| q[i]);
            if let Err(e) = Plausibility::of(&self.arms[k]).joint_angles(&a) {
                self.reject(&format!("implausible: {e}"));
                return false;
            }
        }
        let left = self.arms[0].tool_pose(&q[0]);
        let right = self.arms[1].tool_pose(&q[1]);
        match BallTask::new(self.cfg.task.clone(), self.cfg.ball, &left, &right) {
            Ok(task) => {
                log::info!(
                    "started at t = {t0_s:.3} s from hands at [{:.3}, {:.3}, {:.3}] and \
                     [{:.3}, {:.3}, {:.3}] m; done at t = {:.3} s",
                    left.translation.x,
                    left.translation.y,
                    left.translation.z,
                    right.translation.x,
                    right.translation.y,
                    right.translation.z,
                    t0_s + task.duration_s()
                );
                self.task = Some(Started {
                    task,
                    t0_s,
                    paused_s: 0.0,
                    last_s: None,
                });
                true
            }
            Err(e) => {
                self.reject(&e.to_string());
                false
            }
        }
    }

    fn reject(&mut self, why: &str) {
        self.rejected += 1;
        if self.rejected == 1 {
            log::warn!("rejected a joint state: {why} (further ones are counted)");
        }
    }

    /// Publishes the references for `t_s` stamped `stamp`; whether the hold after DONE is
    /// over.
    fn publish(&mut self, t_s: f64, stamp: &Time) -> bool {
        self.waiting.take(&self.io);
        let wait = self.waiting.update(t_s);
        let Some(started) = &mut self.task else {
            return false;
        };
        if let Some(last) = started.last_s {
            if wait && t_s > last {
                started.paused_s += t_s - last;
            }
        }
        started.last_s = Some(t_s);
        let sample: TaskSample = started.task.sample(t_s - started.t0_s - started.paused_s);
        self.last_answer = Some(Instant::now());
        self.io
            .publish(&sample, stamp, started.t0_s + started.paused_s);
        self.published += 1;
        if sample.phase == Phase::Done {
            let since = *self.done_since.get_or_insert_with(|| {
                log::info!("done at t = {t_s:.3} s");
                t_s
            });
            return t_s - since >= self.cfg.shell.done_hold_s;
        }
        false
    }

    /// Whether DONE has been held long enough in wall time (when no more time comes).
    fn held_in_wall_time(&self) -> bool {
        // Only once the plant has stopped sending: while it sends, the hold is counted in
        // simulated time alone, so that the run ends at the same stamp however fast it goes.
        self.done_since.is_some()
            && self
                .last_answer
                .is_none_or(|w| w.elapsed().as_secs_f64() >= self.cfg.shell.done_hold_s)
    }

    fn run_lock_step(&mut self, shutdown: &Shutdown, clock: &Clock<'_>) -> Result<(), String> {
        let mut waitset = WaitSet::new().map_err(|e| format!("wait set: {e}"))?;
        waitset
            .add(&mut self.io.joint_states)
            .map_err(|e| format!("wait set: {e}"))?;
        // The rule of pneumarm_node::sync: a stamp before the last one answered is stale (the
        // last one again is the plant's start-up heartbeat, answered again), one more than
        // MAX_AHEAD_S after the node's clock is from the future (it would jump the task to
        // its end).
        let mut sync: ExactTime<()> = ExactTime::answering_repeats(1, MAX_AHEAD_S);
        while !shutdown.requested() {
            while let Some(js) = self.io.joint_states.take() {
                let (k, now) = (stamp_key(&js.header.stamp), clock_stamp(clock));
                let t = secs_from_time(&js.header.stamp);
                if let Err(why) = sync.slot(k, now) {
                    if why == Refused::Future && sync.counts().future == 1 {
                        log::warn!(
                            "refused a joint state stamped {t:.6} s, {:.3} s after the clock \
                             (further ones are counted)",
                            t - now.map_or(0.0, |n| secs_from_time(&stamp_time(n)))
                        );
                    }
                    continue;
                }
                if !self.start(&js, t) {
                    // Not started: no stamp answered yet.
                    sync.restart();
                    continue;
                }
                sync.take_complete(|_| true);
                if self.publish(t, &js.header.stamp) {
                    self.sync = sync.counts();
                    return Ok(());
                }
            }
            self.sync = sync.counts();
            // The plant stopped sending after DONE: the hold runs out in wall time.
            if self.held_in_wall_time() {
                return Ok(());
            }
            waitset
                .wait(Duration::from_millis(50))
                .map_err(|e| format!("wait: {e}"))?;
        }
        Ok(())
    }

    fn run_real_time(&mut self, shutdown: &Shutdown, clock: &Clock<'_>) -> Result<(), String> {
        let period = self.cfg.shell.control_period_s;
        // Until the first good joint state.
        let mut waitset = WaitSet::new().map_err(|e| format!("wait set: {e}"))?;
        waitset
            .add(&mut self.io.joint_states)
            .map_err(|e| format!("wait set: {e}"))?;
        while self.task.is_none() {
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
                if self.start(&js, t0) {
                    break;
                }
            }
            if self.task.is_none() {
                waitset
                    .wait(Duration::from_millis(50))
                    .map_err(|e| format!("wait: {e}"))?;
            }
        }
        drop(waitset);
        let t0 = self.task.as_ref().map_or(0.0, |s| s.t0_s);
        let mut ticker = Ticker::starting_at(period, t0);
        while !shutdown.requested() {
            // Joint states are not needed any more; keep the queue empty.
            while self.io.joint_states.take().is_some() {}
            if let Tick::Due(stamp) = ticker.poll(clock) {
                self.missed = ticker.missed();
                if self.publish(secs_from_time(&stamp), &stamp) {
                    return Ok(());
                }
            }
            if self.held_in_wall_time() {
                return Ok(());
            }
            ticker.sleep(clock);
        }
        Ok(())
    }
}
