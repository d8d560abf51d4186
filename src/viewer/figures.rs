//! The figures of the recording: the selection's search history (Fig. 6), ΔP and ΔR per
//! iteration (Fig. 4, grouped bars logged on finish) and the parameter corrections — static
//! bar charts with their own x axis, so they show on every timeline.

use super::hooks::grey;
use super::sdk as rerun;
use super::{Run, Viewer, ViewerError, rr};
use crate::table::codec::columns::{CalibrationIterations, Parameters, SelectionHistory};
use std::collections::BTreeMap;

impl Viewer {
    pub(super) fn history(&self, run: &str, h: &SelectionHistory) -> Result<(), ViewerError> {
        let gens: Vec<f64> = h.generation.iter().map(|g| *g as f64).collect();
        for (c, v, dx, color) in [
            ("best", &h.best, -0.2, rerun::Color::from_rgb(90, 200, 90)),
            ("mean", &h.mean, 0.2, rerun::Color::from_rgb(240, 160, 40)),
        ] {
            let x: Vec<f64> = gens.iter().map(|g| g + dx).collect();
            self.rec
                .log_static(
                    format!("selection/{run}/{c}"),
                    &rerun::BarChart::new(v.clone())
                        .with_abscissa(x)
                        .with_widths([0.4f32])
                        .with_color(color),
                )
                .map_err(rr)?;
        }
        Self::run_mut(&mut *self.state.lock().map_err(rr)?, run).history_rows = h.generation.len();
        Ok(())
    }

    pub(super) fn iterations(
        &self,
        run: &str,
        its: &CalibrationIterations,
        status: Option<crate::measurement::solve::lm::Status>,
    ) -> Result<(), ViewerError> {
        // ΔR is NaN without orientation measured (point and marker kinds).
        let rows: Vec<(i64, f64, f64)> = (0..its.iteration.len())
            .map(|k| (its.iteration[k], its.mean_pos_err_m[k], its.mean_rot_err_rad[k]))
            .collect();
        let family = Self::run_mut(&mut *self.state.lock().map_err(rr)?, run).family;
        if let (Some(a), Some(b), false) = (rows.first(), rows.last(), family) {
            self.note(
                &format!("log/calibration/{run}"),
                &format!(
                    "calibration {run}: ΔP {:.4} → {:.4} mm{} in {} iterations{}",
                    a.1 * 1e3,
                    b.1 * 1e3,
                    if a.2.is_nan() {
                        String::new()
                    } else {
                        format!(", ΔR {:.6} → {:.6} rad", a.2, b.2)
                    },
                    b.0,
                    // How the solver ended (the table's last row).
                    status.map_or(String::new(), |s| format!(", {}", s.describe()))
                ),
            )?;
        }
        Self::run_mut(&mut *self.state.lock().map_err(rr)?, run).iterations = rows;
        Ok(())
    }

    /// Fig. 4 as grouped bars: every run beside the others at each iteration (logged on
    /// finish, when the number of runs is known).
    pub(super) fn iteration_bars(&self, runs: &BTreeMap<String, Run>) -> Result<(), ViewerError> {
        let head: Vec<(&String, &Run)> = runs
            .iter()
            .filter(|(_, r)| !r.family && !r.iterations.is_empty())
            .collect();
        let w = 0.8 / head.len().max(1) as f64;
        for (j, (run, r)) in runs.iter().filter(|(_, r)| !r.iterations.is_empty()).enumerate() {
            let k = head.iter().position(|(h, _)| *h == run);
            let dx = k.map(|k| (k as f64 - (head.len() as f64 - 1.0) / 2.0) * w);
            let color = super::layout::palette(k.unwrap_or(j));
            let x: Vec<f64> = r
                .iterations
                .iter()
                .map(|i| i.0 as f64 + dx.unwrap_or(0.0))
                .collect();
            for (c, v) in [
                (
                    "dP_mm",
                    r.iterations.iter().map(|i| i.1 * 1e3).collect::<Vec<_>>(),
                ),
                ("dR_rad", r.iterations.iter().map(|i| i.2).collect()),
            ] {
                if v.iter().all(|x| x.is_nan()) {
                    continue;
                }
                self.rec
                    .log_static(
                        format!("calibration/{run}/{c}"),
                        &rerun::BarChart::new(v)
                            .with_abscissa(x.clone())
                            .with_widths([(if dx.is_some() { w } else { 0.8 }) as f32])
                            .with_color(color),
                    )
                    .map_err(rr)?;
            }
        }
        Ok(())
    }

    /// δp of each identified parameter in mm (v) or mrad (ω), with 2σ beside it.
    pub(super) fn parameters(&self, run: &str, p: &Parameters) -> Result<(), ViewerError> {
        let v = &p.value;
        let s: Vec<f64> = p
            .std
            .iter()
            .map(|x| x.filter(|x| x.is_finite()).unwrap_or(0.0))
            .collect();
        let k: Vec<f64> = (0..v.len()).map(|k| k as f64).collect();
        for (c, vals, dx, color) in [
            (
                "correction",
                v.iter().map(|x| x * 1e3).collect::<Vec<_>>(),
                -0.2,
                rerun::Color::from_rgb(60, 140, 255),
            ),
            ("two_sigma", s.iter().map(|x| 2e3 * x).collect(), 0.2, grey(170)),
        ] {
            self.rec
                .log_static(
                    format!("calibration/{run}/{c}"),
                    &rerun::BarChart::new(vals)
                        .with_abscissa(k.iter().map(|x| x + dx).collect::<Vec<f64>>())
                        .with_widths([0.4f32])
                        .with_color(color),
                )
                .map_err(rr)?;
        }
        Self::run_mut(&mut *self.state.lock().map_err(rr)?, run).has_parameters = true;
        Ok(())
    }
}
