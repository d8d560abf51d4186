//! Greedy forward selection: start from an empty set and add, one at a time, the candidate
//! that most improves the index. The information matrix is regularised by ε·I
//! (ε = 1e-9 · mean diagonal of the pool's G_p); while 6·(k+1) < m (the set cannot yet be
//! identifiable) candidates are ranked by the regularised log-determinant (O1), whatever
//! the index, because every other index is then dominated by ε. The reported value is that
//! of the unregularised final set.

use super::update::best_addition;
use super::{GenerationRecord, SelectError, Selection, Selector, Stamp};
use crate::observability::{Index, InfoPool, Workspace, add_assign, row_offset};
use std::time::Instant;

/// Greedy forward selection (deterministic: ties go to the lowest pool row).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Greedy;

/// The greedy set of `size` rows (in the order added).
pub fn greedy_set(pool: &InfoPool, size: usize, index: Index) -> Vec<usize> {
    greedy_run(pool, size, index).0
}

fn greedy_run(pool: &InfoPool, size: usize, index: Index) -> (Vec<usize>, Vec<(f64, u64)>) {
    let m = pool.m;
    let mut mean_diag = 0.0;
    for p in 0..pool.len() {
        let g = pool.info_of(p);
        mean_diag += (0..m).map(|i| g[row_offset(i) + i]).sum::<f64>() / (m * pool.len()) as f64;
    }
    let eps = 1e-9 * mean_diag.max(f64::MIN_POSITIVE);
    let mut info = pool.new_info();
    for i in 0..m {
        info[row_offset(i) + i] = eps;
    }
    let mut stamp = Stamp::new(pool.len());
    stamp.clear();
    let mut set = Vec::with_capacity(size);
    let mut trace = Vec::with_capacity(size);
    let mut evaluations = 0u64;
    for k in 0..size {
        let outside: Vec<usize> = (0..pool.len()).filter(|&c| !stamp.contains(c)).collect();
        // Until the set can be identifiable, every O2–O5 score is dominated by the ε·I
        // regularisation; the regularised log-determinant (O1) still ranks candidates.
        let step_index = if pool.rows * (k + 1) < m { Index::O1 } else { index };
        let (found, evals) = best_addition(pool, &info, k + 1, &outside, step_index, f64::NEG_INFINITY);
        evaluations += evals;
        let (best, score) = found.unwrap_or((0, 0.0));
        let c = outside[best];
        set.push(c);
        stamp.insert(c);
        add_assign(&mut info, pool.info_of(c), 1.0);
        trace.push((score, evaluations));
    }
    (set, trace)
}

impl Selector for Greedy {
    fn name(&self) -> &'static str {
        "greedy"
    }
    fn choose(
        &self,
        pool: &InfoPool,
        size: usize,
        index: Index,
        _seed: u64,
    ) -> Result<Selection, SelectError> {
        let t0 = Instant::now();
        let (mut set, trace) = greedy_run(pool, size, index);
        let mut ws = Workspace::new(pool.m);
        let mut history: Vec<GenerationRecord> = Vec::new();
        for (k, (_score, evals)) in trace.iter().enumerate() {
            let v = pool.index_of(&set[..=k], index, &mut ws);
            history.push(GenerationRecord {
                generation: k + 1,
                best: v,
                mean: v,
                worst: v,
                evaluations: *evals,
                elapsed_s: t0.elapsed().as_secs_f64(),
            });
        }
        let value = pool.index_of(&set, index, &mut ws);
        let evaluations = trace.last().map(|t| t.1).unwrap_or(0);
        set.sort_unstable();
        Ok(Selection {
            strategy: "greedy",
            index,
            set,
            value,
            history,
            evaluations,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::pool;

    #[test]
    fn greedy_beats_random_sets() {
        let p = pool(200, 8);
        let s = Greedy.select(&p, 20, Index::O1, 0).unwrap();
        let (mean, _, _, _) = crate::select::random::random_stats(&p, 20, Index::O1, 200, 1);
        assert!(s.value > mean, "greedy {} vs random mean {mean}", s.value);
        let mut d = s.set.clone();
        d.dedup();
        assert_eq!(d.len(), 20);
    }
}
