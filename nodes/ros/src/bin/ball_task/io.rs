//! The ball_task node's topics and endpoints.

use pneumarm_interfaces::pneumarm_msgs::{
    BridgeState, ImpedanceReference, ImpedanceState, TaskPhase,
};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_node::{qos, Node, NodeError, Publisher, Subscription};
use pneumarm_ros::task::Output;

/// Topic names as the node asks for them (the topic table, `pneumarm_interfaces::topics`);
/// relative ones follow the node's namespace.
pub mod topics {
    use pneumarm_description::Side;
    use pneumarm_interfaces::topics as table;

    /// pneumarm_msgs/ImpedanceReference of each hand, left then right.
    pub const REFERENCE: [&str; 2] = [
        table::IMPEDANCE_REFERENCE.relative(Side::Left),
        table::IMPEDANCE_REFERENCE.relative(Side::Right),
    ];
    /// pneumarm_msgs/TaskPhase.
    pub const TASK_PHASE: &str = table::TASK_PHASE.relative();
    /// sensor_msgs/JointState (subscribed).
    pub const JOINT_STATES: &str = table::JOINT_STATES.relative();
    /// pneumarm_msgs/BridgeState (subscribed): the task waits while the valves do not
    /// follow the controllers.
    pub const BRIDGE_STATE: &str = table::BRIDGE_STATE.relative();
    /// pneumarm_msgs/ImpedanceState of each arm, left then right (subscribed): the task
    /// waits while an impedance controller is silent.
    pub const IMPEDANCE_STATE: [&str; 2] = [
        table::IMPEDANCE_STATE.relative(Side::Left),
        table::IMPEDANCE_STATE.relative(Side::Right),
    ];

    #[cfg(test)]
    mod tests {
        /// The names as the node asked for them before the table.
        #[test]
        fn names_as_before() {
            assert_eq!(
                super::REFERENCE,
                [
                    "left_arm/impedance_reference",
                    "right_arm/impedance_reference",
                ]
            );
            assert_eq!(super::TASK_PHASE, "task_phase");
            assert_eq!(super::JOINT_STATES, "joint_states");
            assert_eq!(super::BRIDGE_STATE, "pressure_bridge/state");
            assert_eq!(
                super::IMPEDANCE_STATE,
                ["left_arm/impedance_state", "right_arm/impedance_state"]
            );
        }
    }
}

/// The node's publishers and its joint-state subscription; all reliable, keep last 10
/// (docs/TOPICS.md "default").
pub struct Io<'n> {
    reference: [Publisher<'n, ImpedanceReference>; 2],
    phase: Publisher<'n, TaskPhase>,
    /// `joint_states`.
    pub joint_states: Subscription<'n, JointState>,
    /// `pressure_bridge/state`.
    pub bridge_state: Subscription<'n, BridgeState>,
    /// Both arms' `impedance_state` (only their stamps are used).
    pub impedance_states: [Subscription<'n, ImpedanceState>; 2],
}

impl<'n> Io<'n> {
    /// Creates every endpoint; the subscriptions' QoS follow whether the plant waits
    /// for the chain ([`qos::control_input`]).
    pub fn new(node: &'n Node, plant_waits: bool) -> Result<Io<'n>, NodeError> {
        let impedance_states = [
            node.subscription(topics::IMPEDANCE_STATE[0], qos::control_input(plant_waits))?,
            node.subscription(topics::IMPEDANCE_STATE[1], qos::control_input(plant_waits))?,
        ];
        Ok(Io {
            reference: [
                node.publisher(topics::REFERENCE[0], qos::ros_default())?,
                node.publisher(topics::REFERENCE[1], qos::ros_default())?,
            ],
            phase: node.publisher(topics::TASK_PHASE, qos::ros_default())?,
            joint_states: node
                .subscription(topics::JOINT_STATES, qos::control_input(plant_waits))?,
            bridge_state: node.subscription(topics::BRIDGE_STATE, qos::ros_default())?,
            impedance_states,
        })
    }

    /// The resolved names of the published topics, for the start-up log.
    pub fn published_topics(&self) -> Vec<&str> {
        vec![
            self.reference[0].topic(),
            self.reference[1].topic(),
            self.phase.topic(),
        ]
    }

    /// Publishes both references and the phase.
    pub fn publish(&self, out: Output) {
        let Output {
            references: [left, right],
            phase,
            ..
        } = out;
        let _ = self.reference[0].publish(left);
        let _ = self.reference[1].publish(right);
        let _ = self.phase.publish(phase);
    }

    /// Messages not published so far.
    pub fn publish_failures(&self) -> u64 {
        self.reference[0].failures() + self.reference[1].failures() + self.phase.failures()
    }
}
