//! Predicted position uncertainty of the calibrated tool at a pose: with Σ the parameters'
//! covariance σ̂² (JᵀJ)⁻¹ of the calibration and J_p(q) the 3 × m Jacobian of the tool
//! point's position (the first measured point for point kinds) at joints q,
//!   C(q) = J_p(q) Σ J_p(q)ᵀ + σ_e² I₃,   σ_P(q) = sqrt(trace C(q)),
//! σ_e² the variance of one position coordinate's residual after the fit
//! ([`Calibration::position_variance`]: what no parameter explains, unmodelled errors and
//! noise). σ_P is the RMS of the predicted position error
//! ‖ΔP‖; an error inside 2σ_P holds with 95 % (one dominant direction) to 99 % (isotropic)
//! probability for Gaussian errors.

use super::prior::Candidate;
use super::{Calibration, Estimate, Measure, MeasurementKind};
use nalgebra::DMatrix;

/// σ_P at joints `q` for a calibration made with `meas` and `candidate` (see the module docs).
pub fn predicted_pos_std(cal: &Calibration, meas: &Measure, candidate: Candidate, q: &[f64]) -> f64 {
    let est = Estimate {
        model: cal.model.clone(),
        offsets: cal.offsets.clone(),
    };
    let unk = candidate.unknowns(&est.model, meas.kind, meas.n_markers);
    let m = unk.len();
    let pos = if meas.kind.is_6d() {
        Measure::new(MeasurementKind::Pose, 0)
    } else {
        Measure::new(meas.kind, meas.n_markers)
    };
    let fk = est.model.fk_unchecked(q);
    let (mut kb, mut jb) = (Vec::new(), vec![0.0; pos.rows() * m]);
    pos.jacobian_into(&est, &fk, None, &unk, &mut kb, &mut jb);
    let jp = DMatrix::from_row_slice(3, m, &jb[..3 * m]);
    let c = &jp * &cal.covariance * jp.transpose();
    (c.trace() + 3.0 * cal.position_variance).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identification::Measurement;
    use crate::identification::tests::pa10;
    use crate::measurement::{CalibOptions, Data, solve};
    use crate::sim;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// With Gaussian position noise only, the 2σ_P bound holds about as often as it says
    /// (isotropic 3D noise: 99 %), and σ_P is near its noise part sqrt(3) σ.
    #[test]
    fn two_sigma_holds_for_gaussian_noise() {
        let nominal = pa10();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let actual = sim::perturb_model(&nominal, &mut rng, &sim::ErrorProfile::default());
        let noise = sim::MeasurementNoise {
            pos_std_m: 1e-3,
            rot_std_rad: 1e-3,
        };
        let home = sim::paper_home_pose();
        let mut draw = |n: usize| -> Vec<Measurement> {
            (0..n)
                .map(|i| {
                    let q = sim::random_joints_near(&mut rng, &nominal, &home, 15f64.to_radians());
                    let t = sim::add_noise(&mut rng, &actual.fk_unchecked(&q).end, &noise);
                    Measurement {
                        pose_id: i as i64,
                        q,
                        t_meas: t,
                    }
                })
                .collect()
        };
        let (train, test) = (draw(60), draw(400));
        let meas = Measure::new(MeasurementKind::Pose, 0);
        let opts = CalibOptions::default();
        let cal = solve(&Estimate::of(&nominal), &Data::Poses(train), &meas, &opts).unwrap();
        let mut inside = 0;
        for p in &test {
            let s = predicted_pos_std(&cal, &meas, Candidate::Full, &p.q);
            assert!(s > 1.0e-3 * 3f64.sqrt() * 0.8 && s < 3e-3, "σ_P {s}");
            let e = (cal.model.fk_unchecked(&p.q).end.trans - p.t_meas.trans).norm();
            inside += (e <= 2.0 * s) as usize;
        }
        let cover = inside as f64 / test.len() as f64;
        assert!((0.95..=1.0).contains(&cover), "2σ coverage {cover}");
    }
}
