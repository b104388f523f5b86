//! Reading bags, sans-io: [`Bag::parse`] walks the records of an MCAP held in
//! memory (`crate::file::BagFile` loads a bare `.mcap` or a rosbag2 directory from disk).

use crate::Qos;
use crate::error::BagError;
use crate::heap::ByKey;
use crate::metadata::BagMetadata;
use mcap::records::{Record, op};
use motion2vec_msgs::RosMessage;
use std::cell::RefCell;
use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};

use std::sync::Arc;

/// The 8 magic bytes that start and end an MCAP file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// A topic's channel as the bag declares it.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelInfo {
    /// MCAP channel id.
    pub id: u16,
    /// Topic name.
    pub topic: String,
    /// Schema name: the ROS type `pkg/msg/Type` (empty if the channel has no schema).
    pub type_name: String,
    /// Schema encoding (`ros2msg`).
    pub schema_encoding: String,
    /// The full schema text.
    pub schema_text: String,
    /// Message encoding (`cdr`).
    pub message_encoding: String,
    /// Offered QoS profiles from the channel metadata.
    pub qos: Vec<Qos>,
    /// All channel metadata.
    pub metadata: BTreeMap<String, String>,
}

/// Where a message's bytes live: in the file itself (uncompressed chunks and
/// loose messages), or in its decompressed chunk, shared by the chunk's messages.
#[derive(Debug, Clone)]
enum Payload<'a> {
    File(&'a [u8]),
    Chunk(Arc<Vec<u8>>, std::ops::Range<usize>),
}

/// One message. Its payload is not copied out of the file or the decompressed chunk.
#[derive(Debug, Clone)]
pub struct RawMessage<'a> {
    /// Its channel.
    pub channel: Arc<ChannelInfo>,
    /// Per-channel sequence number.
    pub sequence: u32,
    /// When it was logged (ns).
    pub log_time_ns: u64,
    /// When it was published (ns).
    pub publish_time_ns: u64,
    payload: Payload<'a>,
    bag_name: Arc<str>,
}

impl RawMessage<'_> {
    /// The CDR payload.
    pub fn data(&self) -> &[u8] {
        match &self.payload {
            Payload::File(d) => d,
            Payload::Chunk(buf, r) => &buf[r.clone()],
        }
    }

    /// Decodes as `M`, checking the channel's type first.
    pub fn decode<M: RosMessage>(&self) -> Result<M, BagError> {
        if self.channel.type_name != M::TYPE_NAME {
            return Err(BagError::TypeMismatch {
                topic: self.channel.topic.clone(),
                actual: self.channel.type_name.clone(),
                requested: M::TYPE_NAME,
            });
        }
        M::decode_cdr(self.data()).map_err(|source| BagError::Decode {
            path: self.bag_name.to_string(),
            topic: self.channel.topic.clone(),
            log_time_ns: self.log_time_ns,
            source,
        })
    }
}

/// A topic with its message count, as `m2v bag info` shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicInfo {
    /// Topic name.
    pub topic: String,
    /// ROS type.
    pub type_name: String,
    /// Messages on it.
    pub count: u64,
    /// Offered QoS.
    pub qos: Vec<Qos>,
    /// The channel's message encoding (`cdr` for rosbag2 bags).
    pub message_encoding: String,
}

#[derive(Debug, Clone)]
struct ChunkLoc {
    offset: u64,
    header: mcap::records::ChunkHeader,
    data: std::ops::Range<usize>,
}

/// An MCAP bag parsed from bytes.
#[derive(Debug)]
pub struct Bag<'a> {
    data: &'a [u8],
    name: Arc<str>,
    /// The header's profile (`ros2` for rosbag2 bags).
    pub profile: String,
    /// The header's library string.
    pub library: String,
    /// The `rosbag2` metadata record, when present.
    pub rosbag2: Option<BagMetadata>,
    /// Whether the file ends with a footer and the closing magic.
    pub complete: bool,
    schemas: RefCell<BTreeMap<u16, (String, String, String)>>,
    channels: RefCell<BTreeMap<u16, Arc<ChannelInfo>>>,
    chunks: Vec<ChunkLoc>,
    loose: Vec<(u64, std::ops::Range<usize>)>,
    statistics: Option<mcap::records::Statistics>,
    compression: BTreeMap<String, u64>,
}

/// A walk over the top-level records of an MCAP.
pub(crate) struct Records<'a> {
    pub data: &'a [u8],
    pub pos: usize,
}

/// One top-level record: its offset, opcode and body range.
pub(crate) struct RecordLoc {
    pub offset: u64,
    pub opcode: u8,
    pub body: std::ops::Range<usize>,
}

impl Records<'_> {
    /// The next record, `Ok(None)` at the end of the data, or where it breaks off.
    pub fn next_record(&mut self, name: &str) -> Result<Option<RecordLoc>, BagError> {
        let rest = self.data.len() - self.pos;
        if rest == 0 {
            return Ok(None);
        }
        let offset = self.pos as u64;
        if rest < 9 {
            return Err(truncated(name, offset, "record header"));
        }
        let opcode = self.data[self.pos];
        let mut len_bytes = [0u8; 8];
        len_bytes.copy_from_slice(&self.data[self.pos + 1..self.pos + 9]);
        let len = u64::from_le_bytes(len_bytes);
        let start = self.pos + 9;
        if len > (self.data.len() - start) as u64 {
            return Err(BagError::Format {
                path: name.to_owned(),
                offset,
                detail: format!(
                    "record 0x{opcode:02x} claims {len} bytes but only {} remain: the file is truncated or corrupt \
                     (`m2v bag recover` restores every complete chunk)",
                    self.data.len() - start
                ),
            });
        }
        let end = start + len as usize;
        self.pos = end;
        Ok(Some(RecordLoc {
            offset,
            opcode,
            body: start..end,
        }))
    }
}

fn truncated(name: &str, offset: u64, what: &str) -> BagError {
    BagError::Format {
        path: name.to_owned(),
        offset,
        detail: format!(
            "file ends inside a {what}: truncated (`m2v bag recover` restores every complete chunk)"
        ),
    }
}

/// Largest chunk we decompress: far beyond any real chunk (rosbag2 writes 768 KiB),
/// small enough that a corrupt size field cannot exhaust memory.
pub const MAX_CHUNK_BYTES: u64 = 512 << 20;

/// Checks a chunk header's sizes against its record before anything is allocated.
pub(crate) fn check_chunk(
    header: &mcap::records::ChunkHeader,
    data_len: usize,
) -> Result<(), String> {
    if header.compressed_size != data_len as u64 {
        return Err(format!(
            "chunk header says {} compressed bytes, the record holds {data_len}",
            header.compressed_size
        ));
    }
    if header.uncompressed_size > MAX_CHUNK_BYTES {
        return Err(format!(
            "chunk claims {} uncompressed bytes (limit {MAX_CHUNK_BYTES}): corrupt",
            header.uncompressed_size
        ));
    }
    if header.compression.is_empty() && header.uncompressed_size != header.compressed_size {
        return Err("uncompressed chunk whose sizes differ".into());
    }
    Ok(())
}

/// Decompresses a chunk's records (checking sizes and the CRC first and after).
pub(crate) fn decompress_chunk<'d>(
    header: &mcap::records::ChunkHeader,
    data: &'d [u8],
) -> Result<std::borrow::Cow<'d, [u8]>, String> {
    use std::borrow::Cow;
    check_chunk(header, data.len())?;
    let size = header.uncompressed_size as usize;
    let out: Cow<'d, [u8]> = match header.compression.as_str() {
        "" => Cow::Borrowed(data),
        "zstd" => Cow::Owned(zstd::bulk::decompress(data, size).map_err(|e| format!("zstd: {e}"))?),
        "lz4" => {
            use std::io::Read as _;
            let mut dec = lz4::Decoder::new(data).map_err(|e| format!("lz4: {e}"))?;
            let mut out = Vec::with_capacity(size);
            // never read past the announced size: a corrupt frame must not grow without bound
            (&mut dec)
                .take(size as u64 + 1)
                .read_to_end(&mut out)
                .map_err(|e| format!("lz4: {e}"))?;
            Cow::Owned(out)
        }
        other => return Err(format!("unsupported chunk compression {other:?}")),
    };
    if out.len() != size {
        return Err(format!(
            "chunk decompressed to {} bytes, header says {size}",
            out.len()
        ));
    }
    if header.uncompressed_crc != 0 {
        let crc = crc32fast::hash(&out);
        if crc != header.uncompressed_crc {
            return Err(format!(
                "chunk CRC failed (expected {:08X}, got {crc:08X})",
                header.uncompressed_crc
            ));
        }
    }
    Ok(out)
}

/// Parses the records of a decompressed chunk; errors give the offset inside the chunk.
pub(crate) fn chunk_records(buf: &[u8]) -> Result<Vec<Record<'_>>, String> {
    let mut recs = Records { data: buf, pos: 0 };
    let mut out = Vec::new();
    loop {
        match recs.next_record("chunk") {
            Ok(Some(r)) => {
                let rec = mcap::parse_record(r.opcode, &buf[r.body.clone()])
                    .map_err(|e| format!("record at offset {} inside the chunk: {e}", r.offset))?;
                out.push(rec);
            }
            Ok(None) => return Ok(out),
            Err(e) => return Err(format!("inside the chunk: {e}")),
        }
    }
}

pub(crate) fn check_magic(data: &[u8], name: &str) -> Result<(), BagError> {
    if data.len() < 8 || &data[..8] != MAGIC {
        return Err(BagError::Format {
            path: name.to_owned(),
            offset: 0,
            detail: "not an MCAP file (the first 8 bytes are not the MCAP magic)".into(),
        });
    }
    Ok(())
}

pub(crate) fn channel_info(
    ch: &mcap::records::Channel,
    schemas: &BTreeMap<u16, (String, String, String)>,
    name: &str,
) -> ChannelInfo {
    let (type_name, schema_encoding, schema_text) =
        schemas.get(&ch.schema_id).cloned().unwrap_or_default();
    let qos = match ch.metadata.get("offered_qos_profiles") {
        Some(text) => Qos::parse_yaml(text).unwrap_or_else(|e| {
            log::warn!("{name}: topic {}: {e}; QoS ignored", ch.topic);
            Vec::new()
        }),
        None => Vec::new(),
    };
    ChannelInfo {
        id: ch.id,
        topic: ch.topic.clone(),
        type_name,
        schema_encoding,
        schema_text,
        message_encoding: ch.message_encoding.clone(),
        qos,
        metadata: ch.metadata.clone(),
    }
}

impl<'a> Bag<'a> {
    /// Parses an MCAP held in memory; `name` (the file) is used in errors.
    /// Chunks are located but not decompressed.
    pub fn parse(data: &'a [u8], name: &str) -> Result<Self, BagError> {
        check_magic(data, name)?;
        let mut bag = Bag {
            data,
            name: Arc::from(name),
            profile: String::new(),
            library: String::new(),
            rosbag2: None,
            complete: false,
            schemas: RefCell::new(BTreeMap::new()),
            channels: RefCell::new(BTreeMap::new()),
            chunks: Vec::new(),
            loose: Vec::new(),
            statistics: None,
            compression: BTreeMap::new(),
        };
        let mut recs = Records { data, pos: 8 };
        let mut footer_end = None;
        while let Some(r) = recs.next_record(name)? {
            let body = &data[r.body.clone()];
            let mcap_err = |source| BagError::Mcap {
                path: name.to_owned(),
                offset: r.offset,
                source,
            };
            match r.opcode {
                op::MESSAGE => bag.loose.push((r.offset, r.body.clone())),
                op::CHUNK
                | op::HEADER
                | op::SCHEMA
                | op::CHANNEL
                | op::STATISTICS
                | op::METADATA
                | op::FOOTER => match mcap::parse_record(r.opcode, body).map_err(mcap_err)? {
                    Record::Header(h) => {
                        if h.profile != "ros2" {
                            log::warn!(
                                "{name}: profile is {:?}, not ros2: not a rosbag2 bag",
                                h.profile
                            );
                        }
                        bag.profile = h.profile;
                        bag.library = h.library;
                    }
                    Record::Chunk {
                        header,
                        data: cdata,
                    } => {
                        let start = r.body.end - cdata.len();
                        *bag.compression
                            .entry(header.compression.clone())
                            .or_default() += 1;
                        bag.chunks.push(ChunkLoc {
                            offset: r.offset,
                            header,
                            data: start..r.body.end,
                        });
                    }
                    Record::Schema {
                        header,
                        data: sdata,
                    } => {
                        bag.add_schema(header.id, header.name, header.encoding, &sdata);
                    }
                    Record::Channel(ch) => bag.add_channel(&ch),
                    Record::Statistics(s) => bag.statistics = Some(s),
                    Record::Metadata(m) if m.name == "rosbag2" => {
                        if let Some(text) = m.metadata.get("serialized_metadata") {
                            match BagMetadata::from_record_yaml(text) {
                                Ok(md) => bag.rosbag2 = Some(md),
                                Err(e) => log::warn!(
                                    "{name}: rosbag2 metadata record at offset {}: {e}",
                                    r.offset
                                ),
                            }
                        }
                    }
                    Record::Footer(_) => {
                        footer_end = Some(recs.pos);
                        break;
                    }
                    _ => {}
                },
                _ => {} // indexes, attachments, unknown records: not needed to read messages
            }
        }
        check_closed(data, footer_end, name)?;
        bag.complete = true;
        bag.discover_chunk_channels();
        Ok(bag)
    }

    /// A valid MCAP need not repeat its channels and schemas in the summary (the mcap
    /// Python library's `Writer(repeat_channels=False, repeat_schemas=False)`): when the
    /// summary declares none, or fewer than the statistics count messages for, the
    /// channels are read from the chunks, where they were first declared.
    fn discover_chunk_channels(&self) {
        let known: std::collections::BTreeSet<u16> =
            self.channels.borrow().keys().copied().collect();
        let missing = match &self.statistics {
            Some(st) => st
                .channel_message_counts
                .keys()
                .any(|id| !known.contains(id)),
            None => known.is_empty(),
        };
        if !missing || self.chunks.is_empty() {
            return;
        }
        for c in &self.chunks {
            let Ok(buf) = decompress_chunk(&c.header, &self.data[c.data.clone()]) else {
                continue; // a damaged chunk: reading its messages reports it
            };
            let mut recs = Records { data: &buf, pos: 0 };
            while let Ok(Some(r)) = recs.next_record("chunk") {
                if r.opcode != op::SCHEMA && r.opcode != op::CHANNEL {
                    continue;
                }
                match mcap::parse_record(r.opcode, &buf[r.body.clone()]) {
                    Ok(Record::Schema { header, data }) => {
                        self.add_schema(header.id, header.name, header.encoding, &data)
                    }
                    Ok(Record::Channel(ch)) => self.add_channel(&ch),
                    _ => {}
                }
            }
        }
    }

    fn add_schema(&self, id: u16, name: String, encoding: String, text: &[u8]) {
        let text = String::from_utf8_lossy(text).into_owned();
        self.schemas.borrow_mut().insert(id, (name, encoding, text));
    }

    fn add_channel(&self, ch: &mcap::records::Channel) {
        let info = channel_info(ch, &self.schemas.borrow(), &self.name);
        self.channels.borrow_mut().insert(ch.id, Arc::new(info));
    }

    /// The file name used in errors.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Channels known so far (all of them for a complete bag: the summary repeats them).
    pub fn channels(&self) -> Vec<Arc<ChannelInfo>> {
        self.channels.borrow().values().cloned().collect()
    }

    /// Chunk compression formats and how many chunks use each (`""` is none).
    pub fn compression(&self) -> &BTreeMap<String, u64> {
        &self.compression
    }

    /// Number of chunks.
    pub fn chunk_count(&self) -> usize {
        self.chunks.len()
    }

    /// First and last log time over all chunks (ns), if any messages.
    pub fn time_range_ns(&self) -> Option<(u64, u64)> {
        if let Some(s) = &self.statistics
            && s.message_count > 0
        {
            return Some((s.message_start_time, s.message_end_time));
        }
        let start = self
            .chunks
            .iter()
            .map(|c| c.header.message_start_time)
            .min()?;
        let end = self
            .chunks
            .iter()
            .map(|c| c.header.message_end_time)
            .max()?;
        Some((start, end))
    }

    /// Topics with their types and message counts (from the statistics record, or by reading).
    pub fn topics(&self) -> Vec<TopicInfo> {
        let counts: BTreeMap<u16, u64> = match &self.statistics {
            Some(s) => s.channel_message_counts.clone(),
            None => {
                let mut c = BTreeMap::new();
                for m in self.messages().flatten() {
                    *c.entry(m.channel.id).or_default() += 1;
                }
                c
            }
        };
        self.channels
            .borrow()
            .values()
            .map(|ch| TopicInfo {
                topic: ch.topic.clone(),
                type_name: ch.type_name.clone(),
                count: counts.get(&ch.id).copied().unwrap_or(0),
                qos: ch.qos.clone(),
                message_encoding: ch.message_encoding.clone(),
            })
            .collect()
    }

    /// rosbag2 metadata describing this file alone (as storage file `rel_path` of a
    /// directory bag), from what the file holds: its topics, their QoS and counts, its
    /// time range. What `m2v bag reindex` writes.
    pub fn file_metadata(&self, rel_path: &str) -> BagMetadata {
        let (start, end) = self.time_range_ns().unwrap_or((0, 0));
        BagMetadata::single_file(
            rel_path,
            start,
            end,
            self.topics()
                .into_iter()
                .map(|t| (t.topic, t.type_name, t.message_encoding, t.qos, t.count)),
            self.rosbag2
                .as_ref()
                .map_or_else(|| "motion2vec".to_owned(), |m| m.ros_distro.clone()),
        )
    }

    /// Every message, in log-time order across channels (ties in file order).
    pub fn messages(&self) -> Messages<'_, 'a> {
        let mut order: Vec<usize> = (0..self.chunks.len()).collect();
        order.sort_by_key(|&i| {
            (
                self.chunks[i].header.message_start_time,
                self.chunks[i].offset,
            )
        });
        Messages {
            bag: self,
            order,
            next: 0,
            heap: BinaryHeap::new(),
            counter: 0,
            loose_done: false,
            failed: false,
        }
    }

    fn message_from(
        &self,
        header: &mcap::records::MessageHeader,
        payload: Payload<'a>,
        offset: u64,
    ) -> Result<RawMessage<'a>, BagError> {
        let channel = self
            .channels
            .borrow()
            .get(&header.channel_id)
            .cloned()
            .ok_or_else(|| BagError::Format {
                path: self.name.to_string(),
                offset,
                detail: format!(
                    "message on channel {} which no channel record declares",
                    header.channel_id
                ),
            })?;
        Ok(RawMessage {
            channel,
            sequence: header.sequence,
            log_time_ns: header.log_time,
            publish_time_ns: header.publish_time,
            payload,
            bag_name: self.name.clone(),
        })
    }

    /// Decompresses one chunk (checking its CRC) and returns its messages.
    fn load_chunk(&self, c: &ChunkLoc) -> Result<Vec<RawMessage<'a>>, BagError> {
        let bad = |detail| BagError::Format {
            path: self.name.to_string(),
            offset: c.offset,
            detail,
        };
        let file: &'a [u8] = self.data;
        let buf = decompress_chunk(&c.header, &file[c.data.clone()]).map_err(bad)?;
        // messages point into the file (uncompressed) or share the decompressed buffer
        let (shared, base): (Option<Arc<Vec<u8>>>, usize) = match buf {
            std::borrow::Cow::Borrowed(_) => (None, c.data.start),
            std::borrow::Cow::Owned(v) => (Some(Arc::new(v)), 0),
        };
        let bytes: &[u8] = match &shared {
            Some(v) => v,
            None => &file[c.data.clone()],
        };
        let mut recs = Records {
            data: bytes,
            pos: 0,
        };
        let mut out = Vec::new();
        loop {
            let r = match recs.next_record("chunk") {
                Ok(Some(r)) => r,
                Ok(None) => break,
                Err(e) => return Err(bad(format!("inside the chunk: {e}"))),
            };
            let body = &bytes[r.body.clone()];
            if r.opcode == op::MESSAGE {
                // header: channel u16, sequence u32, log_time u64, publish_time u64 = 22 bytes
                if body.len() < 22 {
                    return Err(bad(format!(
                        "message record at chunk offset {} is too short",
                        r.offset
                    )));
                }
                let le16 = |b: &[u8]| u16::from_le_bytes([b[0], b[1]]);
                let le32 = |b: &[u8]| u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
                let le64 = |b: &[u8]| {
                    let mut a = [0u8; 8];
                    a.copy_from_slice(&b[..8]);
                    u64::from_le_bytes(a)
                };
                let header = mcap::records::MessageHeader {
                    channel_id: le16(&body[0..2]),
                    sequence: le32(&body[2..6]),
                    log_time: le64(&body[6..14]),
                    publish_time: le64(&body[14..22]),
                };
                let range = r.body.start + 22..r.body.end;
                let payload = match &shared {
                    Some(v) => Payload::Chunk(v.clone(), range),
                    None => Payload::File(&file[base + range.start..base + range.end]),
                };
                out.push(self.message_from(&header, payload, c.offset)?);
                continue;
            }
            match mcap::parse_record(r.opcode, body)
                .map_err(|e| bad(format!("record at chunk offset {}: {e}", r.offset)))?
            {
                Record::Schema { header, data } => {
                    self.add_schema(header.id, header.name, header.encoding, &data)
                }
                Record::Channel(ch) => self.add_channel(&ch),
                _ => {}
            }
        }
        Ok(out)
    }

    fn load_loose(&self) -> Result<Vec<RawMessage<'a>>, BagError> {
        let file: &'a [u8] = self.data;
        let mut out = Vec::with_capacity(self.loose.len());
        for (offset, body) in &self.loose {
            let rec = mcap::parse_record(op::MESSAGE, &file[body.clone()]).map_err(|source| {
                BagError::Mcap {
                    path: self.name.to_string(),
                    offset: *offset,
                    source,
                }
            })?;
            if let Record::Message { header, data } = rec {
                let start = body.end - data.len();
                out.push(self.message_from(
                    &header,
                    Payload::File(&file[start..body.end]),
                    *offset,
                )?);
            }
        }
        Ok(out)
    }
}

/// A message waiting in the chunk merge, keyed by (log time, arrival order).
type Pending<'a> = Reverse<ByKey<(u64, u64), RawMessage<'a>>>;

/// Iterator over a bag's messages in log-time order; decompresses chunks as needed,
/// holding only the chunks that overlap in time.
pub struct Messages<'b, 'a> {
    bag: &'b Bag<'a>,
    order: Vec<usize>,
    next: usize,
    heap: BinaryHeap<Pending<'a>>,
    counter: u64,
    loose_done: bool,
    failed: bool,
}

impl std::fmt::Debug for Messages<'_, '_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Messages")
            .field("next_chunk", &self.next)
            .field("pending", &self.heap.len())
            .finish()
    }
}

impl<'a> Messages<'_, 'a> {
    fn push_all(&mut self, msgs: Vec<RawMessage<'a>>) {
        for m in msgs {
            self.counter += 1;
            self.heap
                .push(Reverse(ByKey((m.log_time_ns, self.counter), m)));
        }
    }
}

impl<'a> Iterator for Messages<'_, 'a> {
    type Item = Result<RawMessage<'a>, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        if !self.loose_done {
            self.loose_done = true;
            match self.bag.load_loose() {
                Ok(m) => self.push_all(m),
                Err(e) => {
                    self.failed = true;
                    return Some(Err(e));
                }
            }
        }
        while self.next < self.order.len() {
            let c = &self.bag.chunks[self.order[self.next]];
            if let Some(Reverse(ByKey((first_ns, _), _))) = self.heap.peek()
                && c.header.message_start_time > *first_ns
            {
                break;
            }
            self.next += 1;
            match self.bag.load_chunk(c) {
                Ok(m) => self.push_all(m),
                Err(e) => {
                    self.failed = true;
                    return Some(Err(e));
                }
            }
        }
        self.heap.pop().map(|Reverse(ByKey(_, m))| Ok(m))
    }
}

/// The file must end with the closing magic right after its footer (`footer_end`): an
/// error when something else follows the footer, or when there is none.
fn check_closed(data: &[u8], footer_end: Option<usize>, name: &str) -> Result<(), BagError> {
    match footer_end {
        Some(end) if data.len() - end == 8 && &data[end..] == MAGIC => Ok(()),
        Some(end) => Err(BagError::Format {
            path: name.to_owned(),
            offset: end as u64,
            detail: "the footer is not followed by the closing MCAP magic".into(),
        }),
        None => Err(truncated(
            name,
            data.len() as u64,
            "data section (no footer)",
        )),
    }
}
