//! Compliance columns in an information pool ([`super::InfoPool::for_kind`] with
//! [`crate::measurement::Measure::compliance`]): their unit, and which of them the pool can
//! tell from the geometry.

/// How much a compliance column may worsen the pool's σ_min/σ_max against the geometry's
/// alone and still be kept ([`without_dependent_compliance`]).
const COMPLIANCE_CONDITION: f64 = 1e-3;

/// The stacked pool `k` (`n_rows` × `m`, row-major) without the compliance columns
/// (`first..end`) the pool can hardly tell from the geometry (a joint whose torque barely
/// varies, or varies like another's): a column is kept when σ_min/σ_max with it stays above
/// [`COMPLIANCE_CONDITION`] times the geometry's. Otherwise that one weak direction would
/// be all that G- and E-optimality see (the 23-pose 6R set's O2 fell from 0.034 to 3.5e-6),
/// where the fit's prior holds such a compliance anyway. Returns the pool and its column
/// count.
pub(super) fn without_dependent_compliance(
    k: Vec<f64>,
    n_rows: usize,
    m: usize,
    first: usize,
    end: usize,
) -> (Vec<f64>, usize) {
    if first == end || n_rows == 0 {
        return (k, m);
    }
    let all = nalgebra::DMatrix::from_row_slice(n_rows, m, &k);
    let ratio = |cols: &[usize]| {
        let sv = all.select_columns(cols.iter()).singular_values();
        if sv.max() > 0.0 { sv.min() / sv.max() } else { 0.0 }
    };
    let mut keep: Vec<usize> = (0..first).collect();
    let geometry = ratio(&keep);
    for c in first..end {
        let mut cols = keep.clone();
        cols.push(c);
        if ratio(&cols) >= COMPLIANCE_CONDITION * geometry {
            keep.push(c);
        }
    }
    keep.extend(end..m);
    if keep.len() == m {
        return (k, m);
    }
    let kept = all.select_columns(keep.iter());
    let mut out = Vec::with_capacity(n_rows * keep.len());
    for r in 0..n_rows {
        out.extend(kept.row(r).iter());
    }
    (out, keep.len())
}

/// The unit of a compliance column in an information pool: the prior's default 1σ
/// ([`crate::measurement::prior::Prior`], rad/(N·m)).
pub(super) const COMPLIANCE_UNIT: f64 = 1e-3;
