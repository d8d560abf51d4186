//! Closing the planning loop through the CLI: `poecal plan` in the bundled PA-10 cell →
//! `poecal simulate` executing the plan (then 60 random poses of the cell's measurable
//! workspace, the same for every session) → `poecal run` calibrating on the planned poses
//! and verifying on the 60. A plan chosen by the GA from the task-space pool must beat, on
//! those held-out poses, a session of the same length with random poses of the paper's ±15°
//! joint box, and the GA's choice from that joint box.

mod common;
use common::{poecal, root, s, tmp};
use std::path::Path;

fn plan(out: &Path, set: &[&str]) {
    plan_with("pipelines/plan.toml", out, set)
}

fn plan_with(pipeline: &str, out: &Path, set: &[&str]) {
    let mut args = vec!["-q", "plan", "--pipeline", pipeline, "--out", s(out)];
    for x in set {
        args.extend(["--set", x]);
    }
    let (ok, so, se) = poecal(&args);
    assert!(ok, "{so}{se}");
    assert!(out.join("plan.csv").is_file());
}

/// Simulates `plan` then the verification plan and calibrates: (calibration poses, held-out
/// mean ΔP of the calibrated model, m).
fn execute(d: &Path, name: &str, plan: &Path, verification: &Path) -> (i64, f64) {
    let dir = d.join(format!("session-{name}"));
    std::fs::create_dir_all(&dir).unwrap();
    let model = root().join("datasets/models/pa10.toml");
    let cfg = format!(
        "seed = 7\nrobot_seed = 20261214\nmodel = {:?}\nplan = [{:?}, {:?}]\ntracker_format = \"tmac\"\ndropouts_per_min = 0.0\noutlier_probability = 0.0\n",
        s(&model),
        s(plan),
        s(verification)
    );
    std::fs::write(dir.join("simulate.toml"), cfg).unwrap();
    let (ok, so, se) = poecal(&["simulate", "--config", s(&dir.join("simulate.toml"))]);
    assert!(ok, "{so}{se}");
    let session = std::fs::read_to_string(root().join("datasets/pa10-sim/session.toml"))
        .unwrap()
        .replace(
            "model = \"../models/pa10.toml\"",
            &format!("model = {:?}", s(&model)),
        );
    std::fs::write(dir.join("session.toml"), session).unwrap();
    let out = d.join(format!("run-{name}"));
    let (ok, so, se) = poecal(&[
        "run",
        "--session",
        s(&dir.join("session.toml")),
        "--out",
        s(&out),
        "--rerun",
        "off",
        "-q",
        "--set",
        "split.last=true",
        "--set",
        "split.verify=60",
    ]);
    assert!(ok, "{so}{se}");
    assert!(so.contains("poses: 80 found, 0 dwells quarantined"), "{so}");
    let df = poecal::table::read_table(&out.join("verification_summary.parquet")).unwrap();
    let col = |c: &str| df.column(c).unwrap().clone();
    let (set, model, n, dp) = (col("set"), col("model"), col("n_poses"), col("mean_pos_err_m"));
    let row = (0..df.height())
        .find(|&i| {
            set.str().unwrap().get(i) == Some("verification")
                && model.str().unwrap().get(i) == Some("calibrated")
        })
        .unwrap();
    let calib_n = (0..df.height())
        .find(|&i| set.str().unwrap().get(i) == Some("calibration"))
        .map(|i| n.i64().unwrap().get(i).unwrap())
        .unwrap();
    (calib_n, dp.f64().unwrap().get(row).unwrap())
}

#[test]
fn a_task_space_plan_beats_joint_box_sessions_on_held_out_poses() {
    let d = tmp("plan-loop");
    plan(&d.join("task"), &[]);
    plan(&d.join("box-ga"), &["pool.mode=joint_box"]);
    plan(
        &d.join("box-random"),
        &["pool.mode=joint_box", "select.strategy=random"],
    );
    let v = d.join("verification");
    plan(
        &v,
        &[
            "select.strategy=random",
            "select.poses_per_set=60",
            "pool.seed=2",
            "select.seed=2",
        ],
    );
    let v = v.join("plan.csv");
    let mut res = Vec::new();
    for name in ["task", "box-ga", "box-random"] {
        let (n, dp) = execute(&d, name, &d.join(name).join("plan.csv"), &v);
        assert_eq!(n, 20, "{name}: calibration poses");
        println!("{name:<11} held-out ΔP mean {:.4} mm", dp * 1e3);
        res.push(dp);
    }
    assert!(
        res[0] < res[2],
        "task-space plan {:.4} mm vs random joint box {:.4} mm",
        res[0] * 1e3,
        res[2] * 1e3
    );
    assert!(
        res[0] < res[1],
        "task-space plan {:.4} mm vs GA joint box {:.4} mm",
        res[0] * 1e3,
        res[1] * 1e3
    );
}

#[test]
fn a_ur10e_plan_is_executed_and_calibrated() {
    let d = tmp("plan-loop-ur10e");
    plan_with("pipelines/plan-ur10e.toml", &d.join("task"), &[]);
    let v = d.join("verification");
    let random = [
        "select.strategy=random",
        "select.poses_per_set=15",
        "pool.seed=2",
        "select.seed=2",
    ];
    plan_with("pipelines/plan-ur10e.toml", &v, &random);
    // The bundled UR10e session's simulator settings (home, masses, compliance), executing
    // the plan and the 15 verification poses.
    let dir = d.join("session");
    std::fs::create_dir_all(&dir).unwrap();
    let base = std::fs::read_to_string(root().join("datasets/ur10e-sim/simulate.toml")).unwrap();
    let keep: Vec<&str> = base
        .lines()
        .filter(|l| {
            !["n_poses", "model", "dropouts_per_min", "outlier_probability"]
                .iter()
                .any(|k| l.starts_with(k))
        })
        .collect();
    let model = root().join("datasets/models/ur10e.toml");
    let cfg = format!(
        "{}\nmodel = {:?}\nplan = [{:?}, {:?}]\ndropouts_per_min = 0.0\noutlier_probability = 0.0\n",
        keep.join("\n"),
        s(&model),
        s(&d.join("task/plan.csv")),
        s(&v.join("plan.csv"))
    );
    std::fs::write(dir.join("simulate.toml"), cfg).unwrap();
    let (ok, so, se) = poecal(&["simulate", "--config", s(&dir.join("simulate.toml"))]);
    assert!(ok, "{so}{se}");
    let session = std::fs::read_to_string(root().join("datasets/ur10e-sim/session.toml"))
        .unwrap()
        .replace(
            "model = \"../models/ur10e.toml\"",
            &format!("model = {:?}", s(&model)),
        );
    std::fs::write(dir.join("session.toml"), session).unwrap();
    let (ok, so, se) = poecal(&[
        "run",
        "pipelines/ur10.toml",
        "--session",
        s(&dir.join("session.toml")),
        "--out",
        s(&d.join("run")),
        "--rerun",
        "off",
        "-q",
        "--set",
        "split.last=true",
        "--set",
        "split.verify=15",
    ]);
    assert!(ok, "{so}{se}");
    assert!(so.contains("poses: 35 found"), "{so}");
    let df = poecal::table::read_table(&d.join("run/verification_summary.parquet")).unwrap();
    let dp: Vec<f64> = df
        .column("mean_pos_err_m")
        .unwrap()
        .f64()
        .unwrap()
        .into_no_null_iter()
        .collect();
    // Rows: calibration nominal, calibrated; verification nominal, calibrated.
    assert!(
        dp[3] < 0.2 * dp[2],
        "held-out {:.4} mm after vs {:.4} mm before",
        dp[3] * 1e3,
        dp[2] * 1e3
    );
    println!(
        "ur10e held-out ΔP mean {:.4} -> {:.4} mm",
        dp[2] * 1e3,
        dp[3] * 1e3
    );
}
