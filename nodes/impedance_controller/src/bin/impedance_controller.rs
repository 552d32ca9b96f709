//! `impedance_controller`: position-based impedance control of one hand as a ROS 2 node, one
//! instance per arm, chosen by the namespace (`-r __ns:=/left_arm` loads the
//! `/left_arm/impedance_controller` section of params/impedance.yaml; its `arm` key says
//! which arm the parameters are for).
//!
//! Subscribes `/joint_states` (this arm's seven joints picked by name), `wrench` (the wrist
//! sensor's reading in `{side}_ft_sensor`) and `impedance_reference`; publishes
//! `impedance_state` (base_link). Keep last 10, reliable; the inputs best effort in real time
//! (docs/TOPICS.md).
//!
//! `--lock-step`: the inputs are buffered by `header.stamp`; once joint states, wrench and
//! reference stamped t_k (exactly) are all there, one step of `control_period_s` and
//! `impedance_state` stamped t_k; buffered inputs up to t_k are then dropped. An input
//! stamped before the last t_k processed is ignored and counted. A complete set stamped
//! with the last t_k again (the plant's start-up heartbeat, re-answered by ball_task) gets the
//! same state again, without a second step. If an input for t_k was rejected (NaN, joints
//! missing, wrong frame), the node does not step for t_k but, so that the lock-step chain
//! does not stall on one bad message, publishes the last state again stamped t_k with
//! θ̇_m = 0 (a "hold"; nothing before the first step).
//!
//! Real time (default): every `control_period_s` of the node's clock (the system clock, or
//! `/clock` under `use_sim_time`), one step with the newest good inputs, stamped with the
//! clock's now. If an input is missing or stale (stamped more than `input_timeout_s` from
//! now), the controller does not step and **publishes nothing** for that period (a hold,
//! counted): `impedance_state` has no validity flag, and the consumers (sac_controller) see
//! its stamps go stale and hold themselves, as they must when this node dies. When the inputs
//! come back the controller steps on from where it stopped.
//!
//! Exits 0 on SIGINT/SIGTERM with a one-line report of counts; 2 on a bad configuration
//! (naming the file, node and key); 1 on a failure at run time.

#[path = "impedance_controller/config.rs"]
mod config;
#[path = "impedance_controller/io.rs"]
mod io;

use std::process::ExitCode;
use std::time::Duration;

use config::Config;
use io::{Io, JointPicker};
use pneumarm_impedance::{ImpedanceController, Reference, SensorWrench};
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::ImpedanceState;
use pneumarm_model::plausible::Plausibility;
use pneumarm_model::{ArmModel, JointVector};
use pneumarm_node::diagnostics::{Diagnostics, Rejections};
use pneumarm_node::runtime::{self, Context, Failure, Mode, Spec, Tick, Ticker};
use pneumarm_node::sync::{clock_stamp, stamp_key, stamp_time, ExactTime, Stamp};
use pneumarm_node::time::secs_from_time;
use pneumarm_node::{Clock, ParamServer, Shutdown, WaitSet};

const SPEC: Spec = Spec {
    name: "impedance_controller",
    usage: config::USAGE,
    defaults: Some((
        "built-in params/impedance.yaml",
        pneumarm_impedance::params::DEFAULT_YAML,
    )),
    lock_step: runtime::LOCK_STEP,
    follows_clock: true,
};

/// In lock-step, waiting this long (wall time) for the inputs of one stamp is worth a
/// warning.
const STALL_WARNING: Duration = Duration::from_secs(3);

/// In lock-step, at most this many stamps are buffered; the oldest go first.
const MAX_BUFFERED_STAMPS: usize = 200;

/// A stamp more than this after the node's clock is refused as from the future, s.
const MAX_AHEAD_S: f64 = 1.0;

fn main() -> ExitCode {
    runtime::main(&SPEC, runtime::no_args, |start| start.run(configure, run))
}

/// Everything checked before the node joins DDS.
fn configure(
    p: &pneumarm_node::Parameters,
    _: &(),
) -> Result<(Config, ImpedanceController, Plausibility), Failure> {
    let cfg = config::load(p)?;
    let side = cfg.side();
    let model = ArmModel::from_description(side).map_err(Failure::of("arm model"))?;
    let limits = Plausibility::of(&model);
    let controller = ImpedanceController::new(cfg.core.clone(), model, &side.sensor_frame())
        .map_err(Failure::of("controller"))?;
    Ok((cfg, controller, limits))
}

fn run(
    ctx: Context<'_, ()>,
    (cfg, controller, limits): (Config, ImpedanceController, Plausibility),
) -> Result<(), Failure> {
    let (node, clock) = (ctx.node, ctx.clock);
    let side = cfg.side();
    let io = Io::new(node, ctx.mode.lock_step())?;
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
        picker: JointPicker::new(side, limits),
        rejections: Rejections::new(),
        diagnostics: Diagnostics::new(node)?,
        sensor_frame: side.sensor_frame(),
        impedance_axis: cfg.core.impedance_axis,
        ticker: Ticker::new(cfg.core.control_period_s),
        sync: ExactTime::answering_repeats(MAX_BUFFERED_STAMPS, MAX_AHEAD_S),
        cfg,
        controller,
        io,
        params,
        last: None,
        counts: Counts::default(),
    };
    let result = match ctx.mode {
        Mode::LockStep => shell.run_lock_step(ctx.shutdown, clock),
        Mode::RealTime => shell.run_real_time(ctx.shutdown, clock),
    };
    shell.report();
    result.map_err(Failure::run)
}

/// What the node counts, for the report at exit.
#[derive(Debug, Default)]
struct Counts {
    steps: u64,
    published: u64,
    /// Lock-step: the last state again for a repeated stamp.
    repeats: u64,
    /// Periods (real time) or stamps (lock-step) without a step.
    holds: u64,
    /// Real time: older than the newest had (lock-step: the synchroniser's counts).
    out_of_order: u64,
    damped_steps: u64,
    max_damping: f64,
    limit_held_steps: u64,
    /// Parameter changes applied online.
    parameter_changes: u64,
}

/// The three inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Input {
    Joints,
    Wrench,
    Reference,
}

impl Input {
    fn name(self) -> &'static str {
        match self {
            Input::Joints => "joint_states",
            Input::Wrench => "wrench",
            Input::Reference => "impedance_reference",
        }
    }
}

/// An input's content, or the reason it was rejected.
type Checked<T> = Result<T, io::Rejected>;

/// The inputs stamped alike (lock-step).
#[derive(Debug, Default)]
struct Slot {
    joints: Option<Checked<JointVector>>,
    wrench: Option<Checked<SensorWrench>>,
    reference: Option<Checked<Reference>>,
}

impl Slot {
    fn complete(&self) -> bool {
        self.joints.is_some() && self.wrench.is_some() && self.reference.is_some()
    }

    fn missing(&self) -> Vec<&'static str> {
        let mut out = Vec::new();
        if self.joints.is_none() {
            out.push(Input::Joints.name());
        }
        if self.wrench.is_none() {
            out.push(Input::Wrench.name());
        }
        if self.reference.is_none() {
            out.push(Input::Reference.name());
        }
        out
    }
}

/// Puts an input into its slot, unless it was rejected and the slot already holds a good one
/// for the stamp (a second writer's bad message must not undo the plant's good one).
fn keep_good<T>(slot: &mut Option<Checked<T>>, v: Checked<T>) {
    if v.is_ok() || !matches!(slot, Some(Ok(_))) {
        *slot = Some(v);
    }
}

/// The newest good input of one kind and its stamp, s (real time).
struct Latest<T> {
    value: T,
    stamp_s: f64,
}

struct Shell<'n> {
    cfg: Config,
    picker: JointPicker,
    rejections: Rejections,
    diagnostics: Diagnostics<'n>,
    sensor_frame: String,
    impedance_axis: [bool; 6],
    controller: ImpedanceController,
    io: Io<'n>,
    /// The parameter services; accepted changes are applied between two steps.
    params: ParamServer<'n, Config>,
    /// The last state published after a step.
    last: Option<ImpedanceState>,
    counts: Counts,
    /// Real time: the period.
    ticker: Ticker,
    /// Lock-step: the inputs by stamp.
    sync: ExactTime<Slot>,
}

impl<'n> Shell<'n> {
    /// Applies the newest accepted parameter change, if any, between two steps: the
    /// impedance model's state carries over (`ImpedanceController::set_params`), so θ_m does
    /// not jump.
    fn apply_parameter_changes(&mut self) {
        let Some(change) = self.params.take_change() else {
            return;
        };
        match self.controller.set_params(change.value.core.clone()) {
            Ok(()) => {
                self.impedance_axis = change.value.core.impedance_axis;
                self.cfg = change.value;
                self.counts.parameter_changes += 1;
                log::info!("applied {}", change.names.join(", "));
            }
            Err(e) => log::error!(
                "parameter change {} refused by the core: {e}",
                change.names.join(", ")
            ),
        }
    }

    fn reject(&mut self, input: Input, (kind, why): &io::Rejected) {
        self.rejections.reject(input.name(), kind, why);
    }

    /// The counters on `/diagnostics`, once a second.
    fn publish_diagnostics(&mut self, clock: &Clock<'_>) {
        if !self.diagnostics.due() {
            return;
        }
        let c = &self.counts;
        let mut sync = self.sync.counts();
        // Real time: inputs older than the newest of their kind.
        sync.stale += c.out_of_order;
        let mut values = vec![
            ("steps".to_string(), c.steps),
            ("holds".to_string(), c.holds),
            ("missed periods".to_string(), self.ticker.missed()),
            ("undecodable".to_string(), self.io.decode_errors()),
        ];
        values.extend(sync.values());
        values.extend(self.rejections.values());
        let rejected = self.rejections.total() + sync.refused() + self.io.decode_errors();
        let message = format!("{} steps, {rejected} inputs rejected", c.steps);
        self.diagnostics
            .publish(clock.now(), message, rejected, &values);
    }

    /// One step of the core, published stamped `stamp`.
    fn step(
        &mut self,
        reference: &Reference,
        wrench: &SensorWrench,
        theta: &JointVector,
        stamp: &Time,
    ) {
        let dt = self.cfg.core.control_period_s;
        let out = self.controller.step(reference, wrench, theta, dt);
        self.counts.steps += 1;
        if out.pinv_damping > 0.0 {
            self.counts.damped_steps += 1;
            self.counts.max_damping = self.counts.max_damping.max(out.pinv_damping);
        }
        if out.limit_held {
            self.counts.limit_held_steps += 1;
        }
        let msg = io::state(&out, self.impedance_axis, self.picker.names(), stamp);
        self.io.publish(msg.clone());
        self.counts.published += 1;
        self.last = Some(msg);
    }

    /// The last state again, stamped `stamp`, at rest (θ̇_m = 0) if `at_rest`.
    fn publish_last(&mut self, stamp: &Time, at_rest: bool) -> bool {
        let Some(last) = &self.last else {
            return false;
        };
        let mut msg = last.clone();
        msg.header.stamp = stamp.clone();
        if at_rest {
            msg.theta_m_dot.iter_mut().for_each(|v| *v = 0.0);
        }
        self.io.publish(msg);
        self.counts.published += 1;
        true
    }

    fn report(&self) {
        let c = &self.counts;
        let sync = self.sync.counts();
        log::info!(
            "stopping: steps {}, published {}, repeated {}, holds {}, rejected joint_states {} \
             wrench {} reference {}, out of order {}, future {}, dropped {}, pinv damped steps {} (max \
             lambda^2 {:.3e}), limit holds {}, undecodable {}, unpublished {}, parameter \
             changes {}, incomplete stamps {}, missed periods {}",
            c.steps,
            c.published,
            c.repeats,
            c.holds,
            self.rejections.of(Input::Joints.name()),
            self.rejections.of(Input::Wrench.name()),
            self.rejections.of(Input::Reference.name()),
            c.out_of_order + sync.stale,
            sync.future,
            sync.overflow,
            c.damped_steps,
            c.max_damping,
            c.limit_held_steps,
            self.io.decode_errors(),
            self.io.publish_failures(),
            c.parameter_changes,
            sync.incomplete,
            self.ticker.missed(),
        );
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
            self.buffer(now);
            // The complete stamps, oldest first (normally one).
            loop {
                let last = self.sync.last();
                let Some((t, slot)) = self.sync.take_complete(Slot::complete) else {
                    break;
                };
                let stamp = stamp_time(t);
                if last == Some(t) {
                    self.counts.repeats += u64::from(self.publish_last(&stamp, false));
                    continue;
                }
                match (slot.joints, slot.wrench, slot.reference) {
                    (Some(Ok(q)), Some(Ok(w)), Some(Ok(r))) => self.step(&r, &w, &q, &stamp),
                    _ => {
                        self.counts.holds += 1;
                        self.publish_last(&stamp, true);
                    }
                }
            }
            // The oldest stamp still waiting.
            if let Some((t, s, waited)) = self.sync.oldest_waiting() {
                if !warned_stall && Some(t) != self.sync.last() && waited > STALL_WARNING {
                    log::warn!(
                        "waiting {:.1} s for {} stamped {}.{:09} (further waits are not \
                         reported)",
                        waited.as_secs_f64(),
                        s.missing().join(" and "),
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

    /// Takes every received input into the slot of its stamp (lock-step); `now` is the
    /// node's clock (None before it has a time). The content first, then the stamp: each
    /// sample counted once, by its first fault; a rejected sample still fills its stamp's
    /// slot (answered with a hold) if the stamp is usable.
    fn buffer(&mut self, now: Option<Stamp>) {
        while let Some(m) = self.io.joint_states.take() {
            let v = self.picker.pick(&m);
            if let Some(slot) = self.slot(Input::Joints, &m.header.stamp, &v, now) {
                keep_good(&mut slot.joints, v);
            }
        }
        while let Some(m) = self.io.wrench.take() {
            let v = io::sensor_wrench(&m, &self.sensor_frame);
            if let Some(slot) = self.slot(Input::Wrench, &m.header.stamp, &v, now) {
                keep_good(&mut slot.wrench, v);
            }
        }
        while let Some(m) = self.io.reference.take() {
            let v = io::reference(&m, self.picker.limits());
            if let Some(slot) = self.slot(Input::Reference, &m.header.stamp, &v, now) {
                keep_good(&mut slot.reference, v);
            }
        }
    }

    /// The slot of a sample of `input` stamped `stamp`, whose content was checked as `v`:
    /// None when its stamp is refused (counted once, as rejected content if it was).
    fn slot<T>(
        &mut self,
        input: Input,
        stamp: &Time,
        v: &Checked<T>,
        now: Option<Stamp>,
    ) -> Option<&mut Slot> {
        let t = stamp_key(stamp);
        if let Err(e) = v {
            self.reject(input, e);
            if self.sync.check(t, now).is_some() {
                return None;
            }
        }
        match self.sync.slot(t, now) {
            Ok(slot) => Some(slot),
            Err(why) => {
                let clock = now.map_or(0.0, |n| secs_from_time(&stamp_time(n)));
                self.rejections.warn(
                    input.name(),
                    why.name(),
                    &format!("stamped {}.{:09}, clock {clock:.6}", t.0, t.1),
                );
                None
            }
        }
    }

    fn run_real_time(&mut self, shutdown: &Shutdown, clock: &Clock<'_>) -> Result<(), String> {
        let timeout = self.cfg.shell.input_timeout_s;
        let mut joints: Option<Latest<JointVector>> = None;
        let mut wrench: Option<Latest<SensorWrench>> = None;
        let mut reference: Option<Latest<Reference>> = None;
        let mut holding = false;
        while !shutdown.requested() {
            self.apply_parameter_changes();
            self.take_latest(&mut joints, &mut wrench, &mut reference);
            if let Tick::Due(now_t) = self.ticker.poll(clock) {
                let now = secs_from_time(&now_t);
                let ages = [
                    (Input::Joints, joints.as_ref().map(|l| now - l.stamp_s)),
                    (Input::Wrench, wrench.as_ref().map(|l| now - l.stamp_s)),
                    (
                        Input::Reference,
                        reference.as_ref().map(|l| now - l.stamp_s),
                    ),
                ];
                let bad: Vec<String> = ages
                    .iter()
                    .filter_map(|(input, age)| match age {
                        None => Some(format!("{} missing", input.name())),
                        Some(a) if a.abs() > timeout => {
                            Some(format!("{} stamped {a:.3} s before now", input.name()))
                        }
                        Some(_) => None,
                    })
                    .collect();
                match (&joints, &wrench, &reference) {
                    (Some(q), Some(w), Some(r)) if bad.is_empty() => {
                        let (q, w, r) = (q.value, w.value, r.value);
                        self.step(&r, &w, &q, &now_t);
                        if holding {
                            log::info!("inputs back at t = {now:.3} s: stepping again");
                            holding = false;
                        }
                    }
                    _ => {
                        // Before the first step this is just waiting for the inputs.
                        if self.counts.steps > 0 {
                            self.counts.holds += 1;
                            if !holding {
                                log::warn!(
                                    "holding at t = {now:.3} s (publishing nothing): {}",
                                    bad.join(", ")
                                );
                                holding = true;
                            }
                        }
                    }
                }
            }
            self.ticker.sleep(clock);
        }
        Ok(())
    }

    /// Takes every received input; keeps the newest good one of each kind (real time).
    fn take_latest(
        &mut self,
        joints: &mut Option<Latest<JointVector>>,
        wrench: &mut Option<Latest<SensorWrench>>,
        reference: &mut Option<Latest<Reference>>,
    ) {
        fn keep<T>(slot: &mut Option<Latest<T>>, value: T, stamp_s: f64, c: &mut Counts) {
            if slot.as_ref().is_some_and(|l| stamp_s < l.stamp_s) {
                c.out_of_order += 1;
            } else {
                *slot = Some(Latest { value, stamp_s });
            }
        }
        while let Some(m) = self.io.joint_states.take() {
            match self.picker.pick(&m) {
                Ok(q) => keep(joints, q, secs_from_time(&m.header.stamp), &mut self.counts),
                Err(e) => self.reject(Input::Joints, &e),
            }
        }
        while let Some(m) = self.io.wrench.take() {
            match io::sensor_wrench(&m, &self.sensor_frame) {
                Ok(w) => keep(wrench, w, secs_from_time(&m.header.stamp), &mut self.counts),
                Err(e) => self.reject(Input::Wrench, &e),
            }
        }
        while let Some(m) = self.io.reference.take() {
            match io::reference(&m, self.picker.limits()) {
                Ok(r) => keep(
                    reference,
                    r,
                    secs_from_time(&m.header.stamp),
                    &mut self.counts,
                ),
                Err(e) => self.reject(Input::Reference, &e),
            }
        }
    }
}
