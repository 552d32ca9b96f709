//! Reading a rosbag2 MCAP recording: the one place that touches the file format.
//!
//! Everything else in the crate sees only [`RawMessage`]s (topic, log time, CDR bytes), so this
//! module can be replaced by the recorder's reader without touching the analysis.

use std::path::{Path, PathBuf};

use crate::ReportError;

/// One recorded message, undecoded.
#[derive(Debug, Clone, PartialEq)]
pub struct RawMessage {
    /// The topic, e.g. `/task_phase`.
    pub topic: String,
    /// The ROS type name of the channel's schema, e.g. `pneumarm_msgs/msg/TaskPhase`.
    pub type_name: String,
    /// The recorder's receive time, ns.
    pub log_time_ns: u64,
    /// The CDR bytes, encapsulation header included.
    pub data: Vec<u8>,
}

/// The `.mcap` files of a bag: the file itself when `bag` is a file, else every `*.mcap` in
/// the directory, in name order (rosbag2 numbers split files `name_0.mcap`, `name_1.mcap`, …).
pub fn mcap_files(bag: &Path) -> Result<Vec<PathBuf>, ReportError> {
    if bag.is_file() {
        return Ok(vec![bag.to_path_buf()]);
    }
    let entries = std::fs::read_dir(bag).map_err(|e| ReportError::io(bag, e))?;
    let mut files = Vec::new();
    for entry in entries {
        let path = entry.map_err(|e| ReportError::io(bag, e))?.path();
        if path.extension().is_some_and(|x| x == "mcap") && path.is_file() {
            files.push(path);
        }
    }
    files.sort();
    if files.is_empty() {
        return Err(ReportError::Bag(format!(
            "no .mcap file in {}",
            bag.display()
        )));
    }
    Ok(files)
}

/// Every message on one of `topics` (all topics when empty), ordered by log time; messages
/// with equal log times keep their order in the files. A file cut short (its recorder was
/// killed) is read up to its last complete chunk.
pub fn read_messages(bag: &Path, topics: &[&str]) -> Result<Vec<RawMessage>, ReportError> {
    let mut out = Vec::new();
    for file in mcap_files(bag)? {
        let bytes = std::fs::read(&file).map_err(|e| ReportError::io(&file, e))?;
        let stream = mcap::MessageStream::new(&bytes)
            .map_err(|e| ReportError::Bag(format!("{}: {e}", file.display())))?;
        for message in stream {
            let message = match message {
                Ok(m) => m,
                // A recorder that was killed: every complete chunk before the cut is read, as
                // the outside streaming readers and `bag reindex` do.
                Err(mcap::McapError::UnexpectedEof) => {
                    eprintln!(
                        "report: {} ends in the middle of a record (its recorder did not \
                         finish it): read up to its last complete chunk",
                        file.display()
                    );
                    break;
                }
                Err(e) => return Err(ReportError::Bag(format!("{}: {e}", file.display()))),
            };
            let topic = message.channel.topic.as_str();
            if !topics.is_empty() && !topics.contains(&topic) {
                continue;
            }
            if message.channel.message_encoding != "cdr" {
                return Err(ReportError::Bag(format!(
                    "{}: topic {topic} has message encoding {:?}, expected \"cdr\"",
                    file.display(),
                    message.channel.message_encoding
                )));
            }
            let type_name = message
                .channel
                .schema
                .as_ref()
                .map(|s| s.name.clone())
                .unwrap_or_default();
            out.push(RawMessage {
                topic: topic.to_string(),
                type_name,
                log_time_ns: message.log_time,
                data: message.data.into_owned(),
            });
        }
    }
    // Stable: equal log times stay in file order.
    out.sort_by_key(|m| m.log_time_ns);
    Ok(out)
}
