//! ROS 2 message types of the pneumarm node suite, with their CDR encoding.
//!
//! Every type is generated at build time from a `.msg` file, the single source of truth:
//!
//! - `ros/<pkg>/msg/*.msg`: copies of the standard ROS 2 messages the suite uses
//!   ([`builtin_interfaces`], [`std_msgs`], [`sensor_msgs`], [`geometry_msgs`],
//!   [`tf2_msgs`], [`rosgraph_msgs`], [`diagnostic_msgs`]);
//! - `pneumarm_msgs/msg/*.msg`: the suite's own interface package [`pneumarm_msgs`], which
//!   is also a regular ament package that `colcon` builds for ROS 2 users.
//!
//! Each message is a plain struct (`pneumarm_interfaces::geometry_msgs::Pose`) with its
//! fields in `.msg` order, `Serialize`/`Deserialize` for serde, and an implementation of
//! [`RosMessage`], which carries the ROS type names, the `.msg` definition, the full
//! ros2msg schema (as MCAP and rosbag2 store it) and the RIHS01 type hash of REP 2011 (as
//! Jazzy computes it, with the type description it is the hash of). [`to_cdr`] and
//! [`from_cdr`] encode and decode the CDR bytes that ROS 2 puts on the wire and into bags,
//! encapsulation header included.
//!
//! [`all_types`] lists every generated type with function pointers to make a
//! deterministic sample and to convert between CDR and JSON, for tools and tests;
//! [`visit_type`] calls generic code with the type a run-time name stands for.
//!
//! ```
//! use pneumarm_interfaces::{from_cdr, to_cdr, geometry_msgs::Vector3, RosMessage};
//!
//! let v = Vector3 { x: 1.0, y: -2.0, z: 0.5 };
//! let bytes = to_cdr(&v).unwrap();
//! assert_eq!(&bytes[..4], &[0x00, 0x01, 0x00, 0x00]);
//! assert_eq!(bytes.len(), 4 + 3 * 8);
//! assert_eq!(from_cdr::<Vector3>(&bytes).unwrap(), v);
//! assert_eq!(Vector3::type_name(), "geometry_msgs/msg/Vector3");
//! assert_eq!(
//!     Vector3::TYPE_HASH,
//!     "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d"
//! );
//! ```
#![warn(missing_docs)]

use std::fmt::Debug;

use serde::de::DeserializeOwned;
use serde::Serialize;

mod big_array;
mod bounds;
mod cdr;
mod registry;
mod sample;
pub mod topics;

pub use cdr::{from_cdr, to_cdr, CdrError};
pub use registry::{all_types, type_info, visit_type, TypeInfo, TypeVisitor};
pub use sample::{Sample, SampleSource};

include!(concat!(env!("OUT_DIR"), "/generated.rs"));

/// Items the generated code uses; not part of the API.
#[doc(hidden)]
pub mod __private {
    /// Serde `with` module for fixed arrays longer than 32 elements.
    pub mod big_array {
        pub use crate::big_array::{deserialize, serialize};
    }
    pub use crate::bounds::{check_len, check_str};
    pub use crate::registry::{cdr_to_json, json_to_cdr, sample_cdr, sample_json};
}

/// One field of a message, as declared in its `.msg` file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Field {
    /// The field name, e.g. `frame_id`.
    pub name: &'static str,
    /// The type in canonical `.msg` spelling: nested types with their package
    /// (`geometry_msgs/Pose`), arrays as `float64[6]`, `float64[]`, `float64[<=3]`, bounded
    /// strings as `string<=8`.
    pub ros_type: &'static str,
}

/// A ROS 2 message type. Implemented by every generated type.
pub trait RosMessage:
    Serialize + DeserializeOwned + Clone + Debug + PartialEq + Default + Send + Sync + 'static
{
    /// The ROS package, e.g. `"geometry_msgs"`.
    const PACKAGE: &'static str;
    /// The message name, e.g. `"Pose"`.
    const NAME: &'static str;
    /// The type's own `.msg` text (line ends normalised, trailing blank lines removed).
    const DEFINITION: &'static str;
    /// The full ros2msg schema as MCAP and rosbag2 store it: [`Self::DEFINITION`], then each
    /// nested type once (depth-first in order of first use), each after a newline, a line of
    /// 80 `=`, and a line `MSG: pkg/Type`.
    const SCHEMA: &'static str;
    /// The type description that the type hash is computed from (REP 2011, as rosidl writes
    /// it for hashing): canonical JSON of the type and of every type it refers to, directly or
    /// through others, sorted by name; per field its name, type id, capacity, string capacity
    /// and nested type name; no default values, constants or comments.
    const TYPE_DESCRIPTION: &'static str;
    /// The RIHS01 type hash, `RIHS01_` and the hex SHA-256 of [`Self::TYPE_DESCRIPTION`]: what
    /// a Jazzy endpoint announces for the type and what rosbag2 stores as the topic's
    /// `type_description_hash`.
    const TYPE_HASH: &'static str;
    /// The fields in `.msg` order.
    const FIELDS: &'static [Field];

    /// The ROS 2 type name, e.g. `"geometry_msgs/msg/Pose"`.
    fn type_name() -> String {
        format!("{}/msg/{}", Self::PACKAGE, Self::NAME)
    }

    /// The DDS type name, e.g. `"geometry_msgs::msg::dds_::Pose_"`.
    fn dds_type_name() -> String {
        format!("{}::msg::dds_::{}_", Self::PACKAGE, Self::NAME)
    }

    /// Checks bounded strings (`string<=N`) and bounded sequences (`T[<=N]`), also in nested
    /// messages. The error names the offending field path. [`to_cdr`] and [`from_cdr`] call it.
    fn check_bounds(&self) -> Result<(), String> {
        Ok(())
    }
}
