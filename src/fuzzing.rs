//! Entry points that read untrusted bytes the way the commands do, for the fuzz targets in
//! `fuzz/` (`cargo fuzz`) and the seeded mutation test of the suite (`tests/it/fuzz_readers.rs`).
//!
//! Each takes the bytes of one input file, runs the reader poecal uses for it, and returns
//! the outcome: `Ok` with a short summary, or `Err` with the error message a user would see.
//! Any outcome is fine except a panic, a hang or unbounded memory; the functions also check
//! the invariants an error-free read must keep and **panic** when one is broken (so that a
//! fuzzer reports it): every data row of a log is either kept or quarantined, every error
//! names its file.
//!
//! File-based readers get their bytes through a file in `scratch` (a folder the caller owns;
//! a tmpfs keeps it fast), so that the path the commands take is the one tested.

use crate::ingest::{self, AngleUnit, JointLogConfig, QuatOrder, Sensor, TimeUnit, TrackerLogConfig};
use crate::model::Model;
use std::path::Path;

/// Joint columns of the fuzzed joint log (a 7-joint arm, degrees).
const JOINTS: [&str; 7] = ["q1", "q2", "q3", "q4", "q5", "q6", "q7"];

fn write(scratch: &Path, name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let p = scratch.join(name);
    if let Err(e) = std::fs::write(&p, bytes) {
        panic!("fuzz scratch {}: {e}", p.display());
    }
    p
}

/// Panics unless `message` names `file`.
fn names(message: String, file: &str) -> String {
    assert!(message.contains(file), "error does not name {file}: {message}");
    message
}

/// Rows the log reader must account for: lines after the header that are not blank
/// (a line that is not UTF-8 or too long counts: it is quarantined).
fn data_lines(bytes: &[u8]) -> usize {
    let body = bytes.strip_prefix(crate::textfile::UTF8_BOM).unwrap_or(bytes);
    body.split(|&b| b == b'\n')
        .skip(1)
        .filter(|l| match std::str::from_utf8(l) {
            Ok(s) => !s.trim().is_empty(),
            Err(_) => true,
        })
        .count()
}

fn check_accounting(bytes: &[u8], kept: usize, q: &[ingest::QuarantineRow], src: &str) {
    let quarantined = q.iter().filter(|r| r.source == src).count();
    let read = data_lines(bytes);
    assert_eq!(
        kept + quarantined,
        read,
        "{src}: {read} data rows read but {kept} kept + {quarantined} quarantined"
    );
}

/// A controller joint log (CSV): `t_ns,q1,…,q7` in degrees, limits ±180°.
pub fn joint_log(bytes: &[u8], scratch: &Path) -> Result<String, String> {
    write(scratch, "joints.csv", bytes);
    let cfg = JointLogConfig {
        path: "joints.csv".into(),
        time_column: "t_ns".into(),
        time_unit: TimeUnit::Ns,
        columns: JOINTS.iter().map(|s| s.to_string()).collect(),
        angle_unit: AngleUnit::Deg,
        topic: None,
        msg_type: None,
        stamp: None,
        drop_repeats: false,
    };
    let limits = vec![(-std::f64::consts::PI, std::f64::consts::PI); JOINTS.len()];
    let mut q = Vec::new();
    match ingest::ingest_joints(scratch, &cfg, &limits, &mut q) {
        Ok(j) => {
            check_accounting(bytes, j.t_ns.len(), &q, "joints.csv");
            assert!(
                j.t_ns.windows(2).all(|w| w[0] < w[1]),
                "joint times not increasing"
            );
            assert!(
                j.q.iter().flatten().all(|v| v.is_finite()),
                "non-finite joint angle kept"
            );
            Ok(format!("{} samples, {} quarantined", j.t_ns.len(), q.len()))
        }
        Err(e) => Err(names(e.to_string(), "joints.csv")),
    }
}

/// A laser-tracker log (CSV), T-Mac format: `time_s,X,Y,Z,Q0..Q3,status` (mm, s, wxyz).
pub fn tracker_log(bytes: &[u8], scratch: &Path) -> Result<String, String> {
    write(scratch, "tracker.csv", bytes);
    let cols = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let cfg = TrackerLogConfig {
        path: "tracker.csv".into(),
        format: Sensor::Tmac,
        time_column: "time_s".into(),
        time_unit: TimeUnit::S,
        length_unit: ingest::LengthUnit::Mm,
        position: cols(&["X", "Y", "Z"]),
        quaternion: cols(&["Q0", "Q1", "Q2", "Q3"]),
        quaternion_order: QuatOrder::Wxyz,
        points: vec![],
        markers: vec![],
        status_column: Some("status".into()),
        ok_status: vec![0],
        nest_tolerance_m: 5e-4,
        topic: None,
        msg_type: None,
        frame_id: None,
        child_frame_id: None,
        stamp: None,
    };
    let mut q = Vec::new();
    match ingest::ingest_tracker(scratch, &cfg, &mut q) {
        Ok(t) => {
            check_accounting(bytes, t.t_ns.len(), &q, "tracker.csv");
            assert!(
                t.pos_m.iter().all(|p| p.iter().all(|x| x.is_finite())),
                "non-finite position kept"
            );
            Ok(format!("{} samples, {} quarantined", t.t_ns.len(), q.len()))
        }
        Err(e) => Err(names(e.to_string(), "tracker.csv")),
    }
}

/// A session file (`session.toml`): parsed and checked.
pub fn session_file(bytes: &[u8], scratch: &Path) -> Result<String, String> {
    let p = write(scratch, "session.toml", bytes);
    match ingest::SessionFile::load(&p) {
        Ok(s) => Ok(format!("session of {}", s.robot)),
        Err(e) => Err(names(e.to_string(), "session.toml")),
    }
}

/// A model file (TOML); a model that loads must give a finite forward kinematics at zero.
pub fn model_file(bytes: &[u8], scratch: &Path) -> Result<String, String> {
    let p = write(scratch, "model.toml", bytes);
    match Model::from_toml_file(&p) {
        Ok(m) => {
            let q: Vec<f64> = m.joints.iter().map(|j| 0f64.clamp(j.lower, j.upper)).collect();
            let end = m.fk_unchecked(&q).end;
            assert!(
                end.trans.iter().all(|x| x.is_finite()),
                "model loads but FK is not finite"
            );
            Ok(format!("model with {} joints", m.n_joints()))
        }
        Err(e) => Err(names(e.to_string(), "model.toml")),
    }
}

/// A pipeline file: parsed, expanded and checked (nothing runs).
pub fn pipeline_file(bytes: &[u8], scratch: &Path) -> Result<String, String> {
    let p = write(scratch, "pipeline.toml", bytes);
    match crate::pipeline::load(&p, &[]) {
        Ok((_, instances)) => Ok(format!("{} stage instances", instances.len())),
        Err(e) => Err(names(e.to_string(), "pipeline.toml")),
    }
}

/// A URDF: parsed; when it has links, the chain from its first link to each of its last
/// two is imported.
pub fn urdf(bytes: &[u8]) -> Result<String, String> {
    let text = crate::textfile::decode(bytes, "URDF file").map_err(|m| format!("robot.urdf: {m}"))?;
    let robot =
        crate::robot::urdf::parse(text, "robot.urdf").map_err(|e| names(e.to_string(), "robot.urdf"))?;
    let mut imported = 0;
    if let Some(base) = robot.links.first() {
        for tip in robot.links.iter().rev().take(2) {
            let spec = crate::robot::urdf::ImportSpec {
                base,
                tip,
                tool: None,
                source_path: "robot.urdf".into(),
            };
            match crate::robot::urdf::import(text, "robot.urdf", &spec) {
                Ok(m) => {
                    let q = vec![0.0; m.n_joints()];
                    let _ = m.fk_unchecked(&q);
                    imported += 1;
                }
                Err(e) => {
                    names(e.to_string(), "robot.urdf");
                }
            }
        }
    }
    Ok(format!("{} links, {imported} chains imported", robot.links.len()))
}

/// A pose table (`measured_poses`: pose_id, q_1..q_7, x_m.., qw..) as CSV or Parquet
/// (`ext`), read and decoded as `poecal calibrate --poses` does.
pub fn pose_table(bytes: &[u8], ext: &str, scratch: &Path) -> Result<String, String> {
    let name = format!("poses.{ext}");
    let p = write(scratch, &name, bytes);
    let df = crate::table::read_user_table(&p).map_err(|e| names(e.to_string(), &name))?;
    let m = crate::table::codec::decode_measurements(&df, 7, &p).map_err(|e| names(e.to_string(), &name))?;
    assert!(
        m.iter()
            .all(|m| m.q.iter().all(|v| v.is_finite()) && m.t_meas.trans.iter().all(|v| v.is_finite())),
        "non-finite pose decoded"
    );
    Ok(format!("{} poses", m.len()))
}
