//! The QoS a topic's publishers offer, as rosbag2 stores it: the `offered_qos_profiles`
//! YAML string of `metadata.yaml` (version 8) and of the MCAP channel's metadata.

/// Whether samples are resent until acknowledged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Reliability {
    /// Reliable (rmw enum value 1).
    Reliable,
    /// Best effort (rmw enum value 2).
    BestEffort,
}

/// Whether late subscribers get samples published before they joined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Durability {
    /// Transient local (rmw enum value 1): the publisher keeps its last `depth` samples.
    TransientLocal,
    /// Volatile (rmw enum value 2).
    Volatile,
}

/// One publisher's offered QoS: reliability, durability and keep-last depth. Deadline,
/// lifespan and liveliness lease are not set (written as 0 s, rmw's "unspecified", which
/// means the default, infinite, in Humble and Jazzy alike); liveliness is automatic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct OfferedQos {
    /// Reliability.
    pub reliability: Reliability,
    /// Durability.
    pub durability: Durability,
    /// History depth (keep last).
    pub depth: u32,
}

impl OfferedQos {
    /// `rmw_qos_profile_default`: reliable, volatile, keep last 10.
    pub const fn ros_default() -> OfferedQos {
        OfferedQos {
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
            depth: 10,
        }
    }

    /// Latched topics (`/robot_description`): reliable, transient local, keep last 1.
    pub const fn latched() -> OfferedQos {
        OfferedQos {
            reliability: Reliability::Reliable,
            durability: Durability::TransientLocal,
            depth: 1,
        }
    }

    /// rclcpp's `ClockQoS` (`/clock`): best effort, volatile, keep last 1.
    pub const fn clock() -> OfferedQos {
        OfferedQos {
            reliability: Reliability::BestEffort,
            durability: Durability::Volatile,
            depth: 1,
        }
    }

    /// `rmw_qos_profile_sensor_data`: best effort, volatile, keep last 5.
    pub const fn sensor_data() -> OfferedQos {
        OfferedQos {
            reliability: Reliability::BestEffort,
            durability: Durability::Volatile,
            depth: 5,
        }
    }

    /// The YAML entry of this profile in rosbag2's version-8 spelling (integer enums), as one
    /// item of a sequence.
    fn yaml_item(&self) -> String {
        let reliability = match self.reliability {
            Reliability::Reliable => 1,
            Reliability::BestEffort => 2,
        };
        let durability = match self.durability {
            Durability::TransientLocal => 1,
            Durability::Volatile => 2,
        };
        let zero = "\n    sec: 0\n    nsec: 0";
        format!(
            "- history: 1\n  depth: {}\n  reliability: {reliability}\n  durability: {durability}\n  \
             deadline:{zero}\n  lifespan:{zero}\n  liveliness: 1\n  liveliness_lease_duration:{zero}\n  \
             avoid_ros_namespace_conventions: false",
            self.depth
        )
    }
}

/// The `offered_qos_profiles` string for a topic with these publishers' profiles: a YAML
/// sequence with integer enums (rosbag2 metadata version 8), or `""` for none. The same
/// string must go into `metadata.yaml` and the MCAP channel, or rosbags drops the topic.
pub fn offered_qos_profiles(profiles: &[OfferedQos]) -> String {
    profiles
        .iter()
        .map(OfferedQos::yaml_item)
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaml_parses_with_integer_enums() {
        let s = offered_qos_profiles(&[OfferedQos::ros_default(), OfferedQos::clock()]);
        let v: serde_norway::Value = serde_norway::from_str(&s).unwrap();
        let items = v.as_sequence().unwrap();
        assert_eq!(items.len(), 2);
        assert_eq!(items[0]["history"].as_u64(), Some(1));
        assert_eq!(items[0]["depth"].as_u64(), Some(10));
        assert_eq!(items[0]["reliability"].as_u64(), Some(1));
        assert_eq!(items[0]["durability"].as_u64(), Some(2));
        assert_eq!(items[1]["reliability"].as_u64(), Some(2));
        assert_eq!(items[1]["deadline"]["nsec"].as_u64(), Some(0));
        assert_eq!(
            items[1]["avoid_ros_namespace_conventions"].as_bool(),
            Some(false)
        );
        let latched: serde_norway::Value =
            serde_norway::from_str(&offered_qos_profiles(&[OfferedQos::latched()])).unwrap();
        assert_eq!(latched[0]["durability"].as_u64(), Some(1));
        assert_eq!(offered_qos_profiles(&[]), "");
    }
}
