//! Lie group math for SO(3) and SE(3): `hat`, `vee`, `exp`, `log`, `adjoint`, `inverse`.
//!
//! Tangent vectors of SE(3) are ordered **(v, ω)**: translation first, rotation second.
//! A transform `T_a_b` maps coordinates in frame b to frame a.
//!
//! Every closed form has a Taylor branch below [`SMALL_ANGLE_RAD`] and `log` has a
//! dedicated branch within [`NEAR_PI_RAD`] of θ = π, so no function returns NaN for a
//! valid rotation. The branches are tested at their thresholds (see the tests below).

use nalgebra::{Matrix3, Matrix4, Matrix6, Rotation3, UnitQuaternion, Vector3, Vector6};

/// Below this rotation angle (rad) the series expansions are used.
pub const SMALL_ANGLE_RAD: f64 = 1e-2;
/// Within this distance (rad) of π, `log` recovers the axis from the symmetric part of R.
pub const NEAR_PI_RAD: f64 = 1e-2;

/// A twist / tangent vector of SE(3), ordered (v, ω).
pub type Twist = Vector6<f64>;

/// Skew matrix of a 3-vector: hat(w) * x = w × x.
pub fn hat3(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// Inverse of [`hat3`]: vee([w]×) = w (reads the antisymmetric part).
pub fn vee3(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        0.5 * (m[(2, 1)] - m[(1, 2)]),
        0.5 * (m[(0, 2)] - m[(2, 0)]),
        0.5 * (m[(1, 0)] - m[(0, 1)]),
    )
}

/// Coefficients A = sinθ/θ, B = (1−cosθ)/θ², C = (θ−sinθ)/θ³ of the SO(3)/SE(3)
/// exponentials, with Taylor series below [`SMALL_ANGLE_RAD`].
fn exp_coefficients(theta: f64) -> (f64, f64, f64) {
    if theta < SMALL_ANGLE_RAD {
        exp_coefficients_series(theta)
    } else {
        exp_coefficients_closed(theta)
    }
}

/// Series: A = 1 − θ²/6 + θ⁴/120 − θ⁶/5040, B = 1/2 − θ²/24 + θ⁴/720 − θ⁶/40320,
/// C = 1/6 − θ²/120 + θ⁴/5040 − θ⁶/362880.
fn exp_coefficients_series(theta: f64) -> (f64, f64, f64) {
    let t2 = theta * theta;
    let t4 = t2 * t2;
    let t6 = t4 * t2;
    (
        1.0 - t2 / 6.0 + t4 / 120.0 - t6 / 5040.0,
        0.5 - t2 / 24.0 + t4 / 720.0 - t6 / 40320.0,
        1.0 / 6.0 - t2 / 120.0 + t4 / 5040.0 - t6 / 362880.0,
    )
}

/// Closed forms, with 1 − cosθ = 2 sin²(θ/2) to avoid cancellation.
fn exp_coefficients_closed(theta: f64) -> (f64, f64, f64) {
    let t2 = theta * theta;
    let s = theta.sin();
    let half = (0.5 * theta).sin();
    (s / theta, 2.0 * half * half / t2, (theta - s) / (t2 * theta))
}

/// θ/sinθ = 1 + θ²/6 + 7θ⁴/360 + 31θ⁶/15120 (series used below [`SMALL_ANGLE_RAD`]).
fn theta_over_sin_series(theta: f64) -> f64 {
    let t2 = theta * theta;
    1.0 + t2 / 6.0 + 7.0 * t2 * t2 / 360.0 + 31.0 * t2 * t2 * t2 / 15120.0
}

/// D = (1 − (θ/2)·cot(θ/2)) / θ² of V⁻¹, series 1/12 + θ²/720 + θ⁴/30240 below the threshold.
fn vinv_coefficient(theta: f64) -> f64 {
    if theta < SMALL_ANGLE_RAD {
        vinv_coefficient_series(theta)
    } else {
        vinv_coefficient_closed(theta)
    }
}

fn vinv_coefficient_series(theta: f64) -> f64 {
    let t2 = theta * theta;
    1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
}

fn vinv_coefficient_closed(theta: f64) -> f64 {
    let half = 0.5 * theta;
    (1.0 - half * half.cos() / half.sin()) / (theta * theta)
}

/// SO(3) exponential (Rodrigues): exp(ω) = I + A [ω]× + B [ω]×², θ = |ω|.
pub fn so3_exp(w: &Vector3<f64>) -> Matrix3<f64> {
    let (a, b, _) = exp_coefficients(w.norm());
    let wx = hat3(w);
    Matrix3::identity() + wx * a + wx * wx * b
}

/// SO(3) logarithm: θ = atan2(|vee(R−Rᵀ)|/2·2, tr R − 1), ω = θ·axis.
///
/// Small angles use ω = vee(R−Rᵀ)/2 · θ/sinθ with a series for θ/sinθ; near π the axis
/// comes from (R + Rᵀ)/2 − cosθ·I = (1 − cosθ) a aᵀ, its sign from the antisymmetric part.
pub fn so3_log(r: &Matrix3<f64>) -> Vector3<f64> {
    let s = vee3(r); // = sinθ · a
    let sin_t = s.norm();
    let cos_t = ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let theta = sin_t.atan2(cos_t);
    if theta < SMALL_ANGLE_RAD {
        return s * theta_over_sin_series(theta);
    }
    if std::f64::consts::PI - theta < NEAR_PI_RAD {
        let sym = (r + r.transpose()) * 0.5 - Matrix3::identity() * cos_t;
        // sym = (1 − cosθ) a aᵀ; take the column with the largest diagonal entry.
        let mut k = 0;
        for i in 1..3 {
            if sym[(i, i)] > sym[(k, k)] {
                k = i;
            }
        }
        let mut axis = sym.column(k).into_owned();
        let n = axis.norm();
        axis /= n;
        if axis.dot(&s) < 0.0 {
            axis = -axis;
        }
        return axis * theta;
    }
    s * (theta / sin_t)
}

/// A rigid transform `T_a_b` = (R, p): x_a = R x_b + p.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Se3 {
    /// Rotation R_a_b.
    pub rot: Matrix3<f64>,
    /// Translation p (m): origin of b expressed in a.
    pub trans: Vector3<f64>,
}

impl Default for Se3 {
    fn default() -> Self {
        Self::identity()
    }
}

impl std::ops::Mul for Se3 {
    type Output = Se3;
    /// Composition: (T_a_b · T_b_c) = T_a_c.
    fn mul(self, o: Se3) -> Se3 {
        Se3 {
            rot: self.rot * o.rot,
            trans: self.rot * o.trans + self.trans,
        }
    }
}

impl Se3 {
    pub fn identity() -> Self {
        Se3 {
            rot: Matrix3::identity(),
            trans: Vector3::zeros(),
        }
    }

    pub fn new(rot: Matrix3<f64>, trans: Vector3<f64>) -> Self {
        Se3 { rot, trans }
    }

    pub fn from_translation(trans: Vector3<f64>) -> Self {
        Se3 {
            rot: Matrix3::identity(),
            trans,
        }
    }

    /// From a unit quaternion (w, x, y, z) and a translation (m). The quaternion is normalised.
    pub fn from_quat_wxyz(q: [f64; 4], trans: Vector3<f64>) -> Self {
        let uq = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
        Se3 {
            rot: *uq.to_rotation_matrix().matrix(),
            trans,
        }
    }

    /// Rotation as a unit quaternion (w, x, y, z) with w ≥ 0.
    pub fn quat_wxyz(&self) -> [f64; 4] {
        let uq = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(self.rot));
        let q = uq.quaternion();
        let sgn = if q.w < 0.0 { -1.0 } else { 1.0 };
        [sgn * q.w, sgn * q.i, sgn * q.j, sgn * q.k]
    }

    /// Inverse: T⁻¹ = (Rᵀ, −Rᵀ p).
    pub fn inverse(&self) -> Se3 {
        let rt = self.rot.transpose();
        Se3 {
            rot: rt,
            trans: -(rt * self.trans),
        }
    }

    /// Applies the transform to a point: x_a = R x_b + p.
    pub fn transform_point(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.rot * x + self.trans
    }

    /// Homogeneous 4×4 matrix.
    pub fn to_matrix(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rot);
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.trans);
        m
    }

    /// Adjoint in (v, ω) order: Ad_T = [[R, [p]× R], [0, R]], so that
    /// Ad_T ξ = vee(T hat(ξ) T⁻¹).
    pub fn adjoint(&self) -> Matrix6<f64> {
        let mut ad = Matrix6::zeros();
        ad.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rot);
        ad.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rot);
        ad.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(hat3(&self.trans) * self.rot));
        ad
    }

    /// SE(3) exponential of ξ = (v, ω):
    /// exp(ξ) = (exp_SO3(ω), V v) with V = I + B [ω]× + C [ω]×².
    pub fn exp(xi: &Twist) -> Se3 {
        let v = Vector3::new(xi[0], xi[1], xi[2]);
        let w = Vector3::new(xi[3], xi[4], xi[5]);
        let (a, b, c) = exp_coefficients(w.norm());
        let wx = hat3(&w);
        let wx2 = wx * wx;
        let rot = Matrix3::identity() + wx * a + wx2 * b;
        let vm = Matrix3::identity() + wx * b + wx2 * c;
        Se3 { rot, trans: vm * v }
    }

    /// SE(3) logarithm: ω = log_SO3(R), v = V⁻¹ p with
    /// V⁻¹ = I − ½[ω]× + D [ω]×², D = (1 − (θ/2)·cot(θ/2)) / θ²
    /// (series D = 1/12 + θ²/720 + θ⁴/30240 below [`SMALL_ANGLE_RAD`]; finite at θ = π).
    pub fn log(&self) -> Twist {
        let w = so3_log(&self.rot);
        let theta = w.norm();
        let d = vinv_coefficient(theta);
        let wx = hat3(&w);
        let vinv = Matrix3::identity() - wx * 0.5 + wx * wx * d;
        let v = vinv * self.trans;
        Twist::new(v.x, v.y, v.z, w.x, w.y, w.z)
    }
}

/// 4×4 matrix form of a twist: hat(v, ω) = [[ [ω]×, v ], [0, 0]].
pub fn hat6(xi: &Twist) -> Matrix4<f64> {
    let mut m = Matrix4::zeros();
    let w = Vector3::new(xi[3], xi[4], xi[5]);
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&hat3(&w));
    m[(0, 3)] = xi[0];
    m[(1, 3)] = xi[1];
    m[(2, 3)] = xi[2];
    m
}

/// Inverse of [`hat6`].
pub fn vee6(m: &Matrix4<f64>) -> Twist {
    let w = vee3(&m.fixed_view::<3, 3>(0, 0).into_owned());
    Twist::new(m[(0, 3)], m[(1, 3)], m[(2, 3)], w.x, w.y, w.z)
}

/// Distance between two rotations: |log(R_aᵀ R_b)| (rad).
pub fn rotation_distance(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    so3_log(&(a.transpose() * b)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn rand_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
        loop {
            let v = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let n = v.norm();
            if n > 0.1 && n < 1.0 {
                return v / n;
            }
        }
    }

    fn twist(v: Vector3<f64>, w: Vector3<f64>) -> Twist {
        Twist::new(v.x, v.y, v.z, w.x, w.y, w.z)
    }

    /// Reference exp by the matrix power series of hat(ξ) (exact to rounding for |ξ| ≲ π).
    fn exp_series(xi: &Twist) -> Matrix4<f64> {
        let x = hat6(xi);
        let mut term = Matrix4::identity();
        let mut sum = Matrix4::identity();
        for k in 1..60 {
            term = term * x / k as f64;
            sum += term;
        }
        sum
    }

    /// Angles at which the property suite runs: identity, tiny, both sides of the
    /// small-angle threshold, mid-range, and both sides of the near-π threshold up to π.
    fn angles() -> Vec<f64> {
        let pi = std::f64::consts::PI;
        vec![
            0.0,
            1e-12,
            1e-8,
            SMALL_ANGLE_RAD * (1.0 - 1e-9),
            SMALL_ANGLE_RAD * (1.0 + 1e-9),
            0.3,
            1.0,
            2.5,
            pi - NEAR_PI_RAD * (1.0 + 1e-9),
            pi - NEAR_PI_RAD * (1.0 - 1e-9),
            pi - 1e-6,
            pi - 1e-9,
            pi,
        ]
    }

    #[test]
    fn exp_matches_power_series_at_every_regime() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for &th in &angles() {
            for _ in 0..20 {
                let w = rand_unit(&mut rng) * th;
                let v = rand_unit(&mut rng) * rng.random_range(0.0..2.0);
                let xi = twist(v, w);
                let diff = (Se3::exp(&xi).to_matrix() - exp_series(&xi)).abs().max();
                assert!(diff < 1e-13, "θ={th}: exp differs from series by {diff}");
            }
        }
    }

    #[test]
    fn log_exp_round_trip_at_every_regime() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for &th in &angles() {
            for _ in 0..50 {
                let w = rand_unit(&mut rng) * th;
                let v = rand_unit(&mut rng) * rng.random_range(0.0..2.0);
                let xi = twist(v, w);
                let t = Se3::exp(&xi);
                let back = t.log();
                assert!(back.iter().all(|x| x.is_finite()), "NaN at θ={th}");
                // At exactly π the axis sign is ambiguous: ω and −ω give the same R,
                // so compare through exp there; elsewhere the twist must come back.
                if th == std::f64::consts::PI {
                    let d = (Se3::exp(&back).to_matrix() - t.to_matrix()).abs().max();
                    assert!(d < 1e-12, "θ=π: exp(log(T)) off by {d}");
                } else {
                    let tol = if std::f64::consts::PI - th < 1e-5 {
                        // conditioning of log near π: ∂ω/∂R ~ 1/sinθ
                        1e-6
                    } else {
                        1e-11
                    };
                    let d = (back - xi).abs().max();
                    assert!(d < tol, "θ={th}: log(exp(ξ)) − ξ = {d}");
                }
                let d = (Se3::exp(&back).to_matrix() - t.to_matrix()).abs().max();
                assert!(d < 1e-12, "θ={th}: exp(log(T)) − T = {d}");
            }
        }
    }

    #[test]
    fn log_near_pi_has_correct_axis_sign() {
        let pi = std::f64::consts::PI;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for &th in &[
            pi - NEAR_PI_RAD * 1.0001,
            pi - NEAR_PI_RAD * 0.9999,
            pi - 1e-6,
            pi - 1e-9,
        ] {
            for _ in 0..50 {
                let a = rand_unit(&mut rng);
                let w = so3_log(&so3_exp(&(a * th)));
                assert!(w.dot(&a) > 0.0, "axis flipped at θ={th}");
                assert!((w.norm() - th).abs() < 1e-9);
            }
        }
    }

    /// Both branches of every coefficient agree at the switch-over angle.
    #[test]
    fn series_and_closed_forms_agree_at_the_threshold() {
        let t = SMALL_ANGLE_RAD;
        let (a1, b1, c1) = exp_coefficients_series(t);
        let (a2, b2, c2) = exp_coefficients_closed(t);
        assert!((a1 - a2).abs() < 1e-15 && (b1 - b2).abs() < 1e-15, "A, B");
        // C's closed form loses ~1e-11 relative to cancellation at 1e-2; the series is exact.
        assert!((c1 - c2).abs() < 1e-11, "C: {c1} vs {c2}");
        assert!((theta_over_sin_series(t) - t / t.sin()).abs() < 1e-15);
        assert!((vinv_coefficient_series(t) - vinv_coefficient_closed(t)).abs() < 1e-10);
        // and the functions are continuous across it
        let a = Vector3::new(0.2, -0.5, 0.8).normalize();
        let lo = so3_exp(&(a * (t * (1.0 - 1e-12))));
        let hi = so3_exp(&(a * (t * (1.0 + 1e-12))));
        assert!((lo - hi).abs().max() < 1e-13);
        assert!((so3_log(&lo) - so3_log(&hi)).abs().max() < 1e-13);
    }

    #[test]
    fn adjoint_identity_and_inverse() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for _ in 0..100 {
            let t = Se3::exp(&twist(
                rand_unit(&mut rng) * 0.7,
                rand_unit(&mut rng) * rng.random_range(0.0..3.1),
            ));
            let xi = twist(rand_unit(&mut rng), rand_unit(&mut rng) * 0.4);
            let lhs = t.adjoint() * xi;
            let rhs = vee6(&(t.to_matrix() * hat6(&xi) * t.inverse().to_matrix()));
            assert!((lhs - rhs).abs().max() < 1e-13);
            let id = (t * t.inverse()).to_matrix() - Matrix4::identity();
            assert!(id.abs().max() < 1e-14);
            let ad = t.adjoint() * t.inverse().adjoint() - Matrix6::identity();
            assert!(ad.abs().max() < 1e-13);
            // exp(Ad_T ξ) = T exp(ξ) T⁻¹
            let a = Se3::exp(&(t.adjoint() * xi)).to_matrix();
            let b = (t * Se3::exp(&xi) * t.inverse()).to_matrix();
            assert!((a - b).abs().max() < 1e-13);
        }
    }

    #[test]
    fn hat_vee_round_trip_and_quaternion() {
        let xi = Twist::new(0.1, -0.2, 0.3, 0.4, -0.5, 0.6);
        assert_eq!(vee6(&hat6(&xi)), xi);
        let t = Se3::exp(&xi);
        let q = t.quat_wxyz();
        let back = Se3::from_quat_wxyz(q, t.trans);
        assert!((back.rot - t.rot).abs().max() < 1e-15);
        assert!(rotation_distance(&back.rot, &t.rot) < 1e-12);
    }

    /// d/dε log(exp(ε δ) T) at ε = 0 is δ when T = I: a finite-difference check of
    /// the first-order behaviour the identification Jacobian relies on.
    #[test]
    fn exp_derivative_at_identity_is_hat() {
        let xi = Twist::new(0.3, -0.1, 0.2, 0.5, 0.4, -0.7);
        let h = 1e-6;
        let d = (Se3::exp(&(xi * h)).to_matrix() - Se3::exp(&(xi * -h)).to_matrix()) / (2.0 * h);
        assert!((d - hat6(&xi)).abs().max() < 1e-9);
    }

    fn fixture() -> toml::Table {
        include_str!("../tests/fixtures/modern_robotics.toml")
            .parse()
            .unwrap()
    }

    pub(crate) fn floats(v: &toml::Value) -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_float().unwrap())
            .collect()
    }

    pub(crate) fn mat4(v: &toml::Value) -> Matrix4<f64> {
        Matrix4::from_row_slice(&floats(v))
    }

    fn cases<'a>(t: &'a toml::Table, key: &str) -> &'a Vec<toml::Value> {
        t[key].as_array().unwrap()
    }

    /// External oracle: Modern Robotics' MatrixExp6, MatrixLog6 and Adjoint
    /// (fixtures generated by tests/fixtures/gen_mr_fixtures.py).
    #[test]
    fn agrees_with_modern_robotics() {
        let t = fixture();
        for c in cases(&t, "exp") {
            let xi = Twist::from_column_slice(&floats(&c["twist"]));
            let d = (Se3::exp(&xi).to_matrix() - mat4(&c["matrix"])).abs().max();
            assert!(d < 1e-12, "exp differs by {d}");
        }
        for c in cases(&t, "log") {
            let m = mat4(&c["matrix"]);
            let tr = Se3::new(
                m.fixed_view::<3, 3>(0, 0).into_owned(),
                m.fixed_view::<3, 1>(0, 3).into_owned(),
            );
            let d = (tr.log() - Twist::from_column_slice(&floats(&c["twist"])))
                .abs()
                .max();
            assert!(d < 1e-9, "log differs by {d}");
        }
        for c in cases(&t, "adjoint") {
            let m = mat4(&c["matrix"]);
            let tr = Se3::new(
                m.fixed_view::<3, 3>(0, 0).into_owned(),
                m.fixed_view::<3, 1>(0, 3).into_owned(),
            );
            let ad = Matrix6::from_row_slice(&floats(&c["adjoint"]));
            assert!((tr.adjoint() - ad).abs().max() < 1e-12);
        }
    }
}
