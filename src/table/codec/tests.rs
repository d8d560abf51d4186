//! Codec round trips, and every encoder against its schema (exact columns, in order).

use super::*;
use crate::identification::{DeviationSummary, Measurement, PoseDeviation};
use crate::lie::{Se3, Twist};
use crate::measurement::{IterationRecord, ParameterEstimate};
use crate::schema;
use crate::table::{read_table, validate, write_table};
use polars::prelude::DataFrame;
use std::path::{Path, PathBuf};

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("poecal-codec-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The table has exactly the schema's columns, in the schema's order, and validates.
fn exact(df: &DataFrame, table: &str, n_joints: usize) {
    let s = schema::get(table).unwrap();
    // An optional column (the measured torques `tau_{i}`) when the table has it.
    let want: Vec<String> = s
        .columns(n_joints)
        .iter()
        .filter(|c| !c.spec.optional || df.column(&c.name).is_ok())
        .map(|c| c.name.clone())
        .collect();
    let got: Vec<String> = df.get_column_names().iter().map(|c| c.to_string()).collect();
    assert_eq!(got, want, "{table}: columns differ from schemas/{table}.toml");
    validate(df, s, n_joints, Path::new(table)).unwrap();
}

fn poses(n: usize) -> Vec<Se3> {
    (0..n)
        .map(|i| Se3::exp(&Twist::new(0.1 * i as f64, 0.2, 0.3, 0.4, -0.1, 0.2 * i as f64)))
        .collect()
}

fn summary(x: f64) -> DeviationSummary {
    DeviationSummary {
        n_poses: 3,
        mean_pos_m: x,
        rms_pos_m: 2.0 * x,
        max_pos_m: 3.0 * x,
        mean_rot_rad: 4.0 * x,
        rms_rot_rad: 5.0 * x,
        max_rot_rad: 6.0 * x,
    }
}

#[test]
fn pose_codecs_match_schemas_and_round_trip() {
    let ids = vec![3i64, 1, 2];
    let qs = vec![vec![0.1, 0.2], vec![0.3, 0.4], vec![-0.5, 0.6]];
    let p = poses(3);
    let df = encode_poses(&ids, &qs, &p).unwrap();
    exact(&df, "measured_poses", 2);
    exact(&df, "fk_poses", 2);
    let back = decode_measurements(&df, 2, Path::new("m")).unwrap();
    assert_eq!(back.len(), 3);
    assert_eq!(back[0].pose_id, 3);
    assert!((back[2].t_meas.to_matrix() - p[2].to_matrix()).abs().max() < 1e-12);
    let jp = JointPoses {
        ids: ids.clone(),
        qs: qs.clone(),
    };
    let df = jp.encode().unwrap();
    exact(&df, "joint_poses", 2);
    assert_eq!(JointPoses::decode(&df, 2, Path::new("j")).unwrap(), jp);
    exact(
        &encode_link_frames(&ids, &[p.clone(), p.clone(), p.clone()]).unwrap(),
        "frames",
        2,
    );
    let model = crate::testkit::pa10();
    let df = encode_calibrated_frames(&model).unwrap();
    exact(&df, "calibrated_frames", 7);
    let m = decode_calibrated_frames(&model, &df, Path::new("f")).unwrap();
    for (a, b) in m.frames.iter().zip(&model.frames) {
        assert!((a.to_matrix() - b.to_matrix()).abs().max() < 1e-12);
    }
    let reg = Registration {
        n_poses: 5,
        t_base_tracker: p[1],
        rms_residual_m: 1e-3,
        max_residual_m: 2e-3,
        tool_offset: p[2],
    };
    let df = reg.encode().unwrap();
    exact(&df, "registration", 0);
    let back = Registration::decode(&df, Path::new("r")).unwrap();
    assert!(
        (back.tool_offset.to_matrix() - reg.tool_offset.to_matrix())
            .abs()
            .max()
            < 1e-12
    );
    assert_eq!(back.n_poses, 5);
    let rows = vec![GrossErrorRow {
        pose_id: 1,
        l: Twist::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0),
        err_pos_m: 0.1,
        err_rot_rad: 0.2,
    }];
    exact(&encode_gross_errors(&rows).unwrap(), "gross_errors", 0);
}

#[test]
fn result_codecs_match_schemas_and_round_trip() {
    use crate::measurement::solve::lm::{Status, Test};
    let record = |iteration, status| IterationRecord {
        iteration,
        summary: summary(1e-3),
        step_norm: 0.0,
        condition_number: 0.0,
        cost: 2.5e-6,
        gradient: 1e-12,
        damping: 0.0,
        status,
    };
    let its = vec![
        record(0, None),
        record(1, Some(Status::Converged { by: Test::Gradient })),
    ];
    let df = encode_iterations(&its).unwrap();
    exact(&df, "calibration_iterations", 0);
    let back = decode_iterations(&df, Path::new("i")).unwrap();
    assert_eq!(back[0].summary.rms_pos_m, 2e-3);
    assert_eq!(back[0].status, None);
    assert_eq!(back[1].status, its[1].status);
    assert_eq!(back[1].cost, 2.5e-6);
    for s in [Status::IterationCap, Status::Stalled] {
        let df = encode_iterations(&[record(0, Some(s))]).unwrap();
        assert_eq!(decode_iterations(&df, Path::new("i")).unwrap()[0].status, Some(s));
    }
    let ps = vec![ParameterEstimate {
        name: "T_0_1.vx".into(),
        frame: 0,
        component: 0,
        value: 1e-3,
        std: 1e-5,
    }];
    exact(&encode_parameters(&ps).unwrap(), "parameters", 0);
    let sel = crate::select::Selection {
        strategy: "ga",
        index: crate::observability::Index::O2,
        set: vec![0, 2],
        value: 0.5,
        history: vec![crate::select::GenerationRecord {
            generation: 0,
            best: 1.0,
            mean: 0.5,
            worst: 0.1,
            evaluations: 10,
            elapsed_s: 0.01,
        }],
        evaluations: 10,
    };
    let df = encode_selection(&sel, &[10, 11, 12], &[(0.1, 2), (0.2, 1)]).unwrap();
    exact(&df, "selection", 0);
    let set = SelectedSet::decode(&df, Path::new("s")).unwrap();
    assert_eq!(
        (set.pose_ids, set.index.as_str(), set.index_value),
        (vec![10, 12], "O2", 0.5)
    );
    for elapsed in [true, false] {
        let h = encode_history(&sel.history, elapsed).unwrap();
        exact(&h, "selection_history", 0);
        assert_eq!(h.column("elapsed_s").unwrap().null_count(), usize::from(!elapsed));
    }
    let d = PoseDeviation {
        pos_m: 1.0,
        rot_rad: 2.0,
    };
    let rows = vec![VerificationRow {
        pose_id: 1,
        set: "verification".into(),
        nominal: d,
        calibrated: d,
        calibrated_pos_std_m: 0.5,
    }];
    exact(&encode_verification(&rows).unwrap(), "verification", 0);
    let vs = VerificationSummary {
        rows: vec![(
            "verification".into(),
            "calibrated".into(),
            summary(1e-4),
            ErrorBar::of(&[1e-4, 3e-4], &[1e-4, 1e-4]),
        )],
    };
    assert_eq!(vs.rows[0].3.within_2sigma, 0.5);
    let df = vs.encode().unwrap();
    exact(&df, "verification_summary", 0);
    assert_eq!(VerificationSummary::decode(&df, Path::new("v")).unwrap(), vs);
    assert!(vs.get("verification", "nominal").is_none());
    let t1 = vec![Table1Row {
        label: "G-Optimality".into(),
        source: "verification_summary_ga_O2".into(),
        n_calibration_poses: 20,
        calibration_pos_err_m: 1e-4,
        calibration_rot_err_rad: 1e-4,
        verification_pos_err_m: 2e-4,
        verification_rot_err_rad: 2e-4,
    }];
    let df = encode_table1(&t1).unwrap();
    exact(&df, "paper_table1", 0);
    let back = decode_table1(&df, Path::new("t")).unwrap();
    assert!((back[0].verification_pos_err_m - 2e-4).abs() < 1e-15);
}

#[test]
fn summary_codecs_match_schemas_and_round_trip() {
    let empty = RunSummary::default();
    let df = empty.encode().unwrap();
    exact(&df, "run_summary", 0);
    assert_eq!(RunSummary::decode(&df, Path::new("r")).unwrap(), empty);
    let ba = BeforeAfter {
        n_poses: 60,
        before: DeviationSummary {
            mean_pos_m: 2e-3,
            mean_rot_rad: 0.06,
            ..Default::default()
        },
        after: DeviationSummary {
            mean_pos_m: 1e-4,
            mean_rot_rad: 1e-4,
            ..Default::default()
        },
        frames_only: Some(DeviationSummary {
            mean_pos_m: 5e-4,
            mean_rot_rad: 2e-4,
            ..Default::default()
        }),
    };
    let full = RunSummary {
        n_poses: Some(278),
        n_dwells_quarantined: Some(22),
        n_rows_quarantined_ingest: Some(560),
        n_quarantined: Some(603),
        registration_rms_m: Some(2.8e-3),
        n_selected: Some(20),
        index: Some("O2".into()),
        index_value: Some(0.027),
        calibration: Some(ba),
        verification: Some(ba),
        verification_error_bar: Some(ErrorBar {
            mean_pos_std_m: 2e-5,
            within_2sigma: 0.95,
        }),
    };
    assert_eq!(
        RunSummary::decode(&full.encode().unwrap(), Path::new("r")).unwrap(),
        full
    );
    let row = SessionRow {
        status: SessionStatus::Ok,
        reason: "10 stages ran".into(),
        stages_ran: 10,
        summary: full,
        poecal_version: "0.1.0".into(),
        pipeline_hash: "abc".into(),
        wall_s: 1.0,
        shard: Some("1/4".into()),
        runner: crate::runner::Runner::from_vars(|_| None, "host".into(), 7),
        started_at_ns: 1,
        finished_at_ns: 2,
    };
    let st = super::RowState {
        run_id: "r1",
        tables_state: "current",
        tables_run_id: Some("r1"),
    };
    let df = row.encode(st).unwrap();
    exact(&df, "sessions", 0);
    // The status column is an enumeration: other values are rejected.
    let mut bad = df.clone();
    bad.with_column(polars::prelude::Column::new("status".into(), vec!["maybe"]))
        .unwrap();
    let e = validate(&bad, schema::get("sessions").unwrap(), 0, Path::new("s.parquet")).unwrap_err();
    assert!(
        e.to_string()
            .contains("'maybe' is not one of ok, skipped, failed"),
        "{e}"
    );
}

#[test]
fn log_codecs_match_schemas() {
    let j = crate::ingest::Joints {
        t_ns: vec![0, 10],
        q: vec![vec![0.1, 0.2], vec![0.3, 0.4]],
        source_row: vec![1, 2],
    };
    let df = encode_joints(j.clone()).unwrap();
    exact(&df, "joints", 2);
    assert_eq!(decode_joints(df, 2, Path::new("j")).unwrap(), j);
    let q = vec![crate::ingest::QuarantineRow {
        source: "tracker.csv".into(),
        row: 3,
        column: "status".into(),
        reason: "tracker_status",
        raw: "1,2,3".into(),
    }];
    exact(&encode_quarantine(&q).unwrap(), "quarantine", 0);
}

#[test]
fn files_round_trip_parquet_and_csv_and_errors_name_file_row_column() {
    let dir = tmpdir("rt");
    let m: Vec<Measurement> = poses(3)
        .into_iter()
        .enumerate()
        .map(|(i, t_meas)| Measurement {
            pose_id: i as i64,
            q: vec![0.1 * i as f64, 0.2],
            t_meas,
            tau: None,
        })
        .collect();
    let ids: Vec<i64> = m.iter().map(|x| x.pose_id).collect();
    let qs: Vec<Vec<f64>> = m.iter().map(|x| x.q.clone()).collect();
    let ts: Vec<Se3> = m.iter().map(|x| x.t_meas).collect();
    for ext in ["parquet", "csv"] {
        let p = dir.join(format!("m.{ext}"));
        let mut df = encode_poses(&ids, &qs, &ts).unwrap();
        write_table(&mut df, &p, schema::get("measured_poses").unwrap(), 2).unwrap();
        let back = decode_measurements(&read_table(&p).unwrap(), 2, &p).unwrap();
        assert!((back[2].t_meas.to_matrix() - ts[2].to_matrix()).abs().max() < 1e-12);
    }
    assert_eq!(
        crate::catalog::atomic::sweep(&dir),
        0,
        "no temporary files are left behind"
    );
    let p = dir.join("j.csv");
    let read = |text: &str| {
        std::fs::write(&p, text).unwrap();
        JointPoses::decode(&read_table(&p).unwrap(), 2, &p)
            .unwrap_err()
            .to_string()
    };
    let err = read("pose_id,q_1\n1,0.1\n2,0.2\n");
    assert!(err.contains("j.csv") && err.contains("q_2"), "{err}");
    let err = read("pose_id,q_1,q_2\n1,0.1,0.2\n2,NaN,0.2\n");
    assert!(
        err.contains("row 2") && err.contains("q_1") && err.contains("not finite"),
        "{err}"
    );
    let err = read("pose_id,q_1,q_2\n1,0.1,0.2\n1,0.3,0.2\n");
    assert!(err.contains("pose_id 1 repeats"), "{err}");
    let err = read_table(&dir.join("x.txt")).unwrap_err().to_string();
    assert!(err.contains("extension"), "{err}");
}

#[test]
fn point_codecs_match_schemas_and_round_trip() {
    use crate::ingest::TrackerPoints;
    use crate::ingest::poses::DwellPoint;
    use crate::measurement::{PointPose, PointSet};
    use nalgebra::Vector3;
    let tp = TrackerPoints {
        t_ns: vec![10, 10, 20],
        marker: vec![1, 2, 1],
        pos_m: vec![
            Vector3::new(1.0, 2.0, 3.0),
            Vector3::new(4.0, 5.0, 6.0),
            Vector3::new(7.0, 8.0, 9.0),
        ],
        source_row: vec![1, 1, 2],
    };
    let df = encode_tracker_points(&tp).unwrap();
    exact(&df, "tracker_points", 0);
    assert_eq!(decode_tracker_points(&df, Path::new("t")).unwrap(), tp);
    let dp = vec![DwellPoint {
        pose_id: 3,
        marker: 2,
        t_start_ns: 1,
        t_end_ns: 2,
        q: vec![0.1, 0.2],
        pos_m: Vector3::new(0.5, 0.6, 0.7),
        n_tracker_samples: 9,
        std_pos_m: 1e-5,
        tau: Some(vec![1.5, -2.0]),
    }];
    let df = encode_dwell_points(&dp).unwrap();
    exact(&df, "points", 2);
    // A points table is read as measured points (tracker frame), with its torques.
    let (set, frame) = decode_measured_points(&df, 2, Path::new("p")).unwrap();
    assert_eq!((set.markers.clone(), frame), (vec![2], PointFrame::Tracker));
    assert_eq!(set.poses[0].tau.as_deref(), Some(&[1.5, -2.0][..]));
    let set = PointSet {
        markers: vec![1, 5],
        poses: vec![
            PointPose {
                pose_id: 7,
                q: vec![0.1, 0.2],
                points: vec![Some(Vector3::new(1.0, 0.0, 0.0)), None],
                tau: None,
            },
            PointPose {
                pose_id: 8,
                q: vec![0.3, 0.4],
                points: vec![
                    Some(Vector3::new(0.0, 1.0, 0.0)),
                    Some(Vector3::new(0.0, 0.0, 1.0)),
                ],
                tau: None,
            },
        ],
    };
    let df = encode_measured_points(&set, PointFrame::Base).unwrap();
    exact(&df, "measured_points", 2);
    assert_eq!(df.height(), 3, "one row per point seen");
    assert_eq!(
        decode_measured_points(&df, 2, Path::new("m")).unwrap(),
        (set, PointFrame::Base)
    );
    let off = vec![Vector3::new(0.1, 0.0, 0.0), Vector3::new(0.0, 0.2, 0.0)];
    let df = encode_marker_offsets(&[1, 5], &off, &[4, 6]).unwrap();
    exact(&df, "marker_offsets", 0);
    assert_eq!(
        decode_marker_offsets(&df, Path::new("o")).unwrap(),
        (vec![1, 5], off)
    );
}

#[test]
fn point_tables_from_csv_and_their_errors() {
    let dir = tmpdir("pointcsv");
    let p = dir.join("pts.csv");
    let read = |text: &str| {
        std::fs::write(&p, text).unwrap();
        decode_measured_points(&read_table(&p).unwrap(), 2, &p)
    };
    // No marker column (one point), no frame column (base).
    let (set, frame) = read("pose_id,q_1,q_2,x_m,y_m,z_m\n1,0.1,0.2,1,2,3\n2,0.3,0.4,4,5,6\n").unwrap();
    assert_eq!(
        (set.markers.as_slice(), set.poses.len(), frame),
        (&[1][..], 2, PointFrame::Base)
    );
    let err = |text: &str| read(text).unwrap_err().to_string();
    let e = err("pose_id,marker,q_1,q_2,x_m,y_m,z_m\n1,1,0.1,0.2,1,2,3\n1,1,0.1,0.2,4,5,6\n");
    assert!(
        e.contains("pts.csv")
            && e.contains("row 2")
            && e.contains("pose_id, marker")
            && e.contains("repeats row 1"),
        "{e}"
    );
    let e = err("pose_id,marker,q_1,q_2,x_m,y_m,z_m\n1,1,0.1,0.2,1,2,3\n1,2,0.1,0.25,4,5,6\n");
    assert!(
        e.contains("row 2") && e.contains("'q_2'") && e.contains("share its joint values"),
        "{e}"
    );
    let e = err("pose_id,marker,q_1,q_2,x_m,y_m\n1,1,0.1,0.2,1,2\n");
    assert!(
        e.contains("missing column 'z_m'") && e.contains("measured_points"),
        "{e}"
    );
    let e = err("pose_id,q_1,q_2,x_m,y_m,z_m,frame\n1,0.1,0.2,1,2,3,base\n2,0.1,0.2,1,2,3,tracker\n");
    assert!(e.contains("'frame'") && e.contains("one table, one frame"), "{e}");
    let e = err("pose_id,q_1,q_2,x_m,y_m,z_m,frame\n1,0.1,0.2,1,2,3,robot\n");
    assert!(e.contains("'robot' is not one of base, tracker"), "{e}");
}

/// Measured joint torques (`tau_{i}`): read with the pose, written back with it; all joints
/// or none, one value per pose, each error naming the file, row and column.
#[test]
fn measured_torques_round_trip_and_their_errors() {
    let dir = tmpdir("taucsv");
    let p = dir.join("pts.csv");
    let read = |text: &str| {
        std::fs::write(&p, text).unwrap();
        decode_measured_points(&read_table(&p).unwrap(), 2, &p)
    };
    let (set, frame) = read("pose_id,marker,q_1,q_2,x_m,y_m,z_m,tau_1,tau_2\n1,1,0.1,0.2,1,2,3,4.5,-2\n1,2,0.1,0.2,1,2,4,4.5,-2\n2,1,0.3,0.4,4,5,6,1,0.5\n").unwrap();
    assert_eq!(set.poses[0].tau.as_deref(), Some(&[4.5, -2.0][..]));
    assert_eq!(set.poses[1].tau.as_deref(), Some(&[1.0, 0.5][..]));
    let df = encode_measured_points(&set, frame).unwrap();
    exact(&df, "measured_points", 2);
    assert_eq!(decode_measured_points(&df, 2, &p).unwrap().0, set);
    let poses = dir.join("poses.csv");
    std::fs::write(
        &poses,
        "pose_id,q_1,q_2,x_m,y_m,z_m,qw,qx,qy,qz,tau_1,tau_2\n7,0.1,0.2,1,2,3,1,0,0,0,3.25,-1\n",
    )
    .unwrap();
    let m = decode_measurements(&read_table(&poses).unwrap(), 2, &poses).unwrap();
    assert_eq!(m[0].tau.as_deref(), Some(&[3.25, -1.0][..]));
    let err = |text: &str| read(text).unwrap_err().to_string();
    let e = err("pose_id,q_1,q_2,x_m,y_m,z_m,tau_1\n1,0.1,0.2,1,2,3,4\n");
    assert!(
        e.contains("pts.csv") && e.contains("'tau_2'") && e.contains("or none"),
        "{e}"
    );
    let e =
        err("pose_id,marker,q_1,q_2,x_m,y_m,z_m,tau_1,tau_2\n1,1,0.1,0.2,1,2,3,4,5\n1,2,0.1,0.2,1,2,3,4,6\n");
    assert!(
        e.contains("row 2") && e.contains("'tau_2'") && e.contains("share its joint torques"),
        "{e}"
    );
    let e = err("pose_id,q_1,q_2,x_m,y_m,z_m,tau_1,tau_2\n1,0.1,0.2,1,2,3,4,\n");
    assert!(e.contains("row 1") && e.contains("'tau_2'"), "{e}");
}

#[test]
fn tracker_rows_merge_flagged_samples_by_time_then_row() {
    use crate::ingest::Tracker;
    let mut t = Tracker {
        t_ns: vec![0, 10, 20, 30],
        source_row: vec![1, 3, 5, 7],
        pos_m: (0..4)
            .map(|k| nalgebra::Vector3::new(k as f64, 0.0, 0.0))
            .collect(),
        quat_wxyz: Some(vec![[1.0, 0.0, 0.0, 0.0]; 4]),
        invalid_t_ns: vec![25, 10, 5],
        invalid_source_row: vec![6, 4, 2],
        ..Tracker::default()
    };
    let df = encode_tracker(&t).unwrap();
    exact(&df, "tracker", 0);
    let i64s = |c: &str| {
        df.column(c)
            .unwrap()
            .i64()
            .unwrap()
            .into_no_null_iter()
            .collect::<Vec<_>>()
    };
    assert_eq!(i64s("t_ns"), [0, 5, 10, 10, 20, 25, 30]);
    assert_eq!(
        i64s("source_row"),
        [1, 2, 3, 4, 5, 6, 7],
        "a tie in time goes by row"
    );
    let x: Vec<Option<f64>> = df.column("x_m").unwrap().f64().unwrap().iter().collect();
    assert_eq!(x, [Some(0.0), None, Some(1.0), None, Some(2.0), None, Some(3.0)]);
    let qw = df.column("qw").unwrap().f64().unwrap();
    assert_eq!(qw.null_count(), 3);
    let back = decode_tracker(df, Path::new("t")).unwrap();
    assert_eq!(
        (back.t_ns.clone(), back.pos_m.clone()),
        (t.t_ns.clone(), t.pos_m.clone())
    );
    assert_eq!(back.invalid_source_row, [2, 4, 6]);
    // Without flagged samples the columns have no nulls; unsorted valid samples are sorted.
    t.invalid_t_ns.clear();
    t.invalid_source_row.clear();
    t.t_ns.swap(0, 3);
    let df = encode_tracker(&t).unwrap();
    assert_eq!(df.column("x_m").unwrap().null_count(), 0);
    let rows: Vec<i64> = df
        .column("source_row")
        .unwrap()
        .i64()
        .unwrap()
        .into_no_null_iter()
        .collect();
    assert_eq!(rows, [7, 3, 5, 1]);
}
