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
//! [`super::repair()`] turns it into a complete bag.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{cdr, schema, BagError};
use crate::msgs::RosMessage;

/// Chunk compression: the parameter set's own type (`record_compression`), so the node's
/// setting needs no translation.
pub use crate::config::Compression;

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

    /// Reliable, keep last 1, transient local: a latched state a late subscriber gets (like
    /// `robot_description` or `/tf_static`).
    pub fn latched() -> Self {
        Self {
            history: History::KeepLast,
            depth: 1,
            reliability: Reliability::Reliable,
            durability: Durability::TransientLocal,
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
    /// The `gearbox_sim` metadata record (empty: none), written into every file.
    description: BTreeMap<String, String>,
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
            description: BTreeMap::new(),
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
            .chunk_size(None)
            // Build each chunk in memory and append it whole: the file on disk is then always a
            // prefix of a valid MCAP stream. (Seeking mode writes a placeholder chunk header
            // and patches it later; a crash in between leaves a chunk readers reject.)
            .disable_seeking(true);
        if self.options.compression == Compression::Zstd {
            opts = opts.compression_threads(0);
        }
        let mut writer = opts
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(mcap_err(&path))?;
        // rosbag2 writes the metadata record right after opening a file, too.
        let rel = self.file_name(self.closed.len());
        write_rosbag2_record(&mut writer, self.bag_metadata(Some(&rel)))
            .map_err(mcap_err(&path))?;
        if !self.description.is_empty() {
            write_description_record(&mut writer, &self.description).map_err(mcap_err(&path))?;
        }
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
        // rosbag2 stores the bag's metadata in each file as it is when that file closes (its
        // reader keeps the last `rosbag2` record of a file).
        write_rosbag2_record(&mut file.writer, self.bag_metadata(None))
            .map_err(mcap_err(&file.path))?;
        file.writer.finish().map_err(mcap_err(&file.path))?;
        let mut inner = file.writer.into_inner();
        inner
            .flush()
            .map_err(io_err(&file.path, "cannot write the MCAP file"))?;
        Ok(())
    }

    /// Sets the gearbox description, an MCAP metadata record named
    /// [`crate::description::RECORD_NAME`] with the map `record`: written into the open file
    /// now and into every file a split opens later.
    pub fn set_description(&mut self, record: BTreeMap<String, String>) -> Result<(), BagError> {
        if self.finished {
            return Err(finished_error());
        }
        self.description = record;
        if let Some(file) = self.file.as_mut() {
            write_description_record(&mut file.writer, &self.description)
                .map_err(mcap_err(&file.path))?;
        }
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

    /// The `metadata.yaml` text: the bag's metadata ([`Self::bag_metadata`]) under the
    /// `rosbag2_bagfile_information` key, as rosbag2's `MetadataIo` writes the file.
    fn metadata_yaml(&self) -> String {
        let mut y = String::from("rosbag2_bagfile_information:\n");
        for line in self.bag_metadata(None).lines() {
            y.push_str("  ");
            y.push_str(line);
            y.push('\n');
        }
        y
    }

    /// rosbag2's BagMetadata (version 9) as a bare YAML mapping (`version: 9` at the top
    /// level): the text of the `serialized_metadata` key of the MCAP `rosbag2` metadata record,
    /// which rosbag2 Jazzy/Rolling decodes with `YAML::convert<BagMetadata>::decode`
    /// (`rosbag2_storage/yaml.hpp`). It lists the files closed so far and, when given, the
    /// file being written (`open`, its relative path, with what it holds so far).
    fn bag_metadata(&self, open: Option<&str>) -> String {
        let mut y = String::new();
        y.push_str("version: 9\n");
        y.push_str("storage_identifier: mcap\n");
        y.push_str(&format!(
            "duration:\n  nanoseconds: {}\n",
            self.total.duration()
        ));
        y.push_str(&format!(
            "starting_time:\n  nanoseconds_since_epoch: {}\n",
            self.total.start()
        ));
        y.push_str(&format!("message_count: {}\n", self.total.count));
        if self.topics.is_empty() {
            y.push_str("topics_with_message_count: []\n");
        } else {
            y.push_str("topics_with_message_count:\n");
        }
        for t in &self.topics {
            y.push_str("  - topic_metadata:\n");
            y.push_str(&format!("      name: {}\n", t.name));
            y.push_str(&format!("      type: {}\n", t.type_name));
            y.push_str("      serialization_format: cdr\n");
            if t.qos_yaml.trim().is_empty() {
                y.push_str("      offered_qos_profiles: []\n");
            } else {
                y.push_str("      offered_qos_profiles:\n");
                for line in t.qos_yaml.lines() {
                    y.push_str("        ");
                    y.push_str(line);
                    y.push('\n');
                }
            }
            y.push_str("      type_description_hash: \"\"\n");
            y.push_str(&format!("    message_count: {}\n", t.message_count));
        }
        y.push_str("compression_format: \"\"\n");
        y.push_str("compression_mode: \"\"\n");
        let files: Vec<(&str, Span)> = self
            .closed
            .iter()
            .map(|(f, span)| (f.as_str(), *span))
            .chain(open.map(|f| (f, self.current_span)))
            .collect();
        if files.is_empty() {
            y.push_str("relative_file_paths: []\nfiles: []\n");
        } else {
            y.push_str("relative_file_paths:\n");
            for (f, _) in &files {
                y.push_str(&format!("  - {f}\n"));
            }
            y.push_str("files:\n");
            for (f, span) in &files {
                y.push_str(&format!(
                    "  - path: {f}\n    starting_time:\n      nanoseconds_since_epoch: {}\n    duration:\n      nanoseconds: {}\n    message_count: {}\n",
                    span.start(),
                    span.duration(),
                    span.count
                ));
            }
        }
        y.push_str("custom_data: ~\n");
        y.push_str("ros_distro: jazzy\n");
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

/// The MCAP Metadata record named `rosbag2` with its one key `serialized_metadata` (the bare
/// BagMetadata YAML), as `rosbag2_storage_mcap`'s `MCAPStorage::update_metadata` writes it.
fn write_rosbag2_record(
    writer: &mut mcap::Writer<BufWriter<File>>,
    serialized_metadata: String,
) -> Result<(), mcap::McapError> {
    writer.write_metadata(&mcap::records::Metadata {
        name: "rosbag2".to_string(),
        metadata: BTreeMap::from([("serialized_metadata".to_string(), serialized_metadata)]),
    })
}

/// The gearbox description record ([`BagWriter::set_description`]).
fn write_description_record(
    writer: &mut mcap::Writer<BufWriter<File>>,
    record: &BTreeMap<String, String>,
) -> Result<(), mcap::McapError> {
    writer.write_metadata(&mcap::records::Metadata {
        name: crate::description::RECORD_NAME.to_string(),
        metadata: record.clone(),
    })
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bag::{repair, BagReader};
    use crate::msgs::{AccelerationBlock, GearboxState, Header, TachoPulses, Time};

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("gearbox-sim-bag-unit-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join(name);
        let _ = std::fs::remove_dir_all(&p);
        p
    }

    fn accel(i: u64) -> AccelerationBlock {
        AccelerationBlock {
            header: Header {
                stamp: Time::from_nanos(i * 10_000_000),
                frame_id: "f".repeat((i % 6) as usize),
            },
            sensor_id: "s".repeat((i % 5) as usize),
            sample_rate: 51_200.0,
            first_sample_index: i * 512,
            unit: "m/s^2".into(),
            sensitivity: 0.010_197,
            samples: (0..(i % 4) * 100)
                .map(|k| (k as f32).sin() * i as f32)
                .collect(),
        }
    }

    fn tacho(i: u64) -> TachoPulses {
        TachoPulses {
            header: Header {
                stamp: Time::from_nanos(i * 10_000_000 + 1),
                frame_id: String::new(),
            },
            shaft: ["pinion", "wheel", "", "p"][(i % 4) as usize].into(),
            pulses_per_rev: 1,
            pulse_times: (0..i % 3).map(|k| Time::from_nanos(i * 1000 + k)).collect(),
        }
    }

    /// Writes 300 accel + 300 tacho messages and one empty topic; returns the summary.
    fn write_bag(dir: &Path, options: BagOptions) -> BagSummary {
        let mut w = BagWriter::create(dir, options).unwrap();
        let a = w
            .add_topic::<AccelerationBlock>("/gearbox/accel", QosProfile::sensor_data())
            .unwrap();
        let t = w
            .add_topic::<TachoPulses>("/gearbox/tacho", QosProfile::reliable(10))
            .unwrap();
        w.add_topic::<GearboxState>("/gearbox/state", QosProfile::reliable(1))
            .unwrap();
        for i in 0..300u64 {
            let time = 1_700_000_000_000_000_000 + i * 10_000_000;
            w.write(a, time, time + 5, &accel(i)).unwrap();
            w.write(t, time + 1, time + 6, &tacho(i)).unwrap();
        }
        w.finish().unwrap()
    }

    fn read_back(dir: &Path) -> (Vec<AccelerationBlock>, Vec<TachoPulses>, Vec<u64>) {
        let mut accels = Vec::new();
        let mut tachos = Vec::new();
        let mut times = Vec::new();
        for m in BagReader::open(dir).unwrap() {
            let m = m.unwrap();
            times.push(m.log_time_ns);
            match m.topic.name.as_str() {
                "/gearbox/accel" => accels.push(m.decode::<AccelerationBlock>().unwrap()),
                "/gearbox/tacho" => tachos.push(m.decode::<TachoPulses>().unwrap()),
                other => panic!("unexpected topic {other}"),
            }
        }
        (accels, tachos, times)
    }

    #[test]
    fn round_trip_with_each_compression() {
        for (name, compression, tag) in [
            ("zstd", Compression::Zstd, "zstd"),
            ("lz4", Compression::Lz4, "lz4"),
            ("none", Compression::None, ""),
        ] {
            let dir = tmp(&format!("rt-{name}"));
            let options = BagOptions {
                compression,
                chunk_size: 20_000,
                ..BagOptions::default()
            };
            let s = write_bag(&dir, options);
            assert_eq!(s.message_count, 600);
            assert_eq!(s.files, [dir.join(format!("rt-{name}_0.mcap"))]);
            assert_eq!(s.duration_ns, 299 * 10_000_000 + 1);
            let (a, t, _) = read_back(&dir);
            assert_eq!(a, (0..300).map(accel).collect::<Vec<_>>(), "{name}");
            assert_eq!(t, (0..300).map(tacho).collect::<Vec<_>>(), "{name}");

            let bytes = std::fs::read(&s.files[0]).unwrap();
            // Header record right after the magic: opcode 1, length, then the profile string.
            assert_eq!(bytes[8], 0x01);
            assert_eq!(&bytes[17..25], b"\x04\0\0\0ros2");
            let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
            let stats = summary.stats.as_ref().unwrap();
            assert_eq!(stats.message_count, 600);
            assert_eq!(stats.channel_count, 3);
            assert!(summary.chunk_indexes.len() > 3, "{name}: chunks");
            assert!(summary.chunk_indexes.iter().all(|c| c.compression == tag));
            // Chunks holding messages have message indexes (a chunk of only schema and
            // channel records, written when topics are added, has none).
            let indexed = summary
                .chunk_indexes
                .iter()
                .filter(|c| !c.message_index_offsets.is_empty());
            assert!(indexed.count() > 3, "{name}: indexed chunks");
            // The `rosbag2` record right after opening and before closing, as rosbag2 writes
            // it; its reader keeps the last.
            assert_eq!(summary.metadata_indexes.len(), 2);
            assert!(summary.metadata_indexes.iter().all(|m| m.name == "rosbag2"));
            let meta = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
            for ch in summary.channels.values() {
                assert_eq!(ch.message_encoding, "cdr");
                let schema = ch.schema.as_ref().unwrap();
                assert_eq!(schema.encoding, "ros2msg");
                assert_eq!(
                    schema.data.as_ref(),
                    crate::bag::schema::ros2msg(&schema.name)
                        .unwrap()
                        .as_bytes()
                );
                // The channel's QoS text is the one in metadata.yaml (indented there).
                let qos = &ch.metadata["offered_qos_profiles"];
                let indented: String = qos.lines().map(|l| format!("          {l}\n")).collect();
                assert!(meta.contains(&indented), "{name}: {}", ch.topic);
                assert!(ch.metadata.contains_key("topic_type_hash"));
            }
        }
    }

    #[test]
    fn metadata_yaml_has_the_jazzy_fields() {
        let dir = tmp("meta");
        write_bag(&dir, BagOptions::default());
        let text = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
        let v: serde_json::Value = serde_saphyr::from_str(&text).unwrap();
        let info = &v["rosbag2_bagfile_information"];
        assert_eq!(info["version"], 9);
        assert_eq!(info["storage_identifier"], "mcap");
        assert_eq!(info["message_count"], 600);
        assert_eq!(info["ros_distro"], "jazzy");
        assert_eq!(
            info["starting_time"]["nanoseconds_since_epoch"],
            1_700_000_000_000_000_000u64
        );
        assert_eq!(info["duration"]["nanoseconds"], 299 * 10_000_000u64 + 1);
        assert_eq!(info["relative_file_paths"][0], "meta_0.mcap");
        assert_eq!(info["files"][0]["message_count"], 600);
        let topics = info["topics_with_message_count"].as_array().unwrap();
        assert_eq!(topics.len(), 3);
        assert_eq!(topics[0]["message_count"], 300);
        assert_eq!(topics[2]["message_count"], 0);
        let tm = &topics[0]["topic_metadata"];
        assert_eq!(tm["name"], "/gearbox/accel");
        assert_eq!(tm["type"], "gearbox_msgs/msg/AccelerationBlock");
        assert_eq!(tm["serialization_format"], "cdr");
        let q = &tm["offered_qos_profiles"][0];
        assert_eq!(q["reliability"], "best_effort");
        assert_eq!(q["history"], "keep_last");
        assert_eq!(q["depth"], 5);
        assert_eq!(q["durability"], "volatile");
        assert_eq!(info["compression_format"], "");
    }

    /// The `serialized_metadata` of each `rosbag2` record of an MCAP file, parsed, in order.
    fn rosbag2_records(file: &Path) -> Vec<serde_json::Value> {
        let bytes = std::fs::read(file).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let mut idx = summary.metadata_indexes.clone();
        idx.sort_by_key(|m| m.offset);
        idx.iter()
            .map(|m| {
                let rec = mcap::read::metadata(&bytes, m).unwrap();
                assert_eq!(rec.name, "rosbag2");
                assert_eq!(rec.metadata.len(), 1, "one key, serialized_metadata");
                serde_saphyr::from_str(&rec.metadata["serialized_metadata"]).unwrap()
            })
            .collect()
    }

    /// The record rosbag2 Jazzy decodes (`YAML::convert<BagMetadata>::decode`,
    /// rosbag2_storage/yaml.hpp) is the bare mapping, not metadata.yaml's wrapped one; the last
    /// record equals metadata.yaml's content.
    #[test]
    fn rosbag2_record_is_the_bare_mapping_at_open_and_close() {
        let dir = tmp("record");
        write_bag(&dir, BagOptions::default());
        let recs = rosbag2_records(&dir.join("record_0.mcap"));
        assert_eq!(recs.len(), 2);
        let keys = [
            "version",
            "storage_identifier",
            "duration",
            "starting_time",
            "message_count",
            "topics_with_message_count",
            "compression_format",
            "compression_mode",
            "relative_file_paths",
            "files",
            "custom_data",
            "ros_distro",
        ];
        for r in &recs {
            let map = r.as_object().unwrap();
            assert!(!map.contains_key("rosbag2_bagfile_information"));
            for k in keys {
                assert!(map.contains_key(k), "{k}");
            }
            assert_eq!(r["version"], 9);
            assert_eq!(r["relative_file_paths"][0], "record_0.mcap");
            assert_eq!(r["files"][0]["path"], "record_0.mcap");
        }
        // At open: nothing written yet, but the topics added later are not known either.
        assert_eq!(recs[0]["message_count"], 0);
        assert_eq!(recs[1]["message_count"], 600);
        assert_eq!(recs[1]["files"][0]["message_count"], 600);
        let text = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
        let meta: serde_json::Value = serde_saphyr::from_str(&text).unwrap();
        assert_eq!(meta["rosbag2_bagfile_information"], recs[1]);
    }

    #[test]
    fn split_by_size_and_duration() {
        let dir = tmp("split-size");
        let s = write_bag(
            &dir,
            BagOptions {
                chunk_size: 4_000,
                max_file_size: Some(30_000),
                ..BagOptions::default()
            },
        );
        assert!(s.files.len() >= 3, "{} files", s.files.len());
        for (i, f) in s.files.iter().enumerate() {
            assert_eq!(f, &dir.join(format!("split-size_{i}.mcap")));
            let bytes = std::fs::read(f).unwrap();
            // Each file stands alone: all three channels, its own statistics.
            let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
            assert_eq!(summary.channels.len(), 3);
        }
        let (a, t, times) = read_back(&dir);
        assert_eq!(a.len(), 300);
        assert_eq!(t.len(), 300);
        assert!(
            times.windows(2).all(|w| w[0] <= w[1]),
            "file order is time order"
        );

        let dir = tmp("split-time");
        let s = write_bag(
            &dir,
            BagOptions {
                max_file_duration_ns: Some(1_000_000_000),
                ..BagOptions::default()
            },
        );
        // 300 × 10 ms = 3 s of log time: files of 1 s each.
        assert_eq!(s.files.len(), 3);
        let text = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
        let v: serde_json::Value = serde_saphyr::from_str(&text).unwrap();
        let files = v["rosbag2_bagfile_information"]["files"]
            .as_array()
            .unwrap();
        let counts: Vec<u64> = files
            .iter()
            .map(|f| f["message_count"].as_u64().unwrap())
            .collect();
        assert_eq!(counts, [200, 200, 200]);
        assert_eq!(read_back(&dir).0, (0..300).map(accel).collect::<Vec<_>>());
    }

    #[test]
    fn a_cut_file_reads_up_to_the_cut_and_repairs() {
        let dir = tmp("cut");
        write_bag(
            &dir,
            BagOptions {
                chunk_size: 10_000,
                ..BagOptions::default()
            },
        );
        let file = dir.join("cut_0.mcap");
        let bytes = std::fs::read(&file).unwrap();
        std::fs::remove_file(dir.join("metadata.yaml")).unwrap();
        // Cut at several places, including inside the data section's chunks.
        for frac in [0.3, 0.55, 0.8] {
            let cut = (bytes.len() as f64 * frac) as usize;
            std::fs::write(&file, &bytes[..cut]).unwrap();
            let mut reader = BagReader::open(&dir).unwrap();
            let msgs: Vec<_> = reader.by_ref().collect::<Result<_, _>>().unwrap();
            assert!(
                !msgs.is_empty() && msgs.len() < 600,
                "{frac}: {}",
                msgs.len()
            );
            assert_eq!(reader.unfinished_files(), std::slice::from_ref(&file));
            let n = msgs.len() as u64;

            let r = repair(&dir).unwrap();
            assert_eq!(r.message_count, n);
            assert_eq!(r.unfinished_files, std::slice::from_ref(&file));
            let (a, t, _) = read_back(&dir);
            assert_eq!(a.len() + t.len(), n as usize);
            assert_eq!(a, (0..a.len() as u64).map(accel).collect::<Vec<_>>());
            assert_eq!(t, (0..t.len() as u64).map(tacho).collect::<Vec<_>>());
            let repaired = std::fs::read(&file).unwrap();
            assert!(mcap::Summary::read(&repaired).unwrap().is_some());
            assert!(dir.join("metadata.yaml").is_file());
            std::fs::remove_file(dir.join("metadata.yaml")).unwrap();
        }
    }

    #[test]
    fn repair_keeps_the_chunk_compression() {
        use crate::bag::repair::chunk_compression;
        for (name, compression) in [
            ("zstd", Compression::Zstd),
            ("lz4", Compression::Lz4),
            ("none", Compression::None),
        ] {
            let dir = tmp(&format!("repair-{name}"));
            write_bag(
                &dir,
                BagOptions {
                    compression,
                    chunk_size: 10_000,
                    ..BagOptions::default()
                },
            );
            let file = dir.join(format!("repair-{name}_0.mcap"));
            assert_eq!(chunk_compression(&file), Some(compression), "{name}");
            let bytes = std::fs::read(&file).unwrap();
            std::fs::remove_file(dir.join("metadata.yaml")).unwrap();
            std::fs::write(&file, &bytes[..bytes.len() * 6 / 10]).unwrap();
            let r = repair(&dir).unwrap();
            assert!(r.message_count > 0 && r.message_count < 600);
            assert_eq!(
                chunk_compression(&file),
                Some(compression),
                "{name} repaired"
            );
        }
        // Not an MCAP file, or no chunk: unknown.
        let junk = tmp("junk").with_extension("mcap");
        std::fs::write(&junk, b"not mcap").unwrap();
        assert_eq!(chunk_compression(&junk), None);
    }

    #[test]
    fn bad_use_is_an_error_not_a_panic() {
        let dir = tmp("errors");
        let mut w = BagWriter::create(&dir, BagOptions::default()).unwrap();
        let a = w
            .add_topic::<AccelerationBlock>("/a", QosProfile::sensor_data())
            .unwrap();
        assert!(matches!(
            w.add_topic::<AccelerationBlock>("/a", QosProfile::sensor_data()),
            Err(BagError::DuplicateTopic { .. })
        ));
        for bad in ["a", "/", "/a//b", "/1a", "/a b", "/a-b"] {
            assert!(
                matches!(
                    w.add_topic::<TachoPulses>(bad, QosProfile::sensor_data()),
                    Err(BagError::BadTopic { .. })
                ),
                "{bad}"
            );
        }
        assert!(matches!(
            w.write(a, 0, 0, &tacho(1)),
            Err(BagError::TypeMismatch { .. })
        ));
        assert!(matches!(
            w.write_cdr(TopicId(7), 0, 0, &[0, 1, 0, 0]),
            Err(BagError::UnknownTopic { id: 7 })
        ));
        w.write(a, 5, 5, &accel(1)).unwrap();
        drop(w); // Drop finishes the bag.
        assert!(dir.join("metadata.yaml").is_file());
        assert!(matches!(
            BagWriter::create(&dir, BagOptions::default()),
            Err(BagError::Exists { .. })
        ));
        let m = BagReader::open(&dir).unwrap().next().unwrap().unwrap();
        assert!(matches!(
            m.decode::<TachoPulses>(),
            Err(BagError::TypeMismatch { .. })
        ));
        assert_eq!(m.decode::<AccelerationBlock>().unwrap(), accel(1));
        assert!(matches!(
            BagReader::open(&tmp("nothing-here")),
            Err(BagError::NotABag { .. })
        ));
        let opts = BagOptions {
            chunk_size: 0,
            ..BagOptions::default()
        };
        assert!(matches!(
            BagWriter::create(&tmp("zero"), opts),
            Err(BagError::Options { .. })
        ));
    }
}
