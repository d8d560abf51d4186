//! Iterative calibration for any measurement kind (Fig. 2 of the paper, generalised):
//! stack the kind's weighted residuals r and Jacobians J over the poses, solve J δ = r by
//! SVD (eq. 7), update the frames by eq. (8) and the marker offsets additively, repeat until
//! the mean errors change by less than the tolerance.
//!
//! The step is Gauss–Newton while it lowers the cost ‖r‖², and a Levenberg–Marquardt trust
//! region with Moré's column scaling and Nielsen's damping update where it does not; the
//! iteration stops on the scaled gradient, the cost reduction or (the paper's rule) the
//! change of the mean errors, and says how it ended — converged, iteration cap, stalled —
//! in [`Calibration::status`] ([`lm`] has the formulas and tolerances). Far from the
//! optimum the damping keeps a start of tens of centimetres and degrees from diverging (a
//! point 90° off converges where Gauss–Newton alone ends 77 mm away, see the tests); on a
//! well-posed problem near it every Gauss–Newton step is taken and the iteration is the
//! paper's; on an ill-conditioned one (a spherical wrist seen through one marker near its
//! centre) the damped steps converge where Gauss–Newton steps overshoot. Large starts are
//! registered in closed form first ([`super::register`]).
//!
//! Options choose a candidate model (a subset of the unknowns) and a prior; with a prior
//! (λ > 0) the system is augmented by its rows (MAP, see [`super::prior`]) and the cost is
//! ‖r‖² + λ Σ (x_k/σ_k)² throughout, damping included.

use super::kinds::Observed;
use super::prior::{Candidate, Prior};
use super::robust::{Loss, residual_norms};
use super::{Data, Estimate, Measure, Unknowns, evaluate};
use crate::identification::{CalibError, DeviationSummary, Measurement, rank_and_condition};
use crate::model::Model;
use estimates::parameter_estimates;
use lm::{Damping, Status, Test};
use nalgebra::{DMatrix, DVector, Vector3};
use system::{PriorRows, augmented_system, cost, stacked_residual};

/// Options of [`solve`] and [`calibrate`].
#[derive(Clone, Debug, PartialEq)]
pub struct CalibOptions {
    /// Stop when a Gauss–Newton step changes the mean position (m) and orientation (rad)
    /// errors by less than this (the paper's rule; the gradient and cost tests of [`lm`]
    /// apply too). 0: take every iteration `max_iterations` allows.
    pub tolerance: f64,
    /// Maximum number of least-squares iterations.
    pub max_iterations: usize,
    /// Singular values below `rank_tolerance · σ_max` count as zero.
    pub rank_tolerance: f64,
    /// Levenberg–Marquardt steps where a Gauss–Newton step does not reduce the cost.
    pub damping: bool,
    /// Which parameters are estimated (default: the full identifiable set).
    pub candidate: Candidate,
    /// A prior on the parameters' change from the start (default: off, λ = 0).
    pub prior: Prior,
    /// Loss: l2 (the paper's), or Huber / Cauchy by IRLS ([`super::robust`]).
    pub loss: Loss,
    /// Estimate joint compliances under gravity too ([`crate::model::compliance`]; needs the
    /// model's inertias): one c_i for every joint whose torque acts in some pose.
    pub compliance: bool,
}

impl Default for CalibOptions {
    fn default() -> Self {
        CalibOptions {
            tolerance: 1e-9,
            max_iterations: 100,
            rank_tolerance: 1e-10,
            damping: true,
            candidate: Candidate::Full,
            prior: Prior::default(),
            loss: Loss::L2,
            compliance: false,
        }
    }
}

/// Alias: the options are the same for every kind.
pub type SolveOptions = CalibOptions;

/// One row of the per-iteration record (Fig. 4). Iteration 0 is the starting model.
#[derive(Clone, Debug, PartialEq)]
pub struct IterationRecord {
    pub iteration: usize,
    pub summary: DeviationSummary,
    /// ‖δ‖ of the step that produced this model (0 for iteration 0).
    pub step_norm: f64,
    /// Condition number σ_max/σ_min of the stacked reduced J used for the step (0 for iteration 0).
    pub condition_number: f64,
    /// Cost ‖r‖² of this model (+ the prior's λ Σ (x_k/σ_k)²; IRLS-weighted with a robust loss).
    pub cost: f64,
    /// Scaled gradient of the cost at this model, max_k |J_kᵀ r| / (‖J_k‖ ‖r‖) ([`lm`]).
    pub gradient: f64,
    /// Levenberg–Marquardt λ of the step that produced this model (0: Gauss–Newton, and at
    /// iteration 0).
    pub damping: f64,
    /// How the iteration ended, on the last record; None on the others.
    pub status: Option<Status>,
}

impl IterationRecord {
    /// A record with its cost and gradient still to be evaluated (NaN), no damping, no status.
    fn new(iteration: usize, summary: DeviationSummary, step_norm: f64, condition_number: f64) -> Self {
        IterationRecord {
            iteration,
            summary,
            step_norm,
            condition_number,
            cost: f64::NAN,
            gradient: f64::NAN,
            damping: 0.0,
            status: None,
        }
    }
}

/// One estimated parameter: total correction relative to the starting estimate and its
/// standard deviation from the residual variance and (JᵀJ)⁻¹.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterEstimate {
    pub name: String,
    /// Frame index (0-based) of the component; for a marker offset, the tool frame; for a
    /// compliance, the joint (0-based: the joint after this frame).
    pub frame: usize,
    /// 0–5: twist component (v, ω); 6–8: marker offset x, y, z; 9: a joint's compliance
    /// ([`super::unknowns::component_name`]).
    pub component: usize,
    /// log(T_start⁻¹ T_calibrated) of the frame (m or rad), or the offset's change (m).
    pub value: f64,
    /// Estimated standard deviation (m or rad); NaN when there are no spare equations.
    pub std: f64,
}

/// Result of a calibration.
#[derive(Clone, Debug)]
pub struct Calibration {
    pub model: Model,
    /// Calibrated marker offsets (markers kind; empty otherwise).
    pub offsets: Vec<Vector3<f64>>,
    pub iterations: Vec<IterationRecord>,
    pub rank: usize,
    pub n_params: usize,
    pub parameters: Vec<ParameterEstimate>,
    /// Whether a stopping test was met before `max_iterations` (= `status.is_converged()`).
    pub converged: bool,
    /// How the iteration ended: converged (and by which test), iteration cap or stalled.
    pub status: Status,
    /// Iterations whose step needed Levenberg–Marquardt damping.
    pub damped_steps: usize,
    /// Robust loss: each pose's (pose_id, final IRLS weight, residual norm); empty for l2.
    pub pose_weights: Vec<(i64, f64, f64)>,
    /// Covariance of the estimated parameters σ̂² (JᵀJ)⁻¹ (augmented with a prior; NaN when
    /// singular), in the order of `parameters`.
    pub covariance: DMatrix<f64>,
    /// σ̂²: the variance of one weighted residual row.
    pub residual_variance: f64,
    /// σ_e²: the variance of one position coordinate's residual (m²), Σ ΔP_i² / (3N) scaled
    /// by rows / (rows − m) for the parameters fitted.
    pub position_variance: f64,
}

/// The same type under its generic name.
pub type Solution = Calibration;

/// Checks measurements against the estimate: joint counts, finite values, kind vs data.
fn validate(est: &Estimate, data: &Data, meas: &Measure) -> Result<(), CalibError> {
    let n = est.model.n_joints();
    let mismatch = |what: String| Err(CalibError::KindMismatch(what));
    match (meas.kind.is_6d(), data) {
        (true, Data::Points(_)) => {
            return mismatch(format!("{} needs 6D poses, the data are points", meas.kind));
        }
        (false, Data::Poses(_)) => {
            return mismatch(format!("{} needs points, the data are 6D poses", meas.kind));
        }
        (false, Data::Points(p)) if p.markers.len() != meas.n_markers => {
            return mismatch(format!(
                "{} markers in the data, {} expected",
                p.markers.len(),
                meas.n_markers
            ));
        }
        _ => {}
    }
    if meas.kind.estimates_offsets() && est.offsets.len() != meas.n_markers {
        return mismatch(format!(
            "{} marker offsets for {} markers",
            est.offsets.len(),
            meas.n_markers
        ));
    }
    for i in 0..data.len() {
        let (id, q) = (data.pose_id(i), data.q(i));
        if q.len() != n {
            return Err(CalibError::JointCount {
                pose_id: id,
                got: q.len(),
                expected: n,
            });
        }
        if q.iter().any(|x| !x.is_finite()) {
            return Err(CalibError::NonFinite {
                pose_id: id,
                what: "a joint value".into(),
            });
        }
        let finite = match data.observed(i) {
            Observed::Pose(t) => t.trans.iter().chain(t.rot.iter()).all(|x| x.is_finite()),
            Observed::Points(p) => p.iter().flatten().all(|x| x.iter().all(|v| v.is_finite())),
        };
        if !finite {
            return Err(CalibError::NonFinite {
                pose_id: id,
                what: "the measurement".into(),
            });
        }
    }
    Ok(())
}

/// The system linearised at the current estimate: J (`a`), r (`b`), JᵀJ, Jᵀr, the cost ‖r‖²
/// and the SVD of J (the Gauss–Newton step, eq. 7).
struct Linearised {
    svd: nalgebra::SVD<f64, nalgebra::Dyn, nalgebra::Dyn>,
    a: DMatrix<f64>,
    b: DVector<f64>,
    h: DMatrix<f64>,
    g: DVector<f64>,
    c0: f64,
}

impl Linearised {
    /// The (weighted, prior-augmented) system at `est`.
    fn at(
        est: &Estimate,
        data: &Data,
        meas: &Measure,
        unk: &Unknowns,
        w: Option<&[f64]>,
        prior: Option<&PriorRows>,
    ) -> Self {
        let (a, b) = augmented_system(est, data, meas, unk, w, prior);
        let (h, g) = (a.transpose() * &a, a.transpose() * &b);
        let c0 = b.norm_squared();
        let svd = a.clone().svd(true, true);
        Linearised { svd, a, b, h, g, c0 }
    }
}

/// One accepted step from `est` ([`lm`]): the next estimate, the step δ, its cost and the
/// λ it was taken with (0: Gauss–Newton); None when no step lowers the cost.
#[allow(clippy::too_many_arguments)]
fn take_step(
    est: &Estimate,
    data: &Data,
    meas: &Measure,
    unk: &Unknowns,
    lin: &Linearised,
    damping: &mut Damping,
    prior: Option<&PriorRows>,
    w: Option<&[f64]>,
    it: usize,
) -> Result<Option<(Estimate, DVector<f64>, f64, f64)>, CalibError> {
    let Linearised { svd, a, b, h, g, c0 } = lin;
    let c0 = *c0;
    let cost_of = |delta: &DVector<f64>| {
        let mut cand = est.clone();
        unk.apply(&mut cand, delta.as_slice());
        let c = cost(&cand, data, meas, w) + prior.map_or(0.0, |p| p.cost(delta));
        (cand, c)
    };
    for tries in 0.. {
        let lambda = damping.lambda;
        let trial = if lambda == 0.0 {
            let delta = svd
                .solve(b, 0.0)
                .map_err(|_| CalibError::Diverged { iteration: it })?;
            let predicted = 2.0 * delta.dot(g) - (h * &delta).dot(&delta);
            Some(lm::Trial { delta, predicted })
        } else {
            damping.damped(h, g).and_then(|t| {
                let r_h = {
                    let mut cand = est.clone();
                    unk.apply(&mut cand, (&t.trial.delta * lm::ACCEL_STEP).as_slice());
                    stacked_residual(&cand, data, meas, w)
                };
                damping.accelerated(t, a, b, &r_h)
            })
        };
        if let Some(t) = trial {
            let (cand, c1) = cost_of(&t.delta);
            // Gauss–Newton: within rounding of the cost (the paper's step); damped: lower.
            let accepted = if lambda == 0.0 {
                c1 <= c0 * (1.0 + 1e-9) || !damping.enabled
            } else {
                c1 < c0
            };
            if accepted {
                damping.accept((c0 - c1) / t.predicted);
                return Ok(Some((cand, t.delta, c1, lambda)));
            }
        }
        if !damping.reject(tries) {
            return Ok(None);
        }
    }
    Ok(None)
}

/// The unknowns of `opts` for `data`, and the start they are estimated from: with
/// compliance, one c_i per joint whose gravity torque acts in some pose (starting from the
/// model's compliance, or zero), the torques held at the start model's
/// ([`Estimate::with_frozen_torques`]); a compliant start is loaded by its frozen torques.
fn unknowns(
    start: &Estimate,
    data: &Data,
    meas: &Measure,
    opts: &CalibOptions,
) -> Result<(Estimate, Unknowns), CalibError> {
    let mut unk = opts.candidate.unknowns(&start.model, meas.kind, meas.n_markers);
    let mut start = start.clone();
    if opts.compliance {
        unk.compliance = if data.has_torques() {
            // Measured torques load the joints: no inertias needed.
            let n = start.model.n_joints();
            crate::model::compliance::varying_joints(n, (0..data.len()).filter_map(|i| data.tau(i)))
        } else {
            if start.model.mass.is_none() {
                return Err(CalibError::NoInertias {
                    model: start.model.name.clone(),
                });
            }
            let qs: Vec<&[f64]> = (0..data.len()).map(|i| data.q(i)).collect();
            start.model.loaded_joints_of(&qs)
        };
        let n = start.model.n_joints();
        start.model.compliance.get_or_insert_with(|| vec![0.0; n]);
    }
    Ok((start.with_frozen_torques(), unk))
}

/// At least as many measured rows as identifiable parameters (else `TooFewPoses`).
pub fn check_rows(model: &Model, data: &Data, meas: &Measure) -> Result<(), CalibError> {
    check_rows_for(data, meas, meas.unknowns(model).len())
}

/// At least `m` measured rows.
fn check_rows_for(data: &Data, meas: &Measure, m: usize) -> Result<(), CalibError> {
    let rows: usize = (0..data.len()).map(|i| meas.seen_rows(data.observed(i))).sum();
    if rows < m {
        return Err(CalibError::TooFewPoses {
            poses: data.len(),
            rows,
            params: m,
            min_poses: m.div_ceil(meas.rows().max(1)),
        });
    }
    Ok(())
}

/// Calibrates `start` on `data` with measurement kind `meas` (see the module docs). The
/// estimate's offsets are the markers' starting offsets (markers kind).
pub fn solve(
    start: &Estimate,
    data: &Data,
    meas: &Measure,
    opts: &CalibOptions,
) -> Result<Calibration, CalibError> {
    validate(start, data, meas)?;
    let (start, unk) = &unknowns(start, data, meas, opts)?;
    let m = unk.len();
    let weights = opts.prior.weights(&start.model, &unk);
    if weights.is_none() {
        // With a prior every parameter has a row of its own: fewer poses are solvable.
        check_rows_for(data, meas, m)?;
    }
    let mut acc = DVector::<f64>::zeros(m);
    let mut est = start.clone();
    let mut iterations = vec![IterationRecord::new(
        0,
        DeviationSummary::from_deviations(&evaluate(&est, data)),
        0.0,
        0.0,
    )];
    let (mut rank, mut damped_steps) = (0, 0);
    let mut status = Status::IterationCap;
    let mut damping = Damping::new(opts.damping);
    for it in 1..=opts.max_iterations {
        crate::progress::report("iteration", it as u64, opts.max_iterations as u64);
        est.freeze_torques();
        let w = opts.loss.weights(&residual_norms(&est, data, meas));
        let prior = weights.as_ref().map(|w| PriorRows { w, acc: &acc });
        let lin = Linearised::at(&est, data, meas, &unk, w.as_deref(), prior.as_ref());
        let (c0, gradient) = (lin.c0, lm::scaled_gradient(&lin.h.diagonal(), &lin.g, lin.c0));
        if let Some(last) = iterations.last_mut() {
            (last.cost, last.gradient) = (c0, gradient);
        }
        let (r, cond) = rank_and_condition(&lin.svd.singular_values, opts.rank_tolerance);
        rank = r;
        check_rank(r, m, &est, data, meas)?;
        // tolerance = 0: every iteration the cap allows (the paper's Fig. 4 takes ten).
        if opts.tolerance > 0.0 && gradient <= lm::GRADIENT_TOLERANCE {
            status = Status::Converged { by: Test::Gradient };
            break;
        }
        damping.observe(&lin.h);
        let Some((next, step, c1, lambda)) = take_step(
            &est,
            data,
            meas,
            &unk,
            &lin,
            &mut damping,
            prior.as_ref(),
            w.as_deref(),
            it,
        )?
        else {
            status = Damping::no_descent_status(gradient);
            break;
        };
        let gauss_newton = lambda == 0.0;
        if !gauss_newton {
            damped_steps += 1;
        }
        est = next;
        est.freeze_torques();
        acc += &step;
        let summary = DeviationSummary::from_deviations(&evaluate(&est, data));
        if !(summary.mean_pos_m.is_finite() && (summary.mean_rot_rad.is_finite() || !meas.kind.is_6d())) {
            return Err(CalibError::Diverged { iteration: it });
        }
        let prev = iterations[iterations.len() - 1].summary;
        iterations.push(IterationRecord {
            cost: c1,
            damping: lambda,
            ..IterationRecord::new(it, summary, step.norm(), cond)
        });
        if let Some(s) = stop_after_step(&prev, &summary, gauss_newton, c0, c1, opts) {
            status = s;
            break;
        }
    }
    let prior = weights.as_ref().map(|w| PriorRows { w, acc: &acc });
    let status = close(
        &mut iterations,
        status,
        &est,
        data,
        meas,
        &unk,
        opts,
        prior.as_ref(),
    );
    let progress = Progress {
        iterations,
        rank,
        status,
        damped_steps,
    };
    Ok(finish(
        start,
        est,
        data,
        meas,
        &unk,
        opts,
        weights.as_ref(),
        &acc,
        progress,
    ))
}

/// The stopping tests after an accepted step from `c0` to `c1` ([`lm`]): the paper's rule
/// on a Gauss–Newton step (the mean errors changed by less than the tolerance), then the
/// cost's relative reduction; none with tolerance 0 (every iteration the cap allows).
fn stop_after_step(
    prev: &DeviationSummary,
    now: &DeviationSummary,
    gauss_newton: bool,
    c0: f64,
    c1: f64,
    opts: &CalibOptions,
) -> Option<Status> {
    let change = (prev.mean_pos_m - now.mean_pos_m)
        .abs()
        .max((prev.mean_rot_rad - now.mean_rot_rad).abs());
    if gauss_newton && change < opts.tolerance {
        return Some(Status::Converged { by: Test::Errors });
    }
    (opts.tolerance > 0.0 && c0 - c1 <= lm::COST_TOLERANCE * c0)
        .then_some(Status::Converged { by: Test::Cost })
}

/// The last record's cost, gradient (at the final estimate, when the loop ended before
/// taking it) and status; the cap reached at a minimum is a converged fit.
#[allow(clippy::too_many_arguments)]
fn close(
    iterations: &mut [IterationRecord],
    mut status: Status,
    est: &Estimate,
    data: &Data,
    meas: &Measure,
    unk: &Unknowns,
    opts: &CalibOptions,
    prior: Option<&PriorRows>,
) -> Status {
    let Some(last) = iterations.last_mut() else {
        return status;
    };
    if last.gradient.is_nan() {
        let w = opts.loss.weights(&residual_norms(est, data, meas));
        let (a, b) = augmented_system(est, data, meas, unk, w.as_deref(), prior);
        let c = b.norm_squared();
        let h_diag = DVector::from_iterator(a.ncols(), a.column_iter().map(|c| c.norm_squared()));
        (last.cost, last.gradient) = (c, lm::scaled_gradient(&h_diag, &(a.transpose() * &b), c));
    }
    if status == Status::IterationCap && last.gradient <= lm::GRADIENT_TOLERANCE {
        status = Status::Converged { by: Test::Gradient };
    }
    last.status = Some(status);
    status
}

/// Full rank, or why not (points on the last joint's axis, or too few distinct poses).
fn check_rank(r: usize, m: usize, est: &Estimate, data: &Data, meas: &Measure) -> Result<(), CalibError> {
    if r < m && !meas.kind.is_6d() && super::unknowns::on_last_axis(&est.model, &est.offsets, 1e-3) {
        return Err(CalibError::PointsOnLastAxis);
    }
    if r < m {
        return Err(CalibError::RankDeficient {
            rank: r,
            required: m,
            poses: data.len(),
        });
    }
    Ok(())
}

/// What the iteration of [`solve`] ended with.
struct Progress {
    iterations: Vec<IterationRecord>,
    rank: usize,
    status: Status,
    damped_steps: usize,
}

/// The calibration from the final estimate: parameters and their covariance, the robust
/// weights, the residual variances.
#[allow(clippy::too_many_arguments)]
fn finish(
    start: &Estimate,
    est: Estimate,
    data: &Data,
    meas: &Measure,
    unk: &Unknowns,
    opts: &CalibOptions,
    weights: Option<&DVector<f64>>,
    acc: &DVector<f64>,
    progress: Progress,
) -> Calibration {
    let m = unk.len();
    let Progress {
        iterations,
        rank,
        status,
        damped_steps,
    } = progress;
    let prior = weights.map(|w| PriorRows { w, acc });
    let norms = residual_norms(&est, data, meas);
    let w = opts.loss.weights(&norms);
    let (parameters, covariance, residual_variance) = parameter_estimates(
        start,
        &est,
        data,
        meas,
        unk,
        prior.as_ref(),
        w.as_deref(),
        opts.prior.lambda,
    );
    let position_variance = estimates::position_variance(&est, data, meas, m);
    let pose_weights = match &w {
        Some(w) => (0..data.len())
            .map(|i| (data.pose_id(i), w[i], norms[i]))
            .collect(),
        None => Vec::new(),
    };
    Calibration {
        model: est.model,
        offsets: est.offsets,
        iterations,
        rank,
        n_params: m,
        parameters,
        converged: status.is_converged(),
        status,
        damped_steps,
        pose_weights,
        covariance,
        residual_variance,
        position_variance,
    }
}

/// The paper's calibration: 6D poses, eq. (5)'s residual, unit weights, no registration.
pub fn calibrate(
    start: &Model,
    poses: &[Measurement],
    opts: &CalibOptions,
) -> Result<Calibration, CalibError> {
    let meas = Measure::new(crate::measurement::kinds::POSE_TWIST, 0);
    solve(&Estimate::of(start), &Data::Poses(poses.to_vec()), &meas, opts)
}

mod estimates;
pub mod lm;
mod system;

#[cfg(test)]
mod tests;

#[cfg(test)]
mod map_tests;

#[cfg(test)]
mod compliance_tests;

#[cfg(test)]
pub(crate) mod convergence_tests;
