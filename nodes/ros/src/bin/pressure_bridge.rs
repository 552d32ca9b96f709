//! `pressure_bridge`: both arms' pressure commands to chamber set points, as a ROS 2 node.
//!
//! Subscribes `/left_arm/pressure_command` and `/right_arm/pressure_command`
//! (pneumarm_msgs/PressureCommand by cylinder name `{side}_c{n}`; a command may come in parts
//! from several SAC processes, merged by cylinder name) and `/chamber_pressures`
//! (pneumarm_msgs/ChamberPressures: the first good one gives the initial set points, a
//! bumpless start; nothing is published before it). Publishes the set points through the
//! backend chosen by the parameter `backend` (`dds`: `/pressure_setpoints`,
//! pneumarm_msgs/ChamberPressures, chambers `{side}_s{j}_p{k}` in plant order, absolute Pa)
//! and its state on `pressure_bridge/state` (pneumarm_msgs/BridgeState) every update. The DDS
//! topics, with the default namespace: `rt/left_arm/pressure_command`,
//! `rt/right_arm/pressure_command`, `rt/chamber_pressures`, `rt/pressure_setpoints`,
//! `rt/pressure_bridge/state`; all QoS "default" of docs/TOPICS.md (reliable, volatile, keep
//! last 10).
//!
//! `--lock-step`: once commands for all 14 cylinders stamped t_k have arrived, the core takes
//! them, updates at t_k and the set points and state go out stamped t_k; stale, future and
//! incomplete stamps are refused and counted by the rule of `pneumarm_node::sync` (a command
//! refused for its content is counted by that first). Real time (default): as soon as every
//! cylinder's command for one new stamp has come, the core takes it and updates at once (the
//! loop's delay is then the transport's, not up to a period of this node's own tick); 1.5
//! control_period_s of the node's clock without that (then every period), the newest command (every cylinder
//! heard from within the core's hold_timeout_s) goes to the core if a part of it is new, and
//! the core updates; when commands stop, its watchdog holds, then vents to P0. In real time
//! the watchdog runs on the wall clock, whatever `/clock` does (a frozen plant stops both
//! `/clock` and the commands); the rate limit runs on the set points' stamps (the plant's
//! seconds). Bad commands (names and
//! values of different lengths, unknown cylinders, NaN, out of range) are refused and counted.
//!
//! Emergency stop: `/emergency_stop` (std_msgs/Bool, reliable) true latches the core's stop
//! (set points ramp to P0 as when venting, state STOPPED, commands ignored); false releases it
//! with the next good `/chamber_pressures` as the new start, as at start-up (bumpless). A stop
//! that comes before the bridge has started is applied as soon as it starts. In lock-step the
//! bridge keeps publishing the ramp's set points for every complete stamp, so the plant goes
//! on advancing and a stopped run still finishes.
//! Exits on SIGINT/SIGTERM with a one-line report.

#[path = "pressure_bridge/config.rs"]
mod config;
#[path = "pressure_bridge/io.rs"]
mod io;

use std::process::ExitCode;
use std::time::{Duration, Instant};

use config::{Backend, Config};
use io::{CylinderMap, DdsBackend, Io};
use pneumarm_bridge::Mode as BridgeMode;
use pneumarm_bridge::{CommandError, PressureBridge, CHAMBERS, CYLINDERS};
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_node::diagnostics::{Diagnostics, Rejections};
use pneumarm_node::runtime::{self, Context, Failure, Mode, Spec};
use pneumarm_node::sync::{
    clock_stamp, is_future, stamp_key, stamp_time, ExactTime, Refused, Stamp,
};
use pneumarm_node::time::secs_from_time;
use pneumarm_node::{Clock, Shutdown, WaitSet};

const SPEC: Spec = Spec {
    name: "pressure_bridge",
    usage: config::USAGE,
    defaults: Some((
        "built-in params/pressure_bridge.yaml",
        pneumarm_bridge::DEFAULT_YAML,
    )),
    lock_step: runtime::LOCK_STEP,
    follows_clock: true,
};

/// A command stamped more than this after the node's clock is refused as from the future, s.
const MAX_AHEAD_S: f64 = 1.0;

/// Lock-step: at most this many incomplete stamps wait; older ones are dropped.
const MAX_PENDING: usize = 200;

fn main() -> ExitCode {
    runtime::main(&SPEC, runtime::no_args, |start| {
        start.run(|p, _| Ok(config::load(p)?), run)
    })
}

fn run(ctx: Context<'_, ()>, cfg: Config) -> Result<(), Failure> {
    let node = ctx.node;
    let io = Io::new(node, ctx.mode.lock_step())?;
    let _params = ctx.serve_read_only_parameters(config::param_rules())?;
    let backend = match cfg.backend {
        Backend::Dds => DdsBackend::new(node)?,
    };
    let (published, subscribed) = io.topics();
    log::info!(
        "{} on {}; backend {}; {}",
        node.fully_qualified_name(),
        node.dds_config(),
        cfg.shell.backend,
        ctx.describe_mode(
            cfg.shell.control_period_s,
            "lock-step on complete pressure commands"
        ),
    );
    log::info!(
        "publishes {} {}; subscribes {}",
        backend.topic(),
        published.join(" "),
        subscribed.join(" ")
    );

    let mut shell = Shell {
        cfg,
        io,
        backend,
        map: CylinderMap::new(),
        chambers: pneumarm_description::chamber_names().to_vec(),
        bridge: None,
        counts: Counts::default(),
        rejections: Rejections::new(),
        diagnostics: Diagnostics::new(node)?,
        stop_requested: false,
        release_pending: false,
        last_mode: None,
        sync: ExactTime::new(MAX_PENDING, MAX_AHEAD_S),
    };
    let result = match ctx.mode {
        Mode::LockStep => shell.run_lock_step(ctx.shutdown, ctx.clock),
        Mode::RealTime => shell.run_real_time(ctx.shutdown, ctx.clock),
    };
    shell.report();
    result.map_err(Failure::run)
}

/// What the shell itself refused or dropped, for the report.
#[derive(Debug, Default)]
struct Counts {
    /// Command messages refused before the core (names, lengths).
    rejected_messages: u64,
    /// Chamber-pressure messages refused as the start.
    rejected_pressures: u64,
    /// Real time: parts stamped before the newest of their cylinder (lock-step: the
    /// synchroniser's counts).
    stale_stamps: u64,
    /// Real time: commands stamped more than MAX_AHEAD_S after the node's clock.
    future_stamps: u64,
    /// Updates published.
    updates: u64,
}

/// One command part: cylinder index, ΔPc.
type Part = (usize, f64);

/// The commands of one stamp: one message's parts, from one arm's topic.
struct Command {
    arm: usize,
    stamp: Time,
    parts: Vec<Part>,
}

/// Lock-step: the parts of one stamp merged so far, by cylinder.
type Slot = [Option<f64>; CYLINDERS];

/// The two command topics, by arm.
const COMMAND_TOPICS: [&str; 2] = ["left_arm/pressure_command", "right_arm/pressure_command"];

struct Shell<'n> {
    cfg: Config,
    io: Io<'n>,
    backend: DdsBackend<'n>,
    map: CylinderMap,
    chambers: Vec<String>,
    bridge: Option<PressureBridge>,
    counts: Counts,
    rejections: Rejections,
    diagnostics: Diagnostics<'n>,
    /// The last `/emergency_stop` heard: true = stop.
    stop_requested: bool,
    /// Released while stopped: the next good chamber pressures restart the core.
    release_pending: bool,
    /// The mode of the last update, for the log.
    last_mode: Option<BridgeMode>,
    /// Lock-step: the commands by stamp.
    sync: ExactTime<Slot>,
}

impl Shell<'_> {
    /// The counters on `/diagnostics`, once a second.
    fn publish_diagnostics(&mut self, clock: &Clock<'_>) {
        if !self.diagnostics.due() {
            return;
        }
        let core = self
            .bridge
            .as_ref()
            .map(|b| b.counters())
            .unwrap_or_default();
        let c = &self.counts;
        let mut sync = self.sync.counts();
        // Real time: the stamps the loop refused itself.
        sync.stale += c.stale_stamps;
        sync.future += c.future_stamps;
        let mut values = vec![
            ("updates".to_string(), c.updates),
            ("commands accepted".to_string(), core.accepted),
            ("commands refused by the core".to_string(), core.rejected),
            ("holds".to_string(), core.holds),
            ("vents".to_string(), core.vents),
            ("emergency stops".to_string(), core.stops),
            ("undecodable".to_string(), self.io.decode_errors()),
        ];
        values.extend(sync.values());
        values.extend(self.rejections.values());
        let rejected =
            self.rejections.total() + core.rejected + sync.future + self.io.decode_errors();
        let mode = self.bridge.as_ref().map_or("not started".to_string(), |b| {
            format!("{:?}", b.mode()).to_lowercase()
        });
        let message = format!("{mode}, {} updates, {rejected} inputs rejected", c.updates);
        self.diagnostics
            .publish(clock.now(), message, rejected, &values);
    }

    /// Takes the chamber pressures (the first good one starts the bridge) and every waiting
    /// command: the good ones (their content checked; their stamps are the caller's to judge).
    fn take_inputs(&mut self) -> Vec<Command> {
        while let Some(msg) = self.io.emergency_stop.take() {
            self.emergency_stop(msg.data);
        }
        while let Some(msg) = self.io.pressures.take() {
            let restart = self.release_pending && self.bridge.is_some();
            if self.bridge.is_some() && !restart {
                continue;
            }
            match io::initial_pressures(&self.chambers, &msg) {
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
        let mut out = Vec::new();
        let max_pa = self.cfg.bridge.max_delta_p_pa;
        for (arm, topic) in COMMAND_TOPICS.iter().enumerate() {
            while let Some(msg) = self.io.commands[arm].take() {
                match self.map.parts(&msg, arm, max_pa) {
                    Ok(parts) => out.push(Command {
                        arm,
                        stamp: msg.header.stamp,
                        parts,
                    }),
                    Err((kind, e)) => {
                        self.counts.rejected_messages += 1;
                        self.rejections.reject(topic, kind, &e);
                    }
                }
            }
        }
        out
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

    /// One `/emergency_stop` message: true stops the core (latched), false asks for a release
    /// from the next good chamber pressures.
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
        } else if matches!(bridge.mode(), BridgeMode::Stopped | BridgeMode::LinkLost)
            && !self.release_pending
        {
            log::warn!("release asked: waiting for the chamber pressures");
            self.release_pending = true;
        }
    }

    /// Commands (if given: the ΔPc and the time it counts as heard at, for the core's
    /// watchdog) and updates the core at `t_s`, stamped `stamp`; publishes the state. Needs
    /// the bridge started.
    fn update(
        &mut self,
        command: Option<(&[f64; CYLINDERS], f64)>,
        stamp: &Time,
        t_s: f64,
        dt: f64,
    ) {
        let Some(bridge) = self.bridge.as_mut() else {
            return;
        };
        if let Some((c, heard_s)) = command {
            if let Err(e) = bridge.command(c, heard_s.min(t_s)) {
                let ignored = matches!(e, CommandError::Stopped | CommandError::LinkLost);
                if bridge.counters().rejected == 1 && !ignored {
                    log::warn!("refused a command: {e} (further ones are counted)");
                }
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
                BridgeMode::Active if self.last_mode.is_some() => {
                    log::info!("{at}: ACTIVE again, following the commands")
                }
                BridgeMode::Active => {}
                BridgeMode::Holding => {
                    log::warn!("{at}: HOLDING the last set points (no command)")
                }
                BridgeMode::Venting => log::warn!("{at}: VENTING to P0 (no command)"),
                BridgeMode::Stopped => log::warn!("{at}: STOPPED (emergency stop)"),
                BridgeMode::LinkLost => log::error!(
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
        self.io.publish_state(
            stamp,
            mode,
            counters,
            self.counts.rejected_messages,
            &setpoints,
        );
        self.counts.updates += 1;
    }

    /// A wait set on every input (both modes wait on the same four).
    fn inputs_waitset(&mut self) -> Result<WaitSet, String> {
        let mut waitset = WaitSet::new().map_err(|e| format!("wait set: {e}"))?;
        for r in [
            waitset.add(&mut self.io.pressures),
            waitset.add(&mut self.io.commands[0]),
            waitset.add(&mut self.io.commands[1]),
            waitset.add(&mut self.io.emergency_stop),
        ] {
            r.map_err(|e| format!("wait set: {e}"))?;
        }
        Ok(waitset)
    }

    fn run_lock_step(&mut self, shutdown: &Shutdown, clock: &Clock<'_>) -> Result<(), String> {
        let mut waitset = self.inputs_waitset()?;
        let period = self.cfg.shell.control_period_s;
        let mut last: Option<f64> = None;
        while !shutdown.requested() {
            self.publish_diagnostics(clock);
            let now = clock_stamp(clock);
            for c in self.take_inputs() {
                let k = stamp_key(&c.stamp);
                match self.sync.slot(k, now) {
                    Ok(slot) => c.parts.iter().for_each(|&(i, v)| slot[i] = Some(v)),
                    Err(why) => self.refused(c.arm, why.name(), k, now),
                }
            }
            while self.bridge.is_some() {
                let Some((k, values)) = self.sync.take_complete(|s| s.iter().all(Option::is_some))
                else {
                    break;
                };
                let stamp = stamp_time(k);
                let t = secs_from_time(&stamp);
                let dt = match last {
                    Some(lt) if t > lt => t - lt,
                    _ => period,
                };
                let command = values.map(|v| v.expect("complete"));
                self.update(Some((&command, t)), &stamp, t, dt);
                last = Some(t);
            }
            waitset
                .wait(Duration::from_millis(50))
                .map_err(|e| format!("wait: {e}"))?;
        }
        Ok(())
    }

    fn run_real_time(&mut self, shutdown: &Shutdown, clock: &Clock<'_>) -> Result<(), String> {
        let mut waitset = self.inputs_waitset()?;
        let period = self.cfg.shell.control_period_s;
        let fresh_s = self.cfg.bridge.hold_timeout_s;
        // The watchdog and the rate limit run on the wall clock, whatever /clock does (a
        // frozen plant stops /clock, and the commands with it: the bridge must still hold,
        // then vent). The set points are stamped with the node's clock (sim time).
        let wall0 = Instant::now();
        // Per cylinder: the newest ΔPc, its stamp and when it came (wall clock).
        let mut newest: [Option<(f64, Stamp, f64)>; CYLINDERS] = [None; CYLINDERS];
        // The newest stamp whose command went to the core.
        let mut commanded: Option<Stamp> = None;
        let mut last_update: Option<f64> = None;
        // The stamp of the last update, s: the rate limit's dt is the time between the stamps
        // of the set points (the plant's seconds, sim time when it is simulated: a plant
        // running slower than the wall clock sees the ramps of its own seconds); the
        // watchdog's is the wall clock.
        let mut last_stamp: Option<f64> = None;
        // The tick after a forwarded command waits half a period more, so that a command a
        // little late does not meet a tick just before it (two updates in one period).
        let mut tick_after = period;
        while !shutdown.requested() {
            self.publish_diagnostics(clock);
            let clock_now = clock_stamp(clock);
            let inputs = self.take_inputs();
            let now = wall0.elapsed().as_secs_f64();
            for Command { arm, stamp, parts } in inputs {
                let k = stamp_key(&stamp);
                if is_future(k, clock_now, MAX_AHEAD_S) {
                    self.counts.future_stamps += 1;
                    self.refused(arm, Refused::Future.name(), k, clock_now);
                    continue;
                }
                for (i, v) in parts {
                    match newest[i] {
                        // Stamps a second older than the last: the plant restarted.
                        Some((_, old, _)) if k < old && old.0 - k.0 > 1 => {
                            newest = [None; CYLINDERS];
                            commanded = None;
                            last_stamp = None;
                            newest[i] = Some((v, k, now));
                        }
                        Some((_, old, _)) if k < old => self.counts.stale_stamps += 1,
                        _ => newest[i] = Some((v, k, now)),
                    }
                }
            }
            let running = !(clock.is_sim() && clock.now_secs() == 0.0) && self.bridge.is_some();
            if running {
                // At most one period: after a skipped stamp the ramps go on from where they
                // were, never a double step at once (a bumpless release stays bumpless).
                let dt_to = |stamp_s: f64| match last_stamp {
                    Some(l) => (stamp_s - l).clamp(0.0, period),
                    None => period,
                };
                // Every cylinder's command for one new stamp: to the valves at once, so the
                // loop's delay is the transport's, not up to a period of this node's tick.
                let stamp_of_all = newest[0].map(|c| c.1).filter(|k| {
                    newest.iter().all(|c| c.is_some_and(|c| c.1 == *k))
                        && commanded.is_none_or(|l| *k > l)
                });
                if let Some(k) = stamp_of_all {
                    let command = newest.map(|c| c.map_or(f64::NAN, |(v, _, _)| v));
                    let stamp = stamp_time(k);
                    let stamp_s = secs_from_time(&stamp);
                    self.update(Some((&command, now)), &stamp, now, dt_to(stamp_s));
                    last_stamp = Some(stamp_s);
                    commanded = Some(k);
                    last_update = Some(now);
                    tick_after = 1.5 * period;
                } else if last_update.is_none_or(|l| now - l >= tick_after) {
                    // A period without a complete command: the newest parts if every cylinder
                    // was heard from within hold_timeout_s and one is new; else none, and the
                    // core's watchdog holds, then vents. A merged command counts as heard
                    // when its oldest part came: the watchdog's time runs from the last
                    // moment every cylinder was commanded (one arm's controller gone, the
                    // other's commands must not restart it: hold after hold_timeout_s, not
                    // twice that).
                    let complete = newest
                        .iter()
                        .all(|c| c.is_some_and(|(_, _, at)| now - at <= fresh_s));
                    let latest = newest.iter().flatten().map(|c| c.1).max();
                    let oldest_at = newest
                        .iter()
                        .flatten()
                        .map(|c| c.2)
                        .fold(f64::INFINITY, f64::min);
                    let command = (complete && latest > commanded)
                        .then(|| newest.map(|c| c.map_or(f64::NAN, |(v, _, _)| v)));
                    if command.is_some() {
                        commanded = latest;
                    }
                    let stamp = clock.now();
                    let stamp_s = secs_from_time(&stamp);
                    self.update(
                        command.as_ref().map(|c| (c, oldest_at)),
                        &stamp,
                        now,
                        dt_to(stamp_s),
                    );
                    last_stamp = Some(stamp_s.max(last_stamp.unwrap_or(f64::MIN)));
                    last_update = Some(now);
                    tick_after = period;
                }
            }
            let wait = match last_update {
                Some(l) => (l + tick_after - wall0.elapsed().as_secs_f64()).clamp(0.0005, period),
                None => 0.001,
            };
            waitset
                .wait(Duration::from_secs_f64(wait))
                .map_err(|e| format!("wait: {e}"))?;
        }
        Ok(())
    }

    fn report(&self) {
        let core = self
            .bridge
            .as_ref()
            .map(|b| b.counters())
            .unwrap_or_default();
        log::info!(
            "stopping: updates {}, commands accepted {}, refused {} (by the core {}, \
             malformed {}), holds {}, vents {}, emergency stops {} (commands ignored {}), \
             link stops {}, \
             backend errors {}, stale stamps {}, rejected chamber pressures {}, undecodable {}, \
             unpublished {}",
            self.counts.updates,
            core.accepted,
            core.rejected + self.counts.rejected_messages,
            core.rejected,
            self.counts.rejected_messages,
            core.holds,
            core.vents,
            core.stops,
            core.ignored_while_stopped,
            core.link_stops,
            core.backend_errors,
            self.counts.stale_stamps + self.sync.counts().total(),
            self.counts.rejected_pressures,
            self.io.decode_errors(),
            self.io.publish_failures(),
        );
    }
}
