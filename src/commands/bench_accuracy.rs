//! `poecal bench accuracy`: held-out accuracy on small calibration sets.
//!
//! Sessions: `datasets/pa10-sim-real/simulate.toml` ("paper-like" unmodelled errors) and the
//! same without its `[unmodelled]` errors and per-dwell orientation error ("low": compliance
//! and tracker noise only), each with several seeds (a new robot and session per seed),
//! simulated by a child `poecal simulate` and taken through ingest, poses and register by a
//! child `poecal run` (the default pipeline). On the registered poses of each session, for
//! each training-set size and several random training sets (the other poses held out), the
//! same training poses are calibrated (measurement `pose`, from the nominal model) by:
//! - `full`, `offsets_base_tool`, `base_tool`: each named candidate, plain least squares;
//! - `map`: the full set with the documented prior and λ = `--map-lambda` (1e-6);
//! - `cv`: k-fold cross-validation (`--cv-folds`, 10) over the 3 candidates × `--cv-lambdas`
//!   (the stage's default λ ∈ {0, 3e-7, 1e-6, 3e-6}), then
//!   the chosen setting refitted on all training poses;
//! - `default`: what `poecal calibrate` does with no setting given
//!   ([`poecal::measurement::cv::choose`] with its default choice: the three candidates at
//!   λ = 2σ̂² from the data, 10 folds), refitted on all training poses;
//!
//! - `full+c`: the full set plus one joint compliance per loaded joint (plain least squares),
//!   from the nominal model with the simulator's point masses as its bodies
//!   ([`poecal::model::inertia::MassProperties::point_masses_at_frames`]);
//! - `dflt+c`: the default choice from that model: cross-validation over every candidate
//!   with and without compliance, so compliance is kept only where it predicts better;
//!
//! and the held-out RMS position error printed (mm, mean over sessions and training sets),
//! with the fraction of held-out errors inside 2σ_P for the full fit and the CV choice.

use crate::cli::BenchAccuracyArgs;
use anyhow::{Context, Result, bail};
use poecal::identification::{DeviationSummary, Measurement};
use poecal::measurement::cv::{Choice, CvConfig, Rule, Setting, Start, choose, cross_validate};
use poecal::measurement::prior::Candidate;
use poecal::measurement::uncertainty::predicted_pos_std;
use poecal::measurement::{CalibOptions, Data, Estimate, Measure, kinds, solve};
use poecal::model::Model;
use poecal::sim::session::SessionConfig;
use poecal::{catalog, table};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

const METHODS: [&str; 8] = [
    "full",
    "offsets_base_tool",
    "base_tool",
    "map",
    "cv",
    "default",
    "full+compliance",
    "default+compliance",
];

/// Simulates one session (level, seed) in `dir` and returns its registered poses.
fn session_poses(
    base: &SessionConfig,
    level: &str,
    seed: u64,
    poses: usize,
    dir: &Path,
) -> Result<Vec<Measurement>> {
    let model = std::fs::canonicalize("datasets/models/pa10.toml").context("datasets/models/pa10.toml")?;
    let mut cfg = base.clone();
    cfg.seed = seed;
    cfg.robot_seed = None;
    cfg.n_poses = poses;
    cfg.model = model.display().to_string();
    if level == "low" {
        cfg.unmodelled = None;
        cfg.tracker_rot_dwell_noise_deg = 0.0;
    }
    std::fs::create_dir_all(dir)?;
    let config = dir.join("simulate.toml");
    catalog::atomic::write_text(&config, &toml::to_string(&cfg)?)?;
    super::child(&[
        "simulate",
        "--config",
        &config.display().to_string(),
        "--out",
        &dir.display().to_string(),
    ])?;
    let sf = std::fs::read_to_string("datasets/pa10-sim/session.toml")?
        .replace("../models/pa10.toml", &model.display().to_string());
    catalog::atomic::write_text(&dir.join("session.toml"), &sf)?;
    let out = dir.join("out");
    let (session, out_s) = (
        dir.join("session.toml").display().to_string(),
        out.display().to_string(),
    );
    super::child(&[
        "run",
        "pipelines/default.toml",
        "--session",
        &session,
        "--out",
        &out_s,
        "--rerun",
        "off",
        "-q",
        "--set",
        "split.verify=10",
    ])?;
    let p = out.join("measured_poses.parquet");
    Ok(table::codec::decode_measurements(&table::read_table(&p)?, 7, &p)?)
}

/// One method's held-out errors and 2σ_P hits.
#[derive(Default, Clone)]
struct Acc {
    rms_sum_m: f64,
    runs: usize,
    inside: usize,
    held: usize,
}

/// One fit's RMS position error on the training and the held-out poses, and how many
/// held-out errors are inside 2σ_P.
struct Fit {
    train_rms_m: f64,
    test_rms_m: f64,
    inside: usize,
}

fn rms(cal: &poecal::measurement::Calibration, poses: &[Measurement]) -> f64 {
    let devs: Vec<_> = poses
        .iter()
        .map(|m| poecal::identification::deviation(&m.t_meas, &cal.model.fk_loaded(&m.q, None).end))
        .collect();
    DeviationSummary::from_deviations(&devs).rms_pos_m
}

/// The fit's errors (see [`Fit`]).
fn assess(
    cal: &poecal::measurement::Calibration,
    cand: Candidate,
    train: &[Measurement],
    test: &[Measurement],
    meas: &Measure,
) -> Fit {
    let inside = test
        .iter()
        .filter(|m| {
            let e = (cal.model.fk_loaded(&m.q, None).end.trans - m.t_meas.trans).norm();
            e <= 2.0 * predicted_pos_std(cal, meas, cand, &m.q)
        })
        .count();
    Fit {
        train_rms_m: rms(cal, train),
        test_rms_m: rms(cal, test),
        inside,
    }
}

/// The methods of [`METHODS`] on one training set, the setting CV chose, and whether the
/// default from the model with masses kept compliance.
fn methods(
    nominal: &Model,
    train: &[Measurement],
    test: &[Measurement],
    seed: u64,
    a: &BenchAccuracyArgs,
    masses_kg: &[f64],
) -> Result<(Vec<Fit>, Setting, bool)> {
    let meas = Measure::new(kinds::POSE, 0);
    let start = Estimate::of(nominal);
    let data = Data::Poses(train.to_vec());
    let mut base = CalibOptions {
        max_iterations: 20,
        ..CalibOptions::default()
    };
    (base.prior.link_m, base.prior.link_rad) = (a.prior_link, a.prior_link);
    let fit = |cand: Candidate, lambda: f64| -> Result<Fit> {
        let mut o = base.clone();
        o.candidate = cand;
        o.prior.lambda = lambda;
        let cal = solve(&start, &data, &meas, &o)?;
        Ok(assess(&cal, cand, train, test, &meas))
    };
    let settings: Vec<Setting> = Candidate::ALL
        .iter()
        .flat_map(|&candidate| {
            a.cv_lambdas
                .iter()
                .map(move |&lambda| Setting::new(candidate, lambda))
        })
        .collect();
    let cfg = CvConfig {
        folds: a.cv_folds,
        repeats: a.cv_repeats,
        seed,
        rule: a.cv_rule.parse::<Rule>().map_err(anyhow::Error::msg)?,
    };
    let cv = cross_validate(Start::Fixed(&start), &data, &meas, &base, &settings, cfg)?;
    let c = cv.chosen().setting;
    // What `poecal calibrate` does with no setting given (λ from the data).
    let choice = Choice {
        seed,
        ..Choice::default()
    };
    let chosen = choose(Start::Fixed(&start), &data, &start, &data, &meas, &base, &choice)?;
    let default = {
        let cal = solve(&start, &data, &meas, &chosen.options)?;
        assess(&cal, chosen.options.candidate, train, test, &meas)
    };
    // The same from the model with the simulator's point masses as its bodies.
    let mut loaded = nominal.clone();
    loaded.mass = Some(poecal::model::inertia::MassProperties::point_masses_at_frames(
        nominal, masses_kg,
    ));
    let start_c = Estimate::of(&loaded);
    let full_c = {
        let o = CalibOptions {
            compliance: true,
            ..base.clone()
        };
        assess(
            &solve(&start_c, &data, &meas, &o)?,
            Candidate::Full,
            train,
            test,
            &meas,
        )
    };
    let chosen_c = choose(
        Start::Fixed(&start_c),
        &data,
        &start_c,
        &data,
        &meas,
        &base,
        &choice,
    )?;
    let default_c = {
        let cal = solve(&start_c, &data, &meas, &chosen_c.options)?;
        assess(&cal, chosen_c.options.candidate, train, test, &meas)
    };
    Ok((
        vec![
            fit(Candidate::Full, 0.0)?,
            fit(Candidate::OffsetsBaseTool, 0.0)?,
            fit(Candidate::BaseTool, 0.0)?,
            fit(Candidate::Full, a.map_lambda)?,
            fit(c.candidate, c.lambda)?,
            default,
            full_c,
            default_c,
        ],
        c,
        chosen_c.options.compliance,
    ))
}

/// Training sets of size `n` drawn from `poses` (seeded by session and set): (train, test).
fn draw(poses: &[Measurement], n: usize, si: usize, set: usize) -> (Vec<Measurement>, Vec<Measurement>) {
    let mut rng = ChaCha8Rng::seed_from_u64(1000 * si as u64 + set as u64);
    let mut idx: Vec<usize> = (0..poses.len()).collect();
    for i in (1..idx.len()).rev() {
        idx.swap(i, rng.random_range(0..=i));
    }
    (
        idx[..n].iter().map(|&i| poses[i].clone()).collect(),
        idx[n..].iter().map(|&i| poses[i].clone()).collect(),
    )
}

/// What the targets of the issue ask, per table row.
#[derive(Default)]
struct Verdict {
    rows: usize,
    cv_within_5pct_of_best: usize,
    small_rows: usize,
    cv_beats_full_small: usize,
    cover_rows_in_band: usize,
}

pub fn accuracy(a: BenchAccuracyArgs) -> Result<()> {
    let t0 = std::time::Instant::now();
    let text = std::fs::read_to_string("datasets/pa10-sim-real/simulate.toml")
        .context("reading datasets/pa10-sim-real/simulate.toml (run from the repository root)")?;
    let base: SessionConfig = toml::from_str(&text)?;
    let nominal = Model::from_toml_file(Path::new("datasets/models/pa10.toml"))?;
    let _ = std::fs::remove_dir_all(&a.dir);
    println!(
        "held-out RMS position error (mm), pose measurement, mean over {} sessions × {} training sets; {} dwells per session; CV {} folds × {} repeats, rule {}, λ ∈ {:?}",
        a.seeds, a.sets, a.poses, a.cv_folds, a.cv_repeats, a.cv_rule, a.cv_lambdas
    );
    println!(
        "  level       train  held-out | {:>8} | {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} | {:>8} {:>8} {:>6} | cv/best cv/full dflt/best | 2σ: full     cv | CV chose",
        "full:trn", "full", "off+b+t", "base+t", "map", "cv", "default", "full+c", "dflt+c", "kept"
    );
    let mut verdict = Verdict::default();
    for level in ["low", "paper-like"] {
        let sessions: Vec<Vec<Measurement>> = (0..a.seeds)
            .map(|s| {
                let dir: PathBuf = a.dir.join(format!("{level}-{s}"));
                session_poses(&base, level, a.seed + s as u64, a.poses, &dir)
            })
            .collect::<Result<_>>()?;
        for &n in &a.sizes {
            let mut acc = vec![Acc::default(); METHODS.len()];
            let mut train_sum_m = 0.0;
            let mut chose: std::collections::BTreeMap<String, usize> = Default::default();
            let mut n_test = 0;
            let mut kept_c = 0;
            for (si, poses) in sessions.iter().enumerate() {
                if poses.len() < n + 10 {
                    bail!(
                        "session {level}-{si}: {} poses, too few for {n} training poses",
                        poses.len()
                    );
                }
                for set in 0..a.sets {
                    let (train, test) = draw(poses, n, si, set);
                    n_test = test.len();
                    let (fits, c, kept) =
                        methods(&nominal, &train, &test, set as u64 + 1, &a, &base.link_masses_kg)?;
                    kept_c += kept as usize;
                    *chose
                        .entry(format!("{} {}", short(c.candidate), lambda(c.lambda)))
                        .or_default() += 1;
                    train_sum_m += fits[0].train_rms_m;
                    for (k, f) in fits.iter().enumerate() {
                        acc[k].rms_sum_m += f.test_rms_m;
                        acc[k].runs += 1;
                        acc[k].inside += f.inside;
                        acc[k].held += test.len();
                    }
                }
            }
            let mm = |k: usize| acc[k].rms_sum_m / acc[k].runs as f64 * 1e3;
            let cover = |k: usize| 100.0 * acc[k].inside as f64 / acc[k].held as f64;
            let best = (0..3).map(mm).fold(f64::INFINITY, f64::min);
            let (vs_best, vs_full) = (mm(4) / best - 1.0, mm(4) / mm(0) - 1.0);
            verdict.rows += 1;
            verdict.cv_within_5pct_of_best += (vs_best <= 0.05) as usize;
            if n <= 30 {
                verdict.small_rows += 1;
                verdict.cv_beats_full_small += (mm(4) < mm(0)) as usize;
            }
            verdict.cover_rows_in_band +=
                [cover(0), cover(4)].iter().all(|c| (90.0..=98.0).contains(c)) as usize;
            let runs = acc[0].runs as f64;
            let chose: Vec<String> = chose.iter().map(|(k, v)| format!("{k} ×{v}")).collect();
            println!(
                "  {level:<11} {n:>5} {n_test:>9} | {:>8.3} | {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} | {:>8.3} {:>8.3} {:>6} | {:>+6.1}% {:>+6.1}% {:>+8.1}% | {:>7.1} % {:>5.1} % | {}",
                train_sum_m / runs * 1e3,
                mm(0),
                mm(1),
                mm(2),
                mm(3),
                mm(4),
                mm(5),
                mm(6),
                mm(7),
                format!("{kept_c}/{}", acc[0].runs),
                100.0 * vs_best,
                100.0 * vs_full,
                100.0 * (mm(5) / (0..4).map(mm).fold(f64::INFINITY, f64::min) - 1.0),
                cover(0),
                cover(4),
                chose.join(", ")
            );
        }
    }
    println!(
        "targets: CV within 5 % of the best single candidate in {}/{} rows; CV below the plain full fit in {}/{} rows with ≤ 30 training poses; 2σ coverage of full and CV within 90–98 % in {}/{} rows",
        verdict.cv_within_5pct_of_best,
        verdict.rows,
        verdict.cv_beats_full_small,
        verdict.small_rows,
        verdict.cover_rows_in_band,
        verdict.rows
    );
    println!("({:.1} s)", t0.elapsed().as_secs_f64());
    if !a.keep {
        let _ = std::fs::remove_dir_all(&a.dir);
    }
    Ok(())
}

fn short(c: Candidate) -> &'static str {
    match c {
        Candidate::Full => "full",
        Candidate::OffsetsBaseTool => "off+b+t",
        Candidate::BaseTool => "base+t",
    }
}

fn lambda(l: f64) -> String {
    if l == 0.0 {
        "λ0".into()
    } else {
        format!("λ{l:e}")
    }
}
