//! Fig. 4: ΔP and ΔR per iteration of every run, the nominal and frames-only levels
//! dashed, what iteration 0 is, and how the solver ended.

use super::super::ReportError;
use super::super::folder::{Folder, read};
use super::super::html::Page;
use super::super::plot::{self, Chart, Kind, Series, color, num};
use super::LEVELS;
use super::summary::mm;
use crate::measurement::IterationRecord;
use crate::measurement::solve::lm::Status;
use crate::table::codec::{self, VerificationSummary};
use std::collections::BTreeMap;

/// How one calibration started and stopped (a `calibration_iterations` table beside its
/// run's verification summary).
struct Stop {
    run: String,
    /// Mean ΔP of iteration 0, of the last iteration (m).
    it0: f64,
    last: f64,
    gradient: f64,
    iterations: usize,
    status: Option<Status>,
    /// The summary's nominal and frames-only mean ΔP on the calibration poses (m).
    nominal: Option<f64>,
    frames: Option<f64>,
}

impl Stop {
    fn of(run: &str, its: &[IterationRecord], s: Option<&VerificationSummary>) -> Stop {
        let level = |m: &str| s.and_then(|s| s.get("calibration", m)).map(|d| d.mean_pos_m);
        Stop {
            run: run.to_string(),
            it0: its.first().map_or(f64::NAN, |r| r.summary.mean_pos_m),
            last: its.last().map_or(f64::NAN, |r| r.summary.mean_pos_m),
            gradient: its.last().map_or(f64::NAN, |r| r.gradient),
            iterations: its.last().map_or(0, |r| r.iteration),
            status: its.last().and_then(|r| r.status),
            nominal: level("nominal"),
            frames: level("frames_only"),
        }
    }

    /// Converged, or no status recorded (nothing to warn of).
    fn converged(&self) -> bool {
        self.status.is_none_or(|s| s.is_converged())
    }

    /// Whether calibrate registered frames before iterating: iteration 0 differs from the
    /// model as given (None without a summary).
    fn registered(&self) -> Option<bool> {
        self.nominal.map(|n| (self.it0 - n).abs() > 1e-9 + 1e-6 * n.abs())
    }

    /// What iteration 0 is, with the numbers.
    fn sentence(&self) -> String {
        let (run, it0) = (&self.run, mm(self.it0));
        match (self.registered(), self.nominal) {
            (Some(true), Some(n)) => format!(
                "{run}: iteration 0 ({it0} mm) is not the summary's nominal ({} mm): it is the model as given \
                 with its base and tool frames registered in closed form before the first iteration{}.",
                mm(n),
                self.frames
                    .map(|fo| format!(
                        "; frames only ({} mm) fits the same two frames by least squares",
                        mm(fo)
                    ))
                    .unwrap_or_default()
            ),
            (Some(false), _) => format!(
                "{run}: iteration 0 ({it0} mm) is the model as given, the summary's nominal (calibrate registered no frames)."
            ),
            _ => format!("{run}: iteration 0 at {it0} mm."),
        }
    }

    /// How the iteration stopped: a note when converged, the words of a warning otherwise.
    fn stopped(&self) -> String {
        let (run, n) = (&self.run, self.iterations);
        let its = if n == 1 { "iteration" } else { "iterations" };
        let last = mm(self.last);
        match self.status {
            Some(st) if st.is_converged() => {
                format!("{run}: {} after {n} {its}; final ΔP {last} mm.", st.describe())
            }
            Some(st) => format!(
                "{run}: {} after {n} {its} (final ΔP {last} mm, scaled gradient {}): the calibration did not converge, \
                 its parameters are not a minimum of the cost. {}",
                st.describe(),
                num(self.gradient),
                if st == Status::IterationCap {
                    "Raise calibrate's max_iterations, or look at the conditioning of the pose set."
                } else {
                    "The model or the data may be wrong (a gross error, the wrong measurement kind)."
                }
            ),
            None => format!("{run}: {n} {its}; the table records no stopping status."),
        }
    }
}

/// Fig. 4: ΔP and ΔR per iteration, every headline calibration, with how each stopped.
pub(super) fn fig4(
    p: &mut Page,
    f: &Folder,
    h: &BTreeMap<String, VerificationSummary>,
) -> Result<(), ReportError> {
    let runs: Vec<(String, Vec<IterationRecord>)> = f
        .runs("calibration_iterations")
        .into_iter()
        .filter(|(_, e)| !f.in_family(e))
        .map(|(k, e)| {
            let d = read(&e.path)?;
            Ok((k, codec::decode_iterations(&d, &e.path)?))
        })
        .collect::<Result<_, ReportError>>()?;
    if runs.is_empty() {
        return Ok(());
    }
    p.h2("fig4", "Calibration: ΔP and ΔR per iteration (Fig. 4)");
    // With one run, its nominal and frames-only levels on the same poses go on the chart.
    let single = (runs.len() == 1).then(|| &runs[0].0);
    let levels = single.and_then(|r| h.get(r));
    let dashed = if levels.is_some() {
        " Dashed: the nominal and frames-only levels on the same poses (the summary's numbers)."
    } else {
        ""
    };
    p.note(&format!(
        "Mean deviations on the calibration poses (eqs. 10–11) after each iteration, log scale.{dashed} \
         Iteration 0 is calibrate's starting model: the model as given with its base and tool frames (the measurement frame) \
         registered in closed form (none with register = false), so it need not be the summary's nominal, \
         the model as given with no frame fitted."
    ));
    stops(p, &runs, h);
    let (cp, cr) = charts(&runs, single, levels);
    // Point and marker kinds measure no orientation: ΔR is not there to plot.
    let has_rot = cr
        .series
        .iter()
        .any(|s| s.points.iter().any(|q| q.1.is_finite() && q.1 > 0.0));
    let mut figs = vec![plot::xy(&cp)?];
    if has_rot {
        figs.push(plot::xy(&cr)?);
    } else {
        p.note("No orientation was measured (a point or marker kind): ΔR is not shown.");
    }
    p.figures(figs);
    Ok(())
}

/// How each run started and stopped: a sentence for one run, a table for several; a
/// warning for every run that did not converge.
fn stops(p: &mut Page, runs: &[(String, Vec<IterationRecord>)], h: &BTreeMap<String, VerificationSummary>) {
    let rows: Vec<Stop> = runs
        .iter()
        .map(|(run, its)| Stop::of(run, its, h.get(run)))
        .collect();
    if let [r] = rows.as_slice() {
        p.note(&r.sentence());
        if r.converged() {
            p.note(&r.stopped());
        }
    } else {
        p.table(
            &[
                "run",
                "iteration 0: ΔP (mm)",
                "the summary's nominal (mm)",
                "frames only (mm)",
                "iteration 0 is",
                "iterations",
                "stopped",
                "final ΔP (mm)",
            ],
            &rows
                .iter()
                .map(|r| {
                    (
                        !r.converged(),
                        vec![
                            r.run.clone(),
                            mm(r.it0),
                            r.nominal.map_or("—".into(), mm),
                            r.frames.map_or("—".into(), mm),
                            match r.registered() {
                                Some(true) => "frames registered in closed form".into(),
                                Some(false) => "the model as given".into(),
                                None => "—".into(),
                            },
                            r.iterations.to_string(),
                            r.status.map_or("not recorded".into(), |s| s.describe()),
                            mm(r.last),
                        ],
                    )
                })
                .collect::<Vec<_>>(),
            1,
        );
    }
    for r in &rows {
        if !r.converged() {
            p.warn(&r.stopped());
        }
    }
}

/// The ΔP and ΔR charts: every run's iterations, and with a single run (`single`) its
/// nominal and frames-only levels dashed.
fn charts(
    runs: &[(String, Vec<IterationRecord>)],
    single: Option<&String>,
    levels: Option<&VerificationSummary>,
) -> (Chart, Chart) {
    let mut cp = Chart::new("ΔP per iteration", "iteration", "ΔP (mm)");
    let mut cr = Chart::new("ΔR per iteration", "iteration", "ΔR (rad)");
    for c in [&mut cp, &mut cr] {
        c.log_y = true;
        c.x_integer = true;
    }
    for (k, (run, its)) in runs.iter().enumerate() {
        let it: Vec<f64> = its.iter().map(|r| r.iteration as f64).collect();
        let pts = |g: fn(&IterationRecord) -> f64, s: f64| {
            it.iter()
                .zip(its)
                .map(|(x, r)| (*x, g(r) * s))
                .collect::<Vec<_>>()
        };
        let name = if single.is_some() {
            format!("iterations ({run})")
        } else {
            run.clone()
        };
        let cl = if single.is_some() { color(0) } else { color(k) };
        cp.series.push(Series::new(
            name.clone(),
            cl,
            Kind::LineMarkers,
            pts(|r| r.summary.mean_pos_m, 1e3),
        ));
        cr.series.push(Series::new(
            name,
            cl,
            Kind::LineMarkers,
            pts(|r| r.summary.mean_rot_rad, 1.0),
        ));
    }
    if let (Some(s), Some((_, its))) = (levels, runs.first()) {
        let last = its.last().map_or(1, |r| r.iteration.max(1)) as f64;
        for (model, label, cl) in LEVELS.iter().take(2) {
            if let Some(d) = s.get("calibration", model) {
                for (c, v) in [(&mut cp, d.mean_pos_m * 1e3), (&mut cr, d.mean_rot_rad)] {
                    c.series
                        .push(Series::new(*label, *cl, Kind::Dashed, vec![(0.0, v), (last, v)]));
                }
            }
        }
    }
    (cp, cr)
}
