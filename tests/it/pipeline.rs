//! The pipeline runner through the CLI: incremental reruns, kill -9 safety, determinism
//! across thread counts, bad pipeline files.

use crate::common::{poecal_env, root, s, summary_dp, tmp};

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

/// Content hashes of every table in a run folder.
fn hashes(dir: &Path) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "parquet") {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            m.insert(name, poecal::catalog::hash_file(&p).unwrap());
        }
    }
    m
}

fn ran(stdout: &str) -> usize {
    // "pipeline default: 9 stage instances, N ran, ..."
    let after = stdout.split(" stage instances, ").nth(1).unwrap_or("");
    after
        .split(' ')
        .next()
        .unwrap_or("0")
        .parse()
        .unwrap_or(usize::MAX)
}

#[test]
fn a_lock_made_with_the_old_content_hash_reruns_every_stage_once() {
    let out = tmp("oldhash");
    let (ok, o, e) = poecal_env(&["run", "--out", s(&out)], &[]);
    assert!(ok, "{e}");
    assert_eq!(ran(&o), 10, "{o}");
    let first = hashes(&out);
    // A lock from before the content_hash field (its hashes were FNV-1a).
    let lock = out.join("poecal.lock");
    let text = std::fs::read_to_string(&lock).unwrap();
    assert!(text.contains("content_hash = \"poecal-lanes64-v1\""), "{text}");
    let old: String = text
        .lines()
        .filter(|l| !l.starts_with("content_hash"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&lock, old).unwrap();
    let (ok, o, e) = poecal_env(&["run", "--out", s(&out)], &[]);
    assert!(ok, "{e}");
    assert_eq!(ran(&o), 10, "every stage reruns: {o}");
    assert!(
        e.contains("another content hash (fnv1a -> poecal-lanes64-v1)"),
        "the reason is given: {e}"
    );
    assert_eq!(hashes(&out), first, "the same tables");
    let (ok, o, _) = poecal_env(&["run", "--out", s(&out)], &[]);
    assert!(ok);
    assert_eq!(ran(&o), 0, "once: {o}");
}

#[test]
fn skips_unchanged_and_reruns_only_affected_stages() {
    let out = tmp("incr");
    let (ok, o, e) = poecal_env(&["run", "--out", s(&out)], &[]);
    assert!(ok, "{e}");
    assert_eq!(ran(&o), 10, "{o}");
    assert!(o.contains("verification  calibrated"), "{o}");
    let first = hashes(&out);
    assert_eq!(first.len(), 23, "{first:?}");
    let (ok, o, e) = poecal_env(&["run", "--out", s(&out)], &[]);
    assert!(ok, "{e}");
    assert_eq!(ran(&o), 0, "an unchanged rerun runs nothing: {o}");
    assert!(
        e.contains("skip calibrate") && e.contains("unchanged"),
        "every skip is explained: {e}"
    );
    // A changed parameter reruns that stage and what depends on its outputs.
    let (ok, o, e) = poecal_env(&["run", "--out", s(&out), "--set", "select.index=O1"], &[]);
    assert!(ok, "{e}");
    assert_eq!(ran(&o), 4, "select, calibrate, verify, summary: {o}");
    assert!(
        e.contains("run  select") && e.contains("definition or params changed"),
        "{e}"
    );
    assert!(e.contains("input 'selection' changed"), "{e}");
    // A modified output is detected and rebuilt.
    std::fs::write(out.join("gross_errors.parquet"), b"garbage").unwrap();
    let (ok, _, e) = poecal_env(&["run", "--out", s(&out), "--set", "select.index=O1"], &[]);
    assert!(ok, "{e}");
    assert!(e.contains("output 'gross_errors' was modified"), "{e}");
    let (ok, o, _) = poecal_env(
        &[
            "run",
            "--out",
            s(&out),
            "--from",
            "calibrate",
            "--set",
            "select.index=O1",
        ],
        &[],
    );
    assert!(ok);
    assert_eq!(
        ran(&o),
        3,
        "--from calibrate runs calibrate, verify and summary: {o}"
    );
}

#[test]
fn identical_tables_whatever_the_thread_count() {
    let a = tmp("t1");
    let b = tmp("t2");
    let (ok, _, e) = poecal_env(&["run", "--out", s(&a)], &[("RAYON_NUM_THREADS", "1")]);
    assert!(ok, "{e}");
    let (ok, _, e) = poecal_env(&["run", "--out", s(&b)], &[("RAYON_NUM_THREADS", "2")]);
    assert!(ok, "{e}");
    assert_eq!(hashes(&a), hashes(&b));
}

#[test]
fn kill_9_then_rerun_gives_the_same_tables() {
    let reference = tmp("ref");
    let (ok, _, e) = poecal_env(&["run", "--out", s(&reference)], &[]);
    assert!(ok, "{e}");
    let want = hashes(&reference);
    for (i, delay_ms) in [60u64, 150, 250, 400].into_iter().enumerate() {
        let out = tmp(&format!("kill{i}"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_poecal"))
            .args(["run", "-q", "--out", s(&out)])
            .current_dir(root())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(delay_ms));
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        // Whatever was written is a complete table or nothing (no temporary file survives
        // the next run), and the rerun finishes the job.
        let (ok, _, e) = poecal_env(&["run", "-q", "--out", s(&out)], &[]);
        assert!(ok, "{e}");
        assert_eq!(hashes(&out), want, "after a kill at {delay_ms} ms");
        let leftovers: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
            .collect();
        assert!(leftovers.is_empty());
    }
}

#[test]
fn bad_pipelines_fail_before_any_stage_runs() {
    let d = tmp("bad");
    std::fs::create_dir_all(&d).unwrap();
    let good = std::fs::read_to_string(root().join("pipelines/default.toml"))
        .unwrap()
        .replace(
            "../datasets/pa10-sim/session.toml",
            s(&root().join("datasets/pa10-sim/session.toml")),
        );
    let cases = [
        (
            good.replace("kind = \"gross_error\"", "kind = \"gross_eror\""),
            "did you mean 'gross_error'",
        ),
        (
            good.replace("verify = 60, seed = 1", "verfy = 60, seed = 1"),
            "parameter 'verfy': unknown parameter (did you mean 'verify'?)",
        ),
        (
            good.replace(
                "uses = [\"pool\", \"selection\"]",
                "uses = [\"pool\", \"selektion\"]",
            ),
            "which no stage writes",
        ),
        (
            good.replace("writes = [\"gross_errors\"]", "writes = [\"selection\"]"),
            "is also written by",
        ),
        (
            good.replace("datasets/pa10-sim/session.toml", "datasets/nowhere/session.toml"),
            "nowhere/session.toml",
        ),
    ];
    for (i, (text, expect)) in cases.iter().enumerate() {
        let p = d.join(format!("p{i}.toml"));
        std::fs::write(&p, text).unwrap();
        let out = d.join(format!("out{i}"));
        let (ok, _, e) = poecal_env(&["run", s(&p), "--out", s(&out)], &[]);
        assert!(!ok, "case {i} should fail");
        assert!(e.contains(expect), "case {i}: {e}");
        if i < 4 {
            assert!(e.contains(&format!("p{i}.toml:")), "case {i} names the line: {e}");
        }
        assert!(!out.exists(), "case {i}: no output folder");
    }
    // Too few poses for the identifiable parameters: a clear stage error.
    let p = d.join("few.toml");
    std::fs::write(&p, good.replace("poses_per_set = 20", "poses_per_set = 5")).unwrap();
    let (ok, _, e) = poecal_env(&["run", s(&p), "--out", s(&d.join("few"))], &[]);
    assert!(
        !ok && e.contains("stage 'select'") && e.contains("at least 6 poses"),
        "{e}"
    );
}

#[test]
fn paper_pipeline_writes_table1() {
    let out = tmp("paper");
    let (ok, o, e) = poecal_env(&["run", "pipelines/paper.toml", "--out", s(&out), "-q"], &[]);
    assert!(ok, "{e}");
    assert!(
        o.contains("paper_table1") && o.contains("G-Optimality") && o.contains("50 Random Pose"),
        "{o}"
    );
    let t = poecal::table::read_table(&out.join("paper_table1.parquet")).unwrap();
    assert_eq!(t.height(), 5);
    let ver = poecal::table::f64_column(&t, "verification_pos_err_mm", Path::new("t")).unwrap();
    // Calibration lowers the error far below the ~2 mm of the registered nominal model.
    assert!(ver.iter().all(|v| *v > 0.01 && *v < 1.0), "{ver:?}");
    let e2 = poecal::table::read_table(&out.join("exp2_summary.parquet")).unwrap();
    assert_eq!(e2.height(), 49 + 7);
    let (ok, o, _) = poecal_env(&["tables", s(&out)], &[]);
    assert!(
        ok && o.contains("paper_table1: 5 rows") && o.contains("poecal.schema_version = 1"),
        "{o}"
    );
    let (ok, o, _) = poecal_env(&["stages"], &[]);
    assert!(
        ok && o.contains("register") && o.contains("param verify (usize) = 60"),
        "{o}"
    );
}

#[test]
fn smr_session_calibrates_with_a_tool_offset() {
    let out = tmp("smr");
    let (ok, o, e) = poecal_env(
        &[
            "run",
            "--session",
            "datasets/pa10-sim-smr/session.toml",
            "--out",
            s(&out),
            "--set",
            "split.verify=12",
            "--set",
            "register.tool_offset=true",
            "-q",
        ],
        &[],
    );
    assert!(ok, "{e}");
    let (nominal, calibrated) = (
        summary_dp(&out, "verification", "nominal"),
        summary_dp(&out, "verification", "calibrated"),
    );
    assert!(calibrated < 5e-4 && nominal > 10.0 * calibrated, "{o}");
}
