//! Stage `gross_error`: l = log(T_a T_n⁻¹)^∨ per pose, eq. (5), with its position and
//! orientation magnitudes.

use super::params::Check;
use super::{Outputs, Port, StageCtx, StageError, StageKind};
use crate::identification::{deviation, gross_error};
use crate::table::codec::{self, GrossErrorRow};

crate::stage_params! {
    /// Parameters of stage `gross_error` (none).
    pub struct GrossErrorParams {}
}

impl Check for GrossErrorParams {}

/// Stage kind `gross_error`.
pub struct GrossError;

impl StageKind for GrossError {
    type Params = GrossErrorParams;
    const NAME: &'static str = "gross_error";
    const SUMMARY: &'static str = "gross kinematic error l per pose, eq. (5)";
    const INPUTS: &'static [Port] = &[Port::one("poses", "measured_poses")];
    const OUTPUTS: &'static [Port] = &[Port::one("gross_errors", "gross_errors")];

    fn run(ctx: &StageCtx, _p: &GrossErrorParams) -> Result<Outputs, StageError> {
        let input = ctx.input("poses")?;
        let m = codec::decode_measurements(&input.df, ctx.model.n_joints(), input.path())?;
        let rows: Vec<GrossErrorRow> = m
            .iter()
            .map(|x| {
                let nominal = ctx.model.fk_unchecked(&x.q).end;
                let d = deviation(&x.t_meas, &nominal);
                GrossErrorRow {
                    pose_id: x.pose_id,
                    l: gross_error(&x.t_meas, &nominal),
                    err_pos_m: d.pos_m,
                    err_rot_rad: d.rot_rad,
                }
            })
            .collect();
        Ok(Outputs::new().table("gross_errors", codec::encode_gross_errors(&rows)?))
    }
}
