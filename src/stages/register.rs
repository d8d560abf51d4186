//! Stage `register`: the tracker-to-robot-base transform from nominal FK vs measured poses.
//!
//! Closed-form (Kabsch/Umeyama, no scale; [`crate::geometry::umeyama`]) fit of the measured
//! tool positions (tracker frame) onto the nominal-FK positions (base frame). With
//! `tool_offset = true` (for an SMR nest, whose frame is not the model's tool frame) a
//! constant tool-side transform T_tool_meas is estimated too, alternating: its rotation as
//! the chordal mean of R_fkᵀ R_meas, its translation by least squares, then the position fit
//! again. The residual left is what calibration removes (it is absorbed into T_{0,1}(0) and
//! the other frames). Writes `registration` (one row) and `measured_poses` (base frame).

use super::params::{Check, ParamError};
use super::{Outputs, Port, StageCtx, StageError, StageKind};
use crate::geometry::{project_so3, umeyama};
use crate::lie::Se3;
use crate::model::Model;
use crate::table::codec::{self, Registration};
use nalgebra::{Matrix3, Vector3};

crate::stage_params! {
    /// Parameters of stage `register`.
    pub struct RegisterParams, cli = RegisterFlags {
        tool_offset: bool = false => "also estimate a constant tool-side transform (SMR nests)",
        iterations: usize = 5 => "alternations of the tool-offset estimate",
    }
}

impl Check for RegisterParams {
    fn check(&self) -> Result<(), ParamError> {
        if self.tool_offset && self.iterations == 0 {
            return Err(ParamError::new(
                "iterations",
                "must be at least 1 with tool_offset = true",
            ));
        }
        Ok(())
    }
}

/// Registers measured poses (tracker frame) to the model's nominal FK: the registration and
/// the measured poses in the base frame, T_base_tracker · T_meas · T_tool_meas⁻¹.
pub fn register(
    model: &Model,
    qs: &[Vec<f64>],
    meas: &[Se3],
    p: &RegisterParams,
) -> (Registration, Vec<Se3>) {
    let fk: Vec<Se3> = qs.iter().map(|q| model.fk_unchecked(q).end).collect();
    let p_tr: Vec<Vector3<f64>> = meas.iter().map(|t| t.trans).collect();
    let mut off = Se3::identity(); // T_tool_meas
    let target = |off: &Se3| -> Vec<Vector3<f64>> { fk.iter().map(|t| (*t * *off).trans).collect() };
    let mut t_bt = umeyama(&p_tr, &target(&off));
    if p.tool_offset {
        for _ in 0..p.iterations {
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
    let off_inv = off.inverse();
    let base = meas.iter().map(|m| t_bt * *m * off_inv).collect();
    let reg = Registration {
        n_poses: meas.len(),
        t_base_tracker: t_bt,
        rms_residual_m: rms,
        max_residual_m: max,
        tool_offset: off,
    };
    (reg, base)
}

/// Stage kind `register`.
pub struct Register;

impl StageKind for Register {
    type Params = RegisterParams;
    const NAME: &'static str = "register";
    const SUMMARY: &'static str =
        "tracker-to-base transform (Umeyama on positions, optional tool offset); poses into the base frame";
    const INPUTS: &'static [Port] = &[Port::one("poses", "poses")];
    const OUTPUTS: &'static [Port] = &[
        Port::one("registration", "registration"),
        Port::one("measured_poses", "measured_poses"),
    ];

    fn run(ctx: &StageCtx, p: &RegisterParams) -> Result<Outputs, StageError> {
        let input = ctx.input("poses")?;
        let poses = codec::decode_dwell_poses(&input.df, ctx.model.n_joints(), input.path())?;
        if poses.len() < 3 {
            return Err(StageError::Data {
                table: input.name.clone(),
                message: format!("register needs at least 3 poses, found {}", poses.len()),
            });
        }
        let mut meas = Vec::with_capacity(poses.len());
        for (row, d) in poses.iter().enumerate() {
            let q = d.quat_wxyz.ok_or_else(|| StageError::Data {
                table: input.name.clone(),
                message: format!(
                    "row {}, column 'qw': pose {} has no orientation; register needs 6D poses (a T-Mac or an SMR nest)",
                    row + 1,
                    d.pose_id
                ),
            })?;
            meas.push(Se3::from_quat_wxyz(q, d.pos_m));
        }
        let ids: Vec<i64> = poses.iter().map(|d| d.pose_id).collect();
        let qs: Vec<Vec<f64>> = poses.into_iter().map(|d| d.q).collect();
        let (reg, base) = register(ctx.model, &qs, &meas, p);
        let note = format!(
            "register: {} poses, residual RMS {:.3} mm, max {:.3} mm",
            ids.len(),
            reg.rms_residual_m * 1e3,
            reg.max_residual_m * 1e3
        );
        Ok(Outputs::new()
            .table("registration", reg.encode()?)
            .table("measured_poses", codec::encode_poses(&ids, &qs, &base)?)
            .note(note))
    }
}
