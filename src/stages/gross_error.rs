//! Stage `gross_error`: l = log(T_a T_n⁻¹)^∨ per pose, eq. (5), with its position and
//! orientation magnitudes.

use super::{Kind, Params, StageCtx, StageError, Tables};
use crate::identification::{deviation, gross_error};
use crate::table;
use polars::prelude::*;

pub fn kind() -> Kind {
    Kind {
        name: "gross_error",
        summary: "gross kinematic error l per pose, eq. (5)",
        params: &[],
        uses: &["pool"],
        writes: &["gross_errors"],
        run,
    }
}

fn run(ctx: &StageCtx, inputs: &Tables, _p: &Params) -> Result<Tables, StageError> {
    let m = super::measurements(ctx, ctx.input(inputs, 0)?, &ctx.uses[0])?;
    let mut l: [Vec<f64>; 6] = Default::default();
    let (mut dp, mut dr) = (Vec::new(), Vec::new());
    for x in &m {
        let nominal = ctx.model.fk_unchecked(&x.q).end;
        let g = gross_error(&x.t_meas, &nominal);
        for c in 0..6 {
            l[c].push(g[c]);
        }
        let d = deviation(&x.t_meas, &nominal);
        dp.push(d.pos_m);
        dr.push(d.rot_rad);
    }
    let names = ["l_vx", "l_vy", "l_vz", "l_wx", "l_wy", "l_wz"];
    let mut cols = vec![Column::new(
        "pose_id".into(),
        m.iter().map(|x| x.pose_id).collect::<Vec<_>>(),
    )];
    for (n, v) in names.iter().zip(l) {
        cols.push(Column::new((*n).into(), v));
    }
    cols.push(Column::new("err_pos_m".into(), dp));
    cols.push(Column::new("err_rot_rad".into(), dr));
    ctx.outputs(vec![table::frame_from(cols)?])
}
