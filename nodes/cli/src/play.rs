//! The pure part of `bag play`: the QoS a topic is played with (from the profiles the bag
//! recorded), the order of the messages, and the player's clock (rate, pause, step, loop).
//! The DDS shell in `src/main.rs` publishes what these say.

use std::time::Duration;

use pneumarm_interfaces::topics as table;

/// The QoS a topic is played with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlayQos {
    /// Reliable (else best effort).
    pub reliable: bool,
    /// Transient local (else volatile).
    pub transient_local: bool,
    /// Keep last this many (`None`: keep all).
    pub depth: Option<usize>,
}

impl PlayQos {
    /// ROS 2's default: reliable, volatile, keep last 10.
    pub const DEFAULT: PlayQos = PlayQos {
        reliable: true,
        transient_local: false,
        depth: Some(10),
    };

    /// `/clock` as rclcpp's `ClockQoS`: best effort, volatile, keep last 1.
    pub const CLOCK: PlayQos = PlayQos {
        reliable: false,
        transient_local: false,
        depth: Some(1),
    };
}

/// The history depth ROS 2 uses when a profile says "system default" (0).
const DEFAULT_DEPTH: usize = 10;

/// One recorded profile, as far as playing needs it; `None` fields are "system default" or
/// not given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct Offered {
    reliable: Option<bool>,
    transient_local: Option<bool>,
    /// `Some(None)`: keep all.
    depth: Option<Option<usize>>,
}

/// A QoS policy value of `offered_qos_profiles`: rosbag2 writes the rmw enum as an integer
/// (metadata versions up to 8) or its name (version 9, e.g. `reliable`, `keep_last`).
fn policy(v: &serde_norway::Value) -> Option<String> {
    match v {
        serde_norway::Value::Number(n) => n.as_u64().map(|n| n.to_string()),
        serde_norway::Value::String(s) => Some(s.to_ascii_lowercase()),
        _ => None,
    }
}

fn offered(item: &serde_norway::Value) -> Offered {
    let get = |k: &str| item.get(k).and_then(policy);
    let reliable = match get("reliability").as_deref() {
        Some("1" | "reliable") => Some(true),
        Some("2" | "best_effort") => Some(false),
        _ => None,
    };
    let transient_local = match get("durability").as_deref() {
        Some("1" | "transient_local") => Some(true),
        Some("2" | "volatile") => Some(false),
        _ => None,
    };
    let depth = match get("history").as_deref() {
        Some("2" | "keep_all") => Some(None),
        _ => item
            .get("depth")
            .and_then(serde_norway::Value::as_u64)
            .filter(|&d| d > 0)
            .map(|d| Some(d as usize)),
    };
    Offered {
        reliable,
        transient_local,
        depth,
    }
}

/// The QoS to play `topic` with, from the `offered_qos_profiles` the bag recorded for it (a
/// YAML sequence, one profile per publisher), adapted as `ros2 bag play` does: reliable if
/// every publisher offered reliable, transient local if every one offered transient local;
/// the deepest history (keep all if any kept all). Policies a profile leaves at "system
/// default" count as ROS 2's defaults (reliable, volatile, depth 10). Without any profile
/// (an empty or unreadable string): `/clock` gets [`PlayQos::CLOCK`], other topics
/// [`PlayQos::DEFAULT`].
pub fn playback_qos(topic: &str, offered_qos_profiles: &str) -> PlayQos {
    let fallback = if topic == table::CLOCK.name() {
        PlayQos::CLOCK
    } else {
        PlayQos::DEFAULT
    };
    let items: Vec<Offered> =
        match serde_norway::from_str::<serde_norway::Value>(offered_qos_profiles) {
            Ok(serde_norway::Value::Sequence(s)) => s.iter().map(offered).collect(),
            _ => Vec::new(),
        };
    if items.is_empty() {
        return fallback;
    }
    let reliable = items.iter().all(|o| o.reliable.unwrap_or(true));
    let transient_local = items.iter().all(|o| o.transient_local.unwrap_or(false));
    let depth = items
        .iter()
        .map(|o| o.depth.unwrap_or(Some(DEFAULT_DEPTH)))
        .try_fold(0usize, |deepest, d| d.map(|d| deepest.max(d)));
    PlayQos {
        reliable,
        transient_local,
        depth,
    }
}

/// The order messages are played in: the indices of `log_times_ns` whose entry `selected`
/// keeps and whose log time is at least `from_ns`, sorted by log time (stable: messages of
/// equal time keep their order in the bag).
pub fn play_order(
    log_times_ns: &[u64],
    selected: impl Fn(usize) -> bool,
    from_ns: u64,
) -> Vec<usize> {
    let mut order: Vec<usize> = (0..log_times_ns.len())
        .filter(|&i| selected(i) && log_times_ns[i] >= from_ns)
        .collect();
    order.sort_by_key(|&i| log_times_ns[i]);
    order
}

/// The player's time: bag time (ns) as a function of the wall time elapsed since the player
/// started (a `Duration`, from a monotonic clock), running at `rate`, paused or not.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlayClock {
    rate: f64,
    /// Bag time at `anchor_wall`.
    anchor_bag_ns: u64,
    anchor_wall: Duration,
    paused: bool,
}

impl PlayClock {
    /// A clock at bag time `bag_ns` at wall time `wall`, running at `rate` (> 0).
    pub fn new(rate: f64, bag_ns: u64, wall: Duration) -> PlayClock {
        PlayClock {
            rate,
            anchor_bag_ns: bag_ns,
            anchor_wall: wall,
            paused: false,
        }
    }

    /// The bag time at wall time `wall` (not before the anchor).
    pub fn bag_ns(&self, wall: Duration) -> u64 {
        if self.paused {
            return self.anchor_bag_ns;
        }
        let elapsed = wall.saturating_sub(self.anchor_wall).as_secs_f64() * self.rate;
        self.anchor_bag_ns
            .saturating_add((elapsed * 1e9).round() as u64)
    }

    /// Whether it is paused.
    pub fn is_paused(&self) -> bool {
        self.paused
    }

    /// Stops bag time at what it is at `wall`.
    pub fn pause(&mut self, wall: Duration) {
        if !self.paused {
            self.anchor_bag_ns = self.bag_ns(wall);
            self.anchor_wall = wall;
            self.paused = true;
        }
    }

    /// Lets bag time run on from where it was paused.
    pub fn resume(&mut self, wall: Duration) {
        if self.paused {
            self.anchor_wall = wall;
            self.paused = false;
        }
    }

    /// Pauses or resumes.
    pub fn toggle(&mut self, wall: Duration) {
        if self.paused {
            self.resume(wall);
        } else {
            self.pause(wall);
        }
    }

    /// Sets bag time to `bag_ns` at `wall` (a step while paused, the start of a loop).
    pub fn jump(&mut self, bag_ns: u64, wall: Duration) {
        self.anchor_bag_ns = bag_ns;
        self.anchor_wall = wall;
    }

    /// How long after `wall` bag time reaches `bag_ns`: zero if it has, `None` while paused
    /// (and it has not).
    pub fn wall_until(&self, bag_ns: u64, wall: Duration) -> Option<Duration> {
        let now = self.bag_ns(wall);
        if now >= bag_ns {
            return Some(Duration::ZERO);
        }
        if self.paused {
            return None;
        }
        Some(Duration::from_secs_f64(
            (bag_ns - now) as f64 * 1e-9 / self.rate,
        ))
    }
}

/// The status line `ros2 bag play` shows on a terminal: state, bag time in seconds and how far
/// into the bag.
pub fn status_line(paused: bool, bag_ns: u64, start_ns: u64, duration_ns: u64) -> String {
    let state = if paused { "[PAUSED] " } else { "[RUNNING]" };
    format!(
        "{state}  Bag Time {:.6}  Duration {:.6}/{:.6}",
        bag_ns as f64 * 1e-9,
        bag_ns.saturating_sub(start_ns) as f64 * 1e-9,
        duration_ns as f64 * 1e-9
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    #[test]
    fn qos_follows_the_recorded_profiles() {
        use pneumarm_recorder::{offered_qos_profiles, OfferedQos};
        let q = |t: &str, p: &[OfferedQos]| playback_qos(t, &offered_qos_profiles(p));
        assert_eq!(q("/x", &[OfferedQos::ros_default()]), PlayQos::DEFAULT);
        assert_eq!(
            q("/robot_description", &[OfferedQos::latched()]),
            PlayQos {
                reliable: true,
                transient_local: true,
                depth: Some(1)
            }
        );
        assert_eq!(q("/clock", &[OfferedQos::clock()]), PlayQos::CLOCK);
        assert_eq!(
            q("/s", &[OfferedQos::sensor_data(), OfferedQos::latched()]),
            PlayQos {
                reliable: false,
                transient_local: false,
                depth: Some(5)
            }
        );
        // None recorded, or unreadable.
        assert_eq!(playback_qos("/clock", ""), PlayQos::CLOCK);
        assert_eq!(playback_qos("/x", "not: [yaml"), PlayQos::DEFAULT);
        // Version 9's names; keep all; system defaults.
        let v9 = "- history: keep_all\n  depth: 0\n  reliability: best_effort\n  \
                  durability: transient_local\n";
        assert_eq!(
            playback_qos("/x", v9),
            PlayQos {
                reliable: false,
                transient_local: true,
                depth: None
            }
        );
        let defaults = "- history: 0\n  depth: 0\n  reliability: 0\n  durability: 0\n";
        assert_eq!(playback_qos("/x", defaults), PlayQos::DEFAULT);
    }

    #[test]
    fn order_is_by_log_time_from_the_offset() {
        let times = [30, 10, 20, 10, 40];
        assert_eq!(play_order(&times, |_| true, 0), [1, 3, 2, 0, 4]);
        assert_eq!(play_order(&times, |i| i != 3, 15), [2, 0, 4]);
        assert!(play_order(&times, |_| false, 0).is_empty());
    }

    #[test]
    fn the_clock_runs_at_its_rate_and_pauses() {
        let mut c = PlayClock::new(2.0, 1_000, ms(100));
        assert_eq!(c.bag_ns(ms(50)), 1_000);
        assert_eq!(c.bag_ns(ms(600)), 1_000 + 1_000_000_000);
        assert_eq!(c.wall_until(1_000 + 500_000_000, ms(100)), Some(ms(250)));
        c.pause(ms(600));
        assert!(c.is_paused());
        assert_eq!(c.bag_ns(ms(5_000)), 1_000 + 1_000_000_000);
        assert_eq!(c.wall_until(2_000_000_000, ms(5_000)), None);
        assert_eq!(c.wall_until(5, ms(5_000)), Some(Duration::ZERO));
        c.toggle(ms(1_600));
        assert_eq!(c.bag_ns(ms(2_100)), 1_000 + 2_000_000_000);
        c.jump(7, ms(3_000));
        assert_eq!(c.bag_ns(ms(3_000)), 7);
        let s = status_line(true, 1_500_000_000, 1_000_000_000, 3_000_000_000);
        assert_eq!(
            s,
            "[PAUSED]   Bag Time 1.500000  Duration 0.500000/3.000000"
        );
    }
}
