//! Stage `calibrate`: iterative least squares (eqs. 7–8) on the selected poses.

use super::{Kind, Params, StageCtx, StageError, Tables};
use crate::identification::{self, CalibOptions};
use crate::table;
use polars::prelude::*;
use std::path::Path;

pub fn kind() -> Kind {
    Kind {
        name: "calibrate",
        summary: "iterative local POE calibration on the selected poses",
        params: &[
            ("max_iterations", "10", "least-squares iterations at most"),
            (
                "tolerance",
                "1e-9",
                "stop when the mean pose errors change less (m, rad)",
            ),
            ("weight_position", "1", "row weight of the translational rows"),
            ("weight_orientation", "1", "row weight of the rotational rows"),
        ],
        uses: &["pool", "selection"],
        writes: &["calibration_iterations", "calibrated_frames", "parameters"],
        run,
    }
}

/// The measurements of `pool` whose pose_id is in `selection`.
pub(crate) fn selected(
    ctx: &StageCtx,
    inputs: &Tables,
) -> Result<Vec<identification::Measurement>, StageError> {
    let pool = super::measurements(ctx, ctx.input(inputs, 0)?, &ctx.uses[0])?;
    let sel = ctx.input(inputs, 1)?;
    let ids = table::i64_column(sel, "pose_id", Path::new(&ctx.uses[1]))?;
    let set: std::collections::BTreeSet<i64> = ids.into_iter().collect();
    Ok(pool.into_iter().filter(|m| set.contains(&m.pose_id)).collect())
}

fn run(ctx: &StageCtx, inputs: &Tables, p: &Params) -> Result<Tables, StageError> {
    let poses = selected(ctx, inputs)?;
    let opts = CalibOptions {
        max_iterations: p.usize("max_iterations", 10)?,
        tolerance: p.f64("tolerance", 1e-9)?,
        weight_position: p.f64("weight_position", 1.0)?,
        weight_orientation: p.f64("weight_orientation", 1.0)?,
        ..CalibOptions::default()
    };
    let cal = identification::calibrate(ctx.model, &poses, &opts)?;
    let last = cal.iterations.last().map(|r| r.summary).unwrap_or_default();
    tracing::info!(
        "calibrate: {} poses, {} iterations, ΔP {:.4} mm, ΔR {:.6} rad on the calibration poses",
        poses.len(),
        cal.iterations.len() - 1,
        last.mean_pos_m * 1e3,
        last.mean_rot_rad
    );
    let f = &cal.model.frames;
    let q: Vec<[f64; 4]> = f.iter().map(|t| t.quat_wxyz()).collect();
    let frames = table::frame_from(vec![
        Column::new("frame".into(), (1..=f.len() as i64).collect::<Vec<_>>()),
        Column::new("name".into(), cal.model.frame_names.clone()),
        Column::new("tx_m".into(), f.iter().map(|t| t.trans.x).collect::<Vec<_>>()),
        Column::new("ty_m".into(), f.iter().map(|t| t.trans.y).collect::<Vec<_>>()),
        Column::new("tz_m".into(), f.iter().map(|t| t.trans.z).collect::<Vec<_>>()),
        Column::new("qw".into(), q.iter().map(|x| x[0]).collect::<Vec<_>>()),
        Column::new("qx".into(), q.iter().map(|x| x[1]).collect::<Vec<_>>()),
        Column::new("qy".into(), q.iter().map(|x| x[2]).collect::<Vec<_>>()),
        Column::new("qz".into(), q.iter().map(|x| x[3]).collect::<Vec<_>>()),
    ])?;
    ctx.outputs(vec![
        table::iterations_frame(&cal.iterations)?,
        frames,
        table::parameters_frame(&cal.parameters)?,
    ])
}
