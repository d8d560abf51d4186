//! Observability indices of a pose set (paper eqs. 13–18) computed from information matrices.
//!
//! For a set of L poses with stacked reduced identification Jacobian A (rL × m: r rows per
//! pose, 6 for the paper's K and the 6D kinds, 3 per point, see [`InfoPool::for_kind`]), the
//! singular values σ1 ≥ … ≥ σm of A are the square roots of the eigenvalues of the
//! information matrix M = AᵀA = Σ_p K_pᵀ K_p. poecal precomputes G_p = K_pᵀ K_p once per
//! candidate pose ([`InfoPool`]), sums L of them per set and reads the indices from the
//! m × m sum (Cholesky log-determinant for O1, Householder tridiagonalisation + Sturm
//! Laguerre iteration for the extreme eigenvalues), never from an SVD of the rL × m stack.
//!
//! Column scaling: `none` (the paper) mixes metres (translational components of δp) and
//! radians (rotational ones) as they are, so the indices depend on the unit of length;
//! `unit` scales every column of K to unit norm over the candidate pool, which makes the
//! indices unit-free (columns then measure relative sensitivity).

mod compliance;
mod packed;

use crate::identification::{ParameterSet, jacobian_into};
use crate::measurement::{Estimate, Measure};
use crate::model::Model;
use nalgebra::Vector3;
pub use packed::{
    Workspace, add_assign, cholesky_logdet, cholesky_trace_inverse, dot, extreme_eigenvalues,
    extreme_eigenvectors, packed_len, packed_matvec, row_offset,
};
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

    /// The index from what it needs of M = AᵀA (the one place the formulas live):
    /// O1 = exp(ln det M / 2m) / √L (eq. 15), O2 = √(λmin/λmax) (eq. 16), O3 = √λmin
    /// (eq. 17), O4 = λmin/√λmax (eq. 18), O5 = 1 / trace(M⁻¹). A singular M (λmin ≤ 0, or
    /// no Cholesky factor) scores 0.
    pub fn value(self, s: Spectrum, m: usize, l: usize) -> f64 {
        match (self, s) {
            (Index::O1, Spectrum::LogDet(ld)) => (ld / (2.0 * m as f64)).exp() / (l as f64).sqrt(),
            (Index::O5, Spectrum::TraceInverse(t)) => 1.0 / t,
            (Index::O2 | Index::O3 | Index::O4, Spectrum::Extremes { lmin, .. }) if !(lmin > 0.0) => 0.0,
            (Index::O2, Spectrum::Extremes { lmin, lmax }) => (lmin / lmax).sqrt(),
            (Index::O3, Spectrum::Extremes { lmin, .. }) => lmin.sqrt(),
            (Index::O4, Spectrum::Extremes { lmin, lmax }) => lmin / lmax.sqrt(),
            (_, Spectrum::Singular) => 0.0,
            // A spectrum of the wrong kind for the index: see [`Index::needs`].
            (Index::O1, _) | (Index::O5, _) | (Index::O2 | Index::O3 | Index::O4, _) => f64::NAN,
        }
    }

    /// What of M the index needs.
    pub fn needs(self) -> Need {
        match self {
            Index::O1 => Need::LogDet,
            Index::O5 => Need::TraceInverse,
            Index::O2 | Index::O3 | Index::O4 => Need::Extremes,
        }
    }

    /// Index from singular values (any order) of the stacked Jacobian of `l` poses.
    pub fn from_singular_values(self, sv: &[f64], l: usize) -> f64 {
        let smin = sv.iter().cloned().fold(f64::INFINITY, f64::min);
        let smax = sv.iter().cloned().fold(0.0, f64::max);
        let s = if !(smin > 0.0) {
            Spectrum::Singular
        } else {
            match self.needs() {
                Need::LogDet => Spectrum::LogDet(2.0 * sv.iter().map(|s| s.ln()).sum::<f64>()),
                Need::TraceInverse => Spectrum::TraceInverse(sv.iter().map(|s| 1.0 / (s * s)).sum::<f64>()),
                Need::Extremes => Spectrum::Extremes {
                    lmin: smin * smin,
                    lmax: smax * smax,
                },
            }
        };
        self.value(s, sv.len(), l)
    }
}

/// What an index needs of an information matrix M.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Need {
    LogDet,
    TraceInverse,
    Extremes,
}

/// The facts of M an index is computed from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Spectrum {
    /// ln det M.
    LogDet(f64),
    /// trace(M⁻¹).
    TraceInverse(f64),
    /// The smallest and largest eigenvalue of M.
    Extremes { lmin: f64, lmax: f64 },
    /// M is not positive definite.
    Singular,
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

/// Candidate poses with their reduced Jacobian blocks K_p (r × m, row-major: r = 6 for the
/// 6D kinds, 3 for a point, 3k for k markers, rows of unseen markers zero) and information
/// matrices G_p = K_pᵀ K_p (symmetric m × m, packed lower triangle by rows).
#[derive(Clone, Debug)]
pub struct InfoPool {
    pub m: usize,
    /// Rows r of every block.
    pub rows: usize,
    pub pose_ids: Vec<i64>,
    /// K_p, r·m values per candidate.
    pub k: Vec<f64>,
    /// G_p, `packed_len(m)` values per candidate.
    pub info: Vec<f64>,
    /// The scale applied to each column (1 for `ColumnScaling::None`).
    pub column_scale: Vec<f64>,
}

/// Joint vectors checked against the model: count and finiteness.
pub fn check_joints(model: &Model, pose_ids: &[i64], qs: &[Vec<f64>]) -> Result<(), ObservabilityError> {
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
    Ok(())
}

impl InfoPool {
    /// The paper's pool: K_p of eq. (12) (the `pose_twist` kind's Jacobian, 6 rows) of every
    /// joint vector at the model, optional column scaling.
    pub fn new(
        model: &Model,
        pose_ids: &[i64],
        qs: &[Vec<f64>],
        scaling: ColumnScaling,
    ) -> Result<InfoPool, ObservabilityError> {
        check_joints(model, pose_ids, qs)?;
        let params = ParameterSet::identifiable(model);
        let m = params.len();
        let mut k = vec![0.0; 6 * m * qs.len()];
        k.par_chunks_mut(6 * m)
            .zip(qs.par_iter())
            .for_each(|(out, q)| jacobian_into(model, q, &params, out));
        Ok(InfoPool::from_blocks(6, m, pose_ids, k, scaling))
    }

    /// A pool from Jacobian blocks of `rows` × `m` (row-major, one after another).
    pub fn from_blocks(
        rows: usize,
        m: usize,
        pose_ids: &[i64],
        mut k: Vec<f64>,
        scaling: ColumnScaling,
    ) -> InfoPool {
        let rm = (rows * m).max(1);
        let mut column_scale = vec![1.0; m];
        if scaling == ColumnScaling::Unit {
            let mut ss = vec![0.0; m];
            for kp in k.chunks(rm) {
                for r in 0..rows {
                    for c in 0..m {
                        ss[c] += kp[r * m + c] * kp[r * m + c];
                    }
                }
            }
            for c in 0..m {
                column_scale[c] = if ss[c] > 0.0 { 1.0 / ss[c].sqrt() } else { 1.0 };
            }
            for kp in k.chunks_mut(rm) {
                for r in 0..rows {
                    for c in 0..m {
                        kp[r * m + c] *= column_scale[c];
                    }
                }
            }
        }
        let pl = packed_len(m);
        let mut info = vec![0.0; pl * pose_ids.len()];
        info.par_chunks_mut(pl.max(1))
            .zip(k.par_chunks(rm))
            .for_each(|(g, kp)| {
                for i in 0..m {
                    for j in 0..=i {
                        let mut s = 0.0;
                        for r in 0..rows {
                            s += kp[r * m + i] * kp[r * m + j];
                        }
                        g[row_offset(i) + j] = s;
                    }
                }
            });
        InfoPool {
            m,
            rows,
            pose_ids: pose_ids.to_vec(),
            k,
            info,
            column_scale,
        }
    }

    /// The pool of a measurement kind at an estimate: block p is the kind's Jacobian J_p
    /// (see [`crate::measurement`]) of joint vector `qs[p]`; `seen[p]` the points pose p saw
    /// (points and markers; None: every point).
    pub fn for_kind(
        est: &Estimate,
        meas: &Measure,
        pose_ids: &[i64],
        qs: &[Vec<f64>],
        seen: Option<&[Vec<Option<Vector3<f64>>>]>,
        scaling: ColumnScaling,
    ) -> Result<InfoPool, ObservabilityError> {
        Self::for_kind_loaded(est, meas, pose_ids, qs, seen, None, scaling)
    }

    /// [`InfoPool::for_kind`] of poses with the joint torques measured at each (`taus[p]`, a
    /// torque-sensing arm's): those load the joints, and the compliance columns, for the
    /// joints whose measured torque varies, need no inertias.
    pub fn for_kind_loaded(
        est: &Estimate,
        meas: &Measure,
        pose_ids: &[i64],
        qs: &[Vec<f64>],
        seen: Option<&[Vec<Option<Vector3<f64>>>]>,
        taus: Option<&[Vec<f64>]>,
        scaling: ColumnScaling,
    ) -> Result<InfoPool, ObservabilityError> {
        check_joints(&est.model, pose_ids, qs)?;
        let mut unk = meas.unknowns_at(&est.model, qs);
        if let (true, Some(t)) = (meas.compliance, taus) {
            unk.compliance = crate::model::compliance::varying_joints(est.model.n_joints(), t);
        }
        let (rows, m) = (meas.rows(), unk.len());
        let mut k = vec![0.0; rows * m * qs.len()];
        k.par_chunks_mut((rows * m).max(1))
            .zip(qs.par_iter().enumerate())
            .for_each_init(Vec::new, |kb, (out, (p, q))| {
                let measured = taus.map(|t| t[p].as_slice());
                let (fk, tau) = est.fk_loaded(q, measured);
                // The compliance columns need the torques even when the model has no
                // compliances yet (c = 0: a nominal model, what selection starts from).
                let tau = match tau {
                    None if !unk.compliance.is_empty() => measured
                        .map(<[f64]>::to_vec)
                        .or_else(|| est.model.gravity_torques(q)),
                    t => t,
                };
                let s = seen.map(|s| s[p].as_slice());
                meas.jacobian_into(est, &fk, tau.as_deref(), s, &unk, kb, out);
                // Compliance columns in units of the prior's 1σ, so that they weigh like the
                // geometry's (m, rad): in rad/(N·m) they are τ-sized and swamp the spectrum.
                for r in 0..rows {
                    for k in unk.frames.len()..unk.k_cols() {
                        out[r * m + k] *= compliance::COMPLIANCE_UNIT;
                    }
                }
            });
        let (k, m) =
            compliance::without_dependent_compliance(k, rows * qs.len(), m, unk.frames.len(), unk.k_cols());
        Ok(InfoPool::from_blocks(rows, m, pose_ids, k, scaling))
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

    /// K_p of candidate `p` (r × m row-major).
    pub fn k_of(&self, p: usize) -> &[f64] {
        let n = self.rows * self.m;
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

    /// Stacked K of a set (rL × m row-major), for reference computations.
    pub fn stacked(&self, set: &[usize]) -> nalgebra::DMatrix<f64> {
        let m = self.m;
        let mut data = Vec::with_capacity(self.rows * m * set.len());
        for &p in set {
            data.extend_from_slice(self.k_of(p));
        }
        nalgebra::DMatrix::from_row_slice(self.rows * set.len(), m, &data)
    }
}

/// Index of a set with information matrix `info` (packed symmetric m × m) and `l` poses.
pub fn index_of_info(info: &[f64], m: usize, l: usize, index: Index, ws: &mut Workspace) -> f64 {
    let s = match index.needs() {
        Need::LogDet => cholesky_logdet(info, m, &mut ws.a).map_or(Spectrum::Singular, Spectrum::LogDet),
        Need::TraceInverse => cholesky_trace_inverse(info, m, &mut ws.a, &mut ws.v)
            .map_or(Spectrum::Singular, Spectrum::TraceInverse),
        Need::Extremes => {
            let (lmin, lmax) = extreme_eigenvalues(info, m, ws);
            Spectrum::Extremes { lmin, lmax }
        }
    };
    index.value(s, m, l)
}

#[cfg(test)]
pub(crate) mod tests;
