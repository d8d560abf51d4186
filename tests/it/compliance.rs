//! Joint compliance under gravity (issue 29) on the bundled sessions: on the compliant
//! humanoid (`datasets/humanoid-compliant`) the default run keeps compliance, recovers each
//! joint's within 2σ of the truth and predicts the held-out poses ≥ 15 % better than the
//! geometric fit; on sessions whose model has inertias but whose errors are other ones,
//! compliance is dropped or kept only where it is not worse; `to-urdf` writes the side file;
//! `fk` of a compliant model is the robot the simulator drove.

use crate::common::{poecal, s, summary_dp, tmp};
use poecal::table::codec::{Table, columns::JointCompliance};
use std::path::Path;

const SESSION: &str = "datasets/humanoid-compliant/session.toml";

/// The default run of `session` into `out` (extra `--set`s after), its stdout.
fn run(session: &str, out: &Path, sets: &[&str]) -> String {
    let mut args = vec![
        "run",
        "--session",
        session,
        "--out",
        s(out),
        "--rerun",
        "off",
        "-q",
    ];
    for x in sets {
        args.extend(["--set", x]);
    }
    let (ok, o, e) = poecal(&args);
    assert!(ok, "{session}: {e}");
    o
}

/// The held-out mean ΔP (m) of the runs in `with` and `without` compliance, asserting the
/// first at least 15 % below the second.
fn held_out_better(with: &Path, without: &Path) -> (f64, f64) {
    let (c, r) = (
        summary_dp(with, "verification", "calibrated"),
        summary_dp(without, "verification", "calibrated"),
    );
    assert!(
        c <= 0.85 * r,
        "held out: {:.4} mm with compliance, {:.4} mm without",
        c * 1e3,
        r * 1e3
    );
    (c, r)
}

/// Joint `k`'s compliance in `t` is within 2σ of `want[k]`.
fn within_two_sigma(t: &JointCompliance, want: &[f64], k: usize) {
    let z = (t.compliance[k] - want[k]) / t.std[k];
    assert!(
        z.abs() <= 2.0,
        "joint {}: {:.3e} ± {:.1e}, truth {:.1e}",
        k + 1,
        t.compliance[k],
        t.std[k],
        want[k]
    );
}

/// The geometric run: no compliance in selection or calibration.
const RIGID: [&str; 2] = ["calibrate.cv_compliance=false", "select.compliance=false"];

#[test]
fn the_compliant_humanoid_keeps_compliance_and_predicts_better() {
    let (with, without) = (tmp("compliant"), tmp("compliant-rigid"));
    let o = run(SESSION, &with, &[]);
    assert!(o.contains("joint compliance: kept"), "{o}");
    run(SESSION, &without, &RIGID);
    held_out_better(&with, &without);
    // Every estimated compliance within 2σ of the simulator's.
    let truth: toml::Value =
        toml::from_str(&std::fs::read_to_string("datasets/humanoid-compliant/truth.toml").unwrap()).unwrap();
    let want: Vec<f64> = truth["config"]["joint_compliance_rad_per_nm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_float().unwrap())
        .collect();
    let t = JointCompliance::read(&with.join("compliance.parquet"), 9).unwrap();
    assert_eq!(t.joint.len(), 9);
    for k in 0..9 {
        assert!(
            t.estimated[k] && t.std[k] > 0.0,
            "joint {}: {:?}",
            k + 1,
            t.std[k]
        );
        within_two_sigma(&t, &want, k);
    }
    // The geometric run writes an empty compliance table.
    assert!(
        JointCompliance::read(&without.join("compliance.parquet"), 9)
            .unwrap()
            .joint
            .is_empty()
    );

    // Back to URDF: the geometry into the URDF, the compliances beside it.
    let urdf = with.join("robot_calibrated.urdf");
    let (ok, o, e) = poecal(&[
        "model",
        "to-urdf",
        s(&with.join("calibrated_frames.parquet")),
        "--model",
        "datasets/humanoid-compliant/model.toml",
        "--template",
        "datasets/humanoid-compliant/robot.urdf",
        "--out",
        s(&urdf),
    ]);
    assert!(ok, "{e}");
    let side = with.join("robot_calibrated_compliance.toml");
    assert!(o.contains(s(&side)), "{o}");
    let text = std::fs::read_to_string(&side).unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    let joints = v["joint"].as_array().unwrap();
    assert_eq!(joints.len(), 9);
    assert_eq!(joints[2]["name"].as_str(), Some("r_shoulder_pitch_joint"));
    assert!(
        (joints[2]["compliance"].as_float().unwrap() - t.compliance[2]).abs()
            < 1e-12 * t.compliance[2].abs().max(1.0)
    );
}

/// Models with inertias whose sessions hold other errors: compliance is cross-validated and
/// kept only where the held-out poses are not worse for it.
#[test]
fn compliance_is_kept_only_where_it_is_not_worse() {
    for set in ["arm6-lab", "mobile-lab", "humanoid-lab"] {
        let session = format!("datasets/{set}/session.toml");
        let (with, without) = (tmp(&format!("{set}-c")), tmp(&format!("{set}-r")));
        let log = run(&session, &with, &["calibrate.cv_folds=10"]);
        run(&session, &without, &RIGID);
        let (c, r) = (
            summary_dp(&with, "verification", "calibrated"),
            summary_dp(&without, "verification", "calibrated"),
        );
        let kept = !JointCompliance::read(&with.join("compliance.parquet"), 9)
            .map(|t| t.joint.is_empty())
            .unwrap_or(true);
        assert!(
            !kept || c <= r * 1.001,
            "{set}: compliance kept but held out {:.4} mm with it, {:.4} mm without\n{log}",
            c * 1e3,
            r * 1e3
        );
    }
}

/// `fk` of the simulator's truth model (compliant) gives the poses the simulator drove the
/// robot to: T(q − c ⊙ τ_g(q)) at the commanded joints (the session without its gear error,
/// so that compliance is all there is between the two).
#[test]
fn fk_of_a_compliant_model_is_the_simulated_robot() {
    let d = tmp("compliant-fk");
    let dir = crate::common::root().join("datasets/humanoid-compliant");
    let text = std::fs::read_to_string(dir.join("simulate.toml")).unwrap();
    let text = text.split("[unmodelled]").next().unwrap().replace(
        "model = \"model.toml\"",
        &format!("model = \"{}\"", s(&dir.join("model.toml"))),
    );
    let text = text.replace(
        "plan = [\"plan.csv\"]",
        &format!("plan = [\"{}\"]", s(&dir.join("plan.csv"))),
    );
    let config = d.join("simulate.toml");
    std::fs::write(&config, text).unwrap();
    let (ok, _, e) = poecal(&["simulate", "--config", s(&config), "--out", s(&d)]);
    assert!(ok, "{e}");
    let truth = poecal::table::read_user_table(&d.join("truth_poses.csv")).unwrap();
    let mut cols: Vec<&str> = vec!["pose_id"];
    let names: Vec<String> = (1..=9).map(|i| format!("q_{i}")).collect();
    cols.extend(names.iter().map(|n| n.as_str()));
    let mut joints = truth.select(cols).unwrap();
    let jp = d.join("joint_poses.parquet");
    poecal::table::write_table(&mut joints, &jp, poecal::schema::get("joint_poses").unwrap(), 9).unwrap();
    let out = d.join("fk.parquet");
    let (ok, _, e) = poecal(&[
        "fk",
        "--model",
        s(&d.join("truth_model.toml")),
        "--joints",
        s(&jp),
        "--out",
        s(&out),
    ]);
    assert!(ok, "{e}");
    let fk = poecal::table::read_table(&out).unwrap();
    for c in ["x_m", "y_m", "z_m"] {
        let (a, b) = (
            poecal::table::f64_column(&fk, c, &out).unwrap(),
            poecal::table::f64_column(&truth, c, &out).unwrap(),
        );
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-9, "{c}: fk {x} vs simulated {y}");
        }
    }
}

/// A torque-sensing arm: the measurement table gives each pose's joint torques
/// (`[measurements] torques`), and the model has no inertias. The torques load the joints
/// instead of τ_g(q), CV keeps compliance, and it predicts the held-out poses ≥ 15 % better
/// than the geometric fit, each compliance within 2σ of the truth.
#[test]
fn measured_torques_need_no_inertias() {
    let src = Path::new("datasets/humanoid-compliant");
    let dir = tmp("compliant-tau");
    // The model without its bodies' masses.
    let model: String = std::fs::read_to_string(src.join("model.toml"))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("body_") && !l.starts_with("gravity_m_s2"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(dir.join("model.toml"), model).unwrap();
    // The session's table with the torques the simulated robot held (its truth model's
    // gravity torques at the encoder angles: what a joint torque sensor reads).
    let session = std::fs::read_to_string(src.join("session.toml")).unwrap();
    let cfg: toml::Value = toml::from_str(&session).unwrap();
    let joints: Vec<String> = cfg["measurements"]["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    let truth = poecal::model::Model::from_toml_file(&src.join("truth_model.toml")).unwrap();
    let csv = std::fs::read_to_string(src.join("poses.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let mut out = format!(
        "{},{}\n",
        header.join(","),
        joints
            .iter()
            .map(|j| format!("tau_{j}"))
            .collect::<Vec<_>>()
            .join(",")
    );
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let q: Vec<f64> = joints
            .iter()
            .map(|j| cells[col(j)].parse::<f64>().unwrap().to_radians())
            .collect();
        let tau = truth.gravity_torques(&q).unwrap();
        let tau: Vec<String> = tau.iter().map(|t| format!("{t:.6}")).collect();
        out.push_str(&format!("{line},{}\n", tau.join(",")));
    }
    std::fs::write(dir.join("poses.csv"), out).unwrap();
    let torques = format!(
        "torques = [{}]",
        joints
            .iter()
            .map(|j| format!("\"tau_{j}\""))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let session: String = session
        .lines()
        .map(|l| match l.starts_with("position = ") {
            true => format!("{l}\n{torques}\n"),
            false => format!("{l}\n"),
        })
        .collect();
    let session_path = dir.join("session.toml");
    std::fs::write(&session_path, session).unwrap();

    let (with, without) = (dir.join("with"), dir.join("without"));
    let o = run(s(&session_path), &with, &[]);
    assert!(o.contains("joint compliance: kept"), "{o}");
    run(s(&session_path), &without, &["calibrate.cv_compliance=false"]);
    let (c, r) = held_out_better(&with, &without);
    let want = truth.compliance.clone().unwrap();
    let t = JointCompliance::read(&with.join("compliance.parquet"), 9).unwrap();
    for k in (0..9).filter(|&k| t.estimated[k]) {
        within_two_sigma(&t, &want, k);
    }
    eprintln!(
        "measured torques: held out {:.4} mm, without compliance {:.4} mm",
        c * 1e3,
        r * 1e3
    );
}
