//! The pressure_bridge node's loop without its transport: commands, chamber pressures and
//! emergency stops in; the core's updates, its set points through a [`Backend`] and its state
//! out. The node binary (src/bin/pressure_bridge.rs) feeds it from DDS with a DDS backend; a
//! replay test feeds it a recorded bag's inputs with a backend that keeps the messages.
//!
//! A command may come in parts from several SAC processes, merged by cylinder name. The
//! first good chamber pressures give the initial set points (a bumpless start); nothing goes
//! out before them.
//!
//! Lock-step ([`Loop::buffer`], [`Loop::take_complete`]): once commands for all 14 cylinders
//! stamped t_k have arrived, the core takes them, updates at t_k, and the set points and
//! state go out stamped t_k; stale, future and incomplete stamps are refused and counted by
//! the rule of `pneumarm_node::sync` (a command refused for its content is counted by that
//! first).
//!
//! Real time ([`Loop::keep_newest`], [`Loop::poll`]): as soon as every cylinder's command for
//! one new stamp has come, the core takes it and updates at once (the loop's delay is then
//! the transport's, not up to a period of this node's own tick); 1.5 control_period_s
//! without that (then every period), the newest command (every cylinder heard from within
//! the core's hold_timeout_s) goes to the core if a part of it is new, and the core updates;
//! when commands stop, its watchdog holds, then vents to P0. The watchdog runs on the wall
//! clock, whatever `/clock` does (a frozen plant stops both `/clock` and the commands); the
//! rate limit runs on the set points' stamps (the plant's seconds).
//!
//! Emergency stop: true latches the core's stop (set points ramp to P0 as when venting,
//! state STOPPED, commands ignored); false releases it with the next good chamber pressures
//! as the new start (bumpless). A stop that comes before the bridge has started is applied
//! as soon as it starts. In lock-step the bridge keeps answering every complete stamp with
//! the ramp's set points, so the plant goes on advancing and a stopped run still finishes.

pub mod config;
pub mod convert;

use config::Config;
use convert::CylinderMap;
use pneumarm_bridge::{
    BridgeCounters, CommandError, Mode, PressureBridge, ValveBackend, CHAMBERS, CYLINDERS,
};
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::{BridgeState, ChamberPressures, PressureCommand};
use pneumarm_node::diagnostics::Rejections;
use pneumarm_node::sync::{is_future, stamp_key, stamp_time, ExactTime, Refused, Stamp};
use pneumarm_node::time::{secs_from_time, time_from_secs};

/// A command stamped more than this after the node's clock is refused as from the future, s.
const MAX_AHEAD_S: f64 = 1.0;

/// Lock-step: at most this many incomplete stamps wait; older ones are dropped.
const MAX_PENDING: usize = 200;

/// The two command topics, by arm.
pub const COMMAND_TOPICS: [&str; 2] = ["left_arm/pressure_command", "right_arm/pressure_command"];

/// Where the set points go: the core's valve backend, told the stamp of the next send.
pub trait Backend: ValveBackend {
    /// Stamps the next send with `t` exactly.
    fn stamp_next(&mut self, t: &Time);
}

/// A backend that keeps the set-point messages it would publish (replay, dry runs): the same
/// messages as the DDS backend's.
#[derive(Debug, Default)]
pub struct MessageBackend {
    /// The messages, in order.
    pub sent: Vec<ChamberPressures>,
    stamp: Option<Time>,
}

impl ValveBackend for MessageBackend {
    fn send(&mut self, setpoints: &[f64; CHAMBERS], time_s: f64) -> Result<(), String> {
        let stamp = self.stamp.take().unwrap_or_else(|| time_from_secs(time_s));
        self.sent.push(convert::setpoints(
            &stamp,
            &pneumarm_description::chamber_names(),
            setpoints,
        ));
        Ok(())
    }
}

impl Backend for MessageBackend {
    fn stamp_next(&mut self, t: &Time) {
        self.stamp = Some(t.clone());
    }
}

/// One input message.
#[derive(Debug, Clone)]
pub enum Input {
    /// A pressure command on the topic of arm 0 (left) or 1 (right).
    Command(usize, PressureCommand),
    /// `/chamber_pressures`, measured.
    Pressures(ChamberPressures),
    /// `/emergency_stop`: true stops.
    EmergencyStop(bool),
}

/// What the loop itself refused or dropped, for the report.
#[derive(Debug, Default)]
pub struct Counts {
    /// Command messages refused before the core (names, lengths).
    pub rejected_messages: u64,
    /// Chamber-pressure messages refused as the start.
    pub rejected_pressures: u64,
    /// Real time: parts stamped before the newest of their cylinder (lock-step: the
    /// synchroniser's counts).
    pub stale_stamps: u64,
    /// Real time: commands stamped more than MAX_AHEAD_S after the node's clock.
    pub future_stamps: u64,
    /// Updates published.
    pub updates: u64,
}

/// Lock-step: the parts of one stamp merged so far, by cylinder.
type Slot = [Option<f64>; CYLINDERS];

/// A command's parts, checked: its arm, its stamp, (cylinder index, ΔPc) each.
type Parts = (usize, Stamp, Vec<(usize, f64)>);

/// Real time: what the loop remembers between polls.
#[derive(Debug)]
struct RealTime {
    /// Per cylinder: the newest ΔPc, its stamp and when it came (wall clock, s).
    newest: [Option<(f64, Stamp, f64)>; CYLINDERS],
    /// The newest stamp whose command went to the core.
    commanded: Option<Stamp>,
    /// When the last update was (wall clock, s).
    last_update: Option<f64>,
    /// The stamp of the last update, s: the rate limit's dt is the time between the stamps
    /// of the set points (the plant's seconds); the watchdog's is the wall clock.
    last_stamp: Option<f64>,
    /// The tick after a forwarded command waits half a period more, so that a command a
    /// little late does not meet a tick just before it (two updates in one period).
    tick_after: f64,
}

/// The loop: the bridge core (once started), its backend, the checks of its inputs, the
/// synchroniser and the counts.
pub struct Loop<B> {
    cfg: Config,
    backend: B,
    map: CylinderMap,
    chambers: Vec<String>,
    bridge: Option<PressureBridge>,
    counts: Counts,
    rejections: Rejections,
    /// The last emergency stop heard: true = stop.
    stop_requested: bool,
    /// Released while stopped: the next good chamber pressures restart the core.
    release_pending: bool,
    /// The mode of the last update, for the log.
    last_mode: Option<Mode>,
    /// Lock-step: the commands by stamp.
    sync: ExactTime<Slot>,
    /// Lock-step: the stamp of the last update, s.
    last_t: Option<f64>,
    rt: RealTime,
}

impl<B: Backend> Loop<B> {
    /// The loop of `cfg`, its set points through `backend`.
    pub fn new(cfg: Config, backend: B) -> Loop<B> {
        Loop {
            rt: RealTime {
                newest: [None; CYLINDERS],
                commanded: None,
                last_update: None,
                last_stamp: None,
                tick_after: cfg.shell.control_period_s,
            },
            cfg,
            backend,
            map: CylinderMap::new(),
            chambers: pneumarm_description::chamber_names().to_vec(),
            bridge: None,
            counts: Counts::default(),
            rejections: Rejections::new(),
            stop_requested: false,
            release_pending: false,
            last_mode: None,
            sync: ExactTime::new(MAX_PENDING, MAX_AHEAD_S),
            last_t: None,
        }
    }

    /// The backend.
    pub fn backend(&self) -> &B {
        &self.backend
    }

    /// The loop's own counts.
    pub fn counts(&self) -> &Counts {
        &self.counts
    }

    /// The core's counts (zero before it started).
    pub fn core_counts(&self) -> BridgeCounters {
        self.bridge
            .as_ref()
            .map(|b| b.counters())
            .unwrap_or_default()
    }

    /// The core's mode, None before it started.
    pub fn mode(&self) -> Option<Mode> {
        self.bridge.as_ref().map(|b| b.mode())
    }

    /// The synchroniser (lock-step).
    pub fn sync(&self) -> &ExactTime<Slot> {
        &self.sync
    }

    /// The rejected inputs, by input and reason.
    pub fn rejections(&self) -> &Rejections {
        &self.rejections
    }

    /// An emergency stop or chamber pressures (the start, or the restart after a release),
    /// at once; a command's parts, checked (their stamp is the caller's to judge).
    fn take(&mut self, msg: &Input) -> Option<Parts> {
        match msg {
            Input::EmergencyStop(stop) => self.emergency_stop(*stop),
            Input::Pressures(m) => self.start(m),
            Input::Command(arm, m) => match self.map.parts(m, *arm, self.cfg.bridge.max_delta_p_pa)
            {
                Ok(parts) => return Some((*arm, stamp_key(&m.header.stamp), parts)),
                Err((kind, e)) => {
                    self.counts.rejected_messages += 1;
                    self.rejections.reject(COMMAND_TOPICS[*arm], kind, &e);
                }
            },
        }
        None
    }

    /// The first good chamber pressures start the bridge; after a release asked for while
    /// stopped, the next good ones restart it.
    fn start(&mut self, msg: &ChamberPressures) {
        let restart = self.release_pending && self.bridge.is_some();
        if self.bridge.is_some() && !restart {
            return;
        }
        match convert::initial_pressures(&self.chambers, msg) {
            Ok(p) => {
                let stamp = secs_from_time(&msg.header.stamp);
                if let Some(bridge) = self.bridge.as_mut() {
                    log::warn!(
                        "emergency stop released: set points restart from the chamber \
                         pressures stamped {stamp:.6} s"
                    );
                    bridge.release(&p);
                    self.release_pending = false;
                } else {
                    log::info!(
                        "initial set points from the chamber pressures stamped {stamp:.6} s"
                    );
                    let mut bridge = PressureBridge::new(self.cfg.bridge.clone(), &p);
                    if self.stop_requested {
                        log::warn!("emergency stop on from the start");
                        bridge.emergency_stop();
                    }
                    self.bridge = Some(bridge);
                }
            }
            Err(e) => {
                self.counts.rejected_pressures += 1;
                if self.counts.rejected_pressures == 1 {
                    log::warn!("rejected: {e} (further ones are counted)");
                }
            }
        }
    }

    /// True stops the core (latched), false asks for a release from the next good chamber
    /// pressures.
    fn emergency_stop(&mut self, stop: bool) {
        self.stop_requested = stop;
        let Some(bridge) = self.bridge.as_mut() else {
            return;
        };
        if stop {
            self.release_pending = false;
            if !bridge.stopped() {
                log::warn!("emergency stop: venting to P0, commands ignored until released");
            }
            bridge.emergency_stop();
        } else if matches!(bridge.mode(), Mode::Stopped | Mode::LinkLost) && !self.release_pending {
            log::warn!("release asked: waiting for the chamber pressures");
            self.release_pending = true;
        }
    }

    /// Logs a command refused for its stamp `t` (`why`; counted where it was refused).
    fn refused(&mut self, arm: usize, why: &str, t: Stamp, now: Option<Stamp>) {
        let secs = |k: Stamp| secs_from_time(&stamp_time(k));
        self.rejections.warn(
            COMMAND_TOPICS[arm],
            why,
            &format!(
                "stamped {:.6} s, clock {:.6} s",
                secs(t),
                now.map_or(0.0, secs)
            ),
        );
    }

    /// Lock-step: takes an input; `now` is the node's clock (None before it has a time).
    pub fn buffer(&mut self, msg: &Input, now: Option<Stamp>) {
        let Some((arm, k, parts)) = self.take(msg) else {
            return;
        };
        match self.sync.slot(k, now) {
            Ok(slot) => parts.iter().for_each(|&(i, v)| slot[i] = Some(v)),
            Err(why) => self.refused(arm, why.name(), k, now),
        }
    }

    /// Lock-step: an update for each complete stamp, oldest first; the states.
    pub fn take_complete(&mut self) -> Vec<BridgeState> {
        let period = self.cfg.shell.control_period_s;
        let mut out = Vec::new();
        while self.bridge.is_some() {
            let Some((k, values)) = self.sync.take_complete(|s| s.iter().all(Option::is_some))
            else {
                break;
            };
            let stamp = stamp_time(k);
            let t = secs_from_time(&stamp);
            let dt = match self.last_t {
                Some(lt) if t > lt => t - lt,
                _ => period,
            };
            let command = values.map(|v| v.expect("complete"));
            out.extend(self.update(Some((&command, t)), &stamp, t, dt));
            self.last_t = Some(t);
        }
        out
    }

    /// Real time: takes an input at `wall_s` (the wall clock since the start, s); `clock` is
    /// the node's clock, for the future-stamp check.
    pub fn keep_newest(&mut self, msg: &Input, clock: Option<Stamp>, wall_s: f64) {
        let Some((arm, k, parts)) = self.take(msg) else {
            return;
        };
        if is_future(k, clock, MAX_AHEAD_S) {
            self.counts.future_stamps += 1;
            self.refused(arm, Refused::Future.name(), k, clock);
            return;
        }
        let rt = &mut self.rt;
        for (i, v) in parts {
            match rt.newest[i] {
                // Stamps a second older than the last: the plant restarted.
                Some((_, old, _)) if k < old && old.0 - k.0 > 1 => {
                    rt.newest = [None; CYLINDERS];
                    rt.commanded = None;
                    rt.last_stamp = None;
                    rt.newest[i] = Some((v, k, wall_s));
                }
                Some((_, old, _)) if k < old => self.counts.stale_stamps += 1,
                _ => rt.newest[i] = Some((v, k, wall_s)),
            }
        }
    }

    /// Real time: at `wall_s`, with the node's clock at `clock_now` (`running`: it has a
    /// time), an update if one is due (see the module's text); the state if there was one.
    pub fn poll(&mut self, wall_s: f64, running: bool, clock_now: &Time) -> Option<BridgeState> {
        if !running || self.bridge.is_none() {
            return None;
        }
        let period = self.cfg.shell.control_period_s;
        let fresh_s = self.cfg.bridge.hold_timeout_s;
        let now = wall_s;
        let rt = &self.rt;
        // At most one period: after a skipped stamp the ramps go on from where they were,
        // never a double step at once (a bumpless release stays bumpless).
        let last_stamp = rt.last_stamp;
        let dt_to = |stamp_s: f64| match last_stamp {
            Some(l) => (stamp_s - l).clamp(0.0, period),
            None => period,
        };
        let newest = rt.newest;
        let value = |c: Option<(f64, Stamp, f64)>| c.map_or(f64::NAN, |(v, _, _)| v);
        // Every cylinder's command for one new stamp: to the valves at once.
        let stamp_of_all = newest[0].map(|c| c.1).filter(|k| {
            newest.iter().all(|c| c.is_some_and(|c| c.1 == *k))
                && rt.commanded.is_none_or(|l| *k > l)
        });
        if let Some(k) = stamp_of_all {
            let command = newest.map(value);
            let stamp = stamp_time(k);
            let stamp_s = secs_from_time(&stamp);
            let state = self.update(Some((&command, now)), &stamp, now, dt_to(stamp_s));
            let rt = &mut self.rt;
            rt.last_stamp = Some(stamp_s);
            rt.commanded = Some(k);
            rt.last_update = Some(now);
            rt.tick_after = 1.5 * period;
            return state;
        }
        if !rt.last_update.is_none_or(|l| now - l >= rt.tick_after) {
            return None;
        }
        // A period without a complete command: the newest parts if every cylinder was heard
        // from within hold_timeout_s and one is new; else none, and the core's watchdog
        // holds, then vents. A merged command counts as heard when its oldest part came: the
        // watchdog's time runs from the last moment every cylinder was commanded (one arm's
        // controller gone, the other's commands must not restart it).
        let complete = newest
            .iter()
            .all(|c| c.is_some_and(|(_, _, at)| now - at <= fresh_s));
        let latest = newest.iter().flatten().map(|c| c.1).max();
        let oldest_at = newest
            .iter()
            .flatten()
            .map(|c| c.2)
            .fold(f64::INFINITY, f64::min);
        let command = (complete && latest > rt.commanded).then(|| newest.map(value));
        if command.is_some() {
            self.rt.commanded = latest;
        }
        let stamp_s = secs_from_time(clock_now);
        let state = self.update(
            command.as_ref().map(|c| (c, oldest_at)),
            clock_now,
            now,
            dt_to(stamp_s),
        );
        let rt = &mut self.rt;
        rt.last_stamp = Some(stamp_s.max(rt.last_stamp.unwrap_or(f64::MIN)));
        rt.last_update = Some(now);
        rt.tick_after = period;
        state
    }

    /// Real time: when the next update falls due on the wall clock, s (None before the
    /// first).
    pub fn next_due(&self) -> Option<f64> {
        self.rt.last_update.map(|l| l + self.rt.tick_after)
    }

    /// Commands (if given: the ΔPc and the time it counts as heard at, for the core's
    /// watchdog) and updates the core at `t_s`, stamped `stamp`; the state. Needs the bridge
    /// started.
    fn update(
        &mut self,
        command: Option<(&[f64; CYLINDERS], f64)>,
        stamp: &Time,
        t_s: f64,
        dt: f64,
    ) -> Option<BridgeState> {
        let bridge = self.bridge.as_mut()?;
        if let Some((c, heard_s)) = command {
            let first = bridge.counters().accepted == 0;
            if let Err(e) = bridge.command(c, heard_s.min(t_s)) {
                let ignored = matches!(e, CommandError::Stopped | CommandError::LinkLost);
                if bridge.counters().rejected == 1 && !ignored {
                    log::warn!("refused a command: {e} (further ones are counted)");
                }
            } else if first {
                log::info!(
                    "t = {:.3} s: first command accepted, following the commands",
                    secs_from_time(stamp)
                );
            }
        }
        self.backend.stamp_next(stamp);
        let before = bridge.counters().backend_errors;
        let setpoints: [f64; CHAMBERS] = bridge.update(t_s, dt, &mut self.backend);
        let counters = bridge.counters();
        if counters.backend_errors > before && before == 0 {
            log::warn!("the backend failed to send set points (further failures are counted)");
        }
        let mode = bridge.mode();
        if self.last_mode != Some(mode) {
            let at = format!("t = {:.3} s", secs_from_time(stamp));
            match mode {
                Mode::Active if self.last_mode.is_some() => {
                    log::info!("{at}: ACTIVE again, following the commands")
                }
                Mode::Active => {}
                Mode::Holding if !bridge.commanded() => log::warn!(
                    "{at}: HOLDING the starting set points until the first command (no \
                     command yet; no venting before it)"
                ),
                Mode::Holding => log::warn!("{at}: HOLDING the last set points (no command)"),
                Mode::Venting => log::warn!("{at}: VENTING to P0 (no command)"),
                Mode::Stopped => log::warn!("{at}: STOPPED (emergency stop)"),
                Mode::LinkLost => log::error!(
                    "{at}: LINK LOST: {:.0} % of the updates in the last {} s had no new \
                     command (more than {:.0} %): venting to P0, commands ignored until \
                     released (/emergency_stop false)",
                    bridge.link_lost_fraction().unwrap_or(f64::NAN) * 100.0,
                    bridge.params().link_window_s,
                    bridge.params().link_max_missing_fraction * 100.0
                ),
            }
            self.last_mode = Some(mode);
        }
        self.counts.updates += 1;
        Some(convert::state(
            stamp,
            mode,
            counters,
            self.counts.rejected_messages,
            &setpoints,
        ))
    }
}
