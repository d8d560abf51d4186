//! Choosing configurations of a socket recording by observability (the paper's idea on a
//! new kind): k configurations per socket, balanced over sockets, maximising the
//! D-optimality (log det, O1) of the geometric information with the socket centres
//! eliminated. With A_i = [I, −p̂_i] K_i the position rows of configuration i (σ_p-weighted,
//! columns scaled by their norm over the pool), eliminating c_s (Jacobian −I on every row
//! of socket s) leaves the Schur complement
//!
//!   M_s = Σ_{i∈S} A_iᵀ A_i − (Σ_{i∈S} A_i)ᵀ (Σ_{i∈S} A_i) / |S|  =  Σ_{i∈S} (A_i − Ā_S)ᵀ (A_i − Ā_S),
//!
//! the scatter of the rows about their socket's mean: a configuration informs only by how
//! it differs from the others of its socket. The set's information is Σ_s M_s (+ a ridge
//! 1e-9 tr/m so that an early, rank-deficient set still orders). Greedy by socket in turn,
//! then exchange passes (each chosen configuration swapped for the best unchosen one of its
//! socket while that raises log det). Deterministic. Math only.

use super::fit::{FitOptions, identifiable_unknowns};
use super::{SocketSet, SocketState};
use crate::measurement::kinds::{kinematic_jacobian, point_rows};
use crate::model::Model;
use nalgebra::DMatrix;

/// The 3 × m position rows of every configuration at the model's start, columns scaled
/// by their norm over the pool.
fn rows_of(model: &Model, data: &SocketSet) -> Vec<DMatrix<f64>> {
    let opts = FitOptions::default();
    let Ok((unk, _)) = identifiable_unknowns(model, data, &opts) else {
        return Vec::new();
    };
    let st = SocketState::start(model, data);
    let nk = unk.geo.k_cols();
    let mut k_buf = Vec::new();
    let mut rows: Vec<DMatrix<f64>> = data
        .configs
        .iter()
        .map(|c| {
            let (fk, tau) = st.est.fk_loaded(&c.q, c.tau.as_deref());
            kinematic_jacobian(&fk, &st.est, tau.as_deref(), &unk.geo, &mut k_buf);
            let p = fk.end.transform_point(&st.mounts[c.mount]);
            let mut out = vec![0.0; 3 * nk];
            point_rows(&k_buf, nk, &p, 1.0, &mut out, nk);
            DMatrix::from_row_slice(3, nk, &out)
        })
        .collect();
    for col in 0..nk {
        let norm = rows
            .iter()
            .map(|a| a.column(col).norm_squared())
            .sum::<f64>()
            .sqrt();
        if norm > 0.0 {
            for a in &mut rows {
                a.column_mut(col).scale_mut(1.0 / norm);
            }
        }
    }
    rows
}

/// M_s of one socket's chosen rows (see the module docs).
fn scatter(rows: &[DMatrix<f64>], set: &[usize], m: usize) -> DMatrix<f64> {
    let mut info = DMatrix::<f64>::zeros(m, m);
    if set.is_empty() {
        return info;
    }
    let mut mean = DMatrix::<f64>::zeros(3, m);
    for &i in set {
        mean += &rows[i];
    }
    mean /= set.len() as f64;
    for &i in set {
        let d = &rows[i] - &mean;
        info += d.transpose() * d;
    }
    info
}

/// log det of `info` with a small ridge (−∞ when not positive definite).
fn log_det_of(mut info: DMatrix<f64>) -> f64 {
    let m = info.ncols();
    let ridge = 1e-9 * info.trace().max(1e-300) / m.max(1) as f64;
    for k in 0..m {
        info[(k, k)] += ridge;
    }
    match info.cholesky() {
        Some(c) => 2.0 * c.l().diagonal().iter().map(|x| x.ln()).sum::<f64>(),
        None => f64::NEG_INFINITY,
    }
}

/// log det of Σ_s M_s over the sets `chosen[s]` (indices into `rows`), with a small ridge.
fn log_det(rows: &[DMatrix<f64>], chosen: &[Vec<usize>]) -> f64 {
    let Some(m) = rows.first().map(|a| a.ncols()) else {
        return f64::NEG_INFINITY;
    };
    let mut info = DMatrix::<f64>::zeros(m, m);
    for set in chosen {
        info += scatter(rows, set, m);
    }
    log_det_of(info)
}

/// `k` configurations of every socket (all of a socket with k or fewer) maximising the
/// D-optimality of the set (see the module docs); indices into `data.configs`, sorted.
pub fn select_per_socket(model: &Model, data: &SocketSet, k: usize) -> Vec<usize> {
    let rows = rows_of(model, data);
    let n_s = data.sockets.len();
    let Some(m) = rows.first().map(|a| a.ncols()) else {
        return Vec::new();
    };
    let pool: Vec<Vec<usize>> = (0..n_s)
        .map(|s| {
            (0..data.configs.len())
                .filter(|&i| data.configs[i].socket == s)
                .collect()
        })
        .collect();
    let mut chosen: Vec<Vec<usize>> = vec![Vec::new(); n_s];
    let mut per: Vec<DMatrix<f64>> = vec![DMatrix::zeros(m, m); n_s];
    let total = |per: &[DMatrix<f64>]| per.iter().fold(DMatrix::<f64>::zeros(m, m), |a, b| a + b);
    // The best unchosen configuration of socket s for slot `slot` (None: append), given the
    // others' information.
    let best_for = |s: usize, slot: Option<usize>, chosen: &mut Vec<Vec<usize>>, others: &DMatrix<f64>| {
        let mut best: Option<(f64, usize)> = None;
        let cands: Vec<usize> = pool[s]
            .iter()
            .copied()
            .filter(|i| !chosen[s].contains(i))
            .collect();
        for i in cands {
            match slot {
                Some(k) => chosen[s][k] = i,
                None => chosen[s].push(i),
            }
            let v = log_det_of(others + scatter(&rows, &chosen[s], m));
            if slot.is_none() {
                chosen[s].pop();
            }
            if best.is_none_or(|(b, _)| v > b) {
                best = Some((v, i));
            }
        }
        best
    };
    // Greedy, a socket at a time in turn.
    for _ in 0..k {
        for s in 0..n_s {
            if chosen[s].len() >= pool[s].len().min(k) {
                continue;
            }
            let others = total(&per) - &per[s];
            if let Some((_, i)) = best_for(s, None, &mut chosen, &others) {
                chosen[s].push(i);
                per[s] = scatter(&rows, &chosen[s], m);
            }
        }
    }
    // Exchange passes.
    let mut current = log_det_of(total(&per));
    for _ in 0..5 {
        let mut improved = false;
        for s in 0..n_s {
            let others = total(&per) - &per[s];
            for slot in 0..chosen[s].len() {
                let old = chosen[s][slot];
                match best_for(s, Some(slot), &mut chosen, &others) {
                    Some((v, i)) if v > current + 1e-12 * current.abs().max(1.0) => {
                        chosen[s][slot] = i;
                        current = v;
                        improved = true;
                    }
                    _ => chosen[s][slot] = old,
                }
            }
            per[s] = scatter(&rows, &chosen[s], m);
        }
        if !improved {
            break;
        }
    }
    let mut all: Vec<usize> = chosen.into_iter().flatten().collect();
    all.sort();
    all
}

/// [`log_det`] of a chosen set (indices into `data.configs`): the D-optimality the
/// selection maximises, for comparisons.
pub fn d_optimality(model: &Model, data: &SocketSet, chosen: &[usize]) -> f64 {
    let rows = rows_of(model, data);
    let mut by_socket: Vec<Vec<usize>> = vec![Vec::new(); data.sockets.len()];
    for &i in chosen {
        by_socket[data.configs[i].socket].push(i);
    }
    log_det(&rows, &by_socket)
}
