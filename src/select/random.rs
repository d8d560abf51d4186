//! Random pose sets: the paper's baseline. [`RandomSet`] returns one seeded random set;
//! [`random_stats`] gives the mean and spread of an index over many random sets.

use super::{GenerationRecord, SelectError, Selection, Selector};
use crate::observability::{Index, InfoPool, Workspace};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// One uniformly random set of distinct poses drawn from the seed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RandomSet;

impl Selector for RandomSet {
    fn name(&self) -> &'static str {
        "random"
    }
    fn choose(
        &self,
        pool: &InfoPool,
        size: usize,
        index: Index,
        seed: u64,
    ) -> Result<Selection, SelectError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut set = rand::seq::index::sample(&mut rng, pool.len(), size).into_vec();
        set.sort_unstable();
        let mut ws = Workspace::new(pool.m);
        let value = pool.index_of(&set, index, &mut ws);
        Ok(Selection {
            strategy: "random",
            index,
            set,
            value,
            history: vec![GenerationRecord {
                generation: 0,
                best: value,
                mean: value,
                worst: value,
                evaluations: 1,
                elapsed_s: 0.0,
            }],
            evaluations: 1,
        })
    }
}

/// (mean, standard deviation, min, max) of `index` over `n_sets` random sets of `size`.
pub fn random_stats(
    pool: &InfoPool,
    size: usize,
    index: Index,
    n_sets: usize,
    seed: u64,
) -> (f64, f64, f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let sets: Vec<Vec<usize>> = (0..n_sets)
        .map(|_| rand::seq::index::sample(&mut rng, pool.len(), size).into_vec())
        .collect();
    let values: Vec<f64> = sets
        .par_iter()
        .map_init(|| Workspace::new(pool.m), |ws, s| pool.index_of(s, index, ws))
        .collect();
    let n = values.len().max(1) as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0).max(1.0);
    let min = values.iter().cloned().fold(f64::INFINITY, f64::min);
    let max = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    (mean, var.sqrt(), min, max)
}
