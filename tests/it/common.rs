//! Helpers shared by the integration tests: run the binary, scratch folders, read summaries.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The repository root (tests run the binary from here).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs `poecal ARGS` with extra environment variables: (success, stdout, stderr).
pub fn poecal_env(args: &[&str], envs: &[(&str, &str)]) -> (bool, String, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_poecal"));
    c.args(args).current_dir(root());
    for (k, v) in envs {
        c.env(k, v);
    }
    let out = c.output().expect("run poecal");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs `poecal ARGS`.
pub fn poecal(args: &[&str]) -> (bool, String, String) {
    poecal_env(args, &[])
}

/// A fresh, empty scratch folder unique to this call (every module shares one test process,
/// so the process id alone does not tell two tests' folders apart).
pub fn tmp(tag: &str) -> PathBuf {
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!("poecal-it-{tag}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create scratch folder");
    d
}

/// A path as &str.
pub fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// Mean position error (m) of `model` (nominal, frames_only, calibrated) on `set`
/// (calibration, verification) in the `verification_summary` table of run folder `out`.
pub fn summary_dp(out: &Path, set: &str, model: &str) -> f64 {
    let p = out.join("verification_summary.parquet");
    let df = poecal::table::read_table(&p).expect("verification_summary");
    let vs = poecal::table::codec::VerificationSummary::decode(&df, &p).expect("decode");
    vs.get(set, model)
        .unwrap_or_else(|| panic!("no row ({set}, {model}) in {}", p.display()))
        .mean_pos_m
}

/// Poses of `set` in the `verification_summary` table of run folder `out`.
pub fn summary_n(out: &Path, set: &str) -> usize {
    let p = out.join("verification_summary.parquet");
    let df = poecal::table::read_table(&p).expect("verification_summary");
    let vs = poecal::table::codec::VerificationSummary::decode(&df, &p).expect("decode");
    vs.get(set, "calibrated").expect("calibrated row").n_poses
}
