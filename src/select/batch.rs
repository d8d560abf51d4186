//! Batched rank-r scores of many candidates against one information matrix M = L Lᵀ:
//! the determinant lemma (O1) and the Woodbury trace change (O5) of M ± K_cᵀK_c for every
//! candidate c, computed a block of candidates at a time with one blocked triangular solve
//! W = L⁻¹ [K_c1ᵀ … K_cbᵀ] (and V = L⁻ᵀ W for O5) instead of one solve per candidate.
//!
//! The formulas are those of [`super::update::Cholesky`]: ln det(M + s·KᵀK) − ln det M =
//! ln det(I_r + s·WᵀW) and trace((M + s·KᵀK)⁻¹) − trace(M⁻¹) = −s·trace((I_r + s·WᵀW)⁻¹ VᵀV)
//! with W = L⁻¹Kᵀ, V = L⁻ᵀW = M⁻¹Kᵀ. Inside a block, column a·b + j holds row a of candidate
//! j, so every inner loop runs over the block's candidates (contiguous, vectorised). Each
//! candidate's result is the same sequence of operations whatever the block it falls in, so
//! the scores do not depend on the number of threads.

use crate::observability::{InfoPool, row_offset};
use rayon::prelude::*;

/// Candidates per block (a block of X is m × r·BLOCK values: 26 kB for m = 34, r = 6).
const BLOCK: usize = 16;

/// What is scored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Score {
    /// ln det(I_r + s·WᵀW) (O1); None when the update is not positive definite.
    LogDetRatio,
    /// trace((M + s·KᵀK)⁻¹) − trace(M⁻¹) (O5); None when not positive definite.
    TraceDelta,
}

/// Scores of M + s·K_cᵀK_c for every c in `cands`; `l` is the packed Cholesky factor of M.
pub(crate) fn scores(pool: &InfoPool, l: &[f64], cands: &[usize], s: f64, what: Score) -> Vec<Option<f64>> {
    let mut out = vec![None; cands.len()];
    out.par_chunks_mut(BLOCK)
        .zip(cands.par_chunks(BLOCK))
        .for_each_init(Vec::new, |buf, (o, c)| score_block(pool, l, c, s, what, buf, o));
    out
}

/// One block: fills `out[j]` for candidate `cands[j]`; with AVX2 where the CPU has it (the
/// same operations in the same order, 4 lanes wide, so the same bits).
fn score_block(
    pool: &InfoPool,
    l: &[f64],
    cands: &[usize],
    s: f64,
    what: Score,
    buf: &mut Vec<f64>,
    out: &mut [Option<f64>],
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        unsafe { score_block_avx2(pool, l, cands, s, what, buf, out) };
        return;
    }
    score_block_impl(pool, l, cands, s, what, buf, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn score_block_avx2(
    pool: &InfoPool,
    l: &[f64],
    cands: &[usize],
    s: f64,
    what: Score,
    buf: &mut Vec<f64>,
    out: &mut [Option<f64>],
) {
    score_block_impl(pool, l, cands, s, what, buf, out)
}

#[inline(always)]
fn score_block_impl(
    pool: &InfoPool,
    l: &[f64],
    cands: &[usize],
    s: f64,
    what: Score,
    buf: &mut Vec<f64>,
    out: &mut [Option<f64>],
) {
    let (m, r, b) = (pool.m, pool.rows, cands.len());
    let w = r * b;
    buf.resize(2 * m * w, 0.0);
    let (x, y) = buf.split_at_mut(m * w);
    // X = [K_c1ᵀ … K_cbᵀ] (m × r·b), column a·b + j = row a of candidate j.
    for (j, &c) in cands.iter().enumerate() {
        let k = pool.k_of(c);
        for a in 0..r {
            for i in 0..m {
                x[i * w + a * b + j] = k[a * m + i];
            }
        }
    }
    forward(l, m, w, x);
    let gw = gram(x, m, r, b);
    let gv = if what == Score::TraceDelta {
        y.copy_from_slice(x);
        backward(l, m, w, y);
        Some(gram(y, m, r, b))
    } else {
        None
    };
    let mut a_mat = vec![0.0; r * r];
    for j in 0..b {
        for p in 0..r {
            for q in 0..=p {
                let v = s * gw[(p * (p + 1) / 2 + q) * b + j] + if p == q { 1.0 } else { 0.0 };
                a_mat[p * r + q] = v;
                a_mat[q * r + p] = v;
            }
        }
        out[j] = match &gv {
            None => small_cholesky(&mut a_mat, r),
            Some(gv) => small_cholesky(&mut a_mat, r)
                .map(|_| -s * trace_inv_times(&a_mat, r, |p, q| gv[(p * (p + 1) / 2 + q) * b + j])),
        };
    }
}

/// X ← L⁻¹X (L packed lower, X m × w row-major): row i of X minus L_ik·(row k), k < i.
#[inline(always)]
fn forward(l: &[f64], m: usize, w: usize, x: &mut [f64]) {
    for i in 0..m {
        let (done, rest) = x.split_at_mut(i * w);
        let xi = &mut rest[..w];
        let oi = row_offset(i);
        for k in 0..i {
            let f = l[oi + k];
            let xk = &done[k * w..(k + 1) * w];
            for (a, b) in xi.iter_mut().zip(xk) {
                *a -= f * b;
            }
        }
        let inv = 1.0 / l[oi + i];
        xi.iter_mut().for_each(|v| *v *= inv);
    }
}

/// Y ← L⁻ᵀY: rows from the last, row i minus L_ki·(row k), k > i.
#[inline(always)]
fn backward(l: &[f64], m: usize, w: usize, y: &mut [f64]) {
    for i in (0..m).rev() {
        let (head, tail) = y.split_at_mut((i + 1) * w);
        let yi = &mut head[i * w..];
        for k in (i + 1)..m {
            let f = l[row_offset(k) + i];
            let yk = &tail[(k - i - 1) * w..(k - i) * w];
            for (a, b) in yi.iter_mut().zip(yk) {
                *a -= f * b;
            }
        }
        let inv = 1.0 / l[row_offset(i) + i];
        yi.iter_mut().for_each(|v| *v *= inv);
    }
}

/// Per candidate j the packed r × r Gram matrix of its r columns: entry (p, q ≤ p) of
/// candidate j at `(p(p+1)/2 + q)·b + j`.
#[inline(always)]
fn gram(x: &[f64], m: usize, r: usize, b: usize) -> Vec<f64> {
    let w = r * b;
    let mut g = vec![0.0; r * (r + 1) / 2 * b];
    for i in 0..m {
        let row = &x[i * w..(i + 1) * w];
        for p in 0..r {
            for q in 0..=p {
                let acc = &mut g[(p * (p + 1) / 2 + q) * b..][..b];
                let (xp, xq) = (&row[p * b..(p + 1) * b], &row[q * b..(q + 1) * b]);
                for ((a, u), v) in acc.iter_mut().zip(xp).zip(xq) {
                    *a += u * v;
                }
            }
        }
    }
    g
}

/// In-place Cholesky A = R Rᵀ of a dense r × r SPD matrix (lower triangle of `a` receives
/// R); ln det A, or None when A is not positive definite.
fn small_cholesky(a: &mut [f64], r: usize) -> Option<f64> {
    let mut logdet = 0.0;
    for j in 0..r {
        let mut d = a[j * r + j];
        for k in 0..j {
            d -= a[j * r + k] * a[j * r + k];
        }
        if !(d > 0.0) {
            return None;
        }
        let d = d.sqrt();
        a[j * r + j] = d;
        logdet += 2.0 * d.ln();
        for i in (j + 1)..r {
            let mut t = a[i * r + j];
            for k in 0..j {
                t -= a[i * r + k] * a[j * r + k];
            }
            a[i * r + j] = t / d;
        }
    }
    Some(logdet)
}

/// trace(A⁻¹B) for A = R Rᵀ (R in the lower triangle of `rf`) and symmetric B given by
/// `bq(p, q)` for q ≤ p: trace(A⁻¹B) = trace(R⁻¹ B R⁻ᵀ) = trace(R⁻¹ Cᵀ) with C = R⁻¹B.
fn trace_inv_times(rf: &[f64], r: usize, bq: impl Fn(usize, usize) -> f64) -> f64 {
    // C = R⁻¹ B, column by column (forward substitution).
    let mut c = vec![0.0; r * r];
    for col in 0..r {
        for i in 0..r {
            let bij = if i >= col { bq(i, col) } else { bq(col, i) };
            let mut t = bij;
            for k in 0..i {
                t -= rf[i * r + k] * c[k * r + col];
            }
            c[i * r + col] = t / rf[i * r + i];
        }
    }
    // D = R⁻¹ Cᵀ, column by column; the trace is Σ D_ii.
    let mut total = 0.0;
    let mut d = vec![0.0; r * r];
    for col in 0..r {
        for i in 0..r {
            let mut t = c[col * r + i];
            for k in 0..i {
                t -= rf[i * r + k] * d[k * r + col];
            }
            d[i * r + col] = t / rf[i * r + i];
        }
        total += d[col * r + col];
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::select::update::Cholesky;
    use crate::testkit::pool;

    #[test]
    fn batched_scores_match_the_per_candidate_updates() {
        let p = pool(90, 4);
        let set: Vec<usize> = (0..20).collect();
        let mut info = p.new_info();
        p.sum_info(&set, &mut info);
        let chol = Cholesky::new(&info, p.m).unwrap();
        let cands: Vec<usize> = (0..90).collect();
        let mut w = vec![0.0; 2 * p.rows * p.m + p.rows * p.rows];
        for s in [1.0, -1.0] {
            let ld = scores(&p, chol.factor(), &cands, s, Score::LogDetRatio);
            let tr = scores(&p, chol.factor(), &cands, s, Score::TraceDelta);
            for (j, &c) in cands.iter().enumerate() {
                let a = chol.lemma_logdet_ratio(p.k_of(c), s, &mut w);
                let b = chol.woodbury_trace_delta(p.k_of(c), s, &mut w);
                assert_eq!(ld[j].is_some(), a.is_some(), "{s} {c}");
                if let (Some(x), Some(y)) = (ld[j], a) {
                    assert!((x - y).abs() <= 1e-10 * (1.0 + y.abs()), "{s} {c}: {x} vs {y}");
                }
                if let (Some(x), Some(y)) = (tr[j], b) {
                    assert!((x - y).abs() <= 1e-9 * y.abs().max(1e-300), "{s} {c}: {x} vs {y}");
                }
            }
        }
    }
}
