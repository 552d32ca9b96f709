//! `sac_controller`: simple adaptive control of one arm's joint subsystems as a ROS 2 node.
//!
//! One process per arm (`-r __ns:=/left_arm -p arm:=left`), or per subsystem
//! (`-p subsystems:=[2]`): each process commands only the cylinders of its subsystems.
//!
//! Subscribes `/joint_states` (sensor_msgs/JointState, the arm's seven joints picked by
//! name), `impedance_state` (pneumarm_msgs/ImpedanceState: θ_m, θ̇_m by joint name) and
//! `/chamber_pressures` (pneumarm_msgs/ChamberPressures: the first good one presets each
//! subsystem's output to the measured ΔPc = (P2 − P1)/2, a bumpless take-over; no step before
//! it). Publishes `pressure_command` (pneumarm_msgs/PressureCommand, cylinders `{side}_c{n}`)
//! and `sac_state` (pneumarm_msgs/SacState, one entry per hosted subsystem). With the default
//! namespaces these are the DDS topics `rt/joint_states`, `rt/left_arm/impedance_state`,
//! `rt/chamber_pressures`, `rt/left_arm/pressure_command`, `rt/left_arm/sac_state`; all QoS
//! "default" of docs/TOPICS.md.
//!
//! `--lock-step`: one step (dt = control_period_s) per stamp t_k for which both a joint state
//! and an impedance state have arrived, published stamped t_k; stamps not newer than the last
//! processed are ignored and counted. When joint states come on without impedance states
//! (the plant runs in real time and the impedance controller is frozen, killed or
//! restarting: joint states for ten periods after the last impedance state), the
//! oldest waiting joint state with a newer one behind it is stepped with the last
//! impedance state held as below; in a lock-step experiment this never happens (the plant
//! waits for the set points). Real time (default): every control_period_s of the
//! node's clock (sim time under use_sim_time), with the newest inputs, stamped with the clock;
//! a missing or stale joint state (older than input_timeout_s) skips the period: nothing is
//! published (the bridge's watchdog then holds) and it is counted. A stale impedance state
//! once one has come (the impedance controller is frozen, killed or restarting) is not a
//! reason to let go of the arm: the joints are held at its last θ_m, θ̇_m = 0, with its last
//! τ_ff, in closed loop (chamber pressures held open loop would let the arm drift under its
//! load), until impedance states come again; the periods are counted as reference holds and
//! each hold is logged. Bad messages (missing
//! names, NaN, wrong lengths) are rejected and counted. Exits on SIGINT/SIGTERM with a
//! one-line report.

#[path = "sac_controller/config.rs"]
mod config;
#[path = "sac_controller/io.rs"]
mod io;

use std::process::ExitCode;
use std::time::{Duration, Instant};

use config::Config;
use io::Io;
use nalgebra::SVector;
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::{PressureCommand, SacState};
use pneumarm_model::plausible::Plausibility;
use pneumarm_model::ArmModel;
use pneumarm_node::diagnostics::{Diagnostics, Rejections};
use pneumarm_node::runtime::{self, Context, Failure, Mode, Spec, Tick, Ticker};
use pneumarm_node::sync::{clock_stamp, stamp_key, stamp_time, ExactTime};
use pneumarm_node::time::secs_from_time;
use pneumarm_node::{Clock, ParamRules, ParamServer, Shutdown, WaitSet};
use pneumarm_sac::{ArmInput, ArmSac, SacInput};

const SPEC: Spec = Spec {
    name: "sac_controller",
    usage: config::USAGE,
    defaults: Some((
        "built-in params/sac.yaml",
        pneumarm_sac::params::DEFAULT_YAML,
    )),
    lock_step: runtime::LOCK_STEP,
    follows_clock: true,
};

/// Lock-step: at most this many stamps wait for their partner; older ones are dropped.
const MAX_PENDING: usize = 200;

/// A stamp more than this after the node's clock is refused as from the future, s.
const MAX_AHEAD_S: f64 = 1.0;

fn main() -> ExitCode {
    runtime::main(&SPEC, runtime::no_args, |start| start.run(configure, run))
}

/// Everything checked before the node joins DDS.
fn configure(
    p: &pneumarm_node::Parameters,
    _: &(),
) -> Result<(Config, ArmSac, Plausibility), Failure> {
    let cfg = config::load(p)?;
    let sac = ArmSac::new(&cfg.sac).map_err(Failure::config)?;
    let model = ArmModel::from_description(cfg.arm).map_err(Failure::of("arm model"))?;
    Ok((cfg, sac, Plausibility::of(&model)))
}

fn run(
    ctx: Context<'_, ()>,
    (cfg, sac, limits): (Config, ArmSac, Plausibility),
) -> Result<(), Failure> {
    let node = ctx.node;
    let io = Io::new(node, ctx.mode.lock_step())?;
    let params = ctx.serve_parameters(
        ParamRules::read_only(&config::read_only_keys(cfg.arm)),
        config::load,
    )?;
    let (published, subscribed) = io.topics();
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

    let diagnostics = Diagnostics::new(node)?;
    let mut shell = Shell::new(cfg, sac, io, params, limits, diagnostics);
    let result = match ctx.mode {
        Mode::LockStep => shell.run_lock_step(ctx.shutdown, ctx.clock),
        Mode::RealTime => shell.run_real_time(ctx.shutdown, ctx.clock),
    };
    shell.report();
    result.map_err(Failure::run)
}

/// One checked input: (θ, θ̇, zeros) or (θ_m, θ̇_m, τ_ff), and its stamp.
#[derive(Debug, Clone)]
struct Sample {
    stamp: Time,
    value: ([f64; 7], [f64; 7], [f64; 7]),
}

/// What was skipped, for the report (rejections are in [`Rejections`]).
#[derive(Debug, Default)]
struct Counts {
    steps: u64,
    /// Real time: periods without a step (missing or stale input, no preset yet).
    skipped_periods: u64,
    /// Real time: steps at the last impedance state's θ_m (at rest), it being stale.
    reference_holds: u64,
    /// Real time: times such a hold began.
    reference_hold_count: u64,
    /// Parameter changes applied online.
    parameter_changes: u64,
}

/// A joint state and an impedance state of one stamp.
#[derive(Debug, Default)]
struct Pair([Option<Sample>; 2]);

impl Pair {
    fn complete(&self) -> bool {
        self.0.iter().all(Option::is_some)
    }
}

/// The three inputs, for "waiting" warnings.
const INPUTS: [&str; 3] = ["joint_states", "impedance_state", "chamber_pressures"];

struct Shell<'n> {
    cfg: Config,
    joint_names: [String; 7],
    chambers: [String; 14],
    cylinders: [String; 7],
    sac: ArmSac,
    io: Io<'n>,
    /// The parameter services; accepted changes are applied between two steps.
    params: ParamServer<'n, Config>,
    preset: bool,
    counts: Counts,
    started: Instant,
    /// Per input of [`INPUTS`]: a good message has come; a warning was given.
    seen: [bool; 3],
    warned: [bool; 3],
    /// Lock-step: the joint and impedance states by stamp.
    sync: ExactTime<Pair>,
    /// The arm's plausibility limits.
    limits: Plausibility,
    rejections: Rejections,
    diagnostics: Diagnostics<'n>,
    /// Real time: the newest inputs.
    newest: [Option<Sample>; 2],
    /// The last impedance state stepped with (lock-step), for a hold.
    last_target: Option<Sample>,
    /// Whether the joints are held at the last impedance state's θ_m now.
    holding: bool,
    /// Real time: the period.
    ticker: Ticker,
}

impl<'n> Shell<'n> {
    fn new(
        cfg: Config,
        sac: ArmSac,
        io: Io<'n>,
        params: ParamServer<'n, Config>,
        limits: Plausibility,
        diagnostics: Diagnostics<'n>,
    ) -> Shell<'n> {
        let side = cfg.arm;
        Shell {
            ticker: Ticker::new(cfg.period_s),
            joint_names: side.joint_names(),
            chambers: side.chamber_names(),
            cylinders: side.cylinder_names(),
            cfg,
            sac,
            io,
            params,
            preset: false,
            counts: Counts::default(),
            started: Instant::now(),
            seen: [false; 3],
            warned: [false; 3],
            sync: ExactTime::new(MAX_PENDING, MAX_AHEAD_S),
            limits,
            rejections: Rejections::new(),
            diagnostics,
            newest: [None, None],
            last_target: None,
            holding: false,
        }
    }

    /// Applies the newest accepted parameter change, if any: called between two steps, so a
    /// step always runs with one parameter set. The SAC's gains change bumplessly
    /// (`ArmSac::set_params`); the shell's timeouts take effect at once.
    fn apply_parameter_changes(&mut self) {
        let Some(change) = self.params.take_change() else {
            return;
        };
        match self.sac.set_params(&change.value.sac) {
            Ok(()) => {
                self.cfg.sac = change.value.sac;
                self.cfg.shell = change.value.shell;
                self.counts.parameter_changes += 1;
                log::info!("applied {}", change.names.join(", "));
            }
            // The service validated the same set: only a core check the loader lacks.
            Err(e) => log::error!(
                "parameter change {} refused by the core: {e}",
                change.names.join(", ")
            ),
        }
    }

    /// Takes every waiting message of the three inputs: checked, the first good chamber
    /// pressures preset the output; good joint and impedance states are returned.
    fn take_inputs(&mut self) -> (Vec<Sample>, Vec<Sample>) {
        while let Some(msg) = self.io.pressures.take() {
            if self.preset {
                continue;
            }
            match io::delta_p_from_pressures(&self.chambers, &msg) {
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
                }
                Err(e) => self.rejections.reject(INPUTS[2], "bad", &e),
            }
        }
        let mut joints = Vec::new();
        while let Some(js) = self.io.joint_states.take() {
            match io::pick_joints(&self.joint_names, &self.limits, &js) {
                Ok((theta, theta_dot)) => {
                    self.seen[0] = true;
                    joints.push(Sample {
                        stamp: js.header.stamp,
                        value: (theta, theta_dot, [0.0; 7]),
                    });
                }
                Err((kind, e)) => self.rejections.reject(INPUTS[0], kind, &e),
            }
        }
        let mut targets = Vec::new();
        while let Some(s) = self.io.impedance.take() {
            match io::pick_targets(&self.joint_names, &self.limits, &s) {
                Ok(value) => {
                    self.seen[1] = true;
                    targets.push(Sample {
                        stamp: s.header.stamp,
                        value,
                    });
                }
                Err((kind, e)) => self.rejections.reject(INPUTS[1], kind, &e),
            }
        }
        (joints, targets)
    }

    /// Warns once per input that has not come within `input_wait_warn_s` of the start.
    fn warn_missing(&mut self) {
        if self.started.elapsed().as_secs_f64() < self.cfg.shell.input_wait_warn_s {
            return;
        }
        for i in 0..3 {
            if !self.seen[i] && !self.warned[i] {
                self.warned[i] = true;
                let topic = match i {
                    0 => self.io.joint_states.topic(),
                    1 => self.io.impedance.topic(),
                    _ => self.io.pressures.topic(),
                };
                log::warn!(
                    "no good {} on {topic} after {} s; not stepping until it comes",
                    INPUTS[i],
                    self.cfg.shell.input_wait_warn_s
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
    ) -> (PressureCommand, SacState) {
        let input = ArmInput {
            theta: joints.0,
            theta_dot: joints.1,
            theta_m: targets.0,
            theta_m_dot: targets.1,
            torque_feedforward: targets.2,
        };
        let mut command = PressureCommand {
            header: io::header(stamp),
            cylinder: Vec::new(),
            delta_p_pa: Vec::new(),
        };
        let mut state = SacState {
            header: io::header(stamp),
            subsystems: Vec::new(),
        };
        for &j in &self.cfg.subsystems {
            let idx: Vec<usize> = pneumarm_description::subsystem_indices(j).collect();
            let (dp, entry): (Vec<f64>, _) = if j == 1 {
                let pick = |v: &[f64; 7]| SVector::<f64, 1>::new(v[0]);
                let o = self.sac.s1.step(
                    &SacInput {
                        theta: pick(&input.theta),
                        theta_dot: pick(&input.theta_dot),
                        theta_m: pick(&input.theta_m),
                        theta_m_dot: pick(&input.theta_m_dot),
                        torque_feedforward: pick(&input.torque_feedforward),
                    },
                    dt,
                );
                let e = io::subsystem_state(1, &self.joint_names, &self.sac.s1, &o);
                (o.delta_p_pa.iter().copied().collect(), e)
            } else {
                let (a, b) = (idx[0], idx[1]);
                let pick = |v: &[f64; 7]| SVector::<f64, 2>::new(v[a], v[b]);
                let s = &mut self.sac.actuators[j - 2];
                let o = s.step(
                    &SacInput {
                        theta: pick(&input.theta),
                        theta_dot: pick(&input.theta_dot),
                        theta_m: pick(&input.theta_m),
                        theta_m_dot: pick(&input.theta_m_dot),
                        torque_feedforward: pick(&input.torque_feedforward),
                    },
                    dt,
                );
                let e = io::subsystem_state(j, &self.joint_names, s, &o);
                (o.delta_p_pa.iter().copied().collect(), e)
            };
            for (c, v) in idx.iter().zip(dp) {
                command.cylinder.push(self.cylinders[*c].clone());
                command.delta_p_pa.push(v);
            }
            state.subsystems.push(entry);
        }
        self.counts.steps += 1;
        (command, state)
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
        let dt = self.cfg.period_s;
        let mut last_progress = Instant::now();
        let mut warned_unmatched = false;
        while !shutdown.requested() {
            self.apply_parameter_changes();
            let (joints, targets) = self.take_inputs();
            let now = clock_stamp(clock);
            for (samples, into) in [(joints, 0), (targets, 1)] {
                for s in samples {
                    match self.sync.slot(stamp_key(&s.stamp), now) {
                        Ok(pair) => pair.0[into] = Some(s),
                        Err(why) => self.rejections.warn(
                            INPUTS[into],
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
            }
            while self.preset {
                let Some((_, Pair([Some(j), Some(t)]))) = self.sync.take_complete(Pair::complete)
                else {
                    break;
                };
                if self.holding {
                    self.hold(false, secs_from_time(&j.stamp), secs_from_time(&t.stamp));
                }
                let (command, state) = self.step(&j.stamp, &j.value, &t.value, dt);
                self.io.publish(command, state);
                self.last_target = Some(t);
                last_progress = Instant::now();
                warned_unmatched = false;
            }
            // Joint states coming on without impedance states (the newest waiting ten
            // periods after the last impedance state): the oldest, once a newer one
            // waits behind it (so that its impedance state, a little late, is not refused),
            // stepped with the last impedance state held; so on through the backlog.
            while self.preset {
                let Some(held) = self.last_target.clone() else {
                    break;
                };
                let held_s = secs_from_time(&held.stamp);
                // Ten periods of joint states without an impedance state: more than a
                // reliable sample's repair on a lossy link takes (with three, 2 % loss on the
                // two-host link made holds mid-grasp and the ball fell); the bridge has held
                // the pressures from the fifth.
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
                let (command, state) =
                    self.step(&j.stamp, &j.value, &(theta_m, [0.0; 7], tau_ff), dt);
                self.io.publish(command, state);
                last_progress = Instant::now();
            }
            self.warn_missing();
            let waiting = self.sync.is_waiting();
            if waiting
                && !warned_unmatched
                && last_progress.elapsed().as_secs_f64() >= self.cfg.shell.input_wait_warn_s
            {
                warned_unmatched = true;
                let lacking = match self.sync.oldest_waiting() {
                    _ if !self.preset => self.io.pressures.topic(),
                    Some((_, Pair([_, None]), _)) => self.io.impedance.topic(),
                    _ => self.io.joint_states.topic(),
                };
                log::warn!(
                    "waited {} s for {lacking} to match the buffered stamps",
                    self.cfg.shell.input_wait_warn_s
                );
            }
            if !waiting {
                last_progress = Instant::now();
            }
            self.publish_diagnostics(clock);
            waitset
                .wait(Duration::from_millis(50))
                .map_err(|e| format!("wait: {e}"))?;
        }
        Ok(())
    }

    /// The counters on `/diagnostics`, once a second.
    fn publish_diagnostics(&mut self, clock: &Clock<'_>) {
        if !self.diagnostics.due() {
            return;
        }
        let sync = self.sync.counts();
        let mut values = vec![
            ("steps".to_string(), self.counts.steps),
            ("skipped periods".to_string(), self.counts.skipped_periods),
            ("reference holds".to_string(), self.counts.reference_holds),
            ("missed periods".to_string(), self.ticker.missed()),
            ("undecodable".to_string(), self.io.decode_errors()),
        ];
        values.extend(sync.values());
        values.extend(self.rejections.values());
        let rejected = self.rejections.total() + sync.refused() + self.io.decode_errors();
        let message = format!("{} steps, {rejected} inputs rejected", self.counts.steps);
        self.diagnostics
            .publish(clock.now(), message, rejected, &values);
    }

    /// Why the newest inputs cannot be used at `now_s`, if so. A stale impedance state is
    /// usable (held, see [`Shell::targets_at`]); none yet is not.
    fn unusable(&self, now_s: f64) -> Option<String> {
        if !self.preset {
            return Some(format!(
                "no chamber pressures yet on {}",
                self.io.pressures.topic()
            ));
        }
        let topics = [self.io.joint_states.topic(), self.io.impedance.topic()];
        for (i, (s, topic)) in self.newest.iter().zip(topics).enumerate() {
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
    /// holds the arm where its impedance controller last wanted it. Logs each hold's start
    /// and end.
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
                    self.io.impedance.topic()
                );
            } else {
                log::info!(
                    "t = {now_s:.3} s: impedance states again: following theta_m (held {} periods in all)",
                    self.counts.reference_holds
                );
            }
        }
    }

    fn run_real_time(&mut self, shutdown: &Shutdown, clock: &Clock<'_>) -> Result<(), String> {
        let period = self.cfg.period_s;
        let mut last_step: Option<f64> = None;
        let mut skip_warned = false;
        while !shutdown.requested() {
            self.apply_parameter_changes();
            let (joints, targets) = self.take_inputs();
            if let Some(s) = joints.into_iter().last() {
                self.newest[0] = Some(s);
            }
            if let Some(s) = targets.into_iter().last() {
                self.newest[1] = Some(s);
            }
            self.warn_missing();
            match self.ticker.poll(clock) {
                Tick::Due(stamp) => {
                    let now = secs_from_time(&stamp);
                    match self.unusable(now) {
                        Some(why) => {
                            self.counts.skipped_periods += 1;
                            if !skip_warned && self.seen.iter().all(|s| *s) {
                                skip_warned = true;
                                log::warn!(
                                    "not stepping: {why} (further skipped periods are counted)"
                                );
                            }
                        }
                        None => {
                            let dt = match last_step {
                                Some(l) if now > l => now - l,
                                _ => period,
                            };
                            let j = self.newest[0].clone().expect("checked");
                            let t = self.targets_at(now);
                            let (command, state) = self.step(&stamp, &j.value, &t, dt);
                            self.io.publish(command, state);
                            last_step = Some(now);
                        }
                    }
                }
                Tick::ClockWentBack => last_step = None,
                Tick::Wait => {}
            }
            self.ticker.sleep(clock);
        }
        Ok(())
    }

    fn report(&self) {
        let c = &self.counts;
        let held: u64 = self
            .sac
            .counters()
            .iter()
            .map(|k| k.non_finite_inputs + k.bad_dt + k.non_finite_internal)
            .sum();
        log::info!(
            "stopping: steps {}, rejected joint states {}, impedance states {}, chamber \
             pressures {}; stale stamps {}, future stamps {}, skipped periods {}, reference \
             holds {} periods in {}, core holds {}, undecodable {}, unpublished {}, parameter \
             changes {}, missed periods {}",
            c.steps,
            self.rejections.of(INPUTS[0]),
            self.rejections.of(INPUTS[1]),
            self.rejections.of(INPUTS[2]),
            self.sync.counts().total() - self.sync.counts().future,
            self.sync.counts().future,
            c.skipped_periods,
            c.reference_holds,
            c.reference_hold_count,
            held,
            self.io.decode_errors(),
            self.io.publish_failures(),
            c.parameter_changes,
            self.ticker.missed(),
        );
    }
}
