//! Rank-r updates of an information matrix, shared by the exchange and greedy strategies:
//! exact scores of M ± G_c = M ± K_cᵀ K_c for many candidates (K_c has r rows: 6 for the 6D
//! kinds, 3 per point; the determinant lemma for O1 works on an r × r matrix), and the best
//! addition found with Rayleigh-quotient upper bounds that skip most candidates exactly.

use super::batch::{self, Score};
use crate::observability::{
    Index, InfoPool, Spectrum, Workspace, add_assign, dot, extreme_eigenvectors, index_of_info,
    packed_matvec, row_offset,
};
use rayon::prelude::*;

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
        return batch::scores(pool, &chol.l, cands, sign, Score::LogDetRatio)
            .into_iter()
            .map(|r| r.map_or(0.0, |r| Index::O1.value(Spectrum::LogDet(logdet + r), m, l_after)))
            .collect();
    }
    if index == Index::O5
        && let Some(chol) = Cholesky::new(info, m)
        && let Some(tr) = chol.trace_inverse()
    {
        return batch::scores(pool, &chol.l, cands, sign, Score::TraceDelta)
            .into_iter()
            .map(|d| match d {
                Some(d) if tr + d > 0.0 => Index::O5.value(Spectrum::TraceInverse(tr + d), m, l_after),
                _ => 0.0,
            })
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
        return (best_score(&scores, floor), cands.len() as u64);
    }
    let bounds = rayleigh_bounds(pool, a, cands, index);
    let m = pool.m;
    let mut order: Vec<usize> = (0..cands.len()).collect();
    order.sort_by(|&x, &y| bounds[y].total_cmp(&bounds[x]).then(x.cmp(&y)));
    let mut best: Option<(usize, f64)> = None;
    let mut evaluations = 0u64;
    // Evaluate in chunks so the exact evaluations can run in parallel; a fixed chunk, so
    // the evaluation count (in the history) does not depend on the thread count.
    let chunk = 16;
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

/// Upper bounds of f(A + G_c) for every candidate, from Rayleigh quotients (see
/// [`best_addition`]); for O2–O4.
pub(crate) fn rayleigh_bounds(pool: &InfoPool, a: &[f64], cands: &[usize], index: Index) -> Vec<f64> {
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
            for r in 0..pool.rows {
                let row = &k[r * m..(r + 1) * m];
                let a = dot(row, &u);
                let b = dot(row, &w);
                ku += a * a;
                kw += b * b;
            }
            let lmin_ub = (ru + ku / nu).max(0.0);
            let lmax_lb = rw + kw / nw;
            let extremes = Spectrum::Extremes {
                lmin: lmin_ub,
                lmax: lmax_lb,
            };
            index.value(extremes, m, 0) * (1.0 + BOUND_MARGIN)
        })
        .collect();
    bounds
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

    /// The packed lower factor L.
    pub(crate) fn factor(&self) -> &[f64] {
        &self.l
    }

    pub(crate) fn logdet(&self) -> f64 {
        2.0 * (0..self.m).map(|i| self.l[row_offset(i) + i].ln()).sum::<f64>()
    }

    /// trace(M⁻¹) = ‖L⁻¹‖_F², column by column.
    pub(crate) fn trace_inverse(&self) -> Option<f64> {
        let m = self.m;
        let mut x = vec![0.0; m];
        let mut total = 0.0;
        for j in 0..m {
            x.fill(0.0);
            x[j] = 1.0;
            self.forward(&mut x);
            total += dot(&x, &x);
        }
        total.is_finite().then_some(total)
    }

    /// x ← L⁻¹ x (forward substitution).
    fn forward(&self, x: &mut [f64]) {
        for i in 0..self.m {
            let oi = row_offset(i);
            let acc = x[i] - dot(&self.l[oi..oi + i], &x[..i]);
            x[i] = acc / self.l[oi + i];
        }
    }

    /// x ← L⁻ᵀ x (back substitution).
    #[cfg(test)]
    fn backward(&self, x: &mut [f64]) {
        for i in (0..self.m).rev() {
            let mut acc = x[i];
            for k in (i + 1)..self.m {
                acc -= self.l[row_offset(k) + i] * x[k];
            }
            x[i] = acc / self.l[row_offset(i) + i];
        }
    }

    /// trace((M + s·KᵀK)⁻¹) − trace(M⁻¹) by the Woodbury identity, for s = ±1:
    /// (M + s·KᵀK)⁻¹ = M⁻¹ − V (s·I + WᵀW)⁻¹ Vᵀ with W = L⁻¹Kᵀ, V = M⁻¹Kᵀ = L⁻ᵀW, so the
    /// change is −s·trace(A⁻¹ VᵀV) = −s·‖R⁻¹Vᵀ‖_F², A = I + s·WᵀW = R Rᵀ (r × r). None when
    /// the updated matrix is not positive definite (A not positive definite).
    /// `w` holds 2·r·m + r² values.
    #[cfg(test)]
    pub(crate) fn woodbury_trace_delta(&self, k: &[f64], s: f64, w: &mut [f64]) -> Option<f64> {
        let m = self.m;
        let r_n = k.len() / m.max(1);
        let (w, rest) = w.split_at_mut(r_n * m);
        let (v, g) = rest.split_at_mut(r_n * m);
        for r in 0..r_n {
            let col = &mut w[r * m..(r + 1) * m];
            col.copy_from_slice(&k[r * m..(r + 1) * m]);
            self.forward(col);
            let vc = &mut v[r * m..(r + 1) * m];
            vc.copy_from_slice(col);
            self.backward(vc);
        }
        for a in 0..r_n {
            for b in 0..=a {
                g[a * r_n + b] = s * dot(&w[a * m..(a + 1) * m], &w[b * m..(b + 1) * m]);
            }
            g[a * r_n + a] += 1.0;
        }
        // Cholesky A = R Rᵀ in place (lower triangle).
        for j in 0..r_n {
            let mut d = g[j * r_n + j];
            for q in 0..j {
                d -= g[j * r_n + q] * g[j * r_n + q];
            }
            if !(d > 0.0) {
                return None;
            }
            let d = d.sqrt();
            g[j * r_n + j] = d;
            for i in (j + 1)..r_n {
                let mut t = g[i * r_n + j];
                for q in 0..j {
                    t -= g[i * r_n + q] * g[j * r_n + q];
                }
                g[i * r_n + j] = t / d;
            }
        }
        // Y = R⁻¹ Vᵀ row by row (forward substitution over the r rows, into the W buffer,
        // no longer needed), then ‖Y‖_F².
        let mut total = 0.0;
        for i in 0..r_n {
            let (done, row) = w.split_at_mut(i * m);
            let y = &mut row[..m];
            y.copy_from_slice(&v[i * m..(i + 1) * m]);
            for q in 0..i {
                add_assign(y, &done[q * m..(q + 1) * m], -g[i * r_n + q]);
            }
            let inv = 1.0 / g[i * r_n + i];
            y.iter_mut().for_each(|x| *x *= inv);
            total += dot(y, y);
        }
        Some(-s * total)
    }

    /// ln det(I_r + s·WᵀW), W = L⁻¹ Kᵀ (K: r × m), i.e. ln det(M + s·KᵀK) − ln det(M) by the
    /// matrix determinant lemma; None when the updated matrix is not positive definite.
    /// `w` holds r·m + r² values (W, then the r × r matrix).
    #[cfg(test)]
    pub(crate) fn lemma_logdet_ratio(&self, k: &[f64], s: f64, w: &mut [f64]) -> Option<f64> {
        let m = self.m;
        let r_n = k.len() / m.max(1);
        let (w, g) = w.split_at_mut(r_n * m);
        // W (m × r, stored column-major: column r is w[r*m..]) = L⁻¹ K_rᵀ by forward substitution.
        for r in 0..r_n {
            let col = &mut w[r * m..(r + 1) * m];
            let kr = &k[r * m..(r + 1) * m];
            for i in 0..m {
                let oi = row_offset(i);
                let acc = kr[i] - dot(&self.l[oi..oi + i], &col[..i]);
                col[i] = acc / self.l[oi + i];
            }
        }
        for a in 0..r_n {
            for b in a..r_n {
                let x = dot(&w[a * m..(a + 1) * m], &w[b * m..(b + 1) * m]);
                g[a * r_n + b] = s * x;
                g[b * r_n + a] = s * x;
            }
            g[a * r_n + a] += 1.0;
        }
        // ln det of the r × r SPD matrix by Cholesky (in place, lower triangle).
        let mut logdet = 0.0;
        for j in 0..r_n {
            let mut d = g[j * r_n + j];
            for k in 0..j {
                d -= g[j * r_n + k] * g[j * r_n + k];
            }
            if !(d > 0.0) {
                return None;
            }
            let d = d.sqrt();
            g[j * r_n + j] = d;
            logdet += 2.0 * d.ln();
            for i in (j + 1)..r_n {
                let mut t = g[i * r_n + j];
                for k in 0..j {
                    t -= g[i * r_n + k] * g[j * r_n + k];
                }
                g[i * r_n + j] = t / d;
            }
        }
        Some(logdet)
    }
}

/// The best score above `floor`: (position, score), ties to the lowest position.
pub(crate) fn best_score(scores: &[f64], floor: f64) -> Option<(usize, f64)> {
    argmax(scores)
        .filter(|&i| scores[i] > floor)
        .map(|i| (i, scores[i]))
}

/// Index of the best score (ties: lowest position), or None for an empty list.
pub(crate) fn argmax(scores: &[f64]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, s) in scores.iter().enumerate() {
        if best.is_none_or(|b| *s > scores[b]) {
            best = Some(i);
        }
    }
    best
}
