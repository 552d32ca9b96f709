//! The plant node's topics and endpoints.

use pneumarm_interfaces::geometry_msgs::{PoseStamped, WrenchStamped};
use pneumarm_interfaces::pneumarm_msgs::{AirSupply, ChamberPressures};
use pneumarm_interfaces::rosgraph_msgs::Clock;
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::String as RosString;
use pneumarm_interfaces::tf2_msgs::TFMessage;
use pneumarm_node::{qos, Node, NodeError, Publisher, Subscription};
use pneumarm_plant::tf_tree::TfTree;
use pneumarm_plant::{Plant, Side};
use pneumarm_ros::plant::convert::*;

/// Topic names as the node asks for them (the topic table, `pneumarm_interfaces::topics`);
/// relative ones follow the node's namespace.
pub mod topics {
    use pneumarm_interfaces::topics as table;
    use pneumarm_plant::Side;

    /// sensor_msgs/JointState, all 14 joints.
    pub const JOINT_STATES: &str = table::JOINT_STATES.relative();
    /// geometry_msgs/WrenchStamped per wrist, in the sensor frame.
    pub const WRENCH: [&str; 2] = [
        table::WRENCH.relative(Side::Left),
        table::WRENCH.relative(Side::Right),
    ];
    /// pneumarm_msgs/ChamberPressures, measured.
    pub const CHAMBER_PRESSURES: &str = table::CHAMBER_PRESSURES.relative();
    /// pneumarm_msgs/AirSupply: supply pressure, air drawn, mean flow.
    pub const AIR_SUPPLY: &str = table::AIR_SUPPLY.relative();
    /// geometry_msgs/PoseStamped of the ball in base_link.
    pub const BALL_POSE: &str = table::BALL_POSE.relative();
    /// rosgraph_msgs/Clock.
    pub const CLOCK: &str = table::CLOCK.name();
    /// tf2_msgs/TFMessage: the moving joints and the ball.
    pub const TF: &str = table::TF.name();
    /// tf2_msgs/TFMessage: the fixed joints, once, transient local.
    pub const TF_STATIC: &str = table::TF_STATIC.name();
    /// std_msgs/String with the URDF, transient local.
    pub const ROBOT_DESCRIPTION: &str = table::ROBOT_DESCRIPTION.relative();
    /// pneumarm_msgs/ChamberPressures set points (subscribed).
    pub const PRESSURE_SETPOINTS: &str = table::PRESSURE_SETPOINTS.relative();

    #[cfg(test)]
    mod tests {
        /// The names as the node asked for them before the table.
        #[test]
        fn names_as_before() {
            assert_eq!(super::JOINT_STATES, "joint_states");
            assert_eq!(super::WRENCH, ["left_arm/wrench", "right_arm/wrench"]);
            assert_eq!(super::CHAMBER_PRESSURES, "chamber_pressures");
            assert_eq!(super::AIR_SUPPLY, "air_supply");
            assert_eq!(super::BALL_POSE, "ball/pose");
            assert_eq!(super::CLOCK, "/clock");
            assert_eq!(super::TF, "/tf");
            assert_eq!(super::TF_STATIC, "/tf_static");
            assert_eq!(super::ROBOT_DESCRIPTION, "robot_description");
            assert_eq!(super::PRESSURE_SETPOINTS, "pressure_setpoints");
        }
    }
}

/// The node's publishers and its set-point subscription.
pub struct Io<'n> {
    joint_states: Publisher<'n, JointState>,
    wrench: [Publisher<'n, WrenchStamped>; 2],
    chamber_pressures: Publisher<'n, ChamberPressures>,
    air_supply: Publisher<'n, AirSupply>,
    /// The air drawn at the last `air_supply` publication: (time s, normal litres), and the
    /// flow it carried (Nl/min).
    air_last: (f64, f64, f64),
    ball_pose: Publisher<'n, PoseStamped>,
    clock: Option<Publisher<'n, Clock>>,
    tf: Publisher<'n, TFMessage>,
    tf_static: Publisher<'n, TFMessage>,
    tree: TfTree,
    robot_description: Publisher<'n, RosString>,
    /// `/pressure_setpoints`.
    pub setpoints: Subscription<'n, ChamberPressures>,
}

impl<'n> Io<'n> {
    /// Creates every endpoint. Every publisher is reliable (it matches reliable and
    /// best-effort subscribers alike), but `/clock`, which is best effort as rclcpp's
    /// `ClockQoS`.
    /// `tree` gives the frames of `/tf` and `/tf_static`.
    pub fn new(node: &'n Node, publish_clock: bool, tree: TfTree) -> Result<Io<'n>, NodeError> {
        Ok(Io {
            joint_states: node.publisher(topics::JOINT_STATES, qos::ros_default())?,
            wrench: [
                node.publisher(topics::WRENCH[0], qos::ros_default())?,
                node.publisher(topics::WRENCH[1], qos::ros_default())?,
            ],
            chamber_pressures: node.publisher(topics::CHAMBER_PRESSURES, qos::ros_default())?,
            air_supply: node.publisher(topics::AIR_SUPPLY, qos::ros_default())?,
            // The start: no air drawn at t = 0.
            air_last: (0.0, 0.0, 0.0),
            ball_pose: node.publisher(topics::BALL_POSE, qos::ros_default())?,
            clock: if publish_clock {
                Some(node.publisher(topics::CLOCK, qos::clock())?)
            } else {
                None
            },
            // tf2_ros's broadcaster QoS: reliable, volatile, keep last 100.
            tf: node.publisher(topics::TF, qos::reliable(100))?,
            // tf2_ros's static broadcaster QoS (robot_state_publisher's too): reliable,
            // transient local, keep last 1; a late subscriber asking transient local gets it.
            tf_static: node.publisher(topics::TF_STATIC, qos::transient_local_latched())?,
            tree,
            robot_description: node
                .publisher(topics::ROBOT_DESCRIPTION, qos::transient_local_latched())?,
            setpoints: node.subscription(topics::PRESSURE_SETPOINTS, qos::reliable(10))?,
        })
    }

    /// The resolved joint-state topic.
    pub fn joint_states_topic(&self) -> String {
        self.joint_states.topic().to_string()
    }

    /// The resolved names of the published topics, for the start-up log.
    pub fn published_topics(&self) -> Vec<&str> {
        let mut t = vec![
            self.joint_states.topic(),
            self.wrench[0].topic(),
            self.wrench[1].topic(),
            self.chamber_pressures.topic(),
            self.air_supply.topic(),
            self.ball_pose.topic(),
            self.tf.topic(),
            self.tf_static.topic(),
            self.robot_description.topic(),
        ];
        if let Some(c) = &self.clock {
            t.push(c.topic());
        }
        t
    }

    /// Publishes the URDF and the fixed joints' transforms (once; late subscribers get them
    /// from DDS), stamped `time_s` as robot_state_publisher stamps its static transforms with
    /// the time it sends them.
    pub fn publish_description(&self, urdf: &str, time_s: f64) {
        let _ = self.robot_description.publish(RosString {
            data: urdf.to_string(),
        });
        let stamp = pneumarm_node::time::time_from_secs(time_s);
        let _ = self.tf_static.publish(TFMessage {
            transforms: self
                .tree
                .static_transforms()
                .iter()
                .map(|t| joint_transform(t, &stamp))
                .collect(),
        });
    }

    /// Publishes the plant's state stamped with its simulated time.
    pub fn publish_state(&mut self, plant: &Plant) {
        let stamp = pneumarm_node::time::time_from_secs(plant.time_s());
        if let Some(c) = &self.clock {
            let _ = c.publish(Clock {
                clock: stamp.clone(),
            });
        }
        let _ = self.joint_states.publish(joint_state(plant, &stamp));
        for side in Side::BOTH {
            let _ = self.wrench[side as usize].publish(wrench(plant, side, &stamp));
        }
        let _ = self
            .chamber_pressures
            .publish(chamber_pressures(plant, &stamp));
        let air = air_supply(plant, &stamp, self.air_last);
        if plant.time_s() > self.air_last.0 {
            self.air_last = (
                plant.time_s(),
                air.consumed_normal_litres,
                air.flow_normal_litres_per_min,
            );
        }
        let _ = self.air_supply.publish(air);
        let _ = self.ball_pose.publish(PoseStamped {
            header: header(&stamp, BASE_FRAME),
            pose: pose(&plant.ball_pose()),
        });
        let _ = self.tf.publish(tf(&self.tree, plant, &stamp));
    }

    /// Messages not published so far, over every publisher.
    pub fn publish_failures(&self) -> u64 {
        let mut n = self.joint_states.failures()
            + self.wrench[0].failures()
            + self.wrench[1].failures()
            + self.chamber_pressures.failures()
            + self.air_supply.failures()
            + self.ball_pose.failures()
            + self.tf.failures()
            + self.tf_static.failures()
            + self.robot_description.failures();
        if let Some(c) = &self.clock {
            n += c.failures();
        }
        n
    }
}
