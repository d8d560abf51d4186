//! Ingest and pose extraction measured against the simulator's hidden truth, through the
//! CLI (files) and the library (clock fit).

use crate::common::{poecal, root, s, tmp};

use poecal::ingest::{self, SessionFile, poses};
use poecal::model::Model;
use poecal::table;
use std::path::{Path, PathBuf};

struct TruthDwell {
    t_start_ns: i64,
    t_end_ns: i64,
    pos: [f64; 3],
    quat: [f64; 4],
}

fn truth_dwells(dir: &Path) -> Vec<TruthDwell> {
    let df = table::read_table(&dir.join("truth_poses.csv")).unwrap();
    let p = dir.join("truth_poses.csv");
    let i = |c: &str| table::i64_column(&df, c, &p).unwrap();
    let f = |c: &str| table::f64_column(&df, c, &p).unwrap();
    let (a, b) = (i("t_start_ns"), i("t_end_ns"));
    let (x, y, z) = (f("tracker_x_m"), f("tracker_y_m"), f("tracker_z_m"));
    let (qw, qx, qy, qz) = (f("tracker_qw"), f("tracker_qx"), f("tracker_qy"), f("tracker_qz"));
    (0..a.len())
        .map(|k| TruthDwell {
            t_start_ns: a[k],
            t_end_ns: b[k],
            pos: [x[k], y[k], z[k]],
            quat: [qw[k], qx[k], qy[k], qz[k]],
        })
        .collect()
}

fn truth_clock(dir: &Path) -> (f64, f64) {
    let t: toml::Table = std::fs::read_to_string(dir.join("truth.toml"))
        .unwrap()
        .parse()
        .unwrap();
    (
        t["clock_offset_s"].as_float().unwrap(),
        t["clock_drift"].as_float().unwrap(),
    )
}

/// The clock fit of a session through the library (ingest + estimate_clock).
fn fitted_clock(session: &Path) -> poses::ClockFit {
    let dir = session.parent().unwrap();
    let sf = SessionFile::load(session).unwrap();
    let model = Model::from_toml_file(&dir.join(&sf.model)).unwrap();
    let limits: Vec<(f64, f64)> = model.joints.iter().map(|j| (j.lower, j.upper)).collect();
    let ingest::SessionSource::Logs { joints, tracker } = sf.source().unwrap() else {
        panic!("a raw-log session")
    };
    let (j, tr, _) = ingest::ingest_session(dir, joints, tracker, &limits).unwrap();
    poses::estimate_clock(&model, &j, &tr, &sf.poses).unwrap()
}

/// Runs ingest + poses through the CLI on a session folder; returns the output folder.
fn run_cli(session: &Path, tag: &str) -> PathBuf {
    let out = tmp(tag);
    let (ok, stdout, err) = poecal(&["ingest", "--session", s(session), "--out", s(&out)]);
    assert!(ok, "{err}");
    assert!(stdout.contains("ingest"), "{stdout}");
    let (ok, stdout, err) = poecal(&["poses", "--session", s(session), "--dir", s(&out)]);
    assert!(ok, "{err}");
    assert!(stdout.contains("dwells found"), "{stdout}");
    out
}

fn quarantine_reasons(path: &Path) -> Vec<(String, i64, String)> {
    let df = table::read_table(path).unwrap();
    let src = df.column("source").unwrap().str().unwrap().clone();
    let reason = df.column("reason").unwrap().str().unwrap().clone();
    let row = df.column("row").unwrap().i64().unwrap().clone();
    (0..df.height())
        .map(|k| {
            (
                src.get(k).unwrap().to_string(),
                row.get(k).unwrap(),
                reason.get(k).unwrap().to_string(),
            )
        })
        .collect()
}

fn check_session(name: &str, pos_tol_m: f64, rot_tol_rad: f64) {
    let dir = root().join("datasets").join(name);
    let session = dir.join("session.toml");
    let out = run_cli(&session, name);
    let truth = truth_dwells(&dir);
    let poses_df = table::read_table(&out.join("poses.parquet")).unwrap();
    let p = out.join("poses.parquet");
    let ids = table::i64_column(&poses_df, "pose_id", &p).unwrap();
    let a = table::i64_column(&poses_df, "t_start_ns", &p).unwrap();
    let b = table::i64_column(&poses_df, "t_end_ns", &p).unwrap();
    let f = |c: &str| table::f64_column(&poses_df, c, &p).unwrap();
    let (x, y, z) = (f("x_m"), f("y_m"), f("z_m"));
    let (qw, qx, qy, qz) = (f("qw"), f("qx"), f("qy"), f("qz"));
    // Found dwells = poses + quarantined dwells; one per true dwell, none spurious.
    let q = quarantine_reasons(&out.join("poses_quarantine.parquet"));
    let dwell_q: Vec<i64> = q.iter().filter(|r| r.0 == "poses").map(|r| r.1).collect();
    let mut found: Vec<i64> = ids.iter().cloned().chain(dwell_q.iter().cloned()).collect();
    found.sort_unstable();
    assert_eq!(
        found,
        (0..truth.len() as i64).collect::<Vec<_>>(),
        "{name}: every true dwell found once"
    );
    for k in 0..ids.len() {
        let t = &truth[ids[k] as usize];
        assert!(
            a[k] >= t.t_start_ns && b[k] <= t.t_end_ns,
            "{name}: pose {} window outside its true dwell",
            ids[k]
        );
        let e = ((x[k] - t.pos[0]).powi(2) + (y[k] - t.pos[1]).powi(2) + (z[k] - t.pos[2]).powi(2)).sqrt();
        assert!(
            e < pos_tol_m,
            "{name}: pose {} mean is {e} m from the truth",
            ids[k]
        );
        let d = (qw[k] * t.quat[0] + qx[k] * t.quat[1] + qy[k] * t.quat[2] + qz[k] * t.quat[3])
            .abs()
            .min(1.0);
        assert!(
            2.0 * d.acos() < rot_tol_rad,
            "{name}: pose {} orientation off",
            ids[k]
        );
    }
    assert!(
        ids.len() * 10 >= truth.len() * 8,
        "{name}: too many dwells quarantined"
    );
    // Clock offset and drift through the library.
    let clock = fitted_clock(&session);
    let (offset_s, drift) = truth_clock(&dir);
    let err_ms = (clock.offset_ns * 1e-6 - offset_s * 1e3).abs();
    assert!(err_ms <= 1.0, "{name}: clock offset off by {err_ms} ms");
    assert!(
        (clock.drift - drift).abs() < 5e-6,
        "{name}: drift {} vs {drift}",
        clock.drift
    );
}

#[test]
fn tmac_session_matches_truth() {
    // Position: mean of ≥ 10 samples of ~57 µm RMS noise; orientation 0.01° per axis.
    check_session("pa10-sim", 6e-5, 3e-4);
}

#[test]
fn smr_session_matches_truth() {
    // The measured frame is the nest frame (origin P1), not the tool frame of the truth, so
    // this checks the dwells, the clock and the nest check; pose accuracy is checked on tmac.
    let dir = root().join("datasets").join("pa10-sim-smr");
    let out = run_cli(&dir.join("session.toml"), "smr");
    let truth = truth_dwells(&dir);
    let q = quarantine_reasons(&out.join("poses_quarantine.parquet"));
    let poses_df = table::read_table(&out.join("poses.parquet")).unwrap();
    let ids = table::i64_column(&poses_df, "pose_id", &out.join("poses.parquet")).unwrap();
    let mut found: Vec<i64> = ids
        .iter()
        .cloned()
        .chain(q.iter().filter(|r| r.0 == "poses").map(|r| r.1))
        .collect();
    found.sort_unstable();
    assert_eq!(found, (0..truth.len() as i64).collect::<Vec<_>>());
    let clock = fitted_clock(&dir.join("session.toml"));
    let (offset_s, _) = truth_clock(&dir);
    assert!((clock.offset_ns * 1e-6 - offset_s * 1e3).abs() <= 1.0);
    // Injected outliers on P1 deform the nest and are caught.
    let ingest_q = quarantine_reasons(&out.join("quarantine.parquet"));
    assert!(ingest_q.iter().any(|r| r.2 == "nest_shape"));
}

#[test]
fn injected_faults_land_in_quarantine_with_reasons() {
    let src = root().join("datasets").join("pa10-sim");
    let d = tmp("faults");
    let joints = std::fs::read_to_string(src.join("joints.csv")).unwrap();
    let mut lines: Vec<String> = joints.lines().map(|l| l.to_string()).collect();
    // Line numbers: header is line 1, data row r is line r + 1.
    lines[100] = "2000000000,12.5,abc".to_string(); // corrupted (short) line: row 100
    lines[200] = lines[200].replacen(',', ",xyz", 1); // unparsable value: row 200
    let dup = lines[300].clone();
    lines.insert(301, dup); // duplicate timestamp: row 301
    std::fs::write(d.join("joints.csv"), lines.join("\n") + "\n").unwrap();
    std::fs::copy(src.join("tracker.csv"), d.join("tracker.csv")).unwrap();
    let session = std::fs::read_to_string(src.join("session.toml"))
        .unwrap()
        .replace(
            "../models/pa10.toml",
            s(&root().join("datasets/models/pa10.toml")),
        );
    std::fs::write(d.join("session.toml"), session).unwrap();
    let out = run_cli(&d.join("session.toml"), "faults-out");
    let q = quarantine_reasons(&out.join("quarantine.parquet"));
    let has = |src: &str, row: i64, reason: &str| q.iter().any(|r| r.0 == src && r.1 == row && r.2 == reason);
    assert!(has("joints.csv", 100, "field_count"), "{q:?}");
    assert!(has("joints.csv", 200, "unparsable"));
    assert!(has("joints.csv", 301, "time_duplicate"));
    assert!(
        q.iter().filter(|r| r.2 == "tracker_status").count() > 100,
        "beam breaks"
    );
    let pq = quarantine_reasons(&out.join("poses_quarantine.parquet"));
    assert!(pq.iter().any(|r| r.2 == "dwell_dropout"));
    assert!(pq.iter().any(|r| r.2 == "tracker_outlier"));
    // Every injected outlier inside a kept dwell window is caught: none survives in a pose
    // (checked by the position tolerance of tmac_session_matches_truth).
}

#[test]
fn unusable_input_is_a_clear_error() {
    let d = tmp("unusable");
    std::fs::write(d.join("joints.csv"), "t_ns,q1_deg\n0,1\n").unwrap();
    std::fs::write(d.join("tracker.csv"), "time_s,X_mm\n").unwrap();
    let session = std::fs::read_to_string(root().join("datasets/pa10-sim/session.toml"))
        .unwrap()
        .replace(
            "../models/pa10.toml",
            s(&root().join("datasets/models/pa10.toml")),
        );
    std::fs::write(d.join("session.toml"), session).unwrap();
    let (ok, _, err) = poecal(&[
        "ingest",
        "--session",
        s(&d.join("session.toml")),
        "--out",
        s(&d.join("out")),
    ]);
    assert!(!ok);
    assert!(
        err.contains("joints.csv") && err.contains("missing column 'q2_deg'"),
        "{err}"
    );
    assert!(!d.join("out/joints.parquet").exists());
}
