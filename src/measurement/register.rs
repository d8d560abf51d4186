//! Closed-form registration of the measurement frame, per kind: the transform T_b_m from
//! measurement (tracker / motion-capture) coordinates to the model's base, and what sits on
//! the tool side — the measured frame's offset T_off from the model's tool frame (6D), the
//! point's offset (point), the marker offsets m_j (markers). Model: T_b_m x_m ≈ T_n(q) x_t.
//!
//! - **Points** ([`register_points`]): R p_ij + t = R_n,i m_j + p_n,i is linear in (R, t,
//!   m_j) when R is relaxed to any 3 × 3 matrix: one least-squares solve gives a start from
//!   any rotation and any distance, R is projected onto SO(3), (t, m_j) solved again, then
//!   refined by alternating Umeyama ([`umeyama`]) on the positions with the offsets'
//!   least-squares update m_j = mean_i R_n,iᵀ (T_b_m p_ij − p_n,i).
//! - **Poses** ([`register_pose`]): the positions as above (one offset, the measured frame's
//!   origin), then rotations: R_off as the proper (Karcher) rotation average of
//!   R_n,iᵀ R_b_m R_m,i, and R_b_m from positions and orientations together (Procrustes on
//!   M = Σ (b_i − b̄)(a_i − ā)ᵀ + w Σ R_n,i R_off R_m,iᵀ, w = (w_rot / w_pos)² / 2), alternated.
//! - [`register_pose_twist`] is the registration the pipeline has always used for the
//!   paper's method (Umeyama on positions, optional tool offset by chordal means), kept
//!   exactly.

use super::{Data, Estimate, Measure, PointSet};
use crate::geometry::{procrustes, project_so3, rotation_mean, umeyama};
use crate::identification::Measurement;
use crate::lie::Se3;
use crate::model::Model;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// A registration: T_b_m, the tool-side offset, the marker offsets and the fit residual.
#[derive(Clone, Debug, PartialEq)]
pub struct Registered {
    /// T_b_m: measurement coordinates to base coordinates.
    pub t_base_meas: Se3,
    /// The measured frame in the model's tool frame (6D; a point's offset as a translation).
    pub tool: Se3,
    /// Marker offsets in the tool frame (points; one for `point`).
    pub offsets: Vec<Vector3<f64>>,
    pub rms_m: f64,
    pub max_m: f64,
}

/// Position residuals |T_b_m p − T_n m| → (RMS, max).
fn residual_stats(res: &[f64]) -> (f64, f64) {
    let n = res.len().max(1) as f64;
    (
        (res.iter().map(|r| r * r).sum::<f64>() / n).sqrt(),
        res.iter().cloned().fold(0.0, f64::max),
    )
}

/// One observation: pose index, marker index, measured point.
type Obs = (usize, usize, Vector3<f64>);

fn observations(set: &PointSet) -> Vec<Obs> {
    let mut v = Vec::new();
    for (i, p) in set.poses.iter().enumerate() {
        for (j, x) in p.points.iter().enumerate() {
            if let Some(x) = x {
                v.push((i, j, *x));
            }
        }
    }
    v
}

/// Linear start: R (relaxed), t, m_j from R p + t − R_n m_j = p_n; R projected; (t, m_j)
/// solved again with R fixed. None when the system is degenerate.
fn linear_start(fk: &[Se3], obs: &[Obs], k: usize) -> Option<(Se3, Vec<Vector3<f64>>)> {
    let cols = 12 + 3 * k;
    let mut a = DMatrix::zeros(3 * obs.len(), cols);
    let mut b = DVector::zeros(3 * obs.len());
    for (row, &(i, j, p)) in obs.iter().enumerate() {
        for r in 0..3 {
            let e = 3 * row + r;
            for c in 0..3 {
                a[(e, 3 * r + c)] = p[c];
                a[(e, 12 + 3 * j + c)] = -fk[i].rot[(r, c)];
            }
            a[(e, 9 + r)] = 1.0;
            b[e] = fk[i].trans[r];
        }
    }
    let x = a.svd(true, true).solve(&b, 1e-12).ok()?;
    let r_lin = Matrix3::from_fn(|r, c| x[3 * r + c]);
    if !(r_lin.determinant().abs() > 1e-9) {
        return None;
    }
    let rot = project_so3(&r_lin);
    let (t, m) = translation_and_offsets(fk, obs, k, &rot)?;
    Some((Se3::new(rot, t), m))
}

/// With R fixed: t and m_j minimising Σ |R p + t − R_n m_j − p_n|² (linear).
fn translation_and_offsets(
    fk: &[Se3],
    obs: &[Obs],
    k: usize,
    rot: &Matrix3<f64>,
) -> Option<(Vector3<f64>, Vec<Vector3<f64>>)> {
    let cols = 3 + 3 * k;
    let mut a = DMatrix::zeros(3 * obs.len(), cols);
    let mut b = DVector::zeros(3 * obs.len());
    for (row, &(i, j, p)) in obs.iter().enumerate() {
        let rp = rot * p;
        for r in 0..3 {
            let e = 3 * row + r;
            a[(e, r)] = 1.0;
            for c in 0..3 {
                a[(e, 3 + 3 * j + c)] = -fk[i].rot[(r, c)];
            }
            b[e] = fk[i].trans[r] - rp[r];
        }
    }
    let x = a.svd(true, true).solve(&b, 1e-12).ok()?;
    let t = Vector3::new(x[0], x[1], x[2]);
    Some((
        t,
        (0..k)
            .map(|j| Vector3::new(x[3 + 3 * j], x[4 + 3 * j], x[5 + 3 * j]))
            .collect(),
    ))
}

/// Alternation: Umeyama of the points onto T_n m_j, then m_j = mean R_nᵀ (T p − p_n).
fn refine_points(fk: &[Se3], obs: &[Obs], t: &mut Se3, m: &mut [Vector3<f64>], iterations: usize) {
    let a: Vec<Vector3<f64>> = obs.iter().map(|o| o.2).collect();
    for _ in 0..iterations {
        let b: Vec<Vector3<f64>> = obs
            .iter()
            .map(|&(i, j, _)| fk[i].transform_point(&m[j]))
            .collect();
        *t = umeyama(&a, &b);
        let mut sum = vec![Vector3::zeros(); m.len()];
        let mut n = vec![0usize; m.len()];
        for &(i, j, p) in obs {
            sum[j] += fk[i].rot.transpose() * (t.transform_point(&p) - fk[i].trans);
            n[j] += 1;
        }
        for j in 0..m.len() {
            if n[j] > 0 {
                m[j] = sum[j] / n[j] as f64;
            }
        }
    }
}

/// Registers point measurements (any rotation, any distance): T_b_m and the offsets.
/// None when the poses do not determine it (too few, or all at one orientation).
pub fn register_points(model: &Model, set: &PointSet, iterations: usize) -> Option<Registered> {
    let fk: Vec<Se3> = set.poses.iter().map(|p| model.fk_unchecked(&p.q).end).collect();
    let obs = observations(set);
    let k = set.markers.len();
    if obs.len() < 4 + k {
        return None;
    }
    let (mut t, mut m) = linear_start(&fk, &obs, k)?;
    refine_points(&fk, &obs, &mut t, &mut m, iterations);
    let res: Vec<f64> = obs
        .iter()
        .map(|&(i, j, p)| (t.transform_point(&p) - fk[i].transform_point(&m[j])).norm())
        .collect();
    let (rms_m, max_m) = residual_stats(&res);
    Some(Registered {
        t_base_meas: t,
        tool: Se3::from_translation(m.first().copied().unwrap_or_else(Vector3::zeros)),
        offsets: m,
        rms_m,
        max_m,
    })
}

/// Registers 6D poses: positions as for a point (the measured origin's offset), then the
/// rotations (see the module docs). `w_ratio` = weight_orientation / weight_position.
pub fn register_pose(
    model: &Model,
    qs: &[Vec<f64>],
    meas: &[Se3],
    w_ratio: f64,
    iterations: usize,
) -> Option<Registered> {
    let fk: Vec<Se3> = qs.iter().map(|q| model.fk_unchecked(q).end).collect();
    let obs: Vec<Obs> = meas.iter().enumerate().map(|(i, t)| (i, 0, t.trans)).collect();
    if obs.len() < 5 {
        return None;
    }
    let (mut t, mut m) = linear_start(&fk, &obs, 1)?;
    refine_points(&fk, &obs, &mut t, &mut m, iterations);
    let w = 0.5 * w_ratio * w_ratio;
    let mut r_off = Matrix3::identity();
    for _ in 0..iterations.max(1) {
        let rel: Vec<Matrix3<f64>> = fk
            .iter()
            .zip(meas)
            .map(|(f, x)| f.rot.transpose() * t.rot * x.rot)
            .collect();
        r_off = rotation_mean(&rel);
        // Positions and orientations together: M = Σ (b − b̄)(a − ā)ᵀ + w Σ R_n R_off R_mᵀ.
        let b: Vec<Vector3<f64>> = fk.iter().map(|f| f.transform_point(&m[0])).collect();
        let (ca, cb) = (
            meas.iter().map(|x| x.trans).sum::<Vector3<f64>>() / meas.len() as f64,
            b.iter().sum::<Vector3<f64>>() / b.len() as f64,
        );
        let mut mm = Matrix3::zeros();
        for ((x, bi), f) in meas.iter().zip(&b).zip(&fk) {
            mm += (bi - cb) * (x.trans - ca).transpose() + w * f.rot * r_off * x.rot.transpose();
        }
        let rot = procrustes(&mm);
        let (tt, mo) = translation_and_offsets(&fk, &obs, 1, &rot)?;
        t = Se3::new(rot, tt);
        m = mo;
    }
    let res: Vec<f64> = obs
        .iter()
        .map(|&(i, _, p)| (t.transform_point(&p) - fk[i].transform_point(&m[0])).norm())
        .collect();
    let (rms_m, max_m) = residual_stats(&res);
    Some(Registered {
        t_base_meas: t,
        tool: Se3::new(r_off, m[0]),
        offsets: Vec::new(),
        rms_m,
        max_m,
    })
}

/// The paper pipeline's registration, unchanged: T_b_m by Umeyama of the measured positions
/// onto nominal FK; with `tool_offset`, T_off too, alternating its rotation (chordal mean of
/// R_nᵀ R_m in the base frame) and translation (least squares) with the position fit.
pub fn register_pose_twist(
    model: &Model,
    qs: &[Vec<f64>],
    meas: &[Se3],
    tool_offset: bool,
    iterations: usize,
) -> Registered {
    let fk: Vec<Se3> = qs.iter().map(|q| model.fk_unchecked(q).end).collect();
    let p_tr: Vec<Vector3<f64>> = meas.iter().map(|t| t.trans).collect();
    let mut off = Se3::identity(); // T_tool_meas
    let target = |off: &Se3| -> Vec<Vector3<f64>> { fk.iter().map(|t| (*t * *off).trans).collect() };
    let mut t_bt = umeyama(&p_tr, &target(&off));
    if tool_offset {
        for _ in 0..iterations {
            let mut acc = Matrix3::zeros();
            for (f, m) in fk.iter().zip(meas) {
                acc += f.rot.transpose() * (t_bt * *m).rot;
            }
            let r_off = project_so3(&acc);
            // Σ R_fk t = p_meas_base − p_fk  (normal equations: Σ R_fkᵀ R_fk = L · I)
            let mut rhs = Vector3::zeros();
            for (f, m) in fk.iter().zip(meas) {
                rhs += f.rot.transpose() * ((t_bt * *m).trans - f.trans);
            }
            off = Se3::new(r_off, rhs / fk.len() as f64);
            t_bt = umeyama(&p_tr, &target(&off));
        }
    }
    let res: Vec<f64> = p_tr
        .iter()
        .zip(target(&off))
        .map(|(a, b)| (t_bt.transform_point(a) - b).norm())
        .collect();
    let rms = (res.iter().map(|r| r * r).sum::<f64>() / res.len() as f64).sqrt();
    let max = res.iter().cloned().fold(0.0, f64::max);
    Registered {
        t_base_meas: t_bt,
        tool: off,
        offsets: Vec::new(),
        rms_m: rms,
        max_m: max,
    }
}

/// Where a registration goes: into the data (points in the tracker frame are mapped into
/// the base frame, as stage `register` does) or into the starting model (data already in the
/// base frame: the model's base frame T_{0,1}(0) ← T_b_m⁻¹ T_{0,1}(0), so that it predicts in
/// the data's frame and held-out poses in that frame verify it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Apply {
    ToData,
    ToModel,
}

/// `data` moved into the base frame by T_b_m = `t_base_meas`.
pub fn to_base(data: &Data, t_base_meas: &Se3) -> Data {
    match data {
        Data::Poses(p) => Data::Poses(
            p.iter()
                .map(|m| Measurement {
                    t_meas: *t_base_meas * m.t_meas,
                    ..m.clone()
                })
                .collect(),
        ),
        Data::Points(s) => Data::Points(s.transformed(t_base_meas)),
    }
}

/// Registers `data` against `model` in closed form for `meas` and returns the starting
/// estimate and the data to calibrate: the tool side goes into the model's tool frame
/// (`pose`, `pose_twist`: T_{n,n+1}(0) ← T_{n,n+1}(0) T_off; `point`: its origin moves to
/// the point), or into the marker offsets (`markers`). None when the poses cannot
/// determine a registration.
pub fn register_start(
    model: &Model,
    data: &Data,
    meas: &Measure,
    apply: Apply,
) -> Option<(Estimate, Data, Registered)> {
    let n = model.n_joints();
    let reg = match data {
        Data::Poses(p) => {
            let qs: Vec<Vec<f64>> = p.iter().map(|m| m.q.clone()).collect();
            let t: Vec<Se3> = p.iter().map(|m| m.t_meas).collect();
            let ratio = meas.weight_orientation / meas.weight_position;
            register_pose(model, &qs, &t, ratio, 5)?
        }
        Data::Points(set) => register_points(model, set, 5)?,
    };
    let mut est = Estimate::of(model);
    if meas.kind.estimates_offsets() {
        est.offsets = reg.offsets.clone();
    } else {
        est.model.frames[n] = est.model.frames[n] * reg.tool;
    }
    let data = match apply {
        Apply::ToData => to_base(data, &reg.t_base_meas),
        Apply::ToModel => {
            est.model.frames[0] = reg.t_base_meas.inverse() * est.model.frames[0];
            data.clone()
        }
    };
    Some((est, data, reg))
}

#[cfg(test)]
mod tests;
