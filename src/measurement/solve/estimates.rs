//! The parameters' estimates after a fit: their totals against the start, standard
//! deviations and covariance (eqs. 7–9 at the calibrated estimate), with the MAP prior's
//! rows when there is a prior; the covariance with one residual variance per block of rows
//! (position, orientation) and σ_e², the position variance the predicted uncertainty
//! ([`crate::measurement::uncertainty`]) adds.

use super::ParameterEstimate;
use super::system::{PriorRows, orientation_rows, stacked_system};
use crate::lie::Twist;
use crate::measurement::unknowns::COMPLIANCE_COMPONENT;
use crate::measurement::{Data, Estimate, Measure, Unknowns};
use nalgebra::{DMatrix, DVector};

/// Totals per parameter — log(T_start⁻¹ T_cal) of the frames, the offsets' changes — and
/// their standard deviations σ̂ · sqrt(diag((JᵀJ)⁻¹)), σ̂² = ‖r − J δ‖² / (rows − m), at the
/// calibrated estimate, and the covariance σ̂² (JᵀJ)⁻¹ with σ̂². With a prior, J is the augmented [J; diag(w)] (the MAP estimate's
/// covariance σ̂² (JᵀJ + λ diag(1/σ²))⁻¹) and σ̂² counts the measurement rows only.
#[allow(clippy::too_many_arguments)]
pub(super) fn parameter_estimates(
    start: &Estimate,
    cal: &Estimate,
    data: &Data,
    meas: &Measure,
    unk: &Unknowns,
    prior: Option<&PriorRows>,
    w: Option<&[f64]>,
    lambda: f64,
) -> (Vec<ParameterEstimate>, DMatrix<f64>, f64) {
    let (a, b) = stacked_system(cal, data, meas, unk, w);
    let m = unk.len();
    let n_meas = a.nrows();
    let dof = n_meas.saturating_sub(m);
    let (a, b) = match prior {
        Some(p) => p.augment(a, b),
        None => (a, b),
    };
    let svd = a.clone().svd(true, true);
    let residual_sq = match svd.solve(&b, 0.0) {
        Ok(d) => (&b - &a * d).rows(0, n_meas).norm_squared(),
        Err(_) => f64::NAN,
    };
    let sigma2 = if dof > 0 {
        residual_sq / dof as f64
    } else {
        f64::NAN
    };
    // (JᵀJ)⁻¹ = V Σ⁻² Vᵀ
    let var_diag: Vec<f64> = match &svd.v_t {
        Some(vt) => (0..m)
            .map(|k| {
                (0..svd.singular_values.len())
                    .map(|i| {
                        let s = svd.singular_values[i];
                        if s > 0.0 {
                            (vt[(i, k)] / s).powi(2)
                        } else {
                            f64::INFINITY
                        }
                    })
                    .sum()
            })
            .collect(),
        None => vec![f64::NAN; m],
    };
    let covariance = block_covariance(&a, &b, &orientation_rows(data, meas), lambda);
    let totals: Vec<Twist> = start
        .model
        .frames
        .iter()
        .zip(&cal.model.frames)
        .map(|(s, c)| (s.inverse() * *c).log())
        .collect();
    let marker_ids: Vec<i64> = match data {
        Data::Points(p) => p.markers.clone(),
        Data::Poses(_) => Vec::new(),
    };
    let tool = start.model.n_joints();
    let parameters = (0..m)
        .map(|k| {
            let nf = unk.frames.len();
            let (frame, component, value) = if k < nf {
                let (f, c) = unk.frames.columns[k];
                (f, c, totals[f][c])
            } else if k < unk.k_cols() {
                let i = unk.compliance[k - nf];
                let c = |e: &Estimate| e.model.compliance.as_ref().map_or(0.0, |c| c[i]);
                (i, COMPLIANCE_COMPONENT, c(cal) - c(start))
            } else {
                let (j, axis) = ((k - unk.k_cols()) / 3, (k - unk.k_cols()) % 3);
                (tool, 6 + axis, cal.offsets[j][axis] - start.offsets[j][axis])
            };
            ParameterEstimate {
                name: unk.column_name(&start.model, &marker_ids, k),
                frame,
                component,
                value,
                std: (sigma2 * var_diag[k]).sqrt(),
            }
        })
        .collect();
    (parameters, covariance, sigma2)
}

/// The parameters' covariance with a residual variance per block of rows: (AₛᵀAₛ)⁻¹, Aₛ the
/// rows of `a` divided by σ̂ of their block (position rows, orientation rows: as the kind
/// says, `orientation[r]` for the measurement rows r < `orientation.len()`) and prior rows by √λ (so they become
/// 1/σ_k: the prior's own scale). Units differ between blocks (m, rad), so one σ̂² for all
/// rows would mis-scale both. NaN when singular.
pub(super) fn block_covariance(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    orientation: &[bool],
    lambda: f64,
) -> DMatrix<f64> {
    let m = a.ncols();
    let nan = DMatrix::from_element(m, m, f64::NAN);
    let Ok(d) = a.clone().svd(true, true).solve(b, 0.0) else {
        return nan;
    };
    let res = b - a * &d;
    let n_meas = orientation.len();
    let block = |r: usize| orientation[r];
    let mut var = [0.0f64; 2];
    let mut cnt = [0usize; 2];
    for r in 0..n_meas {
        let k = block(r) as usize;
        var[k] += res[r] * res[r];
        cnt[k] += 1;
    }
    let scale = n_meas as f64 / n_meas.saturating_sub(m).max(1) as f64;
    let sd: Vec<f64> = (0..2)
        .map(|k| (var[k] / cnt[k].max(1) as f64 * scale).sqrt())
        .collect();
    let mut s = a.clone();
    for r in 0..a.nrows() {
        let f = if r < n_meas {
            sd[block(r) as usize]
        } else {
            // prior rows are √λ/σ_k; dividing by √λ leaves 1/σ_k
            lambda.sqrt()
        };
        if !(f > 0.0) {
            return nan;
        }
        for c in 0..m {
            s[(r, c)] /= f;
        }
    }
    (s.transpose() * s).try_inverse().unwrap_or(nan)
}

/// σ_e² of [`super::Calibration::position_variance`]: what no parameter explains of one
/// position coordinate (see [`crate::measurement::uncertainty`]).
pub(super) fn position_variance(est: &Estimate, data: &Data, meas: &Measure, m: usize) -> f64 {
    let rows: usize = (0..data.len()).map(|i| meas.seen_rows(data.observed(i))).sum();
    let sq: f64 = crate::measurement::evaluate(est, data)
        .iter()
        .map(|d| d.pos_m * d.pos_m)
        .sum();
    if rows > m && !data.is_empty() {
        sq / (3 * data.len()) as f64 * rows as f64 / (rows - m) as f64
    } else {
        f64::NAN
    }
}
