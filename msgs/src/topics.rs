//! The suite's topics in one table: each topic's name, message type and QoS, typed, for every
//! node, the recorder, the launcher, the report and the `pneumarm` tool (docs/TOPICS.md is
//! tested against it). DDS-free: the QoS is a description here ([`TopicQos`]), which
//! `pneumarm_node::qos::profile` turns into ros2-client's profile.
//!
//! Names are absolute, as `ros2 topic list` shows them with the default namespaces. A node
//! that asks for a topic by a relative name (so that `-r __ns:=…` moves it) takes
//! [`Topic::relative`], or for an arm's topic [`ArmTopic::leaf`] inside the arm's namespace
//! (the controllers) or [`ArmTopic::relative`] from the root (the plant, the task).
//!
//! ```
//! use pneumarm_interfaces::topics::{self, TopicQos};
//! use pneumarm_description::Side;
//!
//! assert_eq!(topics::JOINT_STATES.name(), "/joint_states");
//! assert_eq!(topics::JOINT_STATES.relative(), "joint_states");
//! assert_eq!(topics::JOINT_STATES.type_name(), "sensor_msgs/msg/JointState");
//! assert_eq!(topics::CLOCK.qos(), TopicQos::CLOCK);
//! assert_eq!(topics::WRENCH.name(Side::Right), "/right_arm/wrench");
//! assert_eq!(topics::WRENCH.leaf(), "wrench");
//! ```

use std::marker::PhantomData;

use pneumarm_description::Side;

use crate::diagnostic_msgs::DiagnosticArray;
use crate::geometry_msgs::{PoseStamped, WrenchStamped};
use crate::pneumarm_msgs::{
    AirSupply, BridgeState, ChamberPressures, ImpedanceReference, ImpedanceState, PressureCommand,
    SacState, TaskPhase,
};
use crate::rosgraph_msgs::Clock;
use crate::sensor_msgs::JointState;
use crate::std_msgs::{Bool, String as RosString};
use crate::tf2_msgs::TFMessage;
use crate::RosMessage;

/// Whether samples are resent until acknowledged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum QosReliability {
    /// Reliable.
    Reliable,
    /// Best effort.
    BestEffort,
}

/// Whether a late subscriber gets what was published before it joined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum QosDurability {
    /// Volatile.
    Volatile,
    /// Transient local: the publisher keeps its last `depth` samples for late subscribers.
    TransientLocal,
}

/// A topic's QoS: reliability, durability and keep-last depth (nothing else is set).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TopicQos {
    /// Reliability.
    pub reliability: QosReliability,
    /// Durability.
    pub durability: QosDurability,
    /// History depth (keep last).
    pub depth: usize,
}

impl TopicQos {
    /// **default**, `rmw_qos_profile_default`: reliable, volatile, keep last 10.
    pub const DEFAULT: TopicQos = TopicQos::reliable(10);
    /// **sensor**, `rmw_qos_profile_sensor_data`: best effort, volatile, keep last 5.
    pub const SENSOR: TopicQos = TopicQos {
        reliability: QosReliability::BestEffort,
        durability: QosDurability::Volatile,
        depth: 5,
    };
    /// **latched**: reliable, transient local, keep last 1.
    pub const LATCHED: TopicQos = TopicQos {
        reliability: QosReliability::Reliable,
        durability: QosDurability::TransientLocal,
        depth: 1,
    };
    /// **clock**, rclcpp's `ClockQoS`: best effort, volatile, keep last 1.
    pub const CLOCK: TopicQos = TopicQos {
        reliability: QosReliability::BestEffort,
        durability: QosDurability::Volatile,
        depth: 1,
    };

    /// Reliable, volatile, keep last `depth`.
    pub const fn reliable(depth: usize) -> TopicQos {
        TopicQos {
            reliability: QosReliability::Reliable,
            durability: QosDurability::Volatile,
            depth,
        }
    }

    /// Reliable and volatile: every sample published is repaired until received, and only
    /// live ones go to a reader (not a latched topic's kept sample, nor a best-effort stream).
    pub fn is_reliable_volatile(&self) -> bool {
        self.reliability == QosReliability::Reliable && self.durability == QosDurability::Volatile
    }

    /// As docs/TOPICS.md writes it: the profile's name (`default`, `sensor`, `latched`,
    /// `clock`), or `reliable, volatile, keep last 1000`.
    pub fn describe(&self) -> String {
        for (name, q) in [
            ("default", TopicQos::DEFAULT),
            ("sensor", TopicQos::SENSOR),
            ("latched", TopicQos::LATCHED),
            ("clock", TopicQos::CLOCK),
        ] {
            if *self == q {
                return name.to_string();
            }
        }
        let reliability = match self.reliability {
            QosReliability::Reliable => "reliable",
            QosReliability::BestEffort => "best effort",
        };
        let durability = match self.durability {
            QosDurability::Volatile => "volatile",
            QosDurability::TransientLocal => "transient local",
        };
        format!("{reliability}, {durability}, keep last {}", self.depth)
    }

    /// The QoS of [`TopicQos::describe`]'s text (the names, or the spelled-out form), or
    /// `None`.
    pub fn parse(text: &str) -> Option<TopicQos> {
        match text.trim() {
            "default" => return Some(TopicQos::DEFAULT),
            "sensor" => return Some(TopicQos::SENSOR),
            "latched" => return Some(TopicQos::LATCHED),
            "clock" => return Some(TopicQos::CLOCK),
            _ => {}
        }
        let parts: Vec<&str> = text.split(',').map(str::trim).collect();
        let [r, d, h] = parts[..] else { return None };
        Some(TopicQos {
            reliability: match r {
                "reliable" => QosReliability::Reliable,
                "best effort" => QosReliability::BestEffort,
                _ => return None,
            },
            durability: match d {
                "volatile" => QosDurability::Volatile,
                "transient local" => QosDurability::TransientLocal,
                _ => return None,
            },
            depth: h.strip_prefix("keep last ")?.parse().ok()?,
        })
    }
}

/// `name` without its leading `/` (every name of the table has one; a test checks it).
const fn without_root(name: &'static str) -> &'static str {
    let (_, rest) = name.as_bytes().split_at(1);
    match std::str::from_utf8(rest) {
        Ok(s) => s,
        Err(_) => panic!("a topic name is UTF-8"),
    }
}

/// A topic of the whole graph: its absolute name, its type `M` and its QoS.
pub struct Topic<M> {
    name: &'static str,
    qos: TopicQos,
    _type: PhantomData<fn() -> M>,
}

impl<M> Clone for Topic<M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for Topic<M> {}

impl<M> std::fmt::Debug for Topic<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Topic")
            .field("name", &self.name)
            .field("qos", &self.qos)
            .finish()
    }
}

impl<M> Topic<M> {
    /// A topic named `name` (absolute, with the leading `/`).
    pub const fn new(name: &'static str, qos: TopicQos) -> Topic<M> {
        Topic {
            name,
            qos,
            _type: PhantomData,
        }
    }

    /// The absolute name, e.g. `/joint_states`.
    pub const fn name(&self) -> &'static str {
        self.name
    }

    /// The name relative to the root namespace, e.g. `joint_states`: what a node asks for to
    /// have `-r __ns:=…` move it.
    pub const fn relative(&self) -> &'static str {
        without_root(self.name)
    }

    /// The QoS.
    pub const fn qos(&self) -> TopicQos {
        self.qos
    }
}

impl<M: RosMessage> Topic<M> {
    /// The ROS 2 type name, e.g. `sensor_msgs/msg/JointState`.
    pub fn type_name(&self) -> String {
        M::type_name()
    }

    /// Name, type and QoS as data.
    pub fn info(&self) -> TopicInfo {
        TopicInfo {
            name: self.name,
            type_name: M::type_name(),
            qos: self.qos,
        }
    }
}

/// A topic each arm has one of, in its namespace (`/left_arm/…`, `/right_arm/…`).
pub struct ArmTopic<M> {
    leaf: &'static str,
    names: [&'static str; 2],
    qos: TopicQos,
    _type: PhantomData<fn() -> M>,
}

impl<M> Clone for ArmTopic<M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for ArmTopic<M> {}

impl<M> std::fmt::Debug for ArmTopic<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArmTopic")
            .field("names", &self.names)
            .field("qos", &self.qos)
            .finish()
    }
}

impl<M> ArmTopic<M> {
    /// The topic `leaf` of each arm: `names` are its absolute names, left then right (a test
    /// checks them against `leaf` and [`Side::namespace`]).
    const fn new(leaf: &'static str, names: [&'static str; 2], qos: TopicQos) -> ArmTopic<M> {
        ArmTopic {
            leaf,
            names,
            qos,
            _type: PhantomData,
        }
    }

    /// The name inside the arm's namespace, e.g. `wrench`: what the arm's own nodes ask for.
    pub const fn leaf(&self) -> &'static str {
        self.leaf
    }

    /// The absolute name of `side`'s, e.g. `/left_arm/wrench`.
    pub const fn name(&self, side: Side) -> &'static str {
        match side {
            Side::Left => self.names[0],
            Side::Right => self.names[1],
        }
    }

    /// `side`'s name relative to the root namespace, e.g. `left_arm/wrench`.
    pub const fn relative(&self, side: Side) -> &'static str {
        without_root(self.name(side))
    }

    /// Both arms' absolute names, left then right.
    pub const fn names(&self) -> [&'static str; 2] {
        self.names
    }

    /// The QoS.
    pub const fn qos(&self) -> TopicQos {
        self.qos
    }

    /// One arm's topic as a [`Topic`].
    pub const fn of(&self, side: Side) -> Topic<M> {
        Topic::new(self.name(side), self.qos)
    }
}

impl<M: RosMessage> ArmTopic<M> {
    /// The ROS 2 type name.
    pub fn type_name(&self) -> String {
        M::type_name()
    }
}

/// A topic's name, type and QoS as plain data.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// The absolute name.
    pub name: &'static str,
    /// The ROS 2 type name, e.g. `sensor_msgs/msg/JointState`.
    pub type_name: String,
    /// The QoS.
    pub qos: TopicQos,
}

/// `/clock`: the simulated time (the plant; `pneumarm bag play --clock`).
pub const CLOCK: Topic<Clock> = Topic::new("/clock", TopicQos::CLOCK);
/// `/joint_states`: all 14 joints (the plant).
pub const JOINT_STATES: Topic<JointState> = Topic::new("/joint_states", TopicQos::DEFAULT);
/// `/{side}_arm/wrench`: a wrist's sensed wrench, in its sensor frame (the plant).
pub const WRENCH: ArmTopic<WrenchStamped> = ArmTopic::new(
    "wrench",
    ["/left_arm/wrench", "/right_arm/wrench"],
    TopicQos::DEFAULT,
);
/// `/chamber_pressures`: measured, absolute Pa (the plant).
pub const CHAMBER_PRESSURES: Topic<ChamberPressures> =
    Topic::new("/chamber_pressures", TopicQos::DEFAULT);
/// `/air_supply`: supply pressure, air drawn, mean flow (the plant).
pub const AIR_SUPPLY: Topic<AirSupply> = Topic::new("/air_supply", TopicQos::DEFAULT);
/// `/ball/pose`: the ball in base_link (the plant).
pub const BALL_POSE: Topic<PoseStamped> = Topic::new("/ball/pose", TopicQos::DEFAULT);
/// `/tf`: the moving joints and the ball (the plant; its writer keeps the last 100, as
/// tf2_ros's broadcaster does: a writer's own depth, which matching does not see).
pub const TF: Topic<TFMessage> = Topic::new("/tf", TopicQos::DEFAULT);
/// `/tf_static`: the fixed joints, once (the plant).
pub const TF_STATIC: Topic<TFMessage> = Topic::new("/tf_static", TopicQos::LATCHED);
/// `/robot_description`: the URDF (the plant).
pub const ROBOT_DESCRIPTION: Topic<RosString> = Topic::new("/robot_description", TopicQos::LATCHED);
/// `/{side}_arm/impedance_reference`: y_d, ẏ_d, ÿ_d, F* of a hand (the task).
pub const IMPEDANCE_REFERENCE: ArmTopic<ImpedanceReference> = ArmTopic::new(
    "impedance_reference",
    [
        "/left_arm/impedance_reference",
        "/right_arm/impedance_reference",
    ],
    TopicQos::DEFAULT,
);
/// `/task_phase` (the task).
pub const TASK_PHASE: Topic<TaskPhase> = Topic::new("/task_phase", TopicQos::DEFAULT);
/// `/{side}_arm/impedance_state`: θ_m, θ̇_m and the model's signals (an impedance
/// controller).
pub const IMPEDANCE_STATE: ArmTopic<ImpedanceState> = ArmTopic::new(
    "impedance_state",
    ["/left_arm/impedance_state", "/right_arm/impedance_state"],
    TopicQos::DEFAULT,
);
/// `/{side}_arm/pressure_command`: ΔPc per twin cylinder (a SAC controller).
pub const PRESSURE_COMMAND: ArmTopic<PressureCommand> = ArmTopic::new(
    "pressure_command",
    ["/left_arm/pressure_command", "/right_arm/pressure_command"],
    TopicQos::DEFAULT,
);
/// `/{side}_arm/sac_state` (a SAC controller).
pub const SAC_STATE: ArmTopic<SacState> = ArmTopic::new(
    "sac_state",
    ["/left_arm/sac_state", "/right_arm/sac_state"],
    TopicQos::DEFAULT,
);
/// `/pressure_setpoints`: the chambers' set points, absolute Pa (the bridge).
pub const PRESSURE_SETPOINTS: Topic<ChamberPressures> =
    Topic::new("/pressure_setpoints", TopicQos::DEFAULT);
/// `/pressure_bridge/state`: mode, counters, set points (the bridge).
pub const BRIDGE_STATE: Topic<BridgeState> =
    Topic::new("/pressure_bridge/state", TopicQos::DEFAULT);
/// `/diagnostics`: each node's counts of refused input; the recorder's per topic.
pub const DIAGNOSTICS: Topic<DiagnosticArray> = Topic::new("/diagnostics", TopicQos::reliable(10));
/// `/emergency_stop`: true stops (latched in the bridge), false releases (an operator).
pub const EMERGENCY_STOP: Topic<Bool> = Topic::new("/emergency_stop", TopicQos::DEFAULT);

/// Every topic of the table, in docs/TOPICS.md's order, each arm's left then right.
pub fn all() -> Vec<TopicInfo> {
    let arm = |t: &dyn Fn(Side) -> TopicInfo| Side::BOTH.map(t);
    let mut v = vec![CLOCK.info(), JOINT_STATES.info()];
    v.extend(arm(&|s| WRENCH.of(s).info()));
    v.extend([
        CHAMBER_PRESSURES.info(),
        AIR_SUPPLY.info(),
        BALL_POSE.info(),
        TF.info(),
        TF_STATIC.info(),
        ROBOT_DESCRIPTION.info(),
    ]);
    v.extend(arm(&|s| IMPEDANCE_REFERENCE.of(s).info()));
    v.push(TASK_PHASE.info());
    v.extend(arm(&|s| IMPEDANCE_STATE.of(s).info()));
    v.extend(arm(&|s| PRESSURE_COMMAND.of(s).info()));
    v.extend(arm(&|s| SAC_STATE.of(s).info()));
    v.extend([
        PRESSURE_SETPOINTS.info(),
        BRIDGE_STATE.info(),
        DIAGNOSTICS.info(),
        EMERGENCY_STOP.info(),
    ]);
    v
}

/// The table's entry of an absolute name.
pub fn find(name: &str) -> Option<TopicInfo> {
    all().into_iter().find(|t| t.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_arm<M>(t: &ArmTopic<M>) {
        for side in Side::BOTH {
            assert_eq!(
                t.name(side),
                format!("/{}/{}", side.namespace(), t.leaf()),
                "{t:?}"
            );
            assert_eq!(t.relative(side), &t.name(side)[1..]);
        }
    }

    #[test]
    fn arm_names_follow_the_namespaces() {
        check_arm(&WRENCH);
        check_arm(&IMPEDANCE_REFERENCE);
        check_arm(&IMPEDANCE_STATE);
        check_arm(&PRESSURE_COMMAND);
        check_arm(&SAC_STATE);
    }

    #[test]
    fn names_are_absolute_and_unique() {
        let all = all();
        let mut names: Vec<&str> = all.iter().map(|t| t.name).collect();
        assert!(names
            .iter()
            .all(|n| n.starts_with('/') && !n.ends_with('/')));
        names.sort();
        names.dedup();
        assert_eq!(names.len(), all.len());
        assert_eq!(
            find("/pressure_bridge/state").unwrap().type_name,
            "pneumarm_msgs/msg/BridgeState"
        );
        assert_eq!(find("/nothing"), None);
    }

    #[test]
    fn qos_text_both_ways() {
        for q in [
            TopicQos::DEFAULT,
            TopicQos::SENSOR,
            TopicQos::LATCHED,
            TopicQos::CLOCK,
            TopicQos::reliable(1000),
            TopicQos {
                reliability: QosReliability::BestEffort,
                durability: QosDurability::TransientLocal,
                depth: 3,
            },
        ] {
            assert_eq!(TopicQos::parse(&q.describe()), Some(q), "{q:?}");
        }
        assert_eq!(TopicQos::DEFAULT.describe(), "default");
        assert_eq!(
            TopicQos::parse("reliable, volatile, keep last 10"),
            Some(TopicQos::DEFAULT)
        );
        assert_eq!(TopicQos::parse("reliable"), None);
        assert_eq!(TopicQos::parse("reliable, volatile, keep all"), None);
    }
}
