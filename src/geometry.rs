//! Small geometry beside [`crate::lie`]: rigid fits and rotation averages used by
//! registration and pose extraction. Pure math: no files, no tables.

use crate::lie::Se3;
use nalgebra::{Matrix3, Matrix4, Vector3};

/// R, t minimising Σ |R a_k + t − b_k|² (Kabsch/Umeyama without scale):
/// H = Σ (a_k − ā)(b_k − b̄)ᵀ = U S Vᵀ, R = V diag(1, 1, det(V Uᵀ)) Uᵀ, t = b̄ − R ā.
pub fn umeyama(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> Se3 {
    let n = a.len().max(1) as f64;
    let ca = a.iter().sum::<Vector3<f64>>() / n;
    let cb = b.iter().sum::<Vector3<f64>>() / n;
    let mut h = Matrix3::zeros();
    for (x, y) in a.iter().zip(b) {
        h += (x - ca) * (y - cb).transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (
        svd.u.unwrap_or_else(Matrix3::identity),
        svd.v_t.unwrap_or_else(Matrix3::identity),
    );
    let v = vt.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    Se3::new(r, cb - r * ca)
}

/// The rotation nearest (Frobenius) to a 3 × 3 matrix: U diag(1, 1, det(U Vᵀ)) Vᵀ. Applied
/// to Σ R_k it is the chordal mean of the rotations R_k.
pub fn project_so3(m: &Matrix3<f64>) -> Matrix3<f64> {
    let svd = m.svd(true, true);
    let (u, vt) = (
        svd.u.unwrap_or_else(Matrix3::identity),
        svd.v_t.unwrap_or_else(Matrix3::identity),
    );
    let d = (u * vt).determinant().signum();
    u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * vt
}

/// The geodesic (Karcher) mean of rotations: the R̄ minimising Σ ‖log(R̄ᵀ R_k)‖², by
/// R̄ ← R̄ exp(mean_k log(R̄ᵀ R_k)) from the chordal mean [`project_so3`]`(Σ R_k)`, until
/// the step is below 1e-13 rad (at most 50 steps). A proper rotation average: unlike the
/// chordal mean it does not depend on how the rotations are spread.
pub fn rotation_mean(rs: &[Matrix3<f64>]) -> Matrix3<f64> {
    if rs.is_empty() {
        return Matrix3::identity();
    }
    let mut mean = project_so3(&rs.iter().sum::<Matrix3<f64>>());
    for _ in 0..50 {
        let step = rs
            .iter()
            .map(|r| crate::lie::so3_log(&(mean.transpose() * r)))
            .sum::<Vector3<f64>>()
            / rs.len() as f64;
        mean *= crate::lie::so3_exp(&step);
        if step.norm() < 1e-13 {
            break;
        }
    }
    project_so3(&mean)
}

/// The rotation R minimising −tr(Rᵀ M) (Procrustes / Kabsch on a cross-covariance M):
/// M = U S Vᵀ, R = U diag(1, 1, det(U Vᵀ)) Vᵀ — [`project_so3`] of M.
pub fn procrustes(m: &Matrix3<f64>) -> Matrix3<f64> {
    project_so3(m)
}

/// Eigen-mean of unit quaternions (w, x, y, z): the eigenvector of the largest eigenvalue of
/// Σ q qᵀ, sign chosen so that w ≥ 0.
pub fn mean_quaternion(qs: &[[f64; 4]]) -> [f64; 4] {
    let mut m = Matrix4::zeros();
    for q in qs {
        let v = nalgebra::Vector4::new(q[0], q[1], q[2], q[3]);
        m += v * v.transpose();
    }
    let eig = nalgebra::SymmetricEigen::new(m);
    let mut best = 0;
    for i in 1..4 {
        if eig.eigenvalues[i] > eig.eigenvalues[best] {
            best = i;
        }
    }
    let v = eig.eigenvectors.column(best);
    let s = if v[0] < 0.0 { -1.0 } else { 1.0 };
    [s * v[0], s * v[1], s * v[2], s * v[3]]
}

/// The angle between two unit quaternions (rad): 2 acos |⟨a, b⟩|.
pub fn quat_angle(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let d = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3])
        .abs()
        .min(1.0);
    2.0 * d.acos()
}

/// The frame of three points: origin at p1, x towards p2, p3 in the xy-plane (an SMR nest).
/// None when the points are (nearly) collinear or coincident.
pub fn frame_of_three_points(p1: &Vector3<f64>, p2: &Vector3<f64>, p3: &Vector3<f64>) -> Option<Se3> {
    let x = (p2 - p1).try_normalize(1e-9)?;
    let z = x.cross(&(p3 - p1)).try_normalize(1e-9)?;
    let y = z.cross(&x);
    Some(Se3::new(Matrix3::from_columns(&[x, y, z]), *p1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn umeyama_recovers_a_rigid_transform() {
        let t = Se3::exp(&crate::lie::Twist::new(1.0, -2.0, 0.5, 0.3, 1.2, -0.4));
        let a: Vec<Vector3<f64>> = (0..10)
            .map(|i| Vector3::new(i as f64 * 0.1, (i * i) as f64 * 0.01, (i % 3) as f64))
            .collect();
        let b: Vec<Vector3<f64>> = a.iter().map(|x| t.transform_point(x)).collect();
        let e = umeyama(&a, &b);
        assert!((e.to_matrix() - t.to_matrix()).abs().max() < 1e-12);
    }

    #[test]
    fn projection_and_quaternion_mean_recover_a_rotation() {
        let r = Se3::exp(&crate::lie::Twist::new(0.0, 0.0, 0.0, 0.2, -0.7, 1.1)).rot;
        assert!((project_so3(&(r * 3.0)) - r).abs().max() < 1e-12);
        let q = Se3::new(r, Vector3::zeros()).quat_wxyz();
        let neg = [-q[0], -q[1], -q[2], -q[3]];
        let m = mean_quaternion(&[q, neg, q]);
        assert!(quat_angle(&m, &q) < 1e-7, "{m:?} vs {q:?}");
        assert!(frame_of_three_points(&Vector3::zeros(), &Vector3::x(), &(2.0 * Vector3::x())).is_none());
    }

    #[test]
    fn karcher_mean_of_rotations_spread_around_one() {
        use crate::lie::so3_exp;
        let r = so3_exp(&Vector3::new(0.3, 2.5, -0.4));
        // Symmetric spread: the mean is r itself, also far from the identity.
        let d = [Vector3::new(0.4, 0.0, 0.0), Vector3::new(0.0, 0.3, 0.1)];
        let rs: Vec<Matrix3<f64>> = d
            .iter()
            .flat_map(|x| [r * so3_exp(x), r * so3_exp(&-x)])
            .collect();
        let m = rotation_mean(&rs);
        assert!(crate::lie::rotation_distance(&m, &r) < 1e-12, "{m}");
        assert!((rotation_mean(&[r]) - r).abs().max() < 1e-14);
        assert_eq!(rotation_mean(&[]), Matrix3::identity());
    }
}
