//! Cross-validated choice of a socket fit: candidate × λ × compliance, each setting fitted
//! without part of the data and scored on it. With two or more fixture positions a fold
//! holds one whole position out (as the users of socket fixtures evaluate: a fixture the
//! fit never saw) and scores its consistency ([`super::consistency`]); with one position,
//! k folds of configurations dealt socket by socket (seeded) score the held-out
//! configurations' distance from the centres the fit estimated. The held-out error of a
//! setting is the RMS over every held-out configuration; the lowest wins (ties: the one
//! listed first, the simplest). Math only.

use super::fit::{FitOptions, SocketError, fit_with, identifiable_unknowns, validate};
use super::{SocketSet, SocketUnknowns, consistency, pooled_consistency, rms_to_centres};
use crate::measurement::prior::Candidate;
use crate::model::Model;
use rand::SeedableRng;
use rand::seq::SliceRandom;

/// The settings cross-validation chooses among and how it folds.
#[derive(Clone, Debug, PartialEq)]
pub struct CvOptions {
    pub candidates: Vec<Candidate>,
    pub lambdas: Vec<f64>,
    /// Whether compliance is tried (only where the model has inertias or the data torques).
    pub compliance: Vec<bool>,
    /// Folds over configurations when there is one fixture position.
    pub folds: usize,
    pub seed: u64,
    /// Options of every fit (candidate, λ and compliance replaced by the setting's).
    pub base: FitOptions,
}

/// λ of the default grid (σ_p-weighted rows: λ = 1e4 makes a 1 mm change of a link frame,
/// σ_k = 1 cm, cost as much as one configuration 1 mm off its socket).
pub const LAMBDAS: [f64; 4] = [0.0, 1.0, 1e2, 1e4];

impl Default for CvOptions {
    fn default() -> Self {
        CvOptions {
            candidates: Candidate::ALL.to_vec(),
            lambdas: LAMBDAS.to_vec(),
            compliance: vec![false, true],
            folds: 5,
            seed: 1,
            base: FitOptions::default(),
        }
    }
}

/// How the data were folded.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Scheme {
    /// One fold per fixture position (its index in the data).
    LeaveFixtureOut(Vec<usize>),
    /// k folds of configurations.
    KFold(usize),
}

impl Scheme {
    pub fn describe(&self, data: &SocketSet) -> String {
        match self {
            Scheme::LeaveFixtureOut(f) => format!(
                "leave one fixture out ({})",
                f.iter()
                    .map(|&i| data.fixtures[i].as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            Scheme::KFold(k) => format!("{k}-fold over configurations"),
        }
    }
}

/// One setting and its held-out errors.
#[derive(Clone, Debug, PartialEq)]
pub struct CvRow {
    pub candidate: Candidate,
    pub lambda: f64,
    pub compliance: bool,
    /// Held-out RMS (m) of every fold.
    pub fold_rms_m: Vec<f64>,
    /// Held-out configurations of every fold.
    pub fold_n: Vec<usize>,
    /// The RMS over every held-out configuration (m).
    pub heldout_m: f64,
}

/// What cross-validation measured and chose.
#[derive(Clone, Debug, PartialEq)]
pub struct CvResult {
    pub rows: Vec<CvRow>,
    pub chosen: usize,
    pub scheme: Scheme,
}

impl CvResult {
    pub fn chosen(&self) -> &CvRow {
        &self.rows[self.chosen]
    }
}

/// The training sets and held-out sets of the folds.
fn folds(data: &SocketSet, k: usize, seed: u64) -> (Scheme, Vec<(SocketSet, SocketSet)>) {
    let fixtures = data.used_fixtures();
    if fixtures.len() >= 2 {
        let sets = fixtures
            .iter()
            .map(|&f| (data.with_fixtures(|x| x != f), data.with_fixtures(|x| x == f)))
            .collect();
        return (Scheme::LeaveFixtureOut(fixtures), sets);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut fold_of = vec![0usize; data.configs.len()];
    let k = k.max(2);
    let mut next = 0;
    for s in 0..data.sockets.len() {
        let mut idx: Vec<usize> = (0..data.configs.len())
            .filter(|&i| data.configs[i].socket == s)
            .collect();
        idx.shuffle(&mut rng);
        for i in idx {
            fold_of[i] = next % k;
            next += 1;
        }
    }
    let sets = (0..k)
        .map(|f| {
            (
                data.with_configs(|i| fold_of[i] != f),
                data.with_configs(|i| fold_of[i] == f),
            )
        })
        .collect();
    (Scheme::KFold(k), sets)
}

/// `unk` restricted to what `data` has: its sockets, and its mounts after its first.
fn restricted(unk: &SocketUnknowns, data: &SocketSet) -> SocketUnknowns {
    let used = data.used_sockets();
    SocketUnknowns {
        geo: unk.geo.clone(),
        mounts: data.used_mounts().into_iter().skip(1).collect(),
        sockets: unk.sockets.iter().copied().filter(|s| used.contains(s)).collect(),
    }
}

/// Cross-validates every setting of `opts` on `data` (see the module docs). Settings with
/// compliance are skipped where the model has no inertias and the data no torques.
pub fn cross_validate(model: &Model, data: &SocketSet, opts: &CvOptions) -> Result<CvResult, SocketError> {
    validate(model, data)?;
    let (scheme, sets) = folds(data, opts.folds, opts.seed);
    let has_torques = data.configs.iter().all(|c| c.tau.is_some());
    let mut rows = Vec::new();
    for &compliance in &opts.compliance {
        if compliance && model.mass.is_none() && !has_torques {
            continue;
        }
        for &candidate in &opts.candidates {
            let set_opts = FitOptions {
                candidate,
                compliance,
                ..opts.base
            };
            let (unk, _) = identifiable_unknowns(model, data, &set_opts)?;
            if compliance && unk.geo.compliance.is_empty() {
                continue;
            }
            for &lambda in &opts.lambdas {
                let mut o = set_opts;
                o.prior.lambda = lambda;
                let mut fold_rms_m = Vec::new();
                let mut fold_n = Vec::new();
                for (train, held) in &sets {
                    if validate(model, train).is_err() {
                        continue;
                    }
                    let f = fit_with(model, train, &restricted(&unk, train), &o);
                    let rms = match scheme {
                        Scheme::LeaveFixtureOut(_) => pooled_consistency(&consistency(&f.state, held)),
                        Scheme::KFold(_) => rms_to_centres(&f.state, held),
                    };
                    fold_rms_m.push(rms);
                    fold_n.push(held.configs.len());
                }
                let (ss, n) = fold_rms_m
                    .iter()
                    .zip(&fold_n)
                    .fold((0.0, 0usize), |(ss, n), (r, &k)| (ss + r * r * k as f64, n + k));
                let heldout_m = if n > 0 { (ss / n as f64).sqrt() } else { f64::NAN };
                rows.push(CvRow {
                    candidate,
                    lambda,
                    compliance,
                    fold_rms_m,
                    fold_n,
                    heldout_m,
                });
            }
        }
    }
    let chosen = rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.heldout_m.is_finite())
        .min_by(|a, b| a.1.heldout_m.total_cmp(&b.1.heldout_m))
        .map(|(i, _)| i)
        .ok_or(SocketError::NoScale)?;
    Ok(CvResult { rows, chosen, scheme })
}
