//! Observability indices of a pose set (paper eqs. 13–18) computed from information matrices.
//!
//! For a set of L poses with stacked reduced identification Jacobian A (6L × m), the
//! singular values σ1 ≥ … ≥ σm of A are the square roots of the eigenvalues of the
//! information matrix M = AᵀA = Σ_p K_pᵀ K_p. poecal precomputes G_p = K_pᵀ K_p once per
//! candidate pose ([`InfoPool`]), sums L of them per set and reads the indices from the
//! m × m sum (Cholesky log-determinant for O1, Householder tridiagonalisation + Sturm
//! Laguerre iteration for the extreme eigenvalues), never from an SVD of the 6L × m stack.
//!
//! Column scaling: `none` (the paper) mixes metres (translational components of δp) and
//! radians (rotational ones) as they are, so the indices depend on the unit of length;
//! `unit` scales every column of K to unit norm over the candidate pool, which makes the
//! indices unit-free (columns then measure relative sensitivity).

use crate::identification::{ParameterSet, jacobian_into};
use crate::model::Model;
use rayon::prelude::*;

/// Errors of index and pool construction.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ObservabilityError {
    #[error("unknown observability index '{0}': use one of O1, O2, O3, O4, O5 (or D, G, E, A, A-true)")]
    UnknownIndex(String),
    #[error("unknown column scaling '{0}': use 'none' or 'unit'")]
    UnknownScaling(String),
    #[error("pose {pose_id} (pool row {row}): joint value {col} is not finite")]
    NonFinite { pose_id: i64, row: usize, col: usize },
    #[error("pose {pose_id} (pool row {row}): {got} joint values, the model has {expected}")]
    JointCount {
        pose_id: i64,
        row: usize,
        got: usize,
        expected: usize,
    },
}

/// An observability index.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Index {
    /// O1 = (σ1 σ2 … σm)^(1/m) / √L (eq. 15, "D-optimality").
    O1,
    /// O2 = σmin / σmax (eq. 16, "G-optimality").
    O2,
    /// O3 = σmin (eq. 17, "E-optimality").
    O3,
    /// O4 = σmin² / σmax (eq. 18, "A-optimality"; the noise amplification index).
    O4,
    /// O5 = 1 / Σ σi⁻² (true A-optimality; not in the paper).
    O5,
}

impl Index {
    pub const ALL: [Index; 5] = [Index::O1, Index::O2, Index::O3, Index::O4, Index::O5];

    /// The O-number, e.g. "O2".
    pub fn name(self) -> &'static str {
        match self {
            Index::O1 => "O1",
            Index::O2 => "O2",
            Index::O3 => "O3",
            Index::O4 => "O4",
            Index::O5 => "O5",
        }
    }

    /// The paper's label for the index.
    pub fn paper_label(self) -> &'static str {
        match self {
            Index::O1 => "D-optimality",
            Index::O2 => "G-optimality",
            Index::O3 => "E-optimality",
            Index::O4 => "A-optimality (paper; noise amplification)",
            Index::O5 => "A-optimality (true; not in the paper)",
        }
    }

    /// Index from the eigenvalues of M: λ_min, λ_max and (for O1, O5) log det M and
    /// trace(M⁻¹). `l` is the number of poses.
    fn value_from_parts(self, lmin: f64, lmax: f64, logdet: f64, tr_inv: f64, m: usize, l: usize) -> f64 {
        if !(lmin > 0.0) {
            return 0.0;
        }
        match self {
            Index::O1 => (logdet / (2.0 * m as f64)).exp() / (l as f64).sqrt(),
            Index::O2 => (lmin / lmax).sqrt(),
            Index::O3 => lmin.sqrt(),
            Index::O4 => lmin / lmax.sqrt(),
            Index::O5 => 1.0 / tr_inv,
        }
    }

    /// Index from singular values (any order) of the stacked Jacobian of `l` poses.
    pub fn from_singular_values(self, sv: &[f64], l: usize) -> f64 {
        let m = sv.len();
        let smin = sv.iter().cloned().fold(f64::INFINITY, f64::min);
        let smax = sv.iter().cloned().fold(0.0, f64::max);
        if !(smin > 0.0) {
            return 0.0;
        }
        match self {
            Index::O1 => (sv.iter().map(|s| s.ln()).sum::<f64>() / m as f64).exp() / (l as f64).sqrt(),
            Index::O2 => smin / smax,
            Index::O3 => smin,
            Index::O4 => smin * smin / smax,
            Index::O5 => 1.0 / sv.iter().map(|s| 1.0 / (s * s)).sum::<f64>(),
        }
    }
}

impl std::str::FromStr for Index {
    type Err = ObservabilityError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_uppercase().as_str() {
            "O1" | "D" | "D-OPTIMALITY" => Ok(Index::O1),
            "O2" | "G" | "G-OPTIMALITY" => Ok(Index::O2),
            "O3" | "E" | "E-OPTIMALITY" => Ok(Index::O3),
            "O4" | "A" | "A-OPTIMALITY" => Ok(Index::O4),
            "O5" | "A-TRUE" => Ok(Index::O5),
            _ => Err(ObservabilityError::UnknownIndex(s.to_string())),
        }
    }
}

impl std::fmt::Display for Index {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Column scaling of the identification Jacobian.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ColumnScaling {
    /// Columns as they are (metres and radians mixed), as in the paper.
    #[default]
    None,
    /// Every column scaled to unit norm over the candidate pool.
    Unit,
}

impl ColumnScaling {
    pub fn name(self) -> &'static str {
        match self {
            ColumnScaling::None => "none",
            ColumnScaling::Unit => "unit",
        }
    }
}

impl std::str::FromStr for ColumnScaling {
    type Err = ObservabilityError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "none" => Ok(ColumnScaling::None),
            "unit" => Ok(ColumnScaling::Unit),
            _ => Err(ObservabilityError::UnknownScaling(s.to_string())),
        }
    }
}

/// Number of stored values of a packed symmetric m × m matrix (lower triangle by rows).
pub const fn packed_len(m: usize) -> usize {
    m * (m + 1) / 2
}

/// Offset of row i in a packed lower triangle: element (i, j ≤ i) is at `row_offset(i) + j`.
#[inline]
pub const fn row_offset(i: usize) -> usize {
    i * (i + 1) / 2
}

/// Candidate poses with their reduced Jacobians K_p (6 × m, row-major) and information
/// matrices G_p = K_pᵀ K_p (symmetric m × m, packed lower triangle by rows).
#[derive(Clone, Debug)]
pub struct InfoPool {
    pub m: usize,
    pub pose_ids: Vec<i64>,
    /// K_p, 6·m values per candidate.
    pub k: Vec<f64>,
    /// G_p, `packed_len(m)` values per candidate.
    pub info: Vec<f64>,
    /// The scale applied to each column (1 for `ColumnScaling::None`).
    pub column_scale: Vec<f64>,
}

impl InfoPool {
    /// Builds the pool: reduced K_p of every joint vector at the model, optional column scaling.
    pub fn new(
        model: &Model,
        pose_ids: &[i64],
        qs: &[Vec<f64>],
        scaling: ColumnScaling,
    ) -> Result<InfoPool, ObservabilityError> {
        let n = model.n_joints();
        for (row, (q, id)) in qs.iter().zip(pose_ids).enumerate() {
            if q.len() != n {
                return Err(ObservabilityError::JointCount {
                    pose_id: *id,
                    row,
                    got: q.len(),
                    expected: n,
                });
            }
            if let Some(col) = q.iter().position(|x| !x.is_finite()) {
                return Err(ObservabilityError::NonFinite {
                    pose_id: *id,
                    row,
                    col: col + 1,
                });
            }
        }
        let params = ParameterSet::identifiable(model);
        let m = params.len();
        let mut k = vec![0.0; 6 * m * qs.len()];
        k.par_chunks_mut(6 * m)
            .zip(qs.par_iter())
            .for_each(|(out, q)| jacobian_into(model, q, &params, out));
        let mut column_scale = vec![1.0; m];
        if scaling == ColumnScaling::Unit {
            let mut ss = vec![0.0; m];
            for kp in k.chunks(6 * m) {
                for r in 0..6 {
                    for c in 0..m {
                        ss[c] += kp[r * m + c] * kp[r * m + c];
                    }
                }
            }
            for c in 0..m {
                column_scale[c] = if ss[c] > 0.0 { 1.0 / ss[c].sqrt() } else { 1.0 };
            }
            for kp in k.chunks_mut(6 * m) {
                for r in 0..6 {
                    for c in 0..m {
                        kp[r * m + c] *= column_scale[c];
                    }
                }
            }
        }
        let pl = packed_len(m);
        let mut info = vec![0.0; pl * qs.len()];
        info.par_chunks_mut(pl)
            .zip(k.par_chunks(6 * m))
            .for_each(|(g, kp)| {
                for i in 0..m {
                    for j in 0..=i {
                        let mut s = 0.0;
                        for r in 0..6 {
                            s += kp[r * m + i] * kp[r * m + j];
                        }
                        g[row_offset(i) + j] = s;
                    }
                }
            });
        Ok(InfoPool {
            m,
            pose_ids: pose_ids.to_vec(),
            k,
            info,
            column_scale,
        })
    }

    pub fn len(&self) -> usize {
        self.pose_ids.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pose_ids.is_empty()
    }

    /// G_p of candidate `p` (packed).
    pub fn info_of(&self, p: usize) -> &[f64] {
        let pl = packed_len(self.m);
        &self.info[p * pl..(p + 1) * pl]
    }

    /// A zeroed packed m × m buffer.
    pub fn new_info(&self) -> Vec<f64> {
        vec![0.0; packed_len(self.m)]
    }

    /// K_p of candidate `p` (6 × m row-major).
    pub fn k_of(&self, p: usize) -> &[f64] {
        let n = 6 * self.m;
        &self.k[p * n..(p + 1) * n]
    }

    /// M = Σ_{p ∈ set} G_p into `out` (packed).
    pub fn sum_info(&self, set: &[usize], out: &mut [f64]) {
        out.fill(0.0);
        for &p in set {
            add_assign(out, self.info_of(p), 1.0);
        }
    }

    /// Index value of a set (by summing information matrices).
    pub fn index_of(&self, set: &[usize], index: Index, ws: &mut Workspace) -> f64 {
        let mut m_buf = std::mem::take(&mut ws.sum);
        self.sum_info(set, &mut m_buf);
        let v = index_of_info(&m_buf, self.m, set.len(), index, ws);
        ws.sum = m_buf;
        v
    }

    /// Stacked K of a set (6L × m row-major), for reference computations.
    pub fn stacked(&self, set: &[usize]) -> nalgebra::DMatrix<f64> {
        let m = self.m;
        let mut data = Vec::with_capacity(6 * m * set.len());
        for &p in set {
            data.extend_from_slice(self.k_of(p));
        }
        nalgebra::DMatrix::from_row_slice(6 * set.len(), m, &data)
    }
}

/// a += s · b.
#[inline]
pub fn add_assign(a: &mut [f64], b: &[f64], s: f64) {
    for (x, y) in a.iter_mut().zip(b) {
        *x += s * y;
    }
}

/// Scratch buffers of index evaluation (one per thread).
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    sum: Vec<f64>,
    a: Vec<f64>,
    d: Vec<f64>,
    e: Vec<f64>,
    v: Vec<f64>,
    w: Vec<f64>,
}

impl Workspace {
    pub fn new(m: usize) -> Self {
        Workspace {
            sum: vec![0.0; packed_len(m)],
            a: vec![0.0; packed_len(m)],
            d: vec![0.0; m],
            e: vec![0.0; m],
            v: vec![0.0; m],
            w: vec![0.0; m],
        }
    }
}

/// Index of a set with information matrix `info` (packed symmetric m × m) and `l` poses.
pub fn index_of_info(info: &[f64], m: usize, l: usize, index: Index, ws: &mut Workspace) -> f64 {
    match index {
        Index::O1 => match cholesky_logdet(info, m, &mut ws.a) {
            Some(ld) => index.value_from_parts(1.0, 1.0, ld, 0.0, m, l),
            None => 0.0,
        },
        Index::O5 => match cholesky_trace_inverse(info, m, &mut ws.a, &mut ws.v) {
            Some(t) => index.value_from_parts(1.0, 1.0, 0.0, t, m, l),
            None => 0.0,
        },
        _ => {
            let (lmin, lmax) = extreme_eigenvalues(info, m, ws);
            index.value_from_parts(lmin, lmax, 0.0, 0.0, m, l)
        }
    }
}

/// Cholesky factor of packed `a` into packed `l` (lower, by rows); false if not positive
/// definite.
fn cholesky(a: &[f64], m: usize, l: &mut [f64]) -> bool {
    let pl = packed_len(m);
    l[..pl].copy_from_slice(&a[..pl]);
    for i in 0..m {
        let oi = row_offset(i);
        let (before, rest) = l.split_at_mut(oi);
        let row_i = &mut rest[..=i];
        for j in 0..i {
            let oj = row_offset(j);
            let s = row_i[j] - dot(&row_i[..j], &before[oj..oj + j]);
            row_i[j] = s / before[oj + j];
        }
        let d = row_i[i] - dot(&row_i[..i], &row_i[..i]);
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        row_i[i] = d.sqrt();
    }
    true
}

/// log det of a packed symmetric positive-definite matrix by Cholesky: 2 Σ ln L_ii.
/// `scratch` receives the packed factor.
pub fn cholesky_logdet(a: &[f64], m: usize, scratch: &mut Vec<f64>) -> Option<f64> {
    scratch.resize(packed_len(m), 0.0);
    if !cholesky(a, m, scratch) {
        return None;
    }
    Some(2.0 * (0..m).map(|i| scratch[row_offset(i) + i].ln()).sum::<f64>())
}

/// trace(A⁻¹) = ‖L⁻¹‖_F² by Cholesky: the rows of X = L⁻¹ (packed) come from
/// X_i = (e_i − Σ_{k<i} L_ik X_k) / L_ii, row operations that vectorise.
pub fn cholesky_trace_inverse(
    a: &[f64],
    m: usize,
    scratch: &mut Vec<f64>,
    col: &mut Vec<f64>,
) -> Option<f64> {
    let pl = packed_len(m);
    scratch.resize(pl, 0.0);
    col.resize(pl, 0.0);
    if !cholesky(a, m, scratch) {
        return None;
    }
    let (l, x) = (&scratch[..], &mut col[..]);
    let mut total = 0.0;
    for i in 0..m {
        let oi = row_offset(i);
        let (done, rest) = x.split_at_mut(oi);
        let row = &mut rest[..=i];
        row.fill(0.0);
        row[i] = 1.0;
        for k in 0..i {
            let lik = l[oi + k];
            let ok = row_offset(k);
            for (r, xk) in row[..=k].iter_mut().zip(&done[ok..ok + k + 1]) {
                *r -= lik * xk;
            }
        }
        let inv = 1.0 / l[oi + i];
        for r in row.iter_mut() {
            *r *= inv;
        }
        total += dot(row, row);
    }
    Some(total)
}

/// Smallest and largest eigenvalue of a packed symmetric matrix: Householder
/// tridiagonalisation (eigenvalues only, on the packed lower triangle), then Laguerre's
/// iteration on the characteristic polynomial of the tridiagonal matrix from outside the
/// Gershgorin interval (monotone and cubically convergent for a real-rooted polynomial).
pub fn extreme_eigenvalues(info: &[f64], m: usize, ws: &mut Workspace) -> (f64, f64) {
    let pl = packed_len(m);
    ws.a.resize(pl, 0.0);
    ws.d.resize(m, 0.0);
    ws.e.resize(m, 0.0);
    ws.v.resize(m, 0.0);
    ws.w.resize(m, 0.0);
    ws.a.copy_from_slice(&info[..pl]);
    tridiagonalize_packed(&mut ws.a, m, &mut ws.d, &mut ws.e, &mut ws.v, &mut ws.w);
    let (d, e) = (&ws.d[..m], &ws.e[..m]);
    // Start points outside the spectrum: M is positive semi-definite, so 0 bounds λ_min
    // from below; the Gershgorin bound and ‖T‖_F bound λ_max from above.
    let mut hi = f64::NEG_INFINITY;
    let mut frob2 = 0.0;
    for i in 0..m {
        let r = e[i].abs() + if i > 0 { e[i - 1].abs() } else { 0.0 };
        hi = hi.max(d[i] + r);
        frob2 += d[i] * d[i] + 2.0 * e[i] * e[i];
    }
    let hi = hi.min(frob2.sqrt());
    let pad = 1e-12 * hi.abs().max(f64::MIN_POSITIVE);
    let lmin = if sturm_count(d, e, -pad) == 0 {
        laguerre_extreme(d, e, -pad, hi)
    } else {
        // An eigenvalue below zero: the set is (numerically) rank-deficient.
        -pad
    };
    let lmax = laguerre_extreme(d, e, hi + pad, hi);
    (lmin, lmax)
}

/// Solves L Lᵀ x = b in place for a packed Cholesky factor L.
fn cholesky_solve(l: &[f64], m: usize, x: &mut [f64]) {
    for i in 0..m {
        let oi = row_offset(i);
        let s = x[i] - dot(&l[oi..oi + i], &x[..i]);
        x[i] = s / l[oi + i];
    }
    for i in (0..m).rev() {
        let mut s = x[i];
        for k in (i + 1)..m {
            s -= l[row_offset(k) + i] * x[k];
        }
        x[i] = s / l[row_offset(i) + i];
    }
}

/// Unit eigenvectors (u, w) of the smallest and largest eigenvalue of a packed symmetric
/// matrix, by shifted inverse iteration at the eigenvalues of [`extreme_eigenvalues`]
/// (shift δ = 1e-8·λ_max outside the spectrum, so each shifted matrix is positive
/// definite). Approximate vectors are fine for Rayleigh-quotient bounds: any unit vector
/// gives a valid bound. None when a shifted factorisation fails.
pub fn extreme_eigenvectors(a: &[f64], m: usize, ws: &mut Workspace) -> Option<(Vec<f64>, Vec<f64>)> {
    let (lmin, lmax) = extreme_eigenvalues(a, m, ws);
    let delta = 1e-8 * lmax.abs().max(f64::MIN_POSITIVE);
    let pl = packed_len(m);
    let mut shifted = a[..pl].to_vec();
    let mut l = vec![0.0; pl];
    let mut vectors = Vec::with_capacity(2);
    for (sign, shift) in [(1.0, lmin - delta), (-1.0, lmax + delta)] {
        // sign·(A − shift·I) is positive definite.
        for i in 0..m {
            let oi = row_offset(i);
            for j in 0..=i {
                shifted[oi + j] = sign * a[oi + j];
            }
            shifted[oi + i] -= sign * shift;
        }
        if !cholesky(&shifted, m, &mut l) {
            return None;
        }
        let mut x: Vec<f64> = (0..m).map(|i| 1.0 + 0.01 * i as f64).collect();
        for _ in 0..3 {
            cholesky_solve(&l, m, &mut x);
            let n = x.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !(n > 0.0 && n.is_finite()) {
                return None;
            }
            x.iter_mut().for_each(|v| *v /= n);
        }
        vectors.push(x);
    }
    let w = vectors.pop()?;
    let u = vectors.pop()?;
    Some((u, w))
}

/// y = A x for a packed symmetric A.
pub fn packed_matvec(a: &[f64], m: usize, x: &[f64], y: &mut [f64]) {
    y[..m].fill(0.0);
    for i in 0..m {
        let row = &a[row_offset(i)..row_offset(i) + i + 1];
        let (off, diag) = row.split_at(i);
        y[i] += dot(off, &x[..i]) + diag[0] * x[i];
        let xi = x[i];
        for (yj, r) in y[..i].iter_mut().zip(off) {
            *yj += r * xi;
        }
    }
}

/// Number of eigenvalues of the tridiagonal (d, e) below x (Sturm sequence count).
fn sturm_count(d: &[f64], e: &[f64], x: f64) -> usize {
    let mut count = 0;
    let mut q = 1.0;
    for i in 0..d.len() {
        let b = if i > 0 { e[i - 1] * e[i - 1] } else { 0.0 };
        q = d[i] - x - if i > 0 { b / q } else { 0.0 };
        if q == 0.0 {
            q = -f64::EPSILON * (d[i].abs() + x.abs()).max(f64::MIN_POSITIVE);
        }
        if q < 0.0 {
            count += 1;
        }
    }
    count
}

/// Dot product with four accumulators (lets the compiler vectorise the reduction).
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// Reduces a packed symmetric matrix (lower triangle by rows, destroyed) to tridiagonal
/// form: diagonal `d`, off-diagonal `e` (e[i] couples i and i+1, e[m-1] = 0). Householder
/// reflections H = I − β v vᵀ applied as A ← A − v wᵀ − w vᵀ, w = p − (β/2)(pᵀv) v,
/// p = β A v, touching only the lower triangle (as LAPACK's dsytd2).
fn tridiagonalize_packed(
    a: &mut [f64],
    m: usize,
    d: &mut [f64],
    e: &mut [f64],
    v: &mut [f64],
    w: &mut [f64],
) {
    for k in 0..m.saturating_sub(2) {
        let t0 = k + 1; // first row/column of the trailing block
        let n = m - t0;
        let mut norm2 = 0.0;
        for i in 0..n {
            let x = a[row_offset(t0 + i) + k];
            v[i] = x;
            norm2 += x * x;
        }
        d[k] = a[row_offset(k) + k];
        let norm = norm2.sqrt();
        if norm == 0.0 {
            e[k] = 0.0;
            continue;
        }
        let alpha = if v[0] > 0.0 { -norm } else { norm };
        e[k] = alpha;
        v[0] -= alpha;
        let vnorm2 = 2.0 * (norm2 - alpha * (v[0] + alpha));
        if !(vnorm2 > 0.0) {
            continue;
        }
        let beta = 2.0 / vnorm2;
        let (v, w) = (&mut v[..n], &mut w[..n]);
        // p = A_t v using the lower triangle: row i contributes dot(row, v) to p_i and
        // row · v_i to p_j, j < i.
        w.fill(0.0);
        for i in 0..n {
            let start = row_offset(t0 + i) + t0;
            let row = &a[start..start + i + 1];
            let vi = v[i];
            let (off, diag) = row.split_at(i);
            let (wl, wr) = w.split_at_mut(i);
            for (wj, r) in wl.iter_mut().zip(off) {
                *wj += r * vi;
            }
            wr[0] += dot(off, &v[..i]) + diag[0] * vi;
        }
        let mut pv = 0.0;
        for i in 0..n {
            w[i] *= beta;
            pv += w[i] * v[i];
        }
        let kk = 0.5 * beta * pv;
        for i in 0..n {
            w[i] -= kk * v[i];
        }
        for i in 0..n {
            let start = row_offset(t0 + i) + t0;
            let row = &mut a[start..start + i + 1];
            let (vi, wi) = (v[i], w[i]);
            for ((r, vj), wj) in row.iter_mut().zip(&v[..=i]).zip(&w[..=i]) {
                *r -= vi * wj + wi * vj;
            }
        }
    }
    if m >= 2 {
        d[m - 2] = a[row_offset(m - 2) + m - 2];
        e[m - 2] = a[row_offset(m - 1) + m - 2];
    }
    d[m - 1] = a[row_offset(m - 1) + m - 1];
    e[m - 1] = 0.0;
}

/// p'/p and p''/p of p(x) = det(T − x I) for the tridiagonal (d, e), by the three-term
/// recurrences of p, p', p'' (rescaled to stay in range).
fn char_poly_ratios(d: &[f64], e: &[f64], x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0f64, d[0] - x);
    let (mut dp0, mut dp1) = (0.0f64, -1.0f64);
    let (mut ddp0, mut ddp1) = (0.0f64, 0.0f64);
    for i in 1..d.len() {
        let a = d[i] - x;
        let b = e[i - 1] * e[i - 1];
        let p2 = a * p1 - b * p0;
        let dp2 = a * dp1 - p1 - b * dp0;
        let ddp2 = a * ddp1 - 2.0 * dp1 - b * ddp0;
        p0 = p1;
        p1 = p2;
        dp0 = dp1;
        dp1 = dp2;
        ddp0 = ddp1;
        ddp1 = ddp2;
        let s = p1.abs().max(dp1.abs()).max(ddp1.abs());
        if s > 1e100 || (s < 1e-100 && s > 0.0) {
            let k = 1.0 / s;
            p0 *= k;
            p1 *= k;
            dp0 *= k;
            dp1 *= k;
            ddp0 *= k;
            ddp1 *= k;
        }
    }
    (dp1 / p1, ddp1 / p1)
}

/// The eigenvalue of the tridiagonal (d, e) nearest to `x0`, where `x0` lies outside the
/// spectrum (below it for λ_min, above for λ_max); `span` is the Gershgorin width.
fn laguerre_extreme(d: &[f64], e: &[f64], x0: f64, span: f64) -> f64 {
    let n = d.len() as f64;
    let mut x = x0;
    for _ in 0..100 {
        let (g, h2) = char_poly_ratios(d, e, x);
        if !g.is_finite() {
            break; // x is (numerically) an eigenvalue
        }
        let h = g * g - h2;
        let sq = ((n - 1.0) * (n * h - g * g)).max(0.0).sqrt();
        let denom = if g >= 0.0 { g + sq } else { g - sq };
        if denom == 0.0 {
            break;
        }
        let step = n / denom;
        x -= step;
        if step.abs() <= 4.0 * f64::EPSILON * (x.abs() + 1e-3 * span) {
            break;
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identification::tests::pa10;
    use crate::sim;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    pub(crate) fn pool(n: usize, seed: u64, scaling: ColumnScaling) -> InfoPool {
        let model = pa10();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let home = sim::paper_home_pose();
        let qs: Vec<Vec<f64>> = (0..n)
            .map(|_| sim::random_joints_near(&mut rng, &model, &home, 15f64.to_radians()))
            .collect();
        let ids: Vec<i64> = (0..n as i64).collect();
        InfoPool::new(&model, &ids, &qs, scaling).unwrap()
    }

    #[test]
    fn indices_match_direct_svd_of_the_stack() {
        for scaling in [ColumnScaling::None, ColumnScaling::Unit] {
            let p = pool(200, 3, scaling);
            let mut rng = ChaCha8Rng::seed_from_u64(4);
            let mut ws = Workspace::new(p.m);
            for l in [6usize, 10, 20, 50] {
                let set: Vec<usize> = rand::seq::index::sample(&mut rng, p.len(), l).into_vec();
                let sv = p.stacked(&set).singular_values();
                for idx in Index::ALL {
                    let direct = idx.from_singular_values(sv.as_slice(), l);
                    let fast = p.index_of(&set, idx, &mut ws);
                    assert!(
                        (direct - fast).abs() <= 1e-9 * direct.abs().max(1e-300),
                        "{idx} L={l} {scaling:?}: svd {direct} vs info {fast}"
                    );
                }
            }
        }
    }

    #[test]
    fn rank_deficient_sets_score_zero() {
        let p = pool(20, 5, ColumnScaling::None);
        let mut ws = Workspace::new(p.m);
        // 5 poses: 30 rows < 34 parameters.
        for idx in Index::ALL {
            assert_eq!(p.index_of(&[0, 1, 2, 3, 4], idx, &mut ws), 0.0, "{idx}");
        }
    }

    #[test]
    fn eigenvalues_of_random_symmetric_matrices() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for m in [1usize, 2, 3, 7, 34] {
            let b = nalgebra::DMatrix::from_fn(m, m, |_, _| rng.random_range(-1.0..1.0));
            let a = &b * b.transpose();
            let eig = a.clone().symmetric_eigenvalues();
            let lmin = eig.iter().cloned().fold(f64::INFINITY, f64::min);
            let lmax = eig.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let mut data = vec![0.0; packed_len(m)];
            for i in 0..m {
                for j in 0..=i {
                    data[row_offset(i) + j] = a[(i, j)];
                }
            }
            let mut ws = Workspace::new(m);
            let (fmin, fmax) = extreme_eigenvalues(&data, m, &mut ws);
            assert!((fmin - lmin).abs() < 1e-10 * lmax, "m={m}: {fmin} vs {lmin}");
            assert!((fmax - lmax).abs() < 1e-10 * lmax, "m={m}: {fmax} vs {lmax}");
        }
    }

    #[test]
    fn index_names_parse() {
        assert_eq!("o2".parse::<Index>().unwrap(), Index::O2);
        assert_eq!("G".parse::<Index>().unwrap(), Index::O2);
        let err = "O9".parse::<Index>().unwrap_err();
        assert!(err.to_string().contains("O9"));
        assert!("bogus".parse::<ColumnScaling>().is_err());
    }
}
