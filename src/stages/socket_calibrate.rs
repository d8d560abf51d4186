//! Stage `socket_calibrate`: the socket fit ([`crate::measurement::sockets`]) on the
//! calibration configurations, its settings — candidate, prior strength λ, joint compliance
//! — chosen by cross-validation ([`crate::measurement::sockets::cv`]: whole fixture
//! positions held out when there are two or more, else folds of configurations) unless the
//! user fixed them: a given `candidate`, `prior_lambda` or `compliance` is used as given, and
//! cross-validation chooses only the rest.

use super::params::{Check, ParamError};
use super::{Outputs, Port, StageCtx, StageError, StageKind};
use crate::measurement::prior::{Candidate, Prior};
use crate::measurement::sockets::cv::{CvOptions, CvResult, LAMBDAS, Scheme, cross_validate};
use crate::measurement::sockets::fit::{FitOptions, SocketFit, fit};
use crate::measurement::sockets::{Noise, SocketSet};
use crate::table::codec::columns::{
    JointCompliance, SocketConfigs, SocketCrossValidation, SocketDistances, SocketMounts, SocketParameters,
};
use crate::table::codec::{self, Table, sockets::socket_recording};

crate::stage_params! {
    /// Parameters of stage `socket_calibrate`.
    pub struct SocketCalibrateParams {
        candidate: Option<Candidate> = None => "fix the candidate: base_tool (the ball only: the base frame is not seen without a tracker), offsets_base_tool (joint offsets and the ball) or full (every identifiable frame component); unset: cross-validation chooses",
        prior_lambda: Option<f64> = None => "fix the MAP prior strength λ (rows weighted by the play: 1e4 makes a 1 mm change of a link cost as much as one configuration 1 mm off); unset: cross-validation chooses among cv_lambdas",
        compliance: Option<bool> = None => "fix whether joint compliances under gravity are estimated (needs inertias: model from-urdf --inertias); unset: cross-validation chooses where the model has inertias",
        play_mm: f64 = 0.1 => "1σ play of the ball in its socket per coordinate (mm): the weight of a configuration's rows against the known distances",
        cv_folds: usize = 5 => "folds of configurations when there is one fixture position (with two or more, one fold per position); 0 = no cross-validation (candidate full, λ 0 and no compliance unless given)",
        cv_seed: u64 = 1 => "seed of the shuffle that deals configurations into folds",
        cv_candidates: Vec<String> = vec!["base_tool".into(), "offsets_base_tool".into(), "full".into()] => "candidate models cross-validation chooses among",
        cv_lambdas: Vec<f64> = LAMBDAS.to_vec() => "prior strengths cross-validation chooses among (0 = plain least squares)",
        max_iterations: usize = 50 => "Gauss-Newton / Levenberg-Marquardt iterations at most",
    }
}

impl Check for SocketCalibrateParams {
    fn check(&self) -> Result<(), ParamError> {
        super::params::positive(&[("play_mm", self.play_mm)])?;
        if self.prior_lambda.is_some_and(|l| !(l >= 0.0 && l.is_finite())) {
            return Err(ParamError::new("prior_lambda", "must be zero or positive"));
        }
        if self.cv_folds == 1 {
            return Err(ParamError::new("cv_folds", "must be 0 (off) or at least 2"));
        }
        if self.cv_lambdas.iter().any(|l| !(*l >= 0.0 && l.is_finite())) || self.cv_lambdas.is_empty() {
            return Err(ParamError::new(
                "cv_lambdas",
                "must be zero or positive numbers, at least one",
            ));
        }
        self.candidates()?;
        Ok(())
    }
}

impl SocketCalibrateParams {
    fn candidates(&self) -> Result<Vec<Candidate>, ParamError> {
        self.cv_candidates
            .iter()
            .map(|c| {
                c.parse::<Candidate>()
                    .map_err(|e| ParamError::new("cv_candidates", e))
            })
            .collect()
    }

    fn base(&self) -> FitOptions {
        FitOptions {
            noise: Noise {
                play_m: self.play_mm * 1e-3,
            },
            max_iterations: self.max_iterations,
            ..FitOptions::default()
        }
    }

    /// The options of the fit: what the user fixed, the rest chosen by cross-validation on
    /// `data` (and its result), or without it (`cv_folds = 0`) the defaults for the rest.
    fn choose(
        &self,
        model: &crate::model::Model,
        data: &SocketSet,
    ) -> Result<(FitOptions, Option<CvResult>), StageError> {
        let base = self.base();
        let with = |candidate, compliance, lambda| FitOptions {
            candidate,
            compliance,
            prior: Prior {
                lambda,
                ..Prior::default()
            },
            ..base
        };
        if self.cv_folds == 0 {
            let o = with(
                self.candidate.unwrap_or(Candidate::Full),
                self.compliance.unwrap_or(false),
                self.prior_lambda.unwrap_or(0.0),
            );
            return Ok((o, None));
        }
        let cv_opts = CvOptions {
            candidates: match self.candidate {
                Some(c) => vec![c],
                None => self.candidates()?,
            },
            lambdas: match self.prior_lambda {
                Some(l) => vec![l],
                None => self.cv_lambdas.clone(),
            },
            compliance: match self.compliance {
                Some(c) => vec![c],
                None if model.mass.is_some() => vec![false, true],
                None => vec![false],
            },
            folds: self.cv_folds,
            seed: self.cv_seed,
            base,
        };
        let cv = cross_validate(model, data, &cv_opts)?;
        let best = cv.chosen();
        Ok((with(best.candidate, best.compliance, best.lambda), Some(cv)))
    }

    /// What the user fixed, for the summary.
    pub fn fixed(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(c) = self.candidate {
            v.push(format!("candidate {c}"));
        }
        if let Some(l) = self.prior_lambda {
            v.push(format!("λ = {l:.3e}"));
        }
        if let Some(c) = self.compliance {
            v.push(format!("compliance {}", if c { "on" } else { "off" }));
        }
        v
    }
}

/// Stage kind `socket_calibrate`.
pub struct SocketCalibrate;

/// The cross-validation table.
fn cv_table(cv: &CvResult, data: &SocketSet) -> SocketCrossValidation {
    let mut t = SocketCrossValidation::default();
    for (i, r) in cv.rows.iter().enumerate() {
        for (k, (rms, n)) in r.fold_rms_m.iter().zip(&r.fold_n).enumerate() {
            t.candidate.push(r.candidate.name().to_string());
            t.lambda.push(r.lambda);
            t.compliance.push(r.compliance);
            t.fold.push(k as i64 + 1);
            t.held_out.push(match &cv.scheme {
                Scheme::LeaveFixtureOut(f) => f.get(k).map(|&f| data.fixtures[f].clone()).unwrap_or_default(),
                Scheme::KFold(kk) => format!("{} of {kk}", k + 1),
            });
            t.n_test.push(*n as i64);
            t.test_rms_m.push(*rms);
            t.heldout_rms_m.push(r.heldout_m);
            t.chosen.push(i == cv.chosen);
        }
    }
    t
}

/// The parameters, mounts and compliance tables of a fit.
fn fit_tables(
    f: &SocketFit,
    model: &crate::model::Model,
    data: &SocketSet,
) -> (SocketParameters, SocketMounts, JointCompliance) {
    let u = &f.unknowns;
    let params = SocketParameters {
        name: (0..u.len()).map(|k| u.column_name(model, data, k)).collect(),
        value: f.values.clone(),
        std: f.std.clone(),
    };
    let used = data.used_mounts();
    let mounts = SocketMounts {
        mount: used.iter().map(|&m| data.mounts[m].clone()).collect(),
        dx_m: used.iter().map(|&m| f.state.mounts[m].x).collect(),
        dy_m: used.iter().map(|&m| f.state.mounts[m].y).collect(),
        dz_m: used.iter().map(|&m| f.state.mounts[m].z).collect(),
    };
    let mut comp = JointCompliance::default();
    if let Some(c) = &f.state.est.model.compliance {
        let nf = u.geo.frames.len();
        for (i, j) in model.joints.iter().enumerate() {
            let k = u.geo.compliance.iter().position(|&x| x == i);
            comp.joint.push(i as i64 + 1);
            comp.name.push(j.name.clone());
            comp.compliance.push(c[i]);
            comp.std.push(k.map_or(f64::NAN, |k| f.std[nf + k]));
            comp.estimated.push(k.is_some());
        }
    }
    (params, mounts, comp)
}

impl StageKind for SocketCalibrate {
    type Params = SocketCalibrateParams;
    const NAME: &'static str = "socket_calibrate";
    const SUMMARY: &'static str = "socket fit of the geometry (and compliance), the ball and the socket centres, settings cross-validated";
    const INPUTS: &'static [Port] = &[
        Port::one("calibration", "socket_configs"),
        Port::one("distances", "socket_distances"),
    ];
    const OUTPUTS: &'static [Port] = &[
        Port::one("calibrated_frames", "calibrated_frames"),
        Port::one("parameters", "socket_parameters"),
        Port::one("mounts", "socket_mounts"),
        Port::one("compliance", "joint_compliance"),
        Port::one("cross_validation", "socket_cross_validation"),
    ];

    fn run(ctx: &StageCtx, p: &SocketCalibrateParams) -> Result<Outputs, StageError> {
        let model = ctx.model;
        let ci = ctx.input("calibration")?;
        let di = ctx.input("distances")?;
        let configs = SocketConfigs::decode(&ci.df, model.n_joints(), ci.path())?;
        let distances = SocketDistances::decode(&di.df, model.n_joints(), di.path())?;
        let data = socket_recording(&configs, &distances, ci.path())?.set;
        let t0 = std::time::Instant::now();
        let (opts, cv) = p.choose(model, &data)?;
        let f = fit(model, &data, &opts)?;
        let mut calibrated = f.state.est.model.clone();
        calibrated.name = format!("{}-calibrated", model.name);
        let (params, mounts, comp) = fit_tables(&f, model, &data);
        let cv_t = cv.as_ref().map(|cv| cv_table(cv, &data)).unwrap_or_default();
        let fixed = p.fixed();
        let choice = match &cv {
            Some(cv) => format!(
                "cross-validation ({}) chose {} with λ = {:.3e}{} (held-out {:.4} mm){}",
                cv.scheme.describe(&data),
                opts.candidate,
                opts.prior.lambda,
                if opts.compliance {
                    " and joint compliance"
                } else {
                    ""
                },
                cv.chosen().heldout_m * 1e3,
                if fixed.is_empty() {
                    String::new()
                } else {
                    format!("; fixed by the user: {}", fixed.join(", "))
                }
            ),
            None => format!(
                "no cross-validation (cv_folds = 0): {} with λ = {:.3e}{}",
                opts.candidate,
                opts.prior.lambda,
                if opts.compliance {
                    " and joint compliance"
                } else {
                    ""
                }
            ),
        };
        let note = format!(
            "socket_calibrate: {} configurations, {} unknowns ({} geometric), {} iterations{}, in {:.2} s; {choice}; not identifiable without a tracker: {}",
            data.configs.len(),
            f.unknowns.len(),
            f.unknowns.geo.k_cols(),
            f.iterations,
            if f.converged { "" } else { " (not converged)" },
            t0.elapsed().as_secs_f64(),
            if f.dropped.is_empty() {
                "nothing".to_string()
            } else {
                f.dropped.join(", ")
            }
        );
        Ok(Outputs::new()
            .table("calibrated_frames", codec::encode_calibrated_frames(&calibrated)?)
            .table("parameters", params.encode()?)
            .table("mounts", mounts.encode()?)
            .table("compliance", comp.encode()?)
            .table("cross_validation", cv_t.encode()?)
            .note(note))
    }
}
