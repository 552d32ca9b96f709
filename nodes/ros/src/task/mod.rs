//! The ball_task node's loop without its transport: joint states (and the states it watches)
//! in, both hands' references and the phase out. The node binary (src/bin/ball_task.rs)
//! feeds it from DDS and publishes what it returns; a replay test feeds it a recorded bag.
//!
//! The task starts at the first good joint state, from the hands' poses there (forward
//! kinematics of the measured joints). Lock-step ([`Loop::lock_step`]): on each joint state
//! stamped t_k, the references and the phase for t_k, stamped t_k (a stamp before the last
//! one answered is stale, the last one again is answered again: the plant's start-up
//! heartbeat). Real time ([`Loop::start`], [`Loop::answer`]): every period of the node's
//! clock, stamped with it. After DONE has been answered for `done_hold_s`, the task is over.
//!
//! The task waits (its references stand still, its time stops) while the pressure bridge
//! says the valves do not follow the controllers: HOLDING or VENTING (a SAC controller is
//! silent: killed, restarting, frozen), STOPPED (emergency stop), or no bridge state for
//! `SILENT_S` once there was one (the bridge itself is gone); and while an impedance
//! controller is silent (no impedance state for `SILENT_S` once there was one: the SAC
//! controllers then hold its arm at its last θ_m). Without this, the references would run on
//! while the arms stand, and the arms would leap after them when the controllers take over
//! again. Each source's first message starts its rule, so the task needs neither to run.

pub mod config;
pub mod convert;

use std::time::Instant;

use config::Config;
use convert::JointPicker;
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::{BridgeState, ImpedanceReference, TaskPhase};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_model::plausible::Plausibility;
use pneumarm_model::ArmModel;
use pneumarm_node::sync::{stamp_key, stamp_time, ExactTime, Refused, SyncCounts};
use pneumarm_node::time::secs_from_time;
use pneumarm_task::{BallTask, Phase, Side, TaskSample};

/// A joint state stamped more than this after the node's clock is refused as from the
/// future, s.
const MAX_AHEAD_S: f64 = 1.0;

/// No bridge state, or no impedance state of an arm, for this long of the node's clock: the
/// bridge or that controller is gone, s (ten periods).
const SILENT_S: f64 = 0.1;

/// What the task watches besides the joint states.
#[derive(Debug, Clone)]
pub enum Watched {
    /// `pressure_bridge/state`.
    Bridge(BridgeState),
    /// The impedance state's stamp of arm 0 (left) or 1 (right).
    Impedance(usize, Time),
}

/// One answer: both hands' references and the phase.
#[derive(Debug, Clone)]
pub struct Output {
    /// Left, right.
    pub references: [ImpedanceReference; 2],
    /// The phase.
    pub phase: TaskPhase,
}

/// What the loop counts, for the report at exit.
#[derive(Debug, Clone, Copy)]
pub struct Counts {
    /// Answers published.
    pub published: u64,
    /// Joint states rejected.
    pub rejected: u64,
    /// Lock-step: the joint states refused for their stamps.
    pub sync: SyncCounts,
    /// Times the task began to wait for the valves.
    pub waits: u64,
    /// The time it waited in all, s.
    pub paused_s: f64,
}

/// The task, once started, with its start time on the node's clock.
struct Started {
    task: BallTask,
    t0_s: f64,
    /// The time it waited for the valves, s.
    paused_s: f64,
    /// The time of the last references, s.
    last_s: Option<f64>,
}

/// Whether the task waits (see the module's text).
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

impl Waiting {
    fn watch(&mut self, m: &Watched) {
        let (newest, t, active) = match m {
            Watched::Bridge(s) => (
                None,
                secs_from_time(&s.header.stamp),
                s.mode == BridgeState::ACTIVE,
            ),
            Watched::Impedance(arm, stamp) => (Some(*arm), secs_from_time(stamp), true),
        };
        if !t.is_finite() {
            return;
        }
        match newest {
            None if self.newest.is_none_or(|(n, _)| t >= n) => self.newest = Some((t, active)),
            Some(arm) if self.controllers[arm].is_none_or(|n| t >= n) => {
                self.controllers[arm] = Some(t)
            }
            _ => {}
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

/// The loop: the task (once started), the checks of the joint states and the counts.
pub struct Loop {
    cfg: Config,
    arms: [ArmModel; 2],
    picker: JointPicker,
    task: Option<Started>,
    rejected: u64,
    published: u64,
    /// The stamp DONE was first answered with.
    done_since: Option<f64>,
    /// When the last joint state was answered (wall time).
    last_answer: Option<Instant>,
    waiting: Waiting,
    /// Lock-step: the rule of pneumarm_node::sync on the joint states' stamps.
    sync: ExactTime<()>,
}

impl Loop {
    /// The loop of `cfg`, the arms' models from their description.
    pub fn new(cfg: Config) -> Result<Loop, String> {
        let [left, right] = [Side::Left, Side::Right]
            .map(|s| ArmModel::from_description(s).map_err(|e| format!("arm model: {e}")));
        Ok(Loop {
            cfg,
            arms: [left?, right?],
            picker: JointPicker::new(),
            task: None,
            rejected: 0,
            published: 0,
            done_since: None,
            last_answer: None,
            waiting: Waiting::default(),
            sync: ExactTime::answering_repeats(1, MAX_AHEAD_S),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// The counts so far.
    pub fn counts(&self) -> Counts {
        Counts {
            published: self.published,
            rejected: self.rejected,
            sync: self.sync.counts(),
            waits: self.waiting.count,
            paused_s: self.task.as_ref().map_or(0.0, |t| t.paused_s),
        }
    }

    /// When the task started on the node's clock, s, once it has.
    pub fn started_at(&self) -> Option<f64> {
        self.task.as_ref().map(|s| s.t0_s)
    }

    /// Takes a watched state (see the module's text).
    pub fn watch(&mut self, m: &Watched) {
        self.waiting.watch(m);
    }

    /// Starts the task from a joint state at `t0_s` (if not started and the message is
    /// good); whether the task runs.
    pub fn start(&mut self, js: &JointState, t0_s: f64) -> bool {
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

    /// Lock-step: the answer to a joint state, `now` the node's clock (None before it has a
    /// time): None if its stamp is refused or the task could not start from it.
    pub fn lock_step(
        &mut self,
        js: &JointState,
        now: Option<pneumarm_node::sync::Stamp>,
    ) -> Option<Output> {
        let k = stamp_key(&js.header.stamp);
        let t = secs_from_time(&js.header.stamp);
        if let Err(why) = self.sync.slot(k, now) {
            if why == Refused::Future && self.sync.counts().future == 1 {
                log::warn!(
                    "refused a joint state stamped {t:.6} s, {:.3} s after the clock \
                     (further ones are counted)",
                    t - now.map_or(0.0, |n| secs_from_time(&stamp_time(n)))
                );
            }
            return None;
        }
        if !self.start(js, t) {
            // Not started: no stamp answered yet.
            self.sync.restart();
            return None;
        }
        self.sync.take_complete(|_| true);
        self.answer(t, &js.header.stamp)
    }

    /// The answer for `t_s`, stamped `stamp` (None before the task started).
    pub fn answer(&mut self, t_s: f64, stamp: &Time) -> Option<Output> {
        let wait = self.waiting.update(t_s);
        let started = self.task.as_mut()?;
        if let Some(last) = started.last_s {
            if wait && t_s > last {
                started.paused_s += t_s - last;
            }
        }
        started.last_s = Some(t_s);
        let sample: TaskSample = started.task.sample(t_s - started.t0_s - started.paused_s);
        let t0 = started.t0_s + started.paused_s;
        self.last_answer = Some(Instant::now());
        self.published += 1;
        if sample.phase == Phase::Done && self.done_since.is_none() {
            log::info!("done at t = {t_s:.3} s");
            self.done_since = Some(t_s);
        }
        Some(Output {
            references: Side::BOTH.map(|s| convert::reference(sample.hand(s), stamp)),
            phase: convert::phase(&sample, stamp, t0),
        })
    }

    /// Whether DONE has been answered for `done_hold_s` of the node's clock by `t_s`.
    pub fn over_at(&self, t_s: f64) -> bool {
        self.done_since
            .is_some_and(|since| t_s - since >= self.cfg.shell.done_hold_s)
    }

    /// Whether DONE has been held long enough in wall time (when no more time comes): only
    /// once the plant has stopped sending: while it sends, the hold is counted in simulated
    /// time alone, so that the run ends at the same stamp however fast it goes.
    pub fn held_in_wall_time(&self) -> bool {
        self.done_since.is_some()
            && self
                .last_answer
                .is_none_or(|w| w.elapsed().as_secs_f64() >= self.cfg.shell.done_hold_s)
    }
}
