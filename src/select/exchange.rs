//! Exchange selection (the default strategy of `select`): greedy starts, exchange on the
//! D-optimal index (cheap exact rank-r updates by the determinant lemma), then exchange on
//! the requested index, from a few deterministic starts run in parallel; the best local
//! optimum wins.
//!
//! 1. Start 0 is the greedy forward selection on O1 (lazy: [`lazy_greedy_o1`]); starts
//!    1, 2, … are the lazy greedy sets of random halves of the pool (`subsample`; one
//!    ChaCha8 stream per start drawn from `seed`, so a start depends neither on the others
//!    nor on the thread count): as good a start as the greedy one, in another basin.
//! 2. From each start, DETMAX on O1 (with the swap check when the index is O1), then, for
//!    another index, DETMAX on that index from the O1 optimum (see [`super::detmax`]).
//! 3. The best value wins; ties go to the lowest start. Its history is the exchange steps
//!    of its last stage.
//!
//! The swap checks try a shortlist of candidates (see [`Detmax::swap_shortlist`]), so the
//! result is not guaranteed to be a local optimum. Candidate scores are batched
//! (`super::batch`). On the paper configuration it reaches the best of the GA, DETMAX and
//! the hybrid within 0.1 % on every index O1–O5 (`poecal bench select`; times there).

use super::batch::{self, Score};
use super::detmax::Detmax;
use super::update::Cholesky;
use super::{SelectError, Selection, Selector};
use crate::observability::{Index, InfoPool, add_assign, row_offset};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::time::Instant;

/// Exchange parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Exchange {
    /// Starts besides the greedy one (see `subsample`); they run in parallel.
    pub restarts: usize,
    /// Small pools get more starts, as cheap as they are: at least `small_pool_work / n`
    /// starts in all for a pool of n candidates, at most [`MAX_STARTS`].
    pub small_pool_work: usize,
    /// Exchange on O1 first (the D-optimal set is a good start for every index).
    pub o1_first: bool,
    /// Run the swap check in the O1 stage also when the index is not O1 (for O1 it always
    /// runs; otherwise the O1 stage is Mitchell's add/remove DETMAX only, a start for the
    /// second stage).
    pub o1_full_swap: bool,
    /// The swap check of both stages tries only this many candidates (see
    /// [`Detmax::swap_shortlist`]; 0 = all).
    pub swap_shortlist: usize,
    /// When > 0, the restarts are lazy greedy sets on a random fraction `subsample` of the
    /// pool (diverse starts close to good optima) instead of random sets.
    pub subsample: f64,
}

impl Default for Exchange {
    fn default() -> Self {
        Exchange {
            restarts: 1,
            small_pool_work: 1000,
            o1_first: true,
            o1_full_swap: false,
            swap_shortlist: 50,
            subsample: 0.5,
        }
    }
}

/// Most starts the small-pool rule gives.
pub const MAX_STARTS: usize = 16;

/// The stream of start `i` of a seeded run (independent of the other starts).
fn start_rng(seed: u64, i: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(i as u64 + 1);
    rng
}

/// Candidates whose gains are refreshed together (in parallel) by the lazy greedy.
const LAZY_BATCH: usize = 32;

/// Greedy forward selection on O1 with lazy evaluations (Minoux's accelerated greedy):
/// the gain of adding c, ln det(M + G_c) − ln det(M) = ln det(I_r + W_cᵀW_c) (determinant
/// lemma, see [`super::update`]), only decreases as M grows (M⁻¹ decreases), so a gain
/// computed at an earlier step bounds the current one from above. Each step refreshes the
/// candidates in decreasing order of their bounds, in batches, until the best refreshed gain
/// is at least every remaining bound. M starts at ε·I as in [`super::greedy`], so the set is
/// the greedy one. Returns (set in the order added, gains evaluated).
pub(crate) fn lazy_greedy_o1(pool: &InfoPool, size: usize) -> (Vec<usize>, u64) {
    let all: Vec<usize> = (0..pool.len()).collect();
    lazy_greedy_o1_among(pool, &all, size)
}

/// [`lazy_greedy_o1`] over the pool rows `rows` only (then filled up from the whole pool).
pub(crate) fn lazy_greedy_o1_among(pool: &InfoPool, rows: &[usize], size: usize) -> (Vec<usize>, u64) {
    let (m, n) = (pool.m, pool.len());
    let mut mean_diag = 0.0;
    for p in 0..n {
        let g = pool.info_of(p);
        mean_diag += (0..m).map(|i| g[row_offset(i) + i]).sum::<f64>() / (m * n) as f64;
    }
    let mut info = pool.new_info();
    for i in 0..m {
        info[row_offset(i) + i] = 1e-9 * mean_diag.max(f64::MIN_POSITIVE);
    }
    let mut bound = vec![f64::INFINITY; n];
    let mut taken = vec![true; n];
    for &r in rows {
        taken[r] = false;
    }
    let mut set = Vec::with_capacity(size);
    let mut evaluations = 0u64;
    while set.len() < size {
        let Some(chol) = Cholesky::new(&info, m) else {
            break;
        };
        let mut order: Vec<usize> = (0..n).filter(|&c| !taken[c]).collect();
        order.sort_by(|&a, &b| bound[b].total_cmp(&bound[a]).then(a.cmp(&b)));
        let mut best: Option<(usize, f64)> = None;
        for batch in order.chunks(LAZY_BATCH) {
            if best.is_some_and(|(_, g)| g >= bound[batch[0]]) {
                break;
            }
            let gains: Vec<f64> = batch::scores(pool, chol.factor(), batch, 1.0, Score::LogDetRatio)
                .into_iter()
                .map(|g| g.unwrap_or(f64::NEG_INFINITY))
                .collect();
            evaluations += batch.len() as u64;
            for (&c, &g) in batch.iter().zip(&gains) {
                bound[c] = g;
                if best.is_none_or(|(bc, bg)| g > bg || (g == bg && c < bc)) {
                    best = Some((c, g));
                }
            }
        }
        let Some((c, _)) = best else { break };
        taken[c] = true;
        set.push(c);
        add_assign(&mut info, pool.info_of(c), 1.0);
    }
    // A pool too degenerate for a Cholesky factor, or too few rows: fill up with the lowest
    // free rows.
    for c in 0..n {
        if set.len() == size {
            break;
        }
        if !set.contains(&c) {
            set.push(c);
        }
    }
    (set, evaluations)
}

impl Exchange {
    /// Start `i` of a seeded run, descended: 0 from the lazy greedy set of the whole pool;
    /// i ≥ 1 from the lazy greedy set of a random `subsample` fraction of the pool (a
    /// start as good as the greedy one, in another basin), or from a random set when
    /// `subsample` is 0.
    fn run_start(&self, pool: &InfoPool, size: usize, index: Index, seed: u64, i: usize) -> Selection {
        let (start, e) = if i == 0 {
            lazy_greedy_o1(pool, size)
        } else {
            let mut rng = start_rng(seed, i - 1);
            if self.subsample > 0.0 {
                let k = ((pool.len() as f64 * self.subsample) as usize).clamp(size, pool.len());
                let rows = rand::seq::index::sample(&mut rng, pool.len(), k).into_vec();
                lazy_greedy_o1_among(pool, &rows, size)
            } else {
                (rand::seq::index::sample(&mut rng, pool.len(), size).into_vec(), 0)
            }
        };
        let mut s = self.descend(pool, start, index);
        s.evaluations += e;
        s
    }

    /// One local search from `start`: (selection, evaluations).
    fn descend(&self, pool: &InfoPool, start: Vec<usize>, index: Index) -> Selection {
        let second = Detmax {
            swap_shortlist: self.swap_shortlist,
            ..Detmax::default()
        };
        if !self.o1_first {
            return second.run_from(pool, start, index);
        }
        let first = Detmax {
            full_swap_check: self.o1_full_swap || index == Index::O1,
            ..second.clone()
        };
        let d = first.run_from(pool, start, Index::O1);
        if index == Index::O1 {
            return d;
        }
        let mut s = second.run_from(pool, d.set, index);
        s.evaluations += d.evaluations;
        s
    }
}

impl Selector for Exchange {
    fn name(&self) -> &'static str {
        "exchange"
    }
    fn choose(
        &self,
        pool: &InfoPool,
        size: usize,
        index: Index,
        seed: u64,
    ) -> Result<Selection, SelectError> {
        let t0 = Instant::now();
        let small = (self.small_pool_work / pool.len().max(1)).min(MAX_STARTS);
        let starts = (self.restarts + 1).max(small);
        let results: Vec<Selection> = (0..starts)
            .collect::<Vec<_>>()
            .into_par_iter()
            .with_max_len(1)
            .map(|i| self.run_start(pool, size, index, seed, i))
            .collect();
        let mut evaluations = 0;
        evaluations += results.iter().map(|r| r.evaluations).sum::<u64>();
        let best = results
            .into_iter()
            .reduce(|a, b| if b.value > a.value { b } else { a })
            .ok_or_else(|| SelectError::InvalidParameter {
                name: "restarts",
                message: "no start to descend from".into(),
            })?;
        // The history is the winning descent's last stage (exchange steps on the index).
        let mut history = best.history;
        if let Some(last) = history.last_mut() {
            last.evaluations = evaluations;
            last.elapsed_s = t0.elapsed().as_secs_f64();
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observability::Workspace;
    use crate::select::greedy::greedy_set;
    use crate::testkit::pool;

    #[test]
    fn lazy_greedy_is_the_greedy_set_with_fewer_evaluations() {
        let p = pool(300, 11);
        let (lazy, evals) = lazy_greedy_o1(&p, 20);
        assert_eq!(lazy, greedy_set(&p, 20, Index::O1));
        assert!(evals < 20 * 300 / 2, "{evals} evaluations");
    }

    #[test]
    fn exchange_is_deterministic_across_threads_and_beats_greedy() {
        let p = pool(200, 12);
        let run = |threads: usize, idx: Index| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| Exchange::default().select(&p, 20, idx, 3).unwrap())
        };
        let mut ws = Workspace::new(p.m);
        for idx in Index::ALL {
            let a = run(1, idx);
            let b = run(3, idx);
            assert_eq!(a.set, b.set);
            assert_eq!(a.value, b.value);
            // The history (but for elapsed_s) too: evaluation counts included.
            assert_eq!(a.evaluations, b.evaluations, "{idx}");
            let evals = |s: &Selection| {
                s.history
                    .iter()
                    .map(|h| (h.best, h.evaluations))
                    .collect::<Vec<_>>()
            };
            assert_eq!(evals(&a), evals(&b), "{idx}");
            assert_eq!(a.value, p.index_of(&a.set, idx, &mut ws));
            let g = crate::select::greedy::Greedy.select(&p, 20, idx, 3).unwrap();
            assert!(
                a.value >= g.value,
                "{idx}: exchange {} < greedy {}",
                a.value,
                g.value
            );
        }
    }
}
