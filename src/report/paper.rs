//! The paper's experiments, when the folder holds them: Fig. 5 (ΔP and ΔR against the
//! number of poses, every random set and the mean per size) from the matrix family of
//! `verification_summary` tables, and Table 1 beside the paper's numbers.

use super::ReportError;
use super::folder::{Folder, load};
use super::html::Page;
use super::plot::{self, Chart, Kind, Series, color};
use crate::table::codec::VerificationSummary;
use crate::table::codec::columns::PaperTable1;
use std::collections::BTreeMap;

/// Table 1 of Arifin et al. (`shared/paper/arifin-ga-local-poe.md`, "Calibration Testing
/// and Verification for Each Observability Index"): type, calibration-set ΔP (mm) and ΔR
/// (rad), verification-set ΔP (mm) and ΔR (rad). A test compares it with the paper file.
pub const PAPER_TABLE1: [(&str, f64, f64, f64, f64); 5] = [
    ("A-Optimality", 3.9298, 0.0015, 4.885, 0.0016),
    ("D-Optimality", 3.6661, 0.0014, 5.2687, 0.0019),
    ("G-Optimality", 3.6444, 0.0016, 3.3743, 0.0018),
    ("E-Optimality", 3.2917, 0.0014, 5.2834, 0.0019),
    ("50 Random Pose", 4.8640, 0.0015, 4.9626, 0.0016),
];

pub fn sections(p: &mut Page, f: &Folder) -> Result<(), ReportError> {
    fig5(p, f)?;
    table1(p, f)
}

/// Fig. 5 from the family members of `verification_summary`.
fn fig5(p: &mut Page, f: &Folder) -> Result<(), ReportError> {
    // poses → [(cal ΔP m, cal ΔR rad, ver ΔP m, ver ΔR rad)] over the sets of that size
    let mut by_size: BTreeMap<i64, Vec<[f64; 4]>> = BTreeMap::new();
    for e in f.runs("verification_summary").into_values() {
        if !f.in_family(e) {
            continue;
        }
        let s: VerificationSummary = load(&e.path)?;
        if let (Some(c), Some(v)) = (
            s.get("calibration", "calibrated"),
            s.get("verification", "calibrated"),
        ) {
            by_size.entry(c.n_poses as i64).or_default().push([
                c.mean_pos_m,
                c.mean_rot_rad,
                v.mean_pos_m,
                v.mean_rot_rad,
            ]);
        }
    }
    if by_size.len() < 2 {
        return Ok(());
    }
    p.h2("fig5", "ΔP and ΔR against the number of poses (Fig. 5)");
    let sets: usize = by_size.values().map(|v| v.len()).sum();
    p.note(&format!(
        "{sets} random sets over {} sizes, calibrated model: dots are single sets, lines the mean per size.",
        by_size.len()
    ));
    let mut svgs = Vec::new();
    for (what, unit, ix, scale) in [("ΔP", "mm", 0usize, 1e3), ("ΔR", "rad", 1, 1.0)] {
        let mut c = Chart::new(
            format!("{what} against the number of poses"),
            "poses in the calibration set",
            format!("{what} ({unit})"),
        );
        c.size = (560, 320);
        c.x_integer = true;
        for (j, set) in ["calibration", "verification"].iter().enumerate() {
            let k = ix + 2 * j;
            let dots = by_size
                .iter()
                .flat_map(|(n, v)| {
                    v.iter()
                        .map(move |r| (*n as f64 + 0.3 * (j as f64 - 0.5), r[k] * scale))
                })
                .collect();
            let mean = by_size
                .iter()
                .map(|(n, v)| {
                    (
                        *n as f64,
                        v.iter().map(|r| r[k]).sum::<f64>() / v.len() as f64 * scale,
                    )
                })
                .collect();
            c.series.push(Series::new(
                format!("{set} poses, each set"),
                color(j),
                Kind::Markers(3),
                dots,
            ));
            c.series.push(Series::new(
                format!("{set} poses, mean"),
                color(j),
                Kind::Line,
                mean,
            ));
        }
        svgs.push(plot::xy(&c)?);
    }
    p.figures(svgs);
    Ok(())
}

/// Table 1 (a `paper_table1` table with the paper's row labels) beside the paper.
fn table1(p: &mut Page, f: &Folder) -> Result<(), ReportError> {
    for e in f.entries.iter().filter(|e| e.kind == "paper_table1") {
        let d: PaperTable1 = load(&e.path)?;
        let types = &d.r#type;
        if !types.iter().any(|t| PAPER_TABLE1.iter().any(|r| r.0 == t)) {
            continue;
        }
        let n = &d.n_calibration_poses;
        let cols = [
            &d.calibration_pos_err_mm,
            &d.calibration_rot_err_rad,
            &d.verification_pos_err_mm,
            &d.verification_rot_err_rad,
        ];
        p.h2("table1", &format!("Table 1 beside the paper ({})", e.name));
        p.note("Ours: this run on the simulated PA-10; paper: Arifin et al., Table 1 (real PA-10, laser tracker). \
                The simulated arm has no backlash, flexibility or thermal drift, so our errors after calibration are far smaller; compare the ranking.");
        let mut rows = Vec::new();
        let (mut ours, mut theirs) = (Vec::new(), Vec::new());
        for (k, t) in types.iter().enumerate() {
            let paper = PAPER_TABLE1.iter().find(|r| r.0 == t);
            let pv = |i: usize| paper.map(|r| [r.1, r.2, r.3, r.4][i]);
            let fmt = |v: Option<f64>, d: usize| v.map(|v| format!("{v:.d$}")).unwrap_or_else(|| "–".into());
            rows.push((
                false,
                vec![
                    t.clone(),
                    n[k].to_string(),
                    fmt(Some(cols[0][k]), 4),
                    fmt(pv(0), 4),
                    fmt(Some(cols[1][k]), 6),
                    fmt(pv(1), 4),
                    fmt(Some(cols[2][k]), 4),
                    fmt(pv(2), 4),
                    fmt(Some(cols[3][k]), 6),
                    fmt(pv(3), 4),
                ],
            ));
            if let Some(v) = pv(2) {
                ours.push((ours.len() as f64 - 0.2, cols[2][k]));
                theirs.push((theirs.len() as f64 + 0.2, v));
            }
        }
        p.table(
            &[
                "type",
                "poses",
                "cal. ΔP ours (mm)",
                "paper",
                "cal. ΔR ours (rad)",
                "paper",
                "ver. ΔP ours (mm)",
                "paper",
                "ver. ΔR ours (rad)",
                "paper",
            ],
            &rows,
            1,
        );
        let mut c = Chart::new("verification ΔP: ours vs the paper", "", "ΔP (mm, log)");
        c.log_y = true;
        c.size = (560, 300);
        c.x_names = types
            .iter()
            .filter(|t| PAPER_TABLE1.iter().any(|r| r.0 == *t))
            .cloned()
            .collect();
        c.series
            .push(Series::new("ours", color(2), Kind::Bars(0.4), ours));
        c.series
            .push(Series::new("paper", color(7), Kind::Bars(0.4), theirs));
        p.figures(vec![plot::xy(&c)?]);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The transcription matches the paper file, where the machine has it (`shared/` beside
    /// the repository).
    #[test]
    fn table1_matches_the_paper_file() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let Some(text) = ["../shared", "../../shared"]
            .iter()
            .map(|d| root.join(d).join("paper/arifin-ga-local-poe.md"))
            .find_map(|p| std::fs::read_to_string(p).ok())
        else {
            eprintln!(
                "note: the paper file (shared/paper/arifin-ga-local-poe.md) is not beside the repository; not compared"
            );
            return;
        };
        for (t, a, b, c, d) in PAPER_TABLE1 {
            let line = text
                .lines()
                .find(|l| l.starts_with(t) && l.matches(t).count() == 2)
                .unwrap_or_else(|| panic!("{t}: no row in the paper's Table 1"));
            let nums: Vec<f64> = line.split('\t').filter_map(|x| x.trim().parse().ok()).collect();
            assert_eq!(nums, vec![a, b, c, d], "{t}");
        }
    }
}
