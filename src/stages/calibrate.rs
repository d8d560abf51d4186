//! Stage `calibrate`: iterative least squares (eqs. 7–8) on the selected poses of a pool
//! (all of them without a selection).

use super::params::{Check, ParamError};
use super::{Outputs, Port, StageCtx, StageError, StageKind};
use crate::identification::{self, CalibOptions, Measurement};
use crate::table::codec;

crate::stage_params! {
    /// Parameters of stage `calibrate`.
    pub struct CalibrateParams, cli = CalibrateFlags {
        max_iterations: usize = 10 => "least-squares iterations at most",
        tolerance: f64 = 1e-9 => "stop when the mean pose errors change less than this (m and rad)",
        weight_position: f64 = 1.0 => "row weight of the translational rows (1 = unweighted, as in the paper)",
        weight_orientation: f64 = 1.0 => "row weight of the rotational rows (1 = unweighted, as in the paper)",
    }
}

impl Check for CalibrateParams {
    fn check(&self) -> Result<(), ParamError> {
        for (name, w) in [
            ("weight_position", self.weight_position),
            ("weight_orientation", self.weight_orientation),
        ] {
            if !(w > 0.0 && w.is_finite()) {
                return Err(ParamError::new(
                    name,
                    format!("must be a positive number, got {w}"),
                ));
            }
        }
        if !(self.tolerance >= 0.0) {
            return Err(ParamError::new(
                "tolerance",
                format!("must be zero or positive, got {}", self.tolerance),
            ));
        }
        Ok(())
    }
}

impl CalibrateParams {
    pub fn options(&self) -> CalibOptions {
        CalibOptions {
            max_iterations: self.max_iterations,
            tolerance: self.tolerance,
            weight_position: self.weight_position,
            weight_orientation: self.weight_orientation,
            ..CalibOptions::default()
        }
    }
}

/// Stage kind `calibrate`.
pub struct Calibrate;

/// The measurements of input `pool` whose pose_id is in input `selection` (every pose of the
/// pool when `selection` is not given).
pub(crate) fn selected(ctx: &StageCtx, pool: &str, selection: &str) -> Result<Vec<Measurement>, StageError> {
    let p = ctx.input(pool)?;
    let all = codec::decode_measurements(&p.df, ctx.model.n_joints(), p.path())?;
    let Some(sel) = ctx.optional(selection) else {
        return Ok(all);
    };
    let ids: std::collections::BTreeSet<i64> = codec::SelectedSet::decode(&sel.df, sel.path())?
        .pose_ids
        .into_iter()
        .collect();
    Ok(all.into_iter().filter(|m| ids.contains(&m.pose_id)).collect())
}

impl StageKind for Calibrate {
    type Params = CalibrateParams;
    const NAME: &'static str = "calibrate";
    const SUMMARY: &'static str = "iterative local POE calibration on the selected poses";
    const INPUTS: &'static [Port] = &[
        Port::one("pool", "measured_poses"),
        Port::optional("selection", "selection"),
    ];
    const OUTPUTS: &'static [Port] = &[
        Port::one("calibration_iterations", "calibration_iterations"),
        Port::one("calibrated_frames", "calibrated_frames"),
        Port::one("parameters", "parameters"),
    ];

    fn run(ctx: &StageCtx, p: &CalibrateParams) -> Result<Outputs, StageError> {
        let poses = selected(ctx, "pool", "selection")?;
        let cal = identification::calibrate(ctx.model, &poses, &p.options()).map_err(|e| {
            super::hints::calibration_error(
                e,
                &poses,
                ctx.model,
                &ctx.input("pool").map(|i| i.name.clone()).unwrap_or_default(),
            )
        })?;
        let last = cal.iterations.last().map(|r| r.summary).unwrap_or_default();
        let n_it = cal.iterations.len() - 1;
        Ok(Outputs::new()
            .table(
                "calibration_iterations",
                codec::encode_iterations(&cal.iterations)?,
            )
            .table("calibrated_frames", codec::encode_calibrated_frames(&cal.model)?)
            .table("parameters", codec::encode_parameters(&cal.parameters)?)
            .note(format!(
                "calibrated {} from {} poses: rank {}/{}, {n_it} iterations{}",
                ctx.model.name,
                poses.len(),
                cal.rank,
                cal.n_params,
                if cal.converged {
                    ""
                } else {
                    " (max iterations reached)"
                }
            ))
            .note(format!(
                "calibrate: {} poses, {n_it} iterations, ΔP {:.4} mm, ΔR {:.6} rad on the calibration poses",
                poses.len(),
                last.mean_pos_m * 1e3,
                last.mean_rot_rad
            )))
    }
}
