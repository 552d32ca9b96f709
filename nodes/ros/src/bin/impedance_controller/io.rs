//! The impedance_controller node's topics and endpoints.

use pneumarm_interfaces::geometry_msgs::WrenchStamped;
use pneumarm_interfaces::pneumarm_msgs::{BridgeState, ImpedanceReference, ImpedanceState};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_node::{qos, Node, NodeError, Publisher, Subscription};

/// Topic names as the node asks for them (the topic table, `pneumarm_interfaces::topics`);
/// relative ones follow the node's namespace.
pub mod topics {
    use pneumarm_interfaces::topics as table;

    /// sensor_msgs/JointState of all 14 joints (absolute).
    pub const JOINT_STATES: &str = table::JOINT_STATES.name();
    /// geometry_msgs/WrenchStamped in the arm's sensor frame.
    pub const WRENCH: &str = table::WRENCH.leaf();
    /// pneumarm_msgs/ImpedanceReference.
    pub const REFERENCE: &str = table::IMPEDANCE_REFERENCE.leaf();
    /// pneumarm_msgs/ImpedanceState (published).
    pub const STATE: &str = table::IMPEDANCE_STATE.leaf();

    #[cfg(test)]
    mod tests {
        /// The names as the node asked for them before the table.
        #[test]
        fn names_as_before() {
            assert_eq!(super::JOINT_STATES, "/joint_states");
            assert_eq!(super::WRENCH, "wrench");
            assert_eq!(super::REFERENCE, "impedance_reference");
            assert_eq!(super::STATE, "impedance_state");
        }
    }
}

/// The node's endpoints: volatile, keep last 10, reliable but for the inputs in real time
/// (docs/TOPICS.md).
pub struct Io<'n> {
    /// `/joint_states`.
    pub joint_states: Subscription<'n, JointState>,
    /// `wrench`.
    pub wrench: Subscription<'n, WrenchStamped>,
    /// `impedance_reference`.
    pub reference: Subscription<'n, ImpedanceReference>,
    /// `/pressure_bridge/state`, when waiting for the bridge (best effort, keep last 10).
    pub bridge: Option<Subscription<'n, BridgeState>>,
    state: Publisher<'n, ImpedanceState>,
}

impl<'n> Io<'n> {
    /// Creates every endpoint; the subscriptions' QoS follow whether the plant waits
    /// for the chain ([`qos::control_input`]); the bridge's state only if `bridge`.
    pub fn new(node: &'n Node, plant_waits: bool, bridge: bool) -> Result<Io<'n>, NodeError> {
        Ok(Io {
            bridge: pneumarm_ros::follow::subscription(node, bridge)?,
            joint_states: node
                .subscription(topics::JOINT_STATES, qos::control_input(plant_waits))?,
            wrench: node.subscription(topics::WRENCH, qos::control_input(plant_waits))?,
            reference: node.subscription(topics::REFERENCE, qos::control_input(plant_waits))?,
            state: node.publisher(topics::STATE, qos::ros_default())?,
        })
    }

    /// The resolved names of the subscribed topics, for the start-up log.
    pub fn subscribed_topics(&self) -> Vec<&str> {
        [
            self.joint_states.topic(),
            self.wrench.topic(),
            self.reference.topic(),
        ]
        .into_iter()
        .chain(self.bridge.as_ref().map(|b| b.topic()))
        .collect()
    }

    /// The resolved name of the published topic.
    pub fn state_topic(&self) -> &str {
        self.state.topic()
    }

    /// Publishes a state (a failed publish is counted by the publisher).
    pub fn publish(&self, msg: ImpedanceState) {
        let _ = self.state.publish(msg);
    }

    /// Messages not published so far.
    pub fn publish_failures(&self) -> u64 {
        self.state.failures()
    }

    /// Samples that did not decode, over all subscriptions.
    pub fn decode_errors(&self) -> u64 {
        self.joint_states.decode_errors()
            + self.wrench.decode_errors()
            + self.reference.decode_errors()
            + self.bridge.as_ref().map_or(0, |b| b.decode_errors())
    }
}
