//! Stage `verify`: nominal vs calibrated model on the calibration and verification poses,
//! per pose and summarised (eqs. 9–11).

use super::calibrate::selected;
use super::params::Check;
use super::{Outputs, Port, StageCtx, StageError, StageKind};
use crate::identification::{DeviationSummary, evaluate};
use crate::table::codec::{self, VerificationRow, VerificationSummary};

crate::stage_params! {
    /// Parameters of stage `verify` (none).
    pub struct VerifyParams, cli = VerifyFlags {}
}

impl Check for VerifyParams {}

/// Stage kind `verify`.
pub struct Verify;

impl StageKind for Verify {
    type Params = VerifyParams;
    const NAME: &'static str = "verify";
    const SUMMARY: &'static str = "nominal vs calibrated model on calibration and verification poses";
    const INPUTS: &'static [Port] = &[
        Port::one("calibrated_frames", "calibrated_frames"),
        Port::one("verification_poses", "measured_poses"),
        Port::one("pool", "measured_poses"),
        Port::optional("selection", "selection"),
    ];
    const OUTPUTS: &'static [Port] = &[
        Port::one("verification", "verification"),
        Port::one("verification_summary", "verification_summary"),
    ];

    fn run(ctx: &StageCtx, _p: &VerifyParams) -> Result<Outputs, StageError> {
        let f = ctx.input("calibrated_frames")?;
        let cal = codec::decode_calibrated_frames(ctx.model, &f.df, f.path())?;
        let v = ctx.input("verification_poses")?;
        let ver = codec::decode_measurements(&v.df, ctx.model.n_joints(), v.path())?;
        let calset = selected(ctx, "pool", "selection")?;
        let mut rows = Vec::new();
        let mut summary = VerificationSummary::default();
        for (set, poses) in [("calibration", &calset), ("verification", &ver)] {
            let nom = evaluate(ctx.model, poses);
            let after = evaluate(&cal, poses);
            for ((p, a), b) in poses.iter().zip(&nom).zip(&after) {
                rows.push(VerificationRow {
                    pose_id: p.pose_id,
                    set: set.to_string(),
                    nominal: *a,
                    calibrated: *b,
                });
            }
            for (model, d) in [("nominal", &nom), ("calibrated", &after)] {
                summary.rows.push((
                    set.to_string(),
                    model.to_string(),
                    DeviationSummary::from_deviations(d),
                ));
            }
        }
        Ok(Outputs::new()
            .table("verification", codec::encode_verification(&rows)?)
            .table("verification_summary", summary.encode()?))
    }
}
