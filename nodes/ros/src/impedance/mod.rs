//! The impedance_controller node's loop without its transport: messages in, the core's
//! steps, messages out. The node binary (src/bin/impedance_controller.rs) feeds it from DDS
//! and publishes what it returns; a replay test feeds it a recorded bag's inputs.
//!
//! Lock-step ([`Loop::buffer`], [`Loop::take_complete`]): the inputs are buffered by
//! `header.stamp`; once joint states, wrench and reference stamped t_k (exactly) are all
//! there, one step of `control_period_s` and a state stamped t_k; buffered inputs up to t_k
//! are then dropped. An input stamped before the last t_k processed is refused and counted
//! ([`ExactTime`]). A complete set stamped with the last t_k again (the plant's start-up
//! heartbeat, re-answered by ball_task) gets the same state again, without a second step. If
//! an input for t_k was rejected (NaN, joints missing, wrong frame), the loop does not step
//! for t_k but, so that the lock-step chain does not stall on one bad message, answers with
//! the last state again stamped t_k with θ̇_m = 0 (a "hold"; nothing before the first step).
//!
//! Real time ([`Loop::keep_newest`], [`Loop::tick`]): at each period, one step with the
//! newest good inputs, stamped with the clock's now. If an input is missing or stale (stamped
//! more than `input_timeout_s` from now), no step and **no state** for that period (a hold,
//! counted): `impedance_state` has no validity flag, and the consumers (sac_controller) see
//! its stamps go stale and hold themselves, as they must when this node dies.
//!
//! Waiting for the bridge (`wait_for_bridge`, in both modes unless the plant waits for the
//! chain): while the pressure bridge does not follow the commands (its newest state not
//! ACTIVE, or too old: [`crate::follow`]) each step first starts the model again from the
//! measured arm (θ_m = θ, y_m at the measured pose), so θ_m does not run ahead of an arm
//! whose valves hold: the joint loop takes over from where the arm is.

pub mod config;
pub mod convert;

use std::time::Duration;

use crate::follow::{BridgeFollow, Words};
use config::Config;
use convert::{JointPicker, Rejected};
use pneumarm_impedance::{ImpedanceController, Reference, SensorWrench};
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::geometry_msgs::WrenchStamped;
use pneumarm_interfaces::pneumarm_msgs::{BridgeState, ImpedanceReference, ImpedanceState};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_model::plausible::Plausibility;
use pneumarm_model::{ArmModel, JointVector};
use pneumarm_node::diagnostics::Rejections;
use pneumarm_node::sync::{stamp_key, stamp_time, ExactTime, Stamp};
use pneumarm_node::time::secs_from_time;

/// In lock-step, at most this many stamps are buffered; the oldest go first.
const MAX_BUFFERED_STAMPS: usize = 200;

/// A stamp more than this after the node's clock is refused as from the future, s.
const MAX_AHEAD_S: f64 = 1.0;

/// One input message.
#[derive(Debug, Clone)]
pub enum Input {
    /// `/joint_states`.
    Joints(JointState),
    /// `wrench`.
    Wrench(WrenchStamped),
    /// `impedance_reference`.
    Reference(ImpedanceReference),
}

/// The three inputs' names, in the order of [`Input`].
pub const INPUTS: [&str; 3] = ["joint_states", "wrench", "impedance_reference"];

impl Input {
    fn index(&self) -> usize {
        match self {
            Input::Joints(_) => 0,
            Input::Wrench(_) => 1,
            Input::Reference(_) => 2,
        }
    }

    fn stamp(&self) -> &Time {
        match self {
            Input::Joints(m) => &m.header.stamp,
            Input::Wrench(m) => &m.header.stamp,
            Input::Reference(m) => &m.header.stamp,
        }
    }
}

/// What the loop counts, for the report at exit.
#[derive(Debug, Default)]
pub struct Counts {
    /// Steps of the core.
    pub steps: u64,
    /// States returned (steps, repeats and holds).
    pub published: u64,
    /// Lock-step: the last state again for a repeated stamp.
    pub repeats: u64,
    /// Periods (real time) or stamps (lock-step) without a step.
    pub holds: u64,
    /// Real time: older than the newest had (lock-step: the synchroniser's counts).
    pub out_of_order: u64,
    /// Steps with a damped pseudo-inverse.
    pub damped_steps: u64,
    /// The largest damping, λ².
    pub max_damping: f64,
    /// Steps with a joint held at its limit.
    pub limit_held_steps: u64,
    /// Parameter changes applied online.
    pub parameter_changes: u64,
}

/// The log's words for a spell in which the bridge does not follow.
const WAITING: Words = Words {
    meanwhile: "starting from the measured arm each period",
    resumed: "stepping on from the arm's pose",
};

/// A checked input. Unboxed: a slot holds one of each, and a box would be an allocation per
/// message.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum Checked {
    Joints(JointVector),
    Wrench(SensorWrench),
    Reference(Reference),
}

/// The inputs stamped alike (lock-step): each checked, or why it was rejected.
#[derive(Debug, Default)]
pub struct Slot([Option<Result<Checked, Rejected>>; 3]);

impl Slot {
    fn complete(&self) -> bool {
        self.0.iter().all(Option::is_some)
    }

    /// The inputs not there yet.
    pub fn missing(&self) -> Vec<&'static str> {
        (0..3)
            .filter(|&i| self.0[i].is_none())
            .map(|i| INPUTS[i])
            .collect()
    }
}

/// The newest good input of one kind and its stamp, s (real time).
#[derive(Debug, Clone)]
struct Latest {
    value: Checked,
    stamp_s: f64,
}

/// The loop: the controller, the checks of its inputs, the synchroniser and the counts.
pub struct Loop {
    cfg: Config,
    picker: JointPicker,
    rejections: Rejections,
    sensor_frame: String,
    controller: ImpedanceController,
    /// The last state returned after a step.
    last: Option<ImpedanceState>,
    counts: Counts,
    /// Lock-step: the inputs by stamp.
    sync: ExactTime<Slot>,
    /// Real time: the newest good input of each kind.
    newest: [Option<Latest>; 3],
    /// Real time: not stepping for stale or missing inputs.
    holding: bool,
    /// What the bridge's state says.
    bridge: BridgeFollow,
}

impl Loop {
    /// The loop of the arm `cfg` is for, its model from the arm's description.
    pub fn new(cfg: Config) -> Result<Loop, String> {
        let side = cfg.side();
        let model = ArmModel::from_description(side).map_err(|e| format!("arm model: {e}"))?;
        let limits = Plausibility::of(&model);
        let controller = ImpedanceController::new(cfg.core.clone(), model, &side.sensor_frame())
            .map_err(|e| format!("controller: {e}"))?;
        Ok(Loop {
            picker: JointPicker::new(side, limits),
            rejections: Rejections::new(),
            sensor_frame: side.sensor_frame(),
            controller,
            last: None,
            counts: Counts::default(),
            sync: ExactTime::answering_repeats(MAX_BUFFERED_STAMPS, MAX_AHEAD_S),
            newest: [None, None, None],
            holding: false,
            bridge: BridgeFollow::new(),
            cfg,
        })
    }

    /// The configuration in effect.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// The counts so far.
    pub fn counts(&self) -> &Counts {
        &self.counts
    }

    /// The synchroniser (lock-step): its counts and what waits.
    pub fn sync(&self) -> &ExactTime<Slot> {
        &self.sync
    }

    /// The rejected inputs, by input and reason.
    pub fn rejections(&self) -> &Rejections {
        &self.rejections
    }

    /// Applies a parameter change between two steps: the impedance model's state carries
    /// over (`ImpedanceController::set_params`), so θ_m does not jump.
    pub fn apply(&mut self, change: Config, names: &[String]) {
        match self.controller.set_params(change.core.clone()) {
            Ok(()) => {
                self.cfg = change;
                self.counts.parameter_changes += 1;
                log::info!("applied {}", names.join(", "));
            }
            Err(e) => log::error!(
                "parameter change {} refused by the core: {e}",
                names.join(", ")
            ),
        }
    }

    fn check(&self, msg: &Input) -> Result<Checked, Rejected> {
        match msg {
            Input::Joints(m) => self.picker.pick(m).map(Checked::Joints),
            Input::Wrench(m) => convert::sensor_wrench(m, &self.sensor_frame).map(Checked::Wrench),
            Input::Reference(m) => {
                convert::reference(m, self.picker.limits()).map(Checked::Reference)
            }
        }
    }

    /// Lock-step: takes an input into the slot of its stamp; `now` is the node's clock
    /// (None before it has a time). The content first, then the stamp: each sample counted
    /// once, by its first fault; a rejected sample still fills its stamp's slot (answered
    /// with a hold) if the stamp is usable, unless the slot already holds a good one (a
    /// second writer's bad message must not undo the plant's good one).
    pub fn buffer(&mut self, msg: &Input, now: Option<Stamp>) {
        let (i, stamp) = (msg.index(), msg.stamp());
        let v = self.check(msg);
        let t = stamp_key(stamp);
        if let Err((kind, why)) = &v {
            self.rejections.reject(INPUTS[i], kind, why);
            if self.sync.check(t, now).is_some() {
                return;
            }
        }
        match self.sync.slot(t, now) {
            Ok(slot) => {
                if v.is_ok() || !matches!(slot.0[i], Some(Ok(_))) {
                    slot.0[i] = Some(v);
                }
            }
            Err(why) => {
                let clock = now.map_or(0.0, |n| secs_from_time(&stamp_time(n)));
                self.rejections.warn(
                    INPUTS[i],
                    why.name(),
                    &format!("stamped {}.{:09}, clock {clock:.6}", t.0, t.1),
                );
            }
        }
    }

    /// Lock-step: the states of the complete stamps, oldest first (normally one).
    pub fn take_complete(&mut self) -> Vec<ImpedanceState> {
        let mut out = Vec::new();
        loop {
            let last = self.sync.last();
            let Some((t, slot)) = self.sync.take_complete(Slot::complete) else {
                break;
            };
            let stamp = stamp_time(t);
            if last == Some(t) {
                let again = self.last_again(&stamp, false);
                self.counts.repeats += u64::from(again.is_some());
                out.extend(again);
                continue;
            }
            match slot.0 {
                [Some(Ok(Checked::Joints(q))), Some(Ok(Checked::Wrench(w))), Some(Ok(Checked::Reference(r)))] => {
                    out.push(self.step(&r, &w, &q, &stamp))
                }
                _ => {
                    self.counts.holds += 1;
                    out.extend(self.last_again(&stamp, true));
                }
            }
        }
        out
    }

    /// Lock-step: the oldest stamp still waiting, what it lacks and for how long, unless it
    /// is the last one stepped.
    pub fn stalled(&self) -> Option<(Stamp, Vec<&'static str>, Duration)> {
        let (t, s, waited) = self.sync.oldest_waiting()?;
        (Some(t) != self.sync.last()).then(|| (t, s.missing(), waited))
    }

    /// Real time: keeps the newest good input of each kind.
    pub fn keep_newest(&mut self, msg: &Input) {
        let i = msg.index();
        match self.check(msg) {
            Ok(value) => {
                let stamp_s = secs_from_time(msg.stamp());
                if self.newest[i].as_ref().is_some_and(|l| stamp_s < l.stamp_s) {
                    self.counts.out_of_order += 1;
                } else {
                    self.newest[i] = Some(Latest { value, stamp_s });
                }
            }
            Err((kind, why)) => self.rejections.reject(INPUTS[i], kind, &why),
        }
    }

    /// Keeps the pressure bridge's state if it is the newest (with
    /// [`Loop::set_wait_for_bridge`]).
    pub fn keep_bridge_state(&mut self, msg: &BridgeState) {
        self.bridge.keep(msg);
    }

    /// Whether each step waits for the bridge to follow ([`BridgeFollow::set_waiting`]).
    pub fn set_wait_for_bridge(&mut self, on: bool) {
        self.bridge.set_waiting(on);
    }

    /// Steps started again from the measured arm, the bridge not following.
    pub fn restarts(&self) -> u64 {
        self.bridge.not_followed()
    }

    /// Real time: the period at `now`: one step with the newest inputs if none is missing
    /// or older than `input_timeout_s`, else none (a hold once stepping has begun).
    pub fn tick(&mut self, now_t: &Time) -> Option<ImpedanceState> {
        let now = secs_from_time(now_t);
        let timeout = self.cfg.shell.input_timeout_s;
        let bad: Vec<String> = (0..3)
            .filter_map(|i| match &self.newest[i] {
                None => Some(format!("{} missing", INPUTS[i])),
                Some(l) if (now - l.stamp_s).abs() > timeout => Some(format!(
                    "{} stamped {:.3} s before now",
                    INPUTS[i],
                    now - l.stamp_s
                )),
                Some(_) => None,
            })
            .collect();
        if let (true, [Some(q), Some(w), Some(r)]) = (bad.is_empty(), &self.newest) {
            if let (Checked::Joints(q), Checked::Wrench(w), Checked::Reference(r)) =
                (q.value.clone(), w.value.clone(), r.value.clone())
            {
                if self.holding {
                    log::info!("inputs back at t = {now:.3} s: stepping again");
                    self.holding = false;
                }
                return Some(self.step(&r, &w, &q, now_t));
            }
        }
        // Before the first step this is just waiting for the inputs.
        if self.counts.steps > 0 {
            self.counts.holds += 1;
            if !self.holding {
                log::warn!(
                    "holding at t = {now:.3} s (publishing nothing): {}",
                    bad.join(", ")
                );
                self.holding = true;
            }
        }
        None
    }

    /// One step of the core, its state stamped `stamp`.
    fn step(
        &mut self,
        reference: &Reference,
        wrench: &SensorWrench,
        theta: &JointVector,
        stamp: &Time,
    ) -> ImpedanceState {
        let dt = self.cfg.core.control_period_s;
        let timeout = self.cfg.shell.bridge_state_timeout_s;
        let first = self.counts.steps == 0;
        if !self
            .bridge
            .follows(secs_from_time(stamp), timeout, first, &WAITING)
        {
            self.controller.start(theta, reference);
        }
        let out = self.controller.step(reference, wrench, theta, dt);
        self.counts.steps += 1;
        if out.pinv_damping > 0.0 {
            self.counts.damped_steps += 1;
            self.counts.max_damping = self.counts.max_damping.max(out.pinv_damping);
        }
        if out.limit_held {
            self.counts.limit_held_steps += 1;
        }
        let msg = convert::state(
            &out,
            self.cfg.core.impedance_axis,
            self.picker.names(),
            stamp,
        );
        self.counts.published += 1;
        self.last = Some(msg.clone());
        msg
    }

    /// The last state again, stamped `stamp`, at rest (θ̇_m = 0) if `at_rest`.
    fn last_again(&mut self, stamp: &Time, at_rest: bool) -> Option<ImpedanceState> {
        let mut msg = self.last.clone()?;
        msg.header.stamp = stamp.clone();
        if at_rest {
            msg.theta_m_dot.iter_mut().for_each(|v| *v = 0.0);
        }
        self.counts.published += 1;
        Some(msg)
    }
}
