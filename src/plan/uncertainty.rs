//! What a planned pose set is expected to give: parameter standard deviations and the tool's
//! position uncertainty over the workspace, before anything is measured.
//!
//! The identification Jacobian K (eqs. 6, 12) maps the parameter perturbation δ to the
//! spatial twist (v, ω) of the tool; the measured position moves by δp = v + ω × p =
//! [I, −p̂] K δ and, for a 6D sensor, the orientation by ω = [0, I] K δ. With the sensor's
//! noise σ_p (per axis) and σ_r, the information of a set is M = Σ Jᵀ W J (W = diag(σ_p⁻²,
//! σ_r⁻²) on the rows), the parameter covariance C = M⁻¹, and the predicted 1σ position
//! uncertainty of the tool at a pose q is √trace(J_p(q) C J_p(q)ᵀ).

use crate::identification::{ParameterSet, jacobian};
use crate::lie::hat3;
use crate::model::Model;
use nalgebra::{DMatrix, Matrix3};

/// The measurement rows of one pose: position only, or position and orientation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rows {
    Position,
    Pose,
}

/// The identifiable parameters for these rows: positions alone cannot see the tool frame's
/// rotation, so its three rotation components are dropped (4R + 2P + 3).
pub fn parameters(model: &Model, r: Rows) -> ParameterSet {
    let mut p = ParameterSet::identifiable(model);
    if r == Rows::Position {
        let tool = model.n_joints();
        p.columns.retain(|&(f, c)| !(f == tool && c >= 3));
    }
    p
}

/// The measurement Jacobian of one pose (3 or 6 rows) and its row weights (1/σ²).
fn rows(model: &Model, q: &[f64], params: &ParameterSet, r: Rows) -> DMatrix<f64> {
    let k = jacobian(model, q, params);
    let p = model.fk_unchecked(q).end.trans;
    let mut jp = k.rows(0, 3).clone_owned();
    let minus_p_hat: Matrix3<f64> = -hat3(&p);
    jp += minus_p_hat * k.rows(3, 3);
    match r {
        Rows::Position => jp,
        Rows::Pose => {
            let mut j = DMatrix::zeros(6, params.len());
            j.rows_mut(0, 3).copy_from(&jp);
            j.rows_mut(3, 3).copy_from(&k.rows(3, 3));
            j
        }
    }
}

/// The expected parameter covariance of measuring at `qs`: the pseudo-inverse of the
/// information over the directions the set identifies (singular values above 1e-10 of the
/// largest), and that rank. Unidentified directions do not move the measured quantity, so
/// they add nothing to its predicted uncertainty.
pub fn covariance(
    model: &Model,
    qs: &[Vec<f64>],
    r: Rows,
    sigma_pos_m: f64,
    sigma_rot_rad: f64,
) -> (DMatrix<f64>, usize) {
    let params = parameters(model, r);
    let m = params.len();
    let per = match r {
        Rows::Position => 3,
        Rows::Pose => 6,
    };
    let mut a = DMatrix::zeros(per * qs.len(), m);
    for (k, q) in qs.iter().enumerate() {
        let mut j = rows(model, q, &params, r);
        for row in 0..per {
            let sigma = if row < 3 { sigma_pos_m } else { sigma_rot_rad };
            j.row_mut(row).scale_mut(1.0 / sigma);
        }
        a.rows_mut(per * k, per).copy_from(&j);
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
/// from [`covariance`] with the same rows.
pub fn position_sigma(model: &Model, cov: &DMatrix<f64>, qs: &[Vec<f64>], r: Rows) -> Vec<f64> {
    let params = parameters(model, r);
    qs.iter()
        .map(|q| {
            let jp = rows(model, q, &params, Rows::Position);
            (&jp * cov * jp.transpose()).trace().max(0.0).sqrt()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim;
    use rand::SeedableRng;

    #[test]
    fn more_poses_and_less_noise_shrink_the_uncertainty() {
        let model = crate::identification::tests::pa10();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let home = sim::paper_home_pose();
        let qs: Vec<Vec<f64>> = (0..60)
            .map(|_| sim::random_joints_near(&mut rng, &model, &home, 0.5))
            .collect();
        let (few, r_few) = covariance(&model, &qs[..12], Rows::Pose, 1e-5, 1e-4);
        let (many, r_many) = covariance(&model, &qs, Rows::Pose, 1e-5, 1e-4);
        assert_eq!((r_few, r_many), (34, 34));
        let test = &qs[..5];
        let (s_few, s_many) = (
            position_sigma(&model, &few, test, Rows::Pose),
            position_sigma(&model, &many, test, Rows::Pose),
        );
        assert!(
            s_few.iter().zip(&s_many).all(|(a, b)| b < a),
            "{s_few:?} {s_many:?}"
        );
        // σ scales with the noise.
        let noisy = covariance(&model, &qs, Rows::Pose, 1e-4, 1e-3).0;
        let s_noisy = position_sigma(&model, &noisy, test, Rows::Pose);
        assert!((s_noisy[0] / s_many[0] - 10.0).abs() < 1e-6);
        // Points: the tool's rotation is dropped (31 parameters); on the PA-10, whose tool
        // point lies on the last joint's axis, 29 combinations of them are seen.
        assert_eq!(parameters(&model, Rows::Position).len(), 31);
        let (pts, rank) = covariance(&model, &qs, Rows::Position, 1e-5, 1e-4);
        assert_eq!(rank, 29);
        assert!(position_sigma(&model, &pts, test, Rows::Position)[0] > 0.0);
    }
}
