//! The stacked least-squares system of [`super::solve`]: the kind's weighted residuals r and
//! Jacobians J over the rows actually measured (unseen markers skipped), the cost ‖r‖², and
//! the MAP prior's rows [√λ/σ_k] appended to both (see [`crate::measurement::prior`]).

use super::super::kinds::Observed;
use super::super::{Data, Estimate, Measure, Unknowns};
use nalgebra::{DMatrix, DVector};

/// The stacked weighted system J δ = r over the rows actually measured.
pub(super) fn stacked_system(
    est: &Estimate,
    data: &Data,
    meas: &Measure,
    unk: &Unknowns,
    w: Option<&[f64]>,
) -> (DMatrix<f64>, DVector<f64>) {
    let (a, b) = stacked(est, data, meas, Some(unk), w);
    (a.unwrap_or_else(|| DMatrix::zeros(b.len(), 0)), b)
}

/// The stacked weighted residual r alone (the rows of [`stacked_system`]).
pub(super) fn stacked_residual(
    est: &Estimate,
    data: &Data,
    meas: &Measure,
    w: Option<&[f64]>,
) -> DVector<f64> {
    stacked(est, data, meas, None, w).1
}

/// r and, given the unknowns, J over the rows actually measured (unseen markers skipped).
fn stacked(
    est: &Estimate,
    data: &Data,
    meas: &Measure,
    unk: Option<&Unknowns>,
    w: Option<&[f64]>,
) -> (Option<DMatrix<f64>>, DVector<f64>) {
    let (m, r) = (unk.map_or(0, |u| u.len()), meas.rows());
    let rows: usize = (0..data.len()).map(|i| meas.seen_rows(data.observed(i))).sum();
    let mut a = unk.map(|_| DMatrix::zeros(rows, m));
    let mut b = DVector::zeros(rows);
    let (mut jb, mut rb, mut kb) = (vec![0.0; r * m], vec![0.0; r], Vec::new());
    let mut row = 0;
    for i in 0..data.len() {
        let (fk, tau) = est.fk_loaded(data.q(i), data.tau(i));
        let obs = data.observed(i);
        meas.residual_into(est, &fk, obs, &mut rb);
        let seen = match obs {
            Observed::Points(p) => Some(p),
            Observed::Pose(_) => None,
        };
        if let Some(unk) = unk {
            meas.jacobian_into(est, &fk, tau.as_deref(), seen, unk, &mut kb, &mut jb);
        }
        let sw = w.map_or(1.0, |w| w[i].sqrt());
        for rr in 0..r {
            if !meas.row_seen(obs, rr) {
                continue;
            }
            b[row] = sw * rb[rr];
            if let Some(a) = a.as_mut() {
                for k in 0..m {
                    a[(row, k)] = sw * jb[rr * m + k];
                }
            }
            row += 1;
        }
    }
    (a, b)
}

/// For each row of [`stacked_system`], whether it is an orientation row (the kind says
/// which rows of its block are position rows).
pub(super) fn orientation_rows(data: &Data, meas: &Measure) -> Vec<bool> {
    let mut out = Vec::new();
    for i in 0..data.len() {
        let obs = data.observed(i);
        out.extend(
            (0..meas.rows())
                .filter(|&r| meas.row_seen(obs, r))
                .map(|r| !meas.is_position_row(r)),
        );
    }
    out
}

/// ‖r‖² of the estimate (Σ w_i ‖r_i‖² with IRLS weights).
pub(super) fn cost(est: &Estimate, data: &Data, meas: &Measure, w: Option<&[f64]>) -> f64 {
    let mut rb = vec![0.0; meas.rows()];
    (0..data.len())
        .map(|i| {
            meas.residual_into(est, &est.fk_of(data, i), data.observed(i), &mut rb);
            w.map_or(1.0, |w| w[i]) * rb.iter().map(|x| x * x).sum::<f64>()
        })
        .sum()
}

/// The stacked system, with the prior's rows when there is a prior.
pub(super) fn augmented_system(
    est: &Estimate,
    data: &Data,
    meas: &Measure,
    unk: &Unknowns,
    w: Option<&[f64]>,
    prior: Option<&PriorRows>,
) -> (DMatrix<f64>, DVector<f64>) {
    let (a, b) = stacked_system(est, data, meas, unk, w);
    match prior {
        Some(p) => p.augment(a, b),
        None => (a, b),
    }
}

/// The prior's rows: weights √λ/σ_k and the parameters' change so far x (sum of the steps).
pub(super) struct PriorRows<'a> {
    pub w: &'a DVector<f64>,
    pub acc: &'a DVector<f64>,
}

impl PriorRows<'_> {
    /// λ Σ ((x_k + δ_k)/σ_k)².
    pub fn cost(&self, delta: &DVector<f64>) -> f64 {
        self.w.component_mul(&(self.acc + delta)).norm_squared()
    }

    /// [J; diag(w)] and [r; −w∘x].
    pub fn augment(&self, a: DMatrix<f64>, b: DVector<f64>) -> (DMatrix<f64>, DVector<f64>) {
        let (rows, m) = a.shape();
        let mut aa = a.resize_vertically(rows + m, 0.0);
        let mut bb = b.resize_vertically(rows + m, 0.0);
        for k in 0..m {
            aa[(rows + k, k)] = self.w[k];
            bb[rows + k] = -self.w[k] * self.acc[k];
        }
        (aa, bb)
    }
}
