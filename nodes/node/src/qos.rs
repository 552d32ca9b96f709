//! QoS presets, named for what they are. ros2-client's own defaults (subscriptions best
//! effort depth 1, publishers reliable depth 1) are not ROS 2's: always pass one of these, or
//! a profile built on purpose.
//!
//! A reliable publisher in RustDDS blocks when its send window of unacknowledged samples is
//! full; every preset here sets [`WhenFull::Fail`] so that `publish` never stalls a control
//! loop: the sample is dropped and the publisher counts it instead.

use ros2_client::qos::{Durability, History, Liveliness, QosProfile, Reliability, WhenFull};

const BASE: QosProfile = QosProfile {
    reliability: Reliability::Reliable {
        when_full: WhenFull::Fail,
    },
    durability: Durability::Volatile,
    history: History::KeepLast { depth: 10 },
    deadline: None,
    lifespan: None,
    liveliness: Liveliness::Automatic,
    liveliness_lease: None,
};

/// ROS 2's default (`rmw_qos_profile_default`): reliable, volatile, keep last 10.
pub const fn ros_default() -> QosProfile {
    BASE
}

/// `rmw_qos_profile_sensor_data`: best effort, volatile, keep last 5.
pub const fn sensor_data() -> QosProfile {
    BASE.reliability(Reliability::BestEffort)
        .history(History::KeepLast { depth: 5 })
}

/// Latched topics such as `/robot_description`: reliable, transient local, keep last 1. A
/// late subscriber gets the last sample, if it asks for transient local too.
pub const fn transient_local_latched() -> QosProfile {
    BASE.durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// `/clock` as rclcpp's `ClockQoS`: the sensor-data profile at depth 1, i.e. best effort,
/// volatile, keep last 1.
pub const fn clock() -> QosProfile {
    BASE.reliability(Reliability::BestEffort)
        .history(History::KeepLast { depth: 1 })
}

/// Reliable, volatile, keep last `depth`: commands and set points that must not be lost
/// between two live nodes.
pub const fn reliable(depth: usize) -> QosProfile {
    BASE.history(History::KeepLast { depth })
}
