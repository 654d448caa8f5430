//! Salvage of a damaged MCAP file: every chunk that passes its CRC is kept, whatever is around
//! it (a truncated end, flipped bytes in a chunk, a zeroed tail, a destroyed summary).
//!
//! # How
//! The file is walked record by record from the start magic (`opcode u8, length u64 LE,
//! content`). A chunk record is decoded on its own, with its CRC checked before any record of
//! it is taken (mcap's `LinearReader`, `prevalidate_chunk_crcs`): a chunk is kept whole or lost
//! whole. MCAP has no per-message checksum, so the messages of a chunk that fails its CRC
//! cannot be told apart from damaged ones: none is kept (the one case the format allows,
//! messages written outside chunks, are kept one by one). After a lost chunk the walk goes on
//! at the chunk's stated end when a plausible record starts there; otherwise (a damaged length
//! field, zeroed bytes) it scans forward for the next chunk that decodes. Schema and channel
//! records are collected from everywhere (the kept chunks, the data section, an intact
//! summary), so messages are resolved to their topics after the walk.
//!
//! **What was lost** is counted from what the file still says: the message-index records that
//! follow a lost chunk (exact), else the summary's statistics (total − kept), else it is
//! unknown; the time range of a lost chunk comes from its header when that is readable.
//!
//! The file is read into memory whole (bags are split by `max_file_size`).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::{op, Record};
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::reader::{BagMessage, TopicInfo};
use super::BagError;

/// The 8-byte magic that starts and ends an MCAP file.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Largest chunk (compressed or not) a salvage decodes, bytes: a damaged size field must not
/// make it allocate the machine's memory.
pub const MAX_CHUNK_BYTES: usize = 256 << 20;

/// One chunk of a salvaged file.
#[derive(Debug, Clone, PartialEq)]
pub struct ChunkReport {
    /// Byte offset of the chunk record in the file.
    pub offset: u64,
    /// Whether it passed its CRC and was kept.
    pub kept: bool,
    /// Messages in it: decoded (kept) or from its message indexes (lost); `None`: unknown.
    pub messages: Option<u64>,
    /// Log-time range of its messages (ns) from its header; `None` if unreadable.
    pub time_range: Option<(u64, u64)>,
}

/// What a salvage of one MCAP file found.
#[derive(Debug, Clone)]
pub struct FileSalvage {
    pub path: PathBuf,
    /// The messages kept, in file order.
    pub messages: Vec<BagMessage>,
    /// Every topic with a channel record anywhere in the file (by channel id).
    pub topics: Vec<Arc<TopicInfo>>,
    /// The chunks, kept and lost, in file order.
    pub chunks: Vec<ChunkReport>,
    /// Messages lost: in lost chunks (message indexes) or total − kept (statistics);
    /// `None` when the file no longer says.
    pub messages_lost: Option<u64>,
    /// Messages decoded whose channel record was lost with its chunk.
    pub orphaned_messages: u64,
    /// Bytes skipped as unreadable (damaged records, a truncated or zeroed tail).
    pub unreadable_bytes: u64,
    /// Whether the file has its footer record.
    pub has_footer: bool,
}

impl FileSalvage {
    /// Whether anything was lost or unreadable.
    pub fn damaged(&self) -> bool {
        self.unreadable_bytes > 0
            || self.chunks.iter().any(|c| !c.kept)
            || self.orphaned_messages > 0
            || !self.has_footer
    }

    /// The log-time ranges (ns) of the lost chunks whose headers are readable.
    pub fn lost_ranges(&self) -> Vec<(u64, u64)> {
        self.chunks
            .iter()
            .filter(|c| !c.kept)
            .filter_map(|c| c.time_range)
            .collect()
    }
}

/// A record read from a chunk or the file: schemas, channels, messages.
enum Item {
    Schema(u16, String, String),
    Channel(u16, u16, String, String),
    Message(u16, u64, u64, Vec<u8>),
}

fn item(opcode: u8, data: &[u8]) -> Option<Item> {
    match mcap::parse_record(opcode, data).ok()? {
        Record::Schema { header, data } => Some(Item::Schema(
            header.id,
            header.name,
            String::from_utf8_lossy(&data).into_owned(),
        )),
        Record::Channel(ch) => Some(Item::Channel(
            ch.id,
            ch.schema_id,
            ch.topic,
            ch.metadata
                .get("offered_qos_profiles")
                .cloned()
                .unwrap_or_default(),
        )),
        Record::Message { header, data } => Some(Item::Message(
            header.channel_id,
            header.log_time,
            header.publish_time,
            data.into_owned(),
        )),
        _ => None,
    }
}

/// Decodes one chunk record (`opcode, length, content` bytes) with its CRC checked first;
/// `None` if it fails anywhere.
fn decode_chunk(record: &[u8]) -> Option<Vec<Item>> {
    let options = LinearReaderOptions::default()
        .with_skip_start_magic(true)
        .with_skip_end_magic(true)
        .with_prevalidate_chunk_crcs(true)
        .with_validate_data_section_crc(false)
        .with_record_length_limit(MAX_CHUNK_BYTES);
    let mut reader = LinearReader::new_with_options(options);
    // A data-end record after the chunk: reaching it means the chunk was read to its end.
    let mut input = record.to_vec();
    input.push(op::DATA_END);
    input.extend_from_slice(&4u64.to_le_bytes());
    input.extend_from_slice(&0u32.to_le_bytes());
    let mut fed = 0;
    let mut items = Vec::new();
    while let Some(event) = reader.next_event() {
        match event.ok()? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(input.len() - fed);
                reader.insert(n).copy_from_slice(&input[fed..fed + n]);
                reader.notify_read(n);
                fed += n;
                if n == 0 {
                    return None;
                }
            }
            LinearReadEvent::Record { opcode, data } => {
                if opcode == op::DATA_END {
                    // A chunk with no record carries nothing; zeroed bytes parse as one.
                    return (!items.is_empty()).then_some(items);
                }
                if let Some(i) = item(opcode, data) {
                    items.push(i);
                }
            }
        }
    }
    None
}

fn u64_at(data: &[u8], pos: usize) -> Option<u64> {
    Some(u64::from_le_bytes(data.get(pos..pos + 8)?.try_into().ok()?))
}

/// The time range of a chunk record at `pos` from its header, if readable and ordered.
fn chunk_times(data: &[u8], pos: usize) -> Option<(u64, u64)> {
    let (a, b) = (u64_at(data, pos + 9)?, u64_at(data, pos + 17)?);
    (a <= b).then_some((a, b))
}

/// Whether a plausible record starts at `pos` (a known opcode whose length fits the file).
fn plausible_record(data: &[u8], pos: usize) -> bool {
    let Some(&opcode) = data.get(pos) else {
        return pos == data.len();
    };
    if !(op::HEADER..=op::DATA_END).contains(&opcode) {
        return false;
    }
    u64_at(data, pos + 1)
        .and_then(|len| usize::try_from(len).ok())
        .and_then(|len| (pos + 9).checked_add(len))
        .is_some_and(|end| end <= data.len())
}

/// The end of the record at `pos` if its length fits the file.
fn record_end(data: &[u8], pos: usize) -> Option<usize> {
    let len = usize::try_from(u64_at(data, pos + 1)?).ok()?;
    (pos + 9).checked_add(len).filter(|&e| e <= data.len())
}

/// The next position after `from` where a chunk record that decodes starts.
fn next_chunk(data: &[u8], from: usize) -> Option<(usize, usize, Vec<Item>)> {
    let mut pos = from;
    while pos + 9 <= data.len() {
        let found = data[pos..].iter().position(|&b| b == op::CHUNK)? + pos;
        pos = found + 1;
        let Some(end) = record_end(data, found) else {
            continue;
        };
        // The compression name (u32 length + text) must be one MCAP knows.
        let name_at = found + 9 + 28;
        let name_ok = data
            .get(name_at..name_at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .is_some_and(|n| matches!(n, 0 | 3 | 4));
        if !name_ok {
            continue;
        }
        if let Some(items) = decode_chunk(&data[found..end]) {
            return Some((found, end, items));
        }
    }
    None
}

/// Salvages one MCAP file (see the module doc). Fails only when the file cannot be read or
/// does not start with the MCAP magic.
pub fn salvage_file(path: &Path) -> Result<FileSalvage, BagError> {
    let data = std::fs::read(path).map_err(|source| BagError::Io {
        path: path.to_path_buf(),
        operation: "cannot read",
        source,
    })?;
    salvage_bytes(path, &data)
}

/// [`salvage_file`] on bytes already read; `path` names them in errors and the report.
pub fn salvage_bytes(path: &Path, data: &[u8]) -> Result<FileSalvage, BagError> {
    // A file cut before its magic was whole (a recorder killed right after it opened the
    // next split file: 0 to 7 bytes, all of them the magic's) holds nothing, and is no error.
    let cut_in_magic = data.len() < MAGIC.len() && data[..] == MAGIC[..data.len()];
    if !cut_in_magic && (data.len() < MAGIC.len() || &data[..MAGIC.len()] != MAGIC) {
        return Err(BagError::NotABag {
            path: path.to_path_buf(),
            reason: "no MCAP magic at the start of the file".into(),
        });
    }
    let mut items: Vec<Item> = Vec::new();
    let mut chunks: Vec<ChunkReport> = Vec::new();
    let mut last_chunk_lost = false;
    let mut lost_indexed = 0u64;
    let mut skipped = false;
    let mut statistics: Option<u64> = None;
    let mut has_footer = false;
    let mut unreadable = 0u64;
    let n = data.len();
    let mut pos = MAGIC.len().min(n);
    // Resumes the walk at the next chunk that decodes after a damaged place at `from`,
    // counting the bytes in between as unreadable.
    let resync = |from: usize,
                  items: &mut Vec<Item>,
                  chunks: &mut Vec<ChunkReport>,
                  unreadable: &mut u64|
     -> Option<usize> {
        match next_chunk(data, from + 1) {
            Some((at, end, chunk_items)) => {
                *unreadable += (at - from) as u64;
                push_kept(data, at, chunk_items, items, chunks);
                Some(end)
            }
            None => {
                *unreadable += (n - from) as u64;
                None
            }
        }
    };
    while pos < n {
        // The end magic after the footer.
        if has_footer && data[pos..] == MAGIC[..] {
            break;
        }
        let end = match record_end(data, pos) {
            Some(end) if (op::HEADER..=op::DATA_END).contains(&data[pos]) => end,
            _ => {
                last_chunk_lost = false;
                skipped = true;
                if data[pos] == op::CHUNK {
                    // A chunk cut short (truncated file, zeroed or damaged length).
                    chunks.push(ChunkReport {
                        offset: pos as u64,
                        kept: false,
                        messages: None,
                        time_range: chunk_times(data, pos),
                    });
                }
                match resync(pos, &mut items, &mut chunks, &mut unreadable) {
                    Some(end) => {
                        pos = end;
                        continue;
                    }
                    None => break,
                }
            }
        };
        let opcode = data[pos];
        let content = &data[pos + 9..end];
        match opcode {
            op::CHUNK => match decode_chunk(&data[pos..end]) {
                Some(chunk_items) => {
                    last_chunk_lost = false;
                    push_kept(data, pos, chunk_items, &mut items, &mut chunks);
                }
                None => {
                    chunks.push(ChunkReport {
                        offset: pos as u64,
                        kept: false,
                        messages: None,
                        time_range: chunk_times(data, pos),
                    });
                    if plausible_record(data, end) {
                        // The length held: the damage is inside; its indexes follow.
                        unreadable += (end - pos) as u64;
                        last_chunk_lost = true;
                    } else {
                        last_chunk_lost = false;
                        skipped = true;
                        match resync(pos, &mut items, &mut chunks, &mut unreadable) {
                            Some(e) => {
                                pos = e;
                                continue;
                            }
                            None => break,
                        }
                    }
                }
            },
            op::MESSAGE_INDEX => {
                if last_chunk_lost {
                    if let Ok(Record::MessageIndex(ix)) = mcap::parse_record(opcode, content) {
                        let count = ix.records.len() as u64;
                        lost_indexed += count;
                        if let Some(c) = chunks.last_mut() {
                            *c.messages.get_or_insert(0) += count;
                        }
                    }
                }
            }
            op::STATISTICS => {
                last_chunk_lost = false;
                if let Ok(Record::Statistics(s)) = mcap::parse_record(opcode, content) {
                    statistics = Some(s.message_count);
                }
            }
            op::FOOTER => {
                last_chunk_lost = false;
                has_footer = true;
            }
            _ => {
                last_chunk_lost = false;
                if let Some(i) = item(opcode, content) {
                    items.push(i);
                }
            }
        }
        pos = end;
    }
    // Resolve channels from every schema and channel record found.
    let mut schemas: HashMap<u16, (String, String)> = HashMap::new();
    let mut channels: HashMap<u16, Arc<TopicInfo>> = HashMap::new();
    for i in &items {
        if let Item::Schema(id, name, text) = i {
            schemas
                .entry(*id)
                .or_insert_with(|| (name.clone(), text.clone()));
        }
    }
    for i in &items {
        if let Item::Channel(id, schema, topic, qos) = i {
            let (type_name, schema_text) = schemas.get(schema).cloned().unwrap_or_default();
            channels.entry(*id).or_insert_with(|| {
                Arc::new(TopicInfo {
                    name: topic.clone(),
                    type_name,
                    schema_text,
                    qos_yaml: qos.clone(),
                })
            });
        }
    }
    let mut messages = Vec::new();
    let mut orphaned = 0u64;
    for i in items {
        if let Item::Message(ch, log, publish, payload) = i {
            match channels.get(&ch) {
                Some(t) => messages.push(BagMessage {
                    topic: t.clone(),
                    log_time_ns: log,
                    publish_time_ns: publish,
                    data: payload,
                    file_index: 0,
                }),
                None => orphaned += 1,
            }
        }
    }
    let kept = messages.len() as u64;
    // Exact when the statistics survived, or when every lost chunk's indexes were read and
    // nothing else was skipped.
    let unknown = skipped || chunks.iter().any(|c| !c.kept && c.messages.is_none());
    let messages_lost = match statistics {
        Some(total) => Some(total.saturating_sub(kept)),
        None if !unknown => Some(lost_indexed + orphaned),
        None => None,
    };
    let mut ids: Vec<(u16, Arc<TopicInfo>)> = channels.into_iter().collect();
    ids.sort_by_key(|(k, _)| *k);
    Ok(FileSalvage {
        path: path.to_path_buf(),
        messages,
        topics: ids.into_iter().map(|(_, t)| t).collect(),
        chunks,
        messages_lost,
        orphaned_messages: orphaned,
        unreadable_bytes: unreadable,
        has_footer,
    })
}

fn push_kept(
    data: &[u8],
    at: usize,
    chunk_items: Vec<Item>,
    items: &mut Vec<Item>,
    chunks: &mut Vec<ChunkReport>,
) {
    let count = chunk_items
        .iter()
        .filter(|i| matches!(i, Item::Message(..)))
        .count() as u64;
    chunks.push(ChunkReport {
        offset: at as u64,
        kept: true,
        messages: Some(count),
        time_range: chunk_times(data, at),
    });
    items.extend(chunk_items);
}
