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
//! - `map`: the full set with the documented prior and λ = 1e-6;
//! - `cv`: 5-fold cross-validation over the 3 candidates × λ ∈ {0, 1e-7, 1e-6, 1e-5}, then
//!   the chosen setting refitted on all training poses;
//!
//! and the held-out RMS position error printed (mm, mean over sessions and training sets),
//! with the fraction of held-out errors inside 2σ_P for the full fit and the CV choice.

use crate::cli::BenchAccuracyArgs;
use anyhow::{Context, Result, bail};
use poecal::identification::{DeviationSummary, Measurement};
use poecal::measurement::cv::{Setting, cross_validate};
use poecal::measurement::prior::Candidate;
use poecal::measurement::uncertainty::predicted_pos_std;
use poecal::measurement::{CalibOptions, Data, Estimate, Measure, MeasurementKind, solve};
use poecal::model::Model;
use poecal::sim::session::SessionConfig;
use poecal::{catalog, table};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

const METHODS: [&str; 5] = ["full", "offsets_base_tool", "base_tool", "map", "cv"];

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

/// RMS held-out position error of a model, and how many errors are inside 2σ_P.
fn held_out(
    cal: &poecal::measurement::Calibration,
    cand: Candidate,
    test: &[Measurement],
    meas: &Measure,
) -> (f64, usize) {
    let mut inside = 0;
    let devs: Vec<_> = test
        .iter()
        .map(|m| {
            let d = poecal::identification::deviation(&m.t_meas, &cal.model.fk_unchecked(&m.q).end);
            inside += (d.pos_m <= 2.0 * predicted_pos_std(cal, meas, cand, &m.q)) as usize;
            d
        })
        .collect();
    (DeviationSummary::from_deviations(&devs).rms_pos_m, inside)
}

/// The five methods on one training set; (method index, rms, inside).
fn methods(
    nominal: &Model,
    train: &[Measurement],
    test: &[Measurement],
    seed: u64,
) -> Result<Vec<(f64, usize)>> {
    let meas = Measure::new(MeasurementKind::Pose, 0);
    let start = Estimate::of(nominal);
    let data = Data::Poses(train.to_vec());
    let base = CalibOptions {
        max_iterations: 20,
        ..CalibOptions::default()
    };
    let fit = |cand: Candidate, lambda: f64| -> Result<(f64, usize)> {
        let mut o = base.clone();
        o.candidate = cand;
        o.prior.lambda = lambda;
        let cal = solve(&start, &data, &meas, &o)?;
        Ok(held_out(&cal, cand, test, &meas))
    };
    let settings: Vec<Setting> = Candidate::ALL
        .iter()
        .flat_map(|&candidate| [0.0, 1e-7, 1e-6, 1e-5].map(|lambda| Setting { candidate, lambda }))
        .collect();
    let cv = cross_validate(&start, &data, &meas, &base, &settings, 5, seed)?;
    let c = cv.chosen().setting;
    Ok(vec![
        fit(Candidate::Full, 0.0)?,
        fit(Candidate::OffsetsBaseTool, 0.0)?,
        fit(Candidate::BaseTool, 0.0)?,
        fit(Candidate::Full, 1e-6)?,
        fit(c.candidate, c.lambda)?,
    ])
}

pub fn accuracy(a: BenchAccuracyArgs) -> Result<()> {
    let t0 = std::time::Instant::now();
    let text = std::fs::read_to_string("datasets/pa10-sim-real/simulate.toml")
        .context("reading datasets/pa10-sim-real/simulate.toml (run from the repository root)")?;
    let base: SessionConfig = toml::from_str(&text)?;
    let nominal = Model::from_toml_file(Path::new("datasets/models/pa10.toml"))?;
    let _ = std::fs::remove_dir_all(&a.dir);
    println!(
        "held-out RMS position error (mm), pose measurement, mean over {} sessions × {} training sets; {} dwells per session",
        a.seeds, a.sets, a.poses
    );
    println!(
        "  level       train  held-out |   {:>8} {:>8} {:>8} {:>8} {:>8} | 2σ: full     cv",
        "full", "off+b+t", "base+t", "map", "cv"
    );
    for level in ["low", "paper-like"] {
        let sessions: Vec<Vec<Measurement>> = (0..a.seeds)
            .map(|s| {
                let dir: PathBuf = a.dir.join(format!("{level}-{s}"));
                session_poses(&base, level, a.seed + s as u64, a.poses, &dir)
            })
            .collect::<Result<_>>()?;
        for &n in &a.sizes {
            let mut acc = vec![Acc::default(); METHODS.len()];
            let mut n_test = 0;
            for (si, poses) in sessions.iter().enumerate() {
                if poses.len() < n + 10 {
                    bail!(
                        "session {level}-{si}: {} poses, too few for {n} training poses",
                        poses.len()
                    );
                }
                for set in 0..a.sets {
                    let mut rng = ChaCha8Rng::seed_from_u64(1000 * si as u64 + set as u64);
                    let mut idx: Vec<usize> = (0..poses.len()).collect();
                    for i in (1..idx.len()).rev() {
                        idx.swap(i, rng.random_range(0..=i));
                    }
                    let train: Vec<Measurement> = idx[..n].iter().map(|&i| poses[i].clone()).collect();
                    let test: Vec<Measurement> = idx[n..].iter().map(|&i| poses[i].clone()).collect();
                    n_test = test.len();
                    for (k, (rms, inside)) in methods(&nominal, &train, &test, set as u64 + 1)?
                        .into_iter()
                        .enumerate()
                    {
                        acc[k].rms_sum_m += rms;
                        acc[k].runs += 1;
                        acc[k].inside += inside;
                        acc[k].held += test.len();
                    }
                }
            }
            let mm = |k: usize| acc[k].rms_sum_m / acc[k].runs as f64 * 1e3;
            let cover = |k: usize| 100.0 * acc[k].inside as f64 / acc[k].held as f64;
            println!(
                "  {level:<11} {n:>5} {n_test:>9} |   {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} | {:>7.1} % {:>5.1} %",
                mm(0),
                mm(1),
                mm(2),
                mm(3),
                mm(4),
                cover(0),
                cover(4)
            );
        }
    }
    println!("({:.1} s)", t0.elapsed().as_secs_f64());
    if !a.keep {
        let _ = std::fs::remove_dir_all(&a.dir);
    }
    Ok(())
}
