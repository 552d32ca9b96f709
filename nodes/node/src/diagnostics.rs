//! A node's counters on `/diagnostics` (diagnostic_msgs/DiagnosticArray, as
//! `diagnostic_updater` publishes them and `ros2 topic echo /diagnostics` or rqt's robot
//! monitor read them), once a second of wall time; and [`Throttle`], so that a flood of bad
//! input logs each kind of problem at most once a second.
//!
//! One status per node, named after the node (its fully qualified name), level OK, or WARN
//! once anything was rejected; the values are the node's counters as key/value pairs.

use std::collections::{BTreeMap, HashMap};
use std::time::{Duration, Instant};

use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use pneumarm_interfaces::std_msgs::Header;
use pneumarm_interfaces::topics as table;

use crate::node::{Node, NodeError, Publisher};
use crate::qos;

/// How often the status goes out, wall time.
pub const PERIOD: Duration = Duration::from_secs(1);

/// The `/diagnostics` publisher of one node.
pub struct Diagnostics<'n> {
    publisher: Publisher<'n, DiagnosticArray>,
    name: String,
    last: Option<Instant>,
}

impl<'n> Diagnostics<'n> {
    /// The publisher on `/diagnostics` (reliable, keep last 10, as diagnostic_updater's).
    pub fn new(node: &'n Node) -> Result<Diagnostics<'n>, NodeError> {
        Ok(Diagnostics {
            publisher: node.publisher(
                table::DIAGNOSTICS.name(),
                qos::profile(table::DIAGNOSTICS.qos()),
            )?,
            name: node.fully_qualified_name(),
            last: None,
        })
    }

    /// Whether a second has passed since the last status (true before the first).
    pub fn due(&self) -> bool {
        self.last.is_none_or(|l| l.elapsed() >= PERIOD)
    }

    /// Publishes the status now: `message` and the counters `values`; level WARN when
    /// `rejected` > 0, else OK. Failures are the publisher's to count.
    pub fn publish(
        &mut self,
        stamp: Time,
        message: String,
        rejected: u64,
        values: &[(String, u64)],
    ) {
        self.last = Some(Instant::now());
        let level = if rejected > 0 {
            DiagnosticStatus::WARN
        } else {
            DiagnosticStatus::OK
        };
        let values = values
            .iter()
            .map(|(k, v)| KeyValue {
                key: k.clone(),
                value: v.to_string(),
            })
            .collect();
        let _ = self
            .publisher
            .publish(status(stamp, &self.name, level, message, values));
    }
}

/// One node's status as `/diagnostics` carries it: named `name`, of `level`, with `message`
/// and `values`.
pub fn status(
    stamp: Time,
    name: &str,
    level: u8,
    message: String,
    values: Vec<KeyValue>,
) -> DiagnosticArray {
    DiagnosticArray {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level,
            name: name.to_string(),
            message,
            hardware_id: String::new(),
            values,
        }],
    }
}

/// Rejected input, counted by input and kind (`joint_states not finite`, `wrench implausible`,
/// …), each kind logged at most once a second.
#[derive(Debug, Default)]
pub struct Rejections {
    by_kind: BTreeMap<String, u64>,
    throttle: Throttle,
}

impl Rejections {
    /// Nothing rejected yet.
    pub fn new() -> Rejections {
        Rejections::default()
    }

    /// Counts one rejection of `input` for `kind`, and logs `detail` (throttled per kind).
    pub fn reject(&mut self, input: &str, kind: &str, detail: &dyn std::fmt::Display) {
        let key = format!("{input} {kind}");
        *self.by_kind.entry(key.clone()).or_insert(0) += 1;
        self.throttle
            .warn(&key, || format!("rejected on {input} ({kind}): {detail}"));
    }

    /// Logs `detail` under `input` and `kind` (throttled) without counting it here: for what
    /// another counter has (the synchroniser's stale and future stamps).
    pub fn warn(&mut self, input: &str, kind: &str, detail: &dyn std::fmt::Display) {
        let key = format!("{input} {kind}");
        self.throttle
            .warn(&key, || format!("refused on {input} ({kind}): {detail}"));
    }

    /// All rejections so far.
    pub fn total(&self) -> u64 {
        self.by_kind.values().sum()
    }

    /// Rejections of `input` (every kind).
    pub fn of(&self, input: &str) -> u64 {
        self.by_kind
            .iter()
            .filter(|(k, _)| k.split_once(' ').is_some_and(|(i, _)| i == input))
            .map(|(_, v)| v)
            .sum()
    }

    /// `rejected <input> <kind>` with its count, for `/diagnostics`.
    pub fn values(&self) -> Vec<(String, u64)> {
        self.by_kind
            .iter()
            .map(|(k, v)| (format!("rejected {k}"), *v))
            .collect()
    }
}

/// At most one log line per kind and second; the lines held back are counted and said with
/// the next one of that kind.
#[derive(Debug, Default)]
pub struct Throttle {
    kinds: HashMap<String, (Instant, u64)>,
}

impl Throttle {
    /// A throttle that has logged nothing.
    pub fn new() -> Throttle {
        Throttle::default()
    }

    /// Whether a line of `kind` may go out now; if so, how many were held back since the
    /// last one.
    pub fn allow(&mut self, kind: &str) -> Option<u64> {
        match self.kinds.get_mut(kind) {
            Some((at, held)) if at.elapsed() < PERIOD => {
                *held += 1;
                None
            }
            Some((at, held)) => {
                *at = Instant::now();
                Some(std::mem::take(held))
            }
            None => {
                self.kinds.insert(kind.to_string(), (Instant::now(), 0));
                Some(0)
            }
        }
    }

    /// Logs `line` as a warning under `kind`, throttled.
    pub fn warn(&mut self, kind: &str, line: impl FnOnce() -> String) {
        if let Some(held) = self.allow(kind) {
            if held > 0 {
                log::warn!("{} ({held} more of this kind in the last second)", line());
            } else {
                log::warn!("{}", line());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_line_per_kind_and_second() {
        let mut t = Throttle::new();
        assert_eq!(t.allow("nan"), Some(0));
        assert_eq!(t.allow("nan"), None);
        assert_eq!(t.allow("nan"), None);
        assert_eq!(t.allow("range"), Some(0));
        std::thread::sleep(PERIOD + Duration::from_millis(20));
        assert_eq!(t.allow("nan"), Some(2));
    }
}
