//! `pneumarm bag play`: the DDS shell of [`pneumarm_cli::play`]. One typed publisher per
//! topic, made through [`visit_type`] from the type the bag names; each message's CDR bytes
//! decoded into that type and published when the player's clock reaches its log time.

use std::io::{self, IsTerminal, Read, Write};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use pneumarm_cli::args::Play;
use pneumarm_cli::play::{play_order, playback_qos, status_line, PlayClock, PlayQos};
use pneumarm_interfaces::rosgraph_msgs::Clock as ClockMsg;
use pneumarm_interfaces::topics as table;
use pneumarm_interfaces::{from_cdr, type_info, visit_type, RosMessage, TypeVisitor};
use pneumarm_node::ros2_client::qos::{Durability, History, QosProfile, Reliability, WhenFull};
use pneumarm_node::time::time_from_nanos;
use pneumarm_node::{qos, Node, Publisher, RosArgs};
use pneumarm_recorder::Bag;

use crate::{install_shutdown, join, node_failure, runtime, Failure, Outcome};

/// How long a reliable publisher waits for room in its send window before the message is
/// counted as not published: a slow subscriber slows the player down (as `ros2 bag play`
/// blocks) without hanging it.
const RELIABLE_WAIT: Duration = Duration::from_millis(200);

/// How long the player stays after the last message, so that reliable subscribers get the
/// repeats they ask for.
const KEEP_ALIVE: Duration = Duration::from_secs(1);

/// The longest single sleep: Ctrl-C, keys and the status line are looked at this often.
const SLICE: Duration = Duration::from_millis(20);

/// How often the status line is redrawn.
const STATUS_PERIOD: Duration = Duration::from_millis(100);

/// A publisher of one topic that takes a message's CDR bytes.
trait CdrPublisher {
    /// Decodes `data` as the topic's type and publishes it.
    fn publish_cdr(&self, data: &[u8]) -> Result<(), String>;
}

struct Typed<'n, T: RosMessage>(Publisher<'n, T>);

impl<T: RosMessage> CdrPublisher for Typed<'_, T> {
    fn publish_cdr(&self, data: &[u8]) -> Result<(), String> {
        let msg: T = from_cdr(data).map_err(|e| format!("does not decode: {e}"))?;
        self.0.publish(msg).map_err(|e| e.reason)
    }
}

/// Makes the publisher of a topic of the type visited.
struct MakePublisher<'a, 'n> {
    node: &'n Node,
    topic: &'a str,
    qos: QosProfile,
}

impl<'n> TypeVisitor for MakePublisher<'_, 'n> {
    type Output = Result<Box<dyn CdrPublisher + 'n>, Failure>;

    fn visit<T: RosMessage>(self) -> Self::Output {
        let p = self
            .node
            .publisher::<T>(self.topic, self.qos)
            .map_err(node_failure)?;
        Ok(Box::new(Typed(p)))
    }
}

/// The DDS profile of a [`PlayQos`].
fn profile(q: PlayQos) -> QosProfile {
    let reliability = if q.reliable {
        Reliability::Reliable {
            when_full: WhenFull::Wait(RELIABLE_WAIT),
        }
    } else {
        Reliability::BestEffort
    };
    let durability = if q.transient_local {
        Durability::TransientLocal
    } else {
        Durability::Volatile
    };
    let history = match q.depth {
        Some(depth) => History::KeepLast { depth },
        None => History::KeepAll,
    };
    qos::ros_default()
        .reliability(reliability)
        .durability(durability)
        .history(history)
}

fn warn(message: impl std::fmt::Display) {
    eprintln!("pneumarm: warning: {message}");
}

/// One topic being played.
struct Track<'n> {
    name: String,
    publisher: Box<dyn CdrPublisher + 'n>,
    failures: u64,
    first_failure: Option<String>,
}

/// The terminal in raw mode (no line buffering, no echo; Ctrl-C still a signal) while the
/// player runs, with a thread that hands over each key; the settings are restored on drop.
/// `stty` does the switching, so that the tool needs no unsafe terminal calls.
struct Keyboard {
    saved: String,
    keys: mpsc::Receiver<u8>,
}

impl Keyboard {
    /// `None` unless stdin is a terminal that `stty` can switch.
    fn open() -> Option<Keyboard> {
        if !io::stdin().is_terminal() {
            return None;
        }
        let stty = |args: &[&str]| {
            Command::new("stty")
                .args(args)
                .stdin(Stdio::inherit())
                .stderr(Stdio::null())
                .output()
                .ok()
                .filter(|o| o.status.success())
        };
        let saved = String::from_utf8(stty(&["-g"])?.stdout).ok()?;
        let saved = saved.trim().to_string();
        stty(&["-icanon", "-echo", "min", "1", "time", "0"])?;
        let (tx, keys) = mpsc::channel();
        std::thread::spawn(move || {
            let mut byte = [0u8; 1];
            let mut stdin = io::stdin();
            while let Ok(1) = stdin.read(&mut byte) {
                if tx.send(byte[0]).is_err() {
                    break;
                }
            }
        });
        Some(Keyboard { saved, keys })
    }
}

impl Drop for Keyboard {
    fn drop(&mut self) {
        let _ = Command::new("stty")
            .arg(&self.saved)
            .stdin(Stdio::inherit())
            .stderr(Stdio::null())
            .status();
    }
}

/// The status line in place on a terminal (stdout), nothing otherwise.
struct Status {
    terminal: bool,
    next: Instant,
    shown: bool,
}

impl Status {
    fn show(&mut self, line: impl FnOnce() -> String, force: bool) {
        let now = Instant::now();
        if !self.terminal || (!force && now < self.next) {
            return;
        }
        self.next = now + STATUS_PERIOD;
        let mut stdout = io::stdout().lock();
        let _ = write!(stdout, "\r{}\x1b[K", line());
        let _ = stdout.flush();
        self.shown = true;
    }

    fn finish(&mut self) {
        if self.shown {
            println!();
            self.shown = false;
        }
    }
}

/// What the player may do next.
enum Step {
    /// Publish the next message now.
    Publish,
    /// Nothing is due within this time.
    Wait(Duration),
}

/// `bag play`.
pub(crate) fn bag_play(p: &Play, ros: RosArgs) -> Outcome {
    let bag = Bag::open(&p.bag).map_err(|e| runtime(e.to_string()))?;
    if let Some(why) = bag.truncation() {
        warn(format_args!("{}: {why} (playing what was read)", p.bag));
    }
    let topics = bag.topics();
    if let Some(wanted) = &p.topics {
        for t in wanted {
            if !topics.iter().any(|b| &b.name == t) {
                warn(format_args!("{t} is not in the bag"));
            }
        }
    }
    // Which topics are played: those asked for, of a type the suite knows; not the bag's
    // /clock when the player publishes its own.
    let mut played = vec![false; topics.len()];
    for (i, t) in topics.iter().enumerate() {
        if p.topics.as_ref().is_some_and(|w| !w.contains(&t.name)) {
            continue;
        }
        if p.clock_hz.is_some() && t.name == table::CLOCK.name() {
            continue;
        }
        if type_info(&t.type_name).is_none() {
            warn(format_args!(
                "{}: its type {} is not one of the suite's types; not played",
                t.name, t.type_name
            ));
            continue;
        }
        played[i] = true;
    }
    let messages = bag.messages();
    let log_times: Vec<u64> = messages.iter().map(|m| m.log_time_ns).collect();
    let bag_start = log_times.iter().copied().min().unwrap_or(0);
    let bag_end = log_times.iter().copied().max().unwrap_or(0);
    let origin = bag_start.saturating_add((p.start_offset_s * 1e9).round() as u64);
    let order = play_order(&log_times, |i| played[messages[i].topic], origin);

    let shutdown = install_shutdown()?;
    let node = join(ros)?;
    let mut tracks: Vec<Option<Track<'_>>> = Vec::new();
    for (i, t) in topics.iter().enumerate() {
        if !played[i] {
            tracks.push(None);
            continue;
        }
        let make = MakePublisher {
            node: &node,
            topic: &t.name,
            qos: profile(playback_qos(&t.name, &t.offered_qos_profiles)),
        };
        match visit_type(&t.type_name, make) {
            Some(Ok(publisher)) => tracks.push(Some(Track {
                name: t.name.clone(),
                publisher,
                failures: 0,
                first_failure: None,
            })),
            Some(Err(Failure::Runtime(e) | Failure::Usage(e))) => {
                warn(format_args!("{}: not played: {e}", t.name));
                tracks.push(None);
            }
            None => tracks.push(None),
        }
    }
    let clock_publisher = match p.clock_hz {
        Some(_) => Some(
            node.publisher::<ClockMsg>(table::CLOCK.name(), qos::clock())
                .map_err(node_failure)?,
        ),
        None => None,
    };
    if order.is_empty() {
        warn(format_args!("{}: no message to play", p.bag));
        return Ok(());
    }

    // Discovery: let the subscribers' and our endpoints match before the first message.
    let delay_end = Instant::now() + Duration::from_secs_f64(p.delay_s);
    while !shutdown.requested() && Instant::now() < delay_end {
        std::thread::sleep(
            delay_end
                .saturating_duration_since(Instant::now())
                .min(SLICE),
        );
    }

    let keyboard = Keyboard::open();
    let mut status = Status {
        terminal: io::stdout().is_terminal(),
        next: Instant::now(),
        shown: false,
    };
    let started = Instant::now();
    let wall = || started.elapsed();
    let mut clock = PlayClock::new(p.rate, origin, wall());
    let clock_period = p.clock_hz.map(|hz| Duration::from_secs_f64(1.0 / hz));
    let mut next_clock = wall();
    let mut next = 0usize;
    let duration = bag_end.saturating_sub(bag_start);
    let mut step_once = false;
    while !shutdown.requested() {
        if let Some(k) = &keyboard {
            while let Ok(key) = k.keys.try_recv() {
                match key {
                    b' ' => {
                        clock.toggle(wall());
                        status.show(
                            || {
                                status_line(
                                    clock.is_paused(),
                                    clock.bag_ns(wall()),
                                    bag_start,
                                    duration,
                                )
                            },
                            true,
                        );
                    }
                    b's' | b'S' if clock.is_paused() => step_once = true,
                    _ => {}
                }
            }
        }
        let now = wall();
        if let (Some(publisher), Some(period)) = (&clock_publisher, clock_period) {
            if now >= next_clock {
                let t = time_from_nanos(clock.bag_ns(now).min(i64::MAX as u64) as i64);
                // Best effort: a full window cannot happen, and a lost tick is made up by
                // the next.
                let _ = publisher.publish(ClockMsg { clock: t });
                next_clock += period;
                if next_clock < now {
                    next_clock = now + period;
                }
            }
        }
        if next == order.len() {
            if !p.looped {
                break;
            }
            next = 0;
            clock.jump(origin, now);
            continue;
        }
        let m = &messages[order[next]];
        let action = if step_once {
            step_once = false;
            clock.jump(m.log_time_ns, now);
            Step::Publish
        } else {
            match clock.wall_until(m.log_time_ns, now) {
                Some(Duration::ZERO) => Step::Publish,
                Some(d) => Step::Wait(d),
                None => Step::Wait(SLICE),
            }
        };
        match action {
            Step::Publish => {
                if let Some(track) = tracks[m.topic].as_mut() {
                    if let Err(e) = track.publisher.publish_cdr(&m.data) {
                        track.failures += 1;
                        track.first_failure.get_or_insert(e);
                    }
                }
                next += 1;
            }
            Step::Wait(d) => {
                status.show(
                    || status_line(clock.is_paused(), clock.bag_ns(wall()), bag_start, duration),
                    false,
                );
                let mut d = d.min(SLICE);
                if clock_period.is_some() {
                    d = d.min(next_clock.saturating_sub(now));
                }
                std::thread::sleep(d);
            }
        }
    }
    status.finish();
    drop(keyboard);
    let stay = Instant::now() + KEEP_ALIVE;
    while !shutdown.requested() && Instant::now() < stay {
        std::thread::sleep(SLICE);
    }
    for t in tracks.iter().flatten() {
        if t.failures > 0 {
            warn(format_args!(
                "{}: {} message(s) not published ({})",
                t.name,
                t.failures,
                t.first_failure.as_deref().unwrap_or_default()
            ));
        }
    }
    Ok(())
}
