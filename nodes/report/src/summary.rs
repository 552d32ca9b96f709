//! The run summary: phases, tracking errors, hand forces, ball held or dropped, deadline
//! misses, and the paper's figures beside ours. The definitions are in the crate docs and
//! in [`definitions`], which the JSON carries.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use pneumarm_interfaces::pneumarm_msgs::TaskPhase;
use serde::Serialize;

use crate::recording::{ArmSeries, Recording, Side};
use crate::rotation;

/// Settings of the analysis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Options {
    /// Control period T, s (the paper's 10 ms).
    pub control_period_s: f64,
    /// Ball radius, m (the paper's 22 cm ball).
    pub ball_radius_m: f64,
    /// How far below its start height the ball's centre may go before it counts as fallen
    /// off the stand or out of the hands, m.
    pub drop_margin_m: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            control_period_s: 0.01,
            ball_radius_m: 0.11,
            drop_margin_m: 0.05,
        }
    }
}

/// The paper's figures (section 5) and how "about" is read.
pub mod paper {
    /// Hand-to-model position error, mm ("about ±30 mm").
    pub const TRACKING_ERROR_MM: f64 = 30.0;
    /// Grip force along y while carrying, N ("about 60–100 N").
    pub const GRIP_FORCE_N: (f64, f64) = (60.0, 100.0);
    /// Force along z per hand while lifting, N ("about 20 N").
    pub const LIFT_FORCE_N: f64 = 20.0;
    /// Start of the release, s ("around 85 s").
    pub const RELEASE_S: f64 = 85.0;
    /// Length of the experiment, s ("about 90 s").
    pub const DURATION_S: f64 = 90.0;
    /// "About" for the error bound and the grip range: ±10 %.
    pub const ABOUT: f64 = 0.10;
    /// "About 20 N": ±25 % (the figure is read off a plot; half the ball's weight is 18.1 N).
    pub const LIFT_ABOUT: f64 = 0.25;
    /// "Around 85 s", "about 90 s": ±5 s.
    pub const TIME_ABOUT_S: f64 = 5.0;
}

/// Sample statistics of one signal over a window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stats {
    /// Number of samples.
    pub n: usize,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Mean.
    pub mean: f64,
    /// Root mean square.
    pub rms: f64,
    /// Largest absolute value.
    pub max_abs: f64,
}

impl Stats {
    /// Statistics of the values (equal weight per sample); `None` for no values. NaNs are
    /// left out.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Stats> {
        let (mut n, mut sum, mut sq) = (0usize, 0.0, 0.0);
        let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values.into_iter().filter(|v| !v.is_nan()) {
            n += 1;
            sum += v;
            sq += v * v;
            min = min.min(v);
            max = max.max(v);
        }
        (n > 0).then(|| Stats {
            n,
            min,
            max,
            mean: sum / n as f64,
            rms: (sq / n as f64).sqrt(),
            max_abs: min.abs().max(max.abs()),
        })
    }
}

/// A value per arm.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PerArm<T> {
    /// The left arm's.
    pub left: T,
    /// The right arm's.
    pub right: T,
}

impl<T> PerArm<T> {
    /// The value of one arm.
    pub fn get(&self, arm: Side) -> &T {
        match arm {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }

    fn from_fn(mut f: impl FnMut(Side) -> T) -> Self {
        PerArm {
            left: f(Side::Left),
            right: f(Side::Right),
        }
    }
}

/// Statistics of each component of the tracking error e = y − y_m.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ErrorComponents {
    /// Position error along x, mm.
    pub x_mm: Option<Stats>,
    /// Position error along y, mm.
    pub y_mm: Option<Stats>,
    /// Position error along z, mm.
    pub z_mm: Option<Stats>,
    /// Orientation error about x (rotation vector of R(y)·R(y_m)ᵀ), mrad.
    pub rx_mrad: Option<Stats>,
    /// Orientation error about y, mrad.
    pub ry_mrad: Option<Stats>,
    /// Orientation error about z, mrad.
    pub rz_mrad: Option<Stats>,
}

impl ErrorComponents {
    /// Component `i` (0..6: x, y, z, rx, ry, rz).
    pub fn get(&self, i: usize) -> Option<&Stats> {
        [
            &self.x_mm,
            &self.y_mm,
            &self.z_mm,
            &self.rx_mrad,
            &self.ry_mrad,
            &self.rz_mrad,
        ][i]
            .as_ref()
    }
}

/// One arm's tracking error statistics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArmTracking {
    /// Over every sample of the run.
    pub whole_run: ErrorComponents,
    /// Over the carrying window.
    pub carrying: ErrorComponents,
}

/// A time window, s since t0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Window {
    /// Start (included).
    pub start_s: f64,
    /// End (excluded).
    pub end_s: f64,
}

impl Window {
    /// Whether `t` is in `[start, end)`.
    pub fn contains(&self, t: f64) -> bool {
        t >= self.start_s && t < self.end_s
    }
}

/// One task phase segment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhaseTimes {
    /// `TaskPhase` constant.
    pub phase: u8,
    /// Label.
    pub label: String,
    /// Start, s since t0.
    pub start_s: f64,
    /// End, s since t0.
    pub end_s: f64,
}

/// The first sample that broke the ball criterion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Violation {
    /// Stamp, s since t0.
    pub t_s: f64,
    /// What was wrong.
    pub reason: String,
}

/// Where the ball went.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BallSummary {
    /// `"held"`, `"dropped"` or `"no ball data"`.
    pub verdict: String,
    /// Whether the ball was dropped (`None` without ball data).
    pub dropped: Option<bool>,
    /// Ball pose samples.
    pub samples: usize,
    /// Ball centre at the first sample (on the stand), m.
    pub start_m: Option<[f64; 3]>,
    /// Ball centre at the last sample, m.
    pub final_m: Option<[f64; 3]>,
    /// Final minus start, mm.
    pub final_error_mm: Option<[f64; 3]>,
    /// Its norm, mm.
    pub final_error_norm_mm: Option<f64>,
    /// Lowest centre height, m.
    pub min_z_m: Option<f64>,
    /// Samples in the carrying window checked against the hands.
    pub carrying_samples_checked: usize,
    /// Of those, samples with the ball not between the hands.
    pub not_between_hands_samples: usize,
    /// Samples (whole run) with the centre more than the drop margin below its start.
    pub below_stand_samples: usize,
    /// The first offending sample.
    pub first_violation: Option<Violation>,
}

/// `/clock` as recorded, in log order: one clock goes forward in steps of the plant's
/// publish period. A step back, or one forward by more than [`CLOCK_JUMP_S`], is a jump:
/// a second writer of `/clock` (a foreign simulator, a bag played with `--clock`), or a plant
/// restarted. Every node's stamps follow that clock, so a run whose clock jumped is no
/// experiment, whatever else it shows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClockSummary {
    /// `/clock` messages read.
    pub messages: usize,
    /// Steps back.
    pub backwards: usize,
    /// Steps forward by more than [`CLOCK_JUMP_S`].
    pub jumps_forward: usize,
    /// The first jump: from and to, s (absolute).
    pub first_jump: Option<[f64; 2]>,
    /// Whether the clock jumped (`backwards + jumps_forward > 0`).
    pub jumped: bool,
}

/// A forward step of `/clock` larger than this is a jump, s (the plant publishes every
/// 10 ms; a loaded machine delays a message, it does not skip a second of simulated time).
pub const CLOCK_JUMP_S: f64 = 1.0;

/// The jumps of `/clock` (see [`ClockSummary`]).
pub fn clock_summary(rec: &Recording) -> ClockSummary {
    let (mut backwards, mut forward, mut first) = (0, 0, None);
    for w in rec.clock_ns.windows(2) {
        let step = w[1] - w[0];
        let jump = if step < 0 {
            backwards += 1;
            true
        } else if step as f64 > CLOCK_JUMP_S * 1e9 {
            forward += 1;
            true
        } else {
            false
        };
        if jump && first.is_none() {
            first = Some([w[0] as f64 / 1e9, w[1] as f64 / 1e9]);
        }
    }
    ClockSummary {
        messages: rec.clock_ns.len(),
        backwards,
        jumps_forward: forward,
        first_jump: first,
        jumped: backwards + forward > 0,
    }
}

/// Real-time deadline misses from the recorded stamps.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeadlineSummary {
    /// Control period T, s.
    pub control_period_s: f64,
    /// `/pressure_setpoints` messages.
    pub setpoints: usize,
    /// `/joint_states` messages (plant states).
    pub plant_states: usize,
    /// Gaps between consecutive set point stamps larger than 1.5 T.
    pub gap_events: usize,
    /// Control periods without a set point inside those gaps: Σ (round(gap / T) − 1).
    pub missed_periods: usize,
    /// Set points older than the plant state they were applied to by more than T/2.
    pub stale_setpoints: usize,
    /// `missed_periods + stale_setpoints`.
    pub misses: usize,
    /// Largest gap between consecutive set point stamps, s.
    pub max_gap_s: Option<f64>,
    /// Largest age of a set point against the plant state it was applied to, s.
    pub max_staleness_s: Option<f64>,
}

/// The air drawn from the supply over the task, from the last `/air_supply` message.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AirConsumption {
    /// Air drawn from the supply since the start, normal litres (DIN 1343: 0 °C,
    /// 101.325 kPa).
    pub normal_litres: f64,
    /// `normal_litres` over the task's duration (t0 to that message's stamp), normal litres
    /// per minute; `None` for a zero duration.
    pub mean_flow_normal_litres_per_min: Option<f64>,
    /// Supply pressure, absolute, Pa.
    pub supply_pressure_pa: f64,
}

/// One of the paper's figures beside ours.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// What is compared.
    pub figure: String,
    /// The paper's figure.
    pub paper: String,
    /// Ours.
    pub ours: String,
    /// The pass rule.
    pub criterion: String,
    /// Pass (`None`: not measurable from this recording).
    pub pass: Option<bool>,
}

/// The whole summary, as written to `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// How every figure below is defined.
    pub definitions: BTreeMap<String, String>,
    /// The run's configuration as the launcher recorded it (`run_config.json` in the run
    /// folder: `structure` "paper" or "pneumarm", `plant_params`, the parameter overrides
    /// applied, …); `null` when the report was not given one (`--run-config`).
    pub configuration: Option<serde_json::Value>,
    /// The settings used.
    pub parameters: Options,
    /// The time origin, absolute stamp, s.
    pub t0_s: f64,
    /// Last stamp, s since t0.
    pub duration_s: f64,
    /// Messages read per topic.
    pub message_counts: BTreeMap<String, usize>,
    /// Task phases in time order.
    pub phases: Vec<PhaseTimes>,
    /// The carrying window.
    pub carrying: Option<Window>,
    /// The LIFT segments.
    pub lifting: Vec<Window>,
    /// Tracking error e = y − y_m per arm.
    pub tracking_error: PerArm<ArmTracking>,
    /// Grip force per hand while carrying, N: the y force towards the other hand (−F_y for
    /// the left hand, +F_y for the right).
    pub grip_force_n: PerArm<Option<Stats>>,
    /// Force along +z (base frame) per hand during LIFT, N.
    pub lift_force_z_n: PerArm<Option<Stats>>,
    /// The ball.
    pub ball: BallSummary,
    /// Deadline misses.
    pub deadline: DeadlineSummary,
    /// Whether `/clock` ran as one clock does.
    pub clock: ClockSummary,
    /// Air drawn from the supply; `None` (null) for a bag without `/air_supply` (older bags).
    pub air_consumption: Option<AirConsumption>,
    /// The paper's figures beside ours.
    pub paper_comparison: Vec<Check>,
}

/// The definitions, as the JSON carries them.
pub fn definitions() -> BTreeMap<String, String> {
    let d = [
        ("time", "header stamps (the plant-state time a message was computed from), s since t0 = the earliest stamp in the recording"),
        ("phases", "segments of constant /task_phase phase; a segment starts at the sequencer's phase_start (the first one at its first message) and ends where the next starts"),
        ("carrying", "from the end of GRASP's force ramp (the first instant, taken per arm and then the later of the two, at which |F*_y| reaches 99 % of its largest value during GRASP; the end of GRASP if F*_y stays 0) to the start of the first RELEASE after it (the end of the recording if there is none); without GRASP it starts at the first LIFT"),
        ("lifting", "every LIFT segment"),
        ("tracking_error", "e = y - y_m from ImpedanceState: x, y, z in mm; orientation as the rotation vector of R(y) R(y_m)^T (base frame), in mrad; max_abs and rms over samples (equal weight; the controllers run at a fixed period)"),
        ("grip_force", "ImpedanceState.force along y, base frame, signed towards the other hand: -F_y for the left hand (on +y), +F_y for the right; over the carrying window"),
        ("lift_force", "ImpedanceState.force along +z, base frame (the hand's push on the ball), during LIFT"),
        ("drop", "dropped if (a) at a /ball/pose sample in the carrying window the ball centre is not between the hands (nearest ImpedanceState.y of each hand: its projection on the segment between the two hand positions falls outside the segment, or it lies farther than the ball radius from that line), or (b) at any sample the centre is more than drop_margin_m below its first recorded height (fallen off the stand or out of the hands: on its way to the floor)"),
        ("ball_final_error", "last /ball/pose position minus the first (the ball at rest on the stand), mm"),
        ("deadline_miss", "from the recorded stamps, for real-time runs (lock-step runs have none by construction): (1) missed periods: for consecutive /pressure_setpoints stamps more than 1.5 T apart, round(gap / T) - 1 periods had no set point; (2) stale set points: a set point is applied to the plant state in force when it arrives, i.e. the newest /joint_states stamp recorded before it; it is stale when its own stamp is older than that by more than T/2. misses = missed periods + stale set points"),
        ("configuration", "as the launcher recorded it (run_config.json in the run folder): structure = paper (pneumarm_launch --paper-structure: every addition of ours to the paper's controller off, the parameter overrides given to each node under overrides) or pneumarm (the shipped parameters, no overrides); plant_params = the plant's parameter file (params/plant.yaml unless --plant-params); null if the report was given none"),
        ("air_consumption", "from the last /air_supply message (latest stamp): normal_litres = its consumed_normal_litres, the air drawn from the supply since the plant's start, in normal litres (DIN 1343: 0 degC, 101.325 kPa); mean_flow_normal_litres_per_min = normal_litres over the task's duration, t0 to that message's stamp, in minutes; supply_pressure_pa = its supply pressure, absolute; null if the bag has no /air_supply"),
        ("units", "positions mm, orientation mrad, forces N, pressures kPa absolute, times s"),
        ("paper_checks", "about = +-10 % for the +-30 mm error bound and the 60-100 N grip range, +-25 % for the 20 N lift force, +-5 s for times; the error bound applies to max |e| of x, y, z of both arms while carrying (the paper's large y errors at the release fall outside that window), the grip range to min and max of each hand's grip while carrying, the lift force to the mean of each hand's during LIFT"),
    ];
    d.iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// Tracking error of one sample: position in mm, orientation in mrad.
pub fn tracking_error(y: &[f64; 6], y_m: &[f64; 6]) -> [f64; 6] {
    let r = rotation::error([y[3], y[4], y[5]], [y_m[3], y_m[4], y_m[5]]);
    [
        (y[0] - y_m[0]) * 1e3,
        (y[1] - y_m[1]) * 1e3,
        (y[2] - y_m[2]) * 1e3,
        r[0] * 1e3,
        r[1] * 1e3,
        r[2] * 1e3,
    ]
}

/// The sign that turns a hand's F_y into its grip (towards the other hand).
pub fn grip_sign(arm: Side) -> f64 {
    match arm {
        Side::Left => -1.0,
        Side::Right => 1.0,
    }
}

/// The carrying window (see [`definitions`]).
pub fn carrying_window(rec: &Recording) -> Option<Window> {
    let grasp = rec.phases.iter().find(|s| s.phase == TaskPhase::GRASP);
    let start = match grasp {
        Some(g) => {
            let mut start = g.start;
            for arm in &rec.arms {
                start = start.max(ramp_end(arm, g.start, g.end));
            }
            start
        }
        None => {
            rec.phases
                .iter()
                .find(|s| s.phase == TaskPhase::LIFT)?
                .start
        }
    };
    let end = rec
        .phases
        .iter()
        .find(|s| s.phase == TaskPhase::RELEASE && s.start >= start)
        .map(|s| s.start)
        .unwrap_or_else(|| rec.end_time());
    (end > start).then_some(Window {
        start_s: start,
        end_s: end,
    })
}

/// The first instant in [start, end) at which |F*_y| reaches 99 % of its largest value there;
/// `end` when F*_y stays 0 or there are no samples.
fn ramp_end(arm: &ArmSeries, start: f64, end: f64) -> f64 {
    let w = Window {
        start_s: start,
        end_s: end,
    };
    let samples: Vec<(f64, f64)> = arm
        .t
        .iter()
        .zip(&arm.force_ref)
        .filter(|(t, _)| w.contains(**t))
        .map(|(t, f)| (*t, f[1].abs()))
        .collect();
    let peak = samples.iter().map(|s| s.1).fold(0.0, f64::max);
    if peak <= 0.0 {
        return end;
    }
    samples
        .iter()
        .find(|s| s.1 >= 0.99 * peak)
        .map_or(end, |s| s.0)
}

fn error_stats(arm: &ArmSeries, window: Option<Window>) -> ErrorComponents {
    let errors: Vec<[f64; 6]> = arm
        .t
        .iter()
        .zip(arm.y.iter().zip(&arm.y_m))
        .filter(|(t, _)| window.is_none_or(|w| w.contains(**t)))
        .map(|(_, (y, y_m))| tracking_error(y, y_m))
        .collect();
    let c = |i: usize| Stats::of(errors.iter().map(|e| e[i]));
    ErrorComponents {
        x_mm: c(0),
        y_mm: c(1),
        z_mm: c(2),
        rx_mrad: c(3),
        ry_mrad: c(4),
        rz_mrad: c(5),
    }
}

/// Index of the sample of `t` (sorted) nearest to `x`.
fn nearest(t: &[f64], x: f64) -> Option<usize> {
    if t.is_empty() {
        return None;
    }
    let i = t.partition_point(|v| *v < x);
    if i == 0 {
        Some(0)
    } else if i == t.len() {
        Some(t.len() - 1)
    } else if x - t[i - 1] <= t[i] - x {
        Some(i - 1)
    } else {
        Some(i)
    }
}

/// Whether point `c` lies between hand positions `a` and `b`: its projection on the line
/// through them falls on the segment, and it is at most `radius` off that line.
pub fn between_hands(c: [f64; 3], a: [f64; 3], b: [f64; 3], radius: f64) -> Result<(), String> {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    if uu < 1e-12 {
        return Err("hands at the same point".into());
    }
    let s = (u[0] * v[0] + u[1] * v[1] + u[2] * v[2]) / uu;
    let off = [v[0] - s * u[0], v[1] - s * u[1], v[2] - s * u[2]];
    let d = (off[0] * off[0] + off[1] * off[1] + off[2] * off[2]).sqrt();
    if !(0.0..=1.0).contains(&s) {
        return Err(format!(
            "ball centre outside the segment between the hands (s = {s:.3})"
        ));
    }
    if d > radius {
        return Err(format!(
            "ball centre {:.1} mm off the line between the hands (limit {:.1} mm)",
            d * 1e3,
            radius * 1e3
        ));
    }
    Ok(())
}

fn ball_summary(rec: &Recording, carrying: Option<Window>, opt: &Options) -> BallSummary {
    let mut s = BallSummary {
        verdict: "no ball data".into(),
        dropped: None,
        samples: rec.ball.len(),
        start_m: None,
        final_m: None,
        final_error_mm: None,
        final_error_norm_mm: None,
        min_z_m: None,
        carrying_samples_checked: 0,
        not_between_hands_samples: 0,
        below_stand_samples: 0,
        first_violation: None,
    };
    let (Some(first), Some(last)) = (rec.ball.first(), rec.ball.last()) else {
        return s;
    };
    let (p0, p1) = (first.1, last.1);
    let err = [
        (p1[0] - p0[0]) * 1e3,
        (p1[1] - p0[1]) * 1e3,
        (p1[2] - p0[2]) * 1e3,
    ];
    s.start_m = Some(p0);
    s.final_m = Some(p1);
    s.final_error_norm_mm = Some((err[0] * err[0] + err[1] * err[1] + err[2] * err[2]).sqrt());
    s.final_error_mm = Some(err);
    s.min_z_m = rec.ball.iter().map(|b| b.1[2]).reduce(f64::min);
    let max_dt = 1.5 * opt.control_period_s;
    let mut violations: Vec<Violation> = Vec::new();
    for &(t, c) in &rec.ball {
        if c[2] < p0[2] - opt.drop_margin_m {
            s.below_stand_samples += 1;
            violations.push(Violation {
                t_s: t,
                reason: format!(
                    "ball centre at z = {:.3} m, more than {:.3} m below its start {:.3} m",
                    c[2], opt.drop_margin_m, p0[2]
                ),
            });
        }
        if !carrying.is_some_and(|w| w.contains(t)) {
            continue;
        }
        let hand = |arm: &ArmSeries| {
            let i = nearest(&arm.t, t)?;
            ((arm.t[i] - t).abs() <= max_dt).then(|| [arm.y[i][0], arm.y[i][1], arm.y[i][2]])
        };
        let (Some(a), Some(b)) = (hand(&rec.arms[0]), hand(&rec.arms[1])) else {
            continue;
        };
        s.carrying_samples_checked += 1;
        if let Err(reason) = between_hands(c, a, b, opt.ball_radius_m) {
            s.not_between_hands_samples += 1;
            violations.push(Violation { t_s: t, reason });
        }
    }
    s.first_violation = violations
        .into_iter()
        .min_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let dropped = s.first_violation.is_some();
    s.dropped = Some(dropped);
    s.verdict = if dropped { "dropped" } else { "held" }.into();
    s
}

/// Deadline misses (see [`definitions`]).
pub fn deadline_summary(rec: &Recording, control_period_s: f64) -> DeadlineSummary {
    let period_ns = control_period_s * 1e9;
    let mut stamps: Vec<i64> = rec.setpoints.iter().map(|s| s.stamp_ns).collect();
    stamps.sort_unstable();
    stamps.dedup();
    let (mut gap_events, mut missed_periods) = (0, 0);
    let mut max_gap: Option<i64> = None;
    for w in stamps.windows(2) {
        let gap = w[1] - w[0];
        max_gap = Some(max_gap.map_or(gap, |m| m.max(gap)));
        if gap as f64 > 1.5 * period_ns {
            gap_events += 1;
            missed_periods += ((gap as f64 / period_ns).round() as usize).saturating_sub(1);
        }
    }
    // Set points and plant states are both in log order; walk them together.
    let mut stale = 0;
    let mut max_staleness: Option<i64> = None;
    let mut states = rec.plant_states.iter().peekable();
    let mut newest_state: Option<i64> = None;
    for sp in &rec.setpoints {
        while let Some(st) = states.next_if(|st| st.order < sp.order) {
            newest_state = Some(newest_state.map_or(st.stamp_ns, |n| n.max(st.stamp_ns)));
        }
        if let Some(state) = newest_state {
            let age = state - sp.stamp_ns;
            max_staleness = Some(max_staleness.map_or(age, |m| m.max(age)));
            if age as f64 > 0.5 * period_ns {
                stale += 1;
            }
        }
    }
    DeadlineSummary {
        control_period_s,
        setpoints: rec.setpoints.len(),
        plant_states: rec.plant_states.len(),
        gap_events,
        missed_periods,
        stale_setpoints: stale,
        misses: missed_periods + stale,
        max_gap_s: max_gap.map(|g| g as f64 * 1e-9),
        max_staleness_s: max_staleness.map(|a| a as f64 * 1e-9),
    }
}

/// The air drawn over the task (see [`definitions`]).
pub fn air_consumption(rec: &Recording) -> Option<AirConsumption> {
    let a = rec.air_supply?;
    Some(AirConsumption {
        normal_litres: a.consumed_normal_litres,
        mean_flow_normal_litres_per_min: (a.t > 0.0)
            .then(|| a.consumed_normal_litres / (a.t / 60.0)),
        supply_pressure_pa: a.supply_pressure_pa,
    })
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("n/a".into(), |v| format!("{v:.digits$}"))
}

fn paper_checks(s: &Summary) -> Vec<Check> {
    let mut checks = Vec::new();
    // Tracking error: max |e| of x, y, z, both arms, while carrying.
    let mut worst: Option<f64> = None;
    let mut parts = Vec::new();
    for arm in Side::BOTH {
        let c = &s.tracking_error.get(arm).carrying;
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            if let Some(st) = c.get(i) {
                worst = Some(worst.map_or(st.max_abs, |w: f64| w.max(st.max_abs)));
                parts.push(format!("{} {axis} {:.1}", arm.name(), st.max_abs));
            }
        }
    }
    let bound = paper::TRACKING_ERROR_MM * (1.0 + paper::ABOUT);
    checks.push(Check {
        figure: "hand-to-model position error while carrying (Fig. 10)".into(),
        paper: format!("about ±{} mm", paper::TRACKING_ERROR_MM),
        ours: if parts.is_empty() {
            "n/a".into()
        } else {
            format!("max |e| {} mm ({})", fmt_opt(worst, 1), parts.join(", "))
        },
        criterion: format!("max |e_x|, |e_y|, |e_z| of both arms <= {bound:.0} mm"),
        pass: worst.map(|w| w <= bound),
    });

    let (lo, hi) = (
        paper::GRIP_FORCE_N.0 * (1.0 - paper::ABOUT),
        paper::GRIP_FORCE_N.1 * (1.0 + paper::ABOUT),
    );
    let grips: Vec<(Side, Stats)> = Side::BOTH
        .iter()
        .filter_map(|a| s.grip_force_n.get(*a).map(|st| (*a, st)))
        .collect();
    checks.push(Check {
        figure: "grip force along y while carrying (Fig. 11)".into(),
        paper: format!(
            "about {}–{} N",
            paper::GRIP_FORCE_N.0,
            paper::GRIP_FORCE_N.1
        ),
        ours: if grips.is_empty() {
            "n/a".into()
        } else {
            grips
                .iter()
                .map(|(a, st)| {
                    format!(
                        "{} {:.1}–{:.1} N (mean {:.1})",
                        a.name(),
                        st.min,
                        st.max,
                        st.mean
                    )
                })
                .collect::<Vec<_>>()
                .join(", ")
        },
        criterion: format!("min and max of each hand's grip within [{lo:.0}, {hi:.0}] N"),
        pass: (grips.len() == 2).then(|| grips.iter().all(|(_, st)| st.min >= lo && st.max <= hi)),
    });

    let (lo, hi) = (
        paper::LIFT_FORCE_N * (1.0 - paper::LIFT_ABOUT),
        paper::LIFT_FORCE_N * (1.0 + paper::LIFT_ABOUT),
    );
    let lifts: Vec<(Side, Stats)> = Side::BOTH
        .iter()
        .filter_map(|a| s.lift_force_z_n.get(*a).map(|st| (*a, st)))
        .collect();
    checks.push(Check {
        figure: "force along z per hand while lifting (Fig. 11)".into(),
        paper: format!("about {} N", paper::LIFT_FORCE_N),
        ours: if lifts.is_empty() {
            "n/a".into()
        } else {
            lifts
                .iter()
                .map(|(a, st)| format!("{} mean {:.1} N", a.name(), st.mean))
                .collect::<Vec<_>>()
                .join(", ")
        },
        criterion: format!("mean F_z of each hand during LIFT within [{lo:.0}, {hi:.0}] N"),
        pass: (lifts.len() == 2)
            .then(|| lifts.iter().all(|(_, st)| st.mean >= lo && st.mean <= hi)),
    });

    checks.push(Check {
        figure: "ball".into(),
        paper: "no drop".into(),
        ours: s.ball.verdict.clone(),
        criterion: "not dropped (see definitions.drop)".into(),
        pass: s.ball.dropped.map(|d| !d),
    });

    let release = s
        .phases
        .iter()
        .find(|p| p.phase == TaskPhase::RELEASE)
        .map(|p| p.start_s);
    checks.push(Check {
        figure: "release time".into(),
        paper: format!("near {} s", paper::RELEASE_S),
        ours: release.map_or("no RELEASE phase".into(), |t| format!("{t:.1} s")),
        criterion: format!(
            "RELEASE starts within {} ± {} s",
            paper::RELEASE_S,
            paper::TIME_ABOUT_S
        ),
        pass: release.map(|t| (t - paper::RELEASE_S).abs() <= paper::TIME_ABOUT_S),
    });

    checks.push(Check {
        figure: "length of the experiment".into(),
        paper: format!("about {} s", paper::DURATION_S),
        ours: format!("{:.1} s", s.duration_s),
        criterion: format!(
            "last stamp within {} ± {} s",
            paper::DURATION_S,
            paper::TIME_ABOUT_S
        ),
        pass: Some((s.duration_s - paper::DURATION_S).abs() <= paper::TIME_ABOUT_S),
    });
    checks
}

/// Computes the summary of a recording.
pub fn summarize(rec: &Recording, opt: &Options) -> Summary {
    let carrying = carrying_window(rec);
    let lifting: Vec<Window> = rec
        .phases
        .iter()
        .filter(|s| s.phase == TaskPhase::LIFT)
        .map(|s| Window {
            start_s: s.start,
            end_s: s.end,
        })
        .collect();
    let tracking_error = PerArm::from_fn(|arm| {
        let a = &rec.arms[arm.index()];
        ArmTracking {
            whole_run: error_stats(a, None),
            carrying: error_stats(a, carrying),
        }
    });
    let grip_force_n = PerArm::from_fn(|arm| {
        let a = &rec.arms[arm.index()];
        let w = carrying?;
        Stats::of(
            a.t.iter()
                .zip(&a.force)
                .filter(|(t, _)| w.contains(**t))
                .map(|(_, f)| grip_sign(arm) * f[1]),
        )
    });
    let lift_force_z_n = PerArm::from_fn(|arm| {
        let a = &rec.arms[arm.index()];
        Stats::of(
            a.t.iter()
                .zip(&a.force)
                .filter(|(t, _)| lifting.iter().any(|w| w.contains(**t)))
                .map(|(_, f)| f[2]),
        )
    });
    let mut s = Summary {
        definitions: definitions(),
        configuration: None,
        parameters: *opt,
        t0_s: rec.t0,
        duration_s: rec.end_time(),
        message_counts: rec.counts.clone(),
        phases: rec
            .phases
            .iter()
            .map(|p| PhaseTimes {
                phase: p.phase,
                label: p.label.clone(),
                start_s: p.start,
                end_s: p.end,
            })
            .collect(),
        carrying,
        lifting,
        tracking_error,
        grip_force_n,
        lift_force_z_n,
        ball: ball_summary(rec, carrying, opt),
        deadline: deadline_summary(rec, opt.control_period_s),
        clock: clock_summary(rec),
        air_consumption: air_consumption(rec),
        paper_comparison: Vec::new(),
    };
    s.paper_comparison = paper_checks(&s);
    s
}

impl Summary {
    /// The summary as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("the summary serialises")
    }

    /// A human-readable text form.
    pub fn to_text(&self) -> String {
        let mut o = String::new();
        if let Some(c) = &self.configuration {
            let text = |key: &str| match &c[key] {
                serde_json::Value::String(s) => s.clone(),
                serde_json::Value::Null => "?".to_string(),
                other => other.to_string(),
            };
            let structure = match text("structure").as_str() {
                "paper" => "the paper's (every addition of ours off)".to_string(),
                "pneumarm" => "pneumarm's (with its additions to the paper)".to_string(),
                other => other.to_string(),
            };
            let _ = writeln!(
                o,
                "configuration: structure {structure}; plant parameters {}",
                text("plant_params")
            );
        }
        let _ = writeln!(o, "run: {:.2} s (t0 = {:.3} s)", self.duration_s, self.t0_s);
        let _ = writeln!(o, "phases:");
        for p in &self.phases {
            let _ = writeln!(
                o,
                "  {:<10} {:8.2} .. {:8.2} s",
                p.label, p.start_s, p.end_s
            );
        }
        match self.carrying {
            Some(w) => {
                let _ = writeln!(o, "carrying: {:.2} .. {:.2} s", w.start_s, w.end_s);
            }
            None => {
                let _ = writeln!(o, "carrying: none");
            }
        }
        let names = ["x mm", "y mm", "z mm", "rx mrad", "ry mrad", "rz mrad"];
        let _ = writeln!(o, "tracking error e = y - y_m (max |e| / rms):");
        for arm in Side::BOTH {
            let t = self.tracking_error.get(arm);
            for (label, c) in [("whole run", &t.whole_run), ("carrying", &t.carrying)] {
                let _ = write!(o, "  {:<5} {:<9}", arm.name(), label);
                for (i, n) in names.iter().enumerate() {
                    let v = c.get(i);
                    let _ = write!(
                        o,
                        "  {n} {}/{}",
                        fmt_opt(v.map(|s| s.max_abs), 1),
                        fmt_opt(v.map(|s| s.rms), 1)
                    );
                }
                let _ = writeln!(o);
            }
        }
        for (title, v) in [
            ("grip force while carrying, N", &self.grip_force_n),
            ("lift force z during LIFT, N", &self.lift_force_z_n),
        ] {
            let _ = writeln!(o, "{title} (min / mean / max):");
            for arm in Side::BOTH {
                let st = v.get(arm);
                let _ = writeln!(
                    o,
                    "  {:<5} {} / {} / {}",
                    arm.name(),
                    fmt_opt(st.map(|s| s.min), 1),
                    fmt_opt(st.map(|s| s.mean), 1),
                    fmt_opt(st.map(|s| s.max), 1)
                );
            }
        }
        let b = &self.ball;
        let _ = writeln!(
            o,
            "ball: {} (final error {} mm{})",
            b.verdict,
            fmt_opt(b.final_error_norm_mm, 1),
            b.first_violation
                .as_ref()
                .map_or(String::new(), |v| format!(
                    "; first at {:.2} s: {}",
                    v.t_s, v.reason
                ))
        );
        let d = &self.deadline;
        let _ = writeln!(
            o,
            "deadline misses: {} ({} missed periods in {} gaps, {} stale set points; {} set points)",
            d.misses, d.missed_periods, d.gap_events, d.stale_setpoints, d.setpoints
        );
        let c = &self.clock;
        let _ = match c.first_jump {
            Some([from, to]) => writeln!(
                o,
                "clock: JUMPED ({} steps back, {} forward by more than {CLOCK_JUMP_S} s; first \
                 from {from:.3} s to {to:.3} s)",
                c.backwards, c.jumps_forward
            ),
            None => writeln!(o, "clock: steady ({} /clock messages)", c.messages),
        };
        let _ = match &self.air_consumption {
            Some(a) => writeln!(
                o,
                "air drawn from the supply: {:.1} normal litres (mean {} Nl/min)",
                a.normal_litres,
                fmt_opt(a.mean_flow_normal_litres_per_min, 1)
            ),
            None => writeln!(
                o,
                "air drawn from the supply: n/a (no /air_supply in the bag)"
            ),
        };
        let _ = writeln!(o, "paper vs ours:");
        for c in &self.paper_comparison {
            let verdict = match c.pass {
                Some(true) => "PASS",
                Some(false) => "FAIL",
                None => "n/a ",
            };
            let _ = writeln!(
                o,
                "  [{verdict}] {}: paper {}, ours {} ({})",
                c.figure, c.paper, c.ours, c.criterion
            );
        }
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(clock_s: &[f64]) -> Recording {
        Recording {
            clock_ns: clock_s.iter().map(|s| (s * 1e9).round() as i64).collect(),
            ..Recording::default()
        }
    }

    #[test]
    fn a_steady_clock_has_no_jump_and_a_foreign_writer_makes_two() {
        let steady: Vec<f64> = (0..500).map(|k| k as f64 * 0.01).collect();
        let c = clock_summary(&rec(&steady));
        assert_eq!((c.messages, c.jumped, c.first_jump), (500, false, None));
        // A late message is no jump: 0.9 s of simulated time between two samples.
        assert!(!clock_summary(&rec(&[1.0, 1.01, 1.91, 1.92])).jumped);
        // A second writer's 1000 s between the plant's samples: forward, then back.
        let c = clock_summary(&rec(&[1.0, 1.01, 1000.0, 1.02, 1.03]));
        assert_eq!((c.jumps_forward, c.backwards), (1, 1));
        assert_eq!(c.first_jump, Some([1.01, 1000.0]));
        assert!(c.jumped);
    }
}
