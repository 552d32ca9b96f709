//! Recordings of the pneumarm topics as rosbag2 bags with MCAP storage, and reading them back.
//!
//! - [`BagWriter`] writes a bag directory: `metadata.yaml` (rosbag2 version 8, which Humble
//!   and Jazzy read) and one `.mcap` file with profile `ros2`, `ros2msg` schemas named
//!   `pkg/msg/Type` (the full [`RosMessage::SCHEMA`](pneumarm_interfaces::RosMessage::SCHEMA)
//!   text), `cdr` channels whose `offered_qos_profiles` and `topic_type_hash` metadata are the
//!   same strings as the topic's `offered_qos_profiles` and `type_description_hash` in
//!   `metadata.yaml` (the type hash is the RIHS01 hash of REP 2011,
//!   [`RosMessage::TYPE_HASH`](pneumarm_interfaces::RosMessage::TYPE_HASH), as Jazzy's
//!   recorder stores it), and small zstd chunks written out whole, each with its messages in
//!   log-time order (see [`BagWriter`] for why they are sorted and for what a killed writer
//!   leaves).
//! - [`Bag`] opens a bag directory or a bare `.mcap` and gives every message per topic, raw
//!   or decoded ([`Bag::decode`]); [`bag_info`] gives what `ros2 bag info` prints;
//!   [`recover`] completes a killed recorder's bag so that every reader opens it.
//! - [`Stamped`] is the message's own time, which the recorder stores as publish time.
//! - The `recorder` binary (`src/bin/recorder.rs`) is the ROS 2 node that records the
//!   topics of `docs/TOPICS.md`.
//!
//! ```
//! use pneumarm_interfaces::std_msgs::String as RosString;
//! use pneumarm_recorder::{Bag, BagWriter, OfferedQos, WriterOptions};
//!
//! let dir = std::env::temp_dir().join(format!("doc_bag_{}", std::process::id()));
//! # let _ = std::fs::remove_dir_all(&dir);
//! let mut bag = BagWriter::create(&dir, WriterOptions::default()).unwrap();
//! let topic = bag.add_topic_of::<RosString>("/chatter", &[OfferedQos::ros_default()]).unwrap();
//! bag.write(topic, 1_000, 1_000, &RosString { data: "hello".into() }).unwrap();
//! let summary = bag.finish().unwrap();
//! assert_eq!(summary.message_count, 1);
//!
//! let bag = Bag::open(&dir).unwrap();
//! let msgs = bag.decode::<RosString>("/chatter").unwrap();
//! assert_eq!(msgs[0].message.data, "hello");
//! assert_eq!(msgs[0].log_time_ns, 1_000);
//! println!("{}", bag.info());
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```
#![warn(missing_docs)]

use std::path::{Path, PathBuf};

pub mod metadata;
pub mod params;
pub mod qos;
mod reader;
mod stamp;
mod writer;

pub use params::RecorderParams;
pub use qos::{offered_qos_profiles, Durability, OfferedQos, Reliability};
pub use reader::{
    bag_info, recover, reindex, Bag, BagInfo, BagMessage, Decoded, Recovery, TopicInfo,
    TopicSummary,
};
pub use stamp::{time_to_ns, Stamped};
pub use writer::{BagSummary, BagWriter, TopicCount, TopicId, TopicSpec, WriterOptions};

/// The ROS distribution written into `metadata.yaml`: the suite follows Jazzy's wire and
/// type conventions (ros2-client is built for it).
pub const ROS_DISTRO: &str = "jazzy";

/// What can go wrong writing or reading a bag.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// A file system error.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A file that is not what it should be, or an MCAP library error.
    #[error("{}: {reason}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A message that does not decode as its topic's type.
    #[error("{topic}: message {sequence} does not decode: {reason}")]
    Decode {
        /// The topic.
        topic: String,
        /// The message's sequence number.
        sequence: u32,
        /// Why.
        reason: String,
    },
    /// A misuse of the API (unknown topic, wrong type, finished writer, existing bag).
    #[error("{0}")]
    Usage(String),
}

impl BagError {
    fn io(path: &Path, source: std::io::Error) -> BagError {
        BagError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    fn mcap(path: &Path, e: mcap::McapError) -> BagError {
        BagError::Format {
            path: path.to_path_buf(),
            reason: format!("MCAP: {e}"),
        }
    }
}
