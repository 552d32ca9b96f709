//! The pressure_bridge node's messages: the checks of what it receives, the merging of
//! partial pressure commands by cylinder name, and the set-point and state messages it
//! builds.

use std::collections::HashMap;

use pneumarm_bridge::{BridgeCounters, Mode, CHAMBERS, CYLINDERS};
use pneumarm_description::{pick_by_name, Column};
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::{BridgeState, ChamberPressures, PressureCommand};
use pneumarm_interfaces::std_msgs::Header;

pub fn header(stamp: &Time) -> Header {
    Header {
        stamp: stamp.clone(),
        frame_id: String::new(),
    }
}

/// The set points as the message the DDS backend publishes: chambers in plant order,
/// absolute Pa.
pub fn setpoints(stamp: &Time, names: &[String], setpoints: &[f64; CHAMBERS]) -> ChamberPressures {
    ChamberPressures {
        header: header(stamp),
        name: names.to_vec(),
        pressure_pa: setpoints.to_vec(),
    }
}

/// The bridge's state after an update, as published on `pressure_bridge/state`.
pub fn state(
    stamp: &Time,
    mode: Mode,
    counters: BridgeCounters,
    shell_rejected: u64,
    setpoints: &[f64; CHAMBERS],
) -> BridgeState {
    BridgeState {
        header: header(stamp),
        mode: match mode {
            Mode::Active => BridgeState::ACTIVE,
            Mode::Holding => BridgeState::HOLDING,
            Mode::Venting => BridgeState::VENTING,
            Mode::Stopped => BridgeState::STOPPED,
            Mode::LinkLost => BridgeState::LINK_LOST,
        },
        accepted: counters.accepted,
        rejected: counters.rejected + shell_rejected,
        holds: counters.holds,
        vents: counters.vents,
        backend_errors: counters.backend_errors,
        setpoints_pa: setpoints.to_vec(),
    }
}

/// The first chamber pressures as the 28 initial set points, in plant order: every chamber
/// once, finite.
pub fn initial_pressures(
    names: &[String],
    msg: &ChamberPressures,
) -> Result<[f64; CHAMBERS], String> {
    let names: &[String; CHAMBERS] = names
        .try_into()
        .map_err(|_| format!("{} chamber names, not {CHAMBERS}", names.len()))?;
    let [p] = pick_by_name(
        names,
        &msg.name,
        [Column::required("pressures", &msg.pressure_pa)],
    )
    .map_err(|e| e.chamber_pressures_detail())?;
    Ok(p)
}

/// Maps a command message's cylinder names onto the 14 cylinders.
#[derive(Debug, Clone)]
pub struct CylinderMap {
    index: HashMap<String, usize>,
}

impl Default for CylinderMap {
    fn default() -> CylinderMap {
        CylinderMap::new()
    }
}

impl CylinderMap {
    /// For [`pneumarm_description::cylinder_names`].
    pub fn new() -> CylinderMap {
        CylinderMap {
            index: pneumarm_description::cylinder_names()
                .into_iter()
                .enumerate()
                .map(|(i, n)| (n, i))
                .collect(),
        }
    }

    /// The (cylinder index, ΔPc) pairs of `msg` from the topic of arm `arm` (0 left, 1
    /// right), or why not (kind, detail): one value per name, every name one of that arm's
    /// cylinders, once, every value finite and within ±`max_pa`. A bad message is refused
    /// whole here, before it is merged with the other parts of its stamp, so that a second
    /// writer's nonsense cannot make the bridge refuse the real controller's command too.
    pub fn parts(
        &self,
        msg: &PressureCommand,
        arm: usize,
        max_pa: f64,
    ) -> Result<Vec<(usize, f64)>, (&'static str, String)> {
        if msg.cylinder.len() != msg.delta_p_pa.len() || msg.cylinder.is_empty() {
            return Err((
                "wrong length",
                format!(
                    "command with {} cylinder names and {} values",
                    msg.cylinder.len(),
                    msg.delta_p_pa.len()
                ),
            ));
        }
        let mut seen = [false; CYLINDERS];
        let mut out = Vec::with_capacity(msg.cylinder.len());
        let own = arm * CYLINDERS / 2..(arm + 1) * CYLINDERS / 2;
        for (n, v) in msg.cylinder.iter().zip(&msg.delta_p_pa) {
            let Some(&i) = self.index.get(n) else {
                return Err((
                    "unknown name",
                    format!("command for unknown cylinder {n:?}"),
                ));
            };
            if !own.contains(&i) {
                return Err((
                    "other arm",
                    format!("command for {n:?} on the other arm's topic"),
                ));
            }
            if std::mem::replace(&mut seen[i], true) {
                return Err((
                    "duplicate name",
                    format!("command names cylinder {n:?} twice"),
                ));
            }
            if !v.is_finite() {
                return Err(("not finite", format!("command for {n:?} is {v}")));
            }
            if v.abs() > max_pa {
                return Err((
                    "out of range",
                    format!("command for {n:?} is {v} Pa, beyond ±{max_pa} Pa"),
                ));
            }
            out.push((i, *v));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_by_name() {
        let m = CylinderMap::new();
        let cmd = |names: &[&str], v: &[f64]| PressureCommand {
            header: Header::default(),
            cylinder: names.iter().map(|s| s.to_string()).collect(),
            delta_p_pa: v.to_vec(),
        };
        assert_eq!(
            m.parts(&cmd(&["right_c2", "right_c1"], &[1.0, 2.0]), 1, 1e5)
                .unwrap(),
            vec![(8, 1.0), (7, 2.0)]
        );
        let kind = |c: PressureCommand, arm| m.parts(&c, arm, 1e5).unwrap_err().0;
        assert_eq!(kind(cmd(&["left_c1"], &[1.0, 2.0]), 0), "wrong length");
        assert_eq!(kind(cmd(&["left_c8"], &[1.0]), 0), "unknown name");
        assert_eq!(
            kind(cmd(&["left_c1", "left_c1"], &[1.0, 1.0]), 0),
            "duplicate name"
        );
        assert_eq!(kind(cmd(&[], &[]), 0), "wrong length");
        assert_eq!(kind(cmd(&["right_c1"], &[1.0]), 0), "other arm");
        assert_eq!(kind(cmd(&["left_c1"], &[f64::NAN]), 0), "not finite");
        assert_eq!(kind(cmd(&["left_c1"], &[2e5]), 0), "out of range");
    }
}
