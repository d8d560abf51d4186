//! Stage `split`: a seeded split of the measured poses into a candidate pool and held-out
//! verification poses (the paper holds out 60).

use super::{Kind, Params, StageCtx, StageError, Tables};
use polars::prelude::*;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

pub fn kind() -> Kind {
    Kind {
        name: "split",
        summary: "seeded split into candidate pool and verification poses",
        params: &[
            ("verify", "60", "poses held out for verification"),
            ("seed", "1", "seed of the shuffle"),
        ],
        uses: &["measured_poses"],
        writes: &["pool", "verification_poses"],
        run,
    }
}

fn run(ctx: &StageCtx, inputs: &Tables, p: &Params) -> Result<Tables, StageError> {
    let df = ctx.input(inputs, 0)?;
    let n_verify = p.usize("verify", 60)?;
    let n = df.height();
    if n_verify >= n {
        return Err(StageError::Param {
            name: "verify".into(),
            message: format!(
                "{n_verify} verification poses leave none of the {n} measured poses for calibration"
            ),
        });
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(p.u64("seed", 1)?));
    let mut ver: Vec<u32> = order[..n_verify].iter().map(|&i| i as u32).collect();
    let mut pool: Vec<u32> = order[n_verify..].iter().map(|&i| i as u32).collect();
    ver.sort_unstable();
    pool.sort_unstable();
    let take = |rows: Vec<u32>| -> Result<DataFrame, StageError> {
        df.take(&IdxCa::from_vec("idx".into(), rows))
            .map_err(|e| StageError::Other(e.to_string()))
    };
    ctx.outputs(vec![take(pool)?, take(ver)?])
}
