//! `poecal bench defaults`: the default calibration against a grid of tuned settings on
//! pose-table sessions (a lab's export: one row per pose), held out as a user would check.
//!
//! Each session's rows are split into `--outer-folds` folds (fold k holds out the rows
//! i mod 3 = k, in table order); on the other rows the measurement frame is registered in
//! closed form and then:
//! - **default**: what stage `calibrate` and `poecal calibrate` do with no setting given
//!   ([`poecal::measurement::cv::choose`] with [`Choice::default`]: 10-fold cross-validation
//!   over the three candidates and the λ grid from the data, the choice refitted);
//! - **tuned**: every candidate × λ of a fixed grid (0, 1e-8 … 1e-5), plain or MAP, each
//!   fitted with up to 300 iterations.
//!
//! The held-out error is the mean position error ΔP over every held-out row (each row is
//! held out once), pooled over the folds. Printed: the grid, the default, and the default
//! against the best tuned setting (the target: within 3 %), with the iterations, the
//! convergence status and the wall time of the fits.

use crate::cli::BenchDefaultsArgs;
use anyhow::{Context, Result, bail};
use poecal::identification::{DeviationSummary, Measurement, PoseDeviation};
use poecal::ingest::table_session::read_measurement_table;
use poecal::ingest::{SessionFile, SessionSource, load_model};
use poecal::lie::Se3;
use poecal::measurement::cv::{Choice, Start, choose};
use poecal::measurement::prior::Candidate;
use poecal::measurement::register::{Apply, register_start, to_base};
use poecal::measurement::{
    CalibOptions, Calibration, Data, Measure, MeasurementKind, PointPose, PointSet, kinds, solve,
};
use poecal::model::Model;
use std::collections::BTreeSet;
use std::path::Path;
use std::time::Instant;

/// The fixed λ grid of the tuned settings.
const TUNED_LAMBDAS: [f64; 8] = [0.0, 1e-8, 3e-8, 1e-7, 3e-7, 1e-6, 3e-6, 1e-5];

/// A table session's rows as measurements in the tracker frame, and its model.
fn load(path: &Path) -> Result<(Model, Data, MeasurementKind)> {
    let s = SessionFile::load(path).with_context(|| format!("reading {}", path.display()))?;
    let (_, model) = load_model(path, &s)?;
    let Ok(SessionSource::Table(cfg)) = s.source() else {
        bail!(
            "{}: not a measurement-table session ([measurements])",
            path.display()
        );
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut quarantine = Vec::new();
    let rows = read_measurement_table(dir, cfg, &model, &mut quarantine)?;
    if rows.iter().all(|r| r.quat_wxyz.is_some()) {
        let poses = rows
            .iter()
            .filter_map(|r| {
                let [w, x, y, z] = r.quat_wxyz?;
                let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
                Some(Measurement {
                    pose_id: r.pose_id,
                    q: r.q.clone(),
                    t_meas: Se3::new(q.to_rotation_matrix().into_inner(), r.pos_m),
                    tau: None,
                })
            })
            .collect();
        return Ok((model, Data::Poses(poses), kinds::POSE));
    }
    let poses = rows
        .iter()
        .map(|r| PointPose {
            pose_id: r.pose_id,
            q: r.q.clone(),
            points: vec![Some(r.pos_m)],
            tau: None,
        })
        .collect();
    let set = PointSet {
        markers: vec![1],
        poses,
    };
    Ok((model, Data::Points(set), kinds::POINT))
}

/// The rows of `data` in (`inside`) or out of outer fold `k` of `folds` (row i mod folds).
fn fold(data: &Data, folds: usize, k: usize, inside: bool) -> Data {
    let ids: BTreeSet<i64> = (0..data.len())
        .filter(|i| (i % folds == k) == inside)
        .map(|i| data.pose_id(i))
        .collect();
    data.subset(&ids)
}

/// One outer fold: its raw training rows, and registered on them the start, the training
/// rows and the held-out rows in the base frame.
struct Outer {
    raw_train: Data,
    start: poecal::measurement::Estimate,
    train: Data,
    test: Data,
}

fn outer_folds(model: &Model, data: &Data, meas: &Measure, folds: usize) -> Result<Vec<Outer>> {
    (0..folds)
        .map(|k| {
            let raw_train = fold(data, folds, k, false);
            let (start, train, reg) =
                register_start(model, &raw_train, meas, Apply::ToData).with_context(|| {
                    format!(
                        "outer fold {}: the training rows do not determine a registration",
                        k + 1
                    )
                })?;
            let test = to_base(&fold(data, folds, k, true), &reg.t_base_meas);
            Ok(Outer {
                raw_train,
                start,
                train,
                test,
            })
        })
        .collect()
}

/// The pooled held-out deviations of a fit per fold, and the fits.
struct Scored {
    held_out_m: f64,
    fits: Vec<Calibration>,
    seconds: f64,
}

fn score(folds: &[Outer], fit: impl Fn(&Outer) -> Result<Calibration>) -> Result<Scored> {
    let t0 = Instant::now();
    let mut devs: Vec<PoseDeviation> = Vec::new();
    let mut fits = Vec::new();
    for f in folds {
        let cal = fit(f)?;
        let est = poecal::measurement::Estimate {
            model: cal.model.clone(),
            torques: None,
            offsets: cal.offsets.clone(),
        };
        devs.extend(poecal::measurement::evaluate(&est, &f.test));
        fits.push(cal);
    }
    Ok(Scored {
        held_out_m: DeviationSummary::from_deviations(&devs).mean_pos_m,
        fits,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

fn iterations(fits: &[Calibration]) -> String {
    let its: Vec<String> = fits
        .iter()
        .map(|c| (c.iterations.len() - 1).to_string())
        .collect();
    let unconverged = fits.iter().filter(|c| !c.converged).count();
    format!(
        "{}{}",
        its.join("/"),
        if unconverged > 0 {
            format!(" ({unconverged} not converged)")
        } else {
            String::new()
        }
    )
}

/// The cross-validated procedure `choice` on every outer fold, printed as one row.
fn cross_validated(
    model: &Model,
    folds: &[Outer],
    meas: &Measure,
    choice: &Choice,
    name: &str,
) -> Result<Scored> {
    let base = CalibOptions::default();
    let chosen: std::cell::RefCell<Vec<String>> = Default::default();
    let s = score(folds, |f| {
        let c = choose(
            Start::Register {
                model,
                apply: Apply::ToData,
            },
            &f.raw_train,
            &f.start,
            &f.train,
            meas,
            &base,
            choice,
        )?;
        chosen.borrow_mut().push(format!(
            "{}{} λ={:.2e}",
            c.options.candidate,
            if c.options.compliance { "+compliance" } else { "" },
            c.options.prior.lambda
        ));
        Ok(solve(&f.start, &f.train, meas, &c.options)?)
    })?;
    println!(
        "  {name:<30} {:>10.4}  {:<20} {:>8.3}   chose {}",
        s.held_out_m * 1e3,
        iterations(&s.fits),
        s.seconds,
        chosen.borrow().join(", ")
    );
    Ok(s)
}

/// One session: the grid, the default and the verdict. Returns default / best − 1.
fn bench_session(path: &Path, a: &BenchDefaultsArgs) -> Result<f64> {
    let (model, data, kind) = load(path)?;
    let meas = Measure::new(kind, 1);
    let folds = outer_folds(&model, &data, &meas, a.outer_folds)?;
    println!(
        "{}: {} ({} joints), {} rows of kind {kind}; held-out ΔP (mm) pooled over {} folds (fold k: rows i mod {} = k)",
        path.display(),
        model.name,
        model.n_joints(),
        data.len(),
        a.outer_folds,
        a.outer_folds
    );
    println!(
        "  {:<30} {:>10}  {:<20} {:>8}",
        "setting", "held-out", "iterations per fold", "wall s"
    );
    let mut best: Option<(f64, String)> = None;
    // With inertias the grid has the full candidate with compliance too (what the default
    // cross-validates): its best is then a tuned setting like any other.
    let compliance: &[bool] = if model.mass.is_some() {
        &[false, true]
    } else {
        &[false]
    };
    let grid = compliance.iter().flat_map(|&c| {
        Candidate::ALL
            .into_iter()
            .filter(move |k| !c || *k == Candidate::Full)
            .flat_map(move |k| TUNED_LAMBDAS.into_iter().map(move |l| (k, l, c)))
    });
    for (candidate, lambda, compliance) in grid {
        {
            let opts = CalibOptions {
                candidate,
                max_iterations: 300,
                prior: poecal::measurement::prior::Prior {
                    lambda,
                    ..Default::default()
                },
                compliance,
                ..CalibOptions::default()
            };
            let plus = if compliance { "+compliance" } else { "" };
            let name = format!("{candidate}{plus} λ={lambda:e}");
            match score(&folds, |f| Ok(solve(&f.start, &f.train, &meas, &opts)?)) {
                Ok(s) => {
                    println!(
                        "  {name:<30} {:>10.4}  {:<20} {:>8.3}",
                        s.held_out_m * 1e3,
                        iterations(&s.fits),
                        s.seconds
                    );
                    if best.as_ref().is_none_or(|b| s.held_out_m < b.0) {
                        best = Some((s.held_out_m, name));
                    }
                }
                Err(e) => println!("  {name:<30} {:>10}  {e}", "-"),
            }
        }
    }
    let default = cross_validated(
        &model,
        &folds,
        &meas,
        &Choice::default(),
        "default (cross-validated)",
    )?;
    let mut variant = Choice::default();
    if let Some(r) = a.variant_repeats {
        variant.repeats = r;
    }
    if let Some(f) = &a.variant_factors {
        variant.lambda_factors = f.clone();
    }
    if let Some(k) = a.variant_folds {
        variant.folds = k;
    }
    if let Some(c) = a.variant_compliance {
        variant.compliance = c;
    }
    if variant != Choice::default() {
        let name = format!(
            "variant ({}×{} folds, σ̂² × {:?}{})",
            variant.repeats,
            variant.folds,
            variant.lambda_factors,
            if variant.compliance { "" } else { ", no compliance" }
        );
        cross_validated(&model, &folds, &meas, &variant, &name)?;
    }
    let s = default;
    let t_fit = Instant::now();
    let last = folds.last().context("no folds")?;
    let fit = solve(&last.start, &last.train, &meas, &CalibOptions::default())?;
    let fit_s = t_fit.elapsed().as_secs_f64();
    let (b, name) = best.context("no tuned setting could be fitted")?;
    let ratio = s.held_out_m / b - 1.0;
    println!(
        "  default {:.4} mm vs best tuned {:.4} mm ({name}): {:+.1} % (target: within +3 %); one plain full fit {:.4} s ({} iterations, {})",
        s.held_out_m * 1e3,
        b * 1e3,
        ratio * 100.0,
        fit_s,
        fit.iterations.len() - 1,
        fit.status.describe()
    );
    Ok(ratio)
}

pub fn defaults(a: BenchDefaultsArgs) -> Result<()> {
    let t0 = Instant::now();
    let mut worst = f64::NEG_INFINITY;
    for path in &a.sessions {
        worst = worst.max(bench_session(Path::new(path), &a)?);
        println!();
    }
    println!(
        "verdict: default within 3 % of the best tuned setting on every session: {} (worst {:+.1} %); {:.1} s",
        if worst <= 0.03 { "yes" } else { "no" },
        worst * 100.0,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
