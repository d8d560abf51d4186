//! The three sample sets shaped like other labs' data (datasets/arm6-lab, mobile-lab,
//! humanoid-lab; made by datasets/make_lab_tables.py): each table reads whole (23 / 34 / 61
//! rows, nothing quarantined), each model.toml is what `poecal model from-urdf` makes of the
//! set's URDF, and a calibration on every pose leaves a real arm's residual (0.5–3 mm).

use crate::common::{poecal, root, s, tmp};

use poecal::model::Model;
use poecal::table;
use std::path::Path;

/// (folder, rows, measurement kind, from-urdf arguments after the URDF).
const SETS: [(&str, usize, &str, &[&str]); 3] = [
    (
        "arm6-lab",
        23,
        "pose",
        &[
            "--base",
            "base_link",
            "--tip",
            "tool0",
            "--tool",
            "0.06 0 0.08 0 0 0",
        ],
    ),
    (
        "mobile-lab",
        34,
        "point",
        &["--base", "base_link", "--tip", "gripper_link"],
    ),
    (
        "humanoid-lab",
        61,
        "point",
        &["--base", "pelvis", "--tip", "r_hand_link"],
    ),
];

/// ingest + poses of a set into `dir`; the poses table.
fn poses(set: &str, dir: &Path) -> polars::prelude::DataFrame {
    let session = format!("datasets/{set}/session.toml");
    let (ok, _, e) = poecal(&["ingest", "--session", &session, "--out", s(dir)]);
    assert!(ok, "{set}: {e}");
    let (ok, _, e) = poecal(&["poses", "--session", &session, "--dir", s(dir)]);
    assert!(ok, "{set}: {e}");
    let q = table::read_table(&dir.join("quarantine.parquet")).unwrap();
    assert_eq!(q.height(), 0, "{set}: {q}");
    table::read_table(&dir.join("poses.parquet")).unwrap()
}

#[test]
fn lab_tables_read_whole_and_models_match_their_urdf() {
    for (set, rows, _, args) in SETS {
        let d = tmp(&format!("lab-{set}"));
        assert_eq!(poses(set, &d).height(), rows, "{set}");
        // The URDF as xacro exported it: xacro text in comments, xmlns:xacro declared.
        let urdf = root().join(format!("datasets/{set}/robot.urdf"));
        let out = d.join("model.toml");
        let mut all = vec!["model", "from-urdf", s(&urdf)];
        all.extend_from_slice(args);
        all.extend_from_slice(&["--out", s(&out)]);
        let (ok, _, e) = poecal(&all);
        assert!(ok, "{set}: {e}");
        let (fresh, kept) = (
            Model::from_toml_file(&out).unwrap(),
            Model::from_toml_file(&root().join(format!("datasets/{set}/model.toml"))).unwrap(),
        );
        assert_eq!(
            fresh.joints, kept.joints,
            "{set}: rerun datasets/make_lab_tables.py"
        );
        assert_eq!(
            fresh.frames, kept.frames,
            "{set}: rerun datasets/make_lab_tables.py"
        );
    }
}

#[test]
fn a_calibration_on_every_lab_pose_leaves_millimetres() {
    for (set, rows, kind, _) in SETS {
        let d = tmp(&format!("lab-cal-{set}"));
        let p = poses(set, &d);
        // A point table's poses have no orientation (qw … qz all null): calibrate takes
        // them as points, one per pose.
        let input = d.join("poses.parquet");
        if kind == "point" {
            let qw = p.column("qw").unwrap();
            assert_eq!(qw.null_count(), rows, "{set}");
            // A 6D kind on them is a clear error that names the fix.
            let (ok, _, e) = poecal(&[
                "calibrate",
                "--model",
                s(&root().join(format!("datasets/{set}/model.toml"))),
                "--poses",
                s(&input),
                "--measurement",
                "pose",
                "--out-model",
                s(&d.join("cal6.toml")),
            ]);
            assert!(
                !ok && e.contains("hold no value in any row") && e.contains("use measurement = point"),
                "{set}: {e}"
            );
        }
        let model = root().join(format!("datasets/{set}/model.toml"));
        let it = d.join("iterations.parquet");
        let (ok, o, e) = poecal(&[
            "calibrate",
            "--model",
            s(&model),
            "--poses",
            s(&input),
            "--measurement",
            kind,
            "--out-model",
            s(&d.join("cal.toml")),
            "--iterations",
            s(&it),
        ]);
        assert!(ok, "{set}: {e}");
        assert!(o.contains(&format!("from {rows} poses")), "{set}: {o}");
        let t = table::read_table(&it).unwrap();
        let pos = table::f64_column(&t, "mean_pos_err_m", Path::new("it")).unwrap();
        let (first, last) = (pos[0], pos[pos.len() - 1]);
        assert!(first > last, "{set}: {pos:?}");
        assert!(
            (5e-4..3e-3).contains(&last),
            "{set}: ΔP after calibration {last} m: {o}"
        );
    }
}

/// Issue 25's acceptance on the three sets: `poecal bench defaults` (held out by a 3-fold
/// split of the rows) finds the defaults within 3 % of the best held-out error over its grid
/// of 24 tuned settings on every set, and every default fit converged.
#[test]
fn defaults_land_within_3_percent_of_the_best_tuned_setting() {
    let (ok, out, err) = poecal(&["bench", "defaults"]);
    assert!(ok, "{err}");
    let defaults: Vec<&str> = out
        .lines()
        .filter(|l| l.trim_start().starts_with("default (cross-validated)"))
        .collect();
    assert_eq!(defaults.len(), 3, "{out}");
    for line in defaults {
        assert!(!line.contains("not converged"), "{line}");
    }
    let verdicts: Vec<&str> = out.lines().filter(|l| l.contains(" vs best tuned ")).collect();
    assert_eq!(verdicts.len(), 3, "{out}");
    for v in verdicts {
        // "default 1.1048 mm vs best tuned 1.1054 mm (…): -0.1 % (target …"
        let pct: f64 = v
            .split("): ")
            .nth(1)
            .and_then(|r| r.split(" %").next())
            .and_then(|x| x.trim().parse().ok())
            .unwrap_or_else(|| panic!("no percentage in {v}"));
        assert!(pct <= 3.0, "{v}");
    }
    assert!(out.contains("on every session: yes"), "{out}");
}

/// `poecal run --session …` with the default pipeline runs every lab set, whatever it
/// measured: the point sets through the bundled `points` pipeline (the run says so), and the
/// calibration beats the nominal model at the held-out poses.
#[test]
fn the_default_run_takes_every_lab_set() {
    for (set, _, kind, _) in SETS {
        let out = tmp(&format!("lab-run-{set}"));
        let session = root().join(format!("datasets/{set}/session.toml"));
        let (ok, o, e) = poecal(&[
            "run",
            "--session",
            s(&session),
            "--out",
            s(&out),
            "--rerun",
            "off",
        ]);
        assert!(ok, "{set}: {e}");
        assert_eq!(
            e.contains("the session measures one point per pose: running the bundled pipeline 'points'"),
            kind == "point",
            "{set}: {e}"
        );
        let (nominal, calibrated) = (
            crate::common::summary_dp(&out, "verification", "nominal"),
            crate::common::summary_dp(&out, "verification", "calibrated"),
        );
        assert!(calibrated < nominal && calibrated < 3e-3, "{set}: {o}");
        assert!(o.contains("verification  frames only"), "{set}: {o}");
    }
}
