//! Writing a session as a ROS 2 bag (one MCAP file, the `ros2` profile, ros2msg schemas, CDR
//! messages): the joint log as `sensor_msgs/msg/JointState` (the model's joints and any
//! extra joints by name, every sample) and the tracker as `geometry_msgs/msg/PoseStamped`
//! (a 6D tracker) or `PointStamped` (one SMR), with `header.stamp` and log time both the
//! sample's time. A sample the tracker flagged invalid (a beam break) is a message with NaN
//! values, as tracker bridges publish them; ingest quarantines it (`non_finite`) and the dwell
//! extraction sees the gap as it sees a CSV's status flag. Written atomically.

use super::msgs::{
    self, Header, JointState, MsgType, PointStamped, Pose, PoseStamped, Quaternion, Time, Xyz,
};
use crate::catalog::IoError;
use crate::ingest::{Joints, Tracker};
use std::collections::BTreeMap;
use std::path::Path;

/// How to write the bag.
#[derive(Clone, Debug)]
pub struct BagLayout {
    pub joint_topic: String,
    /// The model's joints' names, in chain order.
    pub joint_names: Vec<String>,
    /// Joints that are not the chain's (a gripper), with a constant position.
    pub extra_joints: Vec<(String, f64)>,
    pub tracker_topic: String,
    pub tracker_frame: String,
    /// Chunk compression: "zstd", "lz4" or "" (chunked, uncompressed).
    pub compression: String,
    /// The JointState topic's period (ns) when it is published faster than the joint log
    /// holds readings: each reading is published at its time and again every period until
    /// the next one (as a `joint_state_broadcaster` republishes a slower encoder feed); the
    /// session file then says `drop_repeats = true`. None: one message per reading.
    pub joint_period_ns: Option<i64>,
    /// Whether each chunk is followed by its message indexes (16 bytes a message; readers
    /// that go through a file from its start, as poecal's does, do not need them).
    pub message_indexes: bool,
}

/// What was written.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BagCounts {
    pub joint_messages: usize,
    pub tracker_messages: usize,
    pub bytes: u64,
}

fn other(path: &Path, e: impl std::fmt::Display) -> IoError {
    IoError::new(path, std::io::Error::other(e.to_string()))
}

/// Writes `joints` and `tracker` to the bag `path`, in time order across the two topics.
pub fn write_session_bag(
    path: &Path,
    layout: &BagLayout,
    joints: &Joints,
    tracker: &Tracker,
) -> Result<BagCounts, IoError> {
    let compression = match layout.compression.as_str() {
        "zstd" => Some(mcap::Compression::Zstd),
        "lz4" => Some(mcap::Compression::Lz4),
        "" | "none" => None,
        c => {
            return Err(other(
                path,
                format!("unknown compression {c} (zstd, lz4 or none)"),
            ));
        }
    };
    let mut counts = BagCounts::default();
    crate::catalog::atomic::write_with(path, |f| -> Result<(), IoError> {
        let opts = mcap::WriteOptions::new()
            .compression(compression)
            .profile("ros2")
            .emit_message_indexes(layout.message_indexes)
            .library(concat!("poecal ", env!("CARGO_PKG_VERSION")));
        let mut w = opts
            .create(std::io::BufWriter::with_capacity(1 << 20, &mut *f))
            .map_err(|e| other(path, e))?;
        let channel = |w: &mut mcap::Writer<_>, topic: &str, ty: MsgType| -> Result<u16, IoError> {
            let schema = w
                .add_schema(ty.name(), "ros2msg", ty.definition().as_bytes())
                .map_err(|e| other(path, e))?;
            w.add_channel(schema, topic, "cdr", &BTreeMap::new())
                .map_err(|e| other(path, e))
        };
        let jc = channel(&mut w, &layout.joint_topic, MsgType::JointState)?;
        let point = tracker.quat_wxyz.is_none();
        let tty = if point {
            MsgType::PointStamped
        } else {
            MsgType::PoseStamped
        };
        let tc = channel(&mut w, &layout.tracker_topic, tty)?;
        let names: Vec<&str> = layout
            .joint_names
            .iter()
            .chain(layout.extra_joints.iter().map(|e| &e.0))
            .map(String::as_str)
            .collect();
        // Tracker samples, valid and invalid, in time order.
        let mut tsamples: Vec<(i64, Option<usize>)> = tracker
            .t_ns
            .iter()
            .enumerate()
            .map(|(k, &t)| (t, Some(k)))
            .collect();
        tsamples.extend(tracker.invalid_t_ns.iter().map(|&t| (t, None)));
        tsamples.sort_by_key(|s| s.0);
        let (mut jk, mut tk) = (0usize, 0usize);
        let (mut jseq, mut tseq) = (0u32, 0u32);
        let mut position = Vec::with_capacity(names.len());
        // The reading jk is published for the `rep`-th time at joint_t.
        let mut rep = 0i64;
        let joint_t = |jk: usize, rep: i64| joints.t_ns[jk] + rep * layout.joint_period_ns.unwrap_or(0);
        while jk < joints.t_ns.len() || tk < tsamples.len() {
            let joint_first =
                tk >= tsamples.len() || (jk < joints.t_ns.len() && joint_t(jk, rep) <= tsamples[tk].0);
            let (ch, seq, t, data) = if joint_first {
                let t = joint_t(jk, rep);
                position.clear();
                position.extend(joints.q.iter().map(|c| c[jk]));
                position.extend(layout.extra_joints.iter().map(|e| e.1));
                let m = JointState {
                    header: Header {
                        stamp: Time::from_ns(t),
                        frame_id: "",
                    },
                    name: names.clone(),
                    position: std::mem::take(&mut position),
                    velocity: Vec::new(),
                    effort: Vec::new(),
                };
                let data = msgs::encode(&m).map_err(|e| other(path, e))?;
                position = m.position;
                rep += 1;
                let again = layout.joint_period_ns.is_some_and(|_| {
                    joints
                        .t_ns
                        .get(jk + 1)
                        .is_some_and(|&next| joint_t(jk, rep) < next)
                });
                if !again {
                    jk += 1;
                    rep = 0;
                }
                jseq += 1;
                (jc, jseq, t, data)
            } else {
                let (t, k) = tsamples[tk];
                let header = Header {
                    stamp: Time::from_ns(t),
                    frame_id: &layout.tracker_frame,
                };
                let p = match k {
                    Some(k) => tracker.pos_m[k],
                    None => nalgebra::Vector3::repeat(f64::NAN),
                };
                let xyz = Xyz {
                    x: p.x,
                    y: p.y,
                    z: p.z,
                };
                let data = if point {
                    msgs::encode(&PointStamped { header, point: xyz })
                } else {
                    let q = match (k, &tracker.quat_wxyz) {
                        (Some(k), Some(q)) => q[k],
                        _ => [f64::NAN; 4],
                    };
                    let orientation = Quaternion {
                        w: q[0],
                        x: q[1],
                        y: q[2],
                        z: q[3],
                    };
                    msgs::encode(&PoseStamped {
                        header,
                        pose: Pose {
                            position: xyz,
                            orientation,
                        },
                    })
                }
                .map_err(|e| other(path, e))?;
                tk += 1;
                tseq += 1;
                (tc, tseq, t, data)
            };
            let header = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: seq,
                log_time: u64::try_from(t).map_err(|_| other(path, format!("negative time {t} ns")))?,
                publish_time: u64::try_from(t).unwrap_or(0),
            };
            w.write_to_known_channel(&header, &data)
                .map_err(|e| other(path, e))?;
        }
        w.finish().map_err(|e| other(path, e))?;
        drop(w);
        counts = BagCounts {
            joint_messages: jseq as usize,
            tracker_messages: tseq as usize,
            bytes: 0,
        };
        Ok(())
    })?;
    counts.bytes = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    Ok(counts)
}

/// The session file of a bag written by [`write_session_bag`] (`bag` relative to the
/// session file's folder).
pub fn session_toml(
    robot: &str,
    model: &str,
    recorded_at: &str,
    bag: &str,
    layout: &BagLayout,
    point: bool,
) -> String {
    let list = |v: &[String]| {
        v.iter()
            .map(|s| format!("\"{s}\""))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (ty, format) = if point {
        ("geometry_msgs/msg/PointStamped", "smr1")
    } else {
        ("geometry_msgs/msg/PoseStamped", "tmac")
    };
    format!(
        "# A session recorded as a ROS 2 bag: the joint states and the tracker's poses on two topics.\n\
         robot = \"{robot}\"\nmodel = \"{model}\"\nrecorded_at = \"{recorded_at}\"\n\n\
         [joints]\npath = \"{bag}\"\ntopic = \"{}\"\ntype = \"sensor_msgs/msg/JointState\"\nstamp = \"header\"\n\
         # The JointState.name entry of each of the model's joints, in chain order (the gripper's are not the chain's).\n\
         columns = [{}]\nangle_unit = \"rad\"\n{}\n\
         [tracker]\npath = \"{bag}\"\ntopic = \"{}\"\ntype = \"{ty}\"\nframe_id = \"{}\"\nstamp = \"header\"\nformat = \"{format}\"\nlength_unit = \"m\"\n",
        layout.joint_topic,
        list(&layout.joint_names),
        if layout.joint_period_ns.is_some() {
            "# The topic republishes each encoder reading until the next one: a repeated reading counts once.\ndrop_repeats = true\n"
        } else {
            ""
        },
        layout.tracker_topic,
        layout.tracker_frame
    )
}
