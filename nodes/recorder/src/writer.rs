//! [`BagWriter`]: a rosbag2 bag directory with one zstd-chunked MCAP file.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use pneumarm_interfaces::{to_cdr, RosMessage};

use crate::metadata::{self, FileInformation, MetadataFile, TopicMetadata, TopicWithMessageCount};
use crate::qos::{offered_qos_profiles, OfferedQos};
use crate::BagError;

/// How a [`BagWriter`] cuts and compresses its file.
#[derive(Debug, Clone, PartialEq)]
pub struct WriterOptions {
    /// Target uncompressed size of a chunk, bytes: a chunk is closed when its messages reach
    /// this.
    /// Small chunks bound what a killed recorder loses (default 64 KiB).
    pub chunk_size: u64,
    /// The open chunk is also closed and written out when it is this old (default 0.5 s of
    /// wall time), on the next write or [`BagWriter::flush_if_due`].
    pub flush_interval: Duration,
    /// zstd-compress chunks (default true); false writes them uncompressed.
    pub compress: bool,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            chunk_size: 64 * 1024,
            flush_interval: Duration::from_millis(500),
            compress: true,
        }
    }
}

/// What a topic is: its name, ROS type, ros2msg schema, type hash and its publishers' QoS.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicSpec {
    /// The topic, e.g. `/joint_states`.
    pub name: String,
    /// The ROS type, `pkg/msg/Type`.
    pub type_name: String,
    /// The full ros2msg schema ([`RosMessage::SCHEMA`]).
    pub schema: String,
    /// The RIHS01 type hash ([`RosMessage::TYPE_HASH`]), or `""` when unknown. It goes into
    /// `metadata.yaml` (`type_description_hash`) and into the channel's `topic_type_hash`
    /// metadata, where Jazzy's rosbag2 puts it.
    pub type_hash: String,
    /// The `offered_qos_profiles` string ([`offered_qos_profiles`]).
    pub offered_qos_profiles: String,
}

impl TopicSpec {
    /// The spec of topic `name` carrying `T`, offered with `qos` by its publishers.
    pub fn of<T: RosMessage>(name: &str, qos: &[OfferedQos]) -> TopicSpec {
        TopicSpec {
            name: name.to_string(),
            type_name: T::type_name(),
            schema: T::SCHEMA.to_string(),
            type_hash: T::TYPE_HASH.to_string(),
            offered_qos_profiles: offered_qos_profiles(qos),
        }
    }
}

/// A topic added to a [`BagWriter`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TopicId(usize);

/// A topic's count in a [`BagSummary`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicCount {
    /// The topic.
    pub name: String,
    /// Its ROS type.
    pub type_name: String,
    /// Messages written.
    pub message_count: u64,
}

/// What a finished [`BagWriter`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagSummary {
    /// The bag directory.
    pub dir: PathBuf,
    /// The MCAP file in it.
    pub mcap_path: PathBuf,
    /// Messages written.
    pub message_count: u64,
    /// Smallest and largest log time, ns (`None` without messages).
    pub time_range: Option<(u64, u64)>,
    /// Every topic, in the order added.
    pub topics: Vec<TopicCount>,
    /// Size of the MCAP file, bytes.
    pub file_size: u64,
}

struct Topic {
    spec: TopicSpec,
    channel_id: u16,
    count: u64,
}

/// Writes a rosbag2 bag: a directory with `metadata.yaml` (version 8) and one MCAP file
/// (`<dir name>_0.mcap`, profile `ros2`, schemas `ros2msg`, channels `cdr` with the metadata
/// `offered_qos_profiles` and `topic_type_hash`, zstd chunks).
///
/// Order: the messages of a chunk are in log-time order. The writer keeps the open chunk's
/// messages and sorts them by log time (stably: messages of equal log time stay in the order
/// written) when it closes the chunk, because messages do not arrive in log-time order: the
/// recorder takes them topic by topic, and a message's log time is its receive time (or, under
/// simulated time, its stamp), not the time it is handed to the writer. A message written
/// after its chunk was closed goes into a later chunk, so the time ranges of chunks can
/// overlap; MCAP's chunk indexes let readers read across chunks in log-time order.
///
/// Crash safety: every chunk goes to the file whole, unbuffered, as soon as it is closed:
/// when it reaches [`WriterOptions::chunk_size`], or when it is older than
/// [`WriterOptions::flush_interval`]. `metadata.yaml` is written at creation, rewritten after
/// every closed chunk (so it counts what the file holds) and at [`BagWriter::finish`]. A process killed mid-run leaves a file
/// whose every closed chunk reads back ([`crate::Bag::open`] reads it;
/// [`crate::recover`] rewrites it into a complete bag); only the open chunk is lost.
///
/// Dropping a writer without [`BagWriter::finish`] finishes it too, ignoring errors.
pub struct BagWriter {
    dir: PathBuf,
    file_name: String,
    mcap: Option<mcap::Writer<File>>,
    topics: Vec<Topic>,
    by_name: BTreeMap<String, TopicId>,
    options: WriterOptions,
    count: u64,
    time_range: Option<(u64, u64)>,
    /// When the oldest message not yet in the file was written.
    unflushed_since: Option<Instant>,
    /// Uncompressed bytes of the message records in the open chunk.
    open_chunk_bytes: u64,
    /// The open chunk's messages, in the order written; sorted by log time when it closes.
    open_chunk: Vec<(mcap::records::MessageHeader, Vec<u8>)>,
}

impl BagWriter {
    /// Creates the bag directory `dir` (it may exist if empty; an existing bag is never
    /// overwritten), its MCAP file and a first `metadata.yaml`.
    pub fn create(dir: impl AsRef<Path>, options: WriterOptions) -> Result<BagWriter, BagError> {
        let dir = dir.as_ref().to_path_buf();
        if dir.exists() {
            let mut entries = std::fs::read_dir(&dir).map_err(|e| BagError::io(&dir, e))?;
            if entries.next().is_some() {
                return Err(BagError::Usage(format!(
                    "{}: the output directory exists and is not empty; not overwriting it",
                    dir.display()
                )));
            }
        } else {
            std::fs::create_dir_all(&dir).map_err(|e| BagError::io(&dir, e))?;
        }
        let stem = dir
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .filter(|s| !s.is_empty() && s != "." && s != "..")
            .unwrap_or_else(|| "bag".to_string());
        Self::create_file(dir, format!("{stem}_0.mcap"), options)
    }

    /// Creates the MCAP file `file_name` in the existing directory `dir`.
    pub(crate) fn create_file(
        dir: PathBuf,
        file_name: String,
        options: WriterOptions,
    ) -> Result<BagWriter, BagError> {
        let path = dir.join(&file_name);
        let file = File::create(&path).map_err(|e| BagError::io(&path, e))?;
        let compression = if options.compress {
            Some(mcap::Compression::Zstd)
        } else {
            None
        };
        let mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .library(format!("pneumarm_recorder {}", env!("CARGO_PKG_VERSION")))
            .compression(compression)
            // No size limit of the library's own: the writer closes chunks itself (see
            // `write_cdr`), so that every closed chunk is followed by a fresh metadata.yaml.
            .chunk_size(None)
            // Chunks are built in memory and written whole: the file then only ever ends
            // after a complete record (or in the middle of the one being written).
            .disable_seeking(true)
            // Compress on the calling thread: no worker threads on small machines.
            .compression_threads(0)
            .create(file)
            .map_err(|e| BagError::mcap(&path, e))?;
        let writer = BagWriter {
            dir,
            file_name,
            mcap: Some(mcap),
            topics: Vec::new(),
            by_name: BTreeMap::new(),
            options,
            count: 0,
            time_range: None,
            unflushed_since: None,
            open_chunk_bytes: 0,
            open_chunk: Vec::new(),
        };
        writer.write_metadata()?;
        Ok(writer)
    }

    /// The bag directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The MCAP file.
    pub fn mcap_path(&self) -> PathBuf {
        self.dir.join(&self.file_name)
    }

    /// Adds a topic (its schema and channel go into the file at once). Adding the same spec
    /// twice gives the same id; the same name with another type or QoS is an error.
    pub fn add_topic(&mut self, spec: TopicSpec) -> Result<TopicId, BagError> {
        if let Some(&id) = self.by_name.get(&spec.name) {
            if self.topics[id.0].spec == spec {
                return Ok(id);
            }
            return Err(BagError::Usage(format!(
                "topic {} added twice with different types or QoS",
                spec.name
            )));
        }
        let path = self.mcap_path();
        let mcap = self.mcap.as_mut().ok_or_else(finished)?;
        let schema_id = mcap
            .add_schema(&spec.type_name, "ros2msg", spec.schema.as_bytes())
            .map_err(|e| BagError::mcap(&path, e))?;
        // The two keys of Jazzy's rosbag2 MCAP storage (rosbag2_storage_mcap).
        let mut meta = BTreeMap::new();
        meta.insert(
            "offered_qos_profiles".to_string(),
            spec.offered_qos_profiles.clone(),
        );
        meta.insert("topic_type_hash".to_string(), spec.type_hash.clone());
        let channel_id = mcap
            .add_channel(schema_id, &spec.name, "cdr", &meta)
            .map_err(|e| BagError::mcap(&path, e))?;
        let id = TopicId(self.topics.len());
        self.by_name.insert(spec.name.clone(), id);
        self.topics.push(Topic {
            spec,
            channel_id,
            count: 0,
        });
        Ok(id)
    }

    /// [`BagWriter::add_topic`] of [`TopicSpec::of`].
    pub fn add_topic_of<T: RosMessage>(
        &mut self,
        name: &str,
        qos: &[OfferedQos],
    ) -> Result<TopicId, BagError> {
        self.add_topic(TopicSpec::of::<T>(name, qos))
    }

    /// The id of topic `name`, if added.
    pub fn topic_id(&self, name: &str) -> Option<TopicId> {
        self.by_name.get(name).copied()
    }

    /// The spec of a topic.
    pub fn topic_spec(&self, id: TopicId) -> &TopicSpec {
        &self.topics[id.0].spec
    }

    /// Writes one message: its CDR bytes (encapsulation header included), its log time (the
    /// receive time on the bag's clock) and publish time, ns. The message joins the open chunk
    /// (see [`BagWriter`] for the order within a chunk). Flushes when the open chunk is full or
    /// older than the flush interval.
    pub fn write_cdr(
        &mut self,
        topic: TopicId,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> Result<(), BagError> {
        if self.mcap.is_none() {
            return Err(finished());
        }
        let t = self
            .topics
            .get_mut(topic.0)
            .ok_or_else(|| BagError::Usage(format!("unknown topic id {}", topic.0)))?;
        t.count += 1;
        let header = mcap::records::MessageHeader {
            channel_id: t.channel_id,
            // Per-topic counter from 1 (wrapping at u32): deterministic in lock-step.
            sequence: t.count as u32,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        self.open_chunk.push((header, cdr.to_vec()));
        self.count += 1;
        self.time_range = Some(match self.time_range {
            None => (log_time_ns, log_time_ns),
            Some((a, b)) => (a.min(log_time_ns), b.max(log_time_ns)),
        });
        self.unflushed_since.get_or_insert_with(Instant::now);
        // A message record: opcode, length, channel, sequence, two times, then the data.
        self.open_chunk_bytes += 1 + 8 + 2 + 4 + 8 + 8 + cdr.len() as u64;
        if self.open_chunk_bytes >= self.options.chunk_size {
            self.flush()?;
        } else {
            self.flush_if_due()?;
        }
        Ok(())
    }

    /// Encodes `msg` ([`to_cdr`]) and writes it; the topic must carry `T`.
    pub fn write<T: RosMessage>(
        &mut self,
        topic: TopicId,
        log_time_ns: u64,
        publish_time_ns: u64,
        msg: &T,
    ) -> Result<(), BagError> {
        let spec = &self
            .topics
            .get(topic.0)
            .ok_or_else(|| BagError::Usage(format!("unknown topic id {}", topic.0)))?
            .spec;
        if spec.type_name != T::type_name() {
            return Err(BagError::Usage(format!(
                "topic {} carries {}, not {}",
                spec.name,
                spec.type_name,
                T::type_name()
            )));
        }
        let cdr = to_cdr(msg).map_err(|e| BagError::Usage(format!("{}: {e}", spec.name)))?;
        self.write_cdr(topic, log_time_ns, publish_time_ns, &cdr)
    }

    /// Flushes if the oldest message not yet in the file is older than the flush interval;
    /// whether it did. Call it when idle, so that a quiet topic's last messages get out.
    pub fn flush_if_due(&mut self) -> Result<bool, BagError> {
        match self.unflushed_since {
            Some(t) if t.elapsed() >= self.options.flush_interval => {
                self.flush()?;
                Ok(true)
            }
            _ => Ok(false),
        }
    }

    /// Closes the open chunk, writes it out and rewrites `metadata.yaml`.
    pub fn flush(&mut self) -> Result<(), BagError> {
        self.close_chunk()?;
        self.write_metadata()
    }

    /// Hands the open chunk's messages to the MCAP writer in log-time order and has it write
    /// the chunk (nothing without messages).
    fn close_chunk(&mut self) -> Result<(), BagError> {
        let path = self.mcap_path();
        let mcap = self.mcap.as_mut().ok_or_else(finished)?;
        let mut messages = std::mem::take(&mut self.open_chunk);
        // Stable: messages of equal log time keep the order they were written in.
        messages.sort_by_key(|(header, _)| header.log_time);
        for (header, data) in &messages {
            mcap.write_to_known_channel(header, data)
                .map_err(|e| BagError::mcap(&path, e))?;
        }
        mcap.flush().map_err(|e| BagError::mcap(&path, e))?;
        self.unflushed_since = None;
        self.open_chunk_bytes = 0;
        Ok(())
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.count
    }

    /// Messages written so far on `topic`.
    pub fn topic_count(&self, topic: TopicId) -> u64 {
        self.topics.get(topic.0).map_or(0, |t| t.count)
    }

    /// Writes the summary and footer, and the final `metadata.yaml`.
    pub fn finish(mut self) -> Result<BagSummary, BagError> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<BagSummary, BagError> {
        let path = self.mcap_path();
        let closed = self.close_chunk();
        let mut mcap = self.mcap.take().ok_or_else(finished)?;
        closed?;
        mcap.finish().map_err(|e| BagError::mcap(&path, e))?;
        drop(mcap);
        self.write_metadata()?;
        let file_size = std::fs::metadata(&path)
            .map_err(|e| BagError::io(&path, e))?
            .len();
        Ok(BagSummary {
            dir: self.dir.clone(),
            mcap_path: path,
            message_count: self.count,
            time_range: self.time_range,
            topics: self
                .topics
                .iter()
                .map(|t| TopicCount {
                    name: t.spec.name.clone(),
                    type_name: t.spec.type_name.clone(),
                    message_count: t.count,
                })
                .collect(),
            file_size,
        })
    }

    fn write_metadata(&self) -> Result<(), BagError> {
        let (starting_time, duration) = metadata::time_span(self.time_range);
        let topics = self
            .topics
            .iter()
            .map(|t| TopicWithMessageCount {
                topic_metadata: TopicMetadata {
                    name: t.spec.name.clone(),
                    type_name: t.spec.type_name.clone(),
                    serialization_format: "cdr".to_string(),
                    offered_qos_profiles: t.spec.offered_qos_profiles.clone(),
                    type_description_hash: t.spec.type_hash.clone(),
                },
                message_count: t.count,
            })
            .collect();
        let file = FileInformation {
            path: self.file_name.clone(),
            starting_time,
            duration,
            message_count: self.count,
        };
        MetadataFile::mcap(topics, vec![file], self.time_range)
            .write(&self.dir.join(metadata::FILE_NAME))
    }
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        if self.mcap.is_some() {
            if let Err(e) = self.finish_inner() {
                log::error!("{}: finishing the bag on drop: {e}", self.dir.display());
            }
        }
    }
}

fn finished() -> BagError {
    BagError::Usage("the bag writer is already finished".to_string())
}
