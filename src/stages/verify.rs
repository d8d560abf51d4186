//! Stage `verify`: nominal vs calibrated model on the calibration and verification poses,
//! per pose and summarised (eqs. 9–11).

use super::{Kind, Params, StageCtx, StageError, Tables};
use crate::identification::{DeviationSummary, Measurement, PoseDeviation, evaluate};
use crate::lie::Se3;
use crate::model::Model;
use crate::table;
use nalgebra::Vector3;
use polars::prelude::*;
use std::path::Path;

pub fn kind() -> Kind {
    Kind {
        name: "verify",
        summary: "nominal vs calibrated model on calibration and verification poses",
        params: &[],
        uses: &["calibrated_frames", "verification_poses", "pool", "selection"],
        writes: &["verification", "verification_summary"],
        run,
    }
}

/// The calibrated model: the nominal with its frames replaced by a `calibrated_frames` table.
pub(crate) fn calibrated_model(nominal: &Model, df: &DataFrame, name: &str) -> Result<Model, StageError> {
    let path = Path::new(name);
    let f = |c: &str| table::f64_column(df, c, path);
    let (x, y, z) = (f("tx_m")?, f("ty_m")?, f("tz_m")?);
    let (qw, qx, qy, qz) = (f("qw")?, f("qx")?, f("qy")?, f("qz")?);
    if x.len() != nominal.frames.len() {
        return Err(StageError::Other(format!(
            "{name} has {} frames, the model has {}",
            x.len(),
            nominal.frames.len()
        )));
    }
    let mut m = nominal.clone();
    for k in 0..x.len() {
        m.frames[k] = Se3::from_quat_wxyz([qw[k], qx[k], qy[k], qz[k]], Vector3::new(x[k], y[k], z[k]));
    }
    m.name = format!("{}-calibrated", nominal.name);
    Ok(m)
}

fn run(ctx: &StageCtx, inputs: &Tables, _p: &Params) -> Result<Tables, StageError> {
    let cal = calibrated_model(ctx.model, ctx.input(inputs, 0)?, &ctx.uses[0])?;
    let ver = super::measurements(ctx, ctx.input(inputs, 1)?, &ctx.uses[1])?;
    let sub = super::StageCtx {
        session_dir: ctx.session_dir.clone(),
        session: ctx.session,
        model: ctx.model,
        uses: vec![ctx.uses[2].clone(), ctx.uses[3].clone()],
        writes: vec![],
    };
    let calset = super::calibrate::selected(&sub, inputs)?;
    let mut rows: Vec<(i64, &str, PoseDeviation, PoseDeviation)> = Vec::new();
    let mut summary = Vec::new();
    for (set, poses) in [("calibration", &calset), ("verification", &ver)] {
        let poses: &Vec<Measurement> = poses;
        let nom = evaluate(ctx.model, poses);
        let after = evaluate(&cal, poses);
        for ((p, a), b) in poses.iter().zip(&nom).zip(&after) {
            rows.push((p.pose_id, set, *a, *b));
        }
        for (model, d) in [("nominal", &nom), ("calibrated", &after)] {
            summary.push((set, model, DeviationSummary::from_deviations(d)));
        }
    }
    let per_pose = table::frame_from(vec![
        Column::new("pose_id".into(), rows.iter().map(|r| r.0).collect::<Vec<_>>()),
        Column::new(
            "set".into(),
            rows.iter().map(|r| r.1.to_string()).collect::<Vec<_>>(),
        ),
        Column::new(
            "nominal_err_pos_m".into(),
            rows.iter().map(|r| r.2.pos_m).collect::<Vec<_>>(),
        ),
        Column::new(
            "nominal_err_rot_rad".into(),
            rows.iter().map(|r| r.2.rot_rad).collect::<Vec<_>>(),
        ),
        Column::new(
            "calibrated_err_pos_m".into(),
            rows.iter().map(|r| r.3.pos_m).collect::<Vec<_>>(),
        ),
        Column::new(
            "calibrated_err_rot_rad".into(),
            rows.iter().map(|r| r.3.rot_rad).collect::<Vec<_>>(),
        ),
    ])?;
    let g = |f: fn(&DeviationSummary) -> f64| summary.iter().map(|s| f(&s.2)).collect::<Vec<f64>>();
    let summary_df = table::frame_from(vec![
        Column::new(
            "set".into(),
            summary.iter().map(|s| s.0.to_string()).collect::<Vec<_>>(),
        ),
        Column::new(
            "model".into(),
            summary.iter().map(|s| s.1.to_string()).collect::<Vec<_>>(),
        ),
        Column::new(
            "n_poses".into(),
            summary.iter().map(|s| s.2.n_poses as i64).collect::<Vec<_>>(),
        ),
        Column::new("mean_pos_err_m".into(), g(|s| s.mean_pos_m)),
        Column::new("rms_pos_err_m".into(), g(|s| s.rms_pos_m)),
        Column::new("max_pos_err_m".into(), g(|s| s.max_pos_m)),
        Column::new("mean_rot_err_rad".into(), g(|s| s.mean_rot_rad)),
        Column::new("rms_rot_err_rad".into(), g(|s| s.rms_rot_rad)),
        Column::new("max_rot_err_rad".into(), g(|s| s.max_rot_rad)),
    ])?;
    ctx.outputs(vec![per_pose, summary_df])
}
