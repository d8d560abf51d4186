//! Stage `ingest`: validated import of a controller joint log and a laser-tracker log into
//! SI tables sorted by time, with every rejected row kept in a quarantine table.
//!
//! Inputs are described by a [`LogsConfig`] (the `[joints]` and `[tracker]` sections of a
//! session's `session.toml`): file, column mapping and input units (mm or m, deg or rad,
//! quaternion order, timestamp unit). CSV is read line by line here (so that a malformed
//! line is quarantined with its raw text instead of aborting the read); Parquet through
//! polars. Tracker formats: 6D T-Mac pose, three SMR positions (a nest frame is built:
//! origin at P1, x towards P2, P3 in the xy-plane; inter-point distances are checked; the
//! three points are kept too, for the point measurement kinds), a single SMR position, or
//! motion-capture markers (k points, each possibly missing in a sample). This module
//! computes; the command layer writes the tables.

pub mod bag;
mod bag_section;
mod cells;
mod check;
mod config;
mod joints;
mod pattern;
pub mod poses;
mod session;
pub mod sockets;
mod source;
pub mod table_session;
mod tracker;
mod units;

pub use check::{MAX_SPAN_NS, check_logs, load_model};
pub use config::{JointLogConfig, Sensor, SessionFile, SessionSource, Stamp, TrackerLogConfig};
pub use joints::ingest_joints;
pub use session::{OpenError, Session};
pub use source::MAX_LINE_BYTES;
pub use tracker::ingest_tracker;
pub use units::{AngleUnit, LengthUnit, QuatOrder, TimeUnit};
pub mod dwell;

use nalgebra::Vector3;
use std::path::Path;

/// Errors that make a log unusable (row-level problems go to quarantine instead).
#[derive(Debug, thiserror::Error)]
pub enum IngestError {
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    #[error(
        "{path}: missing column '{column}' (found: {found}); fix the column mapping in the session config"
    )]
    MissingColumn {
        path: String,
        column: String,
        found: String,
    },
    #[error("{path}: {message}")]
    Unusable { path: String, message: String },
    #[error("invalid log config: {0}")]
    Config(String),
}

/// One quarantined row or sample.
#[derive(Clone, Debug, PartialEq)]
pub struct QuarantineRow {
    pub source: String,
    /// 1-based data row (line number minus the header); 0 for a whole-dwell record.
    pub row: i64,
    pub column: String,
    pub reason: &'static str,
    pub raw: String,
}

/// Ingested joint log: SI, sorted by time, strictly increasing timestamps.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Joints {
    pub t_ns: Vec<i64>,
    /// 1-based data row of each sample in the source file.
    pub source_row: Vec<i64>,
    /// `q[j][k]`: joint j (0-based) at sample k (rad).
    pub q: Vec<Vec<f64>>,
}

/// Ingested tracker log: tracker clock, tracker frame, SI.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tracker {
    pub t_ns: Vec<i64>,
    /// 1-based data row of each sample in the source file.
    pub source_row: Vec<i64>,
    pub pos_m: Vec<Vector3<f64>>,
    /// Unit quaternion (w, x, y, z); None for position-only formats.
    pub quat_wxyz: Option<Vec<[f64; 4]>>,
    /// Samples flagged invalid by the tracker (kept with their times so that a dwell can
    /// tell it had a beam break): times (ns) and source rows.
    pub invalid_t_ns: Vec<i64>,
    pub invalid_source_row: Vec<i64>,
    /// The individual points of a point tracker (smr1, smr3, markers), one entry per point
    /// seen; None for a T-Mac.
    pub points: Option<TrackerPoints>,
}

/// Point samples of a point tracker, long format (one entry per point seen in a sample).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrackerPoints {
    pub t_ns: Vec<i64>,
    /// Marker number, 1-based (the order of the columns in the session file).
    pub marker: Vec<i64>,
    pub pos_m: Vec<Vector3<f64>>,
    pub source_row: Vec<i64>,
}

impl TrackerPoints {
    fn push(&mut self, t_ns: i64, marker: i64, pos_m: Vector3<f64>, row: i64) {
        self.t_ns.push(t_ns);
        self.marker.push(marker);
        self.pos_m.push(pos_m);
        self.source_row.push(row);
    }
}

/// Imports both logs of a session. The two are independent, so they are parsed on two
/// threads; quarantine rows are merged in a fixed order (joint log first), so the result does
/// not depend on scheduling.
pub fn ingest_session(
    dir: &Path,
    joints_cfg: &JointLogConfig,
    tracker_cfg: &TrackerLogConfig,
    limits: &[(f64, f64)],
) -> Result<(Joints, Tracker, Vec<QuarantineRow>), IngestError> {
    // Both sections on one bag: one pass over it feeds both readers.
    let (mut jf, mut tf) = (None, None);
    if let (Some(js), Some(ts)) = (
        bag_section::joint_spec(joints_cfg),
        bag_section::tracker_spec(tracker_cfg),
    ) && joints_cfg.path == tracker_cfg.path
        && js.topic != ts.topic
        && let Some(mut feeds) = bag::rows::shared_feeds(&dir.join(&joints_cfg.path), &[js.topic, ts.topic])
    {
        tf = feeds.pop();
        jf = feeds.pop();
    }
    let (jr, tr) = std::thread::scope(|s| {
        let j = s.spawn(|| {
            let mut q = Vec::new();
            joints::ingest_joints_fed(dir, joints_cfg, limits, &mut q, jf).map(|j| (j, q))
        });
        let t = s.spawn(|| {
            let mut q = Vec::new();
            tracker::ingest_tracker_fed(dir, tracker_cfg, &mut q, tf).map(|t| (t, q))
        });
        (j.join(), t.join())
    });
    let panicked = |what: &str| IngestError::Unusable {
        path: dir.display().to_string(),
        message: format!("the {what} reader panicked"),
    };
    let (joints, mut q) = jr.map_err(|_| panicked("joint-log"))??;
    let (tracker, qt) = tr.map_err(|_| panicked("tracker-log"))??;
    q.extend(qt);
    for w in check::after_ingest(dir, joints_cfg, tracker_cfg, &joints, &tracker)? {
        tracing::warn!("{w}");
    }
    Ok((joints, tracker, q))
}

/// Quarantine counts by reason, e.g. `tracker_status 560, field_count 1` (or `none`).
pub fn count_reasons(q: &[QuarantineRow]) -> String {
    let mut m: std::collections::BTreeMap<&str, usize> = std::collections::BTreeMap::new();
    for r in q {
        *m.entry(r.reason).or_default() += 1;
    }
    if m.is_empty() {
        return "none".into();
    }
    m.iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(tag: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("poecal-ingest-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn joint_cfg() -> JointLogConfig {
        JointLogConfig {
            path: "j.csv".into(),
            time_column: "t_ns".into(),
            time_unit: TimeUnit::Ns,
            columns: vec!["a".into(), "b".into()],
            angle_unit: AngleUnit::Deg,
            topic: None,
            msg_type: None,
            stamp: None,
            drop_repeats: false,
        }
    }

    #[test]
    fn drop_repeats_keeps_each_reading_once_at_its_first_time() {
        let d = tmp("joints-repeats");
        // Readings republished at 10 ns (a bad row among them), and one the arm returns to.
        std::fs::write(
            d.join("j.csv"),
            "t_ns,a,b\n0,1.0,2.0\n10,1.0,2.0\n20,1.0,2.0\n30,1.5,2.0\n40,x,2.0\n50,1.5,2.0\n60,1.0,2.0\n70,1.0,2.0\n",
        )
        .unwrap();
        let lim = [(-3.0, 3.0), (-3.0, 3.0)];
        let mut cfg = joint_cfg();
        let mut q = Vec::new();
        let every = ingest_joints(&d, &cfg, &lim, &mut q).unwrap();
        assert_eq!(
            every.t_ns,
            vec![0, 10, 20, 30, 50, 60, 70],
            "off by default: every row a sample"
        );
        cfg.drop_repeats = true;
        let mut q2 = Vec::new();
        let once = ingest_joints(&d, &cfg, &lim, &mut q2).unwrap();
        assert_eq!(once.t_ns, vec![0, 30, 60]);
        assert_eq!(once.source_row, vec![1, 4, 7]);
        assert_eq!(once.q[0], [1.0, 1.5, 1.0].map(|x: f64| x.to_radians()));
        // Bad rows are quarantined whatever the setting, and repeats are not bad rows.
        assert_eq!(
            q.iter().map(|r| (r.row, r.reason)).collect::<Vec<_>>(),
            vec![(5, "unparsable")]
        );
        assert_eq!(q2.len(), 1);
    }

    #[test]
    fn bad_joint_rows_are_quarantined_with_reasons() {
        let d = tmp("joints");
        std::fs::write(
            d.join("j.csv"),
            "t_ns,a,b\n0,1.0,2.0\n10,1.0\n20,x,2.0\n30,NaN,1\n40,,1\n40,1,1\n40,2,2\n35,1,1\n50,500,1\n60,1,1\n",
        )
        .unwrap();
        let mut q = Vec::new();
        let lim = [(-3.0, 3.0), (-3.0, 3.0)];
        let j = ingest_joints(&d, &joint_cfg(), &lim, &mut q).unwrap();
        assert_eq!(j.t_ns, vec![0, 40, 60]);
        assert!((j.q[1][0] - 2f64.to_radians()).abs() < 1e-15);
        let reasons: Vec<(i64, &str)> = q.iter().map(|r| (r.row, r.reason)).collect();
        assert_eq!(
            reasons,
            vec![
                (2, "field_count"),
                (3, "unparsable"),
                (4, "non_finite"),
                (5, "missing_value"),
                (7, "time_duplicate"),
                (8, "time_not_monotonic"),
                (9, "joint_limit")
            ]
        );
        assert_eq!(q[1].column, "a");
        assert_eq!(q[1].raw, "20,x,2.0");
        // Declared rad but values look like degrees.
        let mut cfg = joint_cfg();
        cfg.angle_unit = AngleUnit::Rad;
        std::fs::write(d.join("j.csv"), "t_ns,a,b\n0,0.1,0.2\n1,45.0,0.2\n2,0.1,0.2\n").unwrap();
        let mut q = Vec::new();
        let lim = [(-100.0, 100.0), (-100.0, 100.0)];
        ingest_joints(&d, &cfg, &lim, &mut q).unwrap();
        assert_eq!(q[0].reason, "wrong_unit");
        // Missing column: an error naming the file and column.
        let mut cfg = joint_cfg();
        cfg.columns[1] = "c".into();
        let err = ingest_joints(&d, &cfg, &lim, &mut Vec::new())
            .unwrap_err()
            .to_string();
        assert!(err.contains("j.csv") && err.contains("'c'"), "{err}");
    }

    #[test]
    fn markers_may_be_missing_but_not_half_missing() {
        let d = tmp("markers");
        let text = "t,a1,a2,a3,b1,b2,b3,s\n\
            0,0,0,0,100,0,0,0\n\
            1,1,0,0,,,,0\n\
            2,,,,,,,0\n\
            3,3,0,0,10,,0,0\n\
            4,4,0,0,104,0,0,1\n\
            5,5,0,0,105,0,0,0\n";
        std::fs::write(d.join("m.csv"), text).unwrap();
        let cfg = TrackerLogConfig {
            path: "m.csv".into(),
            format: Sensor::Markers,
            time_column: "t".into(),
            time_unit: TimeUnit::S,
            length_unit: LengthUnit::Mm,
            position: vec![],
            quaternion: vec![],
            quaternion_order: QuatOrder::Wxyz,
            markers: vec![
                vec!["a1".into(), "a2".into(), "a3".into()],
                vec!["b1".into(), "b2".into(), "b3".into()],
            ],
            points: vec![],
            status_column: Some("s".into()),
            ok_status: vec![0],
            nest_tolerance_m: 5e-4,
            topic: None,
            msg_type: None,
            frame_id: None,
            child_frame_id: None,
            stamp: None,
        };
        let mut q = Vec::new();
        let t = ingest_tracker(&d, &cfg, &mut q).unwrap();
        let reasons: Vec<(i64, &str)> = q.iter().map(|r| (r.row, r.reason)).collect();
        // Row checks come first, then those of the format.
        assert_eq!(
            reasons,
            vec![
                (4, "missing_value"),
                (5, "tracker_status"),
                (3, "markers_missing")
            ]
        );
        // Complete samples give the centroid; every marker seen is a point.
        assert_eq!(t.t_ns, vec![0, 5_000_000_000]);
        assert!((t.pos_m[0].x - 0.05).abs() < 1e-15);
        let p = t.points.unwrap();
        assert_eq!(p.marker, vec![1, 2, 1, 1, 2]);
        assert_eq!(p.source_row, vec![1, 1, 2, 6, 6]);
        assert_eq!(
            t.invalid_source_row,
            vec![4, 5],
            "a half-missing marker is a bad sample"
        );
    }

    #[test]
    fn nest_frame_is_right_handed_and_checks_shape() {
        let f = crate::geometry::frame_of_three_points(
            &Vector3::zeros(),
            &Vector3::new(2.0, 0.0, 0.0),
            &Vector3::new(0.5, 1.0, 0.0),
        )
        .unwrap();
        assert!((f.rot - nalgebra::Matrix3::identity()).abs().max() < 1e-15);
        assert!(
            crate::geometry::frame_of_three_points(
                &Vector3::zeros(),
                &Vector3::new(1.0, 0.0, 0.0),
                &Vector3::new(2.0, 0.0, 0.0)
            )
            .is_none()
        );
        let d = tmp("smr");
        let mut text = String::from("t,p1x,p1y,p1z,p2x,p2y,p2z,p3x,p3y,p3z\n");
        for k in 0..10 {
            let bent = if k == 4 { 3.0 } else { 0.0 };
            text.push_str(&format!("{k},0,0,0,100,0,0,0,{},0\n", 100.0 + bent));
        }
        std::fs::write(d.join("t.csv"), text).unwrap();
        let cfg = TrackerLogConfig {
            path: "t.csv".into(),
            format: Sensor::Smr3,
            time_column: "t".into(),
            time_unit: TimeUnit::S,
            length_unit: LengthUnit::Mm,
            position: vec![],
            quaternion: vec![],
            quaternion_order: QuatOrder::Wxyz,
            markers: vec![],
            points: vec![
                vec!["p1x".into(), "p1y".into(), "p1z".into()],
                vec!["p2x".into(), "p2y".into(), "p2z".into()],
                vec!["p3x".into(), "p3y".into(), "p3z".into()],
            ],
            status_column: None,
            ok_status: vec![],
            nest_tolerance_m: 5e-4,
            topic: None,
            msg_type: None,
            frame_id: None,
            child_frame_id: None,
            stamp: None,
        };
        let mut q = Vec::new();
        let t = ingest_tracker(&d, &cfg, &mut q).unwrap();
        assert_eq!(t.t_ns.len(), 9);
        assert_eq!(
            t.points.as_ref().map(|p| p.t_ns.len()),
            Some(27),
            "three points per accepted nest sample"
        );
        assert_eq!(q.len(), 1);
        assert_eq!((q[0].row, q[0].reason), (5, "nest_shape"));
    }

    #[test]
    fn a_bags_runs_pass_the_checks_its_rows_pass_one_by_one() {
        // Every check after parsing, on a bag of several chunks: a NaN joint, degrees in
        // a rad log, a joint limit, a repeat, a repeated and a backward time; a beam break
        // (NaN pose), a quaternion off its norm, a repeated time.
        let d = tmp("bag-runs");
        let n = 12_000usize;
        let times: Vec<i64> = (0..n as i64).map(|k| 1_000_000_000 + k * 1_000_000).collect();
        let mut j = Joints {
            t_ns: times.clone(),
            source_row: Vec::new(),
            q: vec![
                (0..n).map(|k| k as f64 * 1e-4).collect(),
                (0..n).map(|k| -(k as f64) * 1e-4).collect(),
            ],
        };
        j.q[0][100] = f64::NAN;
        j.q[1][1200] = 500.0;
        j.q[1][2300] = -2.9;
        j.q[0][2601] = j.q[0][2600];
        j.q[1][2601] = j.q[1][2600];
        j.t_ns[3400] = j.t_ns[3399];
        j.t_ns[3700] = 0;
        let mut t = Tracker {
            t_ns: times.iter().map(|t| t + 300_000).collect(),
            pos_m: (0..n).map(|k| Vector3::new(1.0, k as f64 * 1e-5, 0.5)).collect(),
            quat_wxyz: Some(vec![[1.0, 0.0, 0.0, 0.0]; n]),
            ..Tracker::default()
        };
        t.t_ns[3001] = t.t_ns[3000];
        if let Some(q) = t.quat_wxyz.as_mut() {
            q[1500] = [2.0, 0.0, 0.0, 0.0];
        }
        t.invalid_t_ns = vec![t.t_ns[800] + 100_000];
        let layout = bag::write::BagLayout {
            joint_topic: "/joint_states".into(),
            joint_names: vec!["a".into(), "b".into()],
            extra_joints: vec![("grip".into(), 0.01)],
            tracker_topic: "/tmac/pose".into(),
            tracker_frame: "tracker".into(),
            compression: "zstd".into(),
            joint_period_ns: None,
            message_indexes: true,
        };
        bag::write::write_session_bag(&d.join("s.mcap"), &layout, &j, &t).unwrap();
        let toml = bag::write::session_toml("r", "m.toml", "2026-12-21", "s.mcap", &layout, false);
        let toml = toml.replace(
            "angle_unit = \"rad\"",
            "angle_unit = \"rad\"\ndrop_repeats = true",
        );
        let file: SessionFile = toml::from_str(&toml).unwrap();
        let (jc, tc) = (file.joints.unwrap(), file.tracker.unwrap());
        let lim = [(-2.5, 2.5), (-2.5, 2.5)];
        let read = |row_by_row: bool| {
            let mut q = Vec::new();
            let jo = joints::read_joints(&d, &jc, &lim, &mut q, None, row_by_row).unwrap();
            let tr = tracker::read_tracker(&d, &tc, &mut q, None, row_by_row).unwrap();
            (jo, tr, q)
        };
        let (runs, one_by_one) = (read(false), read(true));
        assert_eq!(runs.0, one_by_one.0);
        assert_eq!(runs.1, one_by_one.1);
        assert_eq!(runs.2, one_by_one.2);
        let reasons: Vec<(&str, i64, &str)> = runs
            .2
            .iter()
            .map(|r| (r.source.as_str(), r.row, r.reason))
            .collect();
        let (js, ts) = (jc.source_name(), tc.source_name());
        assert_eq!(
            reasons,
            [
                (js.as_str(), 101, "non_finite"),
                (&js, 1201, "wrong_unit"),
                (&js, 2301, "joint_limit"),
                (&js, 3401, "time_duplicate"),
                (&js, 3701, "time_not_monotonic"),
                // (The beam break is message 802: those after it are one further on.)
                (&ts, 802, "non_finite"),
                (&ts, 3003, "time_duplicate"),
                (&ts, 1502, "quaternion_norm"),
            ]
        );
        assert_eq!(runs.0.t_ns.len(), n - 6, "the repeat dropped too");
        assert_eq!(runs.1.invalid_t_ns, t.invalid_t_ns);
        let _ = std::fs::remove_dir_all(&d);
    }
}
