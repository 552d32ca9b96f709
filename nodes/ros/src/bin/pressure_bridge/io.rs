//! The pressure_bridge node's topics, its DDS valve backend, and the merging of partial
//! pressure commands by cylinder name.

use std::collections::HashMap;

use pneumarm_bridge::{BridgeCounters, Mode, ValveBackend, CHAMBERS, CYLINDERS};
use pneumarm_description::{pick_by_name, Column};
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::{BridgeState, ChamberPressures, PressureCommand};
use pneumarm_interfaces::std_msgs::{Bool, Header};
use pneumarm_node::time::time_from_secs;
use pneumarm_node::{qos, Node, NodeError, Publisher, Subscription};

/// Topic names as the node asks for them (the topic table, `pneumarm_interfaces::topics`);
/// relative ones follow the node's namespace.
pub mod topics {
    use pneumarm_interfaces::topics as table;

    /// pneumarm_msgs/PressureCommand of each arm, left then right (subscribed).
    pub const COMMAND: [&str; 2] = table::PRESSURE_COMMAND.names();
    /// pneumarm_msgs/ChamberPressures, measured (subscribed; the first one is the start).
    pub const CHAMBER_PRESSURES: &str = table::CHAMBER_PRESSURES.name();
    /// pneumarm_msgs/ChamberPressures, set points (published by the DDS backend).
    pub const SETPOINTS: &str = table::PRESSURE_SETPOINTS.name();
    /// pneumarm_msgs/BridgeState (published).
    pub const STATE: &str = table::BRIDGE_STATE.relative();
    /// std_msgs/Bool, the emergency stop: true stops (latched), false releases (subscribed).
    /// Absolute: one stop for the whole robot, wherever the bridge's namespace is.
    pub const EMERGENCY_STOP: &str = table::EMERGENCY_STOP.name();

    #[cfg(test)]
    mod tests {
        /// The names as the node asked for them before the table.
        #[test]
        fn names_as_before() {
            assert_eq!(
                super::COMMAND,
                ["/left_arm/pressure_command", "/right_arm/pressure_command"]
            );
            assert_eq!(super::CHAMBER_PRESSURES, "/chamber_pressures");
            assert_eq!(super::SETPOINTS, "/pressure_setpoints");
            assert_eq!(super::STATE, "pressure_bridge/state");
            assert_eq!(super::EMERGENCY_STOP, "/emergency_stop");
        }
    }
}

/// The header of everything published for stamp t.
pub fn header(stamp: &Time) -> Header {
    Header {
        stamp: stamp.clone(),
        frame_id: String::new(),
    }
}

/// The set points as `/pressure_setpoints` over DDS (reliable, keep last 10).
pub struct DdsBackend<'n> {
    publisher: Publisher<'n, ChamberPressures>,
    names: Vec<String>,
    /// The stamp of the next send (exactly t_k); without one, the send's time.
    stamp: Option<Time>,
}

impl<'n> DdsBackend<'n> {
    /// Creates the publisher.
    pub fn new(node: &'n Node) -> Result<DdsBackend<'n>, NodeError> {
        Ok(DdsBackend {
            publisher: node.publisher(topics::SETPOINTS, qos::ros_default())?,
            names: pneumarm_description::chamber_names().to_vec(),
            stamp: None,
        })
    }

    /// Stamps the next send with `t` exactly.
    pub fn stamp_next(&mut self, t: &Time) {
        self.stamp = Some(t.clone());
    }

    /// The resolved topic.
    pub fn topic(&self) -> &str {
        self.publisher.topic()
    }
}

impl ValveBackend for DdsBackend<'_> {
    fn send(&mut self, setpoints: &[f64; CHAMBERS], time_s: f64) -> Result<(), String> {
        let stamp = self.stamp.take().unwrap_or_else(|| time_from_secs(time_s));
        self.publisher
            .publish(ChamberPressures {
                header: header(&stamp),
                name: self.names.clone(),
                pressure_pa: setpoints.to_vec(),
            })
            .map_err(|e| e.to_string())
    }
}

/// The node's other endpoints (keep last 10; reliable, but for the commands and pressures in
/// real time: docs/TOPICS.md).
pub struct Io<'n> {
    /// Both arms' commands, left then right.
    pub commands: [Subscription<'n, PressureCommand>; 2],
    /// `/chamber_pressures`.
    pub pressures: Subscription<'n, ChamberPressures>,
    /// `/emergency_stop`.
    pub emergency_stop: Subscription<'n, Bool>,
    state: Publisher<'n, BridgeState>,
}

impl<'n> Io<'n> {
    /// Creates every endpoint but the backend's; the commands' and pressures' QoS follow
    /// the mode ([`qos::control_input`]).
    pub fn new(node: &'n Node, lock_step: bool) -> Result<Io<'n>, NodeError> {
        Ok(Io {
            commands: [
                node.subscription(topics::COMMAND[0], qos::control_input(lock_step))?,
                node.subscription(topics::COMMAND[1], qos::control_input(lock_step))?,
            ],
            pressures: node
                .subscription(topics::CHAMBER_PRESSURES, qos::control_input(lock_step))?,
            // Reliable, volatile, keep last 10: what `ros2 topic pub` offers by default. A
            // reliable reader does not match a best-effort writer; a stop must not be lost.
            emergency_stop: node.subscription(topics::EMERGENCY_STOP, qos::ros_default())?,
            state: node.publisher(topics::STATE, qos::ros_default())?,
        })
    }

    /// The resolved names, published (besides the backend's) and subscribed.
    pub fn topics(&self) -> (Vec<&str>, Vec<&str>) {
        (
            vec![self.state.topic()],
            vec![
                self.commands[0].topic(),
                self.commands[1].topic(),
                self.pressures.topic(),
                self.emergency_stop.topic(),
            ],
        )
    }

    /// Publishes the state.
    pub fn publish_state(
        &self,
        stamp: &Time,
        mode: Mode,
        counters: BridgeCounters,
        shell_rejected: u64,
        setpoints: &[f64; CHAMBERS],
    ) {
        let _ = self.state.publish(BridgeState {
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
        });
    }

    /// Messages not published so far.
    pub fn publish_failures(&self) -> u64 {
        self.state.failures()
    }

    /// Undecodable samples dropped so far.
    pub fn decode_errors(&self) -> u64 {
        self.commands[0].decode_errors()
            + self.commands[1].decode_errors()
            + self.pressures.decode_errors()
            + self.emergency_stop.decode_errors()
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
