//! rosbag2's `metadata.yaml`, version 8 (the newest that Humble reads; Jazzy reads it too).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::BagError;

/// The metadata version written.
pub const VERSION: u32 = 8;

/// The file name inside a bag directory.
pub const FILE_NAME: &str = "metadata.yaml";

/// The whole file: one key, `rosbag2_bagfile_information`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetadataFile {
    /// The bag's information.
    pub rosbag2_bagfile_information: BagMetadata,
}

/// `rosbag2_bagfile_information`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BagMetadata {
    /// Format version.
    pub version: u32,
    /// `mcap`.
    pub storage_identifier: String,
    /// Duration from the first to the last message's log time.
    pub duration: Nanoseconds,
    /// The first message's log time.
    pub starting_time: NanosecondsSinceEpoch,
    /// Messages in the bag.
    pub message_count: u64,
    /// Every topic with its count.
    pub topics_with_message_count: Vec<TopicWithMessageCount>,
    /// Storage-level compression: `""` (MCAP chunk compression is inside the file and not
    /// rosbag2's business).
    #[serde(default)]
    pub compression_format: String,
    /// `""` (no file or message compression by rosbag2).
    #[serde(default)]
    pub compression_mode: String,
    /// The storage files, relative to the bag directory.
    pub relative_file_paths: Vec<String>,
    /// Per file statistics.
    #[serde(default)]
    pub files: Vec<FileInformation>,
    /// Free-form key/values (none written).
    #[serde(default)]
    pub custom_data: Option<serde_norway::Mapping>,
    /// The ROS distribution whose conventions the bag follows.
    #[serde(default)]
    pub ros_distro: String,
}

/// A duration in ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Nanoseconds {
    /// ns.
    pub nanoseconds: u64,
}

/// A time in ns since the epoch of the bag's clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct NanosecondsSinceEpoch {
    /// ns.
    pub nanoseconds_since_epoch: u64,
}

/// One topic and its count.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicWithMessageCount {
    /// The topic.
    pub topic_metadata: TopicMetadata,
    /// Its messages.
    pub message_count: u64,
}

/// A topic's metadata.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicMetadata {
    /// Topic name, e.g. `/joint_states`.
    pub name: String,
    /// ROS type, e.g. `sensor_msgs/msg/JointState`.
    #[serde(rename = "type")]
    pub type_name: String,
    /// `cdr`.
    pub serialization_format: String,
    /// The publishers' QoS as a YAML string with integer enums (version 8 spelling).
    #[serde(default)]
    pub offered_qos_profiles: String,
    /// The RIHS01 type hash of the topic's type (REP 2011), e.g. `RIHS01_a13ee3a3...` for
    /// `sensor_msgs/msg/JointState`: what Jazzy's recorder stores. Empty means unknown (bags
    /// of older recorders), which readers accept.
    #[serde(default)]
    pub type_description_hash: String,
}

/// One storage file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileInformation {
    /// Relative path.
    pub path: String,
    /// First log time in the file.
    pub starting_time: NanosecondsSinceEpoch,
    /// Last minus first log time.
    pub duration: Nanoseconds,
    /// Messages in the file.
    pub message_count: u64,
}

impl MetadataFile {
    /// The metadata of an MCAP bag of this suite (uncompressed files, no custom data): its
    /// topics and files, the log-time span `(first, last)` of all its messages (ns; `None`
    /// for no message). The message count is the files' sum.
    pub fn mcap(
        topics: Vec<TopicWithMessageCount>,
        files: Vec<FileInformation>,
        span: Option<(u64, u64)>,
    ) -> MetadataFile {
        let (starting_time, duration) = time_span(span);
        MetadataFile {
            rosbag2_bagfile_information: BagMetadata {
                version: VERSION,
                storage_identifier: "mcap".to_string(),
                duration,
                starting_time,
                message_count: files.iter().map(|f| f.message_count).sum(),
                topics_with_message_count: topics,
                compression_format: String::new(),
                compression_mode: String::new(),
                relative_file_paths: files.iter().map(|f| f.path.clone()).collect(),
                files,
                custom_data: None,
                ros_distro: crate::ROS_DISTRO.to_string(),
            },
        }
    }

    /// Reads and parses `path`.
    pub fn read(path: &Path) -> Result<MetadataFile, BagError> {
        let text = std::fs::read_to_string(path).map_err(|e| BagError::io(path, e))?;
        serde_norway::from_str(&text).map_err(|e| BagError::Format {
            path: path.to_path_buf(),
            reason: format!("not rosbag2 metadata: {e}"),
        })
    }

    /// Writes the file atomically (a temporary file renamed over it), so that a reader or a
    /// kill never sees half of it.
    pub fn write(&self, path: &Path) -> Result<(), BagError> {
        let text = serde_norway::to_string(self).map_err(|e| BagError::Format {
            path: path.to_path_buf(),
            reason: format!("cannot serialize metadata: {e}"),
        })?;
        let tmp = path.with_extension("yaml.tmp");
        std::fs::write(&tmp, text).map_err(|e| BagError::io(&tmp, e))?;
        std::fs::rename(&tmp, path).map_err(|e| BagError::io(path, e))
    }
}

/// The start and duration of the log-time span `(first, last)`, ns (zeros for `None`).
pub fn time_span(span: Option<(u64, u64)>) -> (NanosecondsSinceEpoch, Nanoseconds) {
    let (a, b) = span.unwrap_or((0, 0));
    (
        NanosecondsSinceEpoch {
            nanoseconds_since_epoch: a,
        },
        Nanoseconds { nanoseconds: b - a },
    )
}
