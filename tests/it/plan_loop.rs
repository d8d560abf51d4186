//! Closing the planning loop through the CLI: `poecal plan` in a bundled cell →
//! `poecal simulate` executing the plan (then random poses of the cell's measurable
//! workspace, the same for every session) → `poecal run` calibrating on the planned poses
//! and verifying on the others. In the PA-10 cell a plan chosen by the GA from the
//! task-space pool must beat, on those held-out poses, a session of the same length with
//! random poses of the paper's ±15° joint box, and the GA's choice from that joint box.

use crate::common::{poecal, root, s, summary_dp, summary_n, tmp};
use std::path::{Path, PathBuf};

fn plan(pipeline: &str, out: &Path, set: &[&str]) -> PathBuf {
    let mut args = vec!["-q", "plan", "--pipeline", pipeline, "--out", s(out)];
    for x in set {
        args.extend(["--set", x]);
    }
    let (ok, so, se) = poecal(&args);
    assert!(ok, "{so}{se}");
    out.join("plan.csv")
}

/// A robot, its bundled simulated session (whose simulator settings and session file are
/// reused) and its pipeline.
struct Robot {
    model: &'static str,
    session_dir: &'static str,
    pipeline: &'static str,
}

/// Simulates `plans` in order with `robot`'s simulator settings, then runs its pipeline
/// holding out the last `verify` poses: (calibration poses, held-out mean ΔP nominal and
/// calibrated, m).
fn execute(d: &Path, name: &str, robot: &Robot, plans: [&Path; 2], verify: usize) -> (i64, f64, f64) {
    let dir = d.join(format!("session-{name}"));
    std::fs::create_dir_all(&dir).unwrap();
    let model = root().join(robot.model);
    let base = std::fs::read_to_string(root().join(robot.session_dir).join("simulate.toml")).unwrap();
    let skip = ["n_poses", "model", "dropouts_per_min", "outlier_probability"];
    let kept: Vec<&str> = base
        .lines()
        .filter(|l| !skip.iter().any(|k| l.starts_with(k)))
        .collect();
    let cfg = format!(
        "{}\nmodel = {:?}\nplan = [{:?}, {:?}]\ndropouts_per_min = 0.0\noutlier_probability = 0.0\n",
        kept.join("\n"),
        s(&model),
        s(plans[0]),
        s(plans[1])
    );
    std::fs::write(dir.join("simulate.toml"), cfg).unwrap();
    let (ok, so, se) = poecal(&["simulate", "--config", s(&dir.join("simulate.toml"))]);
    assert!(ok, "{so}{se}");
    let session = std::fs::read_to_string(root().join(robot.session_dir).join("session.toml")).unwrap();
    let session: String = session
        .lines()
        .map(|l| {
            if l.starts_with("model = ") {
                format!("model = {:?}", s(&model))
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(dir.join("session.toml"), session).unwrap();
    let out = d.join(format!("run-{name}"));
    let verify_arg = format!("split.verify={verify}");
    let (ok, so, se) = poecal(&[
        "run",
        robot.pipeline,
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
        &verify_arg,
    ]);
    assert!(ok, "{so}{se}");
    assert!(so.contains("0 dwells quarantined"), "{so}");
    assert_eq!(summary_n(&out, "verification"), verify, "verification poses");
    (
        summary_n(&out, "calibration") as i64,
        summary_dp(&out, "verification", "nominal"),
        summary_dp(&out, "verification", "calibrated"),
    )
}

#[test]
fn a_task_space_plan_beats_joint_box_sessions_on_held_out_poses() {
    let pa10 = Robot {
        model: "datasets/models/pa10.toml",
        session_dir: "datasets/pa10-sim",
        pipeline: "pipelines/default.toml",
    };
    let d = tmp("plan-loop");
    let p = "pipelines/plan.toml";
    let random60 = [
        "select.strategy=random",
        "select.poses_per_set=60",
        "pool.seed=2",
        "select.seed=2",
    ];
    let v = plan(p, &d.join("verification"), &random60);
    let mut res = Vec::new();
    for (name, set) in [
        ("task", &[][..]),
        ("box-ga", &["pool.mode=joint_box"][..]),
        (
            "box-random",
            &["pool.mode=joint_box", "select.strategy=random"][..],
        ),
    ] {
        let planned = plan(p, &d.join(name), set);
        let (n, before, after) = execute(&d, name, &pa10, [&planned, &v], 60);
        assert_eq!(n, 20, "{name}: calibration poses");
        println!(
            "{name:<11} held-out ΔP mean {:.4} -> {:.4} mm",
            before * 1e3,
            after * 1e3
        );
        res.push(after);
    }
    let mm = |x: f64| x * 1e3;
    assert!(
        res[0] < res[2],
        "task-space plan {:.4} mm vs random joint box {:.4} mm",
        mm(res[0]),
        mm(res[2])
    );
    assert!(
        res[0] < res[1],
        "task-space plan {:.4} mm vs GA joint box {:.4} mm",
        mm(res[0]),
        mm(res[1])
    );
}

#[test]
fn a_ur10e_plan_is_executed_and_calibrated() {
    let ur10e = Robot {
        model: "datasets/models/ur10e.toml",
        session_dir: "datasets/ur10e-sim",
        pipeline: "pipelines/ur10.toml",
    };
    let d = tmp("plan-loop-ur10e");
    let p = "pipelines/plan-ur10e.toml";
    let planned = plan(p, &d.join("task"), &[]);
    let random15 = [
        "select.strategy=random",
        "select.poses_per_set=15",
        "pool.seed=2",
        "select.seed=2",
    ];
    let v = plan(p, &d.join("verification"), &random15);
    let (n, before, after) = execute(&d, "task", &ur10e, [&planned, &v], 15);
    assert_eq!(n, 20);
    assert!(
        after < 0.2 * before,
        "held-out {:.4} mm after vs {:.4} mm before",
        after * 1e3,
        before * 1e3
    );
    println!(
        "ur10e held-out ΔP mean {:.4} -> {:.4} mm",
        before * 1e3,
        after * 1e3
    );
}
