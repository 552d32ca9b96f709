//! Reading bags: [`Bag`] (a bag directory or a bare `.mcap`), [`bag_info`], [`recover`].

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use mcap::records::Record;
use pneumarm_interfaces::{from_cdr, RosMessage};

use crate::metadata::{self, MetadataFile};
use crate::writer::{BagWriter, TopicSpec, WriterOptions};
use crate::BagError;

/// A topic of a bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// The topic, e.g. `/joint_states`.
    pub name: String,
    /// The ROS type (the schema's name), e.g. `sensor_msgs/msg/JointState`.
    pub type_name: String,
    /// The ros2msg schema text stored with it.
    pub schema: String,
    /// The channel's `offered_qos_profiles` metadata (a YAML string).
    pub offered_qos_profiles: String,
    /// The channel's `topic_type_hash` metadata (the RIHS01 type hash), else the topic's
    /// `type_description_hash` in `metadata.yaml`, else `""`.
    pub type_hash: String,
    /// The channel's message encoding (`cdr`).
    pub message_encoding: String,
    /// Messages read back on it.
    pub message_count: u64,
}

/// One message as stored: the CDR bytes and the times.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagMessage {
    /// Index of its topic in [`Bag::topics`].
    pub topic: usize,
    /// The MCAP sequence number (the recorder counts per topic from 1).
    pub sequence: u32,
    /// Receive time on the recorder's clock, ns (simulated time under `use_sim_time`).
    pub log_time_ns: u64,
    /// The message's own stamp (header stamp) where it has one, else the log time, ns.
    pub publish_time_ns: u64,
    /// The CDR bytes, encapsulation header included.
    pub data: Vec<u8>,
}

/// A decoded message with its times.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded<T> {
    /// See [`BagMessage::sequence`].
    pub sequence: u32,
    /// See [`BagMessage::log_time_ns`].
    pub log_time_ns: u64,
    /// See [`BagMessage::publish_time_ns`].
    pub publish_time_ns: u64,
    /// The message.
    pub message: T,
}

/// An opened bag: every readable message, in file order, held in memory.
///
/// A file that ends early (a recorder that was killed) opens too: the messages of every
/// complete chunk are there, and [`Bag::truncation`] says where and why reading stopped.
#[derive(Debug, Clone)]
pub struct Bag {
    path: PathBuf,
    files: Vec<(PathBuf, u64)>,
    metadata: Option<MetadataFile>,
    topics: Vec<TopicInfo>,
    messages: Vec<BagMessage>,
    truncation: Option<String>,
    chunk_compression: Vec<String>,
    /// Index in `messages` of the first message of each chunk read.
    chunk_starts: Vec<usize>,
}

impl Bag {
    /// Opens a bag directory (its `metadata.yaml` lists the files; without one, every
    /// `*.mcap` in it, in name order) or a bare `.mcap` file, and reads every message.
    pub fn open(path: impl AsRef<Path>) -> Result<Bag, BagError> {
        let path = path.as_ref().to_path_buf();
        let (metadata, files) = if path.is_dir() {
            let meta_path = path.join(metadata::FILE_NAME);
            if meta_path.exists() {
                let meta = MetadataFile::read(&meta_path)?;
                let files = meta
                    .rosbag2_bagfile_information
                    .relative_file_paths
                    .iter()
                    .map(|f| path.join(f))
                    .collect();
                (Some(meta), files)
            } else {
                let mut files = Vec::new();
                for entry in std::fs::read_dir(&path).map_err(|e| BagError::io(&path, e))? {
                    let p = entry.map_err(|e| BagError::io(&path, e))?.path();
                    if p.is_file() && p.extension().is_some_and(|x| x == "mcap") {
                        files.push(p);
                    }
                }
                files.sort();
                (None, files)
            }
        } else {
            (None, vec![path.clone()])
        };
        if files.is_empty() {
            return Err(BagError::Format {
                path,
                reason: "no MCAP file in the bag".to_string(),
            });
        }
        let mut bag = Bag {
            path,
            files: Vec::new(),
            metadata,
            topics: Vec::new(),
            messages: Vec::new(),
            truncation: None,
            chunk_compression: Vec::new(),
            chunk_starts: Vec::new(),
        };
        for file in files {
            let bytes = std::fs::read(&file).map_err(|e| BagError::io(&file, e))?;
            bag.files.push((file.clone(), bytes.len() as u64));
            if let Err(reason) = bag.read_file(&bytes) {
                let reason = format!("{}: {reason}", file.display());
                bag.truncation.get_or_insert(reason);
            }
        }
        Ok(bag)
    }

    /// Reads one file's records; `Err` says why it stopped before a complete end.
    fn read_file(&mut self, bytes: &[u8]) -> Result<(), String> {
        let options = mcap::read::Options::IgnoreEndMagic;
        let reader = mcap::read::LinearReader::new_with_options(bytes, options.into())
            .map_err(|e| format!("not an MCAP file: {e}"))?;
        let mut schemas: BTreeMap<u16, (String, String)> = BTreeMap::new();
        let mut channels: BTreeMap<u16, usize> = BTreeMap::new();
        let mut header_seen = false;
        let mut data_end = false;
        for record in reader {
            let record = record.map_err(|e| {
                format!(
                    "file ends early or is damaged after {} messages: {e}",
                    self.messages.len()
                )
            })?;
            match record {
                Record::Header(h) => {
                    if h.profile != "ros2" {
                        return Err(format!("MCAP profile {:?}, expected \"ros2\"", h.profile));
                    }
                    header_seen = true;
                }
                Record::Chunk { header, data } => {
                    if !self.chunk_compression.contains(&header.compression) {
                        self.chunk_compression.push(header.compression.clone());
                    }
                    let chunk = mcap::read::ChunkReader::new(header, &data)
                        .map_err(|e| format!("bad chunk: {e}"))?;
                    self.chunk_starts.push(self.messages.len());
                    for inner in chunk {
                        let inner = inner.map_err(|e| format!("bad chunk: {e}"))?;
                        self.take_record(inner, &mut schemas, &mut channels)?;
                    }
                }
                Record::DataEnd(_) => {
                    data_end = true;
                    break;
                }
                other => self.take_record(other, &mut schemas, &mut channels)?,
            }
        }
        if !header_seen {
            return Err("no MCAP header record".to_string());
        }
        if !data_end {
            return Err("no data end record".to_string());
        }
        mcap::read::footer(bytes).map_err(|e| format!("no valid footer: {e}"))?;
        Ok(())
    }

    fn take_record(
        &mut self,
        record: Record<'_>,
        schemas: &mut BTreeMap<u16, (String, String)>,
        channels: &mut BTreeMap<u16, usize>,
    ) -> Result<(), String> {
        match record {
            Record::Schema { header, data } => {
                let text = String::from_utf8_lossy(&data).into_owned();
                schemas.insert(header.id, (header.name, text));
            }
            Record::Channel(ch) => {
                if channels.contains_key(&ch.id) {
                    return Ok(());
                }
                let (type_name, schema) = schemas.get(&ch.schema_id).cloned().unwrap_or_default();
                let type_hash = ch
                    .metadata
                    .get("topic_type_hash")
                    .filter(|h| !h.is_empty())
                    .cloned()
                    .or_else(|| self.metadata_type_hash(&ch.topic, &type_name))
                    .unwrap_or_default();
                let info = TopicInfo {
                    name: ch.topic,
                    type_name,
                    schema,
                    offered_qos_profiles: ch
                        .metadata
                        .get("offered_qos_profiles")
                        .cloned()
                        .unwrap_or_default(),
                    type_hash,
                    message_encoding: ch.message_encoding,
                    message_count: 0,
                };
                // Channels with the same topic, type and QoS (e.g. in split files) are one.
                let index = match self.topics.iter().position(|t| {
                    t.name == info.name
                        && t.type_name == info.type_name
                        && t.offered_qos_profiles == info.offered_qos_profiles
                }) {
                    Some(i) => i,
                    None => {
                        self.topics.push(info);
                        self.topics.len() - 1
                    }
                };
                channels.insert(ch.id, index);
            }
            Record::Message { header, data } => {
                let topic = *channels.get(&header.channel_id).ok_or_else(|| {
                    format!(
                        "message on channel {} before its channel",
                        header.channel_id
                    )
                })?;
                self.topics[topic].message_count += 1;
                self.messages.push(BagMessage {
                    topic,
                    sequence: header.sequence,
                    log_time_ns: header.log_time,
                    publish_time_ns: header.publish_time,
                    data: data.into_owned(),
                });
            }
            _ => {}
        }
        Ok(())
    }

    /// The `type_description_hash` of topic `name` of type `type_name` in `metadata.yaml`.
    fn metadata_type_hash(&self, name: &str, type_name: &str) -> Option<String> {
        self.metadata
            .as_ref()?
            .rosbag2_bagfile_information
            .topics_with_message_count
            .iter()
            .map(|t| &t.topic_metadata)
            .find(|t| t.name == name && t.type_name == type_name)
            .map(|t| t.type_description_hash.clone())
            .filter(|h| !h.is_empty())
    }

    /// The path it was opened from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The MCAP files read, with their sizes in bytes.
    pub fn files(&self) -> &[(PathBuf, u64)] {
        &self.files
    }

    /// The bag's `metadata.yaml`, if it was opened as a directory that has one.
    pub fn metadata(&self) -> Option<&MetadataFile> {
        self.metadata.as_ref()
    }

    /// Every topic, in the order its channel first appears.
    pub fn topics(&self) -> &[TopicInfo] {
        &self.topics
    }

    /// The topic named `name` (the first, if channels of several types share the name).
    pub fn topic(&self, name: &str) -> Option<&TopicInfo> {
        self.topics.iter().find(|t| t.name == name)
    }

    /// Every message, in file order: chunk by chunk, in log-time order within a chunk (per
    /// topic, the order they were recorded, when a topic's log times do not go back).
    pub fn messages(&self) -> &[BagMessage] {
        &self.messages
    }

    /// The messages of topic `name`, in the order recorded.
    pub fn topic_messages<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a BagMessage> {
        self.messages
            .iter()
            .filter(move |m| self.topics[m.topic].name == name)
    }

    /// Decodes every message of topic `name` as `T`, in the order recorded. An error if the
    /// topic's type is not `T` or a message does not decode; a topic the bag does not have
    /// gives an empty list.
    pub fn decode<T: RosMessage>(&self, name: &str) -> Result<Vec<Decoded<T>>, BagError> {
        let want = T::type_name();
        if let Some(t) = self
            .topics
            .iter()
            .find(|t| t.name == name && t.type_name != want)
        {
            if !self
                .topics
                .iter()
                .any(|t| t.name == name && t.type_name == want)
            {
                return Err(BagError::Usage(format!(
                    "topic {name} carries {}, not {want}",
                    t.type_name
                )));
            }
        }
        self.messages
            .iter()
            .filter(|m| {
                let t = &self.topics[m.topic];
                t.name == name && t.type_name == want
            })
            .map(|m| {
                let message = from_cdr::<T>(&m.data).map_err(|e| BagError::Decode {
                    topic: name.to_string(),
                    sequence: m.sequence,
                    reason: e.to_string(),
                })?;
                Ok(Decoded {
                    sequence: m.sequence,
                    log_time_ns: m.log_time_ns,
                    publish_time_ns: m.publish_time_ns,
                    message,
                })
            })
            .collect()
    }

    /// Whether every file was complete (summary and footer written: a normal stop).
    pub fn is_complete(&self) -> bool {
        self.truncation.is_none()
    }

    /// Why reading stopped before a complete end, if it did (the messages before are kept).
    pub fn truncation(&self) -> Option<&str> {
        self.truncation.as_deref()
    }

    /// What `ros2 bag info` prints about the bag.
    pub fn info(&self) -> BagInfo {
        let range = self
            .messages
            .iter()
            .fold(None, |acc: Option<(u64, u64)>, m| {
                Some(match acc {
                    None => (m.log_time_ns, m.log_time_ns),
                    Some((a, b)) => (a.min(m.log_time_ns), b.max(m.log_time_ns)),
                })
            });
        let (start_ns, end_ns) = range.unwrap_or((0, 0));
        BagInfo {
            files: self
                .files
                .iter()
                .map(|(p, s)| {
                    let name = p
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default();
                    (name, *s)
                })
                .collect(),
            storage_identifier: "mcap".to_string(),
            ros_distro: self
                .metadata
                .as_ref()
                .map(|m| m.rosbag2_bagfile_information.ros_distro.clone())
                .unwrap_or_default(),
            start_ns,
            end_ns,
            duration_ns: end_ns - start_ns,
            message_count: self.messages.len() as u64,
            chunk_compression: self
                .chunk_compression
                .iter()
                .map(|c| if c.is_empty() { "none" } else { c.as_str() })
                .collect::<Vec<_>>()
                .join(", "),
            compression_format: self
                .metadata
                .as_ref()
                .map(|m| m.rosbag2_bagfile_information.compression_format.clone())
                .unwrap_or_default(),
            compression_mode: self
                .metadata
                .as_ref()
                .map(|m| m.rosbag2_bagfile_information.compression_mode.clone())
                .unwrap_or_default(),
            topics: self
                .topics
                .iter()
                .map(|t| TopicSummary {
                    name: t.name.clone(),
                    type_name: t.type_name.clone(),
                    message_count: t.message_count,
                    serialization_format: t.message_encoding.clone(),
                })
                .collect(),
            truncation: self.truncation.clone(),
        }
    }
}

/// A topic line of [`BagInfo`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicSummary {
    /// The topic.
    pub name: String,
    /// Its ROS type.
    pub type_name: String,
    /// Messages on it.
    pub message_count: u64,
    /// `cdr`.
    pub serialization_format: String,
}

/// What `ros2 bag info` prints; its `Display` prints it the same way (times in UTC).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagInfo {
    /// File names and sizes, bytes.
    pub files: Vec<(String, u64)>,
    /// `mcap`.
    pub storage_identifier: String,
    /// From `metadata.yaml`, if any.
    pub ros_distro: String,
    /// First log time, ns.
    pub start_ns: u64,
    /// Last log time, ns.
    pub end_ns: u64,
    /// `end_ns - start_ns`.
    pub duration_ns: u64,
    /// Messages.
    pub message_count: u64,
    /// The MCAP chunk compression(s), e.g. `zstd`.
    pub chunk_compression: String,
    /// rosbag2's storage-level compression format (`""`: none).
    pub compression_format: String,
    /// rosbag2's storage-level compression mode (`""`: none).
    pub compression_mode: String,
    /// Topics, in order of first appearance.
    pub topics: Vec<TopicSummary>,
    /// Set when the file ended early (see [`Bag::truncation`]).
    pub truncation: Option<String>,
}

/// [`Bag::open`] then [`Bag::info`].
pub fn bag_info(path: impl AsRef<Path>) -> Result<BagInfo, BagError> {
    Ok(Bag::open(path)?.info())
}

impl fmt::Display for BagInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<&str> = self.files.iter().map(|(n, _)| n.as_str()).collect();
        let size: u64 = self.files.iter().map(|(_, s)| s).sum();
        writeln!(
            f,
            "Files:             {}",
            names.join("\n                   ")
        )?;
        writeln!(f, "Bag size:          {}", human_size(size))?;
        writeln!(f, "Storage id:        {}", self.storage_identifier)?;
        if !self.ros_distro.is_empty() {
            writeln!(f, "ROS Distro:        {}", self.ros_distro)?;
        }
        writeln!(f, "Duration:          {}s", secs(self.duration_ns))?;
        writeln!(
            f,
            "Start:             {} ({})",
            utc_date(self.start_ns),
            secs(self.start_ns)
        )?;
        writeln!(
            f,
            "End:               {} ({})",
            utc_date(self.end_ns),
            secs(self.end_ns)
        )?;
        writeln!(f, "Messages:          {}", self.message_count)?;
        let mode = if self.compression_mode.is_empty() {
            "none"
        } else {
            &self.compression_mode
        };
        writeln!(
            f,
            "Compression:       {mode} (MCAP chunks: {})",
            if self.chunk_compression.is_empty() {
                "none"
            } else {
                &self.chunk_compression
            }
        )?;
        let width = self.topics.iter().map(|t| t.name.len()).max().unwrap_or(0);
        let cwidth = self
            .topics
            .iter()
            .map(|t| t.message_count.to_string().len())
            .max()
            .unwrap_or(0);
        write!(f, "Topic information: ")?;
        if self.topics.is_empty() {
            writeln!(f)?;
        }
        for (i, t) in self.topics.iter().enumerate() {
            if i > 0 {
                write!(f, "                   ")?;
            }
            writeln!(
                f,
                "Topic: {:width$} | Type: {} | Count: {:cwidth$} | Serialization Format: {}",
                t.name, t.type_name, t.message_count, t.serialization_format
            )?;
        }
        if let Some(reason) = &self.truncation {
            writeln!(f, "Incomplete:        {reason}")?;
        }
        Ok(())
    }
}

fn secs(ns: u64) -> String {
    format!("{}.{:09}", ns / 1_000_000_000, ns % 1_000_000_000)
}

fn human_size(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = bytes as f64;
    let mut unit = 0;
    while v >= 1024.0 && unit + 1 < UNITS.len() {
        v /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} B")
    } else {
        format!("{v:.1} {}", UNITS[unit])
    }
}

/// `Jan  1 1970 00:00:00.010000000` for a time in ns since the Unix epoch, in UTC.
fn utc_date(ns: u64) -> String {
    const MONTHS: [&str; 12] = [
        "Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec",
    ];
    let secs = ns / 1_000_000_000;
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let (y, m, d) = civil_from_days(days);
    format!(
        "{} {:2} {} {:02}:{:02}:{:02}.{:09}",
        MONTHS[(m - 1) as usize],
        d,
        y,
        rem / 3600,
        rem % 3600 / 60,
        rem % 60,
        ns % 1_000_000_000
    )
}

/// The proleptic Gregorian date (year, month 1..=12, day 1..=31) of a day count since
/// 1970-01-01, by the usual era arithmetic (400-year eras of 146097 days, years from March).
fn civil_from_days(days: i64) -> (i64, i64, i64) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

/// What [`recover`] did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Recovery {
    /// Whether the bag was incomplete and was rewritten.
    pub rewritten: bool,
    /// Messages in the recovered bag.
    pub message_count: u64,
    /// Why the original ended early (`None` if it was complete).
    pub truncation: Option<String>,
    /// Where the original incomplete file was kept (`<file>.truncated`).
    pub kept_original: Option<PathBuf>,
}

/// Makes an incomplete bag directory (a killed recorder's) complete: every readable message
/// is rewritten, with its times, into a new MCAP file of the same name with summary and
/// footer, and `metadata.yaml` is rewritten to match; the original file is kept beside it as
/// `<file>.truncated`. A complete bag is left alone. Then every reader, rosbags included
/// (which needs the footer), opens it.
pub fn recover(dir: impl AsRef<Path>) -> Result<Recovery, BagError> {
    let dir = dir.as_ref();
    let bag = Bag::open(dir)?;
    if bag.is_complete() {
        return Ok(Recovery {
            rewritten: false,
            message_count: bag.messages.len() as u64,
            truncation: None,
            kept_original: None,
        });
    }
    if !dir.is_dir() || bag.files.len() != 1 {
        return Err(BagError::Usage(format!(
            "{}: recover needs a bag directory with one MCAP file",
            dir.display()
        )));
    }
    let original = bag.files[0].0.clone();
    let file_name = original
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let kept = dir.join(format!("{file_name}.truncated"));
    std::fs::rename(&original, &kept).map_err(|e| BagError::io(&original, e))?;
    let mut writer =
        BagWriter::create_file(dir.to_path_buf(), file_name, WriterOptions::default())?;
    let mut ids = Vec::new();
    for t in &bag.topics {
        ids.push(writer.add_topic(TopicSpec {
            name: t.name.clone(),
            type_name: t.type_name.clone(),
            schema: t.schema.clone(),
            type_hash: t.type_hash.clone(),
            offered_qos_profiles: t.offered_qos_profiles.clone(),
        })?);
    }
    // Chunk by chunk as in the original, so that the writer's sorting by log time within a
    // chunk keeps the messages in the order they were read.
    let mut starts = bag.chunk_starts.iter().peekable();
    for (i, m) in bag.messages.iter().enumerate() {
        let mut chunk_starts_here = false;
        while starts.next_if(|&&s| s <= i).is_some() {
            chunk_starts_here = true;
        }
        if chunk_starts_here && i > 0 {
            writer.flush()?;
        }
        writer.write_cdr(ids[m.topic], m.log_time_ns, m.publish_time_ns, &m.data)?;
    }
    let summary = writer.finish()?;
    Ok(Recovery {
        rewritten: true,
        message_count: summary.message_count,
        truncation: bag.truncation,
        kept_original: Some(kept),
    })
}

/// Rewrites a bag directory's `metadata.yaml` from its MCAP files, as `ros2 bag reindex` does:
/// every `*.mcap` in the directory (name order), each read as far as it is readable (a
/// killed recorder's file up to its last complete chunk), and per topic its type, QoS, RIHS01
/// hash (from the channel's metadata) and message count, per file and in all the first log
/// time and the duration. An existing `metadata.yaml` is replaced; the MCAP files are not
/// touched. Returns what was written.
pub fn reindex(dir: impl AsRef<Path>) -> Result<MetadataFile, BagError> {
    use crate::metadata::{FileInformation, TopicMetadata, TopicWithMessageCount};
    let dir = dir.as_ref();
    if !dir.is_dir() {
        return Err(BagError::Usage(format!(
            "{}: reindex needs a bag directory",
            dir.display()
        )));
    }
    let mut paths = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| BagError::io(dir, e))? {
        let p = entry.map_err(|e| BagError::io(dir, e))?.path();
        if p.is_file() && p.extension().is_some_and(|x| x == "mcap") {
            paths.push(p);
        }
    }
    paths.sort();
    if paths.is_empty() {
        return Err(BagError::Format {
            path: dir.to_path_buf(),
            reason: "no MCAP file in the bag".to_string(),
        });
    }
    let mut topics: Vec<TopicWithMessageCount> = Vec::new();
    let mut files = Vec::new();
    let mut all = None::<(u64, u64)>;
    for path in &paths {
        let bag = Bag::open(path)?;
        let mut range = None::<(u64, u64)>;
        for m in &bag.messages {
            let t = m.log_time_ns;
            range = Some(range.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
        }
        if let Some((a, b)) = range {
            all = Some(all.map_or((a, b), |(x, y)| (x.min(a), y.max(b))));
        }
        for t in &bag.topics {
            match topics.iter_mut().find(|e| {
                e.topic_metadata.name == t.name && e.topic_metadata.type_name == t.type_name
            }) {
                Some(e) => e.message_count += t.message_count,
                None => topics.push(TopicWithMessageCount {
                    topic_metadata: TopicMetadata {
                        name: t.name.clone(),
                        type_name: t.type_name.clone(),
                        serialization_format: t.message_encoding.clone(),
                        offered_qos_profiles: t.offered_qos_profiles.clone(),
                        type_description_hash: t.type_hash.clone(),
                    },
                    message_count: t.message_count,
                }),
            }
        }
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let (starting_time, duration) = metadata::time_span(range);
        files.push(FileInformation {
            path: name,
            starting_time,
            duration,
            message_count: bag.messages.len() as u64,
        });
    }
    let file = MetadataFile::mcap(topics, files, all);
    file.write(&dir.join(metadata::FILE_NAME))?;
    Ok(file)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates() {
        assert_eq!(utc_date(0), "Jan  1 1970 00:00:00.000000000");
        assert_eq!(
            utc_date(1_704_067_209_000_000_123),
            "Jan  1 2024 00:00:09.000000123"
        );
        // 2000-02-29 12:34:56 UTC.
        assert_eq!(
            utc_date(951_827_696 * 1_000_000_000),
            "Feb 29 2000 12:34:56.000000000"
        );
        assert_eq!(secs(10_000_000), "0.010000000");
        assert_eq!(human_size(100), "100 B");
        assert_eq!(human_size(16_794), "16.4 KiB");
    }
}
