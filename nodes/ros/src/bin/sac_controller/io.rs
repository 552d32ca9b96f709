//! The sac_controller node's topics and endpoints.

use pneumarm_interfaces::pneumarm_msgs::{
    BridgeState, ChamberPressures, ImpedanceState, PressureCommand, SacState,
};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_node::{qos, Node, NodeError, Publisher, Subscription};

/// Topic names as the node asks for them (the topic table, `pneumarm_interfaces::topics`);
/// relative ones follow the node's namespace.
pub mod topics {
    use pneumarm_interfaces::topics as table;

    /// sensor_msgs/JointState (subscribed; both arms, picked by name).
    pub const JOINT_STATES: &str = table::JOINT_STATES.name();
    /// pneumarm_msgs/ImpedanceState of this arm (subscribed).
    pub const IMPEDANCE_STATE: &str = table::IMPEDANCE_STATE.leaf();
    /// pneumarm_msgs/ChamberPressures, measured (subscribed; the first one presets).
    pub const CHAMBER_PRESSURES: &str = table::CHAMBER_PRESSURES.name();
    /// pneumarm_msgs/PressureCommand (published).
    pub const PRESSURE_COMMAND: &str = table::PRESSURE_COMMAND.leaf();
    /// pneumarm_msgs/SacState (published).
    pub const SAC_STATE: &str = table::SAC_STATE.leaf();

    #[cfg(test)]
    mod tests {
        /// The names as the node asked for them before the table.
        #[test]
        fn names_as_before() {
            assert_eq!(super::JOINT_STATES, "/joint_states");
            assert_eq!(super::IMPEDANCE_STATE, "impedance_state");
            assert_eq!(super::CHAMBER_PRESSURES, "/chamber_pressures");
            assert_eq!(super::PRESSURE_COMMAND, "pressure_command");
            assert_eq!(super::SAC_STATE, "sac_state");
        }
    }
}

/// The node's endpoints, all reliable, keep last 10 (docs/TOPICS.md "default").
pub struct Io<'n> {
    /// `/joint_states`.
    pub joint_states: Subscription<'n, JointState>,
    /// `impedance_state`.
    pub impedance: Subscription<'n, ImpedanceState>,
    /// `/chamber_pressures`.
    pub pressures: Subscription<'n, ChamberPressures>,
    /// `/pressure_bridge/state`, when waiting for the bridge (best effort, keep last 10).
    pub bridge: Option<Subscription<'n, BridgeState>>,
    command: Publisher<'n, PressureCommand>,
    state: Publisher<'n, SacState>,
}

impl<'n> Io<'n> {
    /// Creates every endpoint; the subscriptions' QoS follow whether the plant waits
    /// for the chain ([`qos::control_input`]); the bridge's state only if `bridge`.
    pub fn new(node: &'n Node, plant_waits: bool, bridge: bool) -> Result<Io<'n>, NodeError> {
        Ok(Io {
            bridge: pneumarm_ros::follow::subscription(node, bridge)?,
            joint_states: node
                .subscription(topics::JOINT_STATES, qos::control_input(plant_waits))?,
            impedance: node
                .subscription(topics::IMPEDANCE_STATE, qos::control_input(plant_waits))?,
            pressures: node
                .subscription(topics::CHAMBER_PRESSURES, qos::control_input(plant_waits))?,
            command: node.publisher(topics::PRESSURE_COMMAND, qos::ros_default())?,
            state: node.publisher(topics::SAC_STATE, qos::ros_default())?,
        })
    }

    /// The resolved names, published then subscribed, for the start-up log.
    pub fn topics(&self) -> (Vec<&str>, Vec<&str>) {
        (
            vec![self.command.topic(), self.state.topic()],
            [
                self.joint_states.topic(),
                self.impedance.topic(),
                self.pressures.topic(),
            ]
            .into_iter()
            .chain(self.bridge.as_ref().map(|b| b.topic()))
            .collect(),
        )
    }

    /// Publishes one step's command and state (a tracking period has no state).
    pub fn publish(&self, command: PressureCommand, state: Option<SacState>) {
        let _ = self.command.publish(command);
        if let Some(state) = state {
            let _ = self.state.publish(state);
        }
    }

    /// Messages not published so far.
    pub fn publish_failures(&self) -> u64 {
        self.command.failures() + self.state.failures()
    }

    /// Undecodable samples dropped so far.
    pub fn decode_errors(&self) -> u64 {
        self.joint_states.decode_errors()
            + self.impedance.decode_errors()
            + self.pressures.decode_errors()
            + self.bridge.as_ref().map_or(0, |b| b.decode_errors())
    }
}
