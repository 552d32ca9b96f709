//! The ball_task node's topics and the messages it builds from the core.

use nalgebra::UnitQuaternion;
use pneumarm_description::{pick_by_name, Column, PickError, ARM_JOINTS, JOINTS};
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::geometry_msgs::{Point, Pose, Quaternion, Twist, Vector3, Wrench};
use pneumarm_interfaces::pneumarm_msgs::{
    BridgeState, ImpedanceReference, ImpedanceState, TaskPhase,
};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::Header;
use pneumarm_model::JointVector;
use pneumarm_node::{qos, Node, NodeError, Publisher, Subscription};
use pneumarm_task::{HandReference, Side, TaskSample};

/// The frame of the references.
pub const BASE_FRAME: &str = "base_link";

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
    /// Creates every endpoint; the subscriptions' QoS follow the mode
    /// ([`qos::control_input`]).
    pub fn new(node: &'n Node, lock_step: bool) -> Result<Io<'n>, NodeError> {
        let impedance_states = [
            node.subscription(topics::IMPEDANCE_STATE[0], qos::control_input(lock_step))?,
            node.subscription(topics::IMPEDANCE_STATE[1], qos::control_input(lock_step))?,
        ];
        Ok(Io {
            reference: [
                node.publisher(topics::REFERENCE[0], qos::ros_default())?,
                node.publisher(topics::REFERENCE[1], qos::ros_default())?,
            ],
            phase: node.publisher(topics::TASK_PHASE, qos::ros_default())?,
            joint_states: node.subscription(topics::JOINT_STATES, qos::control_input(lock_step))?,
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

    /// Publishes both references and the phase, stamped `stamp`; `t0_s` is the task's start
    /// on the same clock (for the phase's start time).
    pub fn publish(&self, sample: &TaskSample, stamp: &Time, t0_s: f64) {
        for side in Side::BOTH {
            let msg = reference(sample.hand(side), stamp);
            let _ = self.reference[side as usize].publish(msg);
        }
        let _ = self.phase.publish(TaskPhase {
            header: header(stamp),
            phase: sample.phase.code(),
            label: sample.phase.label().to_string(),
            phase_start: pneumarm_node::time::time_from_secs(t0_s + sample.phase_start_s),
            progress: sample.progress,
        });
    }

    /// Messages not published so far.
    pub fn publish_failures(&self) -> u64 {
        self.reference[0].failures() + self.reference[1].failures() + self.phase.failures()
    }
}

fn header(stamp: &Time) -> Header {
    Header {
        stamp: stamp.clone(),
        frame_id: BASE_FRAME.to_string(),
    }
}

fn vector3(x: f64, y: f64, z: f64) -> Vector3 {
    Vector3 { x, y, z }
}

/// One hand's reference as the message.
pub fn reference(h: &HandReference, stamp: &Time) -> ImpedanceReference {
    let p = h.pose.translation.vector;
    let q = UnitQuaternion::from_rotation_matrix(&h.pose.rotation);
    let (v, f, l) = (&h.twist, &h.force_ref, &h.load_wrench);
    ImpedanceReference {
        header: header(stamp),
        pose: Pose {
            position: Point {
                x: p.x,
                y: p.y,
                z: p.z,
            },
            orientation: Quaternion {
                x: q.i,
                y: q.j,
                z: q.k,
                w: q.w,
            },
        },
        twist: Twist {
            linear: vector3(v[0], v[1], v[2]),
            angular: vector3(v[3], v[4], v[5]),
        },
        force_ref: Wrench {
            force: vector3(f[0], f[1], f[2]),
            torque: vector3(f[3], f[4], f[5]),
        },
        accel: h.accel.into(),
        load_wrench: Wrench {
            force: vector3(l[0], l[1], l[2]),
            torque: vector3(l[3], l[4], l[5]),
        },
    }
}

/// Picks both arms' joint angles out of a joint-state message by name.
#[derive(Debug, Clone)]
pub struct JointPicker {
    names: [String; JOINTS],
}

impl JointPicker {
    /// For both arms' joints.
    pub fn new() -> JointPicker {
        JointPicker {
            names: pneumarm_description::joint_names(),
        }
    }

    /// Both arms' angles (left, right), or why not: every joint must be there once, with a
    /// finite position.
    pub fn pick(&self, msg: &JointState) -> Result<[JointVector; 2], String> {
        let [q] = pick_by_name(
            &self.names,
            &msg.name,
            [Column::required("positions", &msg.position)],
        )
        .map_err(|e| match e {
            PickError::WrongLength {
                column,
                names,
                values,
            } => format!("{names} names but {values} {column}"),
            PickError::Missing(n) => format!("no joint {n}"),
            PickError::Duplicate(n) => format!("joint {n} twice"),
            PickError::NotFinite { name, value, .. } => format!("joint {name} at {value}"),
        })?;
        Ok(Side::BOTH.map(|s| {
            let base = s.index() * ARM_JOINTS;
            JointVector::from_column_slice(&q[base..base + ARM_JOINTS])
        }))
    }
}
