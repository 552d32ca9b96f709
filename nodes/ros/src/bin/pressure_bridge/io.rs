//! The pressure_bridge node's topics, its DDS valve backend and its other endpoints.

use pneumarm_bridge::{ValveBackend, CHAMBERS};
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::{BridgeState, ChamberPressures, PressureCommand};
use pneumarm_interfaces::std_msgs::Bool;
use pneumarm_node::time::time_from_secs;
use pneumarm_node::{qos, Node, NodeError, Publisher, Subscription};
use pneumarm_ros::bridge::{convert, Backend};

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

    /// The resolved topic.
    pub fn topic(&self) -> &str {
        self.publisher.topic()
    }
}

impl Backend for DdsBackend<'_> {
    fn stamp_next(&mut self, t: &Time) {
        self.stamp = Some(t.clone());
    }
}

impl ValveBackend for DdsBackend<'_> {
    fn send(&mut self, setpoints: &[f64; CHAMBERS], time_s: f64) -> Result<(), String> {
        let stamp = self.stamp.take().unwrap_or_else(|| time_from_secs(time_s));
        self.publisher
            .publish(convert::setpoints(&stamp, &self.names, setpoints))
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
    /// whether the plant waits for the chain ([`qos::control_input`]).
    pub fn new(node: &'n Node, plant_waits: bool) -> Result<Io<'n>, NodeError> {
        Ok(Io {
            commands: [
                node.subscription(topics::COMMAND[0], qos::control_input(plant_waits))?,
                node.subscription(topics::COMMAND[1], qos::control_input(plant_waits))?,
            ],
            pressures: node
                .subscription(topics::CHAMBER_PRESSURES, qos::control_input(plant_waits))?,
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

    /// Publishes the state (a failed publish is counted by the publisher).
    pub fn publish_state(&self, state: BridgeState) {
        let _ = self.state.publish(state);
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
