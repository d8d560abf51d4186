//! `report.html` of the default, paper and nightly runs: what the page holds (sections,
//! figures with drawn data, no scripts or network), and what headless Chromium renders
//! (every figure's rectangle found in the screenshot and drawn in colour). Without Chromium
//! (`apt-get install chromium`, or POECAL_CHROMIUM) the browser part is skipped with a
//! note; `.ci/run` installs it. POECAL_SCREENS=DIR keeps the screenshots.

use crate::common::{poecal, root, s, tmp};
use crate::screen::Image;
use poecal::table::codec::VerificationSummary;
use std::path::Path;

/// Checks the page text: the sections, one `<svg>` per figure with marks in it, no NaN
/// coordinates, no scripts, nothing fetched from elsewhere. Returns the number of figures.
fn check_html(html: &str, sections: &[&str]) -> usize {
    assert!(html.starts_with("<!DOCTYPE html>"));
    for id in sections {
        assert!(html.contains(&format!("<h2 id=\"{id}\"")), "section {id} missing");
    }
    let lower = html.to_lowercase();
    assert!(!lower.contains("<script"), "no JavaScript");
    for bad in [
        "src=\"http",
        "href=\"http",
        "url(http",
        "@import",
        "<link",
        "<img",
        "<iframe",
    ] {
        assert!(
            !lower.contains(bad),
            "the page loads something from elsewhere ({bad})"
        );
    }
    let n: usize = html
        .split("name=\"poecal-figures\" content=\"")
        .nth(1)
        .and_then(|x| x.split('"').next())
        .and_then(|x| x.parse().ok())
        .expect("figure count");
    let figs: Vec<&str> = html.split("<figure class=\"plot\"").skip(1).collect();
    assert_eq!(figs.len(), n);
    for (k, f) in figs.iter().enumerate() {
        let svg = f.split("</figure>").next().unwrap();
        assert!(svg.contains("<svg"), "figure {k} has no svg");
        let marks =
            svg.matches("<rect").count() + svg.matches("<circle").count() + svg.matches("<polyline").count();
        assert!(marks > 5, "figure {k} draws almost nothing ({marks} marks)");
        assert!(
            !svg.contains("NaN") && !svg.contains("inf\""),
            "figure {k} has non-finite coordinates"
        );
    }
    n
}

/// Renders the page in Chromium and checks that each of its `n` figures is on the
/// screenshot (its border colour rgb(200,200,100+k)), of a plausible size, with content
/// and coloured data inside. Skipped with a note without Chromium.
fn check_in_browser(html: &Path, n: usize, tag: &str, height: u32) {
    let Some(chrome) = crate::screen::chromium() else {
        assert!(
            std::env::var("CI").is_err(),
            "CI must provide chromium (see .ci/run)"
        );
        eprintln!(
            "note: no chromium (apt-get install chromium, or POECAL_CHROMIUM): {tag} report not rendered"
        );
        return;
    };
    let png = html.with_file_name(format!("report-{tag}.png"));
    crate::screen::browser_shot(&chrome, html, &png, 1400, height);
    if let Some(k) = crate::screen::keep(&png) {
        eprintln!("screenshot kept: {}", k.display());
    }
    let img = Image::read(&png);
    for k in 0..n {
        let border = [200, 200, (100 + k) as u8];
        let Some(((x0, y0, x1, y1), count)) = img.bbox_of(border) else {
            panic!(
                "{tag}: figure {k} is not on the screenshot (page taller than {height} px, or not rendered)"
            );
        };
        let (w, h) = (x1 - x0, y1 - y0);
        assert!(w > 300 && h > 150, "{tag}: figure {k} is {w}×{h} px");
        assert!(
            count as f64 > 1.5 * (w + h) as f64,
            "{tag}: figure {k}'s border is broken ({count} px)"
        );
        let (ink, colored) = img.content((x0 + 3, y0 + 3, x1 - 3, y1 - 3), [255, 255, 255], 40);
        assert!(
            ink > 0.02,
            "{tag}: figure {k} is nearly blank ({:.1} % ink)",
            ink * 100.0
        );
        assert!(
            colored > 80,
            "{tag}: figure {k} has no coloured data ({colored} px)"
        );
    }
}

#[test]
fn default_run_writes_a_report_with_its_figures() {
    let out = tmp("report-default");
    let (ok, o, e) = poecal(&["run", "--out", s(&out), "-q", "--rerun", "off"]);
    assert!(ok, "{e}");
    assert!(o.contains("report: "), "{o}");
    let path = out.join("report.html");
    let html = std::fs::read_to_string(&path).unwrap();
    let n = check_html(
        &html,
        &[
            "summary",
            "fig4",
            "fig6",
            "selection",
            "residuals",
            "parameters",
            "quarantine",
        ],
    );
    // The three-level chart, Fig. 4 ×2, Fig. 6, joint coverage, 2 histograms, 2 per-pose
    // charts, 2 parameter charts, quarantine (no "index vs random sets": the default
    // strategy, exchange, has no random generation 0 to compare with; the paper run's GA has).
    assert_eq!(n, 12, "figures of the default report");
    assert!(html.contains("G-optimality") && html.contains("tracker_status"));
    check_levels(&out, &html);
    check_iteration_axes(&html);
    check_in_browser(&path, n, "default", 4200);
}

/// The summary shows the three models' numbers (the verification summary's, through its
/// codec), says what iteration 0 of Fig. 4 is, how the solver stopped, and whether the full
/// calibration beats frames only on the held-out poses.
fn check_levels(out: &Path, html: &str) {
    let path = out.join("verification_summary.parquet");
    let df = poecal::table::read_table(&path).unwrap();
    let vs = VerificationSummary::decode(&df, &path).unwrap();
    for set in ["calibration", "verification"] {
        for model in ["nominal", "frames_only", "calibrated"] {
            let d = vs.get(set, model).unwrap_or_else(|| panic!("{set} {model}"));
            assert!(
                html.contains(&format!("<td>{:.4}</td>", d.mean_pos_m * 1e3)),
                "{set} ΔP {model} in the summary table"
            );
        }
    }
    let summary = html.split("<h2 id=\"summary\"").nth(1).unwrap();
    let summary = summary.split("<h2 ").next().unwrap();
    assert!(summary.contains("<th>ΔP frames only (mm)</th>"));
    let (cal, fo) = (
        vs.get("verification", "calibrated").unwrap().mean_pos_m,
        vs.get("verification", "frames_only").unwrap().mean_pos_m,
    );
    if cal >= fo {
        assert!(
            summary.contains("class=\"note warn\"") && summary.contains("does not beat frames only"),
            "a calibration no better than frames only on the held-out poses is flagged"
        );
    } else {
        assert!(summary.contains("better than frames only") && !summary.contains("does not beat"));
    }
    let fig4 = html.split("<h2 id=\"fig4\"").nth(1).unwrap();
    assert!(
        fig4.contains("iteration 0 (") && fig4.contains("registered in closed form"),
        "Fig. 4 says what iteration 0 is"
    );
    assert!(
        fig4.contains("converged (") || fig4.contains("class=\"note warn\""),
        "Fig. 4 says how the solver stopped"
    );
}

/// The tick labels of an SVG: (text-anchor, label) of each `<text>` that is a number.
fn tick_labels(svg: &str) -> Vec<(String, f64)> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let anchor = t.split("text-anchor=\"").nth(1)?.split('"').next()?.to_string();
            let label = t.split_once('>')?.1.split("</text>").next()?.trim();
            Some((anchor, label.parse::<f64>().ok()?))
        })
        .collect()
}

/// Fig. 4's charts: labelled y ticks (at least three, whatever the range) and whole-number
/// iterations only on the x axis.
fn check_iteration_axes(html: &str) {
    let fig4 = html.split("<h2 id=\"fig4\"").nth(1).unwrap();
    let fig4 = fig4.split("<h2 ").next().unwrap();
    let charts: Vec<&str> = fig4.split("<figure class=\"plot\"").skip(1).collect();
    assert!(!charts.is_empty());
    for svg in charts {
        let labels = tick_labels(svg);
        let y = labels.iter().filter(|l| l.0 == "end").count();
        assert!(y >= 3, "Fig. 4: {y} labelled y ticks: {labels:?}");
        let x: Vec<f64> = labels.iter().filter(|l| l.0 == "middle").map(|l| l.1).collect();
        assert!(x.len() >= 2, "Fig. 4: x ticks {labels:?}");
        assert!(
            x.iter().all(|v| v.fract() == 0.0),
            "Fig. 4: an iteration tick is not a whole number: {x:?}"
        );
    }
}

#[test]
fn lab_set_report_labels_its_axes_and_shows_the_three_levels() {
    // A lab's 23 poses, residuals of a real arm (0.5–3 mm): Fig. 4 stays within one decade.
    let out = tmp("report-lab");
    let (ok, _, e) = poecal(&[
        "run",
        "pipelines/ur10.toml",
        "--session",
        "datasets/arm6-lab/session.toml",
        "--out",
        s(&out),
        "-q",
        "--rerun",
        "off",
    ]);
    assert!(ok, "{e}");
    let path = out.join("report.html");
    let html = std::fs::read_to_string(&path).unwrap();
    let n = check_html(
        &html,
        &["summary", "fig4", "selection", "residuals", "parameters"],
    );
    check_levels(&out, &html);
    check_iteration_axes(&html);
    check_in_browser(&path, n, "lab", 4200);
}

#[test]
fn paper_run_reports_fig5_and_table1_beside_the_paper() {
    let out = tmp("report-paper");
    let (ok, _, e) = poecal(&[
        "run",
        "pipelines/paper.toml",
        "--out",
        s(&out),
        "-q",
        "--rerun",
        "off",
    ]);
    assert!(ok, "{e}");
    let path = out.join("report.html");
    let html = std::fs::read_to_string(&path).unwrap();
    let n = check_html(&html, &["summary", "fig4", "fig6", "fig5", "table1"]);
    assert!(
        html.contains("49 random sets over 7 sizes"),
        "Fig. 5 has every set"
    );
    // The paper's Table 1 numbers beside ours.
    assert!(html.contains("3.3743") && html.contains("4.9626"));
    for t in ["ga_O1", "ga_O2", "ga_O3", "ga_O4"] {
        assert!(html.contains(&format!("{t}: ")), "Fig. 6 of {t}");
    }
    check_in_browser(&path, n, "paper", 5400);
}

#[test]
fn nightly_report_flags_worse_sessions_and_lists_failures() {
    let f = tmp("report-fleet-in");
    copy(&root().join("datasets/fleet"), &f);
    let model = root().join("datasets/models/pa10.toml");
    for p in glob_sessions(&f) {
        let text = std::fs::read_to_string(&p)
            .unwrap()
            .replace("../../../../models/pa10.toml", s(&model));
        std::fs::write(&p, text).unwrap();
    }
    let bad = f.join("robot=pa10-02/date=2026-12-02/session=a/joints.csv");
    std::fs::write(&bad, "this is not a joint log\n").unwrap();
    let out = tmp("report-fleet");
    let (ok, o, _) = poecal(&[
        "run",
        "pipelines/nightly.toml",
        "--sessions",
        s(&f),
        "--out",
        s(&out),
        "-q",
    ]);
    assert!(!ok && o.contains("1 failed"), "{o}");
    let path = out.join("report.html");
    let html =
        std::fs::read_to_string(&path).expect("the nightly report is written even when a session failed");
    let n = check_html(&html, &["drift", "failed", "quarantine"]);
    assert_eq!(n, 3, "one drift chart per robot and the quarantine chart");
    let failed = html.split("<h2 id=\"failed\"").nth(1).unwrap();
    assert!(
        failed.contains("2026-12-02") && failed.contains("missing column"),
        "the failure and its error"
    );
    // The flagged rows: calibrated ΔP above the robot's previous session with a result.
    let df = poecal::fleet::read_dataset(&out, "sessions").unwrap();
    let col = |c: &str| -> Vec<String> {
        df.column(c)
            .unwrap()
            .str()
            .unwrap()
            .iter()
            .map(|x| x.unwrap().to_string())
            .collect()
    };
    let dp: Vec<f64> = df
        .column("dp_after_m")
        .unwrap()
        .f64()
        .unwrap()
        .iter()
        .map(|x| x.unwrap_or(f64::NAN))
        .collect();
    let mut rows: Vec<(String, String, f64)> = (0..df.height())
        .map(|k| (col("robot")[k].clone(), col("date")[k].clone(), dp[k]))
        .collect();
    rows.sort_by(|a, b| (&a.0, &a.1).cmp(&(&b.0, &b.1)));
    let mut expect = 0;
    let mut prev: Option<(String, f64)> = None;
    for (robot, _, v) in &rows {
        if v.is_finite() {
            if let Some((r, p)) = &prev
                && r == robot
                && v > p
            {
                expect += 1;
            }
            prev = Some((robot.clone(), *v));
        }
    }
    let flagged = html.matches("worse than the previous session</td>").count();
    assert_eq!(flagged, expect, "flagged sessions");
    check_in_browser(&path, n, "nightly", 2000);
}

fn copy(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap().flatten() {
        let (p, to) = (e.path(), dst.join(e.file_name()));
        if p.is_dir() {
            copy(&p, &to);
        } else {
            std::fs::copy(&p, &to).unwrap();
        }
    }
}

fn glob_sessions(d: &Path) -> Vec<std::path::PathBuf> {
    poecal::fleet::discover(d)
        .unwrap()
        .into_iter()
        .map(|r| r.dir.join("session.toml"))
        .collect()
}
