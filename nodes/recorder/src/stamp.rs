//! The time a message carries: what the recorder stores as its publish time.

use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::geometry_msgs::{PoseStamped, TwistStamped, WrenchStamped};
use pneumarm_interfaces::pneumarm_msgs::{
    AirSupply, BridgeState, ChamberPressures, ImpedanceReference, ImpedanceState, PressureCommand,
    SacState, TaskPhase,
};
use pneumarm_interfaces::rosgraph_msgs::Clock;
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::String as RosString;
use pneumarm_interfaces::tf2_msgs::TFMessage;

/// A `Time` as ns, `None` before the epoch (negative) or unset (zero).
pub fn time_to_ns(t: &Time) -> Option<u64> {
    let ns = t.sec as i64 * 1_000_000_000 + t.nanosec as i64;
    (ns > 0).then_some(ns as u64)
}

/// A message's own time: its header stamp, the time of a `/clock` message, the first
/// transform's stamp of a `/tf` message; `None` for types without one (or a zero stamp).
pub trait Stamped {
    /// The stamp, ns.
    fn stamp_ns(&self) -> Option<u64>;
}

macro_rules! header_stamped {
    ($($t:ty),* $(,)?) => {$(
        impl Stamped for $t {
            fn stamp_ns(&self) -> Option<u64> {
                time_to_ns(&self.header.stamp)
            }
        }
    )*};
}

header_stamped!(
    JointState,
    WrenchStamped,
    PoseStamped,
    TwistStamped,
    ChamberPressures,
    AirSupply,
    ImpedanceReference,
    ImpedanceState,
    PressureCommand,
    SacState,
    TaskPhase,
    BridgeState,
);

impl Stamped for Clock {
    fn stamp_ns(&self) -> Option<u64> {
        time_to_ns(&self.clock)
    }
}

impl Stamped for TFMessage {
    fn stamp_ns(&self) -> Option<u64> {
        self.transforms
            .first()
            .and_then(|t| time_to_ns(&t.header.stamp))
    }
}

impl Stamped for RosString {
    fn stamp_ns(&self) -> Option<u64> {
        None
    }
}
