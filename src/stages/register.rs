//! Stage `register`: the tracker-to-robot-base transform from nominal FK vs measured poses.
//!
//! Closed-form (Kabsch/Umeyama, no scale) fit of the measured tool positions (tracker
//! frame) onto the nominal-FK positions (base frame): H = Σ (p_tr − c̄_tr)(p_fk − c̄_fk)ᵀ =
//! U S Vᵀ, R = V diag(1, 1, det(V Uᵀ)) Uᵀ, t = c̄_fk − R c̄_tr. With `tool_offset = true`
//! (for an SMR nest, whose frame is not the model's tool frame) a constant tool-side
//! transform T_tool_meas is estimated too, alternating: its rotation as the chordal mean of
//! R_fkᵀ R_meas, its translation by least squares, then the position fit again.
//! The residual left is what calibration removes (it is absorbed into T_{0,1}(0) and the
//! other frames). Writes `registration` (one row) and `measured_poses` (base frame).

use super::{Kind, Params, StageCtx, StageError, Tables};
use crate::lie::Se3;
use crate::table;
use nalgebra::{Matrix3, Vector3};
use polars::prelude::*;
use std::path::Path;

pub fn kind() -> Kind {
    Kind {
        name: "register",
        summary: "tracker-to-base transform (Umeyama on positions, optional tool offset); poses into the base frame",
        params: &[
            (
                "tool_offset",
                "false",
                "also estimate a constant tool-side transform (SMR nests)",
            ),
            ("iterations", "5", "alternations of the tool-offset estimate"),
        ],
        uses: &["poses"],
        writes: &["registration", "measured_poses"],
        run,
    }
}

/// R, t minimising Σ |R a_k + t − b_k|².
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

/// The rotation nearest (Frobenius) to a 3 × 3 matrix.
fn project_so3(m: &Matrix3<f64>) -> Matrix3<f64> {
    let svd = m.svd(true, true);
    let (u, vt) = (
        svd.u.unwrap_or_else(Matrix3::identity),
        svd.v_t.unwrap_or_else(Matrix3::identity),
    );
    let d = (u * vt).determinant().signum();
    u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * vt
}

fn run(ctx: &StageCtx, inputs: &Tables, p: &Params) -> Result<Tables, StageError> {
    let df = ctx.input(inputs, 0)?;
    let path = Path::new(&ctx.uses[0]);
    let n = ctx.model.n_joints();
    let ids = table::i64_column(df, "pose_id", path)?;
    let qs: Vec<Vec<f64>> = {
        let cols: Vec<Vec<f64>> = (1..=n)
            .map(|i| table::f64_column(df, &format!("q_{i}"), path))
            .collect::<Result<_, _>>()?;
        (0..ids.len())
            .map(|r| cols.iter().map(|c| c[r]).collect())
            .collect()
    };
    let f = |c: &str| table::f64_column(df, c, path);
    let (x, y, z) = (f("x_m")?, f("y_m")?, f("z_m")?);
    let (qw, qx, qy, qz) = (f("qw")?, f("qx")?, f("qy")?, f("qz")?);
    if ids.len() < 3 {
        return Err(StageError::Other(format!(
            "register needs at least 3 poses, found {}",
            ids.len()
        )));
    }
    let meas: Vec<Se3> = (0..ids.len())
        .map(|k| Se3::from_quat_wxyz([qw[k], qx[k], qy[k], qz[k]], Vector3::new(x[k], y[k], z[k])))
        .collect();
    let fk: Vec<Se3> = qs.iter().map(|q| ctx.model.fk_unchecked(q).end).collect();
    let p_tr: Vec<Vector3<f64>> = meas.iter().map(|t| t.trans).collect();
    let mut off = Se3::identity(); // T_tool_meas
    let target = |off: &Se3| -> Vec<Vector3<f64>> { fk.iter().map(|t| (*t * *off).trans).collect() };
    let mut t_bt = umeyama(&p_tr, &target(&off));
    if p.bool("tool_offset", false)? {
        for _ in 0..p.usize("iterations", 5)? {
            let mut acc = Matrix3::zeros();
            for (f, m) in fk.iter().zip(&meas) {
                acc += f.rot.transpose() * (t_bt * *m).rot;
            }
            let r_off = project_so3(&acc);
            // Σ R_fk t = p_meas_base − p_fk  (normal equations: Σ R_fkᵀ R_fk = L · I)
            let mut rhs = Vector3::zeros();
            for (f, m) in fk.iter().zip(&meas) {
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
    tracing::info!(
        "register: {} poses, residual RMS {:.3} mm, max {:.3} mm",
        ids.len(),
        rms * 1e3,
        max * 1e3
    );
    let qb = t_bt.quat_wxyz();
    let qo = off.quat_wxyz();
    let one = |name: &str, v: f64| Column::new(name.into(), vec![v]);
    let registration = table::frame_from(vec![
        Column::new("n_poses".into(), vec![ids.len() as i64]),
        one("tx_m", t_bt.trans.x),
        one("ty_m", t_bt.trans.y),
        one("tz_m", t_bt.trans.z),
        one("qw", qb[0]),
        one("qx", qb[1]),
        one("qy", qb[2]),
        one("qz", qb[3]),
        one("rms_residual_m", rms),
        one("max_residual_m", max),
        one("tool_tx_m", off.trans.x),
        one("tool_ty_m", off.trans.y),
        one("tool_tz_m", off.trans.z),
        one("tool_qw", qo[0]),
        one("tool_qx", qo[1]),
        one("tool_qy", qo[2]),
        one("tool_qz", qo[3]),
    ])?;
    let off_inv = off.inverse();
    let base: Vec<Se3> = meas.iter().map(|m| t_bt * *m * off_inv).collect();
    ctx.outputs(vec![registration, table::poses_frame(&ids, &qs, &base)?])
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
}
