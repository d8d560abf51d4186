//! The socket fit: which unknowns the data identify (a rank test on the stacked Jacobian
//! of the data themselves) and the MAP least squares over them,
//!
//!   min_x ‖e(x)‖² + λ Σ_k (x_k / σ_k)²,
//!
//! e the rows of [`super`] (configurations and known distances), x the change of the
//! geometric unknowns from the start (eq. 8's frame components, compliances; the prior's
//! σ_k of [`Prior::sigmas`]), the mount offsets and socket centres free. Solved by
//! Gauss–Newton with Levenberg–Marquardt damping (Moré's column scaling) where a step does
//! not lower the cost, every step by SVD of the scaled, augmented system (eq. 7 with the
//! prior's rows). Math only.

use super::{Noise, SocketSet, SocketState, SocketUnknowns, jacobian, n_rows, residual};
use crate::identification::ParameterSet;
use crate::measurement::prior::{Candidate, Prior};
use crate::measurement::{Unknowns, kinds};
use crate::model::Model;
use nalgebra::{DMatrix, DVector};

/// Why a socket fit cannot be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SocketError {
    #[error(
        "no known distance between two sockets with configurations: socket data fix the shape of the robot but not its scale; give the fixture's distance between its sockets (distance_mm in the session's [sockets] section)"
    )]
    NoScale,
    #[error("{what} has {got} joint values, the model has {expected} joints")]
    JointCount {
        what: String,
        got: usize,
        expected: usize,
    },
    #[error("no configurations to fit")]
    Empty,
    #[error(
        "compliance needs the joints' gravity torques: the model has no inertias and the configurations no torques; add inertias from another description of the arm (poecal model from-urdf --inertias VENDOR.urdf) or fit without compliance"
    )]
    NoTorques,
}

/// What a socket fit estimates and how.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// The geometric candidate: `base_tool` (the ball offset only: the base frame is a
    /// gauge here), `offsets_base_tool` (joint offsets and the ball) or `full` (every
    /// identifiable frame component).
    pub candidate: Candidate,
    /// Estimate joint compliances (needs inertias or measured torques).
    pub compliance: bool,
    /// The prior's strength λ (0: plain least squares) and its σ_k.
    pub prior: Prior,
    pub noise: Noise,
    pub max_iterations: usize,
    /// Every frame component, 6(n+1), identifiable or not (the anchor method's "every
    /// parameter"; the prior then fixes what the data do not): needs λ > 0.
    pub every_component: bool,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            candidate: Candidate::Full,
            compliance: false,
            prior: Prior::default(),
            noise: Noise::default(),
            max_iterations: 50,
            every_component: false,
        }
    }
}

/// The result of a socket fit.
#[derive(Clone, Debug)]
pub struct SocketFit {
    pub state: SocketState,
    pub unknowns: SocketUnknowns,
    /// The frame components of the candidate that the data cannot identify (names).
    pub dropped: Vec<String>,
    pub iterations: usize,
    /// Final cost ‖e‖² + λ Σ (x_k/σ_k)².
    pub cost: f64,
    pub converged: bool,
    /// σ̂²: the variance of one (σ_p-weighted) row, ‖e‖² / (rows − unknowns).
    pub residual_variance: f64,
    /// 1σ of every unknown (column order of `unknowns`), σ̂² (AᵀA)⁻¹ of the augmented system.
    pub std: Vec<f64>,
    /// The change of every unknown from the start (geometric columns: eq. 8's components;
    /// mounts and centres: their values).
    pub values: Vec<f64>,
}

/// Relative tolerance of the rank test (part of a scaled column orthogonal to those kept).
pub const RANK_TOL: f64 = 1e-7;

/// The frame columns of a candidate, in order of preference for the rank test: the
/// kind's rule for a point at the tool origin (no tool rotation), the base frame last (it is
/// a gauge of socket data and drops first).
fn candidate_columns(model: &Model, candidate: Candidate, every: bool) -> Vec<(usize, usize)> {
    let n = model.n_joints();
    let mut cols = if every {
        ParameterSet::full(model).columns
    } else {
        candidate.unknowns(model, kinds::POINT, 1).frames.columns
    };
    if !every && candidate == Candidate::BaseTool {
        cols.retain(|&(f, _)| f == n);
    }
    cols.sort_by_key(|&(f, c)| (f == 0, f, c));
    cols
}

/// The unknowns of a fit on `data` for `model`: the candidate's frame columns that the data
/// identify together with the mount offsets and socket centres (and the compliances, when
/// asked), by the modified Gram–Schmidt rank test on the scaled stacked Jacobian at the
/// start ([`RANK_TOL`]), and the names of the frame components dropped.
pub fn identifiable_unknowns(
    model: &Model,
    data: &SocketSet,
    opts: &FitOptions,
) -> Result<(SocketUnknowns, Vec<String>), SocketError> {
    let mut st = SocketState::start(model, data);
    let n = model.n_joints();
    let cols = candidate_columns(model, opts.candidate, opts.every_component);
    let compliance = if opts.compliance {
        let has_torques = data.configs.iter().all(|c| c.tau.is_some());
        if model.mass.is_none() && !has_torques {
            return Err(SocketError::NoTorques);
        }
        st.est.model.compliance.get_or_insert_with(|| vec![0.0; n]);
        if has_torques {
            crate::model::compliance::varying_joints(n, data.configs.iter().filter_map(|c| c.tau.as_deref()))
        } else {
            let qs: Vec<&[f64]> = data.configs.iter().map(|c| c.q.as_slice()).collect();
            model.loaded_joints_of(&qs)
        }
    } else {
        Vec::new()
    };
    let used_mounts = data.used_mounts();
    let all = SocketUnknowns {
        geo: Unknowns {
            frames: ParameterSet {
                columns: cols.clone(),
                n_frames: n + 1,
            },
            compliance: compliance.clone(),
            n_markers: 0,
        },
        mounts: used_mounts.iter().skip(1).copied().collect(),
        sockets: data.used_sockets(),
    };
    if opts.every_component {
        return Ok((all, Vec::new()));
    }
    let rows = n_rows(data, &all);
    let m = all.len();
    let means = super::socket_means(&st, data);
    let j = DMatrix::from_row_slice(
        rows,
        m,
        &super::jacobian_levered(&st, data, &all, opts.noise, Some(&means)),
    );
    let nk = all.geo.k_cols();
    // Mounts and centres first (always kept), then frames, then compliances.
    let order: Vec<usize> = (nk..m).chain(0..nk).collect();
    let mut basis: Vec<DVector<f64>> = Vec::new();
    let mut keep = vec![false; m];
    for &k in &order {
        let col = j.column(k).into_owned();
        let norm = col.norm();
        if norm == 0.0 {
            continue;
        }
        let mut v = col / norm;
        for _ in 0..2 {
            for b in &basis {
                let d = b.dot(&v);
                v -= b * d;
            }
        }
        let r = v.norm();
        if r > RANK_TOL || k >= nk {
            keep[k] = true;
            if r > RANK_TOL {
                basis.push(v / r);
            }
        }
    }
    let nf = cols.len();
    let frames: Vec<(usize, usize)> = (0..nf).filter(|&k| keep[k]).map(|k| cols[k]).collect();
    let dropped = (0..nf)
        .filter(|&k| !keep[k])
        .map(|k| all.geo.frames.column_name(model, k))
        .collect();
    let compliance = (0..compliance.len())
        .filter(|&k| keep[nf + k])
        .map(|k| compliance[k])
        .collect();
    let mut frames_sorted = frames;
    frames_sorted.sort();
    Ok((
        SocketUnknowns {
            geo: Unknowns {
                frames: ParameterSet {
                    columns: frames_sorted,
                    n_frames: n + 1,
                },
                compliance,
                n_markers: 0,
            },
            ..all
        },
        dropped,
    ))
}

/// Checks the data against the model: joints per configuration, a scale.
pub fn validate(model: &Model, data: &SocketSet) -> Result<(), SocketError> {
    if data.configs.is_empty() {
        return Err(SocketError::Empty);
    }
    let n = model.n_joints();
    if let Some(c) = data.configs.iter().find(|c| c.q.len() != n) {
        return Err(SocketError::JointCount {
            what: format!("configuration {}", c.config_id),
            got: c.q.len(),
            expected: n,
        });
    }
    let counts = data.counts();
    if !data.distances.iter().any(|d| counts[d.a] > 0 && counts[d.b] > 0) {
        return Err(SocketError::NoScale);
    }
    Ok(())
}

/// Fits `data` from `model` with the unknowns `unk` ([`identifiable_unknowns`]).
pub fn fit_with(model: &Model, data: &SocketSet, unk: &SocketUnknowns, opts: &FitOptions) -> SocketFit {
    fit_from(SocketState::start(model, data), data, unk, opts)
}

/// [`fit_with`] from the state `st` (its model, mount offsets and centres as the start; the
/// prior pulls the geometric unknowns towards it).
pub fn fit_from(mut st: SocketState, data: &SocketSet, unk: &SocketUnknowns, opts: &FitOptions) -> SocketFit {
    let model = &st.est.model.clone();
    if !unk.geo.compliance.is_empty() {
        let n = model.n_joints();
        st.est.model.compliance.get_or_insert_with(|| vec![0.0; n]);
        // τ held at the start's: the Jacobian's compliance columns are then exact.
        st.est.freeze_torques();
    }
    let m = unk.len();
    let nk = unk.geo.k_cols();
    // Prior rows on the geometric columns: √λ / σ_k.
    let w_prior: Vec<f64> = if opts.prior.is_on() {
        let sl = opts.prior.lambda.sqrt();
        opts.prior
            .sigmas(model, &unk.geo)
            .into_iter()
            .map(|s| sl / s)
            .collect()
    } else {
        Vec::new()
    };
    let mut x = vec![0.0; nk];
    let cost_of = |e: &[f64], x: &[f64]| -> f64 {
        e.iter().map(|v| v * v).sum::<f64>()
            + w_prior.iter().zip(x).map(|(w, v)| (w * v).powi(2)).sum::<f64>()
    };
    let mut e = residual(&st, data, unk, opts.noise);
    let mut cost = cost_of(&e, &x);
    let mut mu = 0.0;
    let mut converged = false;
    let mut it = 0;
    while it < opts.max_iterations {
        it += 1;
        let rows = e.len();
        let (a, b) = augmented(&jacobian(&st, data, unk, opts.noise), &e, &x, &w_prior, rows, m);
        let scale: Vec<f64> = (0..m)
            .map(|k| a.column(k).norm())
            .map(|s| if s > 0.0 { s } else { 1.0 })
            .collect();
        let mut accepted = false;
        for _ in 0..30 {
            let delta = damped_step(&a, &b, &scale, mu);
            let mut trial = st.clone();
            unk.apply(&mut trial, &delta);
            let mut x_trial = x.clone();
            for (xk, d) in x_trial.iter_mut().zip(&delta) {
                *xk += d;
            }
            let e_trial = residual(&trial, data, unk, opts.noise);
            let c_trial = cost_of(&e_trial, &x_trial);
            if c_trial.is_finite() && c_trial <= cost {
                let reduction = (cost - c_trial) / cost.max(f64::MIN_POSITIVE);
                let step: f64 = delta
                    .iter()
                    .zip(&scale)
                    .map(|(d, s)| (d * s).powi(2))
                    .sum::<f64>()
                    .sqrt();
                st = trial;
                x = x_trial;
                e = e_trial;
                cost = c_trial;
                mu = if mu > 0.0 { mu / 10.0 } else { 0.0 };
                if mu < 1e-9 {
                    mu = 0.0;
                }
                accepted = true;
                if reduction < 1e-12 || step < 1e-10 * (1.0 + cost.sqrt()) {
                    converged = true;
                }
                break;
            }
            mu = if mu == 0.0 { 1e-4 } else { mu * 10.0 };
        }
        if !accepted {
            converged = true; // no step lowers the cost: a minimum to the precision of the rows
        }
        if converged {
            break;
        }
    }
    // Covariance σ̂² (AᵀA)⁻¹ at the optimum.
    let rows = e.len();
    let (a, _) = augmented(&jacobian(&st, data, unk, opts.noise), &e, &x, &w_prior, rows, m);
    let dof = rows.saturating_sub(m);
    let ee: f64 = e.iter().map(|v| v * v).sum();
    let residual_variance = if dof > 0 { ee / dof as f64 } else { f64::NAN };
    let std = column_std(&a, residual_variance);
    let mut values = x.clone();
    for &mnt in &unk.mounts {
        values.extend(st.mounts[mnt].iter());
    }
    for &s in &unk.sockets {
        values.extend(st.centres[s].iter());
    }
    SocketFit {
        state: st,
        unknowns: unk.clone(),
        dropped: Vec::new(),
        iterations: it,
        cost,
        converged,
        residual_variance,
        std,
        values,
    }
}

/// The rank test, then the fit ([`identifiable_unknowns`], [`fit_with`]).
pub fn fit(model: &Model, data: &SocketSet, opts: &FitOptions) -> Result<SocketFit, SocketError> {
    validate(model, data)?;
    let (unk, dropped) = identifiable_unknowns(model, data, opts)?;
    let mut f = fit_with(model, data, &unk, opts);
    f.dropped = dropped;
    Ok(f)
}

/// [J; diag(w_prior), 0] and −[e; w ⊙ x].
fn augmented(
    j: &[f64],
    e: &[f64],
    x: &[f64],
    w: &[f64],
    rows: usize,
    m: usize,
) -> (DMatrix<f64>, DVector<f64>) {
    let np = w.len();
    let mut a = DMatrix::zeros(rows + np, m);
    for r in 0..rows {
        for c in 0..m {
            a[(r, c)] = j[r * m + c];
        }
    }
    let mut b = DVector::zeros(rows + np);
    for r in 0..rows {
        b[r] = -e[r];
    }
    for k in 0..np {
        a[(rows + k, k)] = w[k];
        b[rows + k] = -w[k] * x[k];
    }
    (a, b)
}

/// The step δ minimising ‖A δ − b‖² + μ ‖D δ‖² (D = diag(scale)), by SVD of the
/// column-scaled system.
fn damped_step(a: &DMatrix<f64>, b: &DVector<f64>, scale: &[f64], mu: f64) -> Vec<f64> {
    let m = a.ncols();
    let extra = if mu > 0.0 { m } else { 0 };
    let mut s = DMatrix::zeros(a.nrows() + extra, m);
    let mut rhs = DVector::zeros(a.nrows() + extra);
    for c in 0..m {
        for r in 0..a.nrows() {
            s[(r, c)] = a[(r, c)] / scale[c];
        }
    }
    rhs.rows_mut(0, a.nrows()).copy_from(b);
    if mu > 0.0 {
        for c in 0..m {
            s[(a.nrows() + c, c)] = mu.sqrt();
        }
    }
    let svd = s.svd(true, true);
    let tol = svd.singular_values.max() * 1e-12;
    let y = svd.solve(&rhs, tol).unwrap_or_else(|_| DVector::zeros(m));
    (0..m).map(|c| y[c] / scale[c]).collect()
}

/// √diag(σ̂² (AᵀA)⁺) (NaN without spare rows).
fn column_std(a: &DMatrix<f64>, var: f64) -> Vec<f64> {
    let m = a.ncols();
    if !var.is_finite() {
        return vec![f64::NAN; m];
    }
    let scale: Vec<f64> = (0..m)
        .map(|k| a.column(k).norm())
        .map(|s| if s > 0.0 { s } else { 1.0 })
        .collect();
    let mut s = a.clone();
    for c in 0..m {
        s.column_mut(c).scale_mut(1.0 / scale[c]);
    }
    let svd = s.svd(false, true);
    let Some(vt) = svd.v_t else {
        return vec![f64::NAN; m];
    };
    let smax = svd.singular_values.max();
    (0..m)
        .map(|c| {
            let mut v = 0.0;
            for (k, &sv) in svd.singular_values.iter().enumerate() {
                if sv > smax * 1e-12 {
                    v += (vt[(k, c)] / sv).powi(2);
                }
            }
            (var * v).sqrt() / scale[c]
        })
        .collect()
}
