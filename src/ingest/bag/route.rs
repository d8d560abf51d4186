//! The reader thread of a bag: one pass over its files ([`BagStream`]) hands each topic
//! its messages on a channel of its own ([`spawn_reader`]), in batches that share the
//! decompressed chunks instead of copying them: a chunk's run of one channel is a batch as it
//! is, messages handed out one by one are gathered into batches.

use super::inflate::Decoded;
use super::read::{BagStream, ChannelInfo, Damage, Run};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

/// What the reader thread sends a topic's consumer, in file order.
pub enum Event {
    /// Messages of the topic: the channel they are on, then (log time, serialized message).
    Msgs {
        channel: ChannelInfo,
        /// The messages' bytes: the decompressed chunk they are in (shared with the reader
        /// and the other topics, not copied), or copies one after the other.
        data: Arc<Vec<u8>>,
        /// (log time, start, end in `data`) of each message.
        items: Vec<(u64, usize, usize)>,
        /// The messages decoded already (`PoseStamped`, `JointState`), one per item.
        decoded: Option<Decoded>,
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

/// Messages per [`Event::Msgs`] of messages handed out one by one.
const BATCH: usize = 2048;

/// Reads the bag once on a thread of its own and hands each of `topics` its messages (one
/// receiver per topic, in that order): both sections of a session that name the same bag
/// share one pass over it (one decompression of every chunk), while each is parsed on its
/// own thread. The thread stops when every receiver is gone.
pub fn spawn_reader(files: Vec<PathBuf>, topics: Vec<String>) -> Vec<std::sync::mpsc::Receiver<Event>> {
    let stream = BagStream::new(files).decoding(&topics);
    spawn_stream(stream, topics)
}

/// [`spawn_reader`] over a given stream (the tests' record-by-record reference).
pub(super) fn spawn_stream(
    mut stream: BagStream,
    topics: Vec<String>,
) -> Vec<std::sync::mpsc::Receiver<Event>> {
    let (txs, rxs): (Vec<_>, Vec<_>) = topics
        .iter()
        .map(|_| std::sync::mpsc::sync_channel::<Event>(8))
        .unzip();
    std::thread::spawn(move || {
        let mut router = Router {
            pending: topics.iter().map(|_| Pending::default()).collect(),
            alive: vec![true; topics.len()],
            topics,
            txs,
            route: Vec::new(),
        };
        let mut damage_seen = 0;
        loop {
            let r = stream.next(|run| {
                router.run(run);
                Some(())
            });
            while damage_seen < stream.damage.len() {
                for k in 0..router.topics.len() {
                    router.flush(k);
                    router.send(k, Event::Damage(stream.damage[damage_seen].clone()));
                }
                damage_seen += 1;
            }
            match r {
                Ok(Some(())) => {}
                Ok(None) => {
                    for k in 0..router.topics.len() {
                        router.flush(k);
                        let e = Event::End {
                            messages: stream.messages(),
                            counts: stream.counts().clone(),
                        };
                        router.send(k, e);
                    }
                    return;
                }
                Err((p, m)) => {
                    for k in 0..router.topics.len() {
                        router.send(k, Event::Error(p.clone(), m.clone()));
                    }
                    return;
                }
            }
            if router.alive.iter().all(|a| !a) {
                return;
            }
        }
    });
    rxs
}

/// The reader thread's hand-out: which topic a channel is, each topic's batch being
/// filled, and where it goes.
struct Router {
    topics: Vec<String>,
    txs: Vec<std::sync::mpsc::SyncSender<Event>>,
    /// Whether the topic's receiver is still there.
    alive: Vec<bool>,
    pending: Vec<Pending>,
    /// Channel key → topic (one string comparison per channel, not per message).
    route: Vec<((usize, u16), Option<usize>)>,
}

impl Router {
    fn send(&mut self, k: usize, e: Event) {
        if self.alive[k] && self.txs[k].send(e).is_err() {
            self.alive[k] = false;
        }
    }

    /// Sends topic `k`'s batch, if it holds messages.
    fn flush(&mut self, k: usize) {
        let p = &mut self.pending[k];
        if p.items.is_empty() {
            return;
        }
        let e = Event::Msgs {
            channel: p.channel.clone(),
            data: p
                .shared
                .take()
                .unwrap_or_else(|| Arc::new(std::mem::take(&mut p.own))),
            // (A full batch's room at once: no regrowing, copy after copy.)
            items: std::mem::replace(&mut p.items, Vec::with_capacity(BATCH)),
            decoded: None,
        };
        self.send(k, e);
    }

    fn topic(&mut self, key: (usize, u16), channel: &ChannelInfo) -> Option<usize> {
        match self.route.iter().find(|r| r.0 == key) {
            Some(r) => r.1,
            None => {
                let k = self.topics.iter().position(|t| *t == channel.topic);
                self.route.push((key, k));
                k
            }
        }
    }

    fn run(&mut self, run: Run<'_>) {
        match run {
            Run::One(m) => {
                let Some(k) = self.topic(m.key, m.channel) else {
                    return;
                };
                // A batch holds one channel's messages, all in one chunk or all copies.
                let p = &self.pending[k];
                if p.key != Some(m.key) || !p.fits(m.chunk.map(|c| c.0)) {
                    self.flush(k);
                }
                let p = &mut self.pending[k];
                if p.key != Some(m.key) {
                    p.key = Some(m.key);
                    p.channel = m.channel.clone();
                }
                p.push(m.log_time_ns, m.data, m.chunk);
                if p.items.len() >= BATCH {
                    self.flush(k);
                }
            }
            Run::Chunk(r) => {
                let Some(k) = self.topic(r.key, r.channel) else {
                    return;
                };
                // A run is a batch of its own, after what the topic holds.
                self.flush(k);
                let e = Event::Msgs {
                    channel: r.channel.clone(),
                    data: r.chunk.clone(),
                    items: r.items,
                    decoded: r.decoded,
                };
                self.send(k, e);
            }
        }
    }
}

/// A topic's batch being filled by the reader thread: its messages lie in one shared chunk,
/// or are copies in `own`.
#[derive(Default)]
struct Pending {
    key: Option<(usize, u16)>,
    channel: ChannelInfo,
    shared: Option<Arc<Vec<u8>>>,
    own: Vec<u8>,
    items: Vec<(u64, usize, usize)>,
}

impl Pending {
    /// Whether a message in `chunk` (None: not in a chunk) can join the batch.
    fn fits(&self, chunk: Option<&Arc<Vec<u8>>>) -> bool {
        self.items.is_empty()
            || match (&self.shared, chunk) {
                (Some(s), Some(c)) => Arc::ptr_eq(s, c),
                (None, None) => true,
                _ => false,
            }
    }

    /// Adds a message that [`Self::fits`].
    fn push(&mut self, t: u64, data: &[u8], chunk: Option<(&Arc<Vec<u8>>, usize)>) {
        match chunk {
            Some((c, at)) => {
                if self.shared.is_none() {
                    self.shared = Some(c.clone());
                }
                self.items.push((t, at, at + data.len()));
            }
            None => {
                let a = self.own.len();
                self.own.extend_from_slice(data);
                self.items.push((t, a, self.own.len()));
            }
        }
    }
}
