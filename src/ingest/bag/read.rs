//! Streaming the messages of a bag's MCAP files: chunked or not, zstd / lz4 / uncompressed
//! chunks, with or without a summary section or message indexes (only the data section is
//! read, from the start). The file is read a record at a time, never whole into memory. A
//! file that ends inside a record or a chunk, or whose chunk fails its CRC, is read as far as
//! it is valid: the reader stops there, records what went wrong ([`Damage`]) and goes on with
//! the bag's next split file.

use super::inflate::{AHEAD, Decoded, FAST_CHUNK_BYTES, Inflater, Walked, chunk_record, message_record};
use super::msgs::MsgType;
use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::PathBuf;
use std::sync::Arc;

/// A channel of the bag: its topic, message encoding and schema.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ChannelInfo {
    pub topic: String,
    pub message_encoding: String,
    /// The schema's name (the message type), empty without a schema.
    pub schema_name: String,
    /// The schema's encoding (`ros2msg`, `ros2idl`, `protobuf`, `jsonschema`, …).
    pub schema_encoding: String,
}

/// Where a file stopped being readable.
#[derive(Clone, Debug, PartialEq)]
pub struct Damage {
    pub file: PathBuf,
    /// Messages of the whole bag read before the damage.
    pub messages_before: u64,
    pub error: String,
}

/// One message handed to the caller.
#[derive(Clone, Copy)]
pub struct Msg<'a> {
    pub channel: &'a ChannelInfo,
    /// Which channel: (file number, channel id); the same key, the same `channel`.
    pub key: (usize, u16),
    pub log_time_ns: u64,
    pub data: &'a [u8],
    /// The decompressed chunk `data` lies in, and where in it: a reader keeping messages
    /// may keep the chunk (shared) instead of copying them. None for a message read record by
    /// record.
    pub chunk: Option<(&'a Arc<Vec<u8>>, usize)>,
}

/// What the reader hands out: one message, or a chunk's messages on one channel.
pub enum Run<'a> {
    One(Msg<'a>),
    Chunk(ChunkRun<'a>),
}

/// The messages of one channel in one chunk, in their order (the fast path: a chunk's
/// messages are handed out one run per channel, so that each topic's messages come in their
/// order and no message is handed out on its own).
pub struct ChunkRun<'a> {
    pub channel: &'a ChannelInfo,
    /// As [`Msg::key`].
    pub key: (usize, u16),
    /// The decompressed chunk.
    pub chunk: &'a Arc<Vec<u8>>,
    /// (log time, data start, data end in `chunk`) of each message.
    pub items: Vec<(u64, usize, usize)>,
    /// The messages decoded already (`PoseStamped`, `JointState`), one per item.
    pub decoded: Option<Decoded>,
}

impl Run<'_> {
    /// Each message of the run, in order.
    pub fn each(&self, mut g: impl FnMut(Msg<'_>)) {
        match self {
            Run::One(m) => g(*m),
            Run::Chunk(r) => {
                for &(log_time_ns, a, b) in &r.items {
                    g(Msg {
                        channel: r.channel,
                        key: r.key,
                        log_time_ns,
                        data: &r.chunk[a..b],
                        chunk: Some((r.chunk, a)),
                    });
                }
            }
        }
    }
}

/// A chunk walked on a decompressing thread ([`Walked`]), being handed out.
struct WalkedChunk {
    lead: Vec<(u8, usize, usize)>,
    /// The lead records handed on so far.
    lead_at: usize,
    /// The runs still to hand out, last first, with their messages decoded.
    runs: Vec<(u16, Vec<(u64, usize, usize)>, Option<Decoded>)>,
    /// Whether the runs were checked to be on channels of different topics.
    checked: bool,
}

/// A reader of one MCAP file after another.
///
/// Two ways of reading a file, with the same messages of each topic in the same order:
/// - whole chunks (the fast path, used first): the records are framed here (opcode, length,
///   body), each chunk record read whole and decompressed in one call into a reused buffer
///   on a thread of its own while the chunk before is handed out ([`super::inflate`]), its
///   CRC checked before any of its messages is handed out, and its records walked there into
///   one run per channel ([`Run::Chunk`]; a chunk that does not walk plainly, or holds two
///   channels of one topic, is walked here record by record, its messages one by one).
///   Message indexes are checked from their first bytes and passed over unread (the fast
///   path does not use them).
/// - record by record (the `mcap` crate's sans-I/O linear reader, decompressing a chunk as
///   its records are read): used
///   for a file from where the fast path meets anything it does not expect (a file cut short,
///   a bad CRC, a compression it does not know, a record that does not parse). The file is
///   then read again from its start this way, the messages already handed out skipped, so
///   that what is read of a damaged file, and the damage recorded, are exactly this reader's.
///
/// Across topics the order is the file's, chunk by chunk; within a chunk the fast path hands
/// out one channel's run after the other's.
pub struct BagStream {
    files: Vec<PathBuf>,
    /// Whether files are read whole chunks at a time first (false: record by record only,
    /// the reference the fast path is tested against).
    prefer_fast: bool,
    next_file: usize,
    file: Option<std::io::BufReader<std::fs::File>>,
    /// The record-by-record reader (the fast path frames the records itself).
    reader: LinearReader,
    /// Fast path: the body of the record just read, whether the file's magic was read and
    /// whether its footer was.
    rec: Vec<u8>,
    magic_read: bool,
    footer_read: bool,
    /// Whether the current file is read whole chunks at a time.
    fast: bool,
    /// The current decompressed chunk (fast path) and where its next record starts. Readers
    /// of its messages may hold it ([`Msg::chunk`]); the next chunk then goes into a buffer of
    /// `spare` they no longer hold, or a new one.
    chunk: Arc<Vec<u8>>,
    spare: Vec<Arc<Vec<u8>>>,
    chunk_at: usize,
    /// The current chunk as walked by its decompressing thread (fast path), while its runs
    /// are handed out.
    walked: Option<WalkedChunk>,
    /// The chunks decompressed ahead (fast path; from the first chunk on).
    inflate: Option<Inflater>,
    /// Buffers for the next chunks to decompress into.
    free: Vec<Vec<u8>>,
    /// A record met while chunks before it were in flight: read once they are.
    stash: Option<Stashed>,
    meta: Meta,
    pub damage: Vec<Damage>,
}

/// What the reader knows of the bag beyond the bytes: schemas, channels, counts.
struct Meta {
    schemas: BTreeMap<u16, (String, String)>,
    /// Channels by id, of the current file (ids are per file), with the messages read on
    /// each and not yet added to `counts`.
    channels: BTreeMap<u16, (ChannelInfo, u64)>,
    /// Messages read in the whole bag.
    messages: u64,
    /// Messages of the current file handed out.
    file_messages: u64,
    /// Messages of the current file to pass over (read again after the fast path stopped).
    skip: u64,
    counts: BTreeMap<String, (ChannelInfo, u64)>,
    /// Whether the current file's data section ended (a DataEnd or Footer record).
    ended: bool,
    /// The file number (1-based) for [`Msg::key`].
    file_no: usize,
    /// The channels of `decode_topics` whose schema is `PoseStamped` or `JointState`, and
    /// which: their runs are decoded on the decompressing threads ([`Decoded`]).
    decode: Arc<Vec<(u16, MsgType)>>,
    /// The topics whose messages are decoded ahead (the ones being read: none for a reader
    /// that only counts, as `bag info`).
    decode_topics: Vec<String>,
}

/// The file being read (`next_file` is one past it).
fn current_path(files: &[PathBuf], next_file: usize) -> PathBuf {
    files
        .get(next_file.saturating_sub(1))
        .cloned()
        .unwrap_or_default()
}

/// The record-by-record reader (the `mcap` crate decompressing chunks as it goes).
fn new_reader() -> LinearReader {
    // No end magic needed: a file cut short is read up to its last whole record.
    LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(FAST_CHUNK_BYTES),
    )
}

/// The bytes asked of a file at once: at least 64 KiB, at most 16 MiB (a record's claimed
/// length is not trusted with an allocation).
fn read_size(n: usize) -> usize {
    n.clamp(1 << 16, 16 << 20)
}

/// The buffer of `chunk` to decompress the next chunk into: its own if no reader holds it
/// any more, else one of `spare` that none holds (the held one kept as a spare), else a new one.
fn unshared<'a>(chunk: &'a mut Arc<Vec<u8>>, spare: &mut Vec<Arc<Vec<u8>>>) -> &'a mut Vec<u8> {
    if Arc::get_mut(chunk).is_none() {
        let free = spare.iter_mut().position(|b| Arc::get_mut(b).is_some());
        let next = free.map(|k| spare.swap_remove(k)).unwrap_or_default();
        let held = std::mem::replace(chunk, next);
        // As many as the readers can hold (their channels' batches), not more.
        if spare.len() < 48 {
            spare.push(held);
        }
    }
    Arc::make_mut(chunk)
}

/// What the fast path met after chunks still being decompressed.
enum Stashed {
    /// A record (its opcode and body).
    Record(u8, Vec<u8>),
    /// The end of the file.
    End,
}

/// [`message_index_fits`] on a whole body (what the tests compare with the crate's parse).
#[cfg(test)]
fn message_index_parses(body: &[u8]) -> bool {
    body.get(..6)
        .is_some_and(|head| message_index_fits(head, body.len()))
}

/// Whether a message index record whose body is `body_len` bytes and starts with `head` (its
/// first 6 bytes) is one the `mcap` crate parses — channel id (u16), a byte length (u32), then
/// 16-byte entries read while fewer bytes than that were read — checked without reading its
/// entries: the fast path passes over them unread (it does not use them; they are 16 bytes a
/// message: about a fifth of the bytes of the 1-hour bench bag). Trailing bytes are allowed,
/// as the crate allows them.
fn message_index_fits(head: &[u8], body_len: usize) -> bool {
    let Some(len) = head.get(2..6) else {
        return false;
    };
    let byte_len = u32::from_le_bytes([len[0], len[1], len[2], len[3]]) as usize;
    byte_len
        .div_ceil(16)
        .checked_mul(16)
        .and_then(|n| n.checked_add(6))
        .is_some_and(|n| n <= body_len)
}

/// What a record did: a message handed to the caller (and what it returned), or nothing.
enum Did<R> {
    Msg(Option<R>),
    Nothing,
}

impl Meta {
    fn flush_counts(&mut self) {
        for (info, n) in self.channels.values_mut() {
            if *n > 0 {
                if let Some(c) = self.counts.get_mut(&info.topic) {
                    c.1 += *n;
                }
                *n = 0;
            }
        }
    }

    fn schema(&mut self, id: u16, name: String, encoding: String) {
        self.schemas.insert(id, (name, encoding));
    }

    fn channel(&mut self, id: u16, schema_id: u16, topic: String, message_encoding: String) {
        let (schema_name, schema_encoding) = self.schemas.get(&schema_id).cloned().unwrap_or_default();
        let info = ChannelInfo {
            topic,
            message_encoding,
            schema_name,
            schema_encoding,
        };
        self.counts
            .entry(info.topic.clone())
            .or_insert_with(|| (info.clone(), 0));
        if let Some((old, n)) = self.channels.insert(id, (info, 0))
            && let Some(c) = self.counts.get_mut(&old.topic)
        {
            c.1 += n;
        }
        self.decode = Arc::new(
            self.channels
                .iter()
                .filter(|(_, (c, _))| self.decode_topics.contains(&c.topic))
                .filter_map(|(&id, (c, _))| match MsgType::parse(&c.schema_name) {
                    Some(t @ (MsgType::PoseStamped | MsgType::JointState)) => Some((id, t)),
                    _ => None,
                })
                .collect(),
        );
    }

    /// A message on channel `id`: counted and handed to `f`, unless its channel is unknown or
    /// it is one to pass over.
    fn message<R>(
        &mut self,
        id: u16,
        log_time_ns: u64,
        data: &[u8],
        chunk: Option<(&Arc<Vec<u8>>, usize)>,
        f: &mut impl FnMut(Run<'_>) -> Option<R>,
    ) -> Did<R> {
        let Some((ch, n)) = self.channels.get_mut(&id) else {
            return Did::Nothing;
        };
        if self.skip > 0 {
            self.skip -= 1;
            return Did::Nothing;
        }
        self.messages += 1;
        self.file_messages += 1;
        *n += 1;
        Did::Msg(f(Run::One(Msg {
            channel: ch,
            key: (self.file_no, id),
            log_time_ns,
            data,
            chunk,
        })))
    }

    /// A chunk's messages on channel `id` (the fast path, where no message is passed over):
    /// counted and handed to `f` whole, unless the channel is unknown.
    fn run<R>(
        &mut self,
        id: u16,
        items: Vec<(u64, usize, usize)>,
        decoded: Option<Decoded>,
        chunk: &Arc<Vec<u8>>,
        f: &mut impl FnMut(Run<'_>) -> Option<R>,
    ) -> Did<R> {
        let Some((ch, n)) = self.channels.get_mut(&id) else {
            return Did::Nothing;
        };
        let k = items.len() as u64;
        self.messages += k;
        self.file_messages += k;
        *n += k;
        Did::Msg(f(Run::Chunk(ChunkRun {
            channel: ch,
            key: (self.file_no, id),
            chunk,
            items,
            decoded,
        })))
    }

    /// Whether two of `ids` are channels of one topic (whose messages are then handed out in
    /// the chunk's order, not a run per channel).
    fn topic_shared(&self, ids: impl Iterator<Item = u16>) -> bool {
        let topics: Vec<&str> = ids
            .filter_map(|id| self.channels.get(&id).map(|c| c.0.topic.as_str()))
            .collect();
        topics.iter().enumerate().any(|(k, t)| topics[..k].contains(t))
    }

    /// A parsed record (either path).
    fn record<R>(&mut self, rec: Record<'_>, f: &mut impl FnMut(Run<'_>) -> Option<R>) -> Did<R> {
        match rec {
            Record::Schema { header, .. } => self.schema(header.id, header.name, header.encoding),
            Record::Channel(c) => self.channel(c.id, c.schema_id, c.topic, c.message_encoding),
            Record::Message { header, data } => {
                return self.message(header.channel_id, header.log_time, &data, None, f);
            }
            Record::DataEnd(_) | Record::Footer(_) => self.ended = true,
            _ => {}
        }
        Did::Nothing
    }
}

impl BagStream {
    pub fn new(files: Vec<PathBuf>) -> BagStream {
        BagStream {
            files,
            prefer_fast: true,
            next_file: 0,
            file: None,
            reader: new_reader(),
            rec: Vec::new(),
            magic_read: false,
            footer_read: false,
            fast: true,
            chunk: Arc::default(),
            spare: Vec::new(),
            chunk_at: 0,
            walked: None,
            inflate: None,
            free: Vec::new(),
            stash: None,
            meta: Meta {
                schemas: BTreeMap::new(),
                channels: BTreeMap::new(),
                messages: 0,
                file_messages: 0,
                skip: 0,
                counts: BTreeMap::new(),
                ended: false,
                file_no: 0,
                decode: Arc::default(),
                decode_topics: Vec::new(),
            },
            damage: Vec::new(),
        }
    }

    /// Decodes the messages of `topics` ahead, on the decompressing threads (where they are
    /// `PoseStamped` or `JointState`): for the reader that hands them to their topics.
    pub fn decoding(mut self, topics: &[String]) -> BagStream {
        self.meta.decode_topics = topics.to_vec();
        self
    }

    /// A reader of record by record only (what the fast path must match).
    pub fn record_by_record(files: Vec<PathBuf>) -> BagStream {
        BagStream {
            prefer_fast: false,
            ..BagStream::new(files)
        }
    }

    /// Messages read in the whole bag.
    pub fn messages(&self) -> u64 {
        self.meta.messages
    }

    /// Messages read per topic (complete once [`Self::next`] has returned `None`).
    pub fn counts(&self) -> &BTreeMap<String, (ChannelInfo, u64)> {
        &self.meta.counts
    }

    /// Opens the next file; false when there is none.
    fn open_next(&mut self) -> Result<bool, (PathBuf, String)> {
        let Some(p) = self.files.get(self.next_file).cloned() else {
            return Ok(false);
        };
        self.next_file += 1;
        let f = std::fs::File::open(&p).map_err(|e| (p.clone(), e.to_string()))?;
        let mut magic = [0u8; 8];
        let n = (&f).read(&mut magic).map_err(|e| (p.clone(), e.to_string()))?;
        if n == 0 {
            return Err((p, "the file is empty (0 bytes): an empty bag".into()));
        }
        if &magic[..n.min(8)] != &mcap::MAGIC[..n.min(8)] || n < 8 {
            let what = if magic.starts_with(b"SQLite f") {
                format!("a SQLite (.db3) rosbag2 file; {}", super::files::CONVERT_HINT)
            } else if magic.starts_with(b"#ROSBAG") {
                format!("a ROS 1 bag; {}", super::files::CONVERT_HINT)
            } else {
                "not an MCAP file (no MCAP magic at its start)".to_string()
            };
            return Err((p, what));
        }
        let f = std::fs::File::open(&p).map_err(|e| (p.clone(), e.to_string()))?;
        self.meta.file_messages = 0;
        self.start_file(f, self.prefer_fast);
        Ok(true)
    }

    /// Starts reading `f` from its beginning, whole chunks at a time or record by record,
    /// passing over the first `meta.file_messages` messages (those handed out already when
    /// the file is read again).
    fn start_file(&mut self, f: std::fs::File, fast: bool) {
        // (Small: a record longer than the buffer is read straight into its own buffer.)
        self.file = Some(std::io::BufReader::with_capacity(1 << 16, f));
        self.fast = fast;
        self.reader = new_reader();
        self.magic_read = false;
        self.footer_read = false;
        self.chunk = Arc::default();
        self.chunk_at = 0;
        self.walked = None;
        if let Some(inf) = self.inflate.as_mut() {
            self.free.extend(inf.cancel());
        }
        self.stash = None;
        let m = &mut self.meta;
        m.flush_counts();
        m.channels.clear();
        m.schemas.clear();
        m.decode = Arc::default();
        m.ended = false;
        m.file_no = self.next_file;
        m.skip = m.file_messages;
    }

    /// The fast path's next record (its body in `self.rec`): `Some(Some(opcode))`,
    /// `Some(None)` past the footer, `None` for what the fast path does not read — a record
    /// cut short or longer than [`FAST_CHUNK_BYTES`], an end without a footer, a read error —
    /// which the record-by-record reader then reads.
    fn fast_record(&mut self) -> Option<Option<u8>> {
        if self.footer_read {
            return Some(None);
        }
        let file = self.file.as_mut()?;
        if !self.magic_read {
            let mut magic = [0u8; 8];
            file.read_exact(&mut magic).ok()?;
            if magic != *mcap::MAGIC {
                return None;
            }
            self.magic_read = true;
        }
        let mut head = [0u8; 9];
        let len = loop {
            file.read_exact(&mut head).ok()?;
            let len = usize::try_from(u64::from_le_bytes(head[1..].try_into().ok()?)).ok()?;
            if len > FAST_CHUNK_BYTES {
                return None;
            }
            if head[0] != mcap::records::op::MESSAGE_INDEX {
                break len;
            }
            // A message index (16 bytes a message, up to half of a bag's bytes): checked
            // from its first bytes and passed over unread. A file that ends inside it fails
            // the next read, and the record-by-record reader then reads the file.
            let mut index_head = [0u8; 6];
            if len < 6 || file.read_exact(&mut index_head).is_err() || !message_index_fits(&index_head, len) {
                return None;
            }
            file.seek_relative(i64::try_from(len - 6).ok()?).ok()?;
        };
        self.rec.clear();
        let n = file.by_ref().take(len as u64).read_to_end(&mut self.rec).ok()?;
        if n != len {
            return None;
        }
        self.footer_read = head[0] == mcap::records::op::FOOTER;
        Some(Some(head[0]))
    }

    /// The fast path met what it does not read: the file again, record by record.
    fn slow_down(&mut self) -> Result<(), (PathBuf, String)> {
        let p = current_path(&self.files, self.next_file);
        let f = std::fs::File::open(&p).map_err(|e| (p.clone(), e.to_string()))?;
        self.start_file(f, false);
        Ok(())
    }

    /// The next message; `f` sees it and returns what the caller keeps. Errors are about
    /// opening a file (not MCAP, unreadable); damage inside a file ends that file only.
    pub fn next<R>(
        &mut self,
        mut f: impl FnMut(Run<'_>) -> Option<R>,
    ) -> Result<Option<R>, (PathBuf, String)> {
        loop {
            // A chunk walked on its decompressing thread: its Schema / Channel records, then
            // its runs (fast path).
            while let Some(w) = self.walked.as_mut() {
                if let Some(&(op, a, b)) = w.lead.get(w.lead_at) {
                    w.lead_at += 1;
                    match mcap::parse_record(op, &self.chunk[a..b]) {
                        Ok(rec) => {
                            // (Schema and Channel records: no message.)
                            self.meta.record(rec, &mut f);
                        }
                        Err(_) => {
                            self.slow_down()?;
                            break;
                        }
                    }
                    continue;
                }
                if !w.checked {
                    w.checked = true;
                    let ids = w.runs.iter().map(|r| r.0);
                    if self.meta.skip > 0 || self.meta.topic_shared(ids) {
                        // Handed out in the chunk's order instead: from its first message.
                        self.chunk_at = w.lead.last().map_or(0, |l| l.2);
                        self.walked = None;
                        break;
                    }
                }
                let Some((id, items, decoded)) = w.runs.pop() else {
                    self.walked = None;
                    break;
                };
                if let Did::Msg(Some(r)) = self.meta.run(id, items, decoded, &self.chunk, &mut f) {
                    return Ok(Some(r));
                }
            }
            // The records of the chunk being read (fast path).
            while self.chunk_at < self.chunk.len() {
                let Some((op, body)) = chunk_record(&self.chunk, &mut self.chunk_at) else {
                    self.slow_down()?;
                    break;
                };
                let did = if op == mcap::records::op::MESSAGE {
                    match message_record(body) {
                        Some((id, log, data)) => {
                            let at = data.as_ptr() as usize - self.chunk.as_ptr() as usize;
                            self.meta.message(id, log, data, Some((&self.chunk, at)), &mut f)
                        }
                        None => {
                            self.slow_down()?;
                            break;
                        }
                    }
                } else {
                    match mcap::parse_record(op, body) {
                        Ok(rec) => self.meta.record(rec, &mut f),
                        Err(_) => {
                            self.slow_down()?;
                            break;
                        }
                    }
                };
                if let Did::Msg(Some(r)) = did {
                    return Ok(Some(r));
                }
            }
            // The chunk is walked: the next one decompressed, once it is due (as many ahead
            // as allowed, or a record after them waiting).
            let in_flight = self.inflate.as_ref().map_or(0, Inflater::in_flight);
            if in_flight > 0 && (in_flight >= AHEAD || self.stash.is_some()) {
                match self.inflate.as_mut().and_then(Inflater::take) {
                    Some((next, walked)) => {
                        let buf = unshared(&mut self.chunk, &mut self.spare);
                        self.free.push(std::mem::replace(buf, next));
                        self.chunk_at = 0;
                        if let Some(Walked { lead, runs, decoded }) = walked {
                            let mut decoded = decoded.into_iter();
                            let mut runs: Vec<_> = runs
                                .into_iter()
                                .map(|(id, items)| (id, items, decoded.next().flatten()))
                                .collect();
                            runs.reverse();
                            self.walked = Some(WalkedChunk {
                                lead,
                                lead_at: 0,
                                runs,
                                checked: false,
                            });
                            self.chunk_at = self.chunk.len();
                        }
                    }
                    None => self.slow_down()?,
                }
                continue;
            }
            let stashed = self.stash.take();
            if stashed.is_none() && self.file.is_none() && !self.open_next()? {
                self.meta.flush_counts();
                return Ok(None);
            }
            let event = match &stashed {
                Some(Stashed::Record(opcode, data)) => Some(Ok(LinearReadEvent::Record {
                    opcode: *opcode,
                    data,
                })),
                Some(Stashed::End) => None,
                None if self.fast => match self.fast_record() {
                    Some(Some(opcode)) => Some(Ok(LinearReadEvent::Record {
                        opcode,
                        data: &self.rec,
                    })),
                    Some(None) => None,
                    None => {
                        self.slow_down()?;
                        continue;
                    }
                },
                None => self.reader.next_event(),
            };
            let event = match event {
                None if in_flight > 0 => {
                    self.stash = Some(Stashed::End);
                    continue;
                }
                None => {
                    // A file cut at a record boundary reads without an error: no end records.
                    if !self.meta.ended {
                        self.damage.push(Damage {
                            file: current_path(&self.files, self.next_file),
                            messages_before: self.meta.messages,
                            error: "the file ends without its DataEnd / Footer records (cut short)".into(),
                        });
                    }
                    self.file = None;
                    continue;
                }
                // (Only the record-by-record reader's events are errors: the fast path frames
                // its records itself.)
                Some(Err(e)) => {
                    self.damage.push(Damage {
                        file: current_path(&self.files, self.next_file),
                        messages_before: self.meta.messages,
                        error: e.to_string(),
                    });
                    self.file = None;
                    continue;
                }
                Some(Ok(ev)) => ev,
            };
            match event {
                LinearReadEvent::ReadRequest(n) => {
                    let Some(file) = self.file.as_mut() else { continue };
                    let buf = self.reader.insert(read_size(n));
                    let read = loop {
                        match file.read(buf) {
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                            r => break r,
                        }
                    };
                    match read {
                        Ok(k) => self.reader.notify_read(k),
                        Err(e) => {
                            let p = current_path(&self.files, self.next_file);
                            return Err((p, e.to_string()));
                        }
                    }
                }
                LinearReadEvent::Record { opcode, .. } if self.fast && opcode == mcap::records::op::CHUNK => {
                    let out = self.free.pop().unwrap_or_default();
                    let inflate = self.inflate.get_or_insert_with(Inflater::new);
                    let record = std::mem::replace(&mut self.rec, inflate.spare_record());
                    inflate.submit(record, out, self.meta.decode.clone());
                }
                // After chunks in flight (a message outside a chunk too): read once their
                // messages are.
                LinearReadEvent::Record { opcode, data } if in_flight > 0 => {
                    self.stash = Some(Stashed::Record(opcode, data.to_vec()));
                }
                LinearReadEvent::Record { opcode, data }
                    if self.fast && opcode == mcap::records::op::MESSAGE =>
                {
                    let did = match message_record(data) {
                        Some((id, log, data)) => self.meta.message(id, log, data, None, &mut f),
                        None => {
                            self.slow_down()?;
                            continue;
                        }
                    };
                    if let Did::Msg(Some(r)) = did {
                        return Ok(Some(r));
                    }
                }
                LinearReadEvent::Record { opcode, data } => {
                    let rec = match mcap::parse_record(opcode, data) {
                        Ok(r) => r,
                        Err(_) if self.fast => {
                            self.slow_down()?;
                            continue;
                        }
                        Err(e) => {
                            let p = current_path(&self.files, self.next_file);
                            self.damage.push(Damage {
                                file: p,
                                messages_before: self.meta.messages,
                                error: format!("a record does not parse: {e}"),
                            });
                            self.file = None;
                            continue;
                        }
                    };
                    if let Did::Msg(Some(r)) = self.meta.record(rec, &mut f) {
                        return Ok(Some(r));
                    }
                }
            }
        }
    }

    /// Reads to the end (counting every topic's messages).
    pub fn drain(&mut self) -> Result<(), (PathBuf, String)> {
        while self.next(|_| None::<()>)?.is_some() {}
        Ok(())
    }
}

/// The topics seen, one line each: `topic  type  (encoding)  count` — for `bag info` and the
/// error of a topic that is not in the bag.
pub fn topic_lines(counts: &BTreeMap<String, (ChannelInfo, u64)>) -> Vec<String> {
    counts
        .iter()
        .map(|(topic, (c, n))| {
            let ty = if c.schema_name.is_empty() {
                "(no schema)"
            } else {
                &c.schema_name
            };
            format!(
                "{topic}  {ty}  [{}/{}]  {n} messages",
                c.schema_encoding, c.message_encoding
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// A bag of two topics: `n` messages of growing sizes, alternating.
    fn bag(compression: Option<mcap::Compression>, chunked: bool, chunk_size: u64, n: usize) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        let mut w = mcap::WriteOptions::new()
            .compression(compression)
            .use_chunks(chunked)
            .chunk_size(Some(chunk_size))
            .profile("ros2")
            .create(&mut out)
            .unwrap();
        let s = w
            .add_schema("sensor_msgs/msg/JointState", "ros2msg", b"")
            .unwrap();
        let a = w.add_channel(s, "/a", "cdr", &BTreeMap::new()).unwrap();
        let s2 = w
            .add_schema("geometry_msgs/msg/PoseStamped", "ros2msg", b"")
            .unwrap();
        let b = w.add_channel(s2, "/b", "cdr", &BTreeMap::new()).unwrap();
        for k in 0..n {
            let h = mcap::records::MessageHeader {
                channel_id: if k % 3 == 0 { b } else { a },
                sequence: k as u32,
                log_time: 1000 + k as u64,
                publish_time: 1000 + k as u64,
            };
            let data: Vec<u8> = (0..(k % 50) + 4).map(|i| (i * 7 + k) as u8).collect();
            w.write_to_known_channel(&h, &data).unwrap();
        }
        w.finish().unwrap();
        drop(w);
        out.into_inner()
    }

    /// Everything a reader gives: each topic's messages in their order (key, log time,
    /// bytes; the order across topics is not the reader's promise: a chunk's messages come a
    /// run per channel), the damage and the counts, or the error.
    fn read_all(mut s: BagStream) -> String {
        let mut topics: BTreeMap<String, String> = BTreeMap::new();
        let r = loop {
            let got = s.next(|run| {
                run.each(|m| {
                    let line = format!("{:?} {} {:?}\n", m.key, m.log_time_ns, m.data);
                    topics.entry(m.channel.topic.clone()).or_default().push_str(&line);
                });
                Some(())
            });
            match got {
                Ok(Some(())) => {}
                Ok(None) => break Ok(()),
                Err(e) => break Err(e),
            }
        };
        let out: String = topics.iter().map(|(t, m)| format!("{t}:\n{m}")).collect();
        format!("{out}{r:?}\n{:?}\n{} {:?}", s.damage, s.messages(), s.counts())
    }

    fn both(files: &[PathBuf]) -> (String, String) {
        (
            read_all(BagStream::new(files.to_vec())),
            read_all(BagStream::record_by_record(files.to_vec())),
        )
    }

    /// The first line where the two readings differ, and the line count.
    fn first_difference(a: &str, b: &str) -> String {
        let (la, lb): (Vec<&str>, Vec<&str>) = (a.lines().collect(), b.lines().collect());
        match (0..la.len().max(lb.len())).find(|&k| la.get(k) != lb.get(k)) {
            Some(k) => format!(
                "line {k}: {:?} vs {:?} ({} vs {} lines)",
                la.get(k),
                lb.get(k),
                la.len(),
                lb.len()
            ),
            None => "the same".into(),
        }
    }

    /// The records of an MCAP file (chunks whole): (opcode, body).
    fn records(bytes: &[u8]) -> Vec<(u8, Vec<u8>)> {
        let mut r = LinearReader::new_with_options(LinearReaderOptions::default().with_emit_chunks(true));
        r.insert(bytes.len()).copy_from_slice(bytes);
        r.notify_read(bytes.len());
        let mut out = Vec::new();
        while let Some(ev) = r.next_event() {
            if let LinearReadEvent::Record { opcode, data } = ev.unwrap() {
                out.push((opcode, data.to_vec()));
            }
        }
        out
    }

    #[test]
    fn two_channels_of_one_topic_keep_the_chunks_order() {
        // Two channels on one topic (the same topic with other metadata is another channel):
        // a chunk handed out a run per channel would reorder the topic's messages, so such a
        // chunk is handed out in its records' order.
        let mut out = std::io::Cursor::new(Vec::new());
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(600))
            .profile("ros2")
            .create(&mut out)
            .unwrap();
        let s = w
            .add_schema("geometry_msgs/msg/PoseStamped", "ros2msg", b"")
            .unwrap();
        let other = BTreeMap::from([("publisher".to_string(), "2".to_string())]);
        let ids = [
            w.add_channel(s, "/a", "cdr", &BTreeMap::new()).unwrap(),
            w.add_channel(s, "/a", "cdr", &other).unwrap(),
            w.add_channel(s, "/b", "cdr", &BTreeMap::new()).unwrap(),
        ];
        assert_ne!(ids[0], ids[1]);
        for k in 0..150u64 {
            let h = mcap::records::MessageHeader {
                channel_id: ids[k as usize % 3],
                sequence: k as u32,
                log_time: 1000 + k,
                publish_time: 1000 + k,
            };
            w.write_to_known_channel(&h, &k.to_le_bytes()).unwrap();
        }
        w.finish().unwrap();
        drop(w);
        let d = std::env::temp_dir().join(format!("poecal-bagtwo-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("two.mcap");
        std::fs::write(&p, out.into_inner()).unwrap();
        let (fast, slow) = both(std::slice::from_ref(&p));
        assert_eq!(fast, slow, "{}", first_difference(&fast, &slow));
        assert!(slow.contains("[]\n150 "), "every message read, no damage: {slow}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_message_between_chunks_comes_after_the_chunks_before_it() {
        // Chunks with messages outside any chunk between them (valid MCAP, if rare): the
        // fast path decompresses chunks ahead, and must still hand the lone messages out
        // after the messages of the chunks before them.
        let chunked = records(&bag(Some(mcap::Compression::Zstd), true, 400, 90));
        let lone: Vec<_> = records(&bag(None, false, 400, 4))
            .into_iter()
            .filter(|r| r.0 == mcap::records::op::MESSAGE)
            .collect();
        let mut file = mcap::MAGIC.to_vec();
        let mut chunks = 0;
        for (op, body) in &chunked {
            let mut put = |op: u8, body: &[u8]| {
                file.push(op);
                file.extend_from_slice(&(body.len() as u64).to_le_bytes());
                file.extend_from_slice(body);
            };
            put(*op, body);
            if *op == mcap::records::op::CHUNK {
                chunks += 1;
                if chunks == 2 {
                    lone.iter().for_each(|(op, body)| put(*op, body));
                }
            }
        }
        file.extend_from_slice(mcap::MAGIC);
        assert!(chunks > AHEAD + 2, "{chunks} chunks");
        let d = std::env::temp_dir().join(format!("poecal-bagmixed-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("mixed.mcap");
        std::fs::write(&p, &file).unwrap();
        let (fast, slow) = both(std::slice::from_ref(&p));
        assert_eq!(fast, slow, "{}", first_difference(&fast, &slow));
        assert!(slow.contains("[]\n94 "), "every message read, no damage: {slow}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn the_message_index_check_is_the_crates_parse() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        for _ in 0..20_000 {
            let n = rng.random_range(0..72usize);
            let mut body: Vec<u8> = (0..n).map(|_| rng.random()).collect();
            if n >= 6 {
                // A byte length near the body's, so that both outcomes occur.
                let len = (n as i64 - 6 + rng.random_range(-20..20i64)).max(0) as u32;
                body[2..6].copy_from_slice(&len.to_le_bytes());
            }
            let crate_parses = mcap::parse_record(mcap::records::op::MESSAGE_INDEX, &body).is_ok();
            assert_eq!(message_index_parses(&body), crate_parses, "{body:?}");
        }
    }

    #[test]
    fn whole_chunks_read_what_record_by_record_reads_whatever_the_bytes() {
        let d = std::env::temp_dir().join(format!("poecal-bagread-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let layouts = [
            (Some(mcap::Compression::Zstd), true, 4096),
            (Some(mcap::Compression::Lz4), true, 4096),
            (None, true, 2048),
            (None, false, 4096),
            (Some(mcap::Compression::Zstd), true, 1 << 20),
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(28);
        for (li, (c, chunked, size)) in layouts.into_iter().enumerate() {
            let b = bag(c, chunked, size, 400);
            let p = d.join(format!("l{li}.mcap"));
            std::fs::write(&p, &b).unwrap();
            let (fast, slow) = both(std::slice::from_ref(&p));
            assert!(fast == slow, "layout {li}: {}", first_difference(&fast, &slow));
            assert!(
                fast.contains("Ok(())\n[]\n400 "),
                "layout {li}: {}",
                &fast[fast.len() - 300..]
            );
            // Two split files: the same messages twice, keys per file.
            let q = d.join(format!("l{li}b.mcap"));
            std::fs::write(&q, &b).unwrap();
            let (fast, slow) = both(&[p.clone(), q]);
            assert!(
                fast == slow,
                "layout {li}, split: {}",
                first_difference(&fast, &slow)
            );
            // Cut short anywhere, and bytes changed anywhere (inside compressed chunks, CRCs,
            // lengths, opcodes): the same messages, damage and counts.
            for k in 0..150 {
                let mut m = b.clone();
                if k % 2 == 0 {
                    m.truncate(rng.random_range(8..b.len()));
                } else {
                    for _ in 0..rng.random_range(1..4) {
                        let at = rng.random_range(8..m.len());
                        m[at] ^= 1 << rng.random_range(0..8);
                    }
                }
                std::fs::write(&p, &m).unwrap();
                let (fast, slow) = both(std::slice::from_ref(&p));
                assert!(
                    fast == slow,
                    "layout {li}, edit {k}: {}",
                    first_difference(&fast, &slow)
                );
            }
        }
        let _ = std::fs::remove_dir_all(&d);
    }
}
