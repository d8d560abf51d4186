//! Predicted position uncertainty of the calibrated tool at a pose: with Σ the parameters'
//! covariance σ̂² (JᵀJ)⁻¹ of the calibration and J_p(q) the 3 × m Jacobian of the tool
//! point's position (the first measured point for point kinds) at joints q,
//!   C(q) = J_p(q) Σ J_p(q)ᵀ + σ_e² I₃,   σ_P(q) = sqrt(trace C(q)),
//! σ_e² the variance of one position coordinate's residual after the fit
//! ([`Calibration::position_variance`]: what no parameter explains, unmodelled errors and
//! noise). σ_P is the RMS of the predicted position error
//! ‖ΔP‖; an error inside 2σ_P holds with 95 % (one dominant direction) to 99 % (isotropic)
//! probability for Gaussian errors.

use super::Data;
use super::prior::Candidate;
use super::solve::evaluate;
use super::{Calibration, Estimate, Measure, MeasurementKind};
use nalgebra::{DMatrix, DVector};

/// σ_P at joints `q` for a calibration made with `meas` and `candidate` (see the module docs).
pub fn predicted_pos_std(cal: &Calibration, meas: &Measure, candidate: Candidate, q: &[f64]) -> f64 {
    let est = Estimate {
        model: cal.model.clone(),
        offsets: cal.offsets.clone(),
    };
    let unk = candidate.unknowns(&est.model, meas.kind, meas.n_markers);
    let jp = position_jacobian(&est, meas, &unk, q);
    sigma_p(&jp, &cal.covariance, cal.position_variance)
}

/// sqrt(trace(J_p Σ J_pᵀ) + 3 σ_e²) (see the module docs).
fn sigma_p(jp: &DMatrix<f64>, cov: &DMatrix<f64>, pos_var: f64) -> f64 {
    let c = jp * cov * jp.transpose();
    (c.trace() + 3.0 * pos_var).sqrt()
}

/// J_p(q): the 3 × m Jacobian of the tool point's position (6D kinds: the tool frame's
/// origin; point kinds: the first point) with respect to `unk`.
fn position_jacobian(est: &Estimate, meas: &Measure, unk: &super::Unknowns, q: &[f64]) -> DMatrix<f64> {
    let m = unk.len();
    let pos = if meas.kind.is_6d() {
        Measure::new(MeasurementKind::Pose, 0)
    } else {
        Measure::new(meas.kind, meas.n_markers)
    };
    let fk = est.model.fk_unchecked(q);
    let (mut kb, mut jb) = (Vec::new(), vec![0.0; pos.rows() * m]);
    pos.jacobian_into(est, &fk, None, unk, &mut kb, &mut jb);
    DMatrix::from_row_slice(3, m, &jb[..3 * m])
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
        let n_markers = if markers { est.offsets.len() } else { 0 };
        let unk = super::Unknowns::full(&est.model, n_markers);
        let all: Vec<String> = (0..unk.len())
            .map(|k| unk.column_name(&est.model, marker_ids, k))
            .collect();
        let cols: Vec<usize> = self
            .names
            .iter()
            .map(|n| {
                all.iter().position(|a| a == n).ok_or_else(|| {
                    format!(
                        "parameter '{n}' is not a frame component or marker offset of model {}",
                        est.model.name
                    )
                })
            })
            .collect::<Result<_, _>>()?;
        let meas = if markers {
            Measure::new(MeasurementKind::Markers, n_markers)
        } else {
            Measure::new(MeasurementKind::Pose, 0)
        };
        Ok(move |q: &[f64]| {
            let jp = position_jacobian(est, &meas, &unk, q).select_columns(cols.iter());
            sigma_p(&jp, &self.covariance, self.position_variance)
        })
    }
}

/// The parameters' covariance with a residual variance per block of rows: (AₛᵀAₛ)⁻¹, Aₛ the
/// rows of `a` divided by σ̂ of their block (position rows, orientation rows: rows 0–2 and
/// 3–5 of each 6D pose; all rows of point kinds) and prior rows by √λ (so they become
/// 1/σ_k: the prior's own scale). Units differ between blocks (m, rad), so one σ̂² for all
/// rows would mis-scale both. NaN when singular.
pub(super) fn block_covariance(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    n_meas: usize,
    meas: &Measure,
    lambda: f64,
) -> DMatrix<f64> {
    let m = a.ncols();
    let nan = DMatrix::from_element(m, m, f64::NAN);
    let Ok(d) = a.clone().svd(true, true).solve(b, 0.0) else {
        return nan;
    };
    let res = b - a * &d;
    let block = |r: usize| meas.kind.is_6d() && r % 6 >= 3;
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

/// σ_e² of [`super::Calibration::position_variance`].
pub(super) fn position_variance(est: &Estimate, data: &Data, meas: &Measure, m: usize) -> f64 {
    let rows: usize = (0..data.len()).map(|i| meas.seen_rows(data.observed(i))).sum();
    let sq: f64 = evaluate(est, data).iter().map(|d| d.pos_m * d.pos_m).sum();
    if rows > m && !data.is_empty() {
        sq / (3 * data.len()) as f64 * rows as f64 / (rows - m) as f64
    } else {
        f64::NAN
    }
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
        // By name (what verify reads from the parameter_covariance table): the same σ_P.
        let named = NamedCovariance::of(&cal);
        let est = Estimate {
            model: cal.model.clone(),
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
