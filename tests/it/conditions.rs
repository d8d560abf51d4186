//! Hostile conditions through the CLI: two runs on one output folder at once, and a file
//! size limit (`ulimit -f`, a disk that fills up) in the middle of a run. Either way no
//! table is half-written, no temporary is left, and a rerun finishes the job with the
//! tables of an undisturbed run.

use crate::common::{poecal, root, s, tmp};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

/// Every file under `dir` (relative name → bytes), except the ones whose bytes legitimately
/// differ between runs (the lock file's timestamps, the recording, the report).
fn tables(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        if n.ends_with(".parquet") {
            m.insert(n, std::fs::read(e.path()).unwrap());
        }
    }
    m
}

fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect()
}

fn run_into(out: &Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_poecal"))
        .args(["run", "--out", s(out), "--rerun", "off", "-q"])
        .current_dir(root())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn two_runs_on_one_folder_and_a_full_disk_lose_nothing() {
    let d = tmp("conditions");
    let reference = d.join("reference");
    let (ok, so, se) = poecal(&["run", "--out", s(&reference), "--rerun", "off", "-q"]);
    assert!(ok, "{so}{se}");
    let want = tables(&reference);
    assert!(want.len() >= 15, "{:?}", want.keys());

    // Two runs at once on one folder: the second waits for the first's folder lock.
    let both = d.join("both");
    let (a, b) = (run_into(&both), run_into(&both));
    for c in [a, b] {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(tables(&both), want, "two concurrent runs changed the tables");
    assert!(temporaries(&both).is_empty(), "{:?}", temporaries(&both));

    // A file size limit of 64 kB: the first table larger than that fails with an error
    // naming it; nothing half-written is left, and a rerun without the limit completes.
    let full = d.join("full");
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -f 128; exec '{}' run --out '{}' --rerun off -q",
            env!("CARGO_BIN_EXE_poecal"),
            s(&full)
        ))
        .current_dir(root())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "the run under ulimit -f succeeded: {err}");
    assert!(err.contains(".parquet") && err.contains("too large"), "{err}");
    assert!(temporaries(&full).is_empty(), "{:?}", temporaries(&full));
    let before_rerun = tables(&full).len();
    for (name, bytes) in tables(&full) {
        // What is there is complete: the same bytes as the undisturbed run's table.
        assert_eq!(
            Some(&bytes),
            want.get(&name),
            "{name} differs after the failed run"
        );
    }
    let (ok, so, se) = poecal(&["run", "--out", s(&full), "--rerun", "off", "-q"]);
    assert!(ok, "{so}{se}");
    assert_eq!(tables(&full), want, "the rerun after a full disk differs");
    println!(
        "full disk: {} tables written before the error: {}",
        before_rerun,
        err.lines().next().unwrap_or("")
    );
}
