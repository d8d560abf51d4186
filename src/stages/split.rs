//! Stage `split`: a seeded split of the measured poses into a candidate pool and held-out
//! verification poses (the paper holds out 60), or the last poses held out (`last`); for points (`measured_points`), of the
//! distinct poses, each with all its rows. One port per role (family
//! [`MEASUREMENTS`](super::MEASUREMENTS)): the input's schema says poses or points, and both
//! outputs are of the input's member.

use super::params::Check;
use super::{Arity, Input, MEASUREMENTS, Outputs, Port, Renamed, StageCtx, StageError, StageKind};
use polars::prelude::*;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeSet;

crate::stage_params! {
    /// Parameters of stage `split`.
    pub struct SplitParams {
        verify: usize = 60 => "poses held out for verification, at most max_fraction of the measured poses",
        max_fraction: f64 = 0.5 => "the largest fraction of the measured poses held out (not with last): a small session keeps the rest for calibration (23 poses, verify = 60: 11 held out, 12 calibrate)",
        seed: u64 = 1 => "seed of the shuffle",
        last: bool = false => "hold out the last `verify` poses (time order) instead of a seeded random choice: a session that visits a plan and then verification poses",
    }
}

impl Check for SplitParams {
    fn check(&self) -> Result<(), super::params::ParamError> {
        if !(self.max_fraction > 0.0 && self.max_fraction < 1.0) {
            return Err(super::params::ParamError::new(
                "max_fraction",
                format!("must be between 0 and 1 (exclusive), got {}", self.max_fraction),
            ));
        }
        Ok(())
    }
}

impl SplitParams {
    /// Poses held out of `n`: `verify`, at most ⌊max_fraction · n⌋ (with `last`, exactly
    /// `verify`: the session was recorded with its verification poses at the end).
    pub fn held_out(&self, n: usize) -> usize {
        if self.last {
            return self.verify;
        }
        self.verify.min((self.max_fraction * n as f64).floor() as usize)
    }
}

/// Stage kind `split`.
pub struct Split;

/// The rows `rows` of the input table, in that order.
fn take_rows(input: &Input, rows: Vec<u32>) -> Result<DataFrame, StageError> {
    input
        .df
        .take(&IdxCa::from_vec("idx".into(), rows))
        .map_err(|e| StageError::Data {
            table: input.name.clone(),
            message: e.to_string(),
        })
}

/// The `n` poses in the order they are held out: the first `verify` go to verification
/// (the last poses with `last`, else a seeded shuffle).
fn held_out_first(n: usize, p: &SplitParams) -> Result<Vec<usize>, StageError> {
    if p.held_out(n) >= n {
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
    if p.last {
        order.reverse();
    } else {
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(p.seed));
    }
    Ok(order)
}

/// A note when `max_fraction` held out fewer than `verify` poses.
fn capped_note(out: Outputs, n: usize, p: &SplitParams) -> Outputs {
    let k = p.held_out(n);
    if k == p.verify {
        return out;
    }
    out.note(format!(
        "split: {k} of {n} poses held out for verification (verify = {} is more than max_fraction = {} of them); {} left for calibration",
        p.verify,
        p.max_fraction,
        n - k
    ))
}

/// Points: the distinct poses (in table order) are shuffled and split; every row of a pose
/// goes with it.
fn split_points(input: &Input, p: &SplitParams) -> Result<Outputs, StageError> {
    let ids = crate::table::codec::decode_pose_ids(&input.df, input.path())?;
    let mut distinct: Vec<i64> = Vec::new();
    let mut seen = BTreeSet::new();
    for id in &ids {
        if seen.insert(*id) {
            distinct.push(*id);
        }
    }
    let n = distinct.len();
    let order = held_out_first(n, p)?;
    let ver: BTreeSet<i64> = order[..p.held_out(n)].iter().map(|&i| distinct[i]).collect();
    let (mut vrows, mut prows) = (Vec::new(), Vec::new());
    for (r, id) in ids.iter().enumerate() {
        if ver.contains(id) {
            vrows.push(r as u32)
        } else {
            prows.push(r as u32)
        }
    }
    let take = |rows| take_rows(input, rows);
    Ok(capped_note(Outputs::new(), n, p)
        .table_as("pool", "measured_points", take(prows)?)
        .table_as("verification", "measured_points", take(vrows)?))
}

impl StageKind for Split {
    type Params = SplitParams;
    const NAME: &'static str = "split";
    const SUMMARY: &'static str = "seeded split into candidate pool and verification poses";
    const INPUTS: &'static [Port] = &[Port::of("measurements", Arity::One, &MEASUREMENTS)];
    const OUTPUTS: &'static [Port] = &[
        Port::of("pool", Arity::One, &MEASUREMENTS),
        Port::of("verification", Arity::One, &MEASUREMENTS),
    ];
    const RENAMED_INPUTS: &'static [Renamed] = &[("poses", "measurements"), ("points", "measurements")];
    const RENAMED_OUTPUTS: &'static [Renamed] = &[
        ("verification_poses", "verification"),
        ("pool_points", "pool"),
        ("verification_points", "verification"),
    ];

    fn run(ctx: &StageCtx, p: &SplitParams) -> Result<Outputs, StageError> {
        let input = ctx.input("measurements")?;
        if super::measured::holds(input)? == super::measured::Holds::Points {
            return split_points(input, p);
        }
        let n = input.df.height();
        let order = held_out_first(n, p)?;
        let k = p.held_out(n);
        let mut ver: Vec<u32> = order[..k].iter().map(|&i| i as u32).collect();
        let mut pool: Vec<u32> = order[k..].iter().map(|&i| i as u32).collect();
        ver.sort_unstable();
        pool.sort_unstable();
        let take = |rows| take_rows(input, rows);
        Ok(capped_note(Outputs::new(), n, p)
            .table_as("pool", "measured_poses", take(pool)?)
            .table_as("verification", "measured_poses", take(ver)?))
    }
}
