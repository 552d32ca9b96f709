//! Time: `builtin_interfaces/Time` conversions and the node's [`Clock`].

use std::cell::RefCell;
use std::time::{SystemTime, UNIX_EPOCH};

use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::rosgraph_msgs::Clock as ClockMsg;
use pneumarm_interfaces::topics as table;
use ros2_client::ROSTime;

use crate::node::{Node, NodeError, Subscription};
use crate::qos;

/// Seconds as a `Time` (floor seconds, nanoseconds in `0..1e9`), saturating at the `int32`
/// range; NaN gives zero.
pub fn time_from_secs(secs: f64) -> Time {
    if secs.is_nan() {
        return Time::default();
    }
    time_from_nanos((secs * 1e9).round().clamp(i64::MIN as f64, i64::MAX as f64) as i64)
}

/// A `Time` as seconds.
pub fn secs_from_time(t: &Time) -> f64 {
    t.sec as f64 + t.nanosec as f64 * 1e-9
}

/// Nanoseconds (since the epoch of the clock) as a `Time`, saturating at the `int32` range.
pub fn time_from_nanos(nanos: i64) -> Time {
    let sec = nanos.div_euclid(1_000_000_000);
    let nanosec = nanos.rem_euclid(1_000_000_000) as u32;
    if sec > i32::MAX as i64 {
        Time {
            sec: i32::MAX,
            nanosec: 999_999_999,
        }
    } else if sec < i32::MIN as i64 {
        Time {
            sec: i32::MIN,
            nanosec: 0,
        }
    } else {
        Time {
            sec: sec as i32,
            nanosec,
        }
    }
}

/// A `Time` as nanoseconds. A `nanosec` of 1e9 or more (invalid) is counted as it is.
pub fn nanos_from_time(t: &Time) -> i64 {
    t.sec as i64 * 1_000_000_000 + t.nanosec as i64
}

/// A ros2-client `ROSTime` as a `Time`.
pub fn time_from_rostime(t: ROSTime) -> Time {
    time_from_nanos(t.to_nanos())
}

/// A `Time` as a ros2-client `ROSTime`.
pub fn rostime_from_time(t: &Time) -> ROSTime {
    ROSTime::from_nanos(nanos_from_time(t))
}

/// The system (wall) time now.
pub fn wall_now() -> Time {
    let nanos = match SystemTime::now().duration_since(UNIX_EPOCH) {
        Ok(d) => d.as_nanos().min(i64::MAX as u128) as i64,
        Err(e) => -(e.duration().as_nanos().min(i64::MAX as u128) as i64),
    };
    time_from_nanos(nanos)
}

/// A node's clock: the system time, or, with `use_sim_time`, the latest `/clock` message
/// (zero until the first one arrives, as in ROS 2).
pub struct Clock<'n> {
    sim: Option<(Subscription<'n, ClockMsg>, RefCell<Time>)>,
    /// The newest time shown so far, s.
    high: std::cell::Cell<f64>,
    /// [`Clock::none`].
    none: bool,
}

impl<'n> Clock<'n> {
    /// The system clock.
    pub fn wall() -> Clock<'static> {
        Clock {
            sim: None,
            high: Default::default(),
            none: false,
        }
    }

    /// No clock to judge stamps by (a lock-step node started with `--no-clock`: its inputs'
    /// stamps are its time, and it has no `/clock` reader).
    /// [`Clock::high_water_secs`] is None; [`Clock::now`], for what the node stamps itself
    /// (`/diagnostics`), is the system time.
    pub fn none() -> Clock<'static> {
        Clock {
            none: true,
            ..Clock::wall()
        }
    }

    /// Simulated time from `/clock` (resolved and remapped for `node`), with
    /// [`qos::clock`].
    pub fn sim(node: &'n Node) -> Result<Clock<'n>, NodeError> {
        let sub =
            node.subscription::<ClockMsg>(table::CLOCK.name(), qos::profile(table::CLOCK.qos()))?;
        Ok(Clock {
            sim: Some((sub, RefCell::new(Time::default()))),
            high: Default::default(),
            none: false,
        })
    }

    /// The clock the node's `use_sim_time` parameter asks for.
    pub fn for_node(node: &'n Node) -> Result<Clock<'n>, NodeError> {
        if node.use_sim_time() {
            Clock::sim(node)
        } else {
            Ok(Clock::wall())
        }
    }

    /// Whether this is simulated time.
    pub fn is_sim(&self) -> bool {
        self.sim.is_some()
    }

    /// The time now.
    pub fn now(&self) -> Time {
        match &self.sim {
            None => wall_now(),
            Some((sub, latest)) => {
                if let Some(msg) = sub.take_latest() {
                    *latest.borrow_mut() = msg.clock;
                }
                latest.borrow().clone()
            }
        }
    }

    /// The time now, in seconds.
    pub fn now_secs(&self) -> f64 {
        secs_from_time(&self.now())
    }

    /// The newest time this clock has shown, s; None under sim time before the first
    /// `/clock`. What the nodes judge "from the future" by: a second writer of `/clock` that
    /// goes back cannot make the real stamps look like the future (one that goes ahead only
    /// makes the check more lenient).
    pub fn high_water_secs(&self) -> Option<f64> {
        if self.none {
            return None;
        }
        let now = self.now_secs();
        let high = self.high.get().max(now);
        self.high.set(high);
        (!(self.is_sim() && high == 0.0)).then_some(high)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions() {
        let t = time_from_secs(1.25);
        assert_eq!((t.sec, t.nanosec), (1, 250_000_000));
        let t = time_from_secs(-0.25);
        assert_eq!((t.sec, t.nanosec), (-1, 750_000_000));
        assert_eq!(secs_from_time(&t), -0.25);
        let t = time_from_secs(0.999_999_999_9);
        assert_eq!((t.sec, t.nanosec), (1, 0));
        assert_eq!(time_from_secs(f64::NAN), Time::default());
        assert_eq!(time_from_secs(1e30).sec, i32::MAX);
        let t = Time {
            sec: 12,
            nanosec: 5,
        };
        assert_eq!(time_from_rostime(rostime_from_time(&t)), t);
        assert!(wall_now().sec > 1_600_000_000);
    }
}
