//! The sac_controller node's loop without its transport: messages in, the SAC's steps,
//! pressure commands and SAC states out. The node binary (src/bin/sac_controller.rs) feeds it
//! from DDS and publishes what it returns; a replay test feeds it a recorded bag's inputs.
//!
//! The first good chamber pressures preset each subsystem's output to the measured
//! ΔPc = (P2 − P1)/2 (a bumpless take-over); no step before it.
//!
//! Lock-step ([`Loop::buffer`], [`Loop::take_complete`]): one step (dt = control_period_s)
//! per stamp t_k for which both a joint state and an impedance state have arrived, stamped
//! t_k; stamps not newer than the last processed are refused and counted. When joint states
//! come on without impedance states (joint states for ten periods after the last impedance
//! state: the plant runs in real time and the impedance controller is frozen, killed or
//! restarting), the oldest waiting joint state with a newer one behind it is stepped with the
//! last impedance state held (θ_m at rest, its τ_ff); in a lock-step experiment this never
//! happens (the plant waits for the set points).
//!
//! Real time ([`Loop::keep_newest`], [`Loop::tick`]): at each period, a step with the newest
//! inputs, stamped with the clock; a missing or stale joint state (older than
//! input_timeout_s) skips the period (nothing is returned; the bridge's watchdog then holds)
//! and is counted. A stale impedance state once one has come is not a reason to let go of the
//! arm: the joints are held at its last θ_m, θ̇_m = 0, with its last τ_ff, in closed loop,
//! until impedance states come again; the periods are counted as reference holds and each
//! hold is logged.
//!
//! Waiting for the bridge (`wait_for_bridge`, in both modes unless the plant waits for the
//! chain, `--no-clock`): a step is made only while the pressure bridge follows the commands
//! (its newest state ACTIVE and fresh, [`crate::follow`]); otherwise the subsystems track the
//! bridge's set points (before its first state, the newest measured chamber pressures): the
//! command is those set points, nothing is integrated or adapted, no `sac_state` goes out,
//! and the step after it takes over bumplessly (the reference model from the measurement,
//! the output from the applied pressures).

pub mod config;
pub mod convert;

use std::time::Instant;

use crate::follow::{BridgeFollow, Words};
use config::Config;
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::{
    BridgeState, ChamberPressures, ImpedanceState, PressureCommand, SacState,
};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_model::plausible::Plausibility;
use pneumarm_model::ArmModel;
use pneumarm_node::diagnostics::Rejections;
use pneumarm_node::sync::{stamp_key, stamp_time, ExactTime, Stamp};
use pneumarm_node::time::secs_from_time;
use pneumarm_sac::{ArmInput, ArmSac};

/// Lock-step: at most this many stamps wait for their partner; older ones are dropped.
const MAX_PENDING: usize = 200;

/// A stamp more than this after the node's clock is refused as from the future, s.
const MAX_AHEAD_S: f64 = 1.0;

/// One input message, as taken (unboxed: each is made once and looked at once).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Input {
    /// `/joint_states`.
    Joints(JointState),
    /// `impedance_state`.
    Impedance(ImpedanceState),
    /// `/chamber_pressures`.
    Pressures(ChamberPressures),
}

/// The three inputs' names, in the order of [`Input`].
pub const INPUTS: [&str; 3] = ["joint_states", "impedance_state", "chamber_pressures"];

/// One checked input: (θ, θ̇, zeros) or (θ_m, θ̇_m, τ_ff), and its stamp.
#[derive(Debug, Clone)]
struct Sample {
    stamp: Time,
    value: ([f64; 7], [f64; 7], [f64; 7]),
}

/// What was skipped, for the report (rejections are in [`Rejections`]).
#[derive(Debug, Default)]
pub struct Counts {
    /// Steps of the hosted subsystems.
    pub steps: u64,
    /// Real time: periods without a step (missing or stale input, no preset yet).
    pub skipped_periods: u64,
    /// Steps at the last impedance state's θ_m (at rest), it being stale.
    pub reference_holds: u64,
    /// Times such a hold began.
    pub reference_hold_count: u64,
    /// Parameter changes applied online.
    pub parameter_changes: u64,
    /// Periods tracking the bridge's set points (it did not follow).
    pub tracking_periods: u64,
}

/// The log's words for a spell in which the bridge does not follow.
const TRACKING: Words = Words {
    meanwhile: "commanding the set points it applies (tracking: nothing integrated or adapted)",
    resumed: "taking over bumplessly",
};

/// A joint state and an impedance state of one stamp.
#[derive(Debug, Default)]
pub struct Pair([Option<Sample>; 2]);

impl Pair {
    fn complete(&self) -> bool {
        self.0.iter().all(Option::is_some)
    }
}

/// One step's messages: the command and the SAC's state; a tracking period's command alone
/// (see the module's text).
pub type Output = (PressureCommand, Option<SacState>);

/// The loop: the arm's SAC, the checks of its inputs, the synchroniser and the counts.
pub struct Loop {
    cfg: Config,
    joint_names: [String; 7],
    chambers: [String; 14],
    cylinders: [String; 7],
    sac: ArmSac,
    preset: bool,
    counts: Counts,
    started: Instant,
    /// The inputs' topics, for the warnings.
    topics: [String; 3],
    /// Per input of [`INPUTS`]: a good message has come; a warning was given.
    seen: [bool; 3],
    warned: [bool; 3],
    /// Lock-step: the joint and impedance states by stamp.
    sync: ExactTime<Pair>,
    /// The arm's plausibility limits.
    limits: Plausibility,
    rejections: Rejections,
    /// Real time: the newest inputs.
    newest: [Option<Sample>; 2],
    /// Real time: when the last step was, s.
    last_step: Option<f64>,
    /// Real time: a skipped period was logged.
    skip_warned: bool,
    /// The last impedance state stepped with (lock-step), for a hold.
    last_target: Option<Sample>,
    /// Whether the joints are held at the last impedance state's θ_m now.
    holding: bool,
    /// What the bridge's state says.
    bridge: BridgeFollow,
    /// ΔPc of the newest good chamber pressures (tracked before a bridge state).
    measured_delta_p: Option<[f64; 7]>,
}

impl Loop {
    /// The loop of the arm and subsystems `cfg` is for; its plausibility limits from the
    /// arm's description.
    pub fn new(cfg: Config) -> Result<Loop, String> {
        let sac = ArmSac::new(&cfg.sac).map_err(|e| e.to_string())?;
        let model = ArmModel::from_description(cfg.arm).map_err(|e| format!("arm model: {e}"))?;
        let side = cfg.arm;
        Ok(Loop {
            joint_names: side.joint_names(),
            chambers: side.chamber_names(),
            cylinders: side.cylinder_names(),
            cfg,
            sac,
            preset: false,
            counts: Counts::default(),
            started: Instant::now(),
            topics: INPUTS.map(String::from),
            seen: [false; 3],
            warned: [false; 3],
            sync: ExactTime::new(MAX_PENDING, MAX_AHEAD_S),
            limits: Plausibility::of(&model),
            rejections: Rejections::new(),
            newest: [None, None],
            last_step: None,
            skip_warned: false,
            last_target: None,
            holding: false,
            bridge: BridgeFollow::new(),
            measured_delta_p: None,
        })
    }

    /// The inputs' resolved topic names (joint states, impedance states, chamber pressures),
    /// for the warnings.
    pub fn set_topics(&mut self, topics: [&str; 3]) {
        self.topics = topics.map(String::from);
    }

    /// The configuration in effect.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// The counts so far.
    pub fn counts(&self) -> &Counts {
        &self.counts
    }

    /// The synchroniser (lock-step).
    pub fn sync(&self) -> &ExactTime<Pair> {
        &self.sync
    }

    /// The rejected inputs, by input and reason.
    pub fn rejections(&self) -> &Rejections {
        &self.rejections
    }

    /// The core's holds (non-finite inputs or internals, bad dt) over the subsystems.
    pub fn core_holds(&self) -> u64 {
        self.sac
            .counters()
            .iter()
            .map(|k| k.non_finite_inputs + k.bad_dt + k.non_finite_internal)
            .sum()
    }

    /// Applies a parameter change between two steps, so a step always runs with one
    /// parameter set. The SAC's gains change bumplessly (`ArmSac::set_params`); the node's
    /// timeouts take effect at once.
    pub fn apply(&mut self, change: Config, names: &[String]) {
        match self.sac.set_params(&change.sac) {
            Ok(()) => {
                self.cfg.sac = change.sac;
                self.cfg.shell = change.shell;
                self.counts.parameter_changes += 1;
                log::info!("applied {}", names.join(", "));
            }
            // The service validated the same set: only a core check the loader lacks.
            Err(e) => log::error!(
                "parameter change {} refused by the core: {e}",
                names.join(", ")
            ),
        }
    }

    /// Checks one message: the first good chamber pressures preset the output (later ones
    /// are only kept for tracking, when waiting for the bridge); a good joint or impedance state is returned with its input's index.
    fn check(&mut self, msg: &Input) -> Option<(usize, Sample)> {
        let picked = match msg {
            Input::Pressures(m) => {
                if !self.preset {
                    self.take_preset(m);
                } else if self.bridge.waiting() {
                    // What to track before the bridge's first state.
                    if let Ok(dp) = convert::delta_p_from_pressures(&self.chambers, m) {
                        self.measured_delta_p = Some(dp);
                    }
                }
                return None;
            }
            Input::Joints(m) => {
                convert::pick_joints(&self.joint_names, &self.limits, m).map(|(q, qd)| Sample {
                    stamp: m.header.stamp.clone(),
                    value: (q, qd, [0.0; 7]),
                })
            }
            Input::Impedance(m) => {
                convert::pick_targets(&self.joint_names, &self.limits, m).map(|value| Sample {
                    stamp: m.header.stamp.clone(),
                    value,
                })
            }
        };
        let i = usize::from(matches!(msg, Input::Impedance(_)));
        match picked {
            Ok(s) => {
                self.seen[i] = true;
                Some((i, s))
            }
            Err((kind, e)) => {
                self.rejections.reject(INPUTS[i], kind, &e);
                None
            }
        }
    }

    fn take_preset(&mut self, msg: &ChamberPressures) {
        match convert::delta_p_from_pressures(&self.chambers, msg) {
            Ok(dp) => {
                if !self.sac.preset_output(&dp) {
                    log::warn!("preset from {dp:?} Pa refused by the core");
                }
                log::info!(
                    "preset from the chamber pressures stamped {:.6} s: ΔPc {:?} Pa",
                    secs_from_time(&msg.header.stamp),
                    dp.map(|v| v.round())
                );
                self.preset = true;
                self.seen[2] = true;
                self.measured_delta_p = Some(dp);
            }
            Err(e) => self.rejections.reject(INPUTS[2], "bad", &e),
        }
    }

    /// Lock-step: takes an input; `now` is the node's clock (None before it has a time).
    pub fn buffer(&mut self, msg: &Input, now: Option<Stamp>) {
        let Some((i, s)) = self.check(msg) else {
            return;
        };
        match self.sync.slot(stamp_key(&s.stamp), now) {
            Ok(pair) => pair.0[i] = Some(s),
            Err(why) => self.rejections.warn(
                INPUTS[i],
                why.name(),
                &format!(
                    "stamped {:.6} s (last stepped {:?}, clock {:?})",
                    secs_from_time(&s.stamp),
                    self.sync.last(),
                    now
                ),
            ),
        }
    }

    /// Lock-step: the steps of the complete stamps, oldest first; then those of joint
    /// states that came on without impedance states (see the module's text).
    pub fn take_complete(&mut self) -> Vec<Output> {
        let dt = self.cfg.period_s;
        let mut out = Vec::new();
        while self.preset {
            let Some((_, Pair([Some(j), Some(t)]))) = self.sync.take_complete(Pair::complete)
            else {
                break;
            };
            let now = secs_from_time(&j.stamp);
            if self.holding {
                self.hold(false, now, secs_from_time(&t.stamp));
            }
            if self.follows(now) {
                out.push(self.step(&j.stamp, &j.value, &t.value, dt));
            } else {
                out.extend(self.track(&j.stamp, now));
            }
            self.last_target = Some(t);
        }
        // Joint states coming on without impedance states (the newest waiting ten periods
        // after the last impedance state): the oldest, once a newer one waits behind it (so
        // that its impedance state, a little late, is not refused), stepped with the last
        // impedance state held; so on through the backlog.
        while self.preset {
            let Some(held) = self.last_target.clone() else {
                break;
            };
            let held_s = secs_from_time(&held.stamp);
            // Ten periods of joint states without an impedance state: more than a reliable
            // sample's repair on a lossy link takes (with three, 2 % loss on the two-host
            // link made holds mid-grasp and the ball fell); the bridge has held the
            // pressures from the fifth.
            let timeout = 9.5 * dt;
            let Some(newest) = self.sync.newest_waiting() else {
                break;
            };
            // The hold is logged at the newest joint state's time: when it was found.
            let newest_s = secs_from_time(&stamp_time(newest));
            if newest_s - held_s <= timeout {
                break;
            }
            let Some((_, Pair([Some(j), None]))) = self
                .sync
                .take_oldest_if(|t, p| t < newest && p.0[0].is_some() && p.0[1].is_none())
            else {
                break;
            };
            self.hold(true, newest_s, held_s);
            let (theta_m, _, tau_ff) = held.value;
            let now = secs_from_time(&j.stamp);
            if self.follows(now) {
                out.push(self.step(&j.stamp, &j.value, &(theta_m, [0.0; 7], tau_ff), dt));
            } else {
                out.extend(self.track(&j.stamp, now));
            }
        }
        self.warn_missing();
        out
    }

    /// Lock-step: the topic the waiting stamps lack, if any wait.
    pub fn lacking(&self) -> Option<&str> {
        if !self.sync.is_waiting() {
            return None;
        }
        Some(match self.sync.oldest_waiting() {
            _ if !self.preset => &self.topics[2],
            Some((_, Pair([_, None]), _)) => &self.topics[1],
            _ => &self.topics[0],
        })
    }

    /// Real time: keeps the newest good joint and impedance states.
    pub fn keep_newest(&mut self, msg: &Input) {
        if let Some((i, s)) = self.check(msg) {
            self.newest[i] = Some(s);
        }
    }

    /// Keeps the pressure bridge's state if it is the newest (with
    /// [`Loop::set_wait_for_bridge`]).
    pub fn keep_bridge_state(&mut self, msg: &BridgeState) {
        self.bridge.keep(msg);
    }

    /// Real time: the clock went back (the plant restarted): the next step has the nominal
    /// period.
    pub fn clock_went_back(&mut self) {
        self.last_step = None;
    }

    /// Real time: the period at `stamp`: a step with the newest inputs unless they cannot be
    /// used (then the period is skipped and counted), or, while the bridge does not follow,
    /// a tracking period (see the module's text).
    pub fn tick(&mut self, stamp: &Time) -> Option<Output> {
        self.warn_missing();
        let now = secs_from_time(stamp);
        if let Some(why) = self.unusable(now) {
            self.counts.skipped_periods += 1;
            if !self.skip_warned && self.seen.iter().all(|s| *s) {
                self.skip_warned = true;
                log::warn!("not stepping: {why} (further skipped periods are counted)");
            }
            return None;
        }
        if !self.follows(now) {
            return self.track(stamp, now);
        }
        let dt = match self.last_step {
            Some(l) if now > l => now - l,
            _ => self.cfg.period_s,
        };
        let j = self.newest[0].clone().expect("checked");
        let t = self.targets_at(now);
        self.last_step = Some(now);
        Some(self.step(stamp, &j.value, &t, dt))
    }

    /// Whether the loop waits for the bridge to follow ([`crate::follow`]): the node's
    /// `wait_for_bridge` unless the plant waits for the set points (a lock-step experiment,
    /// `--no-clock`), where the valves follow every command by construction. Set by the node
    /// binary; off until then (as in a replay).
    pub fn set_wait_for_bridge(&mut self, on: bool) {
        self.bridge.set_waiting(on);
    }

    /// Take-overs after tracking.
    pub fn take_overs(&self) -> u64 {
        self.bridge.resumed()
    }

    /// Whether the bridge follows at `now` (s), or the loop does not wait for it.
    fn follows(&mut self, now: f64) -> bool {
        let timeout = self.cfg.shell.bridge_state_timeout_s;
        let first = self.counts.steps == 0;
        self.bridge.follows(now, timeout, first, &TRACKING)
    }

    /// A period in which the bridge does not follow: the hosted
    /// subsystems track the ΔPc it applies, which is the command; None (a skipped period)
    /// before anything says what it applies.
    fn track(&mut self, stamp: &Time, now: f64) -> Option<Output> {
        let side = self.cfg.arm;
        let Some(applied) = self.bridge.applied_delta_p(side).or(self.measured_delta_p) else {
            self.counts.skipped_periods += 1;
            return None;
        };
        let mut command = PressureCommand {
            header: convert::header(stamp),
            cylinder: Vec::new(),
            delta_p_pa: Vec::new(),
        };
        for &j in &self.cfg.subsystems {
            let idx: Vec<usize> = pneumarm_description::subsystem_indices(j).collect();
            let out: Vec<f64> = if j == 1 {
                let v = nalgebra::SVector::<f64, 1>::new(applied[idx[0]]);
                self.sac.s1.track(&v)?.iter().copied().collect()
            } else {
                let v = nalgebra::SVector::<f64, 2>::new(applied[idx[0]], applied[idx[1]]);
                self.sac.actuators[j - 2]
                    .track(&v)?
                    .iter()
                    .copied()
                    .collect()
            };
            for (c, v) in idx.iter().zip(out) {
                command.cylinder.push(self.cylinders[*c].clone());
                command.delta_p_pa.push(v);
            }
        }
        self.counts.tracking_periods += 1;
        self.last_step = Some(now);
        Some((command, None))
    }

    /// Warns once per input that has not come within `input_wait_warn_s` of the start.
    fn warn_missing(&mut self) {
        if self.started.elapsed().as_secs_f64() < self.cfg.shell.input_wait_warn_s {
            return;
        }
        for i in 0..3 {
            if !self.seen[i] && !self.warned[i] {
                self.warned[i] = true;
                log::warn!(
                    "no good {} on {} after {} s; not stepping until it comes",
                    INPUTS[i],
                    self.topics[i],
                    self.cfg.shell.input_wait_warn_s
                );
            }
        }
    }

    /// Why the newest inputs cannot be used at `now_s`, if so. A stale impedance state is
    /// usable (held, see [`Loop::targets_at`]); none yet is not.
    fn unusable(&self, now_s: f64) -> Option<String> {
        if !self.preset {
            return Some(format!("no chamber pressures yet on {}", self.topics[2]));
        }
        for (i, s) in self.newest.iter().enumerate() {
            let topic = &self.topics[i];
            match s {
                None => return Some(format!("nothing yet on {topic}")),
                Some(s) => {
                    let age = now_s - secs_from_time(&s.stamp);
                    if i == 0 && age > self.cfg.shell.input_timeout_s {
                        return Some(format!("{topic} is stale ({age:.3} s old)"));
                    }
                }
            }
        }
        None
    }

    /// The targets for a real-time step at `now_s`: the newest impedance state's, or, when it
    /// is older than input_timeout_s, its θ_m at rest (θ̇_m = 0) and its τ_ff: the joint loop
    /// holds the arm where its impedance controller last wanted it.
    fn targets_at(&mut self, now_s: f64) -> ([f64; 7], [f64; 7], [f64; 7]) {
        let newest = self.newest[1].as_ref().expect("checked");
        let (since, value) = (secs_from_time(&newest.stamp), newest.value);
        let stale = now_s - since > self.cfg.shell.input_timeout_s;
        self.hold(stale, now_s, since);
        let (theta_m, theta_m_dot, tau_ff) = value;
        if stale {
            (theta_m, [0.0; 7], tau_ff)
        } else {
            (theta_m, theta_m_dot, tau_ff)
        }
    }

    /// A step at `now_s` with the impedance state of `since` held (`hold`) or followed:
    /// counts the held steps and logs each hold's start and end.
    fn hold(&mut self, hold: bool, now_s: f64, since: f64) {
        if hold {
            self.counts.reference_holds += 1;
        }
        if hold != self.holding {
            self.holding = hold;
            if hold {
                self.counts.reference_hold_count += 1;
                log::warn!(
                    "t = {now_s:.3} s: no impedance state since t = {since:.3} s on {}: holding the joints at its last theta_m",
                    self.topics[1]
                );
            } else {
                log::info!(
                    "t = {now_s:.3} s: impedance states again: following theta_m (held {} periods in all)",
                    self.counts.reference_holds
                );
            }
        }
    }

    /// One step of the hosted subsystems; the messages stamped `stamp`.
    fn step(
        &mut self,
        stamp: &Time,
        joints: &([f64; 7], [f64; 7], [f64; 7]),
        targets: &([f64; 7], [f64; 7], [f64; 7]),
        dt: f64,
    ) -> Output {
        let input = ArmInput {
            theta: joints.0,
            theta_dot: joints.1,
            theta_m: targets.0,
            theta_m_dot: targets.1,
            torque_feedforward: targets.2,
        };
        let mut command = PressureCommand {
            header: convert::header(stamp),
            cylinder: Vec::new(),
            delta_p_pa: Vec::new(),
        };
        let mut state = SacState {
            header: convert::header(stamp),
            subsystems: Vec::new(),
        };
        for &j in &self.cfg.subsystems {
            let idx: Vec<usize> = pneumarm_description::subsystem_indices(j).collect();
            let (dp, entry): (Vec<f64>, _) = if j == 1 {
                let o = self.sac.s1.step(&input.pick([0]), dt);
                let e = convert::subsystem_state(1, &self.joint_names, &self.sac.s1, &o);
                (o.delta_p_pa.iter().copied().collect(), e)
            } else {
                let s = &mut self.sac.actuators[j - 2];
                let o = s.step(&input.pick([idx[0], idx[1]]), dt);
                let e = convert::subsystem_state(j, &self.joint_names, s, &o);
                (o.delta_p_pa.iter().copied().collect(), e)
            };
            for (c, v) in idx.iter().zip(dp) {
                command.cylinder.push(self.cylinders[*c].clone());
                command.delta_p_pa.push(v);
            }
            state.subsystems.push(entry);
        }
        self.counts.steps += 1;
        (command, Some(state))
    }
}
