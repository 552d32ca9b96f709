//! The pressure-driver bridge, a pure core: pressure commands ΔPc, one per twin cylinder, to
//! chamber set points by eq. (13) — P1 = P0 − ΔPc, P2 = P0 + ΔPc — kept within the valves'
//! range [atmosphere, supply] and rate, and sent through a [`ValveBackend`]: the simulated
//! plant over DDS now, the real valve boards later.
//!
//! **Bad commands** (wrong length, NaN, infinite, |ΔPc| > `max_delta_p_pa`) are refused whole
//! and counted; the last valid set points stay.
//!
//! **Watchdog, the safe behaviour.** While valid commands arrive, the bridge follows them.
//! When none has arrived for `hold_timeout_s` (a few control periods: a late or lost message),
//! it holds the last set points, so a short gap moves nothing. When none has arrived for
//! `vent_timeout_s` (a controller is gone), it ramps every chamber to P0 at
//! `vent_rate_pa_per_s`: each twin cylinder becomes balanced and exerts no torque, so nothing
//! drives the arm any more; it settles against friction and its stops. A valid command
//! resumes normal operation from where the set points are (rate-limited, no jump).
//!
//! **Before the first command** (since the bridge started, or was released from a stop) no
//! controller has gone: none has come yet. The bridge holds its starting set points, the
//! pressures measured then, which are those the arm stands still with, and does not vent:
//! venting would let the arm sink from where it stands before anything has commanded it (a
//! robot whose control computer is slow to connect would move by itself). Over a lossy link
//! discovery took 6 s; venting after 2 s let both arms sink onto the ball on its stand, and
//! the loop then started from there (a CI run of `tests/two_hosts.rs`).
//!
//! **The link**, supervised. Commands that arrive, but not every period (a lossy network
//! between the control computer and the valves), are worse than none: each period without a
//! fresh command applies one a period old or more, and the joint loops' margin for delay is
//! small (a constant 20 ms drops the ball, `nodes/control_stack/tests/ball_in_process.rs`).
//! While active, the bridge counts the updates that had no new command; when more than
//! `link_max_missing_fraction` of those within the last `link_window_s` had none, it stops
//! for good, [`Mode::LinkLost`]: it ramps every chamber to P0 as the emergency stop does and
//! ignores commands, latched until [`PressureBridge::release`]. Not a hold: pressures held
//! are forces held, and those of a loop that has begun to oscillate drive the arm away from
//! where it stood (a hold of minutes is no stop for a pneumatic arm under pressure control);
//! balanced cylinders exert none. Periods the watchdog
//! holds or vents are the watchdog's (a controller gone, not a lossy link) and are not
//! counted; venting empties the window, so a controller that takes over later starts afresh.
//!
//! **Emergency stop**, latching: [`PressureBridge::emergency_stop`] puts the bridge in
//! [`Mode::Stopped`], which ramps every chamber to P0 exactly as venting does, whatever the
//! watchdog says, and ignores commands (counted, not refused as bad). Only
//! [`PressureBridge::release`] leaves it, with the pressures measured then as the new start,
//! as at start-up: taking over again is bumpless even if the valves did not follow the ramp.
#![warn(missing_docs)]

use pneumarm_param::{check_above, check_below, declare, Range};
use serde::Deserialize;

pub use pneumarm_param::CheckError;

/// Twin cylinders of both arms (7 per arm) and their chambers (two per twin cylinder: P1,
/// P2), in plant order.
pub use pneumarm_description::{CHAMBERS, CYLINDERS};

/// The shipped parameter file, `params/pressure_bridge.yaml`.
pub const DEFAULT_YAML: &str = include_str!("../../../params/pressure_bridge.yaml");

declare! {
    /// Parameters (absolute pressures in Pa, times in s), declared once: their ranges,
    /// read-only flags and descriptions are those the node's `describe_parameters` gives and
    /// docs/PARAMETERS.md lists. The defaults are those of `params/pressure_bridge.yaml` (a test
    /// checks the two agree).
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct BridgeParams {
        /// Atmospheric pressure, absolute: the lowest set point.
        atmosphere_pa: f64 = 101325.0, "Pa", Range::positive(), read_only;
        /// The supply pressure, absolute (the supply regulator's setting; the plant's shop
        /// air): the highest set point, above it a set point is clamped. Must exceed
        /// `atmosphere_pa`.
        supply_pa: f64 = 801325.0, "Pa", Range::positive(), read_only;
        /// P0, both chambers' pressure at ΔPc = 0 (eq. 13). Between `atmosphere_pa` and
        /// `supply_pa`.
        p0_pa: f64 = 493325.0, "Pa", Range::positive(), read_only;
        /// A command beyond ±max_delta_p_pa is refused whole (a controller fault), not
        /// clamped.
        max_delta_p_pa: f64 = 400000.0, "Pa", Range::positive(), read_only;
        /// How fast a chamber's set point may move.
        rate_limit_pa_per_s: f64 = 4.0e6, "Pa/s", Range::positive(), read_only;
        /// Watchdog: no valid command for this long, the last set points are held.
        hold_timeout_s: f64 = 0.05, "s", Range::positive(), read_only;
        /// Watchdog: no valid command for this long, every chamber ramps to P0 (no torque).
        /// Must exceed `hold_timeout_s`.
        vent_timeout_s: f64 = 2.0, "s", Range::positive(), read_only;
        /// The rate of that ramp (and of the emergency stop's).
        vent_rate_pa_per_s: f64 = 2.0e5, "Pa/s", Range::positive(), read_only;
        /// The link, supervised: the window over which updates without a new command are
        /// counted (while active). Must exceed `hold_timeout_s`.
        link_window_s: f64 = 1.0, "s", Range::positive(), read_only;
        /// More than this share of the updates within `link_window_s` without a new
        /// command stops the bridge for good (LINK_LOST: vent to P0 as the emergency stop
        /// does, commands ignored until released).
        link_max_missing_fraction: f64 = 0.15, "", Range::open_closed(0.0, 1.0), read_only;
    }
}

declare! {
    /// The `pressure_bridge` node's own parameters (the node's, not the core's: where set
    /// points go, the real-time period), declared as the core's are. A missing one takes its
    /// declared default.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields, default)]
    pub struct NodeParams {
        /// Where set points go: `dds` (/pressure_setpoints, the simulated plant).
        backend: String = "dds", "", Range::OneOf(BACKENDS), read_only;
        /// Real time: the update period of the node's clock (/clock under use_sim_time).
        control_period_s: f64 = 0.01, "s", Range::open_closed(0.0, 1.0), read_only;
    }
}

impl Default for NodeParams {
    fn default() -> Self {
        Self::declared_defaults()
    }
}

/// The valve backends known, as the `backend` parameter spells them.
pub const BACKENDS: &[&str] = &["dds"];

/// Errors from the parameters.
#[derive(Debug, thiserror::Error)]
pub enum ParamError {
    /// Not the expected keys and types.
    #[error("pressure bridge parameters: {0}")]
    Yaml(#[from] serde_norway::Error),
    /// A value out of its declared range, or inconsistent with another: the parameter's name
    /// and the values involved.
    #[error("pressure bridge parameter {0}")]
    Invalid(#[from] CheckError),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(rename = "/**")]
    all: Section,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Section {
    #[serde(rename = "ros__parameters")]
    params: BridgeParams,
}

impl BridgeParams {
    /// From a ROS 2 parameter file with a `/**` section.
    pub fn from_yaml(yaml: &str) -> Result<Self, ParamError> {
        let f: File = serde_norway::from_str(yaml)?;
        Ok(f.all.params.validated()?)
    }

    /// The shipped parameters.
    pub fn shipped() -> Self {
        Self::from_yaml(DEFAULT_YAML)
            .expect("params/pressure_bridge.yaml is valid (a test checks it)")
    }

    /// Checks each value against its declared range, then their order: atmosphere < P0 <
    /// supply, hold timeout < vent timeout, hold timeout < link window.
    pub fn validated(self) -> Result<Self, CheckError> {
        self.check_ranges()?;
        check_above(
            "supply_pa",
            self.supply_pa,
            "atmosphere_pa",
            self.atmosphere_pa,
        )?;
        check_above("p0_pa", self.p0_pa, "atmosphere_pa", self.atmosphere_pa)?;
        check_below("p0_pa", self.p0_pa, "supply_pa", self.supply_pa)?;
        check_above(
            "vent_timeout_s",
            self.vent_timeout_s,
            "hold_timeout_s",
            self.hold_timeout_s,
        )?;
        check_above(
            "link_window_s",
            self.link_window_s,
            "hold_timeout_s",
            self.hold_timeout_s,
        )?;
        Ok(self)
    }
}

/// Why a command was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CommandError {
    /// Not one value per twin cylinder.
    #[error("expected {CYLINDERS} pressure commands, got {0}")]
    WrongLength(usize),
    /// NaN or infinite.
    #[error("command {0} is not finite")]
    NotFinite(usize),
    /// The emergency stop is on: commands are ignored until it is released.
    #[error("emergency stop: commands are ignored until it is released")]
    Stopped,
    /// The bridge stopped for a lost link.
    #[error("stopped for a lost link: commands are ignored until it is released")]
    LinkLost,
    /// Beyond ±max_delta_p_pa.
    #[error("command {index} = {value} Pa is beyond ±{max} Pa")]
    OutOfRange {
        /// Cylinder.
        index: usize,
        /// Value.
        value: f64,
        /// The limit.
        max: f64,
    },
}

/// Where set points go.
pub trait ValveBackend {
    /// Sends one set of chamber set points (absolute Pa, chamber order P1, P2 per cylinder)
    /// for time `time_s`.
    fn send(&mut self, setpoints: &[f64; CHAMBERS], time_s: f64) -> Result<(), String>;
}

/// A backend that keeps what it was sent (tests, dry runs).
#[derive(Debug, Clone, Default)]
pub struct RecordingBackend {
    /// (time, set points) in order.
    pub sent: Vec<(f64, [f64; CHAMBERS])>,
}

impl ValveBackend for RecordingBackend {
    fn send(&mut self, setpoints: &[f64; CHAMBERS], time_s: f64) -> Result<(), String> {
        self.sent.push((time_s, *setpoints));
        Ok(())
    }
}

/// The bridge's mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Following commands.
    Active,
    /// No command for `hold_timeout_s`: holding the last set points (before the first
    /// command, the starting ones, for as long as none comes).
    Holding,
    /// No command for `vent_timeout_s`: ramping to P0.
    Venting,
    /// Emergency stop (latched until released): ramping to P0 as when venting, commands
    /// ignored.
    Stopped,
    /// The link lost too many commands (latched until released): ramping to P0 as when
    /// venting, commands ignored.
    LinkLost,
}

/// Counts for reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BridgeCounters {
    /// Commands accepted.
    pub accepted: u64,
    /// Commands refused.
    pub rejected: u64,
    /// Times the watchdog started holding.
    pub holds: u64,
    /// Times it started venting.
    pub vents: u64,
    /// Backend send failures.
    pub backend_errors: u64,
    /// Emergency stops taken (a repeated stop while stopped is not counted again).
    pub stops: u64,
    /// Commands ignored because the emergency stop was on or the link was lost.
    pub ignored_while_stopped: u64,
    /// Stops for a lost link.
    pub link_stops: u64,
}

/// The newest window of the link supervision: whether each active update had a new command,
/// over the last `link_window_s` of active time (updates while the watchdog holds or vents
/// are not in it).
#[derive(Debug, Clone, Default)]
struct LinkWindow {
    /// (the update's dt, it had no new command), oldest first.
    updates: std::collections::VecDeque<(f64, bool)>,
    span_s: f64,
    missing: usize,
}

impl LinkWindow {
    /// Adds an update of `dt`; the fraction without a new command once the window spans
    /// `window_s`.
    fn push(&mut self, dt: f64, missing: bool, window_s: f64) -> Option<f64> {
        self.updates.push_back((dt, missing));
        self.span_s += dt;
        self.missing += usize::from(missing);
        while let Some(&(d, m)) = self.updates.front() {
            if self.span_s - d < window_s - 1e-9 {
                break;
            }
            self.updates.pop_front();
            self.span_s -= d;
            self.missing -= usize::from(m);
        }
        (self.span_s >= window_s - 1e-9).then(|| self.missing as f64 / self.updates.len() as f64)
    }

    fn clear(&mut self) {
        self.updates.clear();
        self.span_s = 0.0;
        self.missing = 0;
    }
}

/// The bridge core.
#[derive(Debug, Clone)]
pub struct PressureBridge {
    params: BridgeParams,
    target: [f64; CHAMBERS],
    setpoint: [f64; CHAMBERS],
    last_command_s: Option<f64>,
    /// A command was accepted since the start or the last release: only then may the
    /// watchdog vent.
    commanded: bool,
    mode: Mode,
    counters: BridgeCounters,
    /// A command was accepted since the last update.
    fresh: bool,
    link: LinkWindow,
    /// The missing fraction that stopped the bridge for a lost link.
    link_lost_fraction: Option<f64>,
}

impl PressureBridge {
    /// A bridge whose set points start at `initial` (e.g. the pressures measured at start, so
    /// that taking over is bumpless), clamped into range.
    pub fn new(params: BridgeParams, initial: &[f64; CHAMBERS]) -> Self {
        let (lo, hi) = (params.atmosphere_pa, params.supply_pa);
        let start = initial.map(|p| {
            if p.is_finite() {
                p.clamp(lo, hi)
            } else {
                params.p0_pa
            }
        });
        PressureBridge {
            target: start,
            setpoint: start,
            last_command_s: None,
            commanded: false,
            mode: Mode::Active,
            counters: BridgeCounters::default(),
            fresh: false,
            link: LinkWindow::default(),
            link_lost_fraction: None,
            params,
        }
    }

    /// A new command ΔPc per twin cylinder at time `time_s`: refused whole if bad, ignored
    /// (and counted as such) while the emergency stop is on.
    pub fn command(&mut self, delta_p: &[f64], time_s: f64) -> Result<(), CommandError> {
        if self.mode == Mode::Stopped {
            self.counters.ignored_while_stopped += 1;
            return Err(CommandError::Stopped);
        }
        if self.mode == Mode::LinkLost {
            self.counters.ignored_while_stopped += 1;
            return Err(CommandError::LinkLost);
        }
        let refuse = |this: &mut Self, e| {
            this.counters.rejected += 1;
            Err(e)
        };
        if delta_p.len() != CYLINDERS {
            return refuse(self, CommandError::WrongLength(delta_p.len()));
        }
        if let Some(i) = delta_p.iter().position(|v| !v.is_finite()) {
            return refuse(self, CommandError::NotFinite(i));
        }
        let max = self.params.max_delta_p_pa;
        if let Some(i) = delta_p.iter().position(|v| v.abs() > max) {
            return refuse(
                self,
                CommandError::OutOfRange {
                    index: i,
                    value: delta_p[i],
                    max,
                },
            );
        }
        let (lo, hi, p0) = (
            self.params.atmosphere_pa,
            self.params.supply_pa,
            self.params.p0_pa,
        );
        for (c, d) in delta_p.iter().enumerate() {
            let (p1, p2) = pneumarm_description::chamber_pressures_of(p0, *d);
            self.target[2 * c] = p1.clamp(lo, hi);
            self.target[2 * c + 1] = p2.clamp(lo, hi);
        }
        self.last_command_s = Some(time_s);
        self.commanded = true;
        self.mode = Mode::Active;
        self.fresh = true;
        self.counters.accepted += 1;
        Ok(())
    }

    /// Takes the emergency stop: from the next update the set points ramp to P0 as when
    /// venting, and commands are ignored until [`release`](Self::release). Latching: a
    /// second stop changes nothing.
    pub fn emergency_stop(&mut self) {
        if self.mode != Mode::Stopped {
            self.link_lost_fraction = None;
            self.mode = Mode::Stopped;
            self.counters.stops += 1;
        }
    }

    /// Releases the emergency stop or the stop for a lost link: the set points restart from `measured` (the chamber
    /// pressures now, clamped into range; a non-finite one from P0), as [`new`](Self::new)
    /// does, and the bridge is active again with its watchdog restarted, so commands are
    /// followed from there, rate-limited. Does nothing unless stopped.
    pub fn release(&mut self, measured: &[f64; CHAMBERS]) {
        if !matches!(self.mode, Mode::Stopped | Mode::LinkLost) {
            return;
        }
        let (lo, hi, p0) = (
            self.params.atmosphere_pa,
            self.params.supply_pa,
            self.params.p0_pa,
        );
        let start = measured.map(|p| if p.is_finite() { p.clamp(lo, hi) } else { p0 });
        self.setpoint = start;
        self.target = start;
        self.last_command_s = None;
        self.commanded = false;
        self.mode = Mode::Active;
        self.fresh = false;
        self.link.clear();
        self.link_lost_fraction = None;
    }

    /// Whether the emergency stop is on.
    pub fn stopped(&self) -> bool {
        self.mode == Mode::Stopped
    }

    /// The fraction of updates without a new command that stopped the bridge for a lost
    /// link, while it is stopped so.
    pub fn link_lost_fraction(&self) -> Option<f64> {
        self.link_lost_fraction
    }

    /// Advances the set points by `dt` at time `time_s` (watchdog, rate limit) and sends them.
    pub fn update(
        &mut self,
        time_s: f64,
        dt: f64,
        backend: &mut dyn ValveBackend,
    ) -> [f64; CHAMBERS] {
        // The watchdog runs from the first update: a bridge that has had no command yet holds
        // its starting set points, and never vents before its first command.
        let dt = if dt.is_finite() { dt.max(0.0) } else { 0.0 };
        let since = time_s - *self.last_command_s.get_or_insert(time_s);
        let fresh = std::mem::take(&mut self.fresh);
        let mode = if matches!(self.mode, Mode::Stopped | Mode::LinkLost) {
            self.mode
        } else if since > self.params.vent_timeout_s && self.commanded {
            Mode::Venting
        } else if since > self.params.hold_timeout_s {
            Mode::Holding
        } else {
            Mode::Active
        };
        let mode = match mode {
            Mode::Active => {
                let p = &self.params;
                match self.link.push(dt, !fresh, p.link_window_s) {
                    Some(f) if f > p.link_max_missing_fraction => {
                        self.link_lost_fraction = Some(f);
                        self.counters.link_stops += 1;
                        Mode::LinkLost
                    }
                    _ => Mode::Active,
                }
            }
            Mode::Venting => {
                self.link.clear();
                mode
            }
            other => other,
        };
        if mode != self.mode {
            match mode {
                Mode::Holding => self.counters.holds += 1,
                Mode::Venting => self.counters.vents += 1,
                Mode::Active | Mode::Stopped | Mode::LinkLost => {}
            }
            self.mode = mode;
        }
        let (goal, rate) = match self.mode {
            Mode::Active => (self.target, self.params.rate_limit_pa_per_s),
            Mode::Holding => (self.setpoint, self.params.rate_limit_pa_per_s),
            Mode::Venting | Mode::Stopped | Mode::LinkLost => (
                [self.params.p0_pa; CHAMBERS],
                self.params.vent_rate_pa_per_s,
            ),
        };
        let step = rate * dt;
        for (s, g) in self.setpoint.iter_mut().zip(goal) {
            *s += (g - *s).clamp(-step, step);
        }
        if self.mode != Mode::Active {
            self.target = self.setpoint;
        }
        if backend.send(&self.setpoint, time_s).is_err() {
            self.counters.backend_errors += 1;
        }
        self.setpoint
    }

    /// Whether a command was accepted since the start or the last release (the watchdog vents
    /// only then).
    pub fn commanded(&self) -> bool {
        self.commanded
    }

    /// The mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The set points last sent.
    pub fn setpoints(&self) -> &[f64; CHAMBERS] {
        &self.setpoint
    }

    /// Counters.
    pub fn counters(&self) -> BridgeCounters {
        self.counters
    }

    /// The parameters.
    pub fn params(&self) -> &BridgeParams {
        &self.params
    }
}
