//! The page of a nightly dataset: per robot, the verification error over dates with the
//! sessions that got worse than the robot's previous session flagged; failed sessions with
//! their error; quarantine counts per robot and reason.

use super::ReportError;
use super::folder::read_dataset;
use super::html::Page;
use super::plot::{self, CALIBRATED, Chart, Kind, NOMINAL, Series, num};
use crate::table::codec::columns::{Quarantine, Sessions};
use std::collections::BTreeMap;
use std::path::Path;

/// One session's row of the `sessions` dataset.
struct Row {
    date: String,
    session: String,
    status: String,
    reason: String,
    n_poses: i64,
    n_quarantined: i64,
    dp_before: f64,
    dp_after: f64,
    dr_after: f64,
}

fn rows_by_robot(out: &Path) -> Result<BTreeMap<String, Vec<Row>>, ReportError> {
    let parts = read_dataset::<Sessions>(out, "sessions")?;
    if parts.is_empty() {
        return Err(ReportError::Empty(out.join("sessions").display().to_string()));
    }
    let mut out: BTreeMap<String, Vec<Row>> = BTreeMap::new();
    let key = |keys: &BTreeMap<String, String>, k: &str| keys.get(k).cloned().unwrap_or_default();
    for (keys, t) in parts {
        for k in 0..t.status.len() {
            out.entry(key(&keys, "robot")).or_default().push(Row {
                date: key(&keys, "date"),
                session: key(&keys, "session"),
                status: t.status[k].clone(),
                reason: t.reason[k].clone(),
                n_poses: t.n_poses[k],
                n_quarantined: t.n_quarantined[k],
                dp_before: t.dp_before_m[k].unwrap_or(f64::NAN),
                dp_after: t.dp_after_m[k].unwrap_or(f64::NAN),
                dr_after: t.dr_after_rad[k].unwrap_or(f64::NAN),
            });
        }
    }
    for v in out.values_mut() {
        v.sort_by(|x, y| (&x.date, &x.session).cmp(&(&y.date, &y.session)));
    }
    Ok(out)
}

/// Indices of the sessions whose calibrated error is above the previous session's that has one.
fn got_worse(rows: &[Row]) -> Vec<bool> {
    let mut prev: Option<f64> = None;
    rows.iter()
        .map(|r| {
            let worse = r.dp_after.is_finite() && prev.is_some_and(|p| r.dp_after > p);
            if r.dp_after.is_finite() {
                prev = Some(r.dp_after);
            }
            worse
        })
        .collect()
}

pub fn page(out: &Path) -> Result<String, ReportError> {
    let robots = rows_by_robot(out)?;
    let mut p = Page::new();
    p.h1(&format!("poecal nightly report — {}", out.display()));
    let all: Vec<&Row> = robots.values().flatten().collect();
    let count = |s: &str| all.iter().filter(|r| r.status == s).count();
    p.note(&format!(
        "{} robots, {} sessions: {} ok, {} skipped (unchanged), {} failed. Self-contained page: inline SVG, no scripts.",
        robots.len(),
        all.len(),
        count("ok"),
        count("skipped"),
        count("failed")
    ));
    p.h2("drift", "Verification error per robot over dates");
    p.note("Mean position error on each session's verification poses, nominal and calibrated model; a large red dot marks a session whose calibrated error is larger than the robot's previous session's (red rows below).");
    let mut svgs = Vec::new();
    for (robot, rows) in &robots {
        svgs.push(drift_chart(robot, rows)?);
    }
    p.figures(svgs);
    for (robot, rows) in &robots {
        let worse = got_worse(rows);
        let t: Vec<(bool, Vec<String>)> = rows
            .iter()
            .zip(&worse)
            .map(|(r, w)| {
                let mm = |v: f64| {
                    if v.is_finite() {
                        format!("{:.4}", v * 1e3)
                    } else {
                        "–".into()
                    }
                };
                (
                    *w,
                    vec![
                        r.date.clone(),
                        r.session.clone(),
                        r.status.clone(),
                        r.n_poses.to_string(),
                        r.n_quarantined.to_string(),
                        mm(r.dp_before),
                        mm(r.dp_after),
                        if r.dr_after.is_finite() {
                            format!("{:.6}", r.dr_after)
                        } else {
                            "–".into()
                        },
                        if *w {
                            "worse than the previous session".into()
                        } else {
                            String::new()
                        },
                    ],
                )
            })
            .collect();
        p.note(&format!("robot {robot}"));
        p.table(
            &[
                "date",
                "session",
                "status",
                "poses",
                "quarantined",
                "ΔP before (mm)",
                "ΔP after (mm)",
                "ΔR after (rad)",
                "flag",
            ],
            &t,
            3,
        );
    }
    failed(&mut p, &robots);
    quarantine(&mut p, out)?;
    Ok(p.finish(&format!("poecal nightly report {}", out.display())))
}

fn drift_chart(robot: &str, rows: &[Row]) -> Result<String, ReportError> {
    let worse = got_worse(rows);
    let mut c = Chart::new(
        format!("{robot}: verification ΔP"),
        "session date",
        "ΔP (mm, log)",
    );
    c.log_y = true;
    c.x_names = rows.iter().map(|r| r.date.clone()).collect();
    let pts = |f: &dyn Fn(&Row) -> f64| -> Vec<(f64, f64)> {
        rows.iter()
            .enumerate()
            .map(|(k, r)| (k as f64, f(r) * 1e3))
            .collect()
    };
    c.series.push(Series::new(
        "nominal",
        NOMINAL,
        Kind::LineMarkers,
        pts(&|r| r.dp_before),
    ));
    c.series.push(Series::new(
        "calibrated",
        CALIBRATED,
        Kind::LineMarkers,
        pts(&|r| r.dp_after),
    ));
    let flagged: Vec<(f64, f64)> = rows
        .iter()
        .enumerate()
        .filter(|(k, _)| worse[*k])
        .map(|(k, r)| (k as f64, r.dp_after * 1e3))
        .collect();
    if !flagged.is_empty() {
        c.series.push(Series::new(
            format!("got worse ({})", flagged.len()),
            plot::RGBColor(230, 0, 0),
            Kind::Markers(7),
            flagged,
        ));
    }
    let failed = rows.iter().filter(|r| r.status == "failed").count();
    if failed > 0 {
        c.title = format!("{} — {failed} failed", c.title);
    }
    plot::xy(&c)
}

fn failed(p: &mut Page, robots: &BTreeMap<String, Vec<Row>>) {
    p.h2("failed", "Failed sessions");
    let rows: Vec<(bool, Vec<String>)> = robots
        .iter()
        .flat_map(|(robot, rows)| {
            rows.iter().filter(|r| r.status == "failed").map(move |r| {
                (
                    true,
                    vec![robot.clone(), r.date.clone(), r.session.clone(), r.reason.clone()],
                )
            })
        })
        .collect();
    if rows.is_empty() {
        p.note("No session failed.");
    } else {
        p.table(&["robot", "date", "session", "error"], &rows, 4);
    }
}

fn quarantine(p: &mut Page, out: &Path) -> Result<(), ReportError> {
    let mut counts: BTreeMap<(String, String), usize> = BTreeMap::new();
    for t in ["quarantine", "poses_quarantine"] {
        for (keys, q) in read_dataset::<Quarantine>(out, t)? {
            let robot = keys.get("robot").cloned().unwrap_or_default();
            for reason in q.reason {
                *counts.entry((robot.clone(), reason)).or_default() += 1;
            }
        }
    }
    p.h2("quarantine", "Quarantine counts per robot and reason");
    if counts.is_empty() {
        p.note("Nothing was quarantined.");
        return Ok(());
    }
    let rows: Vec<(bool, Vec<String>)> = counts
        .iter()
        .map(|((r, q), n)| (false, vec![r.clone(), q.clone(), n.to_string()]))
        .collect();
    p.table(&["robot", "reason", "rows"], &rows, 2);
    let reasons: Vec<String> = counts
        .keys()
        .map(|k| k.1.clone())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let robots: Vec<String> = counts
        .keys()
        .map(|k| k.0.clone())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let mut c = Chart::new("quarantined rows by reason", "", "rows (log)");
    c.log_y = true;
    c.y_integer = true;
    c.x_names = reasons.clone();
    c.size = (560, 300);
    let w = 0.8 / robots.len() as f64;
    for (j, robot) in robots.iter().enumerate() {
        let pts = reasons
            .iter()
            .enumerate()
            .filter_map(|(k, q)| {
                counts.get(&(robot.clone(), q.clone())).map(|n| {
                    (
                        k as f64 + (j as f64 - (robots.len() as f64 - 1.0) / 2.0) * w,
                        *n as f64,
                    )
                })
            })
            .collect();
        c.series
            .push(Series::new(robot.clone(), plot::color(j), Kind::Bars(w), pts));
    }
    p.figures(vec![plot::xy(&c)?]);
    p.note(&format!(
        "Totals: {}.",
        robots
            .iter()
            .map(|r| format!(
                "{r} {}",
                num(counts
                    .iter()
                    .filter(|(k, _)| &k.0 == r)
                    .map(|(_, n)| *n as f64)
                    .sum())
            ))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    Ok(())
}
