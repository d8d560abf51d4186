//! DETMAX exchange (Mitchell 1974), with a Fedorov full-swap check at the end.
//!
//! From a start set of L poses with information matrix M: add the candidate c that most
//! improves the index of M + G_c (L + 1 poses), then remove the pose r whose loss is least
//! (best index of M + G_c − G_r); stop when the removed pose is the added one. Then scan
//! every single exchange (r out, c in); if one improves the index, apply the best and go on.
//! The result is a local optimum: no single exchange improves it.
//!
//! Updates are rank-6: M ± K_cᵀ K_c. For O1 the candidate scores use the matrix determinant
//! lemma, det(M + Kᵀ K) = det(M) det(I₆ + K M⁻¹ Kᵀ) with K M⁻¹ Kᵀ = WᵀW, W = L⁻¹ Kᵀ
//! (L the Cholesky factor of M), so no m × m factorisation is done per candidate. Other
//! indices take the extreme eigenvalues of the updated m × m matrix.

use super::{GenerationRecord, SelectError, Selection, Selector, Stamp, check_request, greedy};
use crate::observability::{
    Index, InfoPool, Workspace, add_assign, dot, extreme_eigenvectors, index_of_info, packed_matvec,
    row_offset,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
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
}

impl Default for Detmax {
    fn default() -> Self {
        Detmax {
            start: Start::Random,
            max_exchanges: 10_000,
            full_swap_check: true,
        }
    }
}

/// Relative improvement below which an exchange is not taken (guards against cycling on
/// rounding noise).
const MIN_GAIN: f64 = 1e-12;

/// Scores f(M + s·G_c) for candidates c, where `info` is M over `l_after` poses after the
/// update; `sign` = +1 adds, −1 removes.
pub(crate) fn score_updates(
    pool: &InfoPool,
    info: &[f64],
    l_after: usize,
    cands: &[usize],
    sign: f64,
    index: Index,
) -> Vec<f64> {
    let m = pool.m;
    if index == Index::O1
        && let Some(chol) = Cholesky::new(info, m)
    {
        let logdet = chol.logdet();
        return cands
            .par_iter()
            .with_min_len(16)
            .map_init(
                || vec![0.0; 6 * m],
                |w, &c| match chol.lemma_logdet_ratio(pool.k_of(c), sign, w) {
                    Some(r) => ((logdet + r) / (2.0 * m as f64)).exp() / (l_after as f64).sqrt(),
                    None => 0.0,
                },
            )
            .collect();
    }
    cands
        .par_iter()
        .with_min_len(16)
        .map_init(
            || (Workspace::new(m), pool.new_info()),
            |(ws, buf), &c| {
                buf.copy_from_slice(info);
                add_assign(buf, pool.info_of(c), sign);
                index_of_info(buf, m, l_after, index, ws)
            },
        )
        .collect()
}

/// Relative safety margin on the Rayleigh-quotient bounds (rounding of bound vs. value).
const BOUND_MARGIN: f64 = 1e-9;

/// The best candidate c for f(A + G_c) over `l_after` poses: (position in `cands`, value,
/// number of exact evaluations). Only candidates whose value could exceed `floor` count;
/// None when none does.
///
/// Exact, but for O2–O4 most candidates are skipped by upper bounds: for unit vectors u, w
/// (the eigenvectors of λ_min and λ_max of A), λ_min(A + G_c) ≤ uᵀAu + ‖K_c u‖² and
/// λ_max(A + G_c) ≥ wᵀAw + ‖K_c w‖² (Rayleigh quotients), which bound each index from
/// above. Candidates are evaluated exactly in decreasing order of their bound until the bound
/// falls below the best value found. Ties go to the lowest position, as in a full scan.
pub(crate) fn best_addition(
    pool: &InfoPool,
    a: &[f64],
    l_after: usize,
    cands: &[usize],
    index: Index,
    floor: f64,
) -> (Option<(usize, f64)>, u64) {
    if cands.is_empty() {
        return (None, 0);
    }
    if matches!(index, Index::O1 | Index::O5) {
        let scores = score_updates(pool, a, l_after, cands, 1.0, index);
        let best = argmax(&scores)
            .filter(|&i| scores[i] > floor)
            .map(|i| (i, scores[i]));
        return (best, cands.len() as u64);
    }
    let m = pool.m;
    let mut ws = Workspace::new(m);
    let (u, w) = match extreme_eigenvectors(a, m, &mut ws) {
        Some(uw) => uw,
        None => {
            let full = nalgebra::DMatrix::from_fn(m, m, |i, j| {
                let (r, c) = if i >= j { (i, j) } else { (j, i) };
                a[row_offset(r) + c]
            });
            let eig = nalgebra::SymmetricEigen::new(full);
            let (mut imin, mut imax) = (0, 0);
            for k in 0..m {
                if eig.eigenvalues[k] < eig.eigenvalues[imin] {
                    imin = k;
                }
                if eig.eigenvalues[k] > eig.eigenvalues[imax] {
                    imax = k;
                }
            }
            (
                eig.eigenvectors.column(imin).iter().cloned().collect(),
                eig.eigenvectors.column(imax).iter().cloned().collect(),
            )
        }
    };
    let mut tmp = vec![0.0; m];
    let mut rayleigh = |x: &[f64]| -> f64 {
        packed_matvec(a, m, x, &mut tmp);
        x.iter().zip(&tmp).map(|(p, q)| p * q).sum::<f64>() / x.iter().map(|v| v * v).sum::<f64>()
    };
    let (ru, rw) = (rayleigh(&u), rayleigh(&w));
    let (nu, nw) = (
        u.iter().map(|x| x * x).sum::<f64>(),
        w.iter().map(|x| x * x).sum::<f64>(),
    );
    let bounds: Vec<f64> = cands
        .par_iter()
        .with_min_len(64)
        .map(|&c| {
            let k = pool.k_of(c);
            let (mut ku, mut kw) = (0.0, 0.0);
            for r in 0..6 {
                let row = &k[r * m..(r + 1) * m];
                let a = dot(row, &u);
                let b = dot(row, &w);
                ku += a * a;
                kw += b * b;
            }
            let lmin_ub = (ru + ku / nu).max(0.0);
            let lmax_lb = rw + kw / nw;
            let ub = match index {
                Index::O2 => (lmin_ub / lmax_lb).sqrt(),
                Index::O3 => lmin_ub.sqrt(),
                _ => lmin_ub / lmax_lb.sqrt(),
            };
            ub * (1.0 + BOUND_MARGIN)
        })
        .collect();
    let mut order: Vec<usize> = (0..cands.len()).collect();
    order.sort_by(|&x, &y| bounds[y].total_cmp(&bounds[x]).then(x.cmp(&y)));
    let mut best: Option<(usize, f64)> = None;
    let mut evaluations = 0u64;
    // Evaluate in chunks so the exact evaluations can run in parallel.
    let chunk = 8 * rayon::current_num_threads().max(1);
    let mut start = 0;
    while start < order.len() {
        let threshold = best.map_or(floor, |b| b.1.max(floor));
        if bounds[order[start]] < threshold || (best.is_none() && bounds[order[start]] <= floor) {
            break;
        }
        let end = (start + chunk).min(order.len());
        let batch: Vec<usize> = order[start..end]
            .iter()
            .cloned()
            .filter(|&i| bounds[i] >= threshold)
            .collect();
        let values: Vec<f64> = batch
            .par_iter()
            .map_init(
                || (Workspace::new(m), pool.new_info()),
                |(ws, buf), &i| {
                    buf.copy_from_slice(a);
                    add_assign(buf, pool.info_of(cands[i]), 1.0);
                    index_of_info(buf, m, l_after, index, ws)
                },
            )
            .collect();
        evaluations += batch.len() as u64;
        for (&i, &v) in batch.iter().zip(&values) {
            if v > floor && best.is_none_or(|(bi, bv)| v > bv || (v == bv && i < bi)) {
                best = Some((i, v));
            }
        }
        start = end;
    }
    (best, evaluations)
}

/// Cholesky factor of M for determinant-lemma updates.
pub(crate) struct Cholesky {
    l: Vec<f64>,
    m: usize,
}

impl Cholesky {
    pub(crate) fn new(a: &[f64], m: usize) -> Option<Self> {
        let mut l = Vec::new();
        crate::observability::cholesky_logdet(a, m, &mut l)?;
        Some(Cholesky { l, m })
    }

    pub(crate) fn logdet(&self) -> f64 {
        2.0 * (0..self.m).map(|i| self.l[row_offset(i) + i].ln()).sum::<f64>()
    }

    /// ln det(I₆ + s·WᵀW), W = L⁻¹ Kᵀ, i.e. ln det(M + s·KᵀK) − ln det(M);
    /// None when the updated matrix is not positive definite.
    pub(crate) fn lemma_logdet_ratio(&self, k: &[f64], s: f64, w: &mut [f64]) -> Option<f64> {
        let m = self.m;
        // W (m × 6, stored column-major: column r is w[r*m..]) = L⁻¹ K_rᵀ by forward substitution.
        for r in 0..6 {
            let col = &mut w[r * m..(r + 1) * m];
            let kr = &k[r * m..(r + 1) * m];
            for i in 0..m {
                let oi = row_offset(i);
                let acc = kr[i] - dot(&self.l[oi..oi + i], &col[..i]);
                col[i] = acc / self.l[oi + i];
            }
        }
        let mut g = [[0.0f64; 6]; 6];
        for a in 0..6 {
            for b in a..6 {
                let x = dot(&w[a * m..(a + 1) * m], &w[b * m..(b + 1) * m]);
                g[a][b] = s * x;
                g[b][a] = s * x;
            }
            g[a][a] += 1.0;
        }
        // ln det of the 6 × 6 SPD matrix by Cholesky.
        let mut logdet = 0.0;
        for j in 0..6 {
            let mut d = g[j][j];
            for k in 0..j {
                d -= g[j][k] * g[j][k];
            }
            if !(d > 0.0) {
                return None;
            }
            let d = d.sqrt();
            g[j][j] = d;
            logdet += 2.0 * d.ln();
            for i in (j + 1)..6 {
                let mut t = g[i][j];
                for k in 0..j {
                    t -= g[i][k] * g[j][k];
                }
                g[i][j] = t / d;
            }
        }
        Some(logdet)
    }
}

/// Index of the best score (ties: lowest position), or None for an empty list.
fn argmax(scores: &[f64]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, s) in scores.iter().enumerate() {
        if best.is_none_or(|b| *s > scores[b]) {
            best = Some(i);
        }
    }
    best
}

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
            let (found, evals) = best_addition(pool, &info, l + 1, &outside, index, f64::NEG_INFINITY);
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
                match self.best_swap(pool, &info, &set, &outside, index, floor, &mut evaluations) {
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
    fn select(
        &self,
        pool: &InfoPool,
        size: usize,
        index: Index,
        seed: u64,
    ) -> Result<Selection, SelectError> {
        check_request(pool, size)?;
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
    use crate::select::tests::pool;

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
