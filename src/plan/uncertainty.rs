//! What a planned pose set is expected to give: parameter standard deviations and the tool's
//! position uncertainty over the workspace, before anything is measured.
//!
//! The rows are the measurement kind's ([`crate::measurement::kinds`]: `pose` for a 6D
//! sensor, J = [[I, −p̂], [0, I]] K; `point` for a point sensor, J = [I, −p̂] K, K the
//! identification Jacobian of eqs. 6, 12). With the sensor's noise σ_p (per axis) and σ_r,
//! the information of a set is M = Σ Jᵀ W J (W = diag(σ_p⁻², σ_r⁻²) on the kind's position
//! and orientation rows), the parameter covariance C = M⁻¹, and the predicted 1σ position
//! uncertainty of the tool at a pose q is √trace(J_p(q) C J_p(q)ᵀ).

use crate::identification::ParameterSet;
use crate::measurement::uncertainty::position_jacobian;
use crate::measurement::{Estimate, Measure, MeasurementKind, Unknowns};
use crate::model::Model;
use nalgebra::DMatrix;

/// The kind's measure for planning: unit weights, one point for a point kind (the planner
/// does not know a marker layout), and its identifiable set at the nominal model.
fn setup(model: &Model, kind: MeasurementKind) -> (Estimate, Measure, Unknowns) {
    let meas = Measure::new(kind, 1);
    (Estimate::of(model), meas, meas.unknowns(model))
}

/// The identifiable parameters of `kind` (its [`Unknowns`]' frame components: positions
/// alone cannot see the tool frame's rotation, so a point kind drops its three rotation
/// components, 4R + 2P + 3).
pub fn parameters(model: &Model, kind: MeasurementKind) -> ParameterSet {
    setup(model, kind).2.frames
}

/// The expected parameter covariance of measuring at `qs` with `kind`: the pseudo-inverse
/// of the information over the directions the set identifies (singular values above 1e-10
/// of the largest), and that rank. The kind's rows are divided by σ_p (its position rows)
/// or σ_r (the others). Unidentified directions do not move the measured quantity, so they
/// add nothing to its predicted uncertainty.
pub fn covariance(
    model: &Model,
    qs: &[Vec<f64>],
    kind: MeasurementKind,
    sigma_pos_m: f64,
    sigma_rot_rad: f64,
) -> (DMatrix<f64>, usize) {
    let (est, meas, unk) = setup(model, kind);
    let (per, m) = (meas.rows(), unk.len());
    let mut a = DMatrix::zeros(per * qs.len(), m);
    let (mut kb, mut jb) = (Vec::new(), vec![0.0; per * m]);
    for (k, q) in qs.iter().enumerate() {
        let (fk, tau) = est.fk_loaded(q, None);
        meas.jacobian_into(&est, &fk, tau.as_deref(), None, &unk, &mut kb, &mut jb);
        for row in 0..per {
            let sigma = if meas.is_position_row(row) {
                sigma_pos_m
            } else {
                sigma_rot_rad
            };
            let f = 1.0 / sigma;
            for c in 0..m {
                a[(per * k + row, c)] = jb[row * m + c] * f;
            }
        }
    }
    let svd = a.svd(false, true);
    let smax = svd.singular_values.iter().cloned().fold(0.0, f64::max);
    let mut cov = DMatrix::zeros(m, m);
    let mut rank = 0;
    if let Some(vt) = &svd.v_t {
        for (i, s) in svd.singular_values.iter().enumerate() {
            if *s > 1e-10 * smax {
                rank += 1;
                let v = vt.row(i).transpose();
                cov += &v * v.transpose() / (s * s);
            }
        }
    }
    (cov, rank)
}

/// The predicted 1σ position uncertainty (m) of the tool at each of `qs`, for a covariance
/// from [`covariance`] with the same kind: √trace(J_p C J_pᵀ), J_p the kind's position
/// Jacobian ([`position_jacobian`]).
pub fn position_sigma(model: &Model, cov: &DMatrix<f64>, qs: &[Vec<f64>], kind: MeasurementKind) -> Vec<f64> {
    let (est, meas, unk) = setup(model, kind);
    qs.iter()
        .map(|q| {
            let jp = position_jacobian(&est, &meas, &unk, q);
            (&jp * cov * jp.transpose()).trace().max(0.0).sqrt()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measurement::kinds;
    use crate::sim;
    use rand::SeedableRng;

    #[test]
    fn more_poses_and_less_noise_shrink_the_uncertainty() {
        let model = crate::testkit::pa10();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let home = sim::paper_home_pose();
        let qs: Vec<Vec<f64>> = (0..60)
            .map(|_| sim::random_joints_near(&mut rng, &model, &home, 0.5))
            .collect();
        let (few, r_few) = covariance(&model, &qs[..12], kinds::POSE, 1e-5, 1e-4);
        let (many, r_many) = covariance(&model, &qs, kinds::POSE, 1e-5, 1e-4);
        assert_eq!((r_few, r_many), (34, 34));
        let test = &qs[..5];
        let (s_few, s_many) = (
            position_sigma(&model, &few, test, kinds::POSE),
            position_sigma(&model, &many, test, kinds::POSE),
        );
        assert!(
            s_few.iter().zip(&s_many).all(|(a, b)| b < a),
            "{s_few:?} {s_many:?}"
        );
        // σ scales with the noise.
        let noisy = covariance(&model, &qs, kinds::POSE, 1e-4, 1e-3).0;
        let s_noisy = position_sigma(&model, &noisy, test, kinds::POSE);
        assert!((s_noisy[0] / s_many[0] - 10.0).abs() < 1e-6);
        // Points: the tool's rotation is dropped (31 parameters); on the PA-10, whose tool
        // point lies on the last joint's axis, 29 combinations of them are seen.
        assert_eq!(parameters(&model, kinds::POINT).len(), 31);
        let (pts, rank) = covariance(&model, &qs, kinds::POINT, 1e-5, 1e-4);
        assert_eq!(rank, 29);
        assert!(position_sigma(&model, &pts, test, kinds::POINT)[0] > 0.0);
    }
}
