//! Stage `head`: the first rows of a pose table (an example of how little a kind needs).

use super::params::Check;
use super::{Outputs, Port, StageCtx, StageError, StageKind};

crate::stage_params! {
    /// Parameters of stage `head`.
    pub struct HeadParams {
        rows: usize = 10 => "rows to keep",
    }
}

impl Check for HeadParams {}

/// Stage kind `head`.
pub struct Head;

impl StageKind for Head {
    type Params = HeadParams;
    const NAME: &'static str = "head";
    const SUMMARY: &'static str = "the first rows of a pose table";
    const INPUTS: &'static [Port] = &[Port::one("poses", "measured_poses")];
    const OUTPUTS: &'static [Port] = &[Port::one("head", "measured_poses")];

    fn run(ctx: &StageCtx, p: &HeadParams) -> Result<Outputs, StageError> {
        Ok(Outputs::new().table("head", ctx.input("poses")?.df.head(Some(p.rows))))
    }
}
