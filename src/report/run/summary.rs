//! The run summary: poses and registration, the three levels (nominal, frames only,
//! calibrated) on the calibration and held-out poses as a table and a chart, and the
//! verdict on the held-out poses.

use super::super::ReportError;
use super::super::folder::{Folder, load};
use super::super::html::Page;
use super::super::plot::{self, Chart, Kind, Series, num};
use super::LEVELS;
use crate::table::codec::columns::{Poses, Quarantine, Selection};
use crate::table::codec::{Registration, RunSummary, VerificationSummary};
use std::collections::BTreeMap;

/// How the page names a pose set.
pub(super) fn set_label(set: &str) -> &'static str {
    if set == "verification" {
        "held-out (verification)"
    } else {
        "calibration"
    }
}

/// A calibration that does not beat frames only at the poses it did not see: (calibrated,
/// frames only) mean ΔP on the verification poses.
fn no_better_than_frames(s: &VerificationSummary) -> Option<(f64, f64)> {
    let (c, fo) = (
        s.get("verification", "calibrated")?,
        s.get("verification", "frames_only")?,
    );
    (c.mean_pos_m >= fo.mean_pos_m).then_some((c.mean_pos_m, fo.mean_pos_m))
}

/// What a calibration that does not beat frames only at held-out poses means.
const NOT_BETTER: &str = "the link corrections fitted the calibration poses (their noise, or errors the model cannot describe) and do not carry over. \
     Frames only is the better model here; more calibration poses, or poses spread wider, may change that.";

pub(super) fn mm(x: f64) -> String {
    if x.is_finite() {
        format!("{:.4}", x * 1e3)
    } else {
        "—".into()
    }
}

pub(super) fn summary(
    p: &mut Page,
    f: &Folder,
    h: &BTreeMap<String, VerificationSummary>,
    primary: &str,
) -> Result<(), ReportError> {
    p.h2("summary", "Run summary");
    counts(p, f)?;
    let said = held_out_verdict(p, f)?;
    let rows = level_rows(f, h)?;
    p.table(
        &[
            "run",
            "strategy",
            "index of the set",
            "poses",
            "n",
            "ΔP nominal (mm)",
            "ΔP frames only (mm)",
            "ΔP calibrated (mm)",
            "ΔR nominal (rad)",
            "ΔR frames only (rad)",
            "ΔR calibrated (rad)",
            "predicted σ_P (calibrated)",
        ],
        &rows,
        4,
    );
    p.note(
        "Three models, mean deviations over each pose set: nominal — the model as given (no frame fitted); \
         frames only — its base and tool frames fitted to the calibration poses, the links as given: what a correct set-up gives without calibrating; \
         calibrated — the full calibration. The held-out (verification) poses were used by neither fit.",
    );
    p.note(
        "σ_P: the calibrated model's predicted 1σ position uncertainty, mean over the set, from the parameter covariance and the residual no parameter explains; \
         the share of the set's errors within 2σ_P says how honest that error bar is (— without calibrate's parameter_covariance).",
    );
    for (run, s) in h {
        if let Some((c, fo)) = no_better_than_frames(s)
            && said != Some((c, fo))
        {
            p.warn(&format!(
                "{run}: on the held-out poses the full calibration ({} mm) does not beat frames only ({} mm); {NOT_BETTER}",
                mm(c),
                mm(fo)
            ));
        }
    }
    if let Some(s) = h.get(primary) {
        p.figures(vec![levels_chart(s, primary)?]);
    }
    let families = f
        .runs("verification_summary")
        .values()
        .filter(|e| f.in_family(e))
        .count();
    if families > 0 {
        p.note(&format!(
            "{families} more runs belong to matrix families (Fig. 5 below)."
        ));
    }
    Ok(())
}

/// Poses found and quarantined, and the registration residual. The quarantine tables are
/// told apart by the stage that wrote them (the lock): the poses stage's holds the dwells it
/// set aside, the others the rows set aside at ingest.
fn counts(p: &mut Page, f: &Folder) -> Result<(), ReportError> {
    let mut lines = Vec::new();
    if let Some(poses) = f.one("poses") {
        let poses: Poses = load(&poses.path)?;
        let (mut dwells, mut ingest) = (0, 0);
        for e in f.entries.iter().filter(|e| e.kind == "quarantine") {
            let q: Quarantine = load(&e.path)?;
            let by_poses = match f.producer(&e.name) {
                Some(stage) => stage == "poses",
                None => q.source.iter().any(|s| s == "poses"),
            };
            if by_poses {
                dwells += q.source.iter().filter(|s| *s == "poses").count();
            } else {
                ingest += q.source.len();
            }
        }
        lines.push(format!(
            "poses: {} found, {dwells} dwells quarantined; {ingest} rows quarantined at ingest",
            poses.pose_id.len()
        ));
    }
    if let Some(e) = f.one("registration") {
        let r: Registration = load(&e.path)?;
        lines.push(format!(
            "registration (nominal FK vs measured): RMS {} mm, max {} mm over {} poses",
            num(r.rms_residual_m * 1e3),
            num(r.max_residual_m * 1e3),
            r.n_poses
        ));
    }
    for l in lines {
        p.note(&l);
    }
    Ok(())
}

/// The pipeline's own summary (`run_summary`): the three levels on the held-out poses and
/// whether the full calibration beats frames only there (warned about when not: the
/// (calibrated, frames only) it said, so the per-run warning is not repeated).
fn held_out_verdict(p: &mut Page, f: &Folder) -> Result<Option<(f64, f64)>, ReportError> {
    // The pipeline's own summary (stage summary): the three levels on the held-out poses,
    // and whether the full calibration beats frames only there.
    let mut said: Option<(f64, f64)> = None;
    if let Some(e) = f.one("run_summary") {
        let rs: RunSummary = load(&e.path)?;
        if let Some(v) = rs.verification {
            let line = format!(
                "On the {} held-out (verification) poses, mean ΔP: nominal {} mm, frames only {}, calibrated {} mm",
                v.n_poses,
                mm(v.before.mean_pos_m),
                v.frames_only
                    .map_or("—".to_string(), |d| format!("{} mm", mm(d.mean_pos_m))),
                mm(v.after.mean_pos_m),
            );
            match v.frames_only {
                Some(fo) if v.after.mean_pos_m >= fo.mean_pos_m => {
                    said = Some((v.after.mean_pos_m, fo.mean_pos_m));
                    p.warn(&format!(
                        "{line}: the full calibration does not beat frames only at poses it did not see; {NOT_BETTER}"
                    ));
                }
                Some(fo) => p.note(&format!(
                    "{line}: the full calibration is {:.1}× better than frames only at poses it did not see.",
                    fo.mean_pos_m / v.after.mean_pos_m
                )),
                None => p.note(&format!("{line}.")),
            }
        }
    }
    Ok(said)
}

/// One table row per run and pose set: strategy, index, the three levels' ΔP and ΔR, σ_P;
/// flagged when the calibration does not beat frames only at the held-out poses.
fn level_rows(
    f: &Folder,
    h: &BTreeMap<String, VerificationSummary>,
) -> Result<Vec<(bool, Vec<String>)>, ReportError> {
    let mut rows = Vec::new();
    for (run, s) in h {
        let sel: Option<Selection> = f.of_run("selection", run).map(|e| load(&e.path)).transpose()?;
        let (strategy, index) = match &sel {
            Some(d) if !d.pose_id.is_empty() => (
                d.strategy[0].clone(),
                format!("{} {} = {}", d.index[0], d.index_label[0], num(d.index_value[0])),
            ),
            _ => (String::new(), String::new()),
        };
        for set in ["calibration", "verification"] {
            let Some(c) = s.get(set, "calibrated") else {
                continue;
            };
            let level = |m: &str| s.get(set, m);
            let dp = |m: &str| level(m).map_or("—".to_string(), |d| mm(d.mean_pos_m));
            let dr = |m: &str| level(m).map_or("—".to_string(), |d| rad(d.mean_rot_rad));
            let bar = s.error_bar(set, "calibrated");
            let worse =
                set == "verification" && level("frames_only").is_some_and(|fo| c.mean_pos_m >= fo.mean_pos_m);
            rows.push((
                worse,
                vec![
                    run.clone(),
                    strategy.clone(),
                    index.clone(),
                    set_label(set).to_string(),
                    c.n_poses.to_string(),
                    dp("nominal"),
                    dp("frames_only"),
                    dp("calibrated"),
                    dr("nominal"),
                    dr("frames_only"),
                    dr("calibrated"),
                    match bar {
                        Some(b) if b.within_2sigma.is_finite() => format!(
                            "{:.4} mm; {:.0} % within 2σ_P",
                            b.mean_pos_std_m * 1e3,
                            b.within_2sigma * 100.0
                        ),
                        _ => "—".into(),
                    },
                ],
            ));
        }
    }
    Ok(rows)
}

/// Mean ΔP of the three models side by side, on the calibration and the held-out poses.
fn levels_chart(s: &VerificationSummary, run: &str) -> Result<String, ReportError> {
    let sets: Vec<&str> = ["calibration", "verification"]
        .into_iter()
        .filter(|set| s.get(set, "calibrated").is_some())
        .collect();
    let mut c = Chart::new(
        format!("mean ΔP: nominal, frames only, calibrated ({run})"),
        "",
        "mean ΔP (mm, log)",
    );
    c.log_y = true;
    c.size = (560, 300);
    c.x_names = sets
        .iter()
        .map(|set| {
            format!(
                "{} poses ({})",
                if *set == "verification" {
                    "held-out"
                } else {
                    "calibration"
                },
                s.get(set, "calibrated").map_or(0, |d| d.n_poses)
            )
        })
        .collect();
    for (j, (model, label, cl)) in LEVELS.iter().enumerate() {
        let pts: Vec<(f64, f64)> = sets
            .iter()
            .enumerate()
            .filter_map(|(k, set)| {
                s.get(set, model)
                    .map(|d| (k as f64 + 0.26 * (j as f64 - 1.0), d.mean_pos_m * 1e3))
            })
            .collect();
        if !pts.is_empty() {
            c.series
                .push(Series::new(*label, *cl, Kind::Bars(0.24), pts).labelled());
        }
    }
    plot::xy(&c)
}

/// An orientation error in rad for a table, "—" where none was measured (point kinds).
pub(super) fn rad(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.6}")
    } else {
        "—".into()
    }
}
