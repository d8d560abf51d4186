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

use super::msgs::{self, MsgType};
use super::read::{BagStream, Msg, topic_lines};
use crate::ingest::config::Stamp;
use crate::ingest::{IngestError, QuarantineRow};
use std::path::Path;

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

/// The rows of one topic, streamed.
pub struct BagRows {
    path: String,
    src: String,
    spec: BagSpec,
    stream: BagStream,
    /// metadata.yaml's message counts, to count a damaged split's loss.
    meta_counts: Vec<(String, u64)>,
    /// Messages of the topic seen (the last one's index).
    index: i64,
    /// Rows given.
    rows: u64,
    /// The topic's type, checked on its first message.
    ty: Option<MsgType>,
    /// Where each wanted joint was in the last JointState's names.
    joint_at: Vec<usize>,
    damage_seen: usize,
    pub header: Vec<String>,
}

impl BagRows {
    /// Opens the bag at `path` (named `src` in quarantine rows).
    pub fn open(path: &Path, src: &str, spec: BagSpec) -> Result<BagRows, IngestError> {
        let p = path.display().to_string();
        let files = super::files::resolve(path).map_err(|message| IngestError::Unusable {
            path: p.clone(),
            message: format!("{message} (reading topic {})", spec.topic),
        })?;
        let header = match &spec.want {
            Want::Joints(names) => joint_header(spec.stamp, names),
            w => tracker_header(spec.stamp, w),
        };
        Ok(BagRows {
            path: p,
            src: src.to_string(),
            stream: BagStream::new(files.files),
            meta_counts: files.counts,
            index: 0,
            rows: 0,
            ty: None,
            joint_at: Vec::new(),
            damage_seen: 0,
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

    /// The next row: its message index, with the time (ns) and the values in `out`.
    pub fn next(
        &mut self,
        quarantine: &mut Vec<QuarantineRow>,
        out: &mut Vec<f64>,
    ) -> Result<Option<(i64, i64)>, IngestError> {
        loop {
            let BagRows {
                spec,
                stream,
                index,
                ty,
                joint_at,
                ..
            } = self;
            let r = stream
                .next(|m| {
                    if m.channel.topic != spec.topic {
                        return None;
                    }
                    *index += 1;
                    Some(one(spec, ty, joint_at, &m, *index, out))
                })
                .map_err(|(file, message)| IngestError::Unusable {
                    path: file.display().to_string(),
                    message: format!("{message} (reading topic {})", spec.topic),
                })?;
            self.note_damage(quarantine);
            match r {
                None => return self.finish().map(|_| None),
                Some(One::Row(t)) => {
                    self.rows += 1;
                    return Ok(Some((self.index, t)));
                }
                Some(One::Skip) => {}
                Some(One::Bad { reason, column, raw }) => quarantine.push(QuarantineRow {
                    source: self.src.clone(),
                    row: self.index,
                    column,
                    reason,
                    raw,
                }),
                Some(One::Fatal(m)) => return Err(self.fail(format!("message {}: {m}", self.index))),
            }
        }
    }

    /// New damage: one quarantine row each (`bag_damaged`), with what was lost.
    fn note_damage(&mut self, quarantine: &mut Vec<QuarantineRow>) {
        while self.damage_seen < self.stream.damage.len() {
            let d = &self.stream.damage[self.damage_seen];
            self.damage_seen += 1;
            let expected = self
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
            quarantine.push(QuarantineRow {
                source: self.src.clone(),
                row: self.index + 1,
                column: String::new(),
                reason: "bag_damaged",
                raw,
            });
        }
    }

    /// At the end: a topic that was never there or had no messages is an error.
    fn finish(&mut self) -> Result<(), IngestError> {
        if self.stream.messages == 0 && self.stream.counts.is_empty() {
            return Err(IngestError::Unusable {
                path: self.path.clone(),
                message: format!(
                    "the bag is empty (no channels, no messages): nothing recorded on topic {}",
                    self.spec.topic
                ),
            });
        }
        if !self.stream.counts.contains_key(&self.spec.topic) {
            return Err(self.fail(format!(
                "not in the bag; its topics (type [schema/message encoding], count):\n  {}\nfix the topic in the session file",
                topic_lines(&self.stream.counts).join("\n  ")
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
    m: &Msg<'_>,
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
            let js: msgs::JointState = match msgs::decode(m.data) {
                Ok(v) => v,
                Err(e) => return undecodable(e),
            };
            let time = match timed(time_of(spec.stamp, js.header.stamp, m)) {
                Ok(t) => t,
                Err(b) => return b,
            };
            if js.position.len() != js.name.len() {
                return One::Bad {
                    reason: "field_count",
                    column: "position".into(),
                    raw: format!("{} names, {} positions", js.name.len(), js.position.len()),
                };
            }
            let cached = joint_at.len() == names.len()
                && joint_at
                    .iter()
                    .zip(names)
                    .all(|(&k, n)| js.name.get(k).is_some_and(|x| x == n));
            if !cached {
                joint_at.clear();
                for n in names {
                    match js.name.iter().position(|x| x == n) {
                        Some(k) => joint_at.push(k),
                        None if index == 1 => {
                            return One::Fatal(format!(
                                "the JointState has no joint '{n}' (its names: {}); map each of the model's joints to one of them in [joints] columns",
                                js.name.join(", ")
                            ));
                        }
                        None => {
                            joint_at.clear();
                            return One::Bad {
                                reason: "missing_value",
                                column: n.clone(),
                                raw: format!("JointState names: {}", js.name.join(", ")),
                            };
                        }
                    }
                }
            }
            out.clear();
            out.push(time as f64);
            out.extend(joint_at.iter().map(|&k| js.position[k]));
            One::Row(time)
        }
        (MsgType::PoseStamped, _) => {
            let ps: msgs::PoseStamped = match msgs::decode(m.data) {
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
