//! Residual and Jacobian of each measurement kind (the table in [`super`]'s docs), from the
//! identification Jacobian K of eqs. (6)/(12) at the current estimate.
//!
//! K maps o to the spatial twist ξ = (v, ω) of the tool frame: δT T⁻¹ = ξ̂. A point p fixed
//! to the tool then moves by δp = v + ω × p = [I, −p̂] ξ, and the tool's rotation by ω. So
//! - `pose_twist`: r = log(T_a T_n⁻¹)^∨ (eq. 5), J = K (eq. 6: l = K o);
//! - `pose`: r = [p_a − p_n ; log(R_a R_nᵀ)^∨], J = [[I, −p̂_n], [0, I]] K;
//! - `point`: r = p_a − p_n, J = [I, −p̂_n] K;
//! - `markers`: r_j = p_a,j − T_n m_j and J_j = [[I, −p̂_j] K, R_n] for every seen marker j
//!   (p_j = T_n m_j; the offset columns of marker j hold R_n = ∂(T_n m_j)/∂m_j).
//!
//! J is exact for the position rows; for the orientation rows it is the derivative at zero
//! residual (first order, as Gauss–Newton needs).

use super::{Estimate, Measure, MeasurementKind, Unknowns};
use crate::identification::{PoseDeviation, deviation, gross_error, jacobian_from_fk};
use crate::lie::{Se3, so3_log};
use crate::model::FkResult;
use nalgebra::Vector3;

/// What one pose measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Observed<'a> {
    /// A 6D pose (T_0_tool, measurement frame).
    Pose(&'a Se3),
    /// Points by marker number (None: not seen in this pose).
    Points(&'a [Option<Vector3<f64>>]),
}

/// Where marker j is for the estimate: T_n m_j, or the tool origin without offsets (`point`).
pub fn marker_position(est: &Estimate, end: &Se3, j: usize) -> Vector3<f64> {
    match est.offsets.get(j) {
        Some(m) => end.transform_point(m),
        None => end.trans,
    }
}

impl Measure {
    /// Rows this pose contributes (6 for a pose, 3 per seen point).
    pub fn seen_rows(&self, obs: Observed) -> usize {
        match obs {
            Observed::Pose(_) => 6,
            Observed::Points(p) => {
                3 * p
                    .iter()
                    .take(self.n_markers.max(1))
                    .filter(|x| x.is_some())
                    .count()
            }
        }
    }

    /// Weighted residual of one pose into `out` (`rows()` values; zeros for unseen markers).
    pub fn residual_into(&self, est: &Estimate, fk: &FkResult, obs: Observed, out: &mut [f64]) {
        let (wp, wr) = (self.weight_position, self.weight_orientation);
        out.fill(0.0);
        match (self.kind, obs) {
            (MeasurementKind::PoseTwist, Observed::Pose(t)) => {
                let l = gross_error(t, &fk.end);
                for r in 0..6 {
                    out[r] = if r < 3 { wp } else { wr } * l[r];
                }
            }
            (MeasurementKind::Pose, Observed::Pose(t)) => {
                let dp = t.trans - fk.end.trans;
                let dw = so3_log(&(t.rot * fk.end.rot.transpose()));
                for a in 0..3 {
                    out[a] = wp * dp[a];
                    out[3 + a] = wr * dw[a];
                }
            }
            (_, Observed::Points(pts)) => {
                for (j, p) in pts.iter().enumerate().take(self.rows() / 3) {
                    if let Some(p) = p {
                        let d = p - marker_position(est, &fk.end, j);
                        for a in 0..3 {
                            out[3 * j + a] = wp * d[a];
                        }
                    }
                }
            }
            // A pose measured as points or the reverse: the caller checks kinds against data.
            (_, Observed::Pose(_)) => {}
        }
    }

    /// Weighted Jacobian of one pose into `out` (`rows()` × `unk.len()`, row-major; zero
    /// rows for unseen markers). `seen`: the points seen (None: every row).
    pub fn jacobian_into(
        &self,
        est: &Estimate,
        fk: &FkResult,
        seen: Option<&[Option<Vector3<f64>>]>,
        unk: &Unknowns,
        k_buf: &mut Vec<f64>,
        out: &mut [f64],
    ) {
        let (m, nf) = (unk.len(), unk.frames.len());
        k_buf.resize(6 * nf, 0.0);
        jacobian_from_fk(fk, &unk.frames, k_buf);
        let k = &k_buf[..];
        let (wp, wr) = (self.weight_position, self.weight_orientation);
        out.fill(0.0);
        match self.kind {
            MeasurementKind::PoseTwist => {
                for r in 0..6 {
                    let w = if r < 3 { wp } else { wr };
                    for c in 0..nf {
                        out[r * m + c] = w * k[r * nf + c];
                    }
                }
            }
            MeasurementKind::Pose => {
                point_rows(k, nf, &fk.end.trans, wp, &mut out[..3 * m], m);
                for r in 3..6 {
                    for c in 0..nf {
                        out[r * m + c] = wr * k[r * nf + c];
                    }
                }
            }
            MeasurementKind::Point | MeasurementKind::Markers => {
                for j in 0..self.rows() / 3 {
                    if seen.is_some_and(|s| s.get(j).is_none_or(|x| x.is_none())) {
                        continue;
                    }
                    let p = marker_position(est, &fk.end, j);
                    let block = &mut out[3 * j * m..3 * (j + 1) * m];
                    point_rows(k, nf, &p, wp, block, m);
                    if j < unk.n_markers {
                        for a in 0..3 {
                            for b in 0..3 {
                                block[a * m + unk.offset_column(j, b)] = wp * fk.end.rot[(a, b)];
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Rows [I, −p̂] K (three rows, columns 0..nf, stride m), scaled by w: v + ω × p.
fn point_rows(k: &[f64], nf: usize, p: &Vector3<f64>, w: f64, out: &mut [f64], m: usize) {
    for c in 0..nf {
        let (v, o) = (
            Vector3::new(k[c], k[nf + c], k[2 * nf + c]),
            Vector3::new(k[3 * nf + c], k[4 * nf + c], k[5 * nf + c]),
        );
        let d = v + o.cross(p);
        for a in 0..3 {
            out[a * m + c] = w * d[a];
        }
    }
}

/// The deviation of one pose, eqs. (10)–(11): position and orientation for a pose; for
/// points the mean distance over the points seen, and no orientation (NaN).
pub fn deviation_of(est: &Estimate, fk: &FkResult, obs: Observed) -> PoseDeviation {
    match obs {
        Observed::Pose(t) => deviation(t, &fk.end),
        Observed::Points(pts) => {
            let (mut sum, mut n) = (0.0, 0usize);
            for (j, p) in pts.iter().enumerate() {
                if let Some(p) = p {
                    sum += (p - marker_position(est, &fk.end, j)).norm();
                    n += 1;
                }
            }
            PoseDeviation {
                pos_m: if n > 0 { sum / n as f64 } else { f64::NAN },
                rot_rad: f64::NAN,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identification::tests::pa10;
    use crate::sim;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The prediction of one pose as a measurement (what a perfect sensor of the kind reads).
    fn predict(
        est: &Estimate,
        kind: MeasurementKind,
        q: &[f64],
        n: usize,
    ) -> (Se3, Vec<Option<Vector3<f64>>>) {
        let end = est.model.fk_unchecked(q).end;
        let pts = (0..n).map(|j| Some(marker_position(est, &end, j))).collect();
        let _ = kind;
        (end, pts)
    }

    /// Central differences of the residual against −J (r = measured − predicted), at the
    /// estimate's own prediction (zero residual) and with one marker unseen.
    #[test]
    fn every_jacobian_matches_finite_differences_of_its_residual() {
        let model = pa10();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let home = sim::paper_home_pose();
        let offsets = vec![
            Vector3::new(0.05, 0.0, 0.02),
            Vector3::new(-0.03, 0.04, 0.0),
            Vector3::new(0.0, -0.06, 0.03),
        ];
        for (kind, n) in [
            (MeasurementKind::PoseTwist, 0),
            (MeasurementKind::Pose, 0),
            (MeasurementKind::Point, 1),
            (MeasurementKind::Markers, 3),
        ] {
            let meas = Measure::new(kind, n).weighted(1.0, 0.5);
            let unk = Unknowns::full(&model, if kind == MeasurementKind::Markers { n } else { 0 });
            let mut est = Estimate::of(&model);
            if kind == MeasurementKind::Markers {
                est.offsets = offsets.clone();
            }
            for _ in 0..3 {
                let q = sim::random_joints_near(&mut rng, &model, &home, 15f64.to_radians());
                let (t, mut pts) = predict(&est, kind, &q, meas.n_markers);
                if kind == MeasurementKind::Markers {
                    pts[1] = None;
                }
                let obs = if kind.is_6d() {
                    Observed::Pose(&t)
                } else {
                    Observed::Points(&pts)
                };
                let (rows, m) = (meas.rows(), unk.len());
                let mut j = vec![0.0; rows * m];
                let fk = est.model.fk_unchecked(&q);
                meas.jacobian_into(&est, &fk, Some(&pts), &unk, &mut Vec::new(), &mut j);
                let h = 1e-6;
                for col in 0..m {
                    let mut rs = [vec![0.0; rows], vec![0.0; rows]];
                    for (s, r) in [h, -h].iter().zip(rs.iter_mut()) {
                        let mut d = vec![0.0; m];
                        d[col] = *s;
                        let mut e = est.clone();
                        unk.apply(&mut e, &d);
                        meas.residual_into(&e, &e.model.fk_unchecked(&q), obs, r);
                    }
                    for r in 0..rows {
                        let fd = (rs[1][r] - rs[0][r]) / (2.0 * h);
                        assert!(
                            (fd - j[r * m + col]).abs() < 1e-7,
                            "{kind}: J[{r},{col}] = {} but finite difference {fd}",
                            j[r * m + col]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn point_deviation_is_the_mean_distance_over_seen_markers() {
        let model = pa10();
        let q = sim::paper_home_pose();
        let est = Estimate {
            model: model.clone(),
            offsets: vec![Vector3::zeros(), Vector3::new(0.1, 0.0, 0.0)],
        };
        let fk = model.fk_unchecked(&q);
        let p0 = fk.end.trans + Vector3::new(0.003, 0.0, 0.0);
        let d = deviation_of(&est, &fk, Observed::Points(&[Some(p0), None]));
        assert!((d.pos_m - 0.003).abs() < 1e-12 && d.rot_rad.is_nan());
    }
}
