//! [`BagWriter`]: a rosbag2 bag directory (`metadata.yaml` beside `NAME_0.mcap`,
//! `NAME_1.mcap`, …) as `ros2 bag record -s mcap` writes it on Jazzy.
//!
//! Each MCAP file has the `ros2` profile, one `ros2msg` schema per type, one `cdr` channel per
//! topic (metadata `offered_qos_profiles` and `topic_type_hash`), zstd / lz4 / uncompressed
//! chunks with message indexes, and at the end statistics, chunk indexes, the summary and the
//! `rosbag2` metadata record holding the `metadata.yaml` text.
//!
//! Crash safety: a chunk is closed and flushed to the file once it holds
//! [`BagOptions::chunk_size`] bytes, so a recording killed mid-way loses at most the chunk being
//! filled; streaming readers ([`super::BagReader`], `mcap` in Python) read the rest, and
//! [`super::repair`] turns it into a complete bag.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{cdr, schema, BagError};
use crate::msgs::RosMessage;

/// Chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compression {
    /// zstd (rosbag2's and the MCAP CLI's default).
    #[default]
    Zstd,
    /// LZ4 frames: faster, larger.
    Lz4,
    /// Uncompressed chunks.
    None,
}

impl Compression {
    fn to_mcap(self) -> Option<mcap::Compression> {
        match self {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::None => None,
        }
    }
}

/// How a bag is written.
#[derive(Debug, Clone, PartialEq)]
pub struct BagOptions {
    /// Chunk compression (default zstd).
    pub compression: Compression,
    /// Uncompressed bytes of messages after which a chunk is closed and flushed to disk, bytes
    /// (default 1 MiB). Smaller chunks lose less on a crash and compress worse.
    pub chunk_size: u64,
    /// Start a new file once the current one reaches this size, bytes (checked when a chunk
    /// closes; default none).
    pub max_file_size: Option<u64>,
    /// Start a new file once the current one spans this much log time, ns (default none).
    pub max_file_duration_ns: Option<u64>,
    /// File name stem (`STEM_0.mcap`); default: the bag directory's name.
    pub file_stem: Option<String>,
}

impl Default for BagOptions {
    fn default() -> Self {
        Self {
            compression: Compression::Zstd,
            chunk_size: 1024 * 1024,
            max_file_size: None,
            max_file_duration_ns: None,
            file_stem: None,
        }
    }
}

/// QoS history policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum History {
    KeepLast,
    KeepAll,
}

/// QoS reliability policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    Reliable,
    BestEffort,
}

/// QoS durability policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    Volatile,
    TransientLocal,
}

/// The QoS a topic was offered with, as rosbag2 records it (deadline, lifespan and liveliness
/// lease are written as unspecified, 0 s; liveliness automatic).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QosProfile {
    pub history: History,
    /// Queue depth for keep-last.
    pub depth: u32,
    pub reliability: Reliability,
    pub durability: Durability,
}

impl QosProfile {
    /// ROS 2's sensor-data profile: best effort, keep last 5, volatile.
    pub fn sensor_data() -> Self {
        Self {
            history: History::KeepLast,
            depth: 5,
            reliability: Reliability::BestEffort,
            durability: Durability::Volatile,
        }
    }

    /// Reliable, keep last `depth`, volatile (ROS 2's default profile with depth 10).
    pub fn reliable(depth: u32) -> Self {
        Self {
            history: History::KeepLast,
            depth,
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
        }
    }

    /// The YAML list rosbag2 (metadata version 9) writes for one offered profile, each line
    /// indented by `indent` spaces. The same text goes into metadata.yaml and into the MCAP
    /// channel metadata: `rosbags` drops a topic whose two copies differ.
    pub fn to_yaml(&self, indent: usize) -> String {
        let history = match self.history {
            History::KeepLast => "keep_last",
            History::KeepAll => "keep_all",
        };
        let reliability = match self.reliability {
            Reliability::Reliable => "reliable",
            Reliability::BestEffort => "best_effort",
        };
        let durability = match self.durability {
            Durability::Volatile => "volatile",
            Durability::TransientLocal => "transient_local",
        };
        let p = " ".repeat(indent);
        format!(
            "{p}- history: {history}\n\
             {p}  depth: {depth}\n\
             {p}  reliability: {reliability}\n\
             {p}  durability: {durability}\n\
             {p}  deadline:\n\
             {p}    sec: 0\n\
             {p}    nsec: 0\n\
             {p}  lifespan:\n\
             {p}    sec: 0\n\
             {p}    nsec: 0\n\
             {p}  liveliness: automatic\n\
             {p}  liveliness_lease_duration:\n\
             {p}    sec: 0\n\
             {p}    nsec: 0\n\
             {p}  avoid_ros_namespace_conventions: false\n",
            depth = self.depth
        )
    }
}

/// A topic of one [`BagWriter`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TopicId(usize);

/// What a finished bag holds.
#[derive(Debug, Clone, PartialEq)]
pub struct BagSummary {
    /// The bag directory.
    pub dir: PathBuf,
    /// The MCAP files, in order.
    pub files: Vec<PathBuf>,
    /// Messages written.
    pub message_count: u64,
    /// Messages per topic, in the order the topics were added.
    pub topic_message_counts: Vec<(String, u64)>,
    /// Earliest log time, ns (0 for an empty bag).
    pub starting_time_ns: u64,
    /// Latest minus earliest log time, ns.
    pub duration_ns: u64,
}

struct Topic {
    name: String,
    type_name: String,
    schema_text: String,
    /// The `offered_qos_profiles` YAML list (not indented).
    qos_yaml: String,
    message_count: u64,
}

#[derive(Default, Clone, Copy)]
struct Span {
    first: Option<u64>,
    last: u64,
    count: u64,
}

impl Span {
    fn add(&mut self, t: u64) {
        self.first = Some(self.first.map_or(t, |f| f.min(t)));
        self.last = self.last.max(t);
        self.count += 1;
    }
    fn start(&self) -> u64 {
        self.first.unwrap_or(0)
    }
    fn duration(&self) -> u64 {
        self.first.map_or(0, |f| self.last - f)
    }
}

struct OpenFile {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    /// MCAP channel id of each topic in this file.
    channels: Vec<u16>,
    /// Uncompressed message bytes in the open chunk.
    chunk_bytes: u64,
}

/// Writes a rosbag2 bag directory. See the module docs for the layout.
pub struct BagWriter {
    dir: PathBuf,
    options: BagOptions,
    stem: String,
    topics: Vec<Topic>,
    file: Option<OpenFile>,
    /// Closed files: (relative path, span).
    closed: Vec<(String, Span)>,
    current_span: Span,
    total: Span,
    scratch: Vec<u8>,
    finished: bool,
}

fn io_err(path: &Path, operation: &'static str) -> impl FnOnce(std::io::Error) -> BagError {
    let path = path.to_path_buf();
    move |source| BagError::Io {
        path,
        operation,
        source,
    }
}

fn mcap_err(path: &Path) -> impl FnOnce(mcap::McapError) -> BagError {
    let path = path.to_path_buf();
    move |source| BagError::Mcap { path, source }
}

impl BagWriter {
    /// Creates the bag directory `dir` (it must not exist or be empty) and its first file.
    pub fn create(dir: &Path, options: BagOptions) -> Result<Self, BagError> {
        if options.chunk_size == 0 {
            return Err(BagError::Options {
                field: "chunk_size",
                reason: "must be > 0".into(),
            });
        }
        if options.max_file_size == Some(0) || options.max_file_duration_ns == Some(0) {
            return Err(BagError::Options {
                field: "max_file_size / max_file_duration_ns",
                reason: "must be > 0 when set".into(),
            });
        }
        if dir.exists() {
            let mut entries =
                std::fs::read_dir(dir).map_err(io_err(dir, "cannot read the bag directory"))?;
            if entries.next().is_some() {
                return Err(BagError::Exists {
                    path: dir.to_path_buf(),
                });
            }
        }
        std::fs::create_dir_all(dir).map_err(io_err(dir, "cannot create the bag directory"))?;
        let stem = match &options.file_stem {
            Some(s) if !s.is_empty() && !s.contains('/') => s.clone(),
            Some(s) => {
                return Err(BagError::Options {
                    field: "file_stem",
                    reason: format!("`{s}` is not a file name"),
                })
            }
            None => dir
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "rosbag2".to_string()),
        };
        let mut w = Self {
            dir: dir.to_path_buf(),
            options,
            stem,
            topics: Vec::new(),
            file: None,
            closed: Vec::new(),
            current_span: Span::default(),
            total: Span::default(),
            scratch: Vec::new(),
            finished: false,
        };
        w.open_file()?;
        Ok(w)
    }

    /// The bag directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn file_name(&self, index: usize) -> String {
        format!("{}_{index}.mcap", self.stem)
    }

    fn open_file(&mut self) -> Result<(), BagError> {
        let path = self.dir.join(self.file_name(self.closed.len()));
        let file = File::create(&path).map_err(io_err(&path, "cannot create the MCAP file"))?;
        let mut opts = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("gearbox-sim ", env!("CARGO_PKG_VERSION")))
            .compression(self.options.compression.to_mcap())
            // Chunks are closed by this writer (see `write_cdr`), so that each one is flushed.
            .chunk_size(None);
        if self.options.compression == Compression::Zstd {
            opts = opts.compression_threads(0);
        }
        let mut writer = opts
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(mcap_err(&path))?;
        let mut channels = Vec::with_capacity(self.topics.len());
        for t in &self.topics {
            channels.push(add_channel(&mut writer, t).map_err(mcap_err(&path))?);
        }
        writer.flush().map_err(mcap_err(&path))?;
        self.file = Some(OpenFile {
            path,
            writer,
            channels,
            chunk_bytes: 0,
        });
        self.current_span = Span::default();
        Ok(())
    }

    /// Adds a topic of message type `T` with the QoS it is offered with.
    pub fn add_topic<T: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<TopicId, BagError> {
        let schema_text = schema::ros2msg(T::TYPE_NAME).ok_or_else(|| BagError::UnknownType {
            type_name: T::TYPE_NAME.to_string(),
        })?;
        self.add_topic_raw(topic, T::TYPE_NAME, &schema_text, &qos.to_yaml(0))
    }

    /// Adds a topic with its type name (`pkg/msg/Type`), `ros2msg` schema text and
    /// `offered_qos_profiles` YAML text as found in another bag (used by repair).
    pub fn add_topic_raw(
        &mut self,
        topic: &str,
        type_name: &str,
        schema_text: &str,
        qos_yaml: &str,
    ) -> Result<TopicId, BagError> {
        check_topic_name(topic)?;
        if self.topics.iter().any(|t| t.name == topic) {
            return Err(BagError::DuplicateTopic {
                topic: topic.to_string(),
            });
        }
        let t = Topic {
            name: topic.to_string(),
            type_name: type_name.to_string(),
            schema_text: schema_text.to_string(),
            qos_yaml: qos_yaml.to_string(),
            message_count: 0,
        };
        let file = self.file.as_mut().ok_or_else(finished_error)?;
        let channel = add_channel(&mut file.writer, &t).map_err(mcap_err(&file.path))?;
        file.writer.flush().map_err(mcap_err(&file.path))?;
        file.channels.push(channel);
        self.topics.push(t);
        Ok(TopicId(self.topics.len() - 1))
    }

    /// Encodes `msg` to CDR and writes it. `log_time_ns` is the bag's timeline (rosbag2's
    /// receive time), `publish_time_ns` the send time.
    pub fn write<T: RosMessage + Serialize>(
        &mut self,
        id: TopicId,
        log_time_ns: u64,
        publish_time_ns: u64,
        msg: &T,
    ) -> Result<(), BagError> {
        let topic = self
            .topics
            .get(id.0)
            .ok_or(BagError::UnknownTopic { id: id.0 })?;
        if topic.type_name != T::TYPE_NAME {
            return Err(BagError::TypeMismatch {
                topic: topic.name.clone(),
                expected: topic.type_name.clone(),
                found: T::TYPE_NAME.to_string(),
            });
        }
        let mut scratch = std::mem::take(&mut self.scratch);
        let result = cdr::encode_into(msg, &mut scratch)
            .and_then(|()| self.write_cdr(id, log_time_ns, publish_time_ns, &scratch));
        self.scratch = scratch;
        result
    }

    /// Writes a message already CDR-encoded (with its encapsulation header).
    pub fn write_cdr(
        &mut self,
        id: TopicId,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr_bytes: &[u8],
    ) -> Result<(), BagError> {
        if id.0 >= self.topics.len() {
            return Err(BagError::UnknownTopic { id: id.0 });
        }
        if let (Some(max), Some(first)) =
            (self.options.max_file_duration_ns, self.current_span.first)
        {
            if log_time_ns.saturating_sub(first) >= max {
                self.split()?;
            }
        }
        let file = self.file.as_mut().ok_or_else(finished_error)?;
        let header = mcap::records::MessageHeader {
            channel_id: file.channels[id.0],
            sequence: (self.topics[id.0].message_count & 0xffff_ffff) as u32,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        file.writer
            .write_to_known_channel(&header, cdr_bytes)
            .map_err(mcap_err(&file.path))?;
        file.chunk_bytes += cdr_bytes.len() as u64;
        self.topics[id.0].message_count += 1;
        self.current_span.add(log_time_ns);
        self.total.add(log_time_ns);
        if file.chunk_bytes >= self.options.chunk_size {
            self.flush()?;
            if let Some(max) = self.options.max_file_size {
                let path = &self.file.as_ref().ok_or_else(finished_error)?.path;
                let len = std::fs::metadata(path)
                    .map_err(io_err(path, "cannot stat the MCAP file"))?
                    .len();
                if len >= max {
                    self.split()?;
                }
            }
        }
        Ok(())
    }

    /// Closes the open chunk and flushes it to the file: everything written so far survives a
    /// crash.
    pub fn flush(&mut self) -> Result<(), BagError> {
        let file = self.file.as_mut().ok_or_else(finished_error)?;
        file.writer.flush().map_err(mcap_err(&file.path))?;
        file.chunk_bytes = 0;
        Ok(())
    }

    /// Finishes the current file and starts the next one (`STEM_{n+1}.mcap`).
    pub fn split(&mut self) -> Result<(), BagError> {
        self.close_file()?;
        self.open_file()
    }

    fn close_file(&mut self) -> Result<(), BagError> {
        let Some(mut file) = self.file.take() else {
            return Err(finished_error());
        };
        let rel = file
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        self.closed.push((rel, self.current_span));
        // rosbag2 stores the bag's metadata in each file as it is when that file closes.
        let yaml = self.metadata_yaml();
        let record = mcap::records::Metadata {
            name: "rosbag2".to_string(),
            metadata: BTreeMap::from([("serialized_metadata".to_string(), yaml)]),
        };
        file.writer
            .write_metadata(&record)
            .map_err(mcap_err(&file.path))?;
        file.writer.finish().map_err(mcap_err(&file.path))?;
        let mut inner = file.writer.into_inner();
        inner
            .flush()
            .map_err(io_err(&file.path, "cannot write the MCAP file"))?;
        Ok(())
    }

    /// Finishes the last file and writes `metadata.yaml`.
    pub fn finish(mut self) -> Result<BagSummary, BagError> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<BagSummary, BagError> {
        if self.finished {
            return Err(finished_error());
        }
        self.finished = true;
        self.close_file()?;
        let yaml = self.metadata_yaml();
        let path = self.dir.join("metadata.yaml");
        std::fs::write(&path, yaml).map_err(io_err(&path, "cannot write"))?;
        Ok(BagSummary {
            dir: self.dir.clone(),
            files: self.closed.iter().map(|(f, _)| self.dir.join(f)).collect(),
            message_count: self.total.count,
            topic_message_counts: self
                .topics
                .iter()
                .map(|t| (t.name.clone(), t.message_count))
                .collect(),
            starting_time_ns: self.total.start(),
            duration_ns: self.total.duration(),
        })
    }

    /// The `metadata.yaml` text (rosbag2_bagfile_information version 9) for the files closed
    /// so far.
    fn metadata_yaml(&self) -> String {
        let mut y = String::new();
        y.push_str("rosbag2_bagfile_information:\n");
        y.push_str("  version: 9\n");
        y.push_str("  storage_identifier: mcap\n");
        y.push_str(&format!(
            "  duration:\n    nanoseconds: {}\n",
            self.total.duration()
        ));
        y.push_str(&format!(
            "  starting_time:\n    nanoseconds_since_epoch: {}\n",
            self.total.start()
        ));
        y.push_str(&format!("  message_count: {}\n", self.total.count));
        if self.topics.is_empty() {
            y.push_str("  topics_with_message_count: []\n");
        } else {
            y.push_str("  topics_with_message_count:\n");
        }
        for t in &self.topics {
            y.push_str("    - topic_metadata:\n");
            y.push_str(&format!("        name: {}\n", t.name));
            y.push_str(&format!("        type: {}\n", t.type_name));
            y.push_str("        serialization_format: cdr\n");
            if t.qos_yaml.trim().is_empty() {
                y.push_str("        offered_qos_profiles: []\n");
            } else {
                y.push_str("        offered_qos_profiles:\n");
                for line in t.qos_yaml.lines() {
                    y.push_str("          ");
                    y.push_str(line);
                    y.push('\n');
                }
            }
            y.push_str("        type_description_hash: \"\"\n");
            y.push_str(&format!("      message_count: {}\n", t.message_count));
        }
        y.push_str("  compression_format: \"\"\n");
        y.push_str("  compression_mode: \"\"\n");
        if self.closed.is_empty() {
            y.push_str("  relative_file_paths: []\n  files: []\n");
        } else {
            y.push_str("  relative_file_paths:\n");
            for (f, _) in &self.closed {
                y.push_str(&format!("    - {f}\n"));
            }
            y.push_str("  files:\n");
            for (f, span) in &self.closed {
                y.push_str(&format!(
                    "    - path: {f}\n      starting_time:\n        nanoseconds_since_epoch: {}\n      duration:\n        nanoseconds: {}\n      message_count: {}\n",
                    span.start(),
                    span.duration(),
                    span.count
                ));
            }
        }
        y.push_str("  custom_data: ~\n");
        y.push_str("  ros_distro: jazzy\n");
        y
    }
}

impl Drop for BagWriter {
    /// Finishes the bag best-effort; errors are lost (call [`BagWriter::finish`] to see them).
    fn drop(&mut self) {
        if !self.finished {
            let _ = self.finish_inner();
        }
    }
}

fn finished_error() -> BagError {
    BagError::Options {
        field: "writer",
        reason: "the bag is already finished".into(),
    }
}

fn add_channel(
    writer: &mut mcap::Writer<BufWriter<File>>,
    t: &Topic,
) -> Result<u16, mcap::McapError> {
    let schema_id = writer.add_schema(&t.type_name, "ros2msg", t.schema_text.as_bytes())?;
    let metadata = BTreeMap::from([
        ("offered_qos_profiles".to_string(), t.qos_yaml.clone()),
        ("topic_type_hash".to_string(), String::new()),
    ]);
    writer.add_channel(schema_id, &t.name, "cdr", &metadata)
}

/// ROS 2 topic names: absolute, `/`-separated tokens of `[A-Za-z0-9_]`, not starting with a
/// digit, no empty token. (Written as given: a bag records fully qualified names.)
fn check_topic_name(topic: &str) -> Result<(), BagError> {
    let bad = |reason: &str| BagError::BadTopic {
        topic: topic.to_string(),
        reason: reason.to_string(),
    };
    let Some(rest) = topic.strip_prefix('/') else {
        return Err(bad("must start with /"));
    };
    for token in rest.split('/') {
        if token.is_empty() {
            return Err(bad("empty name component"));
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(bad("a component starts with a digit"));
        }
        if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(bad("only letters, digits, _ and / are allowed"));
        }
    }
    Ok(())
}
