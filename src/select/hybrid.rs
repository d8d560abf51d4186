//! Hybrid selection: a short GA explores the pool, then exchange finishes its best
//! individuals.
//!
//! 1. For O1 (cheap rank-r updates) the initial population also holds the greedy set.
//! 2. A GA with a smaller budget than the paper's (population 100, 60 generations) runs.
//! 3. DETMAX with the full-swap check starts from the best `finishers` distinct individuals
//!    of the final population; the best local optimum wins.
//!
//! Every exchange step is exact (see [`super::detmax`]), so the result is a local optimum
//! of the chosen index: no single exchange improves it.

use super::detmax::Detmax;
use super::ga::Ga;
use super::{SelectError, Selection, Selector, greedy};
use crate::observability::{Index, InfoPool};
use std::time::Instant;

/// Hybrid GA + exchange parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Hybrid {
    /// The GA run before the exchange (its `seeds` are filled in here).
    pub ga: Ga,
    /// How many of the GA's best distinct individuals are finished by exchange.
    pub finishers: usize,
}

impl Default for Hybrid {
    fn default() -> Self {
        Hybrid {
            ga: Ga {
                population: 100,
                generations: 60,
                ..Ga::paper()
            },
            finishers: 2,
        }
    }
}

impl Selector for Hybrid {
    fn name(&self) -> &'static str {
        "hybrid"
    }
    fn choose(
        &self,
        pool: &InfoPool,
        size: usize,
        index: Index,
        seed: u64,
    ) -> Result<Selection, SelectError> {
        let t0 = Instant::now();
        let mut ga = self.ga.clone();
        let mut evaluations = 0;
        if index == Index::O1 {
            ga.seeds = vec![greedy::greedy_set(pool, size, index)];
            evaluations += (size * pool.len()) as u64;
        }
        let (evolved, finalists) = ga.run_with_finalists(pool, size, index, seed, self.finishers.max(1))?;
        evaluations += evolved.evaluations;
        let mut history = evolved.history.clone();
        let mut best: Option<Selection> = None;
        for start in finalists {
            let s = Detmax::default().run_from(pool, start, index);
            evaluations += s.evaluations;
            if best.as_ref().is_none_or(|b| s.value > b.value) {
                best = Some(s);
            }
        }
        let finished = best.ok_or_else(|| SelectError::InvalidParameter {
            name: "finishers",
            message: "no GA individual to finish".into(),
        })?;
        let offset = history.len() - 1;
        for h in finished.history.iter().skip(1) {
            let mut h = h.clone();
            h.generation += offset;
            h.evaluations = evaluations;
            h.elapsed_s = t0.elapsed().as_secs_f64();
            history.push(h);
        }
        // The exchange never lowers the value, so the history's best is non-decreasing.
        Ok(Selection {
            strategy: "hybrid",
            index,
            set: finished.set,
            value: finished.value,
            history,
            evaluations,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observability::Workspace;
    use crate::testkit::pool;

    #[test]
    fn hybrid_is_a_local_optimum_at_least_as_good_as_the_ga() {
        let p = pool(80, 9);
        let h = Hybrid {
            ga: Ga {
                population: 40,
                generations: 20,
                ..Ga::paper()
            },
            finishers: 2,
        };
        for idx in [Index::O1, Index::O3] {
            let s = h.select(&p, 20, idx, 2).unwrap();
            let g = h.ga.run(&p, 20, idx, 2).unwrap();
            assert!(
                s.value >= g.value,
                "{idx}: hybrid {} < its GA {}",
                s.value,
                g.value
            );
            let mut ws = Workspace::new(p.m);
            for i in 0..20 {
                for c in (0..p.len()).filter(|c| !s.set.contains(c)) {
                    let mut t = s.set.clone();
                    t[i] = c;
                    assert!(p.index_of(&t, idx, &mut ws) <= s.value * (1.0 + 1e-9));
                }
            }
        }
    }
}
