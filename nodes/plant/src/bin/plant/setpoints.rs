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
