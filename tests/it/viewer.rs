//! The Rerun recording of a pipeline run, read back and rendered with the pinned Rerun CLI
//! (`rerun rrd verify` and `rerun rrd print` of PyPI rerun-sdk==0.36.2; `.ci/run` installs it
//! and sets POECAL_RERUN_BIN).
#![cfg(feature = "viewer")]

use crate::common::{poecal, s, tmp};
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
    // The robot replay samples the joint log at 2 Hz (the first sample, then every sample
    // at least 0.5 s after the last one kept).
    let motion = {
        let j = poecal::table::read_table(&out.join("joints.parquet")).unwrap();
        let t = poecal::table::i64_column(&j, "t_ns", std::path::Path::new("joints")).unwrap();
        let mut next = i64::MIN;
        t.iter()
            .filter(|&&x| {
                let keep = x >= next;
                if keep {
                    next = x + 500_000_000;
                }
                keep
            })
            .count()
    };
    let verification_set = {
        let v = poecal::table::read_table(&out.join("verification.parquet")).unwrap();
        v.column("set")
            .unwrap()
            .str()
            .unwrap()
            .iter()
            .filter(|s| *s == Some("verification"))
            .count()
    };
    let poses = table_rows("poses");
    // Per-pose entities are on `time` and `pose`; series carry one static style row.
    let expect = [
        ("/joints/q_1", table_rows("joints") + poses),
        ("/joints/q_7", table_rows("joints") + poses),
        ("/cell/tracker/samples", valid_tracker),
        ("/cell/robot/nominal", motion + poses),
        ("/cell/robot/calibrated/main", motion + poses),
        ("/cell/tracker/measured", poses),
        ("/cell/pool", 1),
        ("/cell/selected/main", 1),
        ("/cell/verification/main", 1),
        ("/errors/gross_err_pos_mm", table_rows("gross_errors") + 1),
        ("/errors/main/verification/calibrated_mm", verification_set + 1),
        ("/selection/main/best", 1),
        ("/calibration/main/dP_mm", 1),
        ("/calibration/main/correction", 1),
    ];
    for (path, n) in expect {
        assert_eq!(
            rows.get(path).copied(),
            Some(n),
            "{path}: rows in the recording vs the table"
        );
    }
    assert!(rows.contains_key("/cell/tracker") && rows.contains_key("/cell/robot/gross_error"));
    for log in [
        "/log/run",
        "/log/quarantine",
        "/log/registration",
        "/log/selection/main",
        "/log/calibration/main",
    ] {
        assert!(rows.contains_key(log), "{log} missing");
    }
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
    // Exactly two timelines in the recording's data (the blueprint store has its own).
    let blueprint = [
        "/view/",
        "/container/",
        "/viewport",
        "/time_panel",
        "/blueprint_panel",
        "/selection_panel",
    ];
    let mut timelines = std::collections::BTreeSet::new();
    for chunk in verbose.split("Chunk(").skip(1) {
        let path = chunk
            .lines()
            .next()
            .and_then(|l| l.split(" - ").nth(1))
            .unwrap_or("");
        if blueprint.iter().any(|b| path.starts_with(b)) {
            continue;
        }
        for part in chunk.split("index_name: ").skip(1) {
            timelines.insert(part.split_whitespace().next().unwrap_or("").to_string());
        }
    }
    assert_eq!(
        timelines.into_iter().collect::<Vec<_>>(),
        ["pose", "time"],
        "a view can only show the active timeline: the data has exactly these two"
    );
    assert!(
        rows.keys().any(|k| k.ends_with("/TimeAxis")) && rows.keys().any(|k| k.ends_with("/EyeControls3D")),
        "views get the whole-timeline time axis and the 3D camera"
    );
    // --rerun off writes none.
    let out2 = tmp("rrd-off");
    let (ok, _, e) = poecal(&["run", "--out", s(&out2), "-q", "--rerun", "off"]);
    assert!(ok, "{e}");
    assert!(!out2.join("recording.rrd").exists());
}

/// Renders the default recording in the pinned viewer under Xvfb (Mesa's software Vulkan)
/// and checks what a user sees on open: every view of the layout shows data and none shows
/// an error. The probes are the layout's rectangles (`src/viewer/layout.rs`: columns 1 : 1.2,
/// left rows 3 : 1, right rows equal, the Fig. 4 row in three), inset so that a few pixels
/// of panel or title bar do not matter; "data" is coloured pixels that stand out from their
/// row's background (grid lines, axis labels and the 3D view's gradient are grey or blend
/// in), the log must show its lines, and the viewer's error icon red must be absent.
#[test]
fn default_recording_shows_data_in_every_view() {
    let (Some(bin), true) = (rerun_bin(), crate::screen::xvfb()) else {
        assert!(
            std::env::var("CI").is_err(),
            "CI must provide the rerun CLI and xvfb-run (see .ci/run)"
        );
        eprintln!(
            "note: no rerun CLI or no xvfb-run (apt-get install xvfb xauth mesa-vulkan-drivers; pip install rerun-sdk==0.36.2): recording not rendered"
        );
        return;
    };
    let out = tmp("rrd-shot");
    let (ok, _, e) = poecal(&["run", "--out", s(&out), "-q"]);
    assert!(ok, "{e}");
    let png = out.join("viewer-default.png");
    let mut child = Command::new("xvfb-run")
        .args([
            "-a",
            "-s",
            "-screen 0 3600x2400x24",
            &bin,
            "--new",
            "--bind",
            "127.0.0.1",
        ])
        .args(["--window-size", "1600x1000", "--screenshot-to", s(&png)])
        .arg(out.join("recording.rrd"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    // The viewer exits after the screenshot (0.36.2 panics on the way out; the PNG is written).
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed().as_secs() > 240 {
            let _ = child.kill();
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    assert!(png.exists(), "the viewer wrote no screenshot");
    if let Some(k) = crate::screen::keep(&png) {
        eprintln!("screenshot kept: {}", k.display());
    }
    let img = crate::screen::Image::read(&png);
    let (w, h) = (img.w as f64, img.h as f64);
    assert!(
        (w / h - 1.6).abs() < 0.01,
        "a 1600×1000 window ({}×{})",
        img.w,
        img.h
    );
    // Viewport: below the top bar (2.7 %), above the collapsed time panel (2.5 %).
    let (top, bottom) = (0.027, 0.975);
    let rh = (bottom - top) / 4.0;
    let left = 1.0 / 2.2;
    let fig4 = (1.0 - left) / 3.0;
    let views = [
        ("cell (3D)", 0.0, left, top, top + 3.0 * rh),
        ("run log", 0.0, left, top + 3.0 * rh, bottom),
        ("Fig. 6", left, 1.0, top, top + rh),
        ("Fig. 4 ΔP", left, left + fig4, top + rh, top + 2.0 * rh),
        (
            "Fig. 4 ΔR",
            left + fig4,
            left + 2.0 * fig4,
            top + rh,
            top + 2.0 * rh,
        ),
        ("corrections", left + 2.0 * fig4, 1.0, top + rh, top + 2.0 * rh),
        ("errors per pose", left, 1.0, top + 2.0 * rh, top + 3.0 * rh),
        ("joints", left, 1.0, top + 3.0 * rh, bottom),
    ];
    for (name, x0, x1, y0, y1) in views {
        // Inset: 8 % of the width each side; the title bar (3.5 % of the window) and 5 %.
        let dx = 0.08 * (x1 - x0);
        let r = (
            ((x0 + dx) * w) as usize,
            ((y0 + 0.035 + 0.05 * (y1 - y0)) * h) as usize,
            ((x1 - dx) * w) as usize,
            ((y1 - 0.05 * (y1 - y0)) * h) as usize,
        );
        let area = (r.2 - r.0) * (r.3 - r.1);
        if name == "run log" {
            let lines = img.text_lines(r);
            assert!(
                lines >= 5,
                "{name}: {lines} lines of text (header + log lines expected)"
            );
        } else {
            let data = img.data_pixels(r);
            assert!(
                data >= 60 && data as f64 > 5e-4 * area as f64,
                "{name} looks empty: {data} data pixels in {area}"
            );
        }
    }
    let red = img.red_pixels((0, 0, img.w - 1, img.h - 1));
    assert!(red < 20, "the viewer shows an error icon ({red} px of its red)");
}
