//! One topic of a bag as the rows of a log: the seam between a bag and the ingest code
//! (`super::super::source::RowSource` wraps a [`BagRows`]), so that a bag's samples go
//! through the very checks a CSV row does (non-finite values, time order, joint limits,
//! quaternion norm, …), with the message index (1-based, per topic) as the row number.
//!
//! Each row is numbers: the time (ns, exact as i64) and the values of the synthetic header
//! ([`joint_header`], [`tracker_header`]). What cannot become a row is an error naming the
//! bag, the topic and the message index (a topic not in the bag — listing those that are —,
//! a wrong type, a schema that is not ROS 2, a `JointState` without one of the model's joints,
//! no messages), or a quarantine row (`cdr_decode`, `frame_id`, `field_count`,
//! `missing_value`, and `bag_damaged` for what a damaged file lost).

use super::inflate::{Decoded, Pre};
use super::msgs::{self, MsgType};
use super::read::{ChannelInfo, Damage, Msg, topic_lines};
use super::route::{Event, spawn_reader};
use crate::ingest::{IngestError, QuarantineRow};
use std::collections::BTreeMap;
use std::path::Path;

/// Which time of a bag message is the sample's time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stamp {
    /// The message's `header.stamp` (when the device measured: the default).
    #[default]
    Header,
    /// The bag's log time (when the recorder received the message).
    Log,
}

impl Stamp {
    /// The name of the time "column" in messages about a bag's rows.
    pub fn column(self) -> &'static str {
        match self {
            Stamp::Header => "header.stamp",
            Stamp::Log => "log_time",
        }
    }
}

/// What the topic holds.
#[derive(Clone, Debug, PartialEq)]
pub enum Want {
    /// Joint positions, by `JointState.name` entry, in chain order.
    Joints(Vec<String>),
    /// A 6D pose (PoseStamped, TransformStamped, TFMessage).
    Pose,
    /// A position (PointStamped).
    Point,
}

/// The topic and how to read it (from the session file's `[joints]` or `[tracker]`).
#[derive(Clone, Debug, PartialEq)]
pub struct BagSpec {
    pub topic: String,
    pub msg_type: Option<String>,
    pub stamp: Stamp,
    pub frame_id: Option<String>,
    pub child_frame_id: Option<String>,
    pub want: Want,
}

/// The value names of a 6D pose row (after the time), in the tracker's w, x, y, z order.
pub const POSE_COLUMNS: [&str; 7] = [
    "position.x",
    "position.y",
    "position.z",
    "orientation.w",
    "orientation.x",
    "orientation.y",
    "orientation.z",
];

/// The value names of a point row.
pub const POINT_COLUMNS: [&str; 3] = ["point.x", "point.y", "point.z"];

/// The synthetic header of a joint topic: time, then the joint names.
pub fn joint_header(stamp: Stamp, names: &[String]) -> Vec<String> {
    std::iter::once(stamp.column().to_string())
        .chain(names.iter().cloned())
        .collect()
}

/// The synthetic header of a tracker topic.
pub fn tracker_header(stamp: Stamp, want: &Want) -> Vec<String> {
    let cols: &[&str] = match want {
        Want::Point => &POINT_COLUMNS,
        _ => &POSE_COLUMNS,
    };
    std::iter::once(stamp.column())
        .chain(cols.iter().copied())
        .map(String::from)
        .collect()
}

/// What one message gave.
enum One {
    Row(i64),
    /// Not a sample of this topic's frames (a TF message about other frames).
    Skip,
    Bad {
        reason: &'static str,
        column: String,
        raw: String,
    },
    Fatal(String),
}

/// A topic's messages from a reader thread ([`spawn_reader`]), with `metadata.yaml`'s counts.
pub struct Feed {
    pub rx: std::sync::mpsc::Receiver<Event>,
    pub meta_counts: Vec<(String, u64)>,
}

/// Feeds for several topics of one bag read once (both sections of a session on one bag).
pub fn shared_feeds(path: &Path, topics: &[String]) -> Option<Vec<Feed>> {
    let files = super::files::resolve(path).ok()?;
    let rxs = spawn_reader(files.files, topics.to_vec());
    Some(
        rxs.into_iter()
            .map(|rx| Feed {
                rx,
                meta_counts: files.counts.clone(),
            })
            .collect(),
    )
}

/// What a joint topic's reader keeps from one JointState to the next.
#[derive(Default)]
struct JointCache {
    /// The last JointState decoded here (not on a decompressing thread): its layout (names)
    /// and positions (reused).
    layout: msgs::JointLayout,
    position: Vec<f64>,
    /// Whether `joint_at` holds for `layout` (checked or found on it).
    mapped: bool,
    /// The name list of the batch (decoded on a decompressing thread) `joint_at` holds for.
    pre_names: Option<u32>,
}

/// A JointState's names: byte ranges of the message, or decoded already.
enum Names<'a> {
    Spans(&'a [u8], &'a [(usize, usize)]),
    Strings(&'a [String]),
}

impl Names<'_> {
    fn len(&self) -> usize {
        match self {
            Names::Spans(_, s) => s.len(),
            Names::Strings(s) => s.len(),
        }
    }

    /// Name `k`'s bytes (`k` < [`Self::len`]).
    fn get(&self, k: usize) -> &[u8] {
        match self {
            Names::Spans(data, s) => s.get(k).and_then(|&(a, b)| data.get(a..b)).unwrap_or_default(),
            Names::Strings(s) => s.get(k).map_or(&[][..], |n| n.as_bytes()),
        }
    }
}

/// Rows of a topic, a run at a time ([`BagRows::fill`]): per row its message index, time
/// (ns) and values (`width` each: the time as f64 first, then the header's columns), and the
/// rows quarantined among them, each with the number of rows before it.
#[derive(Debug, Default)]
pub struct Batch {
    pub index: Vec<i64>,
    pub t_ns: Vec<i64>,
    pub v: Vec<f64>,
    pub width: usize,
    pub quarantine: std::collections::VecDeque<(usize, QuarantineRow)>,
}

impl Batch {
    fn clear(&mut self, width: usize) {
        self.index.clear();
        self.t_ns.clear();
        self.v.clear();
        self.width = width;
        self.quarantine.clear();
    }

    /// No rows and no quarantine rows.
    pub fn is_empty(&self) -> bool {
        self.index.is_empty() && self.quarantine.is_empty()
    }

    /// The rows.
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// Row `k`'s values (the time first).
    pub fn values(&self, k: usize) -> &[f64] {
        self.v
            .get(k * self.width..(k + 1) * self.width)
            .unwrap_or_default()
    }

    /// `f(q, index, t_ns, values)` for each row in order, the quarantine rows before each row
    /// (and those after the last) moved to `q` in their place.
    pub fn each(
        &mut self,
        q: &mut Vec<QuarantineRow>,
        mut f: impl FnMut(&mut Vec<QuarantineRow>, i64, i64, &[f64]),
    ) {
        for k in 0..self.len() {
            self.quarantine_before(k, q);
            f(q, self.index[k], self.t_ns[k], self.values(k));
        }
        self.quarantine_before(self.len(), q);
    }

    /// Moves the quarantine rows that come before row `k` (all that are left, for `k` =
    /// [`Self::len`]) to `q`.
    pub fn quarantine_before(&mut self, k: usize, q: &mut Vec<QuarantineRow>) {
        while let Some((_, r)) = self.quarantine.pop_front_if(|(at, _)| *at <= k) {
            q.push(r);
        }
    }
}

/// The rows of one topic, streamed.
pub struct BagRows {
    path: String,
    src: String,
    spec: BagSpec,
    feed: Feed,
    /// The run being read.
    channel: ChannelInfo,
    data: std::sync::Arc<Vec<u8>>,
    items: Vec<(u64, usize, usize)>,
    /// The batch's messages decoded already (a chunk's `PoseStamped` or `JointState` run).
    decoded: Option<Decoded>,
    /// A message's row (reused).
    row: Vec<f64>,
    /// The bag's end: messages read, per-topic counts.
    end: Option<(u64, BTreeMap<String, (ChannelInfo, u64)>)>,
    /// Messages of the topic seen (the last one's index).
    index: i64,
    /// Rows given.
    rows: u64,
    /// The topic's type, checked on its first message.
    ty: Option<MsgType>,
    /// Where each wanted joint was in the last JointState's names.
    joint_at: Vec<usize>,
    js: JointCache,
    pub header: Vec<String>,
}

impl BagRows {
    /// Opens the bag at `path` (named `src` in quarantine rows), read on a thread of its own
    /// unless `feed` brings the messages of a shared reader.
    pub fn open(path: &Path, src: &str, spec: BagSpec, feed: Option<Feed>) -> Result<BagRows, IngestError> {
        let p = path.display().to_string();
        let feed = match feed {
            Some(f) => f,
            None => {
                let files = super::files::resolve(path).map_err(|message| IngestError::Unusable {
                    path: p.clone(),
                    message: format!("{message} (reading topic {})", spec.topic),
                })?;
                let rx = spawn_reader(files.files, vec![spec.topic.clone()]).remove(0);
                Feed {
                    rx,
                    meta_counts: files.counts,
                }
            }
        };
        let header = match &spec.want {
            Want::Joints(names) => joint_header(spec.stamp, names),
            w => tracker_header(spec.stamp, w),
        };
        Ok(BagRows {
            path: p,
            src: src.to_string(),
            feed,
            channel: ChannelInfo::default(),
            data: Default::default(),
            items: Vec::new(),
            decoded: None,
            row: Vec::new(),
            end: None,
            index: 0,
            rows: 0,
            ty: None,
            joint_at: Vec::new(),
            js: JointCache::default(),
            header,
            spec,
        })
    }

    fn fail(&self, message: String) -> IngestError {
        IngestError::Unusable {
            path: self.path.clone(),
            message: format!("topic {}: {message}", self.spec.topic),
        }
    }

    /// The rows of the next run of the topic's messages (a chunk's, or one message), in
    /// `batch` (cleared first), with what was quarantined among them; false at the end.
    /// A run at a time, so that reading a topic costs a loop over its messages, not a call
    /// through the row source for each.
    pub fn fill(&mut self, batch: &mut Batch) -> Result<bool, IngestError> {
        batch.clear(self.header.len());
        loop {
            if self.end.is_some() {
                return Ok(!batch.is_empty());
            }
            let ev = self.feed.rx.recv().map_err(|_| IngestError::Unusable {
                path: self.path.clone(),
                message: format!("topic {}: the bag reader stopped", self.spec.topic),
            })?;
            match ev {
                Event::Msgs {
                    channel,
                    data,
                    items,
                    decoded,
                } => {
                    self.channel = channel;
                    self.data = data;
                    self.items = items;
                    self.decoded = decoded;
                    // (Name lists are numbered per batch.)
                    self.js.pre_names = None;
                    self.read_run(batch)?;
                    return Ok(true);
                }
                Event::Damage(d) => {
                    let q = self.note_damage(&d);
                    batch.quarantine.push_back((batch.index.len(), q));
                }
                Event::End { messages, counts } => {
                    self.end = Some((messages, counts));
                    self.finish()?;
                }
                Event::Error(file, message) => {
                    return Err(IngestError::Unusable {
                        path: file.display().to_string(),
                        message: format!("{message} (reading topic {})", self.spec.topic),
                    });
                }
            }
        }
    }

    /// The run's messages into `batch`.
    fn read_run(&mut self, batch: &mut Batch) -> Result<(), IngestError> {
        let mut row = std::mem::take(&mut self.row);
        for at in 0..self.items.len() {
            let (log_time_ns, a, b) = self.items[at];
            let decoded = self.decoded.as_ref().and_then(|d| d.get(at));
            self.index += 1;
            let m = Msg {
                channel: &self.channel,
                key: (0, 0),
                log_time_ns,
                data: self.data.get(a..b).unwrap_or_default(),
                chunk: None,
            };
            match one(
                &self.spec,
                &mut self.ty,
                &mut self.joint_at,
                &mut self.js,
                &m,
                decoded,
                self.index,
                &mut row,
            ) {
                One::Row(t) => {
                    self.rows += 1;
                    batch.index.push(self.index);
                    batch.t_ns.push(t);
                    batch.v.extend_from_slice(&row);
                }
                One::Skip => {}
                One::Bad { reason, column, raw } => batch.quarantine.push_back((
                    batch.index.len(),
                    QuarantineRow {
                        source: self.src.clone(),
                        row: self.index,
                        column,
                        reason,
                        raw,
                    },
                )),
                One::Fatal(m) => return Err(self.fail(format!("message {}: {m}", self.index))),
            }
        }
        self.row = row;
        Ok(())
    }

    /// Damage: a quarantine row (`bag_damaged`), with what was lost.
    fn note_damage(&self, d: &Damage) -> QuarantineRow {
        let expected = self
            .feed
            .meta_counts
            .iter()
            .find(|c| c.0 == self.spec.topic)
            .map(|c| c.1);
        let lost = match expected {
            Some(n) => format!(
                "metadata.yaml counts {n} messages of the topic; the messages after index {} in this file are lost",
                self.index
            ),
            None => format!(
                "the rest of the file is lost (the file has no intact summary: how many messages is unknown); {} messages of the topic read so far",
                self.index
            ),
        };
        let raw = format!(
            "{}: {} after {} messages; {lost}",
            d.file.display(),
            d.error,
            d.messages_before
        );
        tracing::warn!("{}: topic {}: {raw}", self.path, self.spec.topic);
        QuarantineRow {
            source: self.src.clone(),
            row: self.index + 1,
            column: String::new(),
            reason: "bag_damaged",
            raw,
        }
    }

    /// At the end: a topic that was never there or had no messages is an error.
    fn finish(&mut self) -> Result<(), IngestError> {
        let (messages, counts) = self.end.clone().unwrap_or_default();
        if messages == 0 && counts.is_empty() {
            return Err(IngestError::Unusable {
                path: self.path.clone(),
                message: format!(
                    "the bag is empty (no channels, no messages): nothing recorded on topic {}",
                    self.spec.topic
                ),
            });
        }
        if !counts.contains_key(&self.spec.topic) {
            return Err(self.fail(format!(
                "not in the bag; its topics (type [schema/message encoding], count):\n  {}\nfix the topic in the session file",
                topic_lines(&counts).join("\n  ")
            )));
        }
        if self.index == 0 {
            return Err(self.fail("has no messages in the bag".into()));
        }
        if self.rows == 0 && self.spec.want != Want::Point && matches!(self.ty, Some(MsgType::TfMessage)) {
            return Err(self.fail(format!(
                "none of its {} TF messages holds the transform {} -> {} (frame_id, child_frame_id in the session file)",
                self.index,
                self.spec.frame_id.as_deref().unwrap_or("?"),
                self.spec.child_frame_id.as_deref().unwrap_or("?")
            )));
        }
        Ok(())
    }
}

/// Checks the topic's channel on its first message: CDR, a ROS 2 schema, the right type.
fn check_channel(spec: &BagSpec, m: &Msg<'_>) -> Result<MsgType, String> {
    let c = m.channel;
    match c.schema_encoding.as_str() {
        "ros2msg" | "ros2idl" => {}
        "" => {
            return Err(
                "the channel has no schema: poecal reads ROS 2 messages (schema encoding ros2msg or ros2idl)"
                    .into(),
            );
        }
        "protobuf" | "flatbuffer" | "jsonschema" => {
            return Err(format!(
                "schema encoding {} ({}): not a ROS 2 message; poecal reads ROS 2 bags (ros2msg / ros2idl schemas, CDR messages) — record the topic with ros2 bag record",
                c.schema_encoding, c.schema_name
            ));
        }
        other => {
            return Err(format!(
                "schema encoding {other}: poecal reads ROS 2 messages (ros2msg or ros2idl)"
            ));
        }
    }
    if c.message_encoding != "cdr" {
        return Err(format!(
            "message encoding {}: poecal decodes CDR (ROS 2) messages",
            c.message_encoding
        ));
    }
    let found = MsgType::parse(&c.schema_name);
    let allowed: &[MsgType] = match spec.want {
        Want::Joints(_) => &[MsgType::JointState],
        Want::Pose => &[
            MsgType::PoseStamped,
            MsgType::TransformStamped,
            MsgType::TfMessage,
        ],
        Want::Point => &[MsgType::PointStamped],
    };
    let names = || allowed.iter().map(|t| t.name()).collect::<Vec<_>>().join(" or ");
    if let Some(want) = &spec.msg_type {
        if MsgType::parse(want) != found || found.is_none() {
            return Err(format!(
                "the topic's type is {}, the session file says type = \"{want}\"",
                c.schema_name
            ));
        }
    }
    match found {
        Some(t) if allowed.contains(&t) => {
            if t == MsgType::TfMessage && (spec.frame_id.is_none() || spec.child_frame_id.is_none()) {
                return Err(
                    "a TF topic needs frame_id (the parent frame) and child_frame_id in [tracker]".into(),
                );
            }
            Ok(t)
        }
        _ => Err(format!(
            "the topic's type is {}; this section reads {}",
            c.schema_name,
            names()
        )),
    }
}

fn time_of(stamp: Stamp, header: msgs::Time, m: &Msg<'_>) -> Result<i64, String> {
    match stamp {
        Stamp::Header => Ok(header.ns()),
        Stamp::Log => {
            i64::try_from(m.log_time_ns).map_err(|_| format!("log time {} ns overflows", m.log_time_ns))
        }
    }
}

fn frame_ok(want: &Option<String>, got: &str) -> bool {
    want.as_deref().is_none_or(|w| w == got)
}

fn bad_frame(what: &str, want: &Option<String>, got: &str) -> One {
    One::Bad {
        reason: "frame_id",
        column: what.to_string(),
        raw: format!(
            "{what} = \"{got}\", the session file says \"{}\"",
            want.as_deref().unwrap_or("")
        ),
    }
}

fn push_pose(out: &mut Vec<f64>, t: i64, p: &msgs::Pose) {
    out.clear();
    let (x, q) = (p.position, p.orientation);
    out.extend_from_slice(&[t as f64, x.x, x.y, x.z, q.w, q.x, q.y, q.z]);
}

/// One message of the topic → a row in `out` (time first), or why not.
fn one(
    spec: &BagSpec,
    ty: &mut Option<MsgType>,
    joint_at: &mut Vec<usize>,
    js: &mut JointCache,
    m: &Msg<'_>,
    decoded: Option<Pre<'_>>,
    index: i64,
    out: &mut Vec<f64>,
) -> One {
    let t = match ty {
        Some(t) => *t,
        None => match check_channel(spec, m) {
            Ok(t) => *ty.insert(t),
            Err(e) => return One::Fatal(e),
        },
    };
    let undecodable = |e: String| One::Bad {
        reason: "cdr_decode",
        column: String::new(),
        raw: format!("{} ({} bytes) does not decode: {e}", t.name(), m.data.len()),
    };
    let timed = |r: Result<i64, String>| {
        r.map_err(|e| One::Bad {
            reason: "unparsable",
            column: spec.stamp.column().into(),
            raw: e,
        })
    };
    match (t, &spec.want) {
        (MsgType::JointState, Want::Joints(names)) => {
            // The stamp, the names, the positions, and whether the names are those `joint_at`
            // was checked on: decoded on the decompressing thread already, or here.
            let (stamp, list, position, known) = match decoded {
                Some(Pre::Joint {
                    stamp,
                    names_id,
                    names,
                    position,
                }) => {
                    let known = js.pre_names == Some(names_id);
                    js.pre_names = Some(names_id);
                    // (`layout` was not this message's: its mapping is checked again.)
                    js.mapped = false;
                    (stamp, Names::Strings(names), position, known)
                }
                _ => {
                    js.pre_names = None;
                    match msgs::decode_joint_state(m.data, &mut js.layout, &mut js.position) {
                        Ok((t, same_names)) => {
                            // New names: `joint_at` is checked against them below.
                            js.mapped &= same_names;
                            let spans = Names::Spans(m.data, &js.layout.names);
                            (t, spans, &js.position[..], js.mapped)
                        }
                        Err(e) => {
                            js.mapped = false;
                            return undecodable(e);
                        }
                    }
                }
            };
            let time = match timed(time_of(spec.stamp, stamp, m)) {
                Ok(t) => t,
                Err(b) => return b,
            };
            let n_names = list.len();
            if position.len() != n_names {
                return One::Bad {
                    reason: "field_count",
                    column: "position".into(),
                    raw: format!("{} names, {} positions", n_names, position.len()),
                };
            }
            let name = |k: usize| list.get(k);
            let all = || {
                (0..n_names)
                    .map(|k| String::from_utf8_lossy(name(k)).into_owned())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            // Names the same bytes as those `joint_at` was checked on: the same places.
            let cached = joint_at.len() == names.len()
                && (known
                    || joint_at
                        .iter()
                        .zip(names)
                        .all(|(&k, n)| k < n_names && name(k) == n.as_bytes()));
            if !cached {
                joint_at.clear();
                for n in names {
                    match (0..n_names).find(|&k| name(k) == n.as_bytes()) {
                        Some(k) => joint_at.push(k),
                        None if index == 1 => {
                            return One::Fatal(format!(
                                "the JointState has no joint '{n}' (its names: {}); map each of the model's joints to one of them in [joints] columns",
                                all()
                            ));
                        }
                        None => {
                            joint_at.clear();
                            return One::Bad {
                                reason: "missing_value",
                                column: n.clone(),
                                raw: format!("JointState names: {}", all()),
                            };
                        }
                    }
                }
            }
            if matches!(list, Names::Spans(..)) {
                js.mapped = true;
            }
            out.clear();
            out.push(time as f64);
            out.extend(joint_at.iter().map(|&k| position[k]));
            One::Row(time)
        }
        (MsgType::PoseStamped, _) => {
            // Decoded on the decompressing thread already (the same decoder), or here.
            let pre = match decoded {
                Some(Pre::Pose(ps)) => Some(ps),
                _ => None,
            };
            let ps = match pre.map(Ok).unwrap_or_else(|| msgs::decode_pose_stamped(m.data)) {
                Ok(v) => v,
                Err(e) => return undecodable(e),
            };
            if !frame_ok(&spec.frame_id, ps.header.frame_id) {
                return bad_frame("header.frame_id", &spec.frame_id, ps.header.frame_id);
            }
            match timed(time_of(spec.stamp, ps.header.stamp, m)) {
                Ok(time) => {
                    push_pose(out, time, &ps.pose);
                    One::Row(time)
                }
                Err(b) => b,
            }
        }
        (MsgType::TransformStamped, _) => {
            let ts: msgs::TransformStamped = match msgs::decode(m.data) {
                Ok(v) => v,
                Err(e) => return undecodable(e),
            };
            if !frame_ok(&spec.frame_id, ts.header.frame_id) {
                return bad_frame("header.frame_id", &spec.frame_id, ts.header.frame_id);
            }
            if !frame_ok(&spec.child_frame_id, ts.child_frame_id) {
                return bad_frame("child_frame_id", &spec.child_frame_id, ts.child_frame_id);
            }
            match timed(time_of(spec.stamp, ts.header.stamp, m)) {
                Ok(time) => {
                    push_pose(out, time, &ts.transform);
                    One::Row(time)
                }
                Err(b) => b,
            }
        }
        (MsgType::TfMessage, _) => {
            let tf: msgs::TfMessage = match msgs::decode(m.data) {
                Ok(v) => v,
                Err(e) => return undecodable(e),
            };
            let hit = tf.transforms.iter().find(|x| {
                frame_ok(&spec.frame_id, x.header.frame_id)
                    && frame_ok(&spec.child_frame_id, x.child_frame_id)
            });
            match hit {
                None => One::Skip,
                Some(x) => match timed(time_of(spec.stamp, x.header.stamp, m)) {
                    Ok(time) => {
                        push_pose(out, time, &x.transform);
                        One::Row(time)
                    }
                    Err(b) => b,
                },
            }
        }
        (MsgType::PointStamped, _) => {
            let ps: msgs::PointStamped = match msgs::decode(m.data) {
                Ok(v) => v,
                Err(e) => return undecodable(e),
            };
            if !frame_ok(&spec.frame_id, ps.header.frame_id) {
                return bad_frame("header.frame_id", &spec.frame_id, ps.header.frame_id);
            }
            match timed(time_of(spec.stamp, ps.header.stamp, m)) {
                Ok(time) => {
                    out.clear();
                    out.extend_from_slice(&[time as f64, ps.point.x, ps.point.y, ps.point.z]);
                    One::Row(time)
                }
                Err(b) => b,
            }
        }
        (t, _) => One::Fatal(format!("type {} cannot be read here", t.name())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::bag::read::BagStream;
    use crate::ingest::bag::route::spawn_stream;

    /// A bag of many small chunks: JointState on `/js` (names reordered for a while, a joint
    /// missing, messages cut short, a NaN) and PoseStamped on `/p` (another frame, messages
    /// cut short), interleaved.
    fn awkward_bag(path: &Path) {
        let mut f = std::fs::File::create(path).unwrap();
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(3000))
            .profile("ros2")
            .create(&mut f)
            .unwrap();
        let js = w.add_schema(MsgType::JointState.name(), "ros2msg", b"").unwrap();
        let ps = w.add_schema(MsgType::PoseStamped.name(), "ros2msg", b"").unwrap();
        let cj = w.add_channel(js, "/js", "cdr", &BTreeMap::new()).unwrap();
        let cp = w.add_channel(ps, "/p", "cdr", &BTreeMap::new()).unwrap();
        for k in 0..600u64 {
            let stamp = msgs::Time::from_ns(1_000_000_000 + k as i64 * 1_000_000);
            let x = k as f64 * 1e-3;
            let names: &[&str] = match k {
                100..=140 => &["c", "a", "b", "grip"],
                300 | 301 => &["a", "c"],
                _ => &["a", "b", "c", "grip"],
            };
            let mut j = msgs::JointState::default();
            j.header.stamp = stamp;
            j.header.frame_id = "base";
            j.name = names.to_vec();
            j.position = names.iter().enumerate().map(|(i, _)| x + i as f64).collect();
            if k == 450 {
                j.position[1] = f64::NAN;
            }
            let mut bytes = msgs::encode(&j).unwrap();
            if k == 200 || k == 520 {
                bytes.truncate(bytes.len() - 9);
            }
            let h = |c: u16| mcap::records::MessageHeader {
                channel_id: c,
                sequence: k as u32,
                log_time: k,
                publish_time: k,
            };
            w.write_to_known_channel(&h(cj), &bytes).unwrap();
            let mut p = msgs::PoseStamped::default();
            p.header.stamp = stamp;
            p.header.frame_id = if k == 333 { "other" } else { "tracker" };
            p.pose.position.x = x;
            p.pose.orientation.w = 1.0;
            let mut bytes = msgs::encode(&p).unwrap();
            if k == 210 {
                bytes.truncate(30);
            }
            w.write_to_known_channel(&h(cp), &bytes).unwrap();
        }
        w.finish().unwrap();
    }

    /// [`awkward_bag`] in a folder of its own (`tag`), and the spec of its joint topic.
    fn awkward(tag: &str) -> (std::path::PathBuf, std::path::PathBuf, BagSpec) {
        let d = std::env::temp_dir().join(format!("poecal-bag{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("awkward.mcap");
        awkward_bag(&p);
        let spec = BagSpec {
            topic: "/js".into(),
            msg_type: None,
            stamp: Stamp::Header,
            frame_id: None,
            child_frame_id: None,
            want: Want::Joints(vec!["a".into(), "b".into(), "c".into()]),
        };
        (d, p, spec)
    }

    /// Every row (index, time, values) and quarantine row of a topic, read through `stream`.
    fn read_topic(path: &Path, stream: BagStream, spec: BagSpec) -> String {
        let rx = spawn_stream(stream, vec![spec.topic.clone()]).remove(0);
        let feed = Feed {
            rx,
            meta_counts: Vec::new(),
        };
        let mut rows = BagRows::open(path, "bag", spec, Some(feed)).unwrap();
        let (mut batch, mut s) = (Batch::default(), String::new());
        while rows.fill(&mut batch).unwrap() {
            let mut q = Vec::new();
            batch.each(&mut q, |q, index, t, v| {
                s.extend(q.drain(..).map(|r| format!("{r:?}\n")));
                s.push_str(&format!("{index} {t} {v:?}\n"));
            });
            s.extend(q.drain(..).map(|r| format!("{r:?}\n")));
        }
        s
    }

    #[test]
    fn a_topics_rows_and_quarantine_rows_come_in_message_order_through_the_row_source() {
        // A run's quarantine rows are found before its rows are read: the row source hands
        // them out in between, where their messages are.
        let (d, p, spec) = awkward("order");
        use crate::ingest::source::{RowSource, Rows};
        // Row by row (next_row), and a run at a time (next_rows, Batch::each).
        for runs in [false, true] {
            let mut src = RowSource::open_log(&p, "bag", Some(spec.clone()), None).unwrap();
            let (mut q, mut seen) = (Vec::new(), Vec::new());
            let mut note = |q: &mut Vec<QuarantineRow>, row: i64| {
                seen.extend(q.drain(..).map(|r| (r.row, r.reason)));
                seen.push((row, "row"));
            };
            if runs {
                while let Some(next) = src.next_rows(&mut q).unwrap() {
                    match next {
                        Rows::Run(run) => run.each(&mut q, |q, row, _, _| note(q, row)),
                        Rows::One(row, _) => note(&mut q, row),
                    }
                }
            } else {
                while let Some((row, _)) = src.next_row(&mut q).unwrap() {
                    note(&mut q, row);
                }
            }
            seen.extend(q.drain(..).map(|r| (r.row, r.reason)));
            let bad: Vec<_> = seen.iter().filter(|r| r.1 != "row").collect();
            assert!(bad.len() >= 3, "runs {runs}: {bad:?}");
            assert!(seen.windows(2).all(|w| w[0].0 < w[1].0), "runs {runs}: {seen:?}");
            assert_eq!(seen.len(), 600);
        }
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn rows_decoded_on_the_decompressing_threads_are_those_decoded_here() {
        let (d, p, joints) = awkward("rows");
        let poses = BagSpec {
            topic: "/p".into(),
            frame_id: Some("tracker".into()),
            want: Want::Pose,
            ..joints.clone()
        };
        for spec in [joints, poses] {
            let files = vec![p.clone()];
            let topics = [spec.topic.clone()];
            let fast = read_topic(&p, BagStream::new(files.clone()).decoding(&topics), spec.clone());
            let reference = read_topic(&p, BagStream::record_by_record(files), spec.clone());
            assert_eq!(fast, reference, "topic {}", spec.topic);
            for reason in ["cdr_decode", "missing_value", "frame_id"] {
                let here = reason != "frame_id" || spec.topic == "/p";
                let there = reason == "missing_value" && spec.topic == "/p";
                if here && !there {
                    assert!(fast.contains(reason), "{}: {reason}", spec.topic);
                }
            }
            assert!(fast.lines().count() > 500, "{}", spec.topic);
        }
        let _ = std::fs::remove_dir_all(&d);
    }
}
