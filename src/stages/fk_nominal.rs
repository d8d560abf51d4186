//! Stage `fk_nominal`: nominal end pose and every link frame per pose (eq. 1); for a model
//! with joint compliances, at q − c ⊙ τ_g(q) ([`crate::model::compliance`]).

use super::params::Check;
use super::{Outputs, Port, StageCtx, StageError, StageKind};
use crate::table::codec::{self, JointPoses};

crate::stage_params! {
    /// Parameters of stage `fk_nominal` (none).
    pub struct FkNominalParams {}
}

impl Check for FkNominalParams {}

/// Stage kind `fk_nominal`.
pub struct FkNominal;

impl StageKind for FkNominal {
    type Params = FkNominalParams;
    const NAME: &'static str = "fk_nominal";
    const SUMMARY: &'static str = "nominal forward kinematics: end pose and every link frame per pose";
    const INPUTS: &'static [Port] = &[Port::one("poses", "joint_poses")];
    const OUTPUTS: &'static [Port] = &[Port::one("fk", "fk_poses"), Port::one("frames", "frames")];

    fn run(ctx: &StageCtx, _p: &FkNominalParams) -> Result<Outputs, StageError> {
        let input = ctx.input("poses")?;
        let JointPoses { ids, qs } = JointPoses::decode(&input.df, ctx.model.n_joints(), input.path())?;
        // A compliant model (a calibrated one given as the model) is loaded by its gravity torques.
        let fks: Vec<_> = qs.iter().map(|q| ctx.model.fk_loaded(q, None)).collect();
        let ends: Vec<_> = fks.iter().map(|f| f.end).collect();
        let frames: Vec<Vec<_>> = fks.into_iter().map(|f| f.frames).collect();
        Ok(Outputs::new()
            .table("fk", codec::encode_poses(&ids, &qs, &ends)?)
            .table("frames", codec::encode_link_frames(&ids, &frames)?))
    }
}
