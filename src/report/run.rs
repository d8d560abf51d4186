//! The page of one pipeline run: summary, Fig. 4, Fig. 6, the selection against the pool,
//! residuals per pose, parameter corrections, quarantine; the paper's figures when present.

use super::ReportError;
use super::folder::{Folder, load};
use super::html::Page;
use super::plot::{self, CALIBRATED, Chart, FRAMES_ONLY, GREY, Kind, NOMINAL, RGBColor, Series, color, num};
use crate::table::codec::VerificationSummary;
use crate::table::codec::columns::{
    MeasuredPoses, Parameters, Quarantine, Selection, SelectionHistory, Verification,
};
use std::collections::BTreeMap;

/// The runs that are not matrix-family members, with their verification summaries.
fn headline(f: &Folder) -> Result<BTreeMap<String, VerificationSummary>, ReportError> {
    let mut out = BTreeMap::new();
    for (run, e) in f.runs("verification_summary") {
        if !f.in_family(e) {
            out.insert(run, load::<VerificationSummary>(&e.path)?);
        }
    }
    Ok(out)
}

/// The run with the smallest calibrated error on the verification poses.
fn primary(h: &BTreeMap<String, VerificationSummary>) -> Option<String> {
    h.iter()
        .filter_map(|(k, s)| s.get("verification", "calibrated").map(|v| (k, v.mean_pos_m)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k.clone())
}

pub fn page(f: &Folder) -> Result<String, ReportError> {
    let mut p = Page::new();
    let h = headline(f)?;
    let primary = primary(&h).unwrap_or_else(|| "main".into());
    p.h1(&format!("poecal run report — {}", f.dir.display()));
    if h.is_empty() && super::sockets::is_socket_run(f) {
        p.note(&format!(
            "{} tables of a ball-in-socket run (no tracker). Self-contained page: inline SVG, no scripts.",
            f.entries.len()
        ));
    } else {
        p.note(&format!(
            "{} tables. Runs: {}; the primary run (smallest calibrated error on the verification poses) is {primary}. \
             Self-contained page: inline SVG, no scripts.",
            f.entries.len(),
            if h.is_empty() { "none".to_string() } else { h.keys().cloned().collect::<Vec<_>>().join(", ") }
        ));
    }
    if !(h.is_empty() && super::sockets::is_socket_run(f)) {
        summary(&mut p, f, &h, &primary)?;
    }
    super::sockets::sections(&mut p, f)?;
    fig4(&mut p, f, &h)?;
    fig6(&mut p, f)?;
    selection(&mut p, f, &primary)?;
    residuals(&mut p, f, &primary, &h)?;
    parameters(&mut p, f, &primary)?;
    quarantine(&mut p, f)?;
    super::paper::sections(&mut p, f)?;
    super::plan::sections(&mut p, f)?;
    Ok(p.finish(&format!("poecal report {}", f.dir.display())))
}

/// The three model levels of a verification summary, in the order the page shows them:
/// (table model name, label on the page, colour).
pub const LEVELS: [(&str, &str, RGBColor); 3] = [
    ("nominal", "nominal (as given)", NOMINAL),
    ("frames_only", "frames only", FRAMES_ONLY),
    ("calibrated", "calibrated", CALIBRATED),
];

mod fig4;
mod summary;

use fig4::fig4;
use summary::{set_label, summary};

/// Fig. 6: best, mean and worst index of the GA population per generation, per run.
fn fig6(p: &mut Page, f: &Folder) -> Result<(), ReportError> {
    let mut svgs = Vec::new();
    for (run, e) in f.runs("selection_history") {
        let d: SelectionHistory = load(&e.path)?;
        if f.in_family(e) || d.generation.len() < 2 {
            continue;
        }
        let sel: Option<Selection> = f.of_run("selection", &run).map(|e| load(&e.path)).transpose()?;
        let label = match sel {
            Some(s) if !s.pose_id.is_empty() => format!("{} ({})", s.index_label[0], s.index[0]),
            _ => String::new(),
        };
        let g: Vec<f64> = d.generation.iter().map(|x| *x as f64).collect();
        let mut c = Chart::new(format!("{run}: {label}"), "generation", "index value");
        c.x_integer = true;
        let cols = [d.best, d.mean, d.worst];
        // One set per step (exchange, DETMAX, greedy): best, mean and worst are the same
        // line; drawn once, in colour, rather than three lines under the grey one.
        if cols[1..].iter().all(|v| v == &cols[0]) {
            c.series.push(Series::new(
                "index value (one set per step)",
                color(0),
                Kind::LineMarkers,
                g.iter().copied().zip(cols[0].iter().copied()).collect(),
            ));
        } else {
            for (k, (v, name)) in cols.iter().zip(["best", "mean", "worst"]).enumerate() {
                let cl = if k == 2 { GREY } else { color(k) };
                c.series.push(Series::new(
                    name,
                    cl,
                    Kind::Line,
                    g.iter().copied().zip(v.iter().copied()).collect(),
                ));
            }
        }
        svgs.push(plot::xy(&c)?);
    }
    if !svgs.is_empty() {
        p.h2("fig6", "Pose selection: search history (Fig. 6 for the GA)");
        p.note("Index value per generation (GA: the population's best, mean and worst set) or per improving step (exchange, DETMAX, greedy: one set, one line); larger is better.");
        p.figures(svgs);
    }
    Ok(())
}

/// The selected poses against the candidate pool: index values and joint coverage.
fn selection(p: &mut Page, f: &Folder, primary: &str) -> Result<(), ReportError> {
    let sels = f.runs("selection");
    if sels.is_empty() {
        return Ok(());
    }
    p.h2("selection", "Selected poses against the candidate pool");
    let mut rows = Vec::new();
    let mut bars = Vec::new();
    for (run, e) in &sels {
        let s: Selection = load(&e.path)?;
        if f.in_family(e) || s.pose_id.is_empty() {
            continue;
        }
        let v = s.index_value[0];
        let hist: Option<SelectionHistory> = f
            .of_run("selection_history", run)
            .map(|e| load(&e.path))
            .transpose()?;
        // Only the GA's generation 0 is a population of random sets; other strategies'
        // histories start from a greedy set, which is no random baseline.
        let ga = s.strategy[0] == "ga";
        let g0 = match &hist {
            Some(h) if ga && h.generation.len() > 1 => Some((h.best[0], h.mean[0], h.worst[0])),
            _ => None,
        };
        rows.push((
            false,
            vec![
                run.clone(),
                s.strategy[0].clone(),
                format!("{} {}", s.index[0], s.index_label[0]),
                s.pose_id.len().to_string(),
                num(v),
                g0.map(|g| num(g.1)).unwrap_or_default(),
                g0.map(|g| format!("{:.2}×", v / g.1)).unwrap_or_default(),
            ],
        ));
        if run == primary
            && let Some(g) = g0
        {
            bars = vec![
                (format!("selected ({run})"), v),
                ("gen. 0 best".into(), g.0),
                ("gen. 0 mean".into(), g.1),
                ("gen. 0 worst".into(), g.2),
            ];
        }
    }
    p.note("Generation 0 of the GA is a population of random sets drawn from the pool: its mean is what a random choice of as many poses gives. Other strategies start from a greedy set, so they get no random baseline here.");
    p.table(
        &[
            "run",
            "strategy",
            "index",
            "poses",
            "value",
            "random sets (gen. 0 mean)",
            "selected / random",
        ],
        &rows,
        3,
    );
    let mut svgs = Vec::new();
    if !bars.is_empty() {
        let mut c = Chart::new(
            format!("index value, {primary} vs random sets"),
            "",
            "index value",
        );
        c.y_zero = true;
        c.x_names = bars.iter().map(|b| b.0.clone()).collect();
        for (k, b) in bars.iter().enumerate() {
            let cl = if k == 0 { color(1) } else { GREY };
            c.series
                .push(Series::new("", cl, Kind::Bars(0.6), vec![(k as f64, b.1)]));
        }
        svgs.push(plot::xy(&c)?);
    }
    // The candidate pool: the measured poses the stage that wrote the selection read.
    if let Some(sel) = f.of_run("selection", primary)
        && let Some(pool) = f.inputs_of(&sel.name, "measured_poses").first()
    {
        svgs.push(coverage(&load(&pool.path)?, &load(&sel.path)?, primary)?);
    }
    p.figures(svgs);
    Ok(())
}

/// Joint coverage: every joint's values over the pool (grey) and the selected poses.
fn coverage(pool: &MeasuredPoses, sel: &Selection, run: &str) -> Result<String, ReportError> {
    let ids = &pool.pose_id;
    let chosen: std::collections::BTreeSet<i64> = sel.pose_id.iter().copied().collect();
    let n = pool.q.len();
    let mut c = Chart::new(
        format!("joint coverage: pool vs selected ({run})"),
        "joint",
        "q (deg)",
    );
    c.x_names = (1..=n).map(|i| format!("q{i}")).collect();
    c.size = (560, 300);
    let (mut all, mut picked) = (Vec::new(), Vec::new());
    for i in 0..n {
        let q = &pool.q.0[i];
        for (k, id) in ids.iter().enumerate() {
            let deg = q[k].to_degrees();
            if chosen.contains(id) {
                picked.push((i as f64 + 0.15, deg));
            } else {
                all.push((i as f64 - 0.15, deg));
            }
        }
    }
    c.series.push(Series::new("pool", GREY, Kind::Markers(2), all));
    c.series.push(Series::new(
        format!("selected ({})", chosen.len()),
        color(1),
        Kind::Markers(3),
        picked,
    ));
    plot::xy(&c)
}

/// Residuals per pose, before and after, for the primary run; verification poses apart. The
/// frames-only model has no per-pose errors in the tables: its mean is a dashed level.
fn residuals(
    p: &mut Page,
    f: &Folder,
    primary: &str,
    h: &BTreeMap<String, VerificationSummary>,
) -> Result<(), ReportError> {
    let Some(e) = f.of_run("verification", primary) else {
        return Ok(());
    };
    let d: Verification = load(&e.path)?;
    let (ids, set) = (&d.pose_id, &d.set);
    let (nom, cal) = (&d.nominal_err_pos_m, &d.calibrated_err_pos_m);
    let summary = h.get(primary);
    p.h2(
        "residuals",
        &format!("Position residuals per pose, before and after calibration ({primary})"),
    );
    p.note(
        "|P_a − P| per pose for the nominal model (before: the model as given) and the calibrated one (after); \
         the held-out (verification) poses were not used by the calibration. \
         Dashed: the frames-only model's mean over the set (the verification table has no per-pose errors of it).",
    );
    let mut svgs = Vec::new();
    for (m, v, cl) in [
        ("before: nominal (as given)", nom, NOMINAL),
        ("after: calibrated", cal, CALIBRATED),
    ] {
        svgs.push(histogram(&format!("histogram, {m}"), set, v, cl)?);
    }
    for s in ["calibration", "verification"] {
        let k: Vec<usize> = (0..ids.len()).filter(|&k| set[k] == s).collect();
        let mut c = Chart::new(
            format!("{} poses ({})", set_label(s), k.len()),
            "pose (in pose_id order)",
            "error (mm)",
        );
        c.log_y = true;
        c.x_integer = true;
        c.size = (560, 300);
        let mut order = k.clone();
        order.sort_by_key(|&k| ids[k]);
        let pts = |v: &[f64], dx: f64| {
            order
                .iter()
                .enumerate()
                .map(|(j, &k)| (j as f64 + dx, v[k] * 1e3))
                .collect::<Vec<_>>()
        };
        c.series.push(Series::new(
            "nominal (as given)",
            NOMINAL,
            Kind::Bars(0.4),
            pts(nom, -0.2),
        ));
        c.series.push(Series::new(
            "calibrated",
            CALIBRATED,
            Kind::Bars(0.4),
            pts(cal, 0.2),
        ));
        if let Some(fo) = summary.and_then(|x| x.get(s, "frames_only"))
            && !order.is_empty()
        {
            let v = fo.mean_pos_m * 1e3;
            c.series.push(Series::new(
                "frames only (mean)",
                FRAMES_ONLY,
                Kind::Dashed,
                vec![(-0.4, v), (order.len() as f64 - 0.6, v)],
            ));
        }
        svgs.push(plot::xy(&c)?);
    }
    p.figures(svgs);
    Ok(())
}

/// A histogram of `v` (m, shown in mm) with the calibration and verification poses side by side.
fn histogram(title: &str, set: &[String], v: &[f64], cl: plot::RGBColor) -> Result<String, ReportError> {
    let mm: Vec<f64> = v.iter().map(|x| x * 1e3).collect();
    let (lo, hi) = mm
        .iter()
        .fold((f64::MAX, f64::MIN), |a, x| (a.0.min(*x), a.1.max(*x)));
    let bins = 12usize;
    let w = ((hi - lo) / bins as f64).max(1e-12);
    let mut c = Chart::new(title, "position error (mm)", "poses");
    c.y_zero = true;
    c.y_integer = true;
    for (j, s) in ["calibration", "verification"].iter().enumerate() {
        let mut counts = vec![0usize; bins];
        for (x, t) in mm.iter().zip(set) {
            if t == s {
                counts[(((x - lo) / w) as usize).min(bins - 1)] += 1;
            }
        }
        let pts = (0..bins)
            .map(|b| (lo + w * (b as f64 + 0.25 + 0.5 * j as f64), counts[b] as f64))
            .collect();
        let c2 = if j == 0 {
            cl
        } else {
            plot::RGBColor(cl.0 / 2, cl.1 / 2, cl.2 / 2)
        };
        c.series
            .push(Series::new(format!("{s} poses"), c2, Kind::Bars(w * 0.45), pts));
    }
    plot::xy(&c)
}

/// Parameter corrections with ±2σ, translational and rotational apart, and their table.
fn parameters(p: &mut Page, f: &Folder, primary: &str) -> Result<(), ReportError> {
    let Some(e) = f.of_run("parameters", primary) else {
        return Ok(());
    };
    let d: Parameters = load(&e.path)?;
    let (names, comp, val) = (&d.name, &d.component, &d.value);
    // A parameter without a σ (no covariance) shows as NaN.
    let std: Vec<f64> = d.std.iter().map(|s| s.unwrap_or(f64::NAN)).collect();
    p.h2(
        "parameters",
        &format!("Parameter corrections with their uncertainty ({primary})"),
    );
    p.note("Total correction of each identifiable frame component relative to the nominal model, with ±2σ (σ from the residual variance and (KᵀK)⁻¹).");
    let mut svgs = Vec::new();
    for (prefix, unit, scale) in [("v", "mm", 1e3), ("w", "mrad", 1e3)] {
        let k: Vec<usize> = (0..names.len())
            .filter(|&k| comp[k].starts_with(prefix))
            .collect();
        if k.is_empty() {
            continue;
        }
        let title = if prefix == "v" {
            "translation corrections δv"
        } else {
            "rotation corrections δω"
        };
        svgs.push(plot::value_errors(
            &format!("{title} ± 2σ ({unit})"),
            unit,
            &k.iter().map(|&k| names[k].clone()).collect::<Vec<_>>(),
            &k.iter().map(|&k| val[k] * scale).collect::<Vec<_>>(),
            &k.iter().map(|&k| 2.0 * std[k] * scale).collect::<Vec<_>>(),
            color(0),
        )?);
    }
    p.figures(svgs);
    let rows: Vec<(bool, Vec<String>)> = (0..names.len())
        .map(|k| {
            let unit = if comp[k].starts_with('v') { "mm" } else { "mrad" };
            let sig = if std[k].is_finite() && std[k] > 0.0 {
                format!("{:.1}", val[k].abs() / std[k])
            } else {
                "–".into()
            };
            (
                false,
                vec![
                    names[k].clone(),
                    format!("{:.4} {unit}", val[k] * 1e3),
                    format!("{:.4} {unit}", std[k] * 1e3),
                    sig,
                ],
            )
        })
        .collect();
    p.folded_table(
        &format!("the {} parameters: correction, σ, |correction| / σ", rows.len()),
        &["parameter", "correction", "σ", "|correction| / σ"],
        &rows,
        1,
    );
    Ok(())
}

/// Quarantine reasons of ingest and poses: counts and a chart.
fn quarantine(p: &mut Page, f: &Folder) -> Result<(), ReportError> {
    let mut counts: BTreeMap<(String, String, String), usize> = BTreeMap::new();
    for e in f.entries.iter().filter(|e| e.kind == "quarantine") {
        let d: Quarantine = load(&e.path)?;
        for (src, r) in d.source.into_iter().zip(d.reason) {
            *counts.entry((e.name.clone(), src, r)).or_default() += 1;
        }
    }
    p.h2("quarantine", "Quarantine");
    if counts.is_empty() {
        p.note("Nothing was quarantined.");
        return Ok(());
    }
    let rows: Vec<(bool, Vec<String>)> = counts
        .iter()
        .map(|((t, s, r), n)| (false, vec![t.clone(), s.clone(), r.clone(), n.to_string()]))
        .collect();
    p.table(&["table", "source", "reason", "rows"], &rows, 3);
    let mut by_reason: BTreeMap<&str, usize> = BTreeMap::new();
    for ((_, _, r), n) in &counts {
        *by_reason.entry(r.as_str()).or_default() += n;
    }
    let mut c = Chart::new("quarantined rows by reason", "", "rows (log)");
    c.log_y = true;
    c.y_integer = true;
    c.x_names = by_reason.keys().map(|s| s.to_string()).collect();
    for (k, n) in by_reason.values().enumerate() {
        c.series.push(Series::new(
            "",
            color(3),
            Kind::Bars(0.6),
            vec![(k as f64, *n as f64)],
        ));
    }
    p.figures(vec![plot::xy(&c)?]);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identification::DeviationSummary;
    use crate::measurement::IterationRecord;
    use crate::measurement::solve::lm::Status;
    use crate::schema;
    use crate::table::codec::{ErrorBar, encode_iterations};
    use crate::table::write_table;

    fn dev(n: usize, mm: f64, rad: f64) -> DeviationSummary {
        DeviationSummary {
            n_poses: n,
            mean_pos_m: mm * 1e-3,
            rms_pos_m: mm * 1e-3,
            max_pos_m: mm * 2e-3,
            mean_rot_rad: rad,
            rms_rot_rad: rad,
            max_rot_rad: rad,
        }
    }

    fn iteration(k: usize, mm: f64, status: Option<Status>) -> IterationRecord {
        IterationRecord {
            iteration: k,
            summary: dev(12, mm, 1e-3),
            step_norm: 0.0,
            condition_number: 0.0,
            cost: 1.0,
            gradient: 0.3,
            damping: 0.0,
            status,
        }
    }

    /// A folder of a real-like run whose full calibration loses to frames only on the
    /// held-out poses and whose solver hit the iteration cap: the page says both, in
    /// warnings, and labels the three levels.
    #[test]
    fn a_calibration_no_better_than_frames_only_and_a_capped_solver_are_flagged() {
        let dir = std::env::temp_dir().join(format!("poecal-report-run-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut rows = Vec::new();
        for (set, n, [nom, fo, cal]) in [
            ("calibration", 12, [3.4, 1.3, 0.6]),
            ("verification", 11, [3.3, 1.1, 1.4]),
        ] {
            for (model, mm) in [("nominal", nom), ("frames_only", fo), ("calibrated", cal)] {
                rows.push((
                    set.to_string(),
                    model.to_string(),
                    dev(n, mm, 2e-3),
                    ErrorBar::NONE,
                ));
            }
        }
        let mut vs = VerificationSummary { rows }.encode().unwrap();
        let vs_path = dir.join("verification_summary.parquet");
        write_table(&mut vs, &vs_path, schema::get("verification_summary").unwrap(), 0).unwrap();
        let its: Vec<IterationRecord> = [1.2, 0.8, 0.7, 0.65]
            .iter()
            .enumerate()
            .map(|(k, mm)| iteration(k, *mm, (k == 3).then_some(Status::IterationCap)))
            .collect();
        let mut it = encode_iterations(&its).unwrap();
        let it_path = dir.join("calibration_iterations.parquet");
        write_table(
            &mut it,
            &it_path,
            schema::get("calibration_iterations").unwrap(),
            0,
        )
        .unwrap();
        let html = page(&Folder::open(&dir).unwrap()).unwrap();
        std::fs::remove_dir_all(&dir).ok();

        let summary = html.split("id=\"fig4\"").next().unwrap();
        assert!(
            summary.contains("<tr class=\"bad\"><td class=\"l\">main</td>")
                && summary.contains("<td class=\"l\">held-out (verification)</td>"),
            "the held-out row is flagged"
        );
        assert!(
            summary.contains("does not beat frames only (1.1000 mm)")
                && summary.contains("full calibration (1.4000 mm)"),
            "{summary}"
        );
        assert_eq!(summary.matches("class=\"note warn\"").count(), 1, "one warning");
        for level in ["nominal (as given)", "frames only", "calibrated"] {
            assert!(
                summary.contains(&format!(">\n{level}\n<")),
                "levels chart legend: {level}"
            );
        }
        let fig4 = html.split("id=\"fig4\"").nth(1).unwrap();
        assert!(
            fig4.contains("class=\"note warn\"")
                && fig4.contains("main: iteration cap reached after 3 iterations")
                && fig4.contains("did not converge"),
            "{fig4}"
        );
        assert!(
            fig4.contains("iteration 0 (1.2000 mm) is not the summary's nominal (3.4000 mm)"),
            "{fig4}"
        );
    }
}
