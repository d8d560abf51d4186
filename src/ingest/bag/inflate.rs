//! Chunks decompressed ahead of the reader: the fast path of [`super::read::BagStream`] hands
//! each chunk record it meets to one of two threads of their own (round robin) and, while they
//! decompress the next chunks, hands out the one before. Decompression (zstd above all) was
//! half of the reader thread's time, and the reader the one thread every consumer of a bag
//! waits for; one decompressing thread was then the busiest thread of a 1-hour bag's ingest.
//!
//! The threads also walk each chunk they decompress ([`walk`]): its messages become one run
//! per channel, which the reader hands on whole, so that the reader thread no longer visits
//! each message (it did, and was again the thread the others waited for).
//!
//! Results come back in the order the records went in (each thread's FIFO channel, read in the
//! round robin's order), so each topic's messages are the same and in the same order. A chunk
//! that does not decompress (bad CRC, unknown compression, sizes that do not match) comes back
//! as such, and the reader reads the file again record by record as before; one that does not
//! walk plainly is walked by the reader, record by record. Without threads (spawning failed)
//! each chunk is decompressed on submission, on the reader's thread.

use super::msgs;
use mcap::records::Record;
use std::collections::VecDeque;
use std::io::Read;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};

/// The largest chunk the fast path reads (compressed or not; a larger one is read record by
/// record, never whole into memory), and the largest record read (a longer one, most likely a
/// damaged length, is damage: `RecordTooLarge`).
pub(super) const FAST_CHUNK_BYTES: usize = 256 << 20;

/// Chunks decompressed ahead of the one being walked.
pub(super) const AHEAD: usize = 4;

/// A chunk record to decompress and the buffer to decompress it into.
struct Job {
    record: Vec<u8>,
    out: Vec<u8>,
    /// The channels whose runs are decoded here, and as what ([`Decoded`]).
    decode: Arc<Vec<(u16, msgs::MsgType)>>,
}

/// A decompressed chunk (or one that did not decompress: `ok` false), its records walked
/// (None: not the plain case), and the record's buffer, back for the next record.
struct Done {
    record: Vec<u8>,
    chunk: Vec<u8>,
    ok: bool,
    walked: Option<Walked>,
}

/// Decompresses and walks a chunk record: what a decompressing thread does with a job.
fn prepare(
    Job {
        record,
        mut out,
        decode,
    }: Job,
    zstd: &mut Option<zstd::bulk::Decompressor<'static>>,
    sizes: &mut Vec<(u16, usize)>,
) -> Done {
    let ok = load_chunk(&record, &mut out, zstd);
    let mut walked = if ok { walk(&out, sizes) } else { None };
    if let Some(w) = walked.as_mut() {
        w.decoded = w
            .runs
            .iter()
            .map(|(id, items)| {
                let ty = decode.iter().find(|d| d.0 == *id)?.1;
                Decoded::of(ty, &out, items)
            })
            .collect();
    }
    Done {
        record,
        chunk: out,
        ok,
        walked,
    }
}

/// A decompressing thread: where its jobs go and its results come back, in order.
struct Worker {
    jobs: SyncSender<Job>,
    done: Receiver<Done>,
}

/// Where a chunk in flight is: with a worker (its results come back in the order it got its
/// jobs), or decompressed already, inline.
enum Slot {
    Worker(usize),
    Inline(Done),
}

/// The decompressing threads (or, without them, the reader's own) and what is in flight, in
/// the order submitted.
pub(super) struct Inflater {
    workers: Vec<Option<Worker>>,
    /// The worker the next chunk goes to (round robin).
    next: usize,
    in_flight: VecDeque<Slot>,
    zstd: Option<zstd::bulk::Decompressor<'static>>,
    /// The runs' lengths of the chunk before (inline only; see [`walk`]).
    sizes: Vec<(u16, usize)>,
    /// Record buffers back from the threads, reused for the next records.
    records: Vec<Vec<u8>>,
}

/// Decompressing threads: two where there are two cores or more (one thread decompressing
/// the zstd chunks of a 1-hour 1 kHz bag was the busiest thread of its ingest), else one.
fn n_workers() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().clamp(1, 2))
}

fn spawn_worker(k: usize) -> Option<Worker> {
    let (jobs, job_rx) = sync_channel::<Job>(AHEAD);
    let (done_tx, done) = sync_channel::<Done>(AHEAD + 1);
    std::thread::Builder::new()
        .name(format!("bag-inflate-{k}"))
        .spawn(move || {
            let (mut zstd, mut sizes) = (None, Vec::new());
            for job in job_rx {
                if done_tx.send(prepare(job, &mut zstd, &mut sizes)).is_err() {
                    return;
                }
            }
        })
        .ok()
        .map(|_| Worker { jobs, done })
}

impl Inflater {
    pub(super) fn new() -> Inflater {
        Inflater {
            workers: (0..n_workers()).map(spawn_worker).collect(),
            next: 0,
            in_flight: VecDeque::new(),
            zstd: None,
            sizes: Vec::new(),
            records: Vec::new(),
        }
    }

    /// Chunks submitted and not yet taken.
    pub(super) fn in_flight(&self) -> usize {
        self.in_flight.len()
    }

    /// A buffer for the next record to be read into (one back from a thread, or new).
    pub(super) fn spare_record(&mut self) -> Vec<u8> {
        self.records.pop().unwrap_or_default()
    }

    /// Queues the chunk record `record` (its body), to be decompressed into `out`.
    pub(super) fn submit(&mut self, record: Vec<u8>, out: Vec<u8>, decode: Arc<Vec<(u16, msgs::MsgType)>>) {
        let mut job = Job { record, out, decode };
        let n = self.workers.len();
        for _ in 0..n {
            let k = self.next % n;
            self.next = self.next.wrapping_add(1);
            let Some(w) = &self.workers[k] else { continue };
            match w.jobs.send(job) {
                Ok(()) => {
                    self.in_flight.push_back(Slot::Worker(k));
                    return;
                }
                // The thread is gone (it only stops when this end is dropped): not again.
                Err(e) => {
                    job = e.0;
                    self.workers[k] = None;
                }
            }
        }
        let done = prepare(job, &mut self.zstd, &mut self.sizes);
        self.in_flight.push_back(Slot::Inline(done));
    }

    /// The oldest chunk in flight, waited for.
    fn next_done(&mut self) -> Option<Option<Done>> {
        Some(match self.in_flight.pop_front()? {
            Slot::Inline(d) => Some(d),
            Slot::Worker(k) => self.workers[k].as_ref().and_then(|w| w.done.recv().ok()),
        })
    }

    /// The oldest chunk in flight, decompressed, with its records walked (`Some((chunk,
    /// walked))`), or `None` if it did not decompress (or its thread is gone) or nothing is in
    /// flight.
    pub(super) fn take(&mut self) -> Option<(Vec<u8>, Option<Walked>)> {
        let done = self.next_done()??;
        self.records.push(done.record);
        done.ok.then_some((done.chunk, done.walked))
    }

    /// Drops what is in flight (the file is read again another way); their buffers are
    /// returned for reuse.
    pub(super) fn cancel(&mut self) -> Vec<Vec<u8>> {
        let mut bufs = Vec::new();
        while let Some(done) = self.next_done() {
            if let Some(d) = done {
                self.records.push(d.record);
                bufs.push(d.chunk);
            }
        }
        bufs
    }
}

/// Decompresses a chunk record (its body: header and records) into `chunk`; false if the
/// fast path does not read it (unknown compression, a size or CRC that does not match, a
/// chunk too large).
pub(super) fn load_chunk(
    record: &[u8],
    chunk: &mut Vec<u8>,
    zstd: &mut Option<zstd::bulk::Decompressor<'static>>,
) -> bool {
    let Ok(Record::Chunk { header, data }) = mcap::parse_record(mcap::records::op::CHUNK, record) else {
        return false;
    };
    let Ok(size) = usize::try_from(header.uncompressed_size) else {
        return false;
    };
    if size > FAST_CHUNK_BYTES {
        return false;
    }
    chunk.clear();
    match header.compression.as_str() {
        "" => {
            if data.len() != size {
                return false;
            }
            chunk.extend_from_slice(&data);
        }
        "zstd" => {
            if zstd.is_none() {
                *zstd = zstd::bulk::Decompressor::new().ok();
            }
            let Some(z) = zstd.as_mut() else {
                return false;
            };
            chunk.reserve(size);
            match z.decompress_to_buffer(&data[..], chunk) {
                Ok(n) if n == size => {}
                _ => return false,
            }
        }
        "lz4" => {
            let Ok(d) = lz4::Decoder::new(&data[..]) else {
                return false;
            };
            chunk.reserve(size);
            match d.take(size as u64 + 1).read_to_end(chunk) {
                Ok(n) if n == size => {}
                _ => return false,
            }
        }
        _ => return false,
    }
    header.uncompressed_crc == 0 || crc32fast::hash(chunk) == header.uncompressed_crc
}

/// A message record's fields: channel id, log time and data.
pub(super) fn message_record(body: &[u8]) -> Option<(u16, u64, &[u8])> {
    // channel_id u16, sequence u32, log_time u64, publish_time u64, then the data.
    let id = u16::from_le_bytes(body.get(0..2)?.try_into().ok()?);
    let log = u64::from_le_bytes(body.get(6..14)?.try_into().ok()?);
    Some((id, log, body.get(22..)?))
}

/// The next record of a decompressed chunk at `*at`: (opcode, body); None when it does not
/// fit in the chunk.
pub(super) fn chunk_record<'a>(chunk: &'a [u8], at: &mut usize) -> Option<(u8, &'a [u8])> {
    let rest = chunk.get(*at..)?;
    let op = *rest.first()?;
    let len = u64::from_le_bytes(rest.get(1..9)?.try_into().ok()?);
    let len = usize::try_from(len).ok()?;
    let body = rest.get(9..9usize.checked_add(len)?)?;
    *at += 9 + len;
    Some((op, body))
}

/// A decompressed chunk's records, walked on the decompressing thread: its messages one run
/// per channel, so that the reader hands each run on whole instead of message by message.
#[derive(Debug, Default, PartialEq)]
pub(super) struct Walked {
    /// The Schema and Channel records before the chunk's first message: (opcode, body start,
    /// body end).
    pub lead: Vec<(u8, usize, usize)>,
    /// One run per channel, in the order of their first messages: the channel id and each
    /// message's (log time, data start, data end), in the chunk's order.
    pub runs: Vec<(u16, Vec<(u64, usize, usize)>)>,
    /// Per run, its messages decoded where its channel is a `PoseStamped` or `JointState`
    /// one (filled by the decompressing thread; empty: none).
    pub decoded: Vec<Option<Decoded>>,
}

/// A run's messages decoded on the decompressing thread, while the chunk is in its cache:
/// the topic's reader then reads these instead of the messages' bytes (decoding them there,
/// on another core, was the largest part of reading a topic). The same decoders
/// ([`msgs::decode_pose_stamped`], [`msgs::decode_joint_state`]) on the same bytes: the same
/// values; a message that does not decode is left to the topic's reader, which says why.
#[derive(Debug, PartialEq)]
pub enum Decoded {
    Poses(Poses),
    Joints(JointRows),
}

/// Message `k` of a [`Decoded`] run.
#[derive(Debug, PartialEq)]
pub enum Pre<'a> {
    Pose(msgs::PoseStamped<'a>),
    Joint {
        stamp: msgs::Time,
        /// Which of the run's name lists (the same number, the same names).
        names_id: u32,
        names: &'a [String],
        position: &'a [f64],
    },
}

impl Decoded {
    /// A run of `ty` messages decoded; None for a type not decoded here.
    fn of(ty: msgs::MsgType, chunk: &[u8], items: &[(u64, usize, usize)]) -> Option<Decoded> {
        match ty {
            msgs::MsgType::PoseStamped => Some(Decoded::Poses(decode_poses(chunk, items))),
            msgs::MsgType::JointState => Some(Decoded::Joints(decode_joints(chunk, items))),
            _ => None,
        }
    }

    /// Message `k` of the run, decoded (None: to be decoded from its bytes).
    pub fn get(&self, k: usize) -> Option<Pre<'_>> {
        match self {
            Decoded::Poses(p) => p.get(k).map(Pre::Pose),
            Decoded::Joints(j) => {
                let (stamp, names_id, a, b) = (*j.rows.get(k)?)?;
                Some(Pre::Joint {
                    stamp,
                    names_id,
                    names: j.names.get(names_id as usize)?,
                    position: j.positions.get(a..b)?,
                })
            }
        }
    }
}

/// A run of `JointState` messages decoded ([`Decoded`]).
#[derive(Debug, Default, PartialEq)]
pub struct JointRows {
    /// The name lists met, each once.
    pub names: Vec<Vec<String>>,
    /// The messages' positions, one message's after the other's.
    pub positions: Vec<f64>,
    /// Per message: its stamp, its names (index into `names`) and where its positions are
    /// in `positions`; None for one that does not decode.
    pub rows: Vec<Option<(msgs::Time, u32, usize, usize)>>,
}

/// Decodes a run's messages as `JointState` ([`JointRows`]).
fn decode_joints(chunk: &[u8], items: &[(u64, usize, usize)]) -> JointRows {
    let mut j = JointRows {
        rows: Vec::with_capacity(items.len()),
        ..JointRows::default()
    };
    let (mut layout, mut position) = (msgs::JointLayout::default(), Vec::new());
    // The names of the message before, when it decoded.
    let mut last: Option<u32> = None;
    for &(_, a, b) in items {
        let Some(data) = chunk.get(a..b) else {
            j.rows.push(None);
            last = None;
            continue;
        };
        let Ok((stamp, same)) = msgs::decode_joint_state(data, &mut layout, &mut position) else {
            j.rows.push(None);
            last = None;
            continue;
        };
        let names_id = match last {
            Some(k) if same => k,
            _ => {
                let names: Vec<String> = layout
                    .names
                    .iter()
                    .map(|&(s, e)| String::from_utf8_lossy(data.get(s..e).unwrap_or_default()).into_owned())
                    .collect();
                match j.names.iter().position(|n| *n == names) {
                    Some(k) => k as u32,
                    None => {
                        j.names.push(names);
                        (j.names.len() - 1) as u32
                    }
                }
            }
        };
        last = Some(names_id);
        let at = j.positions.len();
        j.positions.extend_from_slice(&position);
        j.rows.push(Some((stamp, names_id, at, j.positions.len())));
    }
    j
}

/// A run of `PoseStamped` messages decoded on the decompressing thread, while the chunk is in
/// its cache: the topic's reader then reads these instead of the messages' bytes (decoding
/// them there, on another core, was the largest part of the tracker topic's reading). The
/// same decoder ([`msgs::decode_pose_stamped`]) on the same bytes: the same values.
#[derive(Debug, Default, PartialEq)]
pub struct Poses {
    /// The frame ids met, each once.
    pub frames: Vec<String>,
    /// Per message of the run: its stamp, frame id (index into `frames`) and pose; None for
    /// one that does not decode (decoded again by the topic's reader, which says why).
    pub rows: Vec<Option<(msgs::Time, u32, msgs::Pose)>>,
}

impl Poses {
    /// Message `k` of the run, decoded (None: to be decoded from its bytes).
    pub fn get(&self, k: usize) -> Option<msgs::PoseStamped<'_>> {
        let (stamp, frame, pose) = (*self.rows.get(k)?)?;
        Some(msgs::PoseStamped {
            header: msgs::Header {
                stamp,
                frame_id: self.frames.get(frame as usize)?,
            },
            pose,
        })
    }
}

/// Decodes a run's messages as `PoseStamped` ([`Poses`]).
fn decode_poses(chunk: &[u8], items: &[(u64, usize, usize)]) -> Poses {
    let mut p = Poses {
        frames: Vec::new(),
        rows: Vec::with_capacity(items.len()),
    };
    for &(_, a, b) in items {
        let row = chunk
            .get(a..b)
            .and_then(|data| msgs::decode_pose_stamped(data).ok());
        p.rows.push(row.map(|ps| {
            let f = ps.header.frame_id;
            let k = match p.frames.iter().position(|x| x == f) {
                Some(k) => k,
                None => {
                    p.frames.push(f.to_string());
                    p.frames.len() - 1
                }
            };
            (ps.header.stamp, k as u32, ps.pose)
        }));
    }
    p
}

/// Walks a decompressed chunk into [`Walked`]; None when the chunk is not the plain case —
/// a record that does not frame, a message record too short, a record other than a Schema
/// or Channel record before the messages or any record but a message among them — which the
/// reader then walks record by record. `sizes` are the runs' lengths in the chunk before (the
/// room each run starts with), updated.
pub(super) fn walk(chunk: &[u8], sizes: &mut Vec<(u16, usize)>) -> Option<Walked> {
    use mcap::records::op;
    let mut w = Walked::default();
    let mut at = 0;
    // The run of the message before (a chunk's messages come in stretches of one channel).
    let mut last: Option<(u16, usize)> = None;
    while at < chunk.len() {
        let (opcode, body) = chunk_record(chunk, &mut at)?;
        let start = body.as_ptr() as usize - chunk.as_ptr() as usize;
        if opcode != op::MESSAGE {
            if !w.runs.is_empty() || !matches!(opcode, op::SCHEMA | op::CHANNEL) {
                return None;
            }
            w.lead.push((opcode, start, start + body.len()));
            continue;
        }
        let (id, log, data) = message_record(body)?;
        let a = data.as_ptr() as usize - chunk.as_ptr() as usize;
        let k = match last {
            Some((c, k)) if c == id => k,
            _ => match w.runs.iter().position(|r| r.0 == id) {
                Some(k) => k,
                None => {
                    let room = sizes.iter().find(|s| s.0 == id).map_or(0, |s| s.1);
                    w.runs.push((id, Vec::with_capacity(room)));
                    w.runs.len() - 1
                }
            },
        };
        last = Some((id, k));
        w.runs[k].1.push((log, a, a + data.len()));
    }
    sizes.clear();
    sizes.extend(w.runs.iter().map(|r| (r.0, r.1.len())));
    Some(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chunk record's body as the `mcap` crate writes it, and the records it holds.
    fn chunk_of(compression: Option<mcap::Compression>) -> (Vec<u8>, Vec<u8>) {
        let mut w = mcap::WriteOptions::new()
            .compression(compression)
            .create(std::io::Cursor::new(Vec::new()))
            .unwrap();
        let s = w.add_schema("s", "ros2msg", b"int32 a").unwrap();
        let c = w.add_channel(s, "/a", "cdr", &Default::default()).unwrap();
        for k in 0..500u64 {
            let h = mcap::records::MessageHeader {
                channel_id: c,
                sequence: k as u32,
                log_time: k,
                publish_time: k,
            };
            w.write_to_known_channel(&h, &k.to_le_bytes().repeat(9)).unwrap();
        }
        w.finish().unwrap();
        let bytes = w.into_inner().into_inner();
        let mut r = mcap::sans_io::linear_reader::LinearReader::new_with_options(
            mcap::sans_io::linear_reader::LinearReaderOptions::default().with_emit_chunks(true),
        );
        r.insert(bytes.len()).copy_from_slice(&bytes);
        r.notify_read(bytes.len());
        while let Some(ev) = r.next_event() {
            if let mcap::sans_io::linear_reader::LinearReadEvent::Record { opcode, data } = ev.unwrap()
                && opcode == mcap::records::op::CHUNK
            {
                let mut plain = Vec::new();
                assert!(load_chunk(data, &mut plain, &mut None));
                return (data.to_vec(), plain);
            }
        }
        panic!("no chunk record");
    }

    /// A record as it lies in a chunk: opcode, length, body.
    fn rec(op: u8, body: &[u8]) -> Vec<u8> {
        let mut r = vec![op];
        r.extend_from_slice(&(body.len() as u64).to_le_bytes());
        r.extend_from_slice(body);
        r
    }

    /// A message record's body: channel id, sequence, log time, publish time, data.
    fn message(id: u16, log: u64, data: &[u8]) -> Vec<u8> {
        let mut b = id.to_le_bytes().to_vec();
        b.extend_from_slice(&0u32.to_le_bytes());
        b.extend_from_slice(&log.to_le_bytes());
        b.extend_from_slice(&log.to_le_bytes());
        b.extend_from_slice(data);
        b
    }

    #[test]
    fn a_chunk_walks_into_one_run_per_channel_or_not_at_all() {
        use mcap::records::op;
        let lead = [
            rec(op::SCHEMA, b"s"),
            rec(op::CHANNEL, b"c1"),
            rec(op::CHANNEL, b"c2"),
        ];
        let mut chunk: Vec<u8> = lead.concat();
        let mut want: Vec<(u16, Vec<(u64, Vec<u8>)>)> = vec![(7, Vec::new()), (3, Vec::new())];
        for k in 0..40u64 {
            // Stretches of one channel, then the other: 7 7 3 7 7 3 …
            let (id, w) = if k % 3 == 2 { (3, 1) } else { (7, 0) };
            let data = vec![k as u8; (k % 5) as usize];
            chunk.extend(rec(op::MESSAGE, &message(id, 100 + k, &data)));
            want[w].1.push((100 + k, data));
        }
        let mut sizes = Vec::new();
        let w = walk(&chunk, &mut sizes).expect("a plain chunk");
        let ops: Vec<u8> = w.lead.iter().map(|l| l.0).collect();
        assert_eq!(ops, [op::SCHEMA, op::CHANNEL, op::CHANNEL]);
        assert_eq!(&chunk[w.lead[1].1..w.lead[1].2], b"c1");
        let got: Vec<(u16, Vec<(u64, Vec<u8>)>)> = w
            .runs
            .iter()
            .map(|(id, items)| {
                (
                    *id,
                    items.iter().map(|&(t, a, b)| (t, chunk[a..b].to_vec())).collect(),
                )
            })
            .collect();
        assert_eq!(
            got, want,
            "one run per channel, in the order of their first messages"
        );
        assert_eq!(
            sizes,
            [(7, 27), (3, 13)],
            "each run's length, for the next chunk's room"
        );
        // Not the plain case: walked record by record by the reader instead.
        let late_channel = [chunk.clone(), rec(op::CHANNEL, b"c3")].concat();
        assert_eq!(
            walk(&late_channel, &mut sizes),
            None,
            "a channel after the messages"
        );
        let other = [rec(op::METADATA, b"m"), chunk.clone()].concat();
        assert_eq!(
            walk(&other, &mut sizes),
            None,
            "a record that is not Schema / Channel / Message"
        );
        assert_eq!(
            walk(&chunk[..chunk.len() - 1], &mut sizes),
            None,
            "a record cut short"
        );
        let short = [chunk.clone(), rec(op::MESSAGE, &[0; 21])].concat();
        assert_eq!(walk(&short, &mut sizes), None, "a message record too short");
        assert_eq!(walk(&[], &mut sizes), Some(Walked::default()), "an empty chunk");
    }

    /// A chunk record's body holding `records` uncompressed (no CRC).
    fn plain_chunk_record(records: &[u8]) -> Vec<u8> {
        let mut b = Vec::new();
        for v in [0u64, 0, records.len() as u64] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&0u32.to_le_bytes()); // CRC 0: not checked
        b.extend_from_slice(&0u32.to_le_bytes()); // compression "" (none)
        b.extend_from_slice(&(records.len() as u64).to_le_bytes());
        b.extend_from_slice(records);
        b
    }

    #[test]
    fn pose_runs_are_decoded_on_the_thread_as_their_reader_decodes_them() {
        use mcap::records::op;
        let pose = |k: u64, frame: &str| {
            let mut p = msgs::PoseStamped::default();
            p.header.stamp = msgs::Time::from_ns(1_000_000 + k as i64);
            p.header.frame_id = frame;
            p.pose.position.x = k as f64 * 0.25;
            p.pose.orientation.w = 1.0;
            msgs::encode(&p).unwrap()
        };
        let mut records = Vec::new();
        let mut data = Vec::new();
        for k in 0..12u64 {
            let d = match k {
                5 => pose(k, "tracker")[..20].to_vec(), // cut short: does not decode
                7 => pose(k, "other"),
                _ => pose(k, "tracker"),
            };
            records.extend(rec(op::MESSAGE, &message(4, k, &d)));
            records.extend(rec(op::MESSAGE, &message(9, k, &d)));
            data.push(d);
        }
        let job = |ids: Vec<u16>| Job {
            record: plain_chunk_record(&records),
            out: Vec::new(),
            decode: Arc::new(
                ids.into_iter()
                    .map(|id| (id, msgs::MsgType::PoseStamped))
                    .collect(),
            ),
        };
        let done = prepare(job(vec![4]), &mut None, &mut Vec::new());
        assert!(done.ok);
        let w = done.walked.expect("walked");
        assert_eq!(w.runs.iter().map(|r| r.0).collect::<Vec<_>>(), [4, 9]);
        assert!(
            w.decoded[1].is_none(),
            "channel 9 is not a pose channel: not decoded"
        );
        let Some(Decoded::Poses(p)) = &w.decoded[0] else {
            panic!("channel 4 decoded as poses")
        };
        assert_eq!(p.frames, ["tracker", "other"], "each frame id once");
        for (k, d) in data.iter().enumerate() {
            let want = msgs::decode_pose_stamped(d).ok();
            assert_eq!(p.get(k), want, "message {k}: what its reader would decode");
            assert_eq!(p.get(k).is_none(), k == 5);
        }
        assert_eq!(p.get(12), None, "past the run");
        let none = prepare(job(Vec::new()), &mut None, &mut Vec::new());
        assert!(none.walked.expect("walked").decoded.iter().all(Option::is_none));
    }

    #[test]
    fn chunks_come_back_in_order_and_a_bad_one_as_such() {
        let (zstd, plain) = chunk_of(Some(mcap::Compression::Zstd));
        let (lz4, plain_lz4) = chunk_of(Some(mcap::Compression::Lz4));
        assert_eq!(plain, plain_lz4, "the same records whatever the compression");
        let (none, plain_none) = chunk_of(None);
        assert_eq!(plain, plain_none);
        let mut bad = zstd.clone();
        let last = bad.len() - 1;
        bad[last] ^= 0xff; // the compressed bytes, damaged
        let mut inf = Inflater::new();
        assert!(inf.workers.iter().all(Option::is_some), "threads of their own");
        let mut got = Vec::new();
        for rec in [&zstd, &lz4, &bad, &none, &zstd] {
            inf.submit(rec.clone(), Vec::new(), Arc::default());
            if inf.in_flight() >= AHEAD {
                got.push(inf.take().map(|c| c.0));
            }
        }
        while inf.in_flight() > 0 {
            got.push(inf.take().map(|c| c.0));
        }
        let want = [Some(&plain), Some(&plain), None, Some(&plain), Some(&plain)];
        assert_eq!(got.iter().map(|c| c.as_ref()).collect::<Vec<_>>(), want);
        // What is in flight when the file is read another way is handed back, not lost.
        inf.submit(zstd.clone(), Vec::with_capacity(7), Arc::default());
        inf.submit(zstd.clone(), Vec::new(), Arc::default());
        assert_eq!(inf.cancel().len(), 2);
        assert_eq!(inf.in_flight(), 0);
        assert_eq!(inf.take(), None);
    }
}
