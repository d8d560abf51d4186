//! Streaming the messages of a bag's MCAP files with the `mcap` crate's sans-I/O linear
//! reader: chunked or not, zstd / lz4 / uncompressed chunks, with or without a summary
//! section or message indexes (only the data section is read, from the start). The file is
//! read in blocks, never whole into memory. A file that ends inside a record or a chunk, or
//! whose chunk fails its CRC, is read as far as it is valid: the reader stops there, records
//! what went wrong ([`Damage`]) and goes on with the bag's next split file.

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::PathBuf;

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
pub struct Msg<'a> {
    pub channel: &'a ChannelInfo,
    /// Which channel: (file number, channel id); the same key, the same `channel`.
    pub key: (usize, u16),
    pub log_time_ns: u64,
    pub data: &'a [u8],
}

/// A reader of one MCAP file after another.
pub struct BagStream {
    files: Vec<PathBuf>,
    next_file: usize,
    file: Option<std::fs::File>,
    reader: LinearReader,
    schemas: BTreeMap<u16, (String, String)>,
    /// Channels by id, of the current file (ids are per file).
    channels: BTreeMap<u16, ChannelInfo>,
    /// Messages read in the whole bag.
    pub messages: u64,
    /// Messages read per topic.
    pub counts: BTreeMap<String, (ChannelInfo, u64)>,
    pub damage: Vec<Damage>,
    /// Whether the current file's data section ended (a DataEnd or Footer record).
    ended: bool,
}

/// The file being read (`next_file` is one past it).
fn current_path(files: &[PathBuf], next_file: usize) -> PathBuf {
    files
        .get(next_file.saturating_sub(1))
        .cloned()
        .unwrap_or_default()
}

fn new_reader() -> LinearReader {
    // No end magic needed: a file cut short is read up to its last whole record.
    LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true),
    )
}

impl BagStream {
    pub fn new(files: Vec<PathBuf>) -> BagStream {
        BagStream {
            files,
            next_file: 0,
            file: None,
            reader: new_reader(),
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            messages: 0,
            counts: BTreeMap::new(),
            damage: Vec::new(),
            ended: false,
        }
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
        self.file = Some(f);
        self.reader = new_reader();
        self.channels.clear();
        self.schemas.clear();
        self.ended = false;
        Ok(true)
    }

    /// The next message; `f` sees it and returns what the caller keeps. Errors are about
    /// opening a file (not MCAP, unreadable); damage inside a file ends that file only.
    pub fn next<R>(
        &mut self,
        mut f: impl FnMut(Msg<'_>) -> Option<R>,
    ) -> Result<Option<R>, (PathBuf, String)> {
        loop {
            if self.file.is_none() && !self.open_next()? {
                return Ok(None);
            }
            let event = match self.reader.next_event() {
                None => {
                    // A file cut at a record boundary reads without an error: no end records.
                    if !self.ended {
                        self.damage.push(Damage {
                            file: current_path(&self.files, self.next_file),
                            messages_before: self.messages,
                            error: "the file ends without its DataEnd / Footer records (cut short)".into(),
                        });
                    }
                    self.file = None;
                    continue;
                }
                Some(Err(e)) => {
                    self.damage.push(Damage {
                        file: current_path(&self.files, self.next_file),
                        messages_before: self.messages,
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
                    let buf = self.reader.insert(n.max(1 << 16));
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
                LinearReadEvent::Record { opcode, data } => {
                    let rec = match mcap::parse_record(opcode, data) {
                        Ok(r) => r,
                        Err(e) => {
                            let p = current_path(&self.files, self.next_file);
                            self.damage.push(Damage {
                                file: p,
                                messages_before: self.messages,
                                error: format!("a record does not parse: {e}"),
                            });
                            self.file = None;
                            continue;
                        }
                    };
                    match rec {
                        Record::Schema { header, .. } => {
                            self.schemas.insert(header.id, (header.name, header.encoding));
                        }
                        Record::Channel(c) => {
                            let (schema_name, schema_encoding) =
                                self.schemas.get(&c.schema_id).cloned().unwrap_or_default();
                            let info = ChannelInfo {
                                topic: c.topic,
                                message_encoding: c.message_encoding,
                                schema_name,
                                schema_encoding,
                            };
                            self.counts
                                .entry(info.topic.clone())
                                .or_insert_with(|| (info.clone(), 0));
                            self.channels.insert(c.id, info);
                        }
                        Record::Message { header, data } => {
                            let Some(ch) = self.channels.get(&header.channel_id) else {
                                continue;
                            };
                            self.messages += 1;
                            if let Some(c) = self.counts.get_mut(&ch.topic) {
                                c.1 += 1;
                            }
                            let msg = Msg {
                                channel: ch,
                                key: (self.next_file, header.channel_id),
                                log_time_ns: header.log_time,
                                data: &data,
                            };
                            if let Some(r) = f(msg) {
                                return Ok(Some(r));
                            }
                        }
                        Record::DataEnd(_) | Record::Footer(_) => self.ended = true,
                        _ => {}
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

/// What the reader thread sends a topic's consumer, in file order.
pub enum Event {
    /// Messages of the topic: the channel they are on, then (log time, serialized message).
    Msgs {
        channel: ChannelInfo,
        /// The messages' bytes, one after the other.
        data: Vec<u8>,
        /// (log time, start, end in `data`) of each message.
        items: Vec<(u64, usize, usize)>,
    },
    /// A file stopped being readable here.
    Damage(Damage),
    /// The end of the bag: messages read and the count per topic.
    End {
        messages: u64,
        counts: BTreeMap<String, (ChannelInfo, u64)>,
    },
    /// A file could not be opened (not MCAP, unreadable).
    Error(PathBuf, String),
}

/// Messages per [`Event::Msgs`].
const BATCH: usize = 2048;

/// Reads the bag once on a thread of its own and hands each of `topics` its messages (one
/// receiver per topic, in that order): both sections of a session that name the same bag
/// share one pass over it (one decompression of every chunk), while each is parsed on its
/// own thread. The thread stops when every receiver is gone.
pub fn spawn_reader(files: Vec<PathBuf>, topics: Vec<String>) -> Vec<std::sync::mpsc::Receiver<Event>> {
    let (txs, rxs): (Vec<_>, Vec<_>) = topics
        .iter()
        .map(|_| std::sync::mpsc::sync_channel::<Event>(8))
        .unzip();
    std::thread::spawn(move || {
        let mut stream = BagStream::new(files);
        // Per topic: the batch, its channel key and info.
        let mut pending: Vec<Pending> = topics.iter().map(|_| Pending::default()).collect();
        let mut alive = vec![true; topics.len()];
        let send = |alive: &mut Vec<bool>, k: usize, e: Event| {
            if alive[k] && txs[k].send(e).is_err() {
                alive[k] = false;
            }
        };
        let flush = |alive: &mut Vec<bool>, pending: &mut Vec<Pending>, k: usize| {
            let p = &mut pending[k];
            if !p.items.is_empty() {
                let e = Event::Msgs {
                    channel: p.channel.clone(),
                    data: std::mem::take(&mut p.data),
                    items: std::mem::take(&mut p.items),
                };
                send(alive, k, e);
            }
        };
        let mut damage_seen = 0;
        loop {
            let r = stream.next(|m| {
                let k = topics.iter().position(|t| *t == m.channel.topic)?;
                let p = &mut pending[k];
                let new_channel = p.key != Some(m.key);
                if new_channel && !p.items.is_empty() {
                    // A batch holds one channel's messages: this one goes into the next.
                    p.key = Some(m.key);
                    return Some((k, Some(m.channel.clone()), m.log_time_ns, m.data.to_vec()));
                }
                if new_channel {
                    p.channel = m.channel.clone();
                }
                p.key = Some(m.key);
                let a = p.data.len();
                p.data.extend_from_slice(m.data);
                p.items.push((m.log_time_ns, a, p.data.len()));
                Some((k, None, 0, Vec::new()))
            });
            while damage_seen < stream.damage.len() {
                for k in 0..topics.len() {
                    flush(&mut alive, &mut pending, k);
                    send(&mut alive, k, Event::Damage(stream.damage[damage_seen].clone()));
                }
                damage_seen += 1;
            }
            match r {
                Ok(Some((k, new_channel, t, data))) => {
                    if let Some(info) = new_channel {
                        flush(&mut alive, &mut pending, k);
                        let p = &mut pending[k];
                        p.channel = info;
                        p.data = data;
                        p.items.push((t, 0, p.data.len()));
                    }
                    if pending[k].items.len() >= BATCH {
                        flush(&mut alive, &mut pending, k);
                    }
                }
                Ok(None) => {
                    for k in 0..topics.len() {
                        flush(&mut alive, &mut pending, k);
                        let e = Event::End {
                            messages: stream.messages,
                            counts: stream.counts.clone(),
                        };
                        send(&mut alive, k, e);
                    }
                    return;
                }
                Err((p, m)) => {
                    for k in 0..topics.len() {
                        send(&mut alive, k, Event::Error(p.clone(), m.clone()));
                    }
                    return;
                }
            }
            if alive.iter().all(|a| !a) {
                return;
            }
        }
    });
    rxs
}

/// A topic's batch being filled by the reader thread.
#[derive(Default)]
struct Pending {
    key: Option<(usize, u16)>,
    channel: ChannelInfo,
    data: Vec<u8>,
    items: Vec<(u64, usize, usize)>,
}
