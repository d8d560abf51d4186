//! Packed symmetric linear algebra for the information matrices: storage (lower triangle by
//! rows), Cholesky log-determinant and inverse trace, Householder tridiagonalisation with
//! Laguerre iteration for the extreme eigenvalues and their eigenvectors. Pure math.

/// Number of stored values of a packed symmetric m × m matrix (lower triangle by rows).
pub const fn packed_len(m: usize) -> usize {
    m * (m + 1) / 2
}

/// Offset of row i in a packed lower triangle: element (i, j ≤ i) is at `row_offset(i) + j`.
#[inline]
pub const fn row_offset(i: usize) -> usize {
    i * (i + 1) / 2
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
    pub(crate) sum: Vec<f64>,
    pub(crate) a: Vec<f64>,
    pub(crate) d: Vec<f64>,
    pub(crate) e: Vec<f64>,
    pub(crate) v: Vec<f64>,
    pub(crate) w: Vec<f64>,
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
