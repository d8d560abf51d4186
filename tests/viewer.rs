//! The Rerun recording of a pipeline run, read back with the pinned Rerun CLI
//! (`rerun rrd verify` and `rerun rrd print` of PyPI rerun-sdk==0.36.2; `.ci/run` installs it
//! and sets POECAL_RERUN_BIN).
#![cfg(feature = "viewer")]

mod common;
use common::{poecal, s, tmp};
use std::collections::BTreeMap;
use std::process::Command;

fn rerun_bin() -> Option<String> {
    if let Ok(b) = std::env::var("POECAL_RERUN_BIN") {
        return Some(b);
    }
    let ok = Command::new("rerun")
        .args(["rrd", "--help"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    ok.then(|| "rerun".to_string())
}

#[test]
fn default_run_writes_a_recording_the_pinned_viewer_reads() {
    let out = tmp("rrd");
    let (ok, _, e) = poecal(&["run", "--out", s(&out), "-q"]);
    assert!(ok, "{e}");
    let rrd = out.join("recording.rrd");
    let size = std::fs::metadata(&rrd).map(|m| m.len()).unwrap_or(0);
    assert!(size > 100_000, "recording.rrd is missing or tiny ({size} bytes)");
    let Some(bin) = rerun_bin() else {
        assert!(
            std::env::var("CI").is_err(),
            "CI must provide the rerun CLI (POECAL_RERUN_BIN)"
        );
        eprintln!(
            "note: no rerun CLI found (pip install rerun-sdk==0.36.2 or set POECAL_RERUN_BIN); checked the file only"
        );
        return;
    };
    let v = Command::new(&bin)
        .args(["rrd", "verify", s(&rrd)])
        .output()
        .unwrap();
    assert!(
        v.status.success(),
        "rerun rrd verify failed: {}",
        String::from_utf8_lossy(&v.stderr)
    );
    // Rows per entity from `rerun rrd print` ("Chunk(…) with N rows (…) - /path - data columns: …").
    let p = Command::new(&bin)
        .args(["rrd", "print", s(&rrd)])
        .output()
        .unwrap();
    assert!(p.status.success());
    let text = String::from_utf8_lossy(&p.stdout);
    let mut rows: BTreeMap<String, usize> = BTreeMap::new();
    for line in text.lines().filter(|l| l.starts_with("Chunk(")) {
        let n: usize = line
            .split(" with ")
            .nth(1)
            .and_then(|x| x.split(' ').next())
            .and_then(|x| x.parse().ok())
            .unwrap();
        let path = line.split(" - ").nth(1).unwrap().to_string();
        *rows.entry(path).or_default() += n;
    }
    let table_rows = |t: &str| {
        poecal::table::read_table(&out.join(format!("{t}.parquet")))
            .unwrap()
            .height()
    };
    let valid_tracker = {
        let t = poecal::table::read_table(&out.join("tracker.parquet")).unwrap();
        t.column("valid")
            .unwrap()
            .bool()
            .unwrap()
            .iter()
            .filter(|v| *v == Some(true))
            .count()
    };
    let expect = [
        ("/raw/joints/q_1", table_rows("joints")),
        ("/raw/joints/q_7", table_rows("joints")),
        ("/cell/tracker/samples", valid_tracker),
        ("/cell/robot/nominal", table_rows("poses")),
        ("/cell/tracker/measured", table_rows("poses")),
        ("/cell/tracker", 1),
        ("/gross_error/err_pos_mm", table_rows("gross_errors")),
        (
            "/selection/selection_history/best",
            table_rows("selection_history"),
        ),
        (
            "/calibration/calibration_iterations/dP_mm",
            table_rows("calibration_iterations"),
        ),
        ("/calibration/parameters/corrections", 1),
        (
            "/verification/verification/calibrated_err_pos_mm",
            table_rows("verification"),
        ),
    ];
    for (path, n) in expect {
        assert_eq!(
            rows.get(path).copied(),
            Some(n),
            "{path}: rows in the recording vs the table"
        );
    }
    assert!(rows.contains_key("/log/run") && rows.contains_key("/log/quarantine"));
    let outliers = {
        let q = poecal::table::read_table(&out.join("poses_quarantine.parquet")).unwrap();
        q.column("reason")
            .unwrap()
            .str()
            .unwrap()
            .iter()
            .filter(|r| *r == Some("tracker_outlier"))
            .count()
    };
    assert!(outliers > 0);
    assert_eq!(
        rows.get("/cell/tracker/quarantined/poses_quarantine").copied(),
        Some(outliers),
        "quarantined samples in red"
    );
    assert!(
        rows.keys().any(|k| k.starts_with("/view/")) && rows.contains_key("/viewport"),
        "the blueprint is recorded"
    );
    // Timelines: the verbose print names each chunk's index columns.
    let pv = Command::new(&bin)
        .args(["rrd", "print", "-vv", s(&rrd)])
        .output()
        .unwrap();
    let verbose = String::from_utf8_lossy(&pv.stdout);
    for timeline in [
        "index_name: time",
        "index_name: pose",
        "index_name: generation",
        "index_name: iteration",
    ] {
        assert!(verbose.contains(timeline), "timeline missing: {timeline}");
    }
    // --rerun off writes none.
    let out2 = tmp("rrd-off");
    let (ok, _, e) = poecal(&["run", "--out", s(&out2), "-q", "--rerun", "off"]);
    assert!(ok, "{e}");
    assert!(!out2.join("recording.rrd").exists());
}
