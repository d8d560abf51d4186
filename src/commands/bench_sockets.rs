//! `poecal bench sockets`: a ball-in-socket session held out by fixture position, as the
//! users of socket fixtures check a calibration (the experiments are
//! [`poecal::measurement::sockets::experiment`]'s functions; this prints their rows).
//!
//! 1. Methods, each trained on one fixture position and scored on the others (the anchor's
//!    protocol), then on all positions but one: nominal, poecal's default (cross-validated),
//!    the anchor's objective (every parameter, fixed regulariser, no cross-validation) and a
//!    grid of fixed settings (candidate × λ × compliance), the default against the best of
//!    the grid.
//! 2. Configurations per socket (8, 12, 20, all), leave one position out: chosen at random
//!    (`--draws` seeded draws, mean) and by the selector (D-optimality of the socket
//!    Jacobian with the centres eliminated, balanced over sockets).

use crate::cli::BenchSocketsArgs;
use anyhow::{Context, Result, bail};
use poecal::ingest::sockets::read_sockets;
use poecal::ingest::{SessionFile, SessionSource, load_model};
use poecal::measurement::prior::{Candidate, Prior};
use poecal::measurement::sockets::SocketSet;
use poecal::measurement::sockets::cv::{CvOptions, LAMBDAS};
use poecal::measurement::sockets::experiment::{HeldOut, Method, held_out, pooled, training_sets};
use poecal::measurement::sockets::fit::FitOptions;
use poecal::measurement::sockets::select::select_per_socket;
use poecal::model::Model;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use std::path::Path;

fn load(path: &Path) -> Result<(Model, SocketSet)> {
    let s = SessionFile::load(path).with_context(|| format!("reading {}", path.display()))?;
    let (_, model) = load_model(path, &s)?;
    let Ok(SessionSource::Sockets(cfg)) = s.source() else {
        bail!("{}: not a socket session ([sockets])", path.display());
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let rec = read_sockets(dir, cfg, &model, &mut Vec::new())?;
    Ok((model, rec.set))
}

fn run(model: &Model, data: &SocketSet, sets: &[Vec<usize>], m: &Method) -> Result<Vec<HeldOut>> {
    let mut rows = Vec::new();
    for t in sets {
        rows.extend(held_out(model, data, t, m)?);
    }
    Ok(rows)
}

fn line(name: &str, rows: &[HeldOut]) {
    let (rms, worst) = pooled(rows);
    let dist = rows
        .iter()
        .map(|r| r.distortion_m)
        .filter(|x| x.is_finite())
        .fold(f64::NAN, f64::max);
    let secs: f64 = rows.iter().map(|r| r.fit_s).sum::<f64>() / rows.len().max(1) as f64;
    println!(
        "  {:<46} {:>10.4} {:>10.4} {:>13.4} {:>8.3}",
        name,
        rms * 1e3,
        worst * 1e3,
        dist * 1e3,
        secs
    );
}

fn header() {
    println!(
        "  {:<46} {:>10} {:>10} {:>13} {:>8}",
        "method", "RMS (mm)", "worst (mm)", "max|dist| mm", "fit (s)"
    );
}

pub fn sockets(a: BenchSocketsArgs) -> Result<()> {
    let (model, data) = load(&a.session)?;
    println!(
        "bench sockets: {} ({} configurations, {} sockets, fixture positions {}; model {}{})",
        a.session.display(),
        data.configs.len(),
        data.sockets.len(),
        data.fixtures.join(", "),
        model.name,
        if model.mass.is_some() {
            ", with inertias"
        } else {
            ""
        }
    );
    let default = Method::Default(CvOptions::default());
    // One fit of every configuration with the setting the default chooses on them (median
    // of 5 runs), and the cross-validated choice itself.
    let t0 = std::time::Instant::now();
    let (_, opts) = poecal::measurement::sockets::experiment::fit_method(&model, &data, &default)?;
    let cv_s = t0.elapsed().as_secs_f64();
    let opts = opts.unwrap_or_default();
    let setting = poecal::measurement::sockets::experiment::describe(&opts);
    let mut times: Vec<f64> = (0..5)
        .map(|_| {
            let t = std::time::Instant::now();
            let _ = poecal::measurement::sockets::fit::fit(&model, &data, &opts);
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    println!(
        "  one fit of all {} configurations ({setting}): {:.3} s (median of 5); with the cross-validated choice: {:.3} s",
        data.configs.len(),
        times[2],
        cv_s
    );
    let anchor = Method::Anchor {
        lambda: a.anchor_lambda,
    };
    let comply: Vec<bool> = if model.mass.is_some() {
        vec![false, true]
    } else {
        vec![false]
    };
    for (protocol, loo) in [
        ("trained on one fixture position, scored on each other", false),
        ("trained on all positions but one, scored on it", true),
    ] {
        let sets = training_sets(&data, loo);
        println!("\n  held-out consistency, {protocol}:");
        header();
        for m in [Method::Nominal, default.clone(), anchor.clone()] {
            line(&m.name(), &run(&model, &data, &sets, &m)?);
        }
        let mut best: Option<(f64, String)> = None;
        for &c in &comply {
            for cand in Candidate::ALL {
                for &l in &LAMBDAS {
                    let m = Method::Fixed(FitOptions {
                        candidate: cand,
                        compliance: c,
                        prior: Prior {
                            lambda: l,
                            ..Prior::default()
                        },
                        ..FitOptions::default()
                    });
                    let rows = run(&model, &data, &sets, &m)?;
                    line(&format!("  fixed: {}", m.name()), &rows);
                    let (rms, _) = pooled(&rows);
                    if best.as_ref().is_none_or(|b| rms < b.0) {
                        best = Some((rms, m.name()));
                    }
                }
            }
        }
        let (d, _) = pooled(&run(&model, &data, &sets, &default)?);
        if let Some((b, name)) = best {
            println!(
                "  default {:.4} mm vs best fixed setting ({name}) {:.4} mm: {:+.1} %",
                d * 1e3,
                b * 1e3,
                (d / b - 1.0) * 100.0
            );
        }
    }
    // Configurations per socket, leave one position out.
    println!(
        "\n  configurations per socket (default method, leave one fixture position out; random: mean of {} draws):",
        a.draws
    );
    println!(
        "  {:>6} {:>12} {:>14} {:>14}",
        "per", "random (mm)", "selector (mm)", "sel./random"
    );
    let sets = training_sets(&data, true);
    let all = pooled(&run(&model, &data, &sets, &default)?).0;
    for &k in &a.sizes {
        let mut rand_sum = 0.0;
        let mut sel_rows = Vec::new();
        for t in &sets {
            let train = data.with_fixtures(|f| t.contains(&f));
            let chosen = select_per_socket(&model, &train, k);
            let sub = subset_with_rest(&data, &train, &chosen);
            sel_rows.extend(held_out(&model, &sub, t, &default)?);
        }
        for d in 0..a.draws {
            let mut rows = Vec::new();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(a.seed + d as u64);
            for t in &sets {
                let train = data.with_fixtures(|f| t.contains(&f));
                let mut chosen = Vec::new();
                for s in 0..train.sockets.len() {
                    let mut idx: Vec<usize> = (0..train.configs.len())
                        .filter(|&i| train.configs[i].socket == s)
                        .collect();
                    idx.shuffle(&mut rng);
                    chosen.extend(idx.into_iter().take(k));
                }
                chosen.sort();
                let sub = subset_with_rest(&data, &train, &chosen);
                rows.extend(held_out(&model, &sub, t, &default)?);
            }
            rand_sum += pooled(&rows).0;
        }
        let r = rand_sum / a.draws.max(1) as f64;
        let s = pooled(&sel_rows).0;
        println!("  {:>6} {:>12.4} {:>14.4} {:>14.3}", k, r * 1e3, s * 1e3, s / r);
    }
    println!("  {:>6} {:>12.4} {:>14} {:>14}", "all", all * 1e3, "-", "-");
    Ok(())
}

/// `data` with the training positions' configurations cut to `chosen` (indices into
/// `train.configs`) and the other positions whole.
fn subset_with_rest(data: &SocketSet, train: &SocketSet, chosen: &[usize]) -> SocketSet {
    let keep: std::collections::BTreeSet<i64> = chosen.iter().map(|&i| train.configs[i].config_id).collect();
    let in_train: std::collections::BTreeSet<i64> = train.configs.iter().map(|c| c.config_id).collect();
    SocketSet {
        configs: data
            .configs
            .iter()
            .filter(|c| !in_train.contains(&c.config_id) || keep.contains(&c.config_id))
            .cloned()
            .collect(),
        ..data.clone()
    }
}
