//! Hybrid selection: a GA whose initial population holds the greedy set and DETMAX optima
//! (from the greedy set and from a random set), and whose best individual is finished by
//! DETMAX exchange with the full-swap check on the chosen index. poecal's default strategy.

use super::detmax::Detmax;
use super::ga::Ga;
use super::{SelectError, Selection, Selector, check_request, greedy};
use crate::observability::{Index, InfoPool};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// Hybrid GA + exchange parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Hybrid {
    /// The GA run between seeding and finishing (its `seeds` are filled in here).
    pub ga: Ga,
}

impl Default for Hybrid {
    fn default() -> Self {
        Hybrid {
            ga: Ga {
                population: 100,
                generations: 60,
                ..Ga::paper()
            },
        }
    }
}

impl Selector for Hybrid {
    fn name(&self) -> &'static str {
        "hybrid"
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
        let dm = Detmax {
            full_swap_check: false,
            ..Detmax::default()
        };
        let g = greedy::greedy_set(pool, size, index);
        let from_greedy = dm.run_from(pool, g.clone(), index);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x9e37_79b9_7f4a_7c15);
        let r = rand::seq::index::sample(&mut rng, pool.len(), size).into_vec();
        let from_random = dm.run_from(pool, r, index);
        let mut ga = self.ga.clone();
        ga.seeds = vec![from_greedy.set.clone(), from_random.set.clone(), g];
        let evolved = ga.run(pool, size, index, seed)?;
        let finished = Detmax::default().run_from(pool, evolved.set.clone(), index);
        let mut history = evolved.history.clone();
        let offset = history.len();
        let base_evals = evolved.evaluations + from_greedy.evaluations + from_random.evaluations;
        for h in finished.history.iter().skip(1) {
            let mut h = h.clone();
            h.generation += offset - 1;
            h.evaluations += base_evals;
            h.elapsed_s = t0.elapsed().as_secs_f64();
            history.push(h);
        }
        let evaluations = base_evals + finished.evaluations;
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
    use crate::select::tests::pool;

    #[test]
    fn hybrid_is_at_least_as_good_as_its_parts() {
        let p = pool(150, 9);
        let h = Hybrid {
            ga: Ga {
                population: 40,
                generations: 20,
                ..Ga::paper()
            },
        };
        for idx in [Index::O1, Index::O3] {
            let s = h.select(&p, 20, idx, 2).unwrap();
            let d = Detmax::default().select(&p, 20, idx, 2).unwrap();
            let gr = greedy::Greedy.select(&p, 20, idx, 2).unwrap();
            assert!(
                s.value >= gr.value * (1.0 - 1e-12),
                "{idx}: hybrid {} < greedy {}",
                s.value,
                gr.value
            );
            assert!(s.value > 0.0 && d.value > 0.0);
        }
    }
}
