//! Sessions given as a table of measurements (`[measurements]` in session.toml) run through
//! the same pipelines as raw-log sessions; bad tables are clear errors or quarantined rows;
//! a fleet can mix robots of different models.

use crate::common::{poecal, root, s, tmp};

use poecal::table::{self, codec};
use std::path::Path;

#[test]
fn a_measurement_table_session_calibrates_through_the_pipeline() {
    let out = tmp("table");
    let (ok, o, e) = poecal(&[
        "run",
        "pipelines/ur10.toml",
        "--session",
        "datasets/ur10e-table/session.toml",
        "--out",
        s(&out),
        "--rerun",
        "off",
    ]);
    assert!(ok, "{e}");
    // Two rows of the table are damaged on purpose: quarantined with their row and reason.
    let q = table::read_table(&out.join("quarantine.parquet")).unwrap();
    let p = Path::new("q");
    let reasons = table::str_column(&q, "reason", p).unwrap();
    let rows = table::i64_column(&q, "row", p).unwrap();
    assert_eq!(reasons, ["non_finite", "joint_limit"], "{q}");
    assert_eq!(rows, [7, 23]);
    assert_eq!(
        table::str_column(&q, "column", p).unwrap(),
        ["elbow_joint", "wrist_1_joint"]
    );
    // 55 rows = 53 poses + 2 quarantined.
    let poses = table::read_table(&out.join("poses.parquet")).unwrap();
    assert_eq!(poses.height() + q.height(), 55);
    let v = table::read_table(&out.join("verification_summary.parquet")).unwrap();
    let vs = codec::VerificationSummary::decode(&v, p).unwrap();
    let (before, after) = (
        vs.get("verification", "nominal").unwrap(),
        vs.get("verification", "calibrated").unwrap(),
    );
    assert!(before.mean_pos_m > 5e-4 && after.mean_pos_m < 1e-4, "{o}");
    assert!(o.contains("poses: 53 found"), "{o}");
    // A rerun skips everything; touching the table reruns from ingest.
    let (ok, o, _) = poecal(&[
        "run",
        "pipelines/ur10.toml",
        "--session",
        "datasets/ur10e-table/session.toml",
        "--out",
        s(&out),
        "--rerun",
        "off",
    ]);
    assert!(ok && o.contains("0 ran"), "{o}");
}

#[test]
fn bad_measurement_tables_are_clear_errors() {
    let d = tmp("table-bad");
    let src = root().join("datasets/ur10e-table");
    std::fs::copy(src.join("poses.csv"), d.join("poses.csv")).unwrap();
    let good = std::fs::read_to_string(src.join("session.toml"))
        .unwrap()
        .replace(
            "../models/ur10e.toml",
            s(&root().join("datasets/models/ur10e.toml")),
        );
    let cases = [
        (good.replace("[measurements.orientation]", "[measurements.x]"), "unknown field `x`"),
        (
            good.replace("[measurements.orientation]\nformat = \"rpy\"\ncolumns = [\"roll_deg\", \"pitch_deg\", \"yaw_deg\"]\nunit = \"deg\"\nconvention = \"extrinsic_xyz\"   # R = Rz(yaw) Ry(pitch) Rx(roll)\n", ""),
            "kind = \"pose\" needs an [measurements.orientation]",
        ),
        (good.replace("\"x_mm\", \"y_mm\"", "\"x_mm\", \"why_mm\""), "missing column 'why_mm'"),
        (good.replace("\"elbow_joint\", ", ""), "joints lists 5 columns but the model ur10e-nominal has 6 joints"),
        (
            format!("{good}\n[joints]\npath = \"j.csv\"\ntime_column = \"t\"\ntime_unit = \"s\"\ncolumns = []\nangle_unit = \"deg\"\n"),
            "either raw logs",
        ),
        (good.replace("convention = \"extrinsic_xyz\"", "convention = \"xyz\""), "unknown variant `xyz`"),
    ];
    for (i, (text, expect)) in cases.iter().enumerate() {
        let sp = d.join(format!("s{i}.toml"));
        std::fs::write(&sp, text).unwrap();
        let out = d.join(format!("out{i}"));
        let (ok, _, e) = poecal(&[
            "run",
            "pipelines/ur10.toml",
            "--session",
            s(&sp),
            "--out",
            s(&out),
            "--rerun",
            "off",
        ]);
        assert!(!ok, "case {i} should fail");
        assert!(e.contains(expect), "case {i}: {e}");
        assert!(
            e.contains(&format!("s{i}.toml")) || e.contains("poses.csv"),
            "case {i} names the file: {e}"
        );
    }
}

#[test]
fn a_fleet_mixes_robots_of_different_models() {
    let d = tmp("mixed");
    let roots = [
        (
            "robot=pa10-01/date=2026-12-01/session=a",
            root().join("datasets/fleet/robot=pa10-01/date=2026-12-01/session=a"),
            "../../../../models/pa10.toml",
            "pa10.toml",
        ),
        (
            "robot=ur10e-01/date=2026-12-16/session=a",
            root().join("datasets/ur10e-sim"),
            "../models/ur10e.toml",
            "ur10e.toml",
        ),
        (
            "robot=ur10e-02/date=2026-12-16/session=a",
            root().join("datasets/ur10e-table"),
            "../models/ur10e.toml",
            "ur10e.toml",
        ),
    ];
    for (rel, src, model_ref, model) in roots {
        let to = d.join("sessions").join(rel);
        std::fs::create_dir_all(&to).unwrap();
        for e in std::fs::read_dir(&src).unwrap().flatten() {
            if e.path().is_file() {
                std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
            }
        }
        let p = to.join("session.toml");
        let text = std::fs::read_to_string(&p)
            .unwrap()
            .replace(model_ref, s(&root().join("datasets/models").join(model)));
        std::fs::write(&p, text).unwrap();
    }
    let out = d.join("out");
    let (ok, o, e) = poecal(&[
        "run",
        "pipelines/nightly.toml",
        "--sessions",
        s(&d.join("sessions")),
        "--out",
        s(&out),
        "-q",
    ]);
    assert!(ok, "{o}{e}");
    assert!(o.contains("3 sessions: 3 ok"), "{o}");
    // The partitioned tables of 7- and 6-joint robots read back as one, by column name.
    let mp = poecal::fleet::read_dataset(&out, "measured_poses").unwrap();
    let q7 = mp.column("q_7").unwrap();
    assert!(
        q7.null_count() > 0 && q7.null_count() < mp.height(),
        "q_7 is null for the UR10e rows only"
    );
    let drift = poecal::fleet::queries::verification_drift(&out).unwrap();
    assert_eq!(drift.height(), 3);
}

/// A point-kind measurement table (one marker position per row) runs through the point
/// pipeline: ingest leaves an empty `tracker_points`, poses writes one point per row (marker
/// 1, tracker frame), and the calibration beats the nominal model on the held-out poses.
#[test]
fn a_point_table_session_runs_the_point_pipeline() {
    for (set, rows) in [("mobile-lab", 34), ("humanoid-lab", 61)] {
        let out = tmp(&format!("table-points-{set}"));
        let session = format!("datasets/{set}/session.toml");
        let (ok, o, e) = poecal(&[
            "run",
            "pipelines/points.toml",
            "--session",
            &session,
            "--out",
            s(&out),
            "--rerun",
            "off",
        ]);
        assert!(ok, "{set}: {e}");
        let p = Path::new("t");
        let tp = table::read_table(&out.join("tracker_points.parquet")).unwrap();
        assert_eq!(tp.height(), 0, "{set}: {tp}");
        let points = table::read_table(&out.join("points.parquet")).unwrap();
        assert_eq!(points.height(), rows, "{set}");
        assert!(
            table::i64_column(&points, "marker", p)
                .unwrap()
                .iter()
                .all(|&m| m == 1)
        );
        assert!(
            table::str_column(&points, "frame", p)
                .unwrap()
                .iter()
                .all(|f| f == "tracker")
        );
        // The points are the poses' positions (the table's rows, mm → m).
        let poses = table::read_table(&out.join("poses.parquet")).unwrap();
        assert_eq!(
            table::i64_column(&points, "pose_id", p).unwrap(),
            table::i64_column(&poses, "pose_id", p).unwrap(),
            "{set}"
        );
        for c in ["x_m", "y_m", "z_m", "q_1"] {
            assert_eq!(
                table::f64_column(&points, c, p).unwrap(),
                table::f64_column(&poses, c, p).unwrap(),
                "{set}: {c}"
            );
        }
        let v = table::read_table(&out.join("verification_summary.parquet")).unwrap();
        let vs = codec::VerificationSummary::decode(&v, p).unwrap();
        let (before, after) = (
            vs.get("verification", "nominal").unwrap(),
            vs.get("verification", "calibrated").unwrap(),
        );
        assert_eq!(after.n_poses, 12, "{set}");
        assert!(
            after.mean_pos_m < before.mean_pos_m && after.mean_pos_m < 3e-3,
            "{set}: verification ΔP {} m calibrated vs {} m nominal: {o}",
            after.mean_pos_m,
            before.mean_pos_m
        );
        assert!(o.contains(&format!("poses: {rows} found")), "{set}: {o}");
        for row in [
            "verification  nominal",
            "verification  calibrated",
            "calibration   calibrated",
        ] {
            assert!(o.contains(row), "{set}: no '{row}' in the run summary: {o}");
        }
    }
}
