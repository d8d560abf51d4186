//! Nightly fleet runs through the CLI: skip on unchanged, rerun on a changed parameter, a
//! failing session isolated, kill -9 and resume, shards whose union is a single run, and the
//! analyst queries of docs/fleet.md.

use crate::common::{poecal, root, s, tmp};

use poecal::fleet::{self, queries};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

fn copy_dir(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap().flatten() {
        let p = e.path();
        let to = dst.join(e.file_name());
        if p.is_dir() {
            copy_dir(&p, &to);
        } else {
            std::fs::copy(&p, &to).unwrap();
        }
    }
}

/// A copy of the bundled fleet whose session files point at the bundled model.
fn fleet_copy(tag: &str) -> PathBuf {
    let d = tmp(tag);
    copy_dir(&root().join("datasets/fleet"), &d);
    let model = root().join("datasets/models/pa10.toml");
    for sref in fleet::discover(&d).unwrap() {
        let p = sref.dir.join("session.toml");
        let text = std::fs::read_to_string(&p)
            .unwrap()
            .replace("../../../../models/pa10.toml", s(&model));
        std::fs::write(&p, text).unwrap();
    }
    d
}

/// Hashes of every dataset part file, except the sessions table (wall times differ) and the
/// report page (it names its folder).
fn dataset(out: &Path) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    let mut stack = vec![out.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let rel = p.strip_prefix(out).unwrap().to_string_lossy().into_owned();
            if rel.starts_with("_runs") || rel.starts_with("sessions") || rel == "report.html" {
                continue;
            }
            if p.is_dir() {
                stack.push(p);
            } else {
                m.insert(rel, poecal::catalog::hash_file(&p).unwrap());
            }
        }
    }
    m
}

fn nightly(sessions: &Path, out: &Path, extra: &[&str]) -> (bool, String, String) {
    let mut args = vec![
        "run",
        "pipelines/nightly.toml",
        "--sessions",
        s(sessions),
        "--out",
        s(out),
    ];
    args.extend_from_slice(extra);
    poecal(&args)
}

#[test]
fn skip_rerun_on_change_and_queries() {
    let f = fleet_copy("main");
    let out = tmp("main-out");
    let (ok, o, e) = nightly(&f, &out, &[]);
    assert!(ok, "{e}");
    assert!(o.contains("6 sessions: 6 ok, 0 skipped, 0 failed"), "{o}");
    let (ok, o, e) = nightly(&f, &out, &[]);
    assert!(ok, "{e}");
    assert!(
        o.contains("0 ok, 6 skipped"),
        "unchanged sessions are skipped: {o}"
    );
    let (ok, o, e) = nightly(&f, &out, &["--set", "select.index=O1"]);
    assert!(ok, "{e}");
    assert!(
        o.contains("6 ok") && o.contains("4 stages ran"),
        "only select, calibrate, verify and the run summary rerun: {o}"
    );
    // The dataset reads back as one partitioned table per name.
    let vs = fleet::read_dataset(&out, "verification_summary").unwrap();
    // 6 sessions × 2 sets × 3 levels (nominal, frames only, calibrated).
    assert_eq!(vs.height(), 6 * 6);
    // The analyst queries of docs/fleet.md.
    let drift = queries::verification_drift(&out).unwrap();
    assert_eq!(drift.height(), 6);
    let robots: Vec<String> = drift
        .column("robot")
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|x| x.unwrap().to_string())
        .collect();
    assert_eq!(
        robots,
        ["pa10-01", "pa10-01", "pa10-01", "pa10-02", "pa10-02", "pa10-02"]
    );
    let worse = queries::got_worse(&out).unwrap();
    assert!(worse.height() <= 4);
    let q = queries::quarantine_by_robot(&out).unwrap();
    let reasons: Vec<String> = q
        .column("reason")
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|x| x.unwrap().to_string())
        .collect();
    assert!(reasons.iter().any(|r| r == "tracker_status"), "{q}");
    let sessions = fleet::read_dataset(&out, "sessions").unwrap();
    assert_eq!(sessions.height(), 6);
    // Every session's error bar and how many verification errors it covers (the nightly
    // pipeline calibrates with a parameter covariance).
    let f64s = |c: &str| -> Vec<f64> {
        sessions
            .column(c)
            .unwrap()
            .f64()
            .unwrap()
            .into_no_null_iter()
            .collect()
    };
    let (std, within) = (f64s("verification_pos_std_m"), f64s("verification_within_2sigma"));
    assert!(std.iter().all(|x| *x > 0.0 && *x < 1e-3), "{std:?}");
    assert!(within.iter().all(|x| (0.5..=1.0).contains(x)), "{within:?}");
}

#[test]
fn a_bad_session_fails_alone() {
    let f = fleet_copy("bad");
    let bad = f.join("robot=pa10-02/date=2026-12-02/session=a/joints.csv");
    std::fs::write(&bad, "this is not a joint log\n").unwrap();
    let out = tmp("bad-out");
    let (ok, o, e) = nightly(&f, &out, &[]);
    assert!(!ok, "the exit code reports the failure");
    assert!(o.contains("5 ok, 0 skipped, 1 failed"), "{o}");
    assert!(
        o.contains("failed   pa10-02/2026-12-02/a") && o.contains("missing column"),
        "{o}"
    );
    assert!(e.contains("1 of 6 sessions failed"), "{e}");
    let sessions = fleet::read_dataset(&out, "sessions").unwrap();
    let status: Vec<String> = sessions
        .column("status")
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|x| x.unwrap().to_string())
        .collect();
    assert_eq!(status.iter().filter(|x| *x == "failed").count(), 1);
    assert!(!out.join("poses/robot=pa10-02/date=2026-12-02").exists());
}

#[test]
fn shards_union_equals_a_single_run_and_kill_resume() {
    let f = fleet_copy("shard");
    let single = tmp("single");
    let (ok, _, e) = nightly(&f, &single, &["--jobs", "2"]);
    assert!(ok, "{e}");
    let want = dataset(&single);
    assert!(want.len() > 100);
    // Two shards into one shared root.
    let shared = tmp("shared");
    let (ok, o0, e) = nightly(&f, &shared, &["--shard", "0/2", "--jobs", "1"]);
    assert!(ok, "{e}");
    let (ok, o1, e) = nightly(&f, &shared, &["--shard", "1/2", "--jobs", "1"]);
    assert!(ok, "{e}");
    let n = |o: &str| {
        o.split(" sessions")
            .next()
            .and_then(|x| x.rsplit(' ').next())
            .and_then(|x| x.parse::<usize>().ok())
            .unwrap()
    };
    assert_eq!(n(&o0) + n(&o1), 6, "{o0}\n{o1}");
    assert_eq!(
        dataset(&shared),
        want,
        "the union of the shards is the single run"
    );
    // kill -9 during a run, then resume.
    let out = tmp("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_poecal"))
        .args([
            "run",
            "pipelines/nightly.toml",
            "--sessions",
            s(&f),
            "--out",
            s(&out),
            "-q",
        ])
        .current_dir(root())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(120));
    let _ = child.kill();
    let _ = child.wait();
    let (ok, _, e) = nightly(&f, &out, &[]);
    assert!(ok, "{e}");
    assert_eq!(dataset(&out), want, "a resumed run completes the dataset");
    let mut stack = vec![out.clone()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            assert!(
                !e.file_name().to_string_lossy().contains(".tmp-"),
                "half-written file left: {:?}",
                e.path()
            );
            if e.path().is_dir() {
                stack.push(e.path());
            }
        }
    }
}
