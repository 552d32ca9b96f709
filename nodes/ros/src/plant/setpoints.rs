//! Pressure set points from `/pressure_setpoints`: checked and put in the plant's chamber
//! order before they reach the core.

use std::collections::HashMap;

use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::ChamberPressures;
use pneumarm_node::time::secs_from_time;

/// Why a set-point message was not used.
#[derive(Debug, Clone, PartialEq)]
pub enum Rejection {
    /// The names are not exactly the plant's chambers, or the lengths differ.
    Names(String),
    /// The stamp is too far from the simulated time.
    Stale {
        /// Simulated time minus stamp, s (negative: from the future).
        age_s: f64,
    },
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rejection::Names(s) => f.write_str(s),
            Rejection::Stale { age_s } => {
                write!(f, "stale: stamped {age_s:.6} s from the simulated time")
            }
        }
    }
}

/// Maps a message's chambers onto the plant's order.
#[derive(Debug, Clone)]
pub struct SetpointMap {
    index: HashMap<String, usize>,
}

impl SetpointMap {
    /// For the plant's chamber names, in its order.
    pub fn new(names: &[String]) -> SetpointMap {
        SetpointMap {
            index: names
                .iter()
                .enumerate()
                .map(|(i, n)| (n.clone(), i))
                .collect(),
        }
    }

    /// Checks `msg` and writes its pressures into `out` in the plant's order: the names must
    /// be the plant's chambers, each once, in any order, with one pressure each. The values
    /// themselves (finite, in range) are the core's to check.
    pub fn reorder(&self, msg: &ChamberPressures, out: &mut [f64]) -> Result<(), Rejection> {
        let n = self.index.len();
        if msg.name.len() != n || msg.pressure_pa.len() != msg.name.len() {
            return Err(Rejection::Names(format!(
                "expected {n} chamber names with one pressure each, got {} names and {} pressures",
                msg.name.len(),
                msg.pressure_pa.len()
            )));
        }
        let mut seen = vec![false; n];
        for (name, p) in msg.name.iter().zip(&msg.pressure_pa) {
            let Some(&i) = self.index.get(name) else {
                return Err(Rejection::Names(format!("unknown chamber {name:?}")));
            };
            if std::mem::replace(&mut seen[i], true) {
                return Err(Rejection::Names(format!("chamber {name:?} given twice")));
            }
            out[i] = *p;
        }
        Ok(())
    }
}

/// Whether a set point stamped `stamp` is fresh at simulated time `sim_s`: within
/// `timeout_s` either way.
pub fn check_age(stamp: &Time, sim_s: f64, timeout_s: f64) -> Result<(), Rejection> {
    let age_s = sim_s - secs_from_time(stamp);
    if age_s.abs() <= timeout_s {
        Ok(())
    } else {
        Err(Rejection::Stale { age_s })
    }
}

/// How old the set points were when they reached the plant: simulated time on arrival minus
/// their stamp, i.e. the loop's delay from the state they answer to the valves (the plant's
/// state goes out every period, so 0 to 10 ms is the sampling alone). Measured in real time,
/// where it is the transport's and the nodes' time; in lock-step it is 0 by construction.
#[derive(Debug, Clone, Default)]
pub struct Delays {
    count: u64,
    sum_s: f64,
    max_s: f64,
    /// Counts up to 10, 20, 30, 50 ms and beyond.
    bins: [u64; 5],
}

/// The upper edges of [`Delays`]' bins, s.
const DELAY_EDGES_S: [f64; 4] = [0.010, 0.020, 0.030, 0.050];

impl Delays {
    /// One set point `age_s` old on arrival.
    pub fn record(&mut self, age_s: f64) {
        let age_s = age_s.max(0.0);
        self.count += 1;
        self.sum_s += age_s;
        self.max_s = self.max_s.max(age_s);
        // Half a plant step of slack against the rounding of accumulated time.
        let i = DELAY_EDGES_S
            .iter()
            .position(|e| age_s <= e + 0.0005)
            .unwrap_or(DELAY_EDGES_S.len());
        self.bins[i] += 1;
    }

    /// For the node's last log line.
    pub fn describe(&self) -> String {
        if self.count == 0 {
            return "set point delay: none arrived".to_string();
        }
        format!(
            "set point delay (arrival minus stamp): mean {:.1} ms, max {:.1} ms; <=10 ms {}, \
             <=20 ms {}, <=30 ms {}, <=50 ms {}, >50 ms {}",
            self.sum_s / self.count as f64 * 1e3,
            self.max_s * 1e3,
            self.bins[0],
            self.bins[1],
            self.bins[2],
            self.bins[3],
            self.bins[4]
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pneumarm_node::time::time_from_secs;

    fn names() -> Vec<String> {
        ["a", "b", "c"].map(String::from).to_vec()
    }

    fn msg(names: &[&str], p: &[f64]) -> ChamberPressures {
        ChamberPressures {
            name: names.iter().map(|s| s.to_string()).collect(),
            pressure_pa: p.to_vec(),
            ..Default::default()
        }
    }

    #[test]
    fn reorders_by_name() {
        let map = SetpointMap::new(&names());
        let mut out = [0.0; 3];
        map.reorder(&msg(&["c", "a", "b"], &[3.0, 1.0, 2.0]), &mut out)
            .unwrap();
        assert_eq!(out, [1.0, 2.0, 3.0]);
    }

    #[test]
    fn rejects_wrong_names() {
        let map = SetpointMap::new(&names());
        let mut out = [0.0; 3];
        for m in [
            msg(&["a", "b"], &[1.0, 2.0]),
            msg(&["a", "b", "c"], &[1.0, 2.0]),
            msg(&["a", "b", "d"], &[1.0, 2.0, 3.0]),
            msg(&["a", "a", "b"], &[1.0, 2.0, 3.0]),
            msg(&[], &[]),
        ] {
            assert!(
                matches!(map.reorder(&m, &mut out), Err(Rejection::Names(_))),
                "{m:?}"
            );
        }
        // NaN passes here: the core rejects it.
        map.reorder(&msg(&["a", "b", "c"], &[f64::NAN, 1.0, 2.0]), &mut out)
            .unwrap();
    }

    #[test]
    fn delays_are_binned_by_age() {
        let mut d = Delays::default();
        for ms in [0.0, 10.0, 10.2, 15.0, 25.0, 40.0, 60.0, -1.0] {
            d.record(ms * 1e-3);
        }
        assert_eq!(d.bins, [4, 1, 1, 1, 1]);
        assert_eq!(d.count, 8);
        assert!((d.max_s - 0.060).abs() < 1e-12);
        assert!(d.describe().contains("max 60.0 ms"), "{}", d.describe());
    }

    #[test]
    fn staleness() {
        assert!(check_age(&time_from_secs(1.0), 1.05, 0.1).is_ok());
        assert!(check_age(&time_from_secs(1.0), 0.95, 0.1).is_ok());
        assert!(matches!(
            check_age(&time_from_secs(1.0), 1.2, 0.1),
            Err(Rejection::Stale { .. })
        ));
        assert!(matches!(
            check_age(&time_from_secs(2.0), 1.0, 0.1),
            Err(Rejection::Stale { .. })
        ));
    }
}
