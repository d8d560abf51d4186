//! Stage `calibrate`: iterative least squares (eqs. 7–8) on the selected poses of a pool
//! (all of them without a selection), through a measurement kind ([`crate::measurement`]):
//! the measurement frame is registered in closed form first (unless `register = false`),
//! then Gauss–Newton with Levenberg–Marquardt steps where a step does not reduce the cost.

use super::measured::{self, decode_for, registration_note};
use super::params::{Check, ParamError};
use super::{Arity, MEASUREMENTS, Outputs, Port, Renamed, StageCtx, StageError, StageKind};
use crate::measurement::cv::{Choice, Rule, Start, choose};
use crate::measurement::markers::tie_tool_to_markers;
use crate::measurement::prior::{Candidate, Prior};
use crate::measurement::register::Apply;
use crate::measurement::robust::Loss;
use crate::measurement::uncertainty::NamedCovariance;
use crate::measurement::{self, CalibOptions, Calibration, Data, Estimate, Measure, MeasurementKind, kinds};
use crate::table::codec::{self, Table};

crate::stage_params! {
    /// Parameters of stage `calibrate`.
    pub struct CalibrateParams {
        measurement: MeasurementKind = kinds::POSE => "pose (6D, position and orientation error), pose_twist (6D, the paper's eq. 5), point (one point) or markers (k markers)",
        register: bool = true => "register the measurement frame in closed form before iterating (base side, and the tool side: offset, point or marker offsets)",
        max_iterations: usize = 100 => "least-squares iterations at most (the iteration stops earlier on its convergence tests; a fit that reaches this cap says so: status iteration_cap)",
        tolerance: f64 = 1e-9 => "stop when the mean pose errors change less than this (m and rad)",
        weight_position: f64 = 1.0 => "row weight of the position rows (1/m; 1 = unweighted, as in the paper)",
        weight_orientation: f64 = 1.0 => "row weight of the orientation rows (1/rad; 1 = unweighted, as in the paper)",
        damping: bool = true => "Levenberg-Marquardt steps where a Gauss-Newton step does not reduce the cost",
        marker_frame: bool = true => "markers: tie the tool frame to markers 1-3 (origin at 1, x towards 2, 3 in the xy-plane); needs 3 non-collinear markers",
        candidate: Candidate = Candidate::Full => "the parameters estimated: base_tool (base and tool frames), offsets_base_tool (joint offsets, base and tool) or full (the identifiable set)",
        prior_lambda: f64 = 0.0 => "MAP prior strength λ: the variance of one weighted residual row (m², rad²; 1e-6 = rows err by ~1 mm); 0 = plain least squares",
        prior_base_m: f64 = 0.1 => "prior 1σ of the base frame's translation (m): loose, a registration leaves it centimetres off",
        prior_base_rad: f64 = 0.1 => "prior 1σ of the base frame's rotation (rad)",
        prior_tool_m: f64 = 0.1 => "prior 1σ of the tool frame's translation (m): loose, a mounting is known to centimetres",
        prior_tool_rad: f64 = 0.1 => "prior 1σ of the tool frame's rotation (rad)",
        prior_link_m: f64 = 0.01 => "prior 1σ of the link frames' translation (m): tighter than base and tool, loose enough for what the links absorb of deflection and gear errors",
        prior_link_rad: f64 = 0.01 => "prior 1σ of the link frames' rotation (rad)",
        prior_marker_m: f64 = 0.1 => "prior 1σ of each marker offset coordinate (m; markers)",
        compliance: bool = false => "estimate joint compliances under gravity too (q_eff = q − c ⊙ τ_g(q); needs the model's inertias), without cross-validation (with it, cv_compliance decides)",
        prior_compliance: f64 = 1e-3 => "prior 1σ of each revolute joint's compliance (rad/(N·m))",
        prior_compliance_m_per_n: f64 = 1e-5 => "prior 1σ of each prismatic joint's compliance (m/N)",
        cv_compliance: bool = true => "cross-validate every candidate also with joint compliances (candidate+compliance) when the model has inertias: compliance is kept only when it predicts the held-out poses better",
        loss: Loss = Loss::L2 => "l2 (plain least squares, the paper's), huber or cauchy (IRLS: each pose weighted by its residual against the median; see poses weighted down in the summary)",
        cv_folds: usize = 10 => "k-fold cross-validation over cv_candidates × cv_lambdas, choosing the setting with the lowest held-out position error, then refitting on every pose; with fewer poses than k, one pose per fold (leave-one-out); 0 = off (candidate and prior_lambda are used)",
        cv_repeats: usize = 1 => "repeats of the k-fold split, each with its own shuffle (seeds cv_seed, cv_seed + 1, …): more repeats, a steadier choice",
        cv_seed: u64 = 1 => "seed of the shuffle that deals the poses into folds",
        cv_rule: Rule = Rule::Min => "how cross-validation chooses: min (the lowest held-out error) or one_se (the simplest setting within one standard error of the lowest: fewest parameters, then strongest prior)",
        cv_candidates: Vec<String> = vec!["base_tool".into(), "offsets_base_tool".into(), "full".into()] => "candidate models cross-validation chooses among",
        cv_lambdas: Vec<f64> = vec![] => "prior strengths cross-validation chooses among (0 = plain least squares); empty = from the data: 2σ̂², σ̂² the position residual variance of the plain full fit (so cross-validation chooses the candidate)",
    }
}

crate::param_value_via_str!(Candidate, |x| x.name());
crate::param_value_via_str!(Loss, |x| x.name());
crate::param_value_via_str!(Rule, |x| x.name());

impl Check for CalibrateParams {
    fn check(&self) -> Result<(), ParamError> {
        super::params::positive(&[
            ("weight_position", self.weight_position),
            ("weight_orientation", self.weight_orientation),
        ])?;
        if !(self.prior_lambda >= 0.0 && self.prior_lambda.is_finite()) {
            return Err(ParamError::new(
                "prior_lambda",
                format!("must be zero or positive, got {}", self.prior_lambda),
            ));
        }
        let p = self.prior();
        super::params::positive(&[
            ("prior_base_m", p.base_m),
            ("prior_base_rad", p.base_rad),
            ("prior_tool_m", p.tool_m),
            ("prior_tool_rad", p.tool_rad),
            ("prior_link_m", p.link_m),
            ("prior_link_rad", p.link_rad),
            ("prior_marker_m", p.marker_m),
            ("prior_compliance", p.compliance),
            ("prior_compliance_m_per_n", p.compliance_m_per_n),
        ])?;
        if self.cv_folds == 1 {
            return Err(ParamError::new("cv_folds", "must be 0 (off) or at least 2"));
        }
        if self.cv_repeats == 0 {
            return Err(ParamError::new("cv_repeats", "must be at least 1"));
        }
        cv::settings(self, &self.cv_lambdas)?;
        if !(self.tolerance >= 0.0) {
            return Err(ParamError::new(
                "tolerance",
                format!("must be zero or positive, got {}", self.tolerance),
            ));
        }
        Ok(())
    }
}

impl CalibrateParams {
    pub fn options(&self) -> CalibOptions {
        CalibOptions {
            max_iterations: self.max_iterations,
            tolerance: self.tolerance,
            damping: self.damping,
            candidate: self.candidate,
            prior: self.prior(),
            loss: self.loss,
            compliance: self.compliance,
            ..CalibOptions::default()
        }
    }

    /// What cross-validation chooses among (`cv_folds` = 0: none).
    pub fn choice(&self) -> Result<Choice, ParamError> {
        Ok(Choice {
            candidates: cv::candidates(self)?,
            lambdas: self.cv_lambdas.clone(),
            lambda_factors: crate::measurement::cv::LAMBDA_FACTORS.to_vec(),
            folds: self.cv_folds,
            repeats: self.cv_repeats,
            seed: self.cv_seed,
            rule: self.cv_rule,
            compliance: self.cv_compliance,
        })
    }

    /// The MAP prior of the parameters (off when `prior_lambda` = 0).
    pub fn prior(&self) -> Prior {
        Prior {
            lambda: self.prior_lambda,
            base_m: self.prior_base_m,
            base_rad: self.prior_base_rad,
            tool_m: self.prior_tool_m,
            tool_rad: self.prior_tool_rad,
            link_m: self.prior_link_m,
            link_rad: self.prior_link_rad,
            marker_m: self.prior_marker_m,
            compliance: self.prior_compliance,
            compliance_m_per_n: self.prior_compliance_m_per_n,
        }
    }

    /// The measurement kind with its weights, for `n_markers` points per pose.
    pub fn measure(&self, n_markers: usize) -> Measure {
        Measure::new(self.measurement, n_markers).weighted(self.weight_position, self.weight_orientation)
    }
}

mod cv;

/// Stage kind `calibrate`.
pub struct Calibrate;

/// The measurements of the pool (port `pool`: poses or points, told apart by the table's
/// schema) restricted to the `selection`, checked for the kind.
pub(crate) fn pool_data(
    ctx: &StageCtx,
    kind: MeasurementKind,
    pool: &str,
    tie_frame: bool,
) -> Result<(Data, codec::PointFrame, super::Input), StageError> {
    let input = ctx.input(pool)?;
    let (data, frame) = decode_for(kind, input, ctx.model.n_joints())?;
    let data = measured::selected(ctx, data, "selection")?;
    if let (true, Data::Points(set)) = (kind.estimates_offsets(), &data) {
        measured::check_markers(set, input, tie_frame)?;
    }
    Ok((data, frame, input.clone()))
}

/// The compliances a fit estimated, with their standard deviations.
fn compliance_note(ctx: &StageCtx, cal: &Calibration) -> String {
    let list: Vec<String> = cal
        .parameters
        .iter()
        .filter(|p| p.component == crate::measurement::unknowns::COMPLIANCE_COMPONENT)
        .map(|p| {
            format!(
                "{} {:.3e} ± {:.1e}",
                ctx.model.joints[p.frame].name, p.value, p.std
            )
        })
        .collect();
    format!(
        "calibrate: joint compliances (rad/(N·m); m/N for a prismatic joint; table compliance): {}",
        if list.is_empty() {
            "none acts in these poses".to_string()
        } else {
            list.join(", ")
        }
    )
}

fn notes(
    ctx: &StageCtx,
    p: &CalibrateParams,
    opts: &CalibOptions,
    n: usize,
    cal: &Calibration,
    meas: &Measure,
) -> Vec<String> {
    let last = cal.iterations.last().map(|r| r.summary).unwrap_or_default();
    let n_it = cal.iterations.len() - 1;
    let damped = if cal.damped_steps > 0 {
        format!(" ({} damped)", cal.damped_steps)
    } else {
        String::new()
    };
    let dropped = meas.unknowns(ctx.model).dropped(ctx.model);
    let orientation = if p.measurement.is_6d() {
        format!(", ΔR {:.6} rad", last.mean_rot_rad)
    } else {
        String::new()
    };
    let mut lines = Vec::new();
    if opts.candidate != Candidate::Full || opts.prior.is_on() || opts.compliance {
        lines.push(format!(
            "calibrate: candidate model {}{} ({} parameters), MAP prior λ = {} (σ base {} m / {} rad, tool {} m / {} rad, links {} m / {} rad)",
            opts.candidate,
            if opts.compliance { "+compliance" } else { "" },
            cal.n_params,
            cv::lambda(opts.prior.lambda),
            p.prior_base_m,
            p.prior_base_rad,
            p.prior_tool_m,
            p.prior_tool_rad,
            p.prior_link_m,
            p.prior_link_rad
        ));
    }
    if opts.compliance {
        lines.push(compliance_note(ctx, cal));
    }
    if !cal.pose_weights.is_empty() {
        let mut low: Vec<&(i64, f64, f64)> = cal
            .pose_weights
            .iter()
            .filter(|w| w.1 < codec::LOW_WEIGHT)
            .collect();
        low.sort_by(|a, b| a.1.total_cmp(&b.1));
        let list: Vec<String> = low
            .iter()
            .map(|(id, w, e)| format!("pose {id} (weight {w:.3}, residual norm {e:.3e})"))
            .collect();
        lines.push(format!(
            "calibrate: {} loss: {} of {n} poses weighted below {} (table pose_weights){}{}",
            opts.loss,
            low.len(),
            codec::LOW_WEIGHT,
            if list.is_empty() { "" } else { ": " },
            list.join(", ")
        ));
    }
    lines.extend([
        format!(
            "calibrated {} from {} poses: rank {}/{}, {n_it} iterations{damped}, {} (scaled gradient {:.1e})",
            ctx.model.name,
            n,
            cal.rank,
            cal.n_params,
            cal.status.describe(),
            cal.iterations.last().map_or(f64::NAN, |r| r.gradient),
        ),
        format!(
            "calibrate: {} poses, {n_it} iterations, ΔP {:.4} mm{orientation} on the calibration poses ({})",
            n,
            last.mean_pos_m * 1e3,
            p.measurement
        ),
        format!(
            "calibrate: measurement {}: {} identifiable parameters; frame components not estimated: {}",
            p.measurement,
            cal.n_params,
            if dropped.is_empty() {
                "none".to_string()
            } else {
                dropped.join(", ")
            }
        ),
    ]);
    lines
}

impl StageKind for Calibrate {
    type Params = CalibrateParams;
    const NAME: &'static str = "calibrate";
    const SUMMARY: &'static str = "register in closed form, then iterative local POE calibration on the selected poses, per measurement kind";
    const INPUTS: &'static [Port] = &[
        Port::of("pool", Arity::One, &MEASUREMENTS),
        Port::optional("selection", "selection"),
    ];
    const RENAMED_INPUTS: &'static [Renamed] = &[("points", "pool")];
    const OUTPUTS: &'static [Port] = &[
        Port::one("calibration_iterations", "calibration_iterations"),
        Port::one("calibrated_frames", "calibrated_frames"),
        Port::one("parameters", "parameters"),
        Port::optional("calibrated_markers", "marker_offsets"),
        Port::optional("cross_validation", "cross_validation"),
        Port::optional("parameter_covariance", "parameter_covariance"),
        Port::optional("pose_weights", "pose_weights"),
        Port::optional("compliance", "joint_compliance"),
    ];

    fn run(ctx: &StageCtx, p: &CalibrateParams) -> Result<Outputs, StageError> {
        let (data, frame, input) = pool_data(ctx, p.measurement, "pool", p.marker_frame)?;
        let meas = p.measure(data.n_markers());
        measurement::solve::check_rows(ctx.model, &data, &meas)?;
        // Cross-validation registers each fold on its own training poses: it needs them raw.
        let raw = (p.cv_folds > 0 && p.register).then(|| data.clone());
        let (start, data, reg) = measured::start(ctx, &input, data, frame, &meas, p.register)?;
        let qs: Vec<&[f64]> = (0..data.len()).map(|i| data.q(i)).collect();
        super::hints::check_motion(&qs, ctx.model, &input.name)?;
        let opts = p.options();
        let mut out = Outputs::new();
        if let Some(r) = &reg {
            out = out.note(registration_note("calibrate", r));
        }
        let apply = if frame == codec::PointFrame::Tracker {
            Apply::ToData
        } else {
            Apply::ToModel
        };
        let (cv_start, cv_data) = match &raw {
            Some(raw) => (
                Start::Register {
                    model: ctx.model,
                    apply,
                },
                raw,
            ),
            None => (Start::Fixed(&start), &data),
        };
        let chosen = choose(cv_start, cv_data, &start, &data, &meas, &opts, &p.choice()?)?;
        if let Some((s2, grid)) = &chosen.grid {
            out = out.note(cv::grid_note(*s2, grid));
        }
        if let Some(res) = &chosen.cv {
            for line in cv::notes(res, data.len(), p.cv_seed, raw.is_some()) {
                out = out.note(line);
            }
            out = out.table("cross_validation", codec::encode_cross_validation(res)?);
        } else if p.cv_folds > 0 {
            out = out.note(format!(
                "calibrate: no cross-validation: {} poses are too few to hold any out (candidate {}, λ = {})",
                data.len(),
                opts.candidate,
                cv::lambda(opts.prior.lambda)
            ));
        }
        let opts = chosen.options;
        let mut cal = measurement::solve(&start, &data, &meas, &opts)
            .map_err(|e| super::hints::calibration_error(e, &qs, ctx.model, &input.name))?;
        let mut cov = NamedCovariance::of(&cal);
        if p.measurement.estimates_offsets() && p.marker_frame {
            let mut est = Estimate {
                model: cal.model.clone(),
                torques: None,
                offsets: cal.offsets.clone(),
            };
            let n = est.model.n_joints();
            let before = est.model.frames[n];
            tie_tool_to_markers(&mut est)?;
            // offsets m' = E⁻¹ m in the tied tool frame (E = before⁻¹ after): so is their covariance
            cov.rotate_offsets(&(before.inverse() * est.model.frames[n]).rot.transpose());
            (cal.model, cal.offsets) = (est.model, est.offsets);
        }
        out = out.table("parameter_covariance", codec::encode_parameter_covariance(&cov)?);
        if !cal.pose_weights.is_empty() {
            let est = Estimate {
                model: cal.model.clone(),
                torques: None,
                offsets: cal.offsets.clone(),
            };
            let err: Vec<f64> = measurement::evaluate(&est, &data)
                .iter()
                .map(|d| d.pos_m)
                .collect();
            out = out.table(
                "pose_weights",
                codec::encode_pose_weights(&cal.pose_weights, &err)?,
            );
        }
        for line in notes(ctx, p, &opts, data.len(), &cal, &meas) {
            out = out.note(line);
        }
        out = out
            .table(
                "calibration_iterations",
                codec::encode_iterations(&cal.iterations)?,
            )
            .table("calibrated_frames", codec::encode_calibrated_frames(&cal.model)?)
            .table("parameters", codec::encode_parameters(&cal.parameters)?)
            .table(
                "compliance",
                codec::compliance::joint_compliance(&cal.model, &cal.parameters).encode()?,
            );
        if let Data::Points(set) = &data
            && p.measurement.estimates_offsets()
        {
            let df = codec::encode_marker_offsets(&set.markers, &cal.offsets, &set.sightings())?;
            out = out.table("calibrated_markers", df);
        }
        Ok(out)
    }
}
