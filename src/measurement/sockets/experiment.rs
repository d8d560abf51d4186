//! The experiments behind `poecal bench sockets`, as functions returning typed rows (the
//! tests assert on the rows, the bench prints them): held-out consistency and distortion of
//! a method trained on some fixture positions and scored on each position it never saw.
//!
//! Methods: the nominal model; poecal's default (the settings cross-validated on the
//! training positions, as stage `socket_calibrate` does); the anchor's objective (MUKCa:
//! every frame component, the variance of the ball centres plus the distance error plus a
//! fixed regulariser, no cross-validation — here with the socket centres as unknowns, which
//! is the same minimum as the variance about their means); and a fixed setting. Math only.

use super::cv::{CvOptions, cross_validate};
use super::fit::{FitOptions, SocketError, fit};
use super::{SocketSet, SocketState, consistency, distortion, pooled_consistency};
use crate::measurement::prior::{Candidate, Prior};
use crate::model::Model;

/// How a method fits.
#[derive(Clone, Debug, PartialEq)]
pub enum Method {
    Nominal,
    /// Cross-validated on the training positions (`compliance` tried when the model has
    /// inertias).
    Default(CvOptions),
    /// Every frame component, fixed λ, no cross-validation.
    Anchor {
        lambda: f64,
    },
    Fixed(FitOptions),
}

impl Method {
    pub fn name(&self) -> String {
        match self {
            Method::Nominal => "nominal".into(),
            Method::Default(_) => "poecal default (cross-validated)".into(),
            Method::Anchor { lambda } => format!("anchor: every parameter, λ = {lambda:.0e}, no CV"),
            Method::Fixed(o) => format!(
                "{} λ = {:.0e}{}",
                o.candidate,
                o.prior.lambda,
                if o.compliance { " + compliance" } else { "" }
            ),
        }
    }
}

/// One held-out fixture position under one method and training set.
#[derive(Clone, Debug, PartialEq)]
pub struct HeldOut {
    pub method: String,
    /// The training positions' names, joined with '+'.
    pub train: String,
    pub n_train: usize,
    pub test: String,
    pub n_test: usize,
    /// Pooled consistency of the held-out position (m).
    pub consistency_m: f64,
    /// Its largest |distortion| (m; NaN without a known distance).
    pub distortion_m: f64,
    /// What the method chose or fitted (candidate, λ, compliance).
    pub setting: String,
    pub fit_s: f64,
}

/// The state a method fits on `train`, and the options it fitted with (None: the nominal
/// model).
pub fn fit_method(
    model: &Model,
    train: &SocketSet,
    method: &Method,
) -> Result<(SocketState, Option<FitOptions>), SocketError> {
    let opts = match method {
        Method::Nominal => return Ok((SocketState::start(model, train), None)),
        Method::Default(cv) => {
            let mut cv = cv.clone();
            if model.mass.is_none() {
                cv.compliance.retain(|c| !c);
            }
            let r = cross_validate(model, train, &cv)?;
            let b = r.chosen();
            FitOptions {
                candidate: b.candidate,
                compliance: b.compliance,
                prior: Prior {
                    lambda: b.lambda,
                    ..cv.base.prior
                },
                ..cv.base
            }
        }
        Method::Anchor { lambda } => FitOptions {
            candidate: Candidate::Full,
            every_component: true,
            prior: Prior {
                lambda: *lambda,
                ..Prior::default()
            },
            ..FitOptions::default()
        },
        Method::Fixed(o) => *o,
    };
    let f = fit(model, train, &opts)?;
    Ok((f.state, Some(opts)))
}

/// A setting in a few words: `full λ=1e0 +c` (+c: with compliance).
pub fn describe(o: &FitOptions) -> String {
    format!(
        "{} λ={:.0e}{}",
        o.candidate,
        o.prior.lambda,
        if o.compliance { " +c" } else { "" }
    )
}

/// `method` trained on the positions `train` of `data` and scored on every other position.
pub fn held_out(
    model: &Model,
    data: &SocketSet,
    train: &[usize],
    method: &Method,
) -> Result<Vec<HeldOut>, SocketError> {
    let tr = data.with_fixtures(|f| train.contains(&f));
    let t0 = std::time::Instant::now();
    let (mut st, opts) = fit_method(model, &tr, method)?;
    let setting = opts.as_ref().map(describe).unwrap_or_else(|| "nominal".into());
    let fit_s = t0.elapsed().as_secs_f64();
    let names = |fs: &[usize]| {
        fs.iter()
            .map(|&f| data.fixtures[f].as_str())
            .collect::<Vec<_>>()
            .join("+")
    };
    st.mounts.resize(data.mounts.len(), nalgebra::Vector3::zeros());
    let seen = tr.used_mounts();
    let mut out = Vec::new();
    for f in data.used_fixtures().into_iter().filter(|f| !train.contains(f)) {
        let test = data.with_fixtures(|x| x == f);
        let st = with_unseen_mounts(&st, &test, &seen);
        out.push(HeldOut {
            method: method.name(),
            train: names(train),
            n_train: tr.configs.len(),
            test: data.fixtures[f].clone(),
            n_test: test.configs.len(),
            consistency_m: pooled_consistency(&consistency(&st, &test)),
            distortion_m: distortion(&st, &test)
                .iter()
                .map(|x| x.1.abs())
                .fold(f64::NAN, f64::max),
            setting: setting.clone(),
            fit_s,
        });
    }
    Ok(out)
}

/// `st` with the ball offsets of the mounts of `test` not in `seen` fitted on `test` (the
/// ball was re-attached: its new offset is not the geometry's to predict), the geometry
/// held.
pub fn with_unseen_mounts(st: &SocketState, test: &SocketSet, seen: &[usize]) -> SocketState {
    let unseen: Vec<usize> = test
        .used_mounts()
        .into_iter()
        .filter(|m| !seen.contains(m))
        .collect();
    if unseen.is_empty() {
        return st.clone();
    }
    let mut start = st.clone();
    start.centres = super::socket_means(&start, test);
    let unk = super::SocketUnknowns {
        geo: crate::measurement::Unknowns {
            frames: crate::identification::ParameterSet {
                columns: Vec::new(),
                n_frames: st.est.model.n_joints() + 1,
            },
            compliance: Vec::new(),
            n_markers: 0,
        },
        mounts: unseen,
        sockets: test.used_sockets(),
    };
    super::fit::fit_from(start, test, &unk, &FitOptions::default()).state
}

/// Every position alone as the training set (the anchor's protocol: one fixture position
/// recorded, the others to check), or every position but one (`leave_one_out`).
pub fn training_sets(data: &SocketSet, leave_one_out: bool) -> Vec<Vec<usize>> {
    let used = data.used_fixtures();
    if leave_one_out {
        used.iter()
            .map(|&f| used.iter().copied().filter(|&x| x != f).collect())
            .collect()
    } else {
        used.iter().map(|&f| vec![f]).collect()
    }
}

/// The RMS over rows of their consistency, and the worst row.
pub fn pooled(rows: &[HeldOut]) -> (f64, f64) {
    let (ss, n) = rows.iter().fold((0.0, 0usize), |(ss, n), r| {
        (ss + r.consistency_m.powi(2) * r.n_test as f64, n + r.n_test)
    });
    let worst = rows.iter().map(|r| r.consistency_m).fold(f64::NAN, f64::max);
    (if n > 0 { (ss / n as f64).sqrt() } else { f64::NAN }, worst)
}
