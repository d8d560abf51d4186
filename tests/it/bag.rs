//! ROS 2 bags as session logs (issue 28): the bundled pa10-sim-bag against its CSV session,
//! bags in every MCAP layout (chunked or not, zstd / lz4 / none, with or without a summary,
//! truncated), every bad input as a clear error or a quarantine row naming the bag, topic and
//! message index, and bags written by the `rosbags` package (tests/fixtures/make_ros2_bags.py;
//! `.ci/run` writes them and sets POECAL_ROS2_BAGS).

use crate::common::{poecal, root, s, tmp};
use poecal::ingest::bag::msgs::{self, Header, JointState, Pose, PoseStamped, Quaternion, Time, Xyz};
use polars::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn read(p: &Path) -> DataFrame {
    let f = std::fs::File::open(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    ParquetReader::new(f).finish().expect("parquet")
}

fn f64s(df: &DataFrame, c: &str) -> Vec<f64> {
    let col = df.column(c).unwrap().cast(&DataType::Float64).unwrap();
    let ca = col.f64().unwrap();
    (0..ca.len()).map(|i| ca.get(i).unwrap_or(f64::NAN)).collect()
}

fn i64s(df: &DataFrame, c: &str) -> Vec<i64> {
    let ca = df.column(c).unwrap().i64().unwrap().clone();
    (0..ca.len()).map(|i| ca.get(i).unwrap_or(i64::MIN)).collect()
}

fn strs(df: &DataFrame, c: &str) -> Vec<String> {
    let ca = df.column(c).unwrap().str().unwrap().clone();
    (0..ca.len())
        .map(|i| ca.get(i).unwrap_or("").to_string())
        .collect()
}

/// The summary block a run prints (from `  poses:` on, without the report's path).
fn summary(stdout: &str) -> Vec<String> {
    stdout
        .lines()
        .skip_while(|l| !l.starts_with("  poses:"))
        .filter(|l| !l.contains("report:"))
        .map(String::from)
        .collect()
}

/// Two `poses` tables are the same: every float column within 1e-9, the rest equal.
fn assert_same_poses(a: &DataFrame, b: &DataFrame) {
    assert_eq!(a.height(), b.height());
    for c in a.get_column_names() {
        let c = c.as_str();
        if matches!(a.column(c).unwrap().dtype(), DataType::Float64) {
            let worst = f64s(a, c)
                .iter()
                .zip(f64s(b, c))
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            assert!(worst <= 1e-9, "poses.{c}: bag and CSV differ by {worst:e}");
        } else {
            assert!(
                a.column(c).unwrap().equals(b.column(c).unwrap()),
                "poses.{c} differs"
            );
        }
    }
}

#[test]
fn pa10_sim_bag_gives_the_csv_sessions_summary_and_poses() {
    let d = tmp("bag-pa10");
    let run = |session: &str, out: &Path| {
        let (ok, so, se) = poecal(&["run", "--session", session, "--out", s(out), "--rerun", "off"]);
        assert!(ok, "{session}: {se}");
        so
    };
    let csv = run("datasets/pa10-sim/session.toml", &d.join("csv"));
    let bag = run("datasets/pa10-sim-bag/session.toml", &d.join("bag"));
    assert!(summary(&csv).len() > 5, "{csv}");
    assert_eq!(summary(&csv), summary(&bag), "the printed summaries differ");
    let (a, b) = (
        read(&d.join("csv/poses.parquet")),
        read(&d.join("bag/poses.parquet")),
    );
    assert!(a.height() > 200);
    assert_same_poses(&a, &b);
    // The bag's beam breaks (NaN poses) are quarantined as the CSV's status flags are.
    let q = read(&d.join("bag/quarantine.parquet"));
    let qc = read(&d.join("csv/quarantine.parquet"));
    assert_eq!(q.height(), qc.height());
    assert!(strs(&q, "source").iter().all(|s| s == "session.mcap:/tmac/pose"));
    // The tracker's messages are tracker.csv's rows in order: the same row numbers.
    assert_eq!(i64s(&q, "row"), i64s(&qc, "row"));
}

#[test]
fn simulate_writes_the_bundled_bags_messages_again_byte_for_byte() {
    let d = tmp("bag-sim");
    std::fs::copy(
        root().join("datasets/pa10-sim-bag/simulate.toml"),
        d.join("simulate.toml"),
    )
    .unwrap();
    // The config names its model relative to its folder.
    let cfg = std::fs::read_to_string(d.join("simulate.toml")).unwrap().replace(
        "\"../models/pa10.toml\"",
        &format!("\"{}\"", root().join("datasets/models/pa10.toml").display()),
    );
    std::fs::write(d.join("simulate.toml"), cfg).unwrap();
    let (ok, so, se) = poecal(&[
        "simulate",
        "--config",
        s(&d.join("simulate.toml")),
        "--format",
        "mcap",
    ]);
    assert!(ok, "{se}");
    // 979 s of JointState at 1 kHz (the 48961 readings of the CSV session, each republished
    // until the next), the tracker's 19585 samples.
    assert!(so.contains("979201 JointState + 19585 tracker messages"), "{so}");
    let a = std::fs::read(d.join("session.mcap")).unwrap();
    let b = std::fs::read(root().join("datasets/pa10-sim-bag/session.mcap")).unwrap();
    // The data section byte for byte (the summary repeats the schema and channel records in
    // the order of the mcap crate's HashMap, which differs between processes).
    let end = mcap::read::footer(&b).unwrap().summary_start as usize;
    assert!(end > b.len() / 2, "summary at {end} of {}", b.len());
    assert_eq!(a.len(), b.len());
    assert!(
        a[..end] == b[..end],
        "the bag simulate writes is not datasets/pa10-sim-bag/session.mcap"
    );
    assert!(!d.join("joints.csv").exists());
}

/// A 1 kHz JointState of 1 kHz readings (each with its own encoder noise, not republished),
/// with two gripper joints beside the chain's: `simulate` writes a 40-pose session at 1 kHz
/// both ways, and ingest + poses give the same poses from the bag as from the CSV logs. (The
/// bundled bag's 1 kHz republishes the CSV session's 50 Hz readings; a 300-pose session of
/// 1 kHz readings would be a bag of about 80 MB.)
#[test]
fn a_1khz_bag_gives_the_poses_of_the_same_csv_session() {
    let d = tmp("bag-1khz");
    let cfg = std::fs::read_to_string(root().join("datasets/pa10-sim-bag/simulate.toml"))
        .unwrap()
        .replace(
            "\"../models/pa10.toml\"",
            &format!("\"{}\"", root().join("datasets/models/pa10.toml").display()),
        )
        .replace("n_poses = 300", "n_poses = 40")
        .replace("joint_rate_hz = 50.0", "joint_rate_hz = 1000.0")
        .replace("bag_joint_publish_hz = 1000.0", "");
    assert!(
        cfg.contains("joint_rate_hz = 1000.0") && cfg.contains("n_poses = 40"),
        "{cfg}"
    );
    let session = std::fs::read_to_string(root().join("datasets/pa10-sim/session.toml"))
        .unwrap()
        .replace(
            "\"../models/pa10.toml\"",
            &format!("\"{}\"", root().join("datasets/models/pa10.toml").display()),
        );
    let mut poses = Vec::new();
    for (sub, format) in [("csv", "csv"), ("bag", "mcap")] {
        let dir = d.join(sub);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("simulate.toml"), &cfg).unwrap();
        let (ok, so, se) = poecal(&[
            "simulate",
            "--config",
            s(&dir.join("simulate.toml")),
            "--format",
            format,
        ]);
        assert!(ok, "{se}");
        if format == "csv" {
            std::fs::write(dir.join("session.toml"), &session).unwrap();
        } else {
            assert!(so.contains("JointState"), "{so}");
        }
        let out = ingest(&dir).unwrap_or_else(|e| panic!("{sub}: {e}"));
        let (ok, _, se) = poecal(&[
            "poses",
            "--session",
            s(&dir.join("session.toml")),
            "--dir",
            s(&out),
        ]);
        assert!(ok, "{sub}: {se}");
        poses.push(read(&out.join("poses.parquet")));
    }
    let joints = read(&d.join("bag/out/joints.parquet"));
    let dt: Vec<i64> = i64s(&joints, "t_ns").windows(2).map(|w| w[1] - w[0]).collect();
    assert!(
        dt.iter().all(|&x| x == 1_000_000),
        "the bag's joint states are not at 1 kHz"
    );
    let (a, b) = (&poses[0], &poses[1]);
    assert!(a.height() >= 35, "{} poses", a.height());
    assert_same_poses(a, b);
}

// ---- bags written here, with the mcap crate ----

const JOINTS: [&str; 7] = ["j1", "j2", "j3", "j4", "j5", "j6", "j7"];
const N: usize = 60;

/// One message to write.
#[derive(Clone)]
struct M {
    topic: &'static str,
    log_ns: u64,
    data: Vec<u8>,
}

fn stamp_of(k: usize) -> i64 {
    1_000_000_000 + k as i64 * 10_000_000
}

fn joint_msg(k: usize, names: &[&str]) -> Vec<u8> {
    let mut pos: Vec<f64> = (0..JOINTS.len())
        .map(|j| 0.01 * j as f64 + 1e-3 * k as f64)
        .collect();
    pos.push(0.04);
    let mut all: Vec<&str> = JOINTS.to_vec();
    all.push("gripper");
    let (name, position): (Vec<&str>, Vec<f64>) = all
        .iter()
        .zip(&pos)
        .filter(|(n, _)| names.contains(n))
        .map(|(n, p)| (*n, *p))
        .unzip();
    msgs::encode(&JointState {
        header: Header {
            stamp: Time::from_ns(stamp_of(k)),
            frame_id: "",
        },
        name,
        position,
        velocity: vec![],
        effort: vec![],
    })
    .unwrap()
}

fn pose_msg(k: usize) -> Vec<u8> {
    msgs::encode(&PoseStamped {
        header: Header {
            stamp: Time::from_ns(stamp_of(k) + 3_000_000),
            frame_id: "world",
        },
        pose: Pose {
            position: Xyz {
                x: 1.0 + 1e-4 * k as f64,
                y: 0.5,
                z: 0.2,
            },
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        },
    })
    .unwrap()
}

fn all_names() -> Vec<&'static str> {
    let mut v = JOINTS.to_vec();
    v.push("gripper");
    v
}

fn messages() -> Vec<M> {
    let mut v = Vec::new();
    for k in 0..N {
        let t = stamp_of(k) as u64;
        v.push(M {
            topic: "/joint_states",
            log_ns: t,
            data: joint_msg(k, &all_names()),
        });
        v.push(M {
            topic: "/mocap/pose",
            log_ns: t + 3_000_000,
            data: pose_msg(k),
        });
    }
    v
}

/// (type, schema encoding, message encoding) per topic.
fn channels() -> BTreeMap<&'static str, (&'static str, &'static str, &'static str)> {
    BTreeMap::from([
        ("/joint_states", ("sensor_msgs/msg/JointState", "ros2msg", "cdr")),
        ("/mocap/pose", ("geometry_msgs/msg/PoseStamped", "ros2msg", "cdr")),
    ])
}

#[derive(Clone, Copy)]
struct Layout {
    compression: Option<mcap::Compression>,
    chunked: bool,
    summary: bool,
}

const DEFAULT: Layout = Layout {
    compression: Some(mcap::Compression::Zstd),
    chunked: true,
    summary: true,
};

fn write_bag(
    path: &Path,
    ch: &BTreeMap<&'static str, (&'static str, &'static str, &'static str)>,
    msgs: &[M],
    l: Layout,
) {
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut opts = mcap::WriteOptions::new()
        .compression(l.compression)
        .use_chunks(l.chunked)
        .profile("ros2")
        .chunk_size(Some(4096));
    if !l.summary {
        opts = opts
            .emit_summary_records(false)
            .emit_summary_offsets(false)
            .emit_statistics(false)
            .emit_message_indexes(false)
            .emit_chunk_indexes(false);
    }
    let mut w = opts.create(f).unwrap();
    let mut ids = BTreeMap::new();
    for (topic, (ty, senc, menc)) in ch {
        let sid = w.add_schema(ty, senc, b"").unwrap();
        ids.insert(*topic, w.add_channel(sid, topic, menc, &BTreeMap::new()).unwrap());
    }
    for (k, m) in msgs.iter().enumerate() {
        let h = mcap::records::MessageHeader {
            channel_id: ids[m.topic],
            sequence: k as u32,
            log_time: m.log_ns,
            publish_time: m.log_ns,
        };
        w.write_to_known_channel(&h, &m.data).unwrap();
    }
    w.finish().unwrap();
}

/// A session folder with `bag` (file name) and the session file's sections (`joints` and
/// `tracker` extra lines replace the defaults' keys of the same name).
fn session(tag: &str, bag: &str, joints: &[(&str, &str)], tracker: &[(&str, &str)]) -> PathBuf {
    let d = tmp(tag);
    let model = root().join("datasets/models/pa10.toml");
    let cols = JOINTS
        .iter()
        .map(|j| format!("\"{j}\""))
        .collect::<Vec<_>>()
        .join(", ");
    let mut jk: Vec<(String, String)> = vec![
        ("path".into(), format!("\"{bag}\"")),
        ("topic".into(), "\"/joint_states\"".into()),
        ("columns".into(), format!("[{cols}]")),
        ("angle_unit".into(), "\"rad\"".into()),
    ];
    let mut tk: Vec<(String, String)> = vec![
        ("path".into(), format!("\"{bag}\"")),
        ("topic".into(), "\"/mocap/pose\"".into()),
        ("format".into(), "\"tmac\"".into()),
        ("length_unit".into(), "\"m\"".into()),
        ("frame_id".into(), "\"world\"".into()),
    ];
    for (list, extra) in [(&mut jk, joints), (&mut tk, tracker)] {
        for (k, v) in extra {
            list.retain(|e| e.0 != *k);
            if !v.is_empty() {
                list.push((k.to_string(), v.to_string()));
            }
        }
    }
    let sec = |l: &[(String, String)]| l.iter().map(|(k, v)| format!("{k} = {v}\n")).collect::<String>();
    let text = format!(
        "robot = \"bag-test\"\nmodel = \"{}\"\nrecorded_at = \"2026-12-21\"\n\n[joints]\n{}\n[tracker]\n{}",
        model.display(),
        sec(&jk),
        sec(&tk)
    );
    std::fs::write(d.join("session.toml"), text).unwrap();
    d
}

/// `poecal ingest` on the session in `d`: Ok(out folder) or Err(stderr).
fn ingest(d: &Path) -> Result<PathBuf, String> {
    let out = d.join("out");
    let (ok, _, se) = poecal(&[
        "ingest",
        "--session",
        s(&d.join("session.toml")),
        "--out",
        s(&out),
    ]);
    if ok { Ok(out) } else { Err(se) }
}

fn ingest_err(d: &Path) -> String {
    match ingest(d) {
        Ok(_) => panic!("{}: ingest should fail", d.display()),
        Err(e) => e,
    }
}

#[test]
fn every_mcap_layout_reads_the_same_samples() {
    let layouts = [
        ("zstd", DEFAULT),
        (
            "lz4",
            Layout {
                compression: Some(mcap::Compression::Lz4),
                ..DEFAULT
            },
        ),
        (
            "plain",
            Layout {
                compression: None,
                ..DEFAULT
            },
        ),
        (
            "unchunked",
            Layout {
                compression: None,
                chunked: false,
                summary: true,
            },
        ),
        (
            "nosummary",
            Layout {
                summary: false,
                ..DEFAULT
            },
        ),
    ];
    let mut first: Option<(DataFrame, DataFrame)> = None;
    for (tag, l) in layouts {
        let d = session(&format!("bag-layout-{tag}"), "b.mcap", &[], &[]);
        write_bag(&d.join("b.mcap"), &channels(), &messages(), l);
        let out = ingest(&d).unwrap_or_else(|e| panic!("{tag}: {e}"));
        let (j, t) = (
            read(&out.join("joints.parquet")),
            read(&out.join("tracker.parquet")),
        );
        assert_eq!(j.height(), N, "{tag}");
        assert_eq!(i64s(&j, "t_ns")[5], stamp_of(5), "{tag}: header.stamp, exact");
        assert!(
            (f64s(&j, "q_3")[5] - (0.02 + 5e-3)).abs() < 1e-15,
            "{tag}: joint j3 by name"
        );
        assert!((f64s(&t, "x_m")[7] - (1.0 + 7e-4)).abs() < 1e-15, "{tag}");
        assert!(read(&out.join("quarantine.parquet")).height() == 0, "{tag}");
        match &first {
            None => first = Some((j, t)),
            Some((j0, t0)) => assert!(j0.equals(&j) && t0.equals(&t), "{tag} differs from zstd"),
        }
    }
}

#[test]
fn log_time_and_tf_and_point_topics() {
    // Log time instead of header.stamp; the tracker as TF, TransformStamped and PointStamped.
    let mut ch = channels();
    ch.insert("/tf", ("tf2_msgs/msg/TFMessage", "ros2msg", "cdr"));
    ch.insert("/smr", ("geometry_msgs/msg/PointStamped", "ros2msg", "cdr"));
    let mut m = messages();
    for k in 0..N {
        let t = stamp_of(k);
        let tf = |child: &'static str, x: f64| msgs::TransformStamped {
            header: Header {
                stamp: Time::from_ns(t),
                frame_id: "world",
            },
            child_frame_id: child,
            transform: Pose {
                position: Xyz { x, y: 0.0, z: 0.0 },
                orientation: Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    w: 1.0,
                },
            },
        };
        let data = msgs::encode(&msgs::TfMessage {
            transforms: vec![tf("camera", 9.0), tf("tool", 2.0 + 1e-3 * k as f64)],
        })
        .unwrap();
        m.push(M {
            topic: "/tf",
            log_ns: t as u64 + 1,
            data,
        });
        let p = msgs::encode(&msgs::PointStamped {
            header: Header {
                stamp: Time::from_ns(t),
                frame_id: "world",
            },
            point: Xyz {
                x: 3.0,
                y: 0.0,
                z: 0.0,
            },
        })
        .unwrap();
        m.push(M {
            topic: "/smr",
            log_ns: t as u64 + 2,
            data: p,
        });
    }
    let d = session(
        "bag-tf",
        "b.mcap",
        &[("stamp", "\"log\"")],
        &[("topic", "\"/tf\""), ("child_frame_id", "\"tool\"")],
    );
    write_bag(&d.join("b.mcap"), &ch, &m, DEFAULT);
    let out = ingest(&d).unwrap();
    let t = read(&out.join("tracker.parquet"));
    assert_eq!(t.height(), N);
    assert!(
        (f64s(&t, "x_m")[4] - (2.0 + 4e-3)).abs() < 1e-15,
        "the world -> tool transform, not camera"
    );
    let d = session(
        "bag-smr",
        "b.mcap",
        &[],
        &[("topic", "\"/smr\""), ("format", "\"smr1\"")],
    );
    write_bag(&d.join("b.mcap"), &ch, &m, DEFAULT);
    let out = ingest(&d).unwrap();
    assert_eq!(f64s(&read(&out.join("tracker.parquet")), "x_m")[0], 3.0);
    // A TF topic without the frames in the session file says which are needed.
    let d = session("bag-tf-frames", "b.mcap", &[], &[("topic", "\"/tf\"")]);
    write_bag(&d.join("b.mcap"), &ch, &m, DEFAULT);
    let e = ingest_err(&d);
    assert!(
        e.contains("b.mcap") && e.contains("topic /tf") && e.contains("child_frame_id"),
        "{e}"
    );
}

#[test]
fn a_topic_not_in_the_bag_lists_the_topics_with_types_and_counts() {
    let d = session("bag-notopic", "b.mcap", &[("topic", "\"/joint_state\"")], &[]);
    write_bag(&d.join("b.mcap"), &channels(), &messages(), DEFAULT);
    let e = ingest_err(&d);
    assert!(
        e.contains("b.mcap") && e.contains("topic /joint_state: not in the bag"),
        "{e}"
    );
    assert!(
        e.contains("/joint_states  sensor_msgs/msg/JointState  [ros2msg/cdr]  60 messages"),
        "{e}"
    );
    assert!(e.contains("/mocap/pose  geometry_msgs/msg/PoseStamped"), "{e}");
}

#[test]
fn a_wrong_message_type_is_named() {
    // The tracker section pointed at the joint topic.
    let d = session("bag-type", "b.mcap", &[], &[("topic", "\"/joint_states\"")]);
    write_bag(&d.join("b.mcap"), &channels(), &messages(), DEFAULT);
    let e = ingest_err(&d);
    assert!(
        e.contains("b.mcap")
            && e.contains("topic /joint_states: message 1")
            && e.contains("sensor_msgs/msg/JointState"),
        "{e}"
    );
    // A declared type the topic does not have.
    let d = session(
        "bag-type2",
        "b.mcap",
        &[],
        &[("type", "\"geometry_msgs/msg/TransformStamped\"")],
    );
    write_bag(&d.join("b.mcap"), &channels(), &messages(), DEFAULT);
    let e = ingest_err(&d);
    assert!(
        e.contains("topic /mocap/pose: message 1") && e.contains("TransformStamped"),
        "{e}"
    );
}

#[test]
fn protobuf_and_json_topics_are_not_ros2() {
    for (senc, menc) in [("protobuf", "protobuf"), ("jsonschema", "json")] {
        let mut ch = channels();
        ch.insert("/joint_states", ("sensor_msgs/msg/JointState", senc, menc));
        let d = session(&format!("bag-{senc}"), "b.mcap", &[], &[]);
        write_bag(&d.join("b.mcap"), &ch, &messages(), DEFAULT);
        let e = ingest_err(&d);
        assert!(
            e.contains("b.mcap") && e.contains("topic /joint_states: message 1") && e.contains(senc),
            "{e}"
        );
        assert!(e.contains("not a ROS 2 message"), "{e}");
    }
}

#[test]
fn a_joint_state_without_a_models_joint_is_an_error() {
    let mut m = messages();
    for x in m.iter_mut().filter(|x| x.topic == "/joint_states") {
        let k = ((x.log_ns as i64 - 1_000_000_000) / 10_000_000) as usize;
        x.data = joint_msg(k, &["j1", "j2", "j3", "j5", "j6", "j7", "gripper"]);
    }
    let d = session("bag-nojoint", "b.mcap", &[], &[]);
    write_bag(&d.join("b.mcap"), &channels(), &m, DEFAULT);
    let e = ingest_err(&d);
    assert!(
        e.contains("b.mcap") && e.contains("topic /joint_states: message 1") && e.contains("no joint 'j4'"),
        "{e}"
    );
    assert!(e.contains("j1, j2, j3, j5, j6, j7, gripper"), "{e}");
}

#[test]
fn undecodable_nan_and_out_of_order_messages_are_quarantined_by_index() {
    let mut m = messages();
    let js: Vec<usize> = (0..m.len()).filter(|&i| m[i].topic == "/joint_states").collect();
    // Message 5: cut short; message 7: NaN in j2; messages 10 and 11: stamps swapped.
    let d5 = &mut m[js[4]].data;
    d5.truncate(d5.len() - 20);
    let mut nan = JointState {
        header: Header {
            stamp: Time::from_ns(stamp_of(6)),
            frame_id: "",
        },
        name: all_names(),
        position: (0..8).map(|j| 0.01 * j as f64).collect(),
        velocity: vec![],
        effort: vec![],
    };
    nan.position[1] = f64::NAN;
    m[js[6]].data = msgs::encode(&nan).unwrap();
    m[js[9]].data = joint_msg(10, &all_names());
    m[js[10]].data = joint_msg(9, &all_names());
    let d = session("bag-quarantine", "b.mcap", &[], &[]);
    write_bag(&d.join("b.mcap"), &channels(), &m, DEFAULT);
    let out = ingest(&d).unwrap();
    let q = read(&out.join("quarantine.parquet"));
    let rows: Vec<(String, i64, String, String)> = (0..q.height())
        .map(|i| {
            (
                strs(&q, "source")[i].clone(),
                i64s(&q, "row")[i],
                strs(&q, "column")[i].clone(),
                strs(&q, "reason")[i].clone(),
            )
        })
        .collect();
    let src = "b.mcap:/joint_states".to_string();
    assert!(
        rows.contains(&(src.clone(), 5, String::new(), "cdr_decode".into())),
        "{rows:?}"
    );
    assert!(
        rows.contains(&(src.clone(), 7, "j2".into(), "non_finite".into())),
        "{rows:?}"
    );
    assert!(
        rows.iter()
            .any(|r| r.0 == src && (r.1 == 10 || r.1 == 11) && r.3 == "time_not_monotonic"),
        "{rows:?}"
    );
    assert_eq!(read(&out.join("joints.parquet")).height(), N - 3);
}

#[test]
fn sqlite_ros1_empty_and_not_mcap_bags_are_refused_with_what_to_do() {
    let d = session("bag-db3", "cal.db3", &[], &[]);
    std::fs::write(d.join("cal.db3"), b"SQLite format 3\0").unwrap();
    let e = ingest_err(&d);
    assert!(
        e.contains("cal.db3") && e.contains("SQLite") && e.contains("ros2 bag convert"),
        "{e}"
    );
    assert!(e.contains("/joint_states"), "{e}");
    let d = session("bag-ros1", "cal.bag", &[], &[]);
    std::fs::write(d.join("cal.bag"), b"#ROSBAG V2.0\n").unwrap();
    let e = ingest_err(&d);
    assert!(
        e.contains("cal.bag") && e.contains("ROS 1") && e.contains("rosbags-convert"),
        "{e}"
    );
    assert!(e.contains("/joint_states"), "{e}");
    // A rosbag2 folder whose storage is SQLite.
    let d = session("bag-db3dir", "rec", &[], &[]);
    std::fs::create_dir_all(d.join("rec")).unwrap();
    std::fs::write(
        d.join("rec/metadata.yaml"),
        "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n  relative_file_paths:\n  - rec_0.db3\n",
    )
    .unwrap();
    let e = ingest_err(&d);
    assert!(
        e.contains("rec") && e.contains("sqlite3") && e.contains("convert"),
        "{e}"
    );
    // Empty: no channels and no messages; and a 0-byte file.
    let d = session("bag-empty", "b.mcap", &[], &[]);
    write_bag(&d.join("b.mcap"), &BTreeMap::new(), &[], DEFAULT);
    let e = ingest_err(&d);
    assert!(
        e.contains("b.mcap") && e.contains("the bag is empty") && e.contains("/joint_states"),
        "{e}"
    );
    std::fs::write(d.join("b.mcap"), b"").unwrap();
    let e = ingest_err(&d);
    assert!(
        e.contains("b.mcap") && e.contains("empty") && e.contains("/joint_states"),
        "{e}"
    );
    // A bag named without a topic.
    let d = session("bag-notopic2", "b.mcap", &[("topic", "")], &[]);
    write_bag(&d.join("b.mcap"), &channels(), &messages(), DEFAULT);
    let e = ingest_err(&d);
    assert!(
        e.contains("b.mcap") && e.contains("names no topic") && e.contains("bag info"),
        "{e}"
    );
}

#[test]
fn a_truncated_bag_is_read_as_far_as_it_is_valid_and_the_loss_counted() {
    for (tag, l) in [
        ("chunks", DEFAULT),
        (
            "unchunked",
            Layout {
                compression: None,
                chunked: false,
                summary: false,
            },
        ),
    ] {
        let d = session(&format!("bag-trunc-{tag}"), "b.mcap", &[], &[]);
        write_bag(&d.join("b.mcap"), &channels(), &messages(), l);
        let bytes = std::fs::read(d.join("b.mcap")).unwrap();
        std::fs::write(d.join("b.mcap"), &bytes[..bytes.len() * 6 / 10]).unwrap();
        let out = ingest(&d).unwrap_or_else(|e| panic!("{tag}: {e}"));
        let j = read(&out.join("joints.parquet"));
        assert!(
            j.height() > 5 && j.height() < N,
            "{tag}: {} joint samples",
            j.height()
        );
        let q = read(&out.join("quarantine.parquet"));
        let reasons = strs(&q, "reason");
        let k = reasons
            .iter()
            .position(|r| r == "bag_damaged")
            .unwrap_or_else(|| panic!("{tag}: {reasons:?}"));
        assert_eq!(strs(&q, "source")[k], "b.mcap:/joint_states");
        assert_eq!(
            i64s(&q, "row")[k],
            j.height() as i64 + 1,
            "{tag}: the first message lost"
        );
        assert!(strs(&q, "raw")[k].contains("lost"), "{tag}");
        let (ok, so, _) = poecal(&["bag", "info", s(&d.join("b.mcap"))]);
        assert!(ok && so.contains("damaged:"), "{tag}: {so}");
    }
}

#[test]
fn bag_info_lists_topics_types_and_counts() {
    let (ok, so, se) = poecal(&["bag", "info", "datasets/pa10-sim-bag/session.mcap"]);
    assert!(ok, "{se}");
    assert!(
        so.contains("/joint_states  sensor_msgs/msg/JointState  [ros2msg/cdr]  979201 messages"),
        "{so}"
    );
    assert!(
        so.contains("/tmac/pose  geometry_msgs/msg/PoseStamped  [ros2msg/cdr]  19585 messages"),
        "{so}"
    );
}

// ---- bags written by the rosbags package ----

/// The fixture bags (tests/fixtures/make_ros2_bags.py), or None where they were not made.
fn fixture_bags() -> Option<PathBuf> {
    match std::env::var("POECAL_ROS2_BAGS") {
        Ok(p) => Some(PathBuf::from(p)),
        Err(_) => {
            assert!(
                std::env::var("CI").is_err(),
                "CI must make the rosbags fixture bags (tests/fixtures/make_ros2_bags.py) and set POECAL_ROS2_BAGS"
            );
            eprintln!("POECAL_ROS2_BAGS not set: skipping the bags written by rosbags (see .ci/run)");
            None
        }
    }
}

const T0: i64 = 1_766_300_000 * 1_000_000_000;
const UR: [&str; 6] = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
];

fn ur_session(tag: &str, bag: &Path, tracker: &str) -> PathBuf {
    let d = tmp(tag);
    let cols = UR
        .iter()
        .map(|j| format!("\"{j}\""))
        .collect::<Vec<_>>()
        .join(", ");
    let text = format!(
        "robot = \"ur-mocap\"\nmodel = \"{}\"\nrecorded_at = \"2026-12-21\"\n\n[joints]\npath = \"{}\"\ntopic = \"/joint_states\"\ntype = \"sensor_msgs/msg/JointState\"\nstamp = \"header\"\ncolumns = [{cols}]\nangle_unit = \"rad\"\n\n[tracker]\npath = \"{}\"\nstamp = \"header\"\nlength_unit = \"m\"\n{tracker}",
        root().join("datasets/models/ur10e.toml").display(),
        bag.display(),
        bag.display()
    );
    std::fs::write(d.join("session.toml"), text).unwrap();
    d
}

#[test]
fn bags_written_by_rosbags_are_read_sample_for_sample() {
    let Some(dir) = fixture_bags() else { return };
    let n = 400usize;
    for name in ["ur-mocap-zstd", "ur-mocap-plain", "ur-mocap-split"] {
        for (tag, tracker) in [
            (
                "pose",
                "topic = \"/mocap/tool/pose\"\ntype = \"geometry_msgs/msg/PoseStamped\"\nframe_id = \"world\"\nformat = \"tmac\"\n",
            ),
            (
                "tf",
                "topic = \"/tf\"\nframe_id = \"world\"\nchild_frame_id = \"tool\"\nformat = \"tmac\"\n",
            ),
            (
                "tfs",
                "topic = \"/tool_tf\"\nchild_frame_id = \"tool\"\nformat = \"tmac\"\n",
            ),
            ("smr", "topic = \"/smr\"\nformat = \"smr1\"\n"),
        ] {
            let d = ur_session(&format!("rosbags-{name}-{tag}"), &dir.join(name), tracker);
            let out = ingest(&d).unwrap_or_else(|e| panic!("{name} {tag}: {e}"));
            let j = read(&out.join("joints.parquet"));
            let t = read(&out.join("tracker.parquet"));
            assert_eq!((j.height(), t.height()), (n, n), "{name} {tag}");
            let tj = i64s(&j, "t_ns");
            for k in [0, 1, 199, 200, n - 1] {
                assert_eq!(tj[k], T0 + k as i64 * 1_000_000, "{name}: stamp of {k}");
                for (i, _) in UR.iter().enumerate() {
                    let q = f64s(&j, &format!("q_{}", i + 1))[k];
                    assert!(
                        (q - (0.1 * i as f64 + 1e-4 * k as f64)).abs() < 1e-15,
                        "{name}: q_{} of {k}",
                        i + 1
                    );
                }
                let x = f64s(&t, "x_m")[k];
                assert!(
                    (x - (0.5 + 1e-5 * k as f64)).abs() < 1e-15,
                    "{name} {tag}: x of {k}"
                );
                if tag != "smr" {
                    let qz = f64s(&t, "qz")[k];
                    assert!(
                        (qz - (1e-4 * k as f64).sin()).abs() < 1e-12,
                        "{name} {tag}: qz of {k}"
                    );
                }
            }
            assert_eq!(read(&out.join("quarantine.parquet")).height(), 0, "{name} {tag}");
        }
    }
    let (ok, so, se) = poecal(&["bag", "info", s(&dir.join("ur-mocap-split"))]);
    assert!(ok, "{se}");
    assert!(
        so.contains("2 file(s)") && so.contains("/tf  tf2_msgs/msg/TFMessage  [ros2msg/cdr]  400 messages"),
        "{so}"
    );
    for (name, want) in [("ur-sqlite", "sqlite3"), ("ros1.bag", "ROS 1")] {
        let d = ur_session(
            &format!("rosbags-{name}"),
            &dir.join(name),
            "topic = \"/smr\"\nformat = \"smr1\"\n",
        );
        let e = ingest_err(&d);
        assert!(
            e.contains(name) && e.contains(want) && e.contains("convert"),
            "{e}"
        );
    }
}

#[test]
fn a_fleet_root_mixes_bag_and_csv_sessions() {
    let d = tmp("bag-fleet");
    std::fs::create_dir_all(d.join("models")).unwrap();
    std::fs::copy(
        root().join("datasets/models/pa10.toml"),
        d.join("models/pa10.toml"),
    )
    .unwrap();
    for (sub, from, files, robot) in [
        (
            "root/a",
            "datasets/pa10-sim",
            &["session.toml", "joints.csv", "tracker.csv"][..],
            "pa10-sim-01",
        ),
        (
            "root/b",
            "datasets/pa10-sim-bag",
            &["session.toml", "session.mcap"][..],
            "pa10-sim-02",
        ),
    ] {
        std::fs::create_dir_all(d.join(sub)).unwrap();
        for f in files {
            std::fs::copy(root().join(from).join(f), d.join(sub).join(f)).unwrap();
        }
        let p = d.join(sub).join("session.toml");
        let text = std::fs::read_to_string(&p)
            .unwrap()
            .replace("\"../models/pa10.toml\"", "\"../../models/pa10.toml\"")
            .replace("\"pa10-sim-01\"", &format!("\"{robot}\""));
        std::fs::write(&p, text).unwrap();
    }
    let (ok, so, se) = poecal(&[
        "run",
        "--sessions",
        s(&d.join("root")),
        "--out",
        s(&d.join("out")),
        "--rerun",
        "off",
    ]);
    assert!(ok, "{se}");
    assert!(so.contains("2 sessions: 2 ok, 0 skipped, 0 failed"), "{so}");
}
