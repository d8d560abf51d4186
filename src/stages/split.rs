//! Stage `split`: a seeded split of the measured poses into a candidate pool and held-out
//! verification poses (the paper holds out 60).

use super::params::Check;
use super::{Outputs, Port, StageCtx, StageError, StageKind};
use polars::prelude::*;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

crate::stage_params! {
    /// Parameters of stage `split`.
    pub struct SplitParams, cli = SplitFlags {
        verify: usize = 60 => "poses held out for verification",
        seed: u64 = 1 => "seed of the shuffle",
    }
}

impl Check for SplitParams {}

/// Stage kind `split`.
pub struct Split;

impl StageKind for Split {
    type Params = SplitParams;
    const NAME: &'static str = "split";
    const SUMMARY: &'static str = "seeded split into candidate pool and verification poses";
    const INPUTS: &'static [Port] = &[Port::one("poses", "measured_poses")];
    const OUTPUTS: &'static [Port] = &[
        Port::one("pool", "measured_poses"),
        Port::one("verification_poses", "measured_poses"),
    ];

    fn run(ctx: &StageCtx, p: &SplitParams) -> Result<Outputs, StageError> {
        let input = ctx.input("poses")?;
        let n = input.df.height();
        if p.verify >= n {
            return Err(super::params::ParamError::new(
                "verify",
                format!(
                    "{} verification poses leave none of the {n} measured poses for calibration",
                    p.verify
                ),
            )
            .into());
        }
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(p.seed));
        let mut ver: Vec<u32> = order[..p.verify].iter().map(|&i| i as u32).collect();
        let mut pool: Vec<u32> = order[p.verify..].iter().map(|&i| i as u32).collect();
        ver.sort_unstable();
        pool.sort_unstable();
        let take = |rows: Vec<u32>| -> Result<DataFrame, StageError> {
            input
                .df
                .take(&IdxCa::from_vec("idx".into(), rows))
                .map_err(|e| StageError::Data {
                    table: input.name.clone(),
                    message: e.to_string(),
                })
        };
        Ok(Outputs::new()
            .table("pool", take(pool)?)
            .table("verification_poses", take(ver)?))
    }
}
