//! The ROS 2 messages poecal reads from a bag, as serde types decoded from (and encoded to)
//! CDR by the `re_cdr` crate: `sensor_msgs/msg/JointState`, `geometry_msgs/msg/PoseStamped`,
//! `TransformStamped`, `PointStamped` and `tf2_msgs/msg/TFMessage`. The field order is the
//! `.msg` definitions' (CDR has no field names); strings are borrowed from the message bytes,
//! so a JointState with its joint names costs no allocation per name.
//!
//! A serialized ROS 2 message is a 4-byte encapsulation header (`00 01` little-endian CDR,
//! `00 00` big-endian, then two option bytes) and the CDR body; alignment is counted from
//! the body's start.

use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// The stamp in ns.
    pub fn ns(self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }

    /// A stamp from ns (floor division: `nanosec` in [0, 1e9)).
    pub fn from_ns(t: i64) -> Time {
        Time {
            sec: t.div_euclid(1_000_000_000) as i32,
            nanosec: t.rem_euclid(1_000_000_000) as u32,
        }
    }
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header<'a> {
    pub stamp: Time,
    #[serde(borrow)]
    pub frame_id: &'a str,
}

/// `sensor_msgs/msg/JointState`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState<'a> {
    #[serde(borrow)]
    pub header: Header<'a>,
    #[serde(borrow)]
    pub name: Vec<&'a str>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

/// `geometry_msgs/msg/Point` (and `Vector3`: the same three doubles).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Xyz {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion` (x, y, z, w on the wire).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

/// `geometry_msgs/msg/Pose` and `Transform` (position / translation, orientation / rotation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Xyz,
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped<'a> {
    #[serde(borrow)]
    pub header: Header<'a>,
    pub pose: Pose,
}

/// `geometry_msgs/msg/TransformStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped<'a> {
    #[serde(borrow)]
    pub header: Header<'a>,
    #[serde(borrow)]
    pub child_frame_id: &'a str,
    pub transform: Pose,
}

/// `tf2_msgs/msg/TFMessage`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TfMessage<'a> {
    #[serde(borrow)]
    pub transforms: Vec<TransformStamped<'a>>,
}

/// `geometry_msgs/msg/PointStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointStamped<'a> {
    #[serde(borrow)]
    pub header: Header<'a>,
    pub point: Xyz,
}

/// The message types poecal reads, by their ROS 2 names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MsgType {
    JointState,
    PoseStamped,
    TransformStamped,
    TfMessage,
    PointStamped,
}

impl MsgType {
    pub const ALL: [MsgType; 5] = [
        MsgType::JointState,
        MsgType::PoseStamped,
        MsgType::TransformStamped,
        MsgType::TfMessage,
        MsgType::PointStamped,
    ];

    /// The full ROS 2 name (`pkg/msg/Type`).
    pub fn name(self) -> &'static str {
        match self {
            MsgType::JointState => "sensor_msgs/msg/JointState",
            MsgType::PoseStamped => "geometry_msgs/msg/PoseStamped",
            MsgType::TransformStamped => "geometry_msgs/msg/TransformStamped",
            MsgType::TfMessage => "tf2_msgs/msg/TFMessage",
            MsgType::PointStamped => "geometry_msgs/msg/PointStamped",
        }
    }

    /// A type from its ROS 2 name; `pkg/Type` (ROS 1 style, as some tools write schema
    /// names) is accepted too.
    pub fn parse(s: &str) -> Option<MsgType> {
        let norm = |n: &str| n.replace("/msg/", "/");
        MsgType::ALL
            .into_iter()
            .find(|t| norm(t.name()) == norm(s.trim()))
    }

    /// The `ros2msg` schema text of the type (its definition, then each nested type's after a
    /// `===` line, as rosbag2 writes it).
    pub fn definition(self) -> String {
        const HEADER: &str = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n";
        const TIME: &str = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
        const POINT: &str = "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n";
        const VEC3: &str = "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";
        const QUAT: &str =
            "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";
        const POSE: &str = "MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n";
        const TF: &str = "MSG: geometry_msgs/Transform\nVector3 translation\nQuaternion rotation\n";
        const TFS: &str = "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\nTransform transform\n";
        let (top, parts): (&str, Vec<&str>) = match self {
            MsgType::JointState => (
                "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
                vec![HEADER, TIME],
            ),
            MsgType::PoseStamped => (
                "std_msgs/Header header\nPose pose\n",
                vec![HEADER, TIME, POSE, POINT, QUAT],
            ),
            MsgType::TransformStamped => (
                "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
                vec![HEADER, TIME, TF, VEC3, QUAT],
            ),
            MsgType::TfMessage => (
                "geometry_msgs/TransformStamped[] transforms\n",
                vec![TFS, HEADER, TIME, TF, VEC3, QUAT],
            ),
            MsgType::PointStamped => ("std_msgs/Header header\nPoint point\n", vec![HEADER, TIME, POINT]),
        };
        let sep = "================================================================================\n";
        let mut s = top.to_string();
        for p in parts {
            s.push_str(sep);
            s.push_str(p);
        }
        s
    }
}

/// Whether a serialized message's CDR body is little-endian, from its 4-byte encapsulation
/// header (plain CDR only; a message too short for the header, or XCDR2, is an error).
fn little_endian(data: &[u8]) -> Result<bool, String> {
    match data {
        [0, 1 | 3, _, _, ..] => Ok(true),
        [0, 0 | 2, _, _, ..] => Ok(false),
        [a, b, _, _, ..] => Err(format!(
            "encapsulation {a:02x} {b:02x} is not plain CDR (00 00 / 00 01): XCDR2 or not CDR"
        )),
        _ => Err(format!(
            "{} bytes: shorter than the 4-byte CDR encapsulation header",
            data.len()
        )),
    }
}

/// Decodes a serialized message (encapsulation header + CDR body).
pub fn decode<'a, T: Deserialize<'a>>(data: &'a [u8]) -> Result<T, String> {
    let body = &data[4.min(data.len())..];
    let r = match little_endian(data)? {
        true => re_cdr::from_bytes::<T, re_cdr::LittleEndian>(body),
        false => re_cdr::from_bytes::<T, re_cdr::BigEndian>(body),
    };
    r.map(|(v, _)| v).map_err(|e| e.to_string())
}

/// What [`decode_joint_state`] keeps of the JointState before: its encapsulation header, its
/// bytes from the frame id through the last name, where the positions start and the names'
/// byte ranges. A controller publishes the same names every time, so the next message's
/// bytes up to its positions are most often the same: one comparison, and the names need
/// not be read (nor checked as UTF-8) again.
#[derive(Clone, Debug, Default)]
pub struct JointLayout {
    valid: bool,
    encapsulation: [u8; 4],
    /// `data[12..12 + prefix.len()]`: after the encapsulation header (4 bytes) and the stamp
    /// (8), through the last name.
    prefix: Vec<u8>,
    /// The names' byte ranges in the message.
    pub names: Vec<(usize, usize)>,
}

/// Decodes a `JointState`'s stamp, names and positions into reused buffers — the hot path of
/// a bag's joint topic (1 kHz; what [`decode`] allocates per message, four vectors, is half
/// the time of reading a bag). Names come back as byte ranges of `data` (`layout.names`);
/// velocity and effort are skipped. The same wire layout as [`JointState`], read with
/// `re_cdr`'s reader; returns the stamp and whether the names are the message before's (the
/// same bytes through the last name, which were then not read again).
pub fn decode_joint_state(
    data: &[u8],
    layout: &mut JointLayout,
    position: &mut Vec<f64>,
) -> Result<(Time, bool), String> {
    let little = little_endian(data).inspect_err(|_| layout.valid = false)?;
    let same = layout.valid
        && data[..4] == layout.encapsulation
        && data
            .get(12..12 + layout.prefix.len())
            .is_some_and(|p| p == layout.prefix.as_slice());
    let r = match little {
        true => joint_state_body::<re_cdr::LittleEndian>(data, layout, same, position),
        false => joint_state_body::<re_cdr::BigEndian>(data, layout, same, position),
    };
    r.map(|t| (t, same)).map_err(|e| e.to_string())
}

fn joint_state_body<BO: re_cdr::ByteOrder>(
    data: &[u8],
    layout: &mut JointLayout,
    same: bool,
    position: &mut Vec<f64>,
) -> re_cdr::Result<Time> {
    let mut r = re_cdr::CdrReader::<BO>::new(&data[4..]);
    let sec = r.read_i32()?;
    let nanosec = r.read_u32()?;
    if same {
        r.read_bytes(layout.prefix.len())?;
    } else {
        layout.valid = false;
        let _frame_id = r.read_str()?;
        let n = r.read_sequence_length()?;
        layout.names.clear();
        for _ in 0..n {
            let s = r.read_str()?;
            let a = s.as_ptr() as usize - data.as_ptr() as usize;
            layout.names.push((a, a + s.len()));
        }
        // The stamp is 8 bytes at the body's start: the prefix starts at data[12].
        layout.prefix.clear();
        layout.prefix.extend_from_slice(&data[12..4 + r.position()]);
        layout.encapsulation.copy_from_slice(&data[..4]);
        layout.valid = true;
    }
    let m = r.read_sequence_length()?;
    position.clear();
    for _ in 0..m {
        position.push(r.read_f64()?);
    }
    for _ in 0..2 {
        let k = r.read_sequence_length()?;
        if k > 0 {
            r.align(8)?;
            r.read_bytes(k.saturating_mul(8))?;
        }
    }
    Ok(Time { sec, nanosec })
}

/// Decodes a `PoseStamped` without serde — the hot path of a tracker topic at up to 1 kHz:
/// the same wire layout as [`PoseStamped`] (stamp, frame id, then after padding to 8 the
/// position and the orientation x, y, z, w), read with `re_cdr`'s reader.
pub fn decode_pose_stamped(data: &[u8]) -> Result<PoseStamped<'_>, String> {
    let r = match little_endian(data)? {
        true => pose_stamped_body::<re_cdr::LittleEndian>(&data[4..]),
        false => pose_stamped_body::<re_cdr::BigEndian>(&data[4..]),
    };
    r.map_err(|e| e.to_string())
}

fn pose_stamped_body<BO: re_cdr::ByteOrder>(body: &[u8]) -> re_cdr::Result<PoseStamped<'_>> {
    let mut r = re_cdr::CdrReader::<BO>::new(body);
    let sec = r.read_i32()?;
    let nanosec = r.read_u32()?;
    let frame_id = r.read_str()?;
    let mut v = [0.0; 7];
    for x in &mut v {
        *x = r.read_f64()?;
    }
    Ok(PoseStamped {
        header: Header {
            stamp: Time { sec, nanosec },
            frame_id,
        },
        pose: Pose {
            position: Xyz {
                x: v[0],
                y: v[1],
                z: v[2],
            },
            orientation: Quaternion {
                x: v[3],
                y: v[4],
                z: v[5],
                w: v[6],
            },
        },
    })
}

/// Serializes a message: the little-endian CDR encapsulation header, then the body.
pub fn encode<T: Serialize>(msg: &T) -> Result<Vec<u8>, String> {
    let body = re_cdr::to_vec::<_, re_cdr::LittleEndian>(msg).map_err(|e| e.to_string())?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&[0, 1, 0, 0]);
    out.extend_from_slice(&body);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_state_round_trips_through_cdr() {
        let m = JointState {
            header: Header {
                stamp: Time::from_ns(-1_500_000_001),
                frame_id: "base",
            },
            name: vec!["a", "bb", "ccc"],
            position: vec![0.1, -2.0, 3.5],
            velocity: vec![],
            effort: vec![1.0],
        };
        let bytes = encode(&m).unwrap();
        let back: JointState = decode(&bytes).unwrap();
        assert_eq!(back, m);
        assert_eq!(back.header.stamp.ns(), -1_500_000_001);
        // The allocation-free decoder reads the same.
        let (mut layout, mut pos) = (JointLayout::default(), Vec::new());
        let (t, same) = decode_joint_state(&bytes, &mut layout, &mut pos).unwrap();
        assert_eq!((t, same), (m.header.stamp, false));
        let got: Vec<&str> = layout
            .names
            .iter()
            .map(|&(a, b)| std::str::from_utf8(&bytes[a..b]).unwrap())
            .collect();
        assert_eq!(got, m.name);
        assert_eq!(pos, m.position);
        // A body cut short does not decode.
        assert!(decode::<JointState>(&bytes[..bytes.len() - 3]).is_err());
        assert!(decode_joint_state(&bytes[..bytes.len() - 3], &mut layout, &mut pos).is_err());
        assert!(decode::<JointState>(&bytes[..3]).is_err());
    }

    /// Message `k`'s bytes as a test varies them: little-endian, every fifth big-endian (the
    /// same body written by re_cdr in that order), and some cut short.
    fn wire_variant<T: Serialize>(m: &T, k: usize) -> Vec<u8> {
        let mut bytes = encode(m).unwrap();
        if k % 5 == 0 {
            let body = re_cdr::to_vec::<_, re_cdr::BigEndian>(m).unwrap();
            bytes = [vec![0, 0, 0, 0], body].concat();
        }
        if k % 7 == 3 {
            bytes.truncate(bytes.len() - 1 - k % 11);
        }
        bytes
    }

    /// The layout cache against the library decoder: messages whose names change, or not,
    /// from one to the next, in either byte order, cut short or not.
    #[test]
    fn the_joint_state_fast_path_reads_what_serde_reads() {
        let names: [&[&str]; 4] = [
            &["a", "bb", "ccc"],
            &["a", "bb", "ccc"],
            &["a", "bb", "cc"],
            &["é", "bb"],
        ];
        let mut layout = JointLayout::default();
        let mut pos = Vec::new();
        for k in 0..200usize {
            let name = names[(k / 3) % names.len()].to_vec();
            let m = JointState {
                header: Header {
                    stamp: Time::from_ns(k as i64 * 1_000_001 - 7),
                    frame_id: if k % 17 == 0 { "base" } else { "" },
                },
                position: (0..name.len() + k % 2)
                    .map(|i| i as f64 * 0.5 - k as f64)
                    .collect(),
                velocity: vec![0.25; k % 3],
                effort: vec![],
                name,
            };
            let bytes = wire_variant(&m, k);
            let lib = decode::<JointState>(&bytes);
            let fast = decode_joint_state(&bytes, &mut layout, &mut pos);
            match (lib, fast) {
                (Ok(v), Ok((t, _))) => {
                    assert_eq!(t, v.header.stamp, "message {k}");
                    let got: Vec<&str> = layout
                        .names
                        .iter()
                        .map(|&(a, b)| std::str::from_utf8(&bytes[a..b]).unwrap())
                        .collect();
                    assert_eq!(got, v.name, "message {k}");
                    assert_eq!(pos, v.position, "message {k}");
                }
                (Err(_), Err(_)) => {}
                (l, f) => panic!("message {k}: serde {l:?}, fast path {f:?}"),
            }
        }
    }

    /// The PoseStamped fast path against the library decoder, in either byte order, with
    /// frame ids of every padding, cut short or not.
    #[test]
    fn the_pose_stamped_fast_path_reads_what_serde_reads() {
        let frames = ["", "a", "ab", "abc", "abcd", "tracker", "motion_capture_world"];
        for k in 0..120usize {
            let m = PoseStamped {
                header: Header {
                    stamp: Time::from_ns(k as i64 * 999_983 - 11),
                    frame_id: frames[k % frames.len()],
                },
                pose: Pose {
                    position: Xyz {
                        x: k as f64,
                        y: -0.5,
                        z: 1e-3 * k as f64,
                    },
                    orientation: Quaternion {
                        x: 0.1,
                        y: 0.2,
                        z: -0.3,
                        w: 0.9,
                    },
                },
            };
            let bytes = wire_variant(&m, k);
            match (decode::<PoseStamped>(&bytes), decode_pose_stamped(&bytes)) {
                (Ok(a), Ok(b)) => assert_eq!(a, b, "message {k}"),
                (Err(_), Err(_)) => {}
                (l, f) => panic!("message {k}: serde {l:?}, fast path {f:?}"),
            }
        }
    }

    #[test]
    fn the_wire_layout_is_ros2s() {
        // PointStamped: stamp (sec, nanosec), frame_id "a" (length 2 with the NUL), padding
        // to 8, three doubles.
        let m = PointStamped {
            header: Header {
                stamp: Time { sec: 1, nanosec: 2 },
                frame_id: "a",
            },
            point: Xyz {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            },
        };
        let b = encode(&m).unwrap();
        assert_eq!(&b[..4], &[0, 1, 0, 0]);
        assert_eq!(&b[4..8], &1i32.to_le_bytes());
        assert_eq!(&b[8..12], &2u32.to_le_bytes());
        assert_eq!(&b[12..16], &2u32.to_le_bytes());
        assert_eq!(&b[16..18], b"a\0");
        assert_eq!(&b[20..28], &1.0f64.to_le_bytes());
        assert_eq!(b.len(), 4 + 16 + 24);
        assert_eq!(
            MsgType::parse("geometry_msgs/PointStamped"),
            Some(MsgType::PointStamped)
        );
        assert!(MsgType::JointState.definition().contains("MSG: std_msgs/Header"));
    }
}
