//! k-fold cross-validation of calibration settings (a candidate model and a prior strength
//! λ): the poses are shuffled by a seeded ChaCha8 stream and dealt into k folds (pose i of
//! the shuffled order goes to fold i mod k); every setting is fitted on k − 1 folds and its
//! error measured on the fold left out. The score of a setting is the mean position error
//! ΔP over every held-out pose (each pose is held out exactly once); the chosen setting is
//! the one with the lowest score (ties: the earlier in the list, so list simple first), or
//! with [`Rule::OneSe`] the simplest setting whose score is within one standard error of the
//! lowest (Hastie, Tibshirani & Friedman, *Elements of Statistical Learning*, §7.10: the
//! lowest score of many settings is biased low by the selection; a simpler model that is
//! statistically as good generalises at least as well). "Simplest": the candidate with the
//! fewest parameters, then the strongest prior λ.
//!
//! With [`Start::Register`] every fold registers the measurement frame in closed form on its
//! own training poses (the held-out fold takes no part in it, as it takes no part in the
//! fit), so the held-out error is that of the whole procedure, registration included.
//!
//! A setting that cannot be fitted on some fold (too few poses for its parameters, rank
//! deficient) is not a candidate; its failure is reported, not hidden.

use super::evaluate;
use super::prior::Candidate;
use super::register::{Apply, register_start, to_base};
use super::solve::{CalibOptions, solve};
use super::{Data, Estimate, Measure};
use crate::identification::{CalibError, DeviationSummary};
use crate::model::Model;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::collections::BTreeSet;

/// One calibration setting cross-validation chooses among.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setting {
    pub candidate: Candidate,
    pub lambda: f64,
    /// Whether joint compliances are estimated too ([`CalibOptions::compliance`]).
    pub compliance: bool,
}

impl Setting {
    /// A geometric setting (no compliance).
    pub fn new(candidate: Candidate, lambda: f64) -> Self {
        Setting {
            candidate,
            lambda,
            compliance: false,
        }
    }

    /// The candidate's name, `+compliance` when compliances are estimated (`full+compliance`).
    pub fn name(&self) -> String {
        if self.compliance {
            format!("{}+compliance", self.candidate)
        } else {
            self.candidate.to_string()
        }
    }
}

/// How cross-validation chooses among the settings' scores.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Rule {
    /// The lowest held-out error.
    #[default]
    Min,
    /// The simplest setting within one standard error of the lowest.
    OneSe,
}

impl Rule {
    pub const ALL: [Rule; 2] = [Rule::Min, Rule::OneSe];

    pub fn name(&self) -> &'static str {
        match self {
            Rule::Min => "min",
            Rule::OneSe => "one_se",
        }
    }
}

impl std::str::FromStr for Rule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Rule::ALL
            .into_iter()
            .find(|r| r.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown cross-validation rule '{s}': min or one_se"))
    }
}

impl std::fmt::Display for Rule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How to cross-validate: folds k, the seed of the shuffle, the choice rule.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CvConfig {
    pub folds: usize,
    /// Repeats of the whole k-fold split, each with its own shuffle (seed, seed + 1, …):
    /// every pose is held out once per repeat and the score averages over all of them.
    pub repeats: usize,
    pub seed: u64,
    pub rule: Rule,
}

impl CvConfig {
    /// k folds, seed 1, [`Rule::Min`].
    pub fn folds(k: usize) -> Self {
        CvConfig {
            folds: k,
            repeats: 1,
            seed: 1,
            rule: Rule::Min,
        }
    }
}

/// One (setting, fold): its training and held-out errors.
#[derive(Clone, Debug, PartialEq)]
pub struct FoldRow {
    pub setting: Setting,
    /// Repeat (0-based) of the k-fold split.
    pub repeat: usize,
    pub fold: usize,
    pub n_params: usize,
    pub train: DeviationSummary,
    pub test: DeviationSummary,
    /// How the fold's fit ended (converged, iteration cap, stalled).
    pub status: super::solve::lm::Status,
}

/// The score of one setting over all folds.
#[derive(Clone, Debug, PartialEq)]
pub struct Score {
    pub setting: Setting,
    /// Mean ΔP over every held-out pose (m); NaN when a fold failed.
    pub test_pos_m: f64,
    /// Standard error of the per-fold mean ΔP over every (repeat, fold) (m; folds of
    /// different repeats share poses, so this understates it a little for repeats > 1).
    pub test_pos_se_m: f64,
    /// The first failure, when a fold could not be fitted.
    pub failure: Option<String>,
    /// Fold fits made, and how many of them ended without converging (iteration cap or
    /// stalled): their held-out errors are those of unfinished fits.
    pub fits: usize,
    pub unconverged: usize,
}

/// Everything a cross-validation found.
#[derive(Clone, Debug, PartialEq)]
pub struct CvResult {
    pub folds: usize,
    pub repeats: usize,
    pub rows: Vec<FoldRow>,
    pub scores: Vec<Score>,
    /// Index into `scores` of the chosen setting.
    pub chosen: usize,
    /// Index into `scores` of the lowest held-out error (= `chosen` under [`Rule::Min`]).
    pub lowest: usize,
    pub rule: Rule,
}

impl CvResult {
    pub fn chosen(&self) -> &Score {
        &self.scores[self.chosen]
    }
}

/// The fold of each pose (by position in `data`): a seeded shuffle dealt round-robin.
pub fn fold_of(n: usize, k: usize, seed: u64) -> Vec<usize> {
    let mut order: Vec<usize> = (0..n).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i);
        order.swap(i, j);
    }
    let mut fold = vec![0; n];
    for (pos, &i) in order.iter().enumerate() {
        fold[i] = pos % k.max(1);
    }
    fold
}

/// The poses of `data` in (`inside` = true) or out of fold `f`.
fn part(data: &Data, fold: &[usize], f: usize, inside: bool) -> Data {
    let ids: BTreeSet<i64> = (0..data.len())
        .filter(|&i| (fold[i] == f) == inside)
        .map(|i| data.pose_id(i))
        .collect();
    data.subset(&ids)
}

/// Where each fold's fit starts.
#[derive(Clone, Copy, Debug)]
pub enum Start<'a> {
    /// From this estimate (the data registered already, or no registration wanted).
    Fixed(&'a Estimate),
    /// From `model`, registered in closed form on the fold's training poses (`apply` as in
    /// [`register_start`]; with [`Apply::ToData`] the held-out poses are moved by the same
    /// registration).
    Register { model: &'a Model, apply: Apply },
}

/// One fold: its starting estimate and its training and held-out poses (None: the training
/// poses do not determine a registration).
type Fold = Option<(Estimate, Data, Data)>;

fn fold_parts(start: Start, data: &Data, meas: &Measure, fold: &[usize], f: usize) -> Fold {
    let (train, test) = (part(data, fold, f, false), part(data, fold, f, true));
    match start {
        Start::Fixed(est) => Some((est.clone(), train, test)),
        Start::Register { model, apply } => {
            let (est, train, reg) = register_start(model, &train, meas, apply)?;
            let test = match apply {
                Apply::ToData => to_base(&test, &reg.t_base_meas),
                Apply::ToModel => test,
            };
            Some((est, train, test))
        }
    }
}

/// One setting over every (repeat, fold): its rows and its score.
fn score_setting(
    setting: Setting,
    base: &CalibOptions,
    meas: &Measure,
    folds: &[(usize, usize, Fold)],
) -> (Vec<FoldRow>, Score) {
    let mut opts = base.clone();
    opts.candidate = setting.candidate;
    opts.prior.lambda = setting.lambda;
    opts.compliance = setting.compliance;
    let (mut rows, mut devs, mut fold_means, mut failure) = (Vec::new(), Vec::new(), Vec::new(), None);
    let (mut fits, mut unconverged) = (0, 0);
    for (r, f, parts) in folds {
        let Some((start, train, test)) = parts else {
            failure.get_or_insert(format!(
                "fold {}: its training poses do not determine the measurement frame in closed form",
                f + 1
            ));
            continue;
        };
        match solve(start, train, meas, &opts) {
            Ok(cal) => {
                fits += 1;
                unconverged += usize::from(!cal.converged);
                let status = cal.status;
                let est = Estimate {
                    model: cal.model,
                    torques: None,
                    offsets: cal.offsets,
                };
                let d = evaluate(&est, test);
                let test_s = DeviationSummary::from_deviations(&d);
                fold_means.push(test_s.mean_pos_m);
                devs.extend(d);
                rows.push(FoldRow {
                    setting,
                    repeat: *r,
                    fold: *f,
                    n_params: cal.n_params,
                    train: DeviationSummary::from_deviations(&evaluate(&est, train)),
                    test: test_s,
                    status,
                });
            }
            Err(e) => {
                failure.get_or_insert(format!("fold {}: {e}", f + 1));
            }
        }
    }
    let (mean, se) = if failure.is_some() {
        (f64::NAN, f64::NAN)
    } else {
        let k = fold_means.len() as f64;
        let m = fold_means.iter().sum::<f64>() / k;
        let var = fold_means.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (k - 1.0);
        (
            DeviationSummary::from_deviations(&devs).mean_pos_m,
            (var / k).sqrt(),
        )
    };
    let score = Score {
        setting,
        test_pos_m: mean,
        test_pos_se_m: se,
        failure,
        fits,
        unconverged,
    };
    (rows, score)
}

/// Cross-validates `settings` (see the module docs) from `start` with options `base` (its
/// candidate and λ are replaced by each setting's). Errors only when no setting can be
/// fitted on every fold, or for fewer than 2 folds or fewer poses than folds.
pub fn cross_validate(
    start: Start,
    data: &Data,
    meas: &Measure,
    base: &CalibOptions,
    settings: &[Setting],
    cfg: CvConfig,
) -> Result<CvResult, CalibError> {
    let CvConfig {
        folds: k,
        repeats,
        seed,
        rule,
    } = cfg;
    if k < 2 || data.len() < k || repeats == 0 {
        return Err(CalibError::CrossValidation(format!(
            "{k} folds × {repeats} repeats of {} poses: need at least 2 folds, a pose per fold and a repeat",
            data.len()
        )));
    }
    // (repeat, fold, parts): every repeat deals the poses anew.
    let folds: Vec<(usize, usize, Fold)> = (0..repeats)
        .flat_map(|r| {
            let fold = fold_of(data.len(), k, seed.wrapping_add(r as u64));
            (0..k)
                .map(|f| (r, f, fold_parts(start, data, meas, &fold, f)))
                .collect::<Vec<_>>()
        })
        .collect();
    // Settings in parallel; each result is deterministic and collected in order.
    let per_setting: Vec<(Vec<FoldRow>, Score)> = settings
        .par_iter()
        .map(|&setting| score_setting(setting, base, meas, &folds))
        .collect();
    let mut rows = Vec::new();
    let mut scores = Vec::new();
    for (r, s) in per_setting {
        rows.extend(r);
        scores.push(s);
    }
    let lowest = (0..scores.len())
        .filter(|&i| scores[i].test_pos_m.is_finite())
        .min_by(|&a, &b| {
            scores[a]
                .test_pos_m
                .total_cmp(&scores[b].test_pos_m)
                .then(a.cmp(&b))
        })
        .ok_or_else(|| {
            CalibError::CrossValidation(format!(
                "no setting could be fitted on every fold ({})",
                scores.first().and_then(|s| s.failure.clone()).unwrap_or_default()
            ))
        })?;
    let chosen = match rule {
        Rule::Min => lowest,
        Rule::OneSe => {
            let bound = scores[lowest].test_pos_m + scores[lowest].test_pos_se_m;
            let simpler = |i: usize| {
                let s = scores[i].setting;
                let c = Candidate::ALL.iter().position(|x| *x == s.candidate).unwrap_or(0);
                (c, s.compliance, std::cmp::Reverse(OrdF64(s.lambda)), i)
            };
            (0..scores.len())
                .filter(|&i| scores[i].test_pos_m <= bound)
                .min_by_key(|&i| simpler(i))
                .unwrap_or(lowest)
        }
    };
    let chosen = earned_compliance(&scores, &rows, chosen);
    Ok(CvResult {
        folds: k,
        repeats,
        rows,
        scores,
        chosen,
        lowest,
        rule,
    })
}

/// How many standard errors of its own score a setting with compliance must beat the best
/// geometric one by ([`earned_compliance`]).
pub const COMPLIANCE_SE_MARGIN: f64 = 2.0;

/// Compliance must earn its place: when the choice `chosen` estimates joint compliances, it
/// stays only if it beats the best geometric setting by more than one standard error of
/// their paired per-fold differences (mean of d_f = ΔP_f(with) − ΔP_f(without) over the
/// same folds, + its standard error < 0) and its score is below the geometric one by more
/// than [`COMPLIANCE_SE_MARGIN`] standard errors of its own; else the best geometric
/// setting is chosen. A family of extra parameters chosen by the lowest of many scores
/// wins by chance (the selection's bias, as [`Rule::OneSe`] says), and k-fold standard
/// errors understate the spread (the folds share their training poses). Measured with
/// `poecal bench defaults` (outer 3-fold split): on the mobile manipulator (22 training
/// points, errors that are mostly not compliance) the plain minimum kept compliance on one
/// outer fold, whose inner folds scored it 1.952 ± 0.156 mm against 2.166 mm without, and it
/// lost 14 % on the held-out rows (2.331 against 2.047 mm); with the margin it is dropped
/// there and kept on the compliant humanoid (0.648 ± 0.030 against 0.888 mm).
fn earned_compliance(scores: &[Score], rows: &[FoldRow], chosen: usize) -> usize {
    if !scores[chosen].setting.compliance {
        return chosen;
    }
    let Some(rigid) = (0..scores.len())
        .filter(|&i| !scores[i].setting.compliance && scores[i].test_pos_m.is_finite())
        .min_by(|&a, &b| {
            scores[a]
                .test_pos_m
                .total_cmp(&scores[b].test_pos_m)
                .then(a.cmp(&b))
        })
    else {
        return chosen;
    };
    let fold_means = |s: Setting| -> std::collections::BTreeMap<(usize, usize), f64> {
        rows.iter()
            .filter(|r| r.setting == s)
            .map(|r| ((r.repeat, r.fold), r.test.mean_pos_m))
            .collect()
    };
    let (with, without) = (
        fold_means(scores[chosen].setting),
        fold_means(scores[rigid].setting),
    );
    let d: Vec<f64> = with
        .iter()
        .filter_map(|(k, a)| without.get(k).map(|b| a - b))
        .collect();
    if d.len() < 2 {
        return rigid;
    }
    let n = d.len() as f64;
    let mean = d.iter().sum::<f64>() / n;
    let se = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
    let (c, r) = (&scores[chosen], &scores[rigid]);
    if mean + se < 0.0 && c.test_pos_m + COMPLIANCE_SE_MARGIN * c.test_pos_se_m < r.test_pos_m {
        chosen
    } else {
        rigid
    }
}

/// Multiples of σ̂² in the default λ grid ([`lambda_grid`]): one, 2σ̂², so that by default
/// cross-validation chooses the candidate and the prior is the MAP prior at twice the
/// residual variance. Measured with `poecal bench defaults` (three lab-shaped sessions,
/// held out by a 3-fold split of their rows): a fixed 2σ̂² lands within 0.2 / 1.8 / 0.2 %
/// of the best of 24 tuned settings, where cross-validating λ over σ̂² × {0, 0.1, 0.3, 1, 3}
/// lands within 0.0 / 8.4 / −0.3 %: on 20–40 training poses the folds' choice of λ is
/// noisier than λ's effect. 0 in the list is plain least squares.
pub const LAMBDA_FACTORS: [f64; 1] = [2.0];

/// The prior strengths from the data: σ̂² × each factor (the default [`LAMBDA_FACTORS`]),
/// with σ̂² the variance of one position coordinate's residual of the
/// plain full fit of every pose (its degrees of freedom counted: Σ ΔP² / (3N) · rows /
/// (rows − m); the base-and-tool fit's when the full one cannot be fitted). λ = σ_e² is the
/// MAP prior of [`super::prior`] for rows that err by σ_e, so the grid follows the set-up's
/// scale (0.03 mm of a laser tracker, 2 mm of motion capture) where a fixed λ cannot (on the
/// simulated UR10e table λ = 1e-6 is 20 % worse held out than 2σ̂² ≈ 5e-10). Returns (σ̂²,
/// grid); None when neither fit is possible.
pub fn lambda_grid(
    start: &Estimate,
    data: &Data,
    meas: &Measure,
    base: &CalibOptions,
    factors: &[f64],
) -> Option<(f64, Vec<f64>)> {
    let fit = |candidate| {
        let opts = CalibOptions {
            candidate,
            prior: super::prior::Prior {
                lambda: 0.0,
                ..base.prior
            },
            ..base.clone()
        };
        solve(start, data, meas, &opts).ok()
    };
    let cal = fit(Candidate::Full).or_else(|| fit(Candidate::BaseTool))?;
    let s2 = cal.position_variance;
    let s2 = if s2.is_finite() && s2 > 0.0 { s2 } else { 0.0 };
    let mut grid: Vec<f64> = factors.iter().map(|f| f * s2).collect();
    grid.dedup();
    Some((s2, grid))
}

/// The folds of a k-fold cross-validation of `n` poses asked for `k`: min(k, n), so a set
/// smaller than k is left out one pose at a time; None below 3 poses (nothing to hold out).
pub fn folds_for(n: usize, k: usize) -> Option<usize> {
    (k >= 2 && n >= 3).then(|| k.min(n))
}

/// What cross-validation chooses among, and how: the defaults of stage `calibrate` and
/// `poecal calibrate` are every candidate, the λ grid from the data, 10 folds.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    pub candidates: Vec<Candidate>,
    /// Prior strengths; empty: [`lambda_grid`] with `lambda_factors`.
    pub lambdas: Vec<f64>,
    /// Multiples of σ̂² in the grid from the data (default [`LAMBDA_FACTORS`]).
    pub lambda_factors: Vec<f64>,
    /// Folds asked for (the set's size caps them: [`folds_for`]; 0: no cross-validation).
    pub folds: usize,
    pub repeats: usize,
    pub seed: u64,
    pub rule: Rule,
    /// Also every candidate `+compliance` when the model has inertias (see
    /// [`CalibOptions::compliance`]): cross-validation keeps compliance only when it predicts
    /// the held-out poses better.
    pub compliance: bool,
}

impl Default for Choice {
    fn default() -> Self {
        Choice {
            candidates: Candidate::ALL.to_vec(),
            lambdas: Vec::new(),
            lambda_factors: LAMBDA_FACTORS.to_vec(),
            folds: 10,
            repeats: 1,
            seed: 1,
            rule: Rule::Min,
            compliance: true,
        }
    }
}

/// What [`choose`] found.
#[derive(Clone, Debug)]
pub struct Chosen {
    /// `base` with the chosen candidate and λ (`base` itself without cross-validation).
    pub options: CalibOptions,
    /// σ̂² and the λ grid taken from the data (None: given, no cross-validation, or no
    /// plain fit to take σ̂² from).
    pub grid: Option<(f64, Vec<f64>)>,
    pub cv: Option<CvResult>,
}

/// The default calibration procedure's choice: cross-validates `choice`'s settings on
/// `cv_data` (from `cv_start`: raw data registered per fold, or fixed) when the set is large
/// enough ([`folds_for`]), with the λ grid from `start` and `data` (the registered set) when
/// `choice.lambdas` is empty. Stage `calibrate` and `poecal bench defaults` both call this,
/// so what the bench measures is what a user gets.
pub fn choose(
    cv_start: Start,
    cv_data: &Data,
    start: &Estimate,
    data: &Data,
    meas: &Measure,
    base: &CalibOptions,
    choice: &Choice,
) -> Result<Chosen, CalibError> {
    let Some(folds) = folds_for(cv_data.len(), choice.folds) else {
        return Ok(Chosen {
            options: base.clone(),
            grid: None,
            cv: None,
        });
    };
    let (lambdas, grid) = if choice.lambdas.is_empty() {
        match lambda_grid(start, data, meas, base, &choice.lambda_factors) {
            Some((s2, g)) => (g.clone(), Some((s2, g))),
            None => (vec![0.0], None),
        }
    } else {
        (choice.lambdas.clone(), None)
    };
    let with_compliance: &[bool] = if choice.compliance && (start.model.mass.is_some() || data.has_torques())
    {
        &[false, true]
    } else {
        &[false]
    };
    let mut settings = Vec::new();
    for &compliance in with_compliance {
        for &candidate in &choice.candidates {
            for &lambda in &lambdas {
                settings.push(Setting {
                    candidate,
                    lambda,
                    compliance,
                });
            }
        }
    }
    let cfg = CvConfig {
        folds,
        repeats: choice.repeats,
        seed: choice.seed,
        rule: choice.rule,
    };
    let cv = cross_validate(cv_start, cv_data, meas, base, &settings, cfg)?;
    let mut options = base.clone();
    let s = cv.chosen().setting;
    (options.candidate, options.prior.lambda, options.compliance) = (s.candidate, s.lambda, s.compliance);
    Ok(Chosen {
        options,
        grid,
        cv: Some(cv),
    })
}

/// λ values ordered by total order (they are finite and ≥ 0 here).
#[derive(Clone, Copy, PartialEq, PartialOrd)]
struct OrdF64(f64);
impl Eq for OrdF64 {}
impl Ord for OrdF64 {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identification::Measurement;
    use crate::model::Model;
    use crate::sim;
    use crate::testkit::pa10;

    fn noisy_poses(actual: &Model, n: usize, seed: u64, pos_std_m: f64) -> Data {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let home = sim::paper_home_pose();
        let noise = sim::MeasurementNoise {
            pos_std_m,
            rot_std_rad: 1e-4,
        };
        Data::Poses(
            (0..n)
                .map(|i| {
                    let q = sim::random_joints_near(&mut rng, actual, &home, 15f64.to_radians());
                    let t = sim::add_noise(&mut rng, &actual.fk_unchecked(&q).end, &noise);
                    Measurement {
                        pose_id: 10 + i as i64,
                        q,
                        t_meas: t,
                        tau: None,
                    }
                })
                .collect(),
        )
    }

    #[test]
    fn folds_are_even_seeded_and_cover_every_pose() {
        let f = fold_of(23, 5, 3);
        assert_eq!(f, fold_of(23, 5, 3));
        assert_ne!(f, fold_of(23, 5, 4));
        for k in 0..5 {
            let c = f.iter().filter(|&&x| x == k).count();
            assert!(c == 4 || c == 5, "fold {k}: {c}");
        }
    }

    /// Base and tool errors only, 1 mm noise, 5 poses: the full model cannot be fitted on
    /// the 4 training poses of a fold without a prior (24 rows, 34 parameters);
    /// cross-validation reports that, holds every pose out once per setting and chooses
    /// the lowest held-out error.
    #[test]
    fn cross_validation_chooses_the_lowest_held_out_error() {
        let nominal = pa10();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut actual = nominal.clone();
        for f in [0, 7] {
            actual.frames[f] = sim::perturb_frame(&actual.frames[f], &mut rng, 0.01, 0.03);
        }
        let data = noisy_poses(&actual, 5, 1, 1e-3);
        let meas = Measure::new(crate::measurement::kinds::POSE, 0);
        let settings: Vec<Setting> = Candidate::ALL
            .iter()
            .flat_map(|&candidate| [0.0, 1e-6].map(|lambda| Setting::new(candidate, lambda)))
            .collect();
        let start = Estimate::of(&nominal);
        let cv = cross_validate(
            Start::Fixed(&start),
            &data,
            &meas,
            &CalibOptions::default(),
            &settings,
            CvConfig::folds(5),
        )
        .unwrap();
        assert_eq!(cv.scores.len(), 6);
        let full_plain = &cv.scores[4];
        assert!(
            full_plain
                .failure
                .as_deref()
                .is_some_and(|f| f.contains("fold 1")),
            "{full_plain:?}"
        );
        let best = cv
            .scores
            .iter()
            .filter(|s| s.test_pos_m.is_finite())
            .map(|s| s.test_pos_m)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(cv.chosen().test_pos_m, best);
        for s in cv.scores.iter().filter(|s| s.failure.is_none()) {
            let rows: Vec<&FoldRow> = cv.rows.iter().filter(|r| r.setting == s.setting).collect();
            assert_eq!(rows.len(), 5);
            assert_eq!(rows.iter().map(|r| r.test.n_poses).sum::<usize>(), 5);
            assert!(rows.iter().all(|r| r.train.n_poses == 4));
        }
        let e = cross_validate(
            Start::Fixed(&start),
            &data,
            &meas,
            &CalibOptions::default(),
            &settings,
            CvConfig::folds(1),
        )
        .unwrap_err();
        assert!(e.to_string().contains("at least 2 folds"), "{e}");
    }
}
