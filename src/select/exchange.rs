//! Exchange selection: greedy start, exchange on the D-optimal index (cheap exact rank-r
//! updates by the determinant lemma), then exchange on the requested index, from several
//! deterministic starts run in parallel; the best local optimum wins.
//!
//! 1. Start 0 is the greedy forward selection on O1; starts 1, 2, … are random sets drawn
//!    from `seed` (one ChaCha8 stream per start, so a start does not depend on the others
//!    nor on the thread count).
//! 2. From each start, DETMAX on O1 (with the full-swap check), then, for an index other
//!    than O1, DETMAX on that index from the O1 optimum. Both steps are exact (see
//!    [`super::detmax`]): the result is a local optimum of the chosen index, no single
//!    exchange improves it.
//! 3. The best value wins; ties go to the lowest start.

use super::detmax::Detmax;
use super::{GenerationRecord, SelectError, Selection, Selector, check_request, greedy};
use crate::observability::{Index, InfoPool};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::time::Instant;

/// Exchange parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Exchange {
    /// Starts besides the greedy one (random sets).
    pub restarts: usize,
    /// Exchange on O1 first (the D-optimal set is a good start for every index).
    pub o1_first: bool,
    /// Run the full-swap check in the O1 stage too when the index is not O1 (else the O1
    /// stage is Mitchell's add/remove DETMAX only).
    pub o1_full_swap: bool,
}

impl Default for Exchange {
    fn default() -> Self {
        Exchange {
            restarts: 1,
            o1_first: true,
            o1_full_swap: true,
        }
    }
}

/// The stream of start `i` of a seeded run (independent of the other starts).
fn start_rng(seed: u64, i: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(i as u64 + 1);
    rng
}

impl Exchange {
    /// One local search from `start`: (selection, evaluations).
    fn descend(&self, pool: &InfoPool, start: Vec<usize>, index: Index) -> Selection {
        let detmax = Detmax::default();
        if index == Index::O1 || !self.o1_first {
            return detmax.run_from(pool, start, index);
        }
        let first = Detmax {
            full_swap_check: self.o1_full_swap,
            ..Detmax::default()
        };
        let d = first.run_from(pool, start, Index::O1);
        let mut s = detmax.run_from(pool, d.set, index);
        s.evaluations += d.evaluations;
        s
    }
}

impl Selector for Exchange {
    fn name(&self) -> &'static str {
        "exchange"
    }
    fn select(
        &self,
        pool: &InfoPool,
        size: usize,
        index: Index,
        seed: u64,
    ) -> Result<Selection, SelectError> {
        check_request(pool, size)?;
        let t0 = Instant::now();
        let mut starts = vec![greedy::greedy_set(pool, size, Index::O1)];
        let mut evaluations = (size * pool.len()) as u64;
        for i in 0..self.restarts {
            let mut rng = start_rng(seed, i);
            starts.push(rand::seq::index::sample(&mut rng, pool.len(), size).into_vec());
        }
        let results: Vec<Selection> = starts
            .into_par_iter()
            .with_max_len(1)
            .map(|s| self.descend(pool, s, index))
            .collect();
        evaluations += results.iter().map(|r| r.evaluations).sum::<u64>();
        let history: Vec<GenerationRecord> = results
            .iter()
            .enumerate()
            .map(|(i, r)| GenerationRecord {
                generation: i,
                best: r.value,
                mean: r.value,
                worst: r.value,
                evaluations: r.evaluations,
                elapsed_s: t0.elapsed().as_secs_f64(),
            })
            .collect();
        let best = results
            .into_iter()
            .reduce(|a, b| if b.value > a.value { b } else { a })
            .ok_or_else(|| SelectError::InvalidParameter {
                name: "restarts",
                message: "no start to descend from".into(),
            })?;
        let mut history = history;
        // History row i is start i; make the best column the running best.
        let mut run = f64::NEG_INFINITY;
        for h in history.iter_mut() {
            run = run.max(h.best);
            h.best = run;
        }
        Ok(Selection {
            strategy: "exchange",
            index,
            set: best.set,
            value: best.value,
            history,
            evaluations,
        })
    }
}
