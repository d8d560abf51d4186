//! The planned-session sections of a run report (pipelines with `plan_*` stages): the
//! candidate pool seen from above and from the side, accepted and rejected by reason, the
//! tracker, the chosen poses and the path between them; rejection counts; the plan's timing;
//! the predicted position uncertainty over the workspace.

use super::ReportError;
use super::folder::{Folder, load};
use super::html::Page;
use super::plot::{self, Chart, Kind, Series};
use crate::table::codec::columns::{Plan, PlanCandidates, PlanGrid};
use std::collections::BTreeMap;

/// Colour of a rejection reason (accepted candidates are grey).
fn reason_color(r: &str) -> plot::RGBColor {
    match r {
        "ok" => plot::GREY,
        "floor" => plot::color(5),
        "keep_out" => plot::color(4),
        "self_collision" => plot::color(3),
        "distance" => plot::color(6),
        "elevation" => plot::color(7),
        "incidence" => plot::color(1),
        _ => plot::color(0),
    }
}

const MAX_POINTS: usize = 3000;

/// The plan sections, when the folder holds a `plan_candidates` table.
pub fn sections(p: &mut Page, f: &Folder) -> Result<(), ReportError> {
    let Some(c) = f.runs("plan_candidates").into_values().next() else {
        return Ok(());
    };
    let cand: PlanCandidates = load(&c.path)?;
    let (x, y, z, reason, ids) = (cand.x_m, cand.y_m, cand.z_m, cand.reason, cand.pose_id);
    let plan: Option<Plan> = match f.runs("plan").into_values().next() {
        Some(e) => Some(load(&e.path)?),
        None => None,
    };
    let order: Vec<i64> = match &plan {
        Some(pl) => pl.pose_id.clone(),
        None => Vec::new(),
    };
    let index: BTreeMap<i64, usize> = ids.iter().enumerate().map(|(k, id)| (*id, k)).collect();
    p.h2(
        "plan",
        "Planned session: candidates, constraints and the chosen poses",
    );
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for r in &reason {
        *counts.entry(r.clone()).or_default() += 1;
    }
    p.note(&format!(
        "{} candidates drawn; the first failed constraint of each rejected one colours it (at most {MAX_POINTS} points per view). \
         Yellow: the {} chosen poses, joined in visiting order.",
        ids.len(),
        order.len()
    ));
    let rows: Vec<(bool, Vec<String>)> = counts
        .iter()
        .map(|(r, n)| {
            (
                false,
                vec![
                    r.clone(),
                    n.to_string(),
                    format!("{:.1} %", 100.0 * *n as f64 / ids.len().max(1) as f64),
                ],
            )
        })
        .collect();
    p.table(&["reason", "candidates", "share"], &rows, 1);
    let step = (ids.len() / MAX_POINTS).max(1);
    let view = |title: &str, ya: &[f64], y_desc: &str| -> Result<String, ReportError> {
        let mut ch = Chart::new(title, "x (m, base frame)", y_desc);
        ch.size = (560, 420);
        for (r, _) in counts.iter() {
            let pts: Vec<(f64, f64)> = (0..ids.len())
                .step_by(step)
                .filter(|&k| &reason[k] == r)
                .map(|k| (x[k], ya[k]))
                .collect();
            ch.series
                .push(Series::new(r.clone(), reason_color(r), Kind::Markers(2), pts));
        }
        let path: Vec<(f64, f64)> = order
            .iter()
            .filter_map(|id| index.get(id))
            .map(|&k| (x[k], ya[k]))
            .collect();
        ch.series.push(Series::new(
            "chosen (in order)",
            plot::RGBColor(230, 180, 0),
            Kind::LineMarkers,
            path,
        ));
        plot::xy(&ch)
    };
    p.figures(vec![
        view("top view (x, y)", &y, "y (m)")?,
        view("side view (x, z)", &z, "z (m)")?,
    ]);
    if let Some(df) = &plan {
        plan_note(p, df)?;
    }
    grid_figure(p, f)?;
    Ok(())
}

/// The plan's duration: moves, dwells and the whole session.
fn plan_note(p: &mut Page, plan: &Plan) -> Result<(), ReportError> {
    let (m, a, d) = (&plan.move_s, &plan.arrive_s, &plan.dwell_s);
    let total = a.last().copied().unwrap_or(0.0) + d.last().copied().unwrap_or(0.0);
    p.note(&format!(
        "The plan: {} poses, {:.1} s of moves and {:.1} s of dwells, {:.1} min in all (nearest neighbour + 2-opt on joint move times).",
        m.len(),
        m.iter().sum::<f64>(),
        d.iter().sum::<f64>(),
        total / 60.0
    ));
    Ok(())
}

/// The predicted position uncertainty over the workspace test grid.
fn grid_figure(p: &mut Page, f: &Folder) -> Result<(), ReportError> {
    if let Some(g) = f.runs("plan_grid").into_values().next() {
        let grid: PlanGrid = load(&g.path)?;
        let s: Vec<f64> = grid.sigma_pos_m.iter().map(|v| v * 1e6).collect();
        let gx = grid.x_m;
        let mut ch = Chart::new(
            "predicted position 1σ after calibration",
            "x (m, base frame)",
            "σ (µm)",
        );
        ch.y_zero = true;
        ch.series.push(Series::new(
            "test poses",
            plot::color(0),
            Kind::Markers(3),
            gx.into_iter().zip(s).collect(),
        ));
        p.figures(vec![plot::xy(&ch)?]);
    }
    Ok(())
}
