//! Stage `poses`: `joints` + `tracker` → `poses` (tracker frame) and `poses_quarantine`
//! (see [`crate::ingest::poses`]). Parameters default to the session's `[poses]` section.

use super::{Kind, Params, StageCtx, StageError, Tables};
use crate::{ingest::poses, table};
use std::path::Path;

pub fn kind() -> Kind {
    Kind {
        name: "poses",
        summary: "dwell windows, tracker clock offset/drift, one averaged pose per dwell",
        params: &[
            (
                "max_speed_rad_s",
                "0.001745",
                "joint speed below which the robot stands still",
            ),
            ("min_dwell_s", "0.5", "shortest dwell"),
            ("max_std_pos_m", "2e-4", "largest position dispersion of a dwell"),
            (
                "max_std_rot_rad",
                "3e-3",
                "largest orientation dispersion of a dwell",
            ),
        ],
        uses: &["joints", "tracker"],
        writes: &["poses", "poses_quarantine"],
        run,
    }
}

fn run(ctx: &StageCtx, inputs: &Tables, p: &Params) -> Result<Tables, StageError> {
    let n = ctx.model.n_joints();
    let j = table::joints_from_df(ctx.input(inputs, 0)?, n, Path::new(&ctx.uses[0]))?;
    let tr = table::tracker_from_df(ctx.input(inputs, 1)?.clone(), Path::new(&ctx.uses[1]))?;
    let d = &ctx.session.poses;
    let params = poses::PosesParams {
        max_speed_rad_s: p.f64("max_speed_rad_s", d.max_speed_rad_s)?,
        min_dwell_s: p.f64("min_dwell_s", d.min_dwell_s)?,
        max_std_pos_m: p.f64("max_std_pos_m", d.max_std_pos_m)?,
        max_std_rot_rad: p.f64("max_std_rot_rad", d.max_std_rot_rad)?,
        ..d.clone()
    };
    let mut q = Vec::new();
    let res = poses::extract_poses(ctx.model, &j, &tr, &params, &ctx.session.tracker.path, &mut q)?;
    tracing::info!(
        "poses: {} dwells, {} poses; tracker clock offset {:.3} ms, drift {:.2} ppm",
        res.n_dwells,
        res.poses.len(),
        res.clock.offset_ns * 1e-6,
        res.clock.drift * 1e6
    );
    ctx.outputs(vec![
        table::poses_table(&res.poses)?,
        table::quarantine_frame(&q)?,
    ])
}
