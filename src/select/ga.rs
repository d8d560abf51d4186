//! The paper's genetic algorithm (Experiment 3, Fig. 1 and Fig. 6).
//!
//! An individual is a set of L distinct pool rows. Each generation the population is ranked
//! by fitness (the chosen index); the fittest `(1 − offspring_fraction)` survive and the
//! rest are replaced by offspring: one-point crossover of two surviving parents (exchange
//! of pose subsets, Fig. 1) with duplicates repaired, then with probability
//! `mutation_rate` a mutation swapping one pose for a pool pose not in the set.
//! Survivors keep their fitness, so the best-so-far never decreases. Offspring are drawn on
//! one thread and evaluated in parallel (pure), so results do not depend on thread count.
//! A set that was evaluated before (a child identical to an earlier individual, common once
//! the population converges) takes its fitness from a cache instead of a new evaluation.

use super::{GenerationRecord, SelectError, Selection, Selector, Stamp, check_request};
use crate::observability::{Index, InfoPool, Workspace};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::collections::HashMap;
use std::time::Instant;

/// GA parameters; [`Ga::paper`] gives the paper's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Ga {
    pub population: usize,
    pub generations: usize,
    /// Fraction of the population replaced by offspring each generation.
    pub offspring_fraction: f64,
    /// Probability that an offspring is mutated.
    pub mutation_rate: f64,
    /// Individuals placed in the initial population before the random ones (pool rows).
    pub seeds: Vec<Vec<usize>>,
}

impl Ga {
    /// Population 200, 200 generations, 70 % offspring, 15 % mutation (the paper).
    pub fn paper() -> Self {
        Ga {
            population: 200,
            generations: 200,
            offspring_fraction: 0.7,
            mutation_rate: 0.15,
            seeds: Vec::new(),
        }
    }

    /// Checks the settings (the error names the offending one).
    pub fn validate(&self) -> Result<(), SelectError> {
        let bad = |name, message| Err(SelectError::InvalidParameter { name, message });
        if self.population < 2 {
            return bad("population", format!("{} must be at least 2", self.population));
        }
        if !(self.offspring_fraction > 0.0 && self.offspring_fraction < 1.0) {
            return bad(
                "offspring",
                format!("{} must be in (0, 1)", self.offspring_fraction),
            );
        }
        if !(0.0..=1.0).contains(&self.mutation_rate) {
            return bad("mutation", format!("{} must be in [0, 1]", self.mutation_rate));
        }
        Ok(())
    }
}

#[derive(Clone, Debug)]
struct Individual {
    genes: Vec<usize>,
    fitness: f64,
}

/// Fitness of every individual: sets seen before come from `cache`; the distinct new ones
/// are evaluated in parallel. Returns the number of index evaluations done.
fn evaluate(
    pool: &InfoPool,
    index: Index,
    inds: &mut [Individual],
    cache: &mut HashMap<Vec<usize>, f64>,
) -> u64 {
    let mut todo: Vec<Vec<usize>> = Vec::new();
    let mut pending: HashMap<&[usize], usize> = HashMap::new();
    for ind in inds.iter() {
        if !cache.contains_key(&ind.genes) && !pending.contains_key(ind.genes.as_slice()) {
            pending.insert(&ind.genes, todo.len());
            todo.push(ind.genes.clone());
        }
    }
    let values: Vec<f64> = todo
        .par_iter()
        .with_min_len(4)
        .map_init(|| Workspace::new(pool.m), |ws, g| pool.index_of(g, index, ws))
        .collect();
    let n = todo.len() as u64;
    for (g, v) in todo.into_iter().zip(values) {
        cache.insert(g, v);
    }
    for ind in inds.iter_mut() {
        ind.fitness = cache[&ind.genes];
    }
    n
}

/// Ranks best first; ties broken by the (sorted) gene list, so the order is total.
fn rank(pop: &mut [Individual]) {
    pop.sort_by(|a, b| {
        b.fitness
            .total_cmp(&a.fitness)
            .then_with(|| a.genes.cmp(&b.genes))
    });
}

fn record(pop: &[Individual], generation: usize, evaluations: u64, start: Instant) -> GenerationRecord {
    let n = pop.len() as f64;
    GenerationRecord {
        generation,
        best: pop[0].fitness,
        mean: pop.iter().map(|i| i.fitness).sum::<f64>() / n,
        worst: pop[pop.len() - 1].fitness,
        evaluations,
        elapsed_s: start.elapsed().as_secs_f64(),
    }
}

/// A random pose of the pool not in `stamp`.
fn fresh_pose(rng: &mut ChaCha8Rng, pool_len: usize, stamp: &Stamp) -> usize {
    loop {
        let p = rng.random_range(0..pool_len);
        if !stamp.contains(p) {
            return p;
        }
    }
}

/// One-point crossover with repair: child = a[..cut] followed by b[cut..]; a pose of b
/// already present is replaced by the next unused pose of b[..cut], then of a[cut..],
/// and only then by a random pool pose.
fn crossover(
    rng: &mut ChaCha8Rng,
    a: &[usize],
    b: &[usize],
    pool_len: usize,
    stamp: &mut Stamp,
) -> Vec<usize> {
    let l = a.len();
    let cut = if l > 1 { rng.random_range(1..l) } else { 0 };
    stamp.clear();
    let mut child = Vec::with_capacity(l);
    for &p in &a[..cut] {
        child.push(p);
        stamp.insert(p);
    }
    let mut spare = b[..cut].iter().chain(a[cut..].iter());
    for &p in &b[cut..] {
        let p = if stamp.contains(p) {
            match spare.by_ref().find(|&&s| !stamp.contains(s)) {
                Some(&s) => s,
                None => fresh_pose(rng, pool_len, stamp),
            }
        } else {
            p
        };
        child.push(p);
        stamp.insert(p);
    }
    child
}

impl Ga {
    /// Runs the GA.
    pub fn run(
        &self,
        pool: &InfoPool,
        size: usize,
        index: Index,
        seed: u64,
    ) -> Result<Selection, SelectError> {
        Ok(self.run_with_finalists(pool, size, index, seed, 0)?.0)
    }

    /// Runs the GA and also returns the best `k` distinct sets of the final population.
    pub fn run_with_finalists(
        &self,
        pool: &InfoPool,
        size: usize,
        index: Index,
        seed: u64,
        k: usize,
    ) -> Result<(Selection, Vec<Vec<usize>>), SelectError> {
        check_request(pool, size)?;
        self.validate()?;
        let start = Instant::now();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut stamp = Stamp::new(pool.len());
        let mut pop: Vec<Individual> = Vec::with_capacity(self.population);
        for s in self.seeds.iter().take(self.population) {
            if s.len() != size || s.iter().any(|&p| p >= pool.len()) {
                return Err(SelectError::InvalidParameter {
                    name: "seeds",
                    message: format!(
                        "a seed individual has {} poses (need {size} distinct pool rows)",
                        s.len()
                    ),
                });
            }
            let mut genes = s.clone();
            genes.sort_unstable();
            pop.push(Individual { genes, fitness: 0.0 });
        }
        while pop.len() < self.population {
            pop.push(Individual {
                genes: {
                    let mut g = rand::seq::index::sample(&mut rng, pool.len(), size).into_vec();
                    g.sort_unstable();
                    g
                },
                fitness: 0.0,
            });
        }
        let mut cache: HashMap<Vec<usize>, f64> = HashMap::new();
        let mut evaluations = evaluate(pool, index, &mut pop, &mut cache);
        rank(&mut pop);
        let mut history = vec![record(&pop, 0, evaluations, start)];
        let n_off = ((self.population as f64 * self.offspring_fraction).round() as usize)
            .clamp(1, self.population - 1);
        let n_keep = self.population - n_off;
        for generation in 1..=self.generations {
            let mut children = Vec::with_capacity(n_off);
            for _ in 0..n_off {
                let ia = rng.random_range(0..n_keep);
                let mut ib = rng.random_range(0..n_keep);
                if n_keep > 1 && ib == ia {
                    ib = (ib + 1 + rng.random_range(0..n_keep - 1)) % n_keep;
                }
                let mut genes = crossover(&mut rng, &pop[ia].genes, &pop[ib].genes, pool.len(), &mut stamp);
                if rng.random_range(0.0..1.0) < self.mutation_rate && pool.len() > size {
                    let slot = rng.random_range(0..size);
                    let p = fresh_pose(&mut rng, pool.len(), &stamp);
                    stamp.remove(genes[slot]);
                    genes[slot] = p;
                    stamp.insert(p);
                }
                genes.sort_unstable();
                children.push(Individual { genes, fitness: 0.0 });
            }
            evaluations += evaluate(pool, index, &mut children, &mut cache);
            pop.truncate(n_keep);
            pop.extend(children);
            rank(&mut pop);
            history.push(record(&pop, generation, evaluations, start));
            crate::progress::report("generation", generation as u64, self.generations as u64);
        }
        let set = pop[0].genes.clone();
        let mut finalists: Vec<Vec<usize>> = Vec::with_capacity(k);
        for ind in &pop {
            if finalists.len() >= k {
                break;
            }
            if !finalists.contains(&ind.genes) {
                finalists.push(ind.genes.clone());
            }
        }
        let sel = Selection {
            strategy: "ga",
            index,
            set,
            value: pop[0].fitness,
            history,
            evaluations,
        };
        Ok((sel, finalists))
    }
}

impl Selector for Ga {
    fn name(&self) -> &'static str {
        "ga"
    }
    fn choose(
        &self,
        pool: &InfoPool,
        size: usize,
        index: Index,
        seed: u64,
    ) -> Result<Selection, SelectError> {
        self.run(pool, size, index, seed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::pool;

    fn small() -> Ga {
        Ga {
            population: 40,
            generations: 30,
            ..Ga::paper()
        }
    }

    #[test]
    fn ga_sets_are_distinct_and_best_never_decreases() {
        let p = pool(150, 3);
        for idx in [Index::O1, Index::O2] {
            let s = small().run(&p, 20, idx, 5).unwrap();
            let mut d = s.set.clone();
            d.dedup();
            assert_eq!(d.len(), 20);
            assert!(s.set.iter().all(|&x| x < p.len()));
            for w in s.history.windows(2) {
                assert!(w[1].best >= w[0].best, "best decreased: {w:?}");
                assert!(w[1].worst <= w[1].mean && w[1].mean <= w[1].best);
            }
            let mut ws = Workspace::new(p.m);
            assert_eq!(s.value, p.index_of(&s.set, idx, &mut ws));
            assert!(s.history.last().unwrap().best > s.history[0].mean);
        }
    }

    #[test]
    fn crossover_repairs_duplicates() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut stamp = Stamp::new(50);
        let a: Vec<usize> = (0..10).collect();
        let b: Vec<usize> = (5..15).rev().collect();
        for _ in 0..200 {
            let mut c = crossover(&mut rng, &a, &b, 50, &mut stamp);
            c.sort_unstable();
            c.dedup();
            assert_eq!(c.len(), 10);
        }
    }

    #[test]
    fn same_seed_same_result_across_thread_counts() {
        let p = pool(120, 4);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| small().run(&p, 20, Index::O2, 9).unwrap())
        };
        let a = run(1);
        let b = run(2);
        let c = run(4);
        for other in [&b, &c] {
            assert_eq!(a.set, other.set);
            assert_eq!(a.value, other.value);
            let strip = |s: &Selection| {
                s.history
                    .iter()
                    .map(|h| (h.best, h.mean, h.worst, h.evaluations))
                    .collect::<Vec<_>>()
            };
            assert_eq!(strip(&a), strip(other));
        }
    }
}
