//! Stage `fk_nominal`: nominal end pose and every link frame per pose (eq. 1).

use super::{Kind, Params, StageCtx, StageError, Tables};
use crate::table;
use polars::prelude::*;

pub fn kind() -> Kind {
    Kind {
        name: "fk_nominal",
        summary: "nominal forward kinematics: end pose and every link frame per pose",
        params: &[],
        uses: &["pool"],
        writes: &["fk_nominal", "frames"],
        run,
    }
}

fn run(ctx: &StageCtx, inputs: &Tables, _p: &Params) -> Result<Tables, StageError> {
    let df = ctx.input(inputs, 0)?;
    let m = super::measurements(ctx, df, &ctx.uses[0])?;
    let ids: Vec<i64> = m.iter().map(|x| x.pose_id).collect();
    let qs: Vec<Vec<f64>> = m.iter().map(|x| x.q.clone()).collect();
    let fks: Vec<_> = qs.iter().map(|q| ctx.model.fk_unchecked(q)).collect();
    let ends: Vec<_> = fks.iter().map(|f| f.end).collect();
    let mut pid = Vec::new();
    let mut frame = Vec::new();
    let mut vals: [Vec<f64>; 7] = Default::default();
    for (id, f) in ids.iter().zip(&fks) {
        for (k, t) in f.frames.iter().enumerate() {
            pid.push(*id);
            frame.push(k as i64 + 1);
            let q = t.quat_wxyz();
            for (c, v) in [t.trans.x, t.trans.y, t.trans.z, q[0], q[1], q[2], q[3]]
                .into_iter()
                .enumerate()
            {
                vals[c].push(v);
            }
        }
    }
    let names = ["x_m", "y_m", "z_m", "qw", "qx", "qy", "qz"];
    let mut cols = vec![
        Column::new("pose_id".into(), pid),
        Column::new("frame".into(), frame),
    ];
    for (n, v) in names.iter().zip(vals) {
        cols.push(Column::new((*n).into(), v));
    }
    ctx.outputs(vec![
        table::poses_frame(&ids, &qs, &ends)?,
        table::frame_from(cols)?,
    ])
}
