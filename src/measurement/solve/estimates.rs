//! The parameters' estimates after a fit: their totals against the start, standard
//! deviations and covariance (eqs. 7–9 at the calibrated estimate), with the MAP prior's
//! rows when there is a prior.

use super::ParameterEstimate;
use super::system::{PriorRows, stacked_system};
use crate::lie::Twist;
use crate::measurement::{Data, Estimate, Measure, Unknowns};
use nalgebra::DMatrix;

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
    let covariance = crate::measurement::uncertainty::block_covariance(&a, &b, n_meas, meas, lambda);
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
            let (frame, component, value) = if k < unk.frames.len() {
                let (f, c) = unk.frames.columns[k];
                (f, c, totals[f][c])
            } else {
                let (j, axis) = ((k - unk.frames.len()) / 3, (k - unk.frames.len()) % 3);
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
