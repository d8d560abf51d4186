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
use super::{Calibration, Estimate, Measure, kinds};
use nalgebra::DMatrix;

/// σ_P at joints `q` for a calibration made with `meas` and `candidate` (see the module docs).
pub fn predicted_pos_std(cal: &Calibration, meas: &Measure, candidate: Candidate, q: &[f64]) -> f64 {
    let est = Estimate {
        model: cal.model.clone(),
        torques: None,
        offsets: cal.offsets.clone(),
    };
    let mut unk = candidate.unknowns(&est.model, meas.kind, meas.n_markers);
    // The compliances the fit estimated (in its parameters' order).
    unk.compliance = cal
        .parameters
        .iter()
        .filter(|p| p.component == super::unknowns::COMPLIANCE_COMPONENT)
        .map(|p| p.frame)
        .collect();
    let jp = position_jacobian(&est, meas, &unk, q);
    sigma_p(&jp, &cal.covariance, cal.position_variance)
}

/// sqrt(trace(J_p Σ J_pᵀ) + 3 σ_e²) (see the module docs).
pub fn sigma_p(jp: &DMatrix<f64>, cov: &DMatrix<f64>, pos_var: f64) -> f64 {
    let c = jp * cov * jp.transpose();
    (c.trace() + 3.0 * pos_var).sqrt()
}

/// J_p(q): the 3 × m Jacobian of the tool point's position with respect to `unk`, as the
/// kind states it ([`kinds::Kind::position_jacobian_into`]: 6D kinds the tool frame's
/// origin, point kinds the first point).
pub fn position_jacobian(est: &Estimate, meas: &Measure, unk: &super::Unknowns, q: &[f64]) -> DMatrix<f64> {
    let m = unk.len();
    let (fk, tau) = est.fk_loaded(q, None);
    let (mut kb, mut jb) = (Vec::new(), vec![0.0; 3 * m]);
    meas.position_jacobian_into(est, &fk, tau.as_deref(), unk, &mut kb, &mut jb);
    DMatrix::from_row_slice(3, m, &jb)
}

/// A parameter covariance by name, as the `parameter_covariance` table holds it: Σ over the
/// parameters `names` (`T_1_2.wx`, `marker_2.mx`, in Σ's order) and σ_e².
#[derive(Clone, Debug, PartialEq)]
pub struct NamedCovariance {
    pub names: Vec<String>,
    pub covariance: DMatrix<f64>,
    pub position_variance: f64,
}

impl NamedCovariance {
    /// The covariance of a calibration (names from its parameters).
    pub fn of(cal: &Calibration) -> Self {
        NamedCovariance {
            names: cal.parameters.iter().map(|p| p.name.clone()).collect(),
            covariance: cal.covariance.clone(),
            position_variance: cal.position_variance,
        }
    }

    /// The covariance after every marker offset m is re-expressed as r m (the tool frame
    /// turned: Σ ← P Σ Pᵀ, P = r on each offset's three components, I elsewhere).
    pub fn rotate_offsets(&mut self, r: &nalgebra::Matrix3<f64>) {
        let m = self.names.len();
        let mut p = DMatrix::<f64>::identity(m, m);
        let mut k = 0;
        while k + 3 <= m {
            if self.names[k].starts_with("marker_") {
                p.view_mut((k, k), (3, 3)).copy_from(r);
                k += 3;
            } else {
                k += 1;
            }
        }
        self.covariance = &p * &self.covariance * p.transpose();
    }

    /// σ_P at joints `q` of the calibrated estimate `est` (offsets: the calibrated marker
    /// offsets of `marker_ids`, for a markers calibration). The position Jacobian is taken
    /// over every frame component and offset, and Σ's parameters are picked from it by
    /// name; Err names a parameter this model and these markers do not have.
    pub fn predicted_pos_std(&self, est: &Estimate, marker_ids: &[i64], q: &[f64]) -> Result<f64, String> {
        Ok(self.predictor(est, marker_ids)?(q))
    }

    /// σ_P as a function of q, with Σ's parameters matched to the Jacobian's columns once
    /// (see [`Self::predicted_pos_std`]).
    pub fn predictor<'a>(
        &'a self,
        est: &'a Estimate,
        marker_ids: &[i64],
    ) -> Result<impl Fn(&[f64]) -> f64 + 'a, String> {
        let markers = self.names.iter().any(|n| n.starts_with("marker_"));
        let shape = if markers {
            kinds::Shape::Points
        } else {
            kinds::Shape::Poses
        };
        let n_markers = if markers { est.offsets.len() } else { 0 };
        let mut unk = super::Unknowns::full(&est.model, n_markers);
        if est.model.compliance.is_some() {
            unk.compliance = (0..est.model.n_joints()).collect();
        }
        let all: Vec<String> = (0..unk.len())
            .map(|k| unk.column_name(&est.model, marker_ids, k))
            .collect();
        let cols: Vec<usize> = self
            .names
            .iter()
            .map(|n| {
                all.iter().position(|a| a == n).ok_or_else(|| {
                    format!(
                        "parameter '{n}' is not a frame component, joint compliance or marker offset of model {}",
                        est.model.name
                    )
                })
            })
            .collect::<Result<_, _>>()?;
        let meas = Measure::new(kinds::for_data(shape, markers), n_markers);
        Ok(move |q: &[f64]| {
            let jp = position_jacobian(est, &meas, &unk, q).select_columns(cols.iter());
            sigma_p(&jp, &self.covariance, self.position_variance)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identification::Measurement;
    use crate::measurement::{CalibOptions, Data, solve};
    use crate::sim;
    use crate::testkit::pa10;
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
                        tau: None,
                    }
                })
                .collect()
        };
        let (train, test) = (draw(60), draw(400));
        let meas = Measure::new(crate::measurement::kinds::POSE, 0);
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
        // By name (what verify reads from the parameter_covariance table): the same σ_P.
        let named = NamedCovariance::of(&cal);
        let est = Estimate {
            model: cal.model.clone(),
            torques: None,
            offsets: Vec::new(),
        };
        for p in test.iter().take(20) {
            let a = predicted_pos_std(&cal, &meas, Candidate::Full, &p.q);
            let b = named.predicted_pos_std(&est, &[], &p.q).unwrap();
            assert!((a - b).abs() < 1e-12 * a, "{a} vs {b}");
        }
        let mut bad = named.clone();
        bad.names[0] = "T_9_10.vx".into();
        let e = bad.predicted_pos_std(&est, &[], &test[0].q).unwrap_err();
        assert!(e.contains("'T_9_10.vx' is not a frame component"), "{e}");
    }
}
