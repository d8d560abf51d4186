//! Ball-in-socket sessions (issue 38): the bundled `datasets/panda-sockets` through
//! `poecal run --session` (the `sockets` pipeline), against its hidden truth; the three
//! session shapes give the same configurations; bad input names the file and row.

use crate::common::{poecal, root, s, tmp};
use poecal::table::codec::Table;
use poecal::table::codec::columns::{SocketConfigs, SocketCrossValidation, SocketVerification};
use std::path::Path;

const SESSION: &str = "datasets/panda-sockets/session.toml";

fn verification(out: &Path) -> SocketVerification {
    let p = out.join("socket_verification.parquet");
    let df = poecal::table::read_table(&p).expect("socket_verification");
    SocketVerification::decode(&df, 0, &p).expect("decode")
}

/// The pooled consistency ('all') of `model` on `fixture`.
fn all(v: &SocketVerification, model: &str, fixture: &str) -> f64 {
    let k = (0..v.model.len())
        .find(|&k| v.model[k] == model && v.fixture[k] == fixture && v.item[k] == "all")
        .unwrap_or_else(|| panic!("no row {model} {fixture}"));
    v.value_m[k]
}

#[test]
fn the_bundled_socket_session_runs_with_the_defaults_and_collapses_the_held_out_fixture() {
    let out = tmp("sockets-run");
    let (ok, stdout, stderr) = poecal(&["run", "--session", SESSION, "--out", s(&out)]);
    assert!(ok, "{stdout}\n{stderr}");
    assert!(
        stderr.contains("running the bundled pipeline 'sockets'"),
        "{stderr}"
    );
    assert!(
        stdout.contains("held_out") && stdout.contains("cross-validation: chose"),
        "{stdout}"
    );
    let v = verification(&out);
    // The default holds out the last fixture position (in name order): right.
    let held: Vec<&String> = (0..v.set.len())
        .filter(|&k| v.set[k] == "held_out")
        .map(|k| &v.fixture[k])
        .collect();
    assert!(!held.is_empty() && held.iter().all(|f| *f == "right"));
    let (nom, cal) = (all(&v, "nominal", "right"), all(&v, "calibrated", "right"));
    assert!(nom > 1e-3, "nominal consistency {nom}");
    assert!(
        cal < 0.25 * nom && cal < 3e-4,
        "held-out consistency {cal} (nominal {nom})"
    );
    // Distortion of the held-out fixture within a few σ of the distance and the play.
    for k in 0..v.model.len() {
        if v.model[k] == "calibrated" && v.metric[k] == "distortion" {
            assert!(
                v.value_m[k].abs() < 2e-4,
                "distortion {} at {}",
                v.value_m[k],
                v.fixture[k]
            );
        }
    }
    // Cross-validation left whole fixtures out and flagged one setting.
    let p = out.join("socket_cross_validation.parquet");
    let cv = SocketCrossValidation::decode(&poecal::table::read_table(&p).unwrap(), 0, &p).unwrap();
    assert!(cv.held_out.iter().any(|h| h == "front") && cv.held_out.iter().any(|h| h == "left"));
    assert!(cv.chosen.iter().any(|c| *c));
    // The calibrated URDF comes out of it like any other run's.
    let urdf = out.join("robot_calibrated.urdf");
    let (ok, o, e) = poecal(&[
        "model",
        "to-urdf",
        s(&out.join("calibrated_frames.parquet")),
        "--model",
        "datasets/panda-sockets/model.toml",
        "--template",
        "datasets/panda-sockets/robot.urdf",
        "--out",
        s(&urdf),
    ]);
    assert!(ok, "{o}\n{e}");
    assert!(std::fs::read_to_string(&urdf).unwrap().contains("ball_joint"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_table_session_gives_the_folder_sessions_configurations() {
    // Shape 2: the same recording as one table with fixture, socket and mount columns.
    let d = tmp("sockets-table");
    let dir = root().join("datasets/panda-sockets");
    let mut text = String::from("fixture,socket,mount,q1,q2,q3,q4,q5,q6,q7\n");
    for f in ["front", "left", "right"] {
        for h in ["hole_0", "hole_1"] {
            let mount = if f == "right" || (f, h) == ("left", "hole_1") {
                "2"
            } else {
                "1"
            };
            for line in std::fs::read_to_string(dir.join(format!("{f}/{h}.csv")))
                .unwrap()
                .lines()
            {
                text.push_str(&format!("{f},{h},{mount},{line}\n"));
            }
        }
    }
    std::fs::write(d.join("configs.csv"), text).unwrap();
    std::fs::copy(dir.join("model.toml"), d.join("model.toml")).unwrap();
    std::fs::write(
        d.join("session.toml"),
        "robot = \"panda-sim-01\"\nmodel = \"model.toml\"\nrecorded_at = \"2026-12-24\"\n\n[sockets]\ntable = \"configs.csv\"\njoints = [\"q1\",\"q2\",\"q3\",\"q4\",\"q5\",\"q6\",\"q7\"]\nmount_column = \"mount\"\ndistance_mm = 50.0\n",
    )
    .unwrap();
    let read = |session: &Path, out: &Path| {
        let (ok, o, e) = poecal(&["run", "--session", s(session), "--out", s(out)]);
        assert!(ok, "{o}\n{e}");
        let p = out.join("socket_configs.parquet");
        SocketConfigs::decode(&poecal::table::read_table(&p).unwrap(), 7, &p).unwrap()
    };
    let a = read(&root().join(SESSION), &d.join("out-folders"));
    let b = read(&d.join("session.toml"), &d.join("out-table"));
    assert_eq!(
        (a.fixture.clone(), a.socket.clone(), a.mount.clone()),
        (b.fixture, b.socket, b.mount)
    );
    assert_eq!(a.q, b.q);
    // ... and the same calibration.
    let (va, vb) = (
        verification(&d.join("out-folders")),
        verification(&d.join("out-table")),
    );
    assert_eq!(va.value_m, vb.value_m);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn explicit_settings_are_used_and_said() {
    let out = tmp("sockets-fixed");
    let (ok, stdout, stderr) = poecal(&[
        "run",
        "pipelines/sockets.toml",
        "--out",
        s(&out),
        "--set",
        "socket_calibrate.candidate=base_tool",
    ]);
    assert!(ok, "{stdout}\n{stderr}");
    assert!(
        stderr.contains("fixed by the user: candidate base_tool"),
        "{stderr}"
    );
    let p = out.join("socket_cross_validation.parquet");
    let cv = SocketCrossValidation::decode(&poecal::table::read_table(&p).unwrap(), 0, &p).unwrap();
    assert!(cv.candidate.iter().all(|c| c == "base_tool"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_socket_recording_without_a_known_distance_is_refused_with_the_fix() {
    let d = tmp("sockets-noscale");
    let dir = root().join("datasets/panda-sockets");
    for f in ["front/hole_0.csv", "front/hole_1.csv"] {
        std::fs::create_dir_all(d.join("front")).unwrap();
        std::fs::copy(dir.join(f), d.join(f)).unwrap();
    }
    std::fs::copy(dir.join("model.toml"), d.join("model.toml")).unwrap();
    std::fs::write(
        d.join("session.toml"),
        "robot = \"x\"\nmodel = \"model.toml\"\nrecorded_at = \"2026-12-24\"\n\n[sockets]\nfiles = \"{fixture}/{socket}.csv\"\n",
    )
    .unwrap();
    let (ok, _, stderr) = poecal(&[
        "run",
        "--session",
        s(&d.join("session.toml")),
        "--out",
        s(&d.join("out")),
    ]);
    assert!(!ok);
    assert!(stderr.contains("distance_mm"), "{stderr}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn twelve_configurations_per_socket_chosen_by_observability_predict_almost_as_well_as_all() {
    let all = tmp("sockets-all");
    let few = tmp("sockets-12");
    let (ok, o, e) = poecal(&["run", "--session", SESSION, "--out", s(&all), "--rerun", "off"]);
    assert!(ok, "{o}\n{e}");
    let (ok, o, e) = poecal(&[
        "run",
        "--session",
        SESSION,
        "--out",
        s(&few),
        "--rerun",
        "off",
        "--set",
        "socket_select.per_socket=12",
    ]);
    assert!(ok, "{o}\n{e}");
    let p = few.join("socket_selected.parquet");
    let sel = SocketConfigs::decode(&poecal::table::read_table(&p).unwrap(), 7, &p).unwrap();
    assert_eq!(
        sel.config_id.len(),
        4 * 12,
        "12 of each of the four calibration sockets"
    );
    let (a, f) = (all_of(&all), all_of(&few));
    assert!(f < 1.1 * a, "12 per socket {f} vs all {a}");
    let _ = std::fs::remove_dir_all(&all);
    let _ = std::fs::remove_dir_all(&few);
}

fn all_of(out: &Path) -> f64 {
    all(&verification(out), "calibrated", "right")
}
