//! QoS presets, named for what they are. ros2-client's own defaults (subscriptions best
//! effort depth 1, publishers reliable depth 1) are not ROS 2's: always pass one of these, or
//! a profile built on purpose.
//!
//! A reliable publisher in RustDDS blocks when its send window of unacknowledged samples is
//! full; every preset here sets [`WhenFull::Fail`] so that `publish` never stalls a control
//! loop: the sample is dropped and the publisher counts it instead.

use pneumarm_interfaces::topics::{QosDurability, QosReliability, TopicQos};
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

/// The profile of a topic table's QoS (`pneumarm_interfaces::topics`): the table's
/// **default**, **sensor**, **latched** and **clock** are [`ros_default`], [`sensor_data`],
/// [`transient_local_latched`] and [`clock`].
pub const fn profile(q: TopicQos) -> QosProfile {
    let reliability = match q.reliability {
        QosReliability::Reliable => Reliability::Reliable {
            when_full: WhenFull::Fail,
        },
        QosReliability::BestEffort => Reliability::BestEffort,
    };
    let durability = match q.durability {
        QosDurability::Volatile => Durability::Volatile,
        QosDurability::TransientLocal => Durability::TransientLocal,
    };
    BASE.reliability(reliability)
        .durability(durability)
        .history(History::KeepLast { depth: q.depth })
}

/// A control loop's periodic input (joint states, wrenches, references, controller states,
/// pressure commands), as its subscriber asks for it.
///
/// When the plant waits for the chain (a lock-step experiment, `--lock-step --no-clock`:
/// [`crate::runtime::Context::plant_waits`]) every stamp is a step the chain waits for:
/// reliable, the [`ros_default`] profile. Beside a real-time plant (a node's timer mode, or
/// `--lock-step` with the plant's clock, as the launcher's `--real-time` runs the chain)
/// best effort, keep last 10 (`rmw_qos_profile_sensor_data`'s reliability): the plant does
/// not wait, only the newest sample is of use, and a reliable reader hands on no sample
/// after a lost one until the writer has repaired it (in order, one heartbeat and ACKNACK
/// round or more: 100 ms when the repair is lost too), so one lost packet would stall a
/// loop for ten periods or more and then deliver a burst of stale samples. Best effort
/// loses the one sample. The writers stay reliable: a best-effort reader matches a reliable
/// writer, and the recorder still gets every sample.
pub const fn control_input(plant_waits: bool) -> QosProfile {
    if plant_waits {
        ros_default()
    } else {
        BASE.reliability(Reliability::BestEffort)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tables_qos_are_the_presets() {
        assert_eq!(profile(TopicQos::DEFAULT), ros_default());
        assert_eq!(profile(TopicQos::SENSOR), sensor_data());
        assert_eq!(profile(TopicQos::LATCHED), transient_local_latched());
        assert_eq!(profile(TopicQos::CLOCK), clock());
        assert_eq!(profile(TopicQos::reliable(100)), reliable(100));
        let other = TopicQos {
            reliability: QosReliability::BestEffort,
            durability: QosDurability::TransientLocal,
            depth: 3,
        };
        assert_eq!(
            profile(other),
            clock()
                .durability(Durability::TransientLocal)
                .history(History::KeepLast { depth: 3 })
        );
    }

    #[test]
    fn control_inputs_are_reliable_in_lock_step_and_best_effort_in_real_time() {
        let lock_step = control_input(true);
        assert!(matches!(
            lock_step.reliability,
            Reliability::Reliable {
                when_full: WhenFull::Fail
            }
        ));
        let real_time = control_input(false);
        assert!(matches!(real_time.reliability, Reliability::BestEffort));
        // Only the reliability differs: volatile, keep last 10 in both.
        for q in [lock_step, real_time] {
            assert!(matches!(q.history, History::KeepLast { depth: 10 }));
            assert!(matches!(q.durability, Durability::Volatile));
        }
    }
}
