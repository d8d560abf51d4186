//! DETMAX exchange (Mitchell 1974), with a Fedorov full-swap check at the end.
//!
//! From a start set of L poses with information matrix M: add the candidate c that most
//! improves the index of M + G_c (L + 1 poses), then remove the pose r whose loss is least
//! (best index of M + G_c − G_r); stop when the removed pose is the added one. Then scan
//! every single exchange (r out, c in); if one improves the index, apply the best and go on.
//! The result is a local optimum: no single exchange improves it.
//!
//! Updates are rank-r (r rows per pose: 6, or 3 per point): M ± K_cᵀ K_c. For O1 the candidate
//! scores use the matrix determinant lemma, det(M + Kᵀ K) = det(M) det(I_r + K M⁻¹ Kᵀ) with
//! K M⁻¹ Kᵀ = WᵀW, W = L⁻¹ Kᵀ
//! (L the Cholesky factor of M), so no m × m factorisation is done per candidate. Other
//! indices take the extreme eigenvalues of the updated m × m matrix.

use super::update::{argmax, best_addition, best_score, rayleigh_bounds, score_updates};
use super::{GenerationRecord, SelectError, Selection, Selector, Stamp, greedy};
use crate::observability::{Index, InfoPool, Workspace, add_assign, index_of_info};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// Where DETMAX starts.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum Start {
    /// A random set drawn from the seed.
    #[default]
    Random,
    /// The greedy forward selection.
    Greedy,
    /// Given pool rows.
    Given(Vec<usize>),
}

/// DETMAX parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Detmax {
    pub start: Start,
    /// Upper bound on exchanges (a safety net; convergence is usually in tens).
    pub max_exchanges: usize,
    /// Run the Fedorov full-swap check when add/remove stalls.
    pub full_swap_check: bool,
    /// When > 0, the swap check only tries the `swap_shortlist` outside candidates with the
    /// best addition scores (exact for O1 and O5, the Rayleigh bounds for O2–O4): much
    /// cheaper, but the result is then no longer guaranteed to be a local optimum.
    pub swap_shortlist: usize,
}

impl Default for Detmax {
    fn default() -> Self {
        Detmax {
            start: Start::Random,
            max_exchanges: 10_000,
            full_swap_check: true,
            swap_shortlist: 0,
        }
    }
}

/// Relative improvement below which an exchange is not taken (guards against cycling on
/// rounding noise).
const MIN_GAIN: f64 = 1e-12;

impl Detmax {
    /// Runs DETMAX from `start` (already validated rows).
    pub fn run_from(&self, pool: &InfoPool, start: Vec<usize>, index: Index) -> Selection {
        let t0 = Instant::now();
        let m = pool.m;
        let l = start.len();
        let mut set = start;
        let mut info = pool.new_info();
        pool.sum_info(&set, &mut info);
        let mut ws = Workspace::new(m);
        let mut value = index_of_info(&info, m, l, index, &mut ws);
        let mut evaluations = 1u64;
        let mut stamp = Stamp::new(pool.len());
        stamp.clear();
        for &p in &set {
            stamp.insert(p);
        }
        let rec = |step: usize, value: f64, evals: u64| GenerationRecord {
            generation: step,
            best: value,
            mean: value,
            worst: value,
            evaluations: evals,
            elapsed_s: t0.elapsed().as_secs_f64(),
        };
        let mut history = vec![rec(0, value, evaluations)];
        let mut exchanges = 0;
        while exchanges < self.max_exchanges {
            // Add step.
            let outside: Vec<usize> = (0..pool.len()).filter(|&c| !stamp.contains(c)).collect();
            if outside.is_empty() {
                break;
            }
            // O1 and O5 score every outside candidate exactly; the swap check's shortlist
            // reuses those scores.
            let add_scores = matches!(index, Index::O1 | Index::O5)
                .then(|| score_updates(pool, &info, l + 1, &outside, 1.0, index));
            let (found, evals) = match &add_scores {
                Some(s) => (best_score(s, f64::NEG_INFINITY), outside.len() as u64),
                None => best_addition(pool, &info, l + 1, &outside, index, f64::NEG_INFINITY),
            };
            evaluations += evals;
            let c = outside[found.map_or(0, |f| f.0)];
            let mut bigger = info.clone();
            add_assign(&mut bigger, pool.info_of(c), 1.0);
            let mut members = set.clone();
            members.push(c);
            // Remove step.
            let rem_scores = score_updates(pool, &bigger, l, &members, -1.0, index);
            evaluations += members.len() as u64;
            let ri = argmax(&rem_scores).unwrap_or(members.len() - 1);
            let r = members[ri];
            let mut next = bigger.clone();
            add_assign(&mut next, pool.info_of(r), -1.0);
            let next_value = index_of_info(&next, m, l, index, &mut ws);
            evaluations += 1;
            let (take, out, inn) = if r != c && next_value > value * (1.0 + MIN_GAIN) {
                (true, r, c)
            } else if self.full_swap_check {
                let floor = value * (1.0 + MIN_GAIN);
                let list = self.shortlist(pool, &info, &outside, index, add_scores);
                match self.best_swap(pool, &info, &set, &list, index, floor, &mut evaluations) {
                    Some((out, inn, v)) if v > value * (1.0 + MIN_GAIN) => (true, out, inn),
                    _ => (false, 0, 0),
                }
            } else {
                (false, 0, 0)
            };
            if !take {
                break;
            }
            let pos = set.iter().position(|&p| p == out).unwrap_or(0);
            set[pos] = inn;
            stamp.remove(out);
            stamp.insert(inn);
            add_assign(&mut info, pool.info_of(out), -1.0);
            add_assign(&mut info, pool.info_of(inn), 1.0);
            // Refresh M from scratch now and then to keep rounding drift out of the sums.
            exchanges += 1;
            if exchanges % 16 == 0 {
                pool.sum_info(&set, &mut info);
            }
            value = index_of_info(&info, m, l, index, &mut ws);
            evaluations += 1;
            history.push(rec(exchanges, value, evaluations));
        }
        // Report the exact value of the final (sorted) set, its sum recomputed from scratch.
        set.sort_unstable();
        value = pool.index_of(&set, index, &mut ws);
        if let Some(last) = history.last_mut() {
            last.best = value;
            last.mean = value;
            last.worst = value;
        }
        Selection {
            strategy: "detmax",
            index,
            set,
            value,
            history,
            evaluations,
        }
    }

    /// The outside candidates the swap check tries: all, or the `swap_shortlist` best by
    /// addition score (`add_scores`, the exact scores for O1 and O5; the Rayleigh bounds
    /// for O2–O4; ties: lowest row).
    fn shortlist(
        &self,
        pool: &InfoPool,
        info: &[f64],
        outside: &[usize],
        index: Index,
        add_scores: Option<Vec<f64>>,
    ) -> Vec<usize> {
        let n = self.swap_shortlist;
        if n == 0 || n >= outside.len() {
            return outside.to_vec();
        }
        let scores = add_scores.unwrap_or_else(|| rayleigh_bounds(pool, info, outside, index));
        let mut order: Vec<usize> = (0..outside.len()).collect();
        order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]).then(a.cmp(&b)));
        let mut list: Vec<usize> = order[..n].iter().map(|&i| outside[i]).collect();
        list.sort_unstable();
        list
    }

    /// The best single exchange (out, in, value) over all members and outside candidates
    /// that beats `floor` (the current value), found with [`best_addition`] per member.
    #[allow(clippy::too_many_arguments)]
    fn best_swap(
        &self,
        pool: &InfoPool,
        info: &[f64],
        set: &[usize],
        outside: &[usize],
        index: Index,
        floor: f64,
        evaluations: &mut u64,
    ) -> Option<(usize, usize, f64)> {
        let l = set.len();
        let mut best: Option<(usize, usize, f64)> = None;
        for &r in set {
            let mut reduced = info.to_vec();
            add_assign(&mut reduced, pool.info_of(r), -1.0);
            let threshold = best.map_or(floor, |b| b.2);
            let (found, evals) = best_addition(pool, &reduced, l, outside, index, threshold);
            *evaluations += evals;
            if let Some((i, v)) = found
                && best.is_none_or(|b| v > b.2)
            {
                best = Some((r, outside[i], v));
            }
        }
        best
    }
}

impl Selector for Detmax {
    fn name(&self) -> &'static str {
        "detmax"
    }
    fn choose(
        &self,
        pool: &InfoPool,
        size: usize,
        index: Index,
        seed: u64,
    ) -> Result<Selection, SelectError> {
        let start = match &self.start {
            Start::Random => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rand::seq::index::sample(&mut rng, pool.len(), size).into_vec()
            }
            Start::Greedy => greedy::greedy_set(pool, size, index),
            Start::Given(s) => {
                let mut d = s.clone();
                d.sort_unstable();
                d.dedup();
                if d.len() != size || d.iter().any(|&p| p >= pool.len()) {
                    return Err(SelectError::InvalidParameter {
                        name: "start",
                        message: format!("the start set must hold {size} distinct pool rows"),
                    });
                }
                s.clone()
            }
        };
        Ok(self.run_from(pool, start, index))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::pool;

    #[test]
    fn rank6_scores_match_recomputation() {
        let p = pool(80, 6);
        let set: Vec<usize> = (0..20).collect();
        let mut info = p.new_info();
        p.sum_info(&set, &mut info);
        let cands: Vec<usize> = (20..80).collect();
        let mut ws = Workspace::new(p.m);
        for idx in Index::ALL {
            let adds = score_updates(&p, &info, 21, &cands, 1.0, idx);
            for (c, s) in cands.iter().zip(&adds) {
                let mut with = set.clone();
                with.push(*c);
                let direct = p.index_of(&with, idx, &mut ws);
                assert!(
                    (s - direct).abs() <= 1e-9 * direct,
                    "{idx} add {c}: {s} vs {direct}"
                );
            }
            let rems = score_updates(&p, &info, 19, &set, -1.0, idx);
            for (r, s) in set.iter().zip(&rems) {
                let without: Vec<usize> = set.iter().cloned().filter(|x| x != r).collect();
                let direct = p.index_of(&without, idx, &mut ws);
                assert!(
                    (s - direct).abs() <= 1e-8 * direct,
                    "{idx} remove {r}: {s} vs {direct}"
                );
            }
        }
    }

    #[test]
    fn rank_r_scores_match_recomputation_for_every_kind() {
        use crate::measurement::kinds;
        use crate::observability::ColumnScaling;
        use crate::testkit::kind_pool;
        for kind in [kinds::POINT, kinds::MARKERS, kinds::POSE] {
            let p = kind_pool(kind, 50, 9, ColumnScaling::None);
            let set: Vec<usize> = (0..20).collect();
            let mut info = p.new_info();
            p.sum_info(&set, &mut info);
            let cands: Vec<usize> = (20..50).collect();
            let mut ws = Workspace::new(p.m);
            for idx in Index::ALL {
                for (sign, l, list) in [(1.0, 21, &cands), (-1.0, 19, &set)] {
                    let scores = score_updates(&p, &info, l, list, sign, idx);
                    for (c, s) in list.iter().zip(&scores) {
                        let other: Vec<usize> = if sign > 0.0 {
                            set.iter().cloned().chain([*c]).collect()
                        } else {
                            set.iter().cloned().filter(|x| x != c).collect()
                        };
                        let direct = p.index_of(&other, idx, &mut ws);
                        assert!(
                            (s - direct).abs() <= 1e-8 * direct.abs().max(1e-300),
                            "{kind} {idx} {sign} {c}: {s} vs {direct}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn detmax_result_is_a_local_optimum() {
        let p = pool(60, 7);
        for idx in [Index::O1, Index::O2] {
            let s = Detmax::default().select(&p, 20, idx, 3).unwrap();
            let mut ws = Workspace::new(p.m);
            assert_eq!(s.value, p.index_of(&s.set, idx, &mut ws));
            for w in s.history.windows(2) {
                assert!(w[1].best >= w[0].best * (1.0 - 1e-12));
            }
            for i in 0..s.set.len() {
                for c in 0..p.len() {
                    if s.set.contains(&c) {
                        continue;
                    }
                    let mut t = s.set.clone();
                    t[i] = c;
                    let v = p.index_of(&t, idx, &mut ws);
                    assert!(
                        v <= s.value * (1.0 + 1e-9),
                        "{idx}: swapping {} for {c} gives {v} > {}",
                        s.set[i],
                        s.value
                    );
                }
            }
        }
    }
}
