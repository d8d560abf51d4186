//! `poecal bench select --pools 1000,10000,100000`: how the selection scales with the
//! candidate pool. Each (pool size, strategy) runs in a child process that draws the
//! pool's joint vectors, builds the information pool (per-pose Jacobian blocks K_p and
//! G_p = K_pᵀK_p: the set-up) and selects with the default strategy of `select` (or the
//! paper's GA), timing both and reading the peak resident memory of each from
//! /proc/self/status (VmHWM, reset between the phases through /proc/self/clear_refs).
//! The parent fits time ∝ N^a and memory ∝ N^b by least squares on log–log.

use super::bench::kind_setup;
use super::load_model;
use crate::cli::BenchSelectArgs;
use anyhow::{Context, Result, bail};
use poecal::observability::{ColumnScaling, Index, InfoPool};
use poecal::select::{Strategy, ga::Ga};
use poecal::sim;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::time::Instant;

/// The selection index of the scale bench (the pipelines' default).
const INDEX: Index = Index::O2;

pub fn scale(a: &BenchSelectArgs) -> Result<()> {
    if !a.scale_child.is_empty() {
        return child(a);
    }
    let default = poecal::stages::select::SelectParams::default().strategy;
    println!(
        "bench select --pools: random {} poses within ±15° of home, L = {}, {INDEX}, measurement {}, {} threads; one child process per size and strategy",
        a.model.display(),
        a.poses_per_set,
        a.measurement,
        rayon::current_num_threads()
    );
    println!(
        "{:>8} {:<9} {:>10} {:>13} {:>10} {:>15} {:>9} {:>12}",
        "pool", "strategy", "set-up s", "set-up +MB", "select s", "select +MB", "value", "evaluations"
    );
    let mut fits: BTreeMap<&str, Vec<(f64, f64)>> = BTreeMap::new();
    let mut last_base = f64::NAN;
    for &n in &a.pools {
        let mut strategies = vec![default];
        if n <= a.scale_ga_max && default != Strategy::Ga {
            strategies.push(Strategy::Ga);
        }
        for s in strategies {
            let r = run_child(a, n, s)?;
            last_base = r["base_kb"];
            let mb = |k: f64| k / 1024.0;
            println!(
                "{:>8} {:<9} {:>10.3} {:>13.1} {:>10.3} {:>15.1} {:>9.5} {:>12}",
                n,
                s.name(),
                r["setup_s"],
                mb(r["setup_peak_kb"]),
                r["select_s"],
                mb(r["select_extra_kb"]),
                r["value"],
                r["evaluations"]
            );
            let nf = n as f64;
            if s == default {
                fits.entry("set-up time").or_default().push((nf, r["setup_s"]));
                fits.entry("set-up memory")
                    .or_default()
                    .push((nf, r["setup_peak_kb"]));
                fits.entry("selection time")
                    .or_default()
                    .push((nf, r["select_s"]));
                fits.entry("selection memory")
                    .or_default()
                    .push((nf, r["select_extra_kb"]));
            } else {
                fits.entry("GA selection time")
                    .or_default()
                    .push((nf, r["select_s"]));
            }
        }
    }
    let base = last_base / 1024.0;
    println!("\ngrowth over the pool sizes (least squares on log–log):");
    for (what, pts) in &fits {
        if let Some(e) = exponent(pts) {
            println!("  {what:<18} ∝ N^{e:.2}");
        }
    }
    println!(
        "(+MB: peak resident memory of the phase above the resident memory at its start; the process held {base:.0} MB before the set-up at the largest pool)"
    );
    Ok(())
}

/// Least-squares slope of ln y on ln x (None with fewer than two usable points).
fn exponent(pts: &[(f64, f64)]) -> Option<f64> {
    let p: Vec<(f64, f64)> = pts
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if p.len() < 2 {
        return None;
    }
    let n = p.len() as f64;
    let (mx, my) = (
        p.iter().map(|q| q.0).sum::<f64>() / n,
        p.iter().map(|q| q.1).sum::<f64>() / n,
    );
    let sxx: f64 = p.iter().map(|q| (q.0 - mx) * (q.0 - mx)).sum();
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Runs one measurement in a child and parses its `key=value` lines.
fn run_child(a: &BenchSelectArgs, n: usize, s: Strategy) -> Result<BTreeMap<String, f64>> {
    let (n_s, l_s, seed_s) = (n.to_string(), a.poses_per_set.to_string(), a.seed.to_string());
    let model = a.model.display().to_string();
    let kind = a.measurement.to_string();
    let out = super::child(&[
        "bench",
        "select",
        "--scale-child",
        &n_s,
        s.name(),
        "--poses-per-set",
        &l_s,
        "--seed",
        &seed_s,
        "--model",
        &model,
        "--measurement",
        &kind,
    ])?;
    let mut r = BTreeMap::new();
    for line in out.lines() {
        if let Some((k, v)) = line.split_once('=')
            && let Ok(x) = v.trim().parse::<f64>()
        {
            r.insert(k.trim().to_string(), x);
        }
    }
    for k in [
        "setup_s",
        "setup_peak_kb",
        "select_s",
        "select_extra_kb",
        "value",
        "evaluations",
    ] {
        if !r.contains_key(k) {
            bail!(
                "the scale child for pool {n} ({}) printed no {k}: {out}",
                s.name()
            );
        }
    }
    Ok(r)
}

/// Resident memory (kB) of this process: the current (`VmRSS`) or peak (`VmHWM`) value.
fn status_kb(field: &str) -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with(field))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
}

/// Resets the peak resident memory to the current one (Linux: `5` into clear_refs).
fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// The child: draw the pool, build it, select; prints key=value lines.
fn child(a: &BenchSelectArgs) -> Result<()> {
    let n: usize = a.scale_child[0].parse().context("--scale-child N")?;
    let strategy: Strategy = a.scale_child[1].parse()?;
    let model = load_model(&a.model)?;
    let home = sim::paper_home_pose();
    let mut rng = ChaCha8Rng::seed_from_u64(a.seed);
    let qs: Vec<Vec<f64>> = (0..n)
        .map(|_| sim::random_joints_near(&mut rng, &model, &home, 15f64.to_radians()))
        .collect();
    let ids: Vec<i64> = (0..n as i64).collect();
    let (est, meas) = kind_setup(&model, a.measurement);
    reset_peak();
    let base = status_kb("VmRSS:").unwrap_or(f64::NAN);
    let t0 = Instant::now();
    let pool = InfoPool::for_kind(&est, &meas, &ids, &qs, None, ColumnScaling::None)?;
    let setup_s = t0.elapsed().as_secs_f64();
    let setup_peak = status_kb("VmHWM:").unwrap_or(f64::NAN) - base;
    reset_peak();
    let before = status_kb("VmRSS:").unwrap_or(f64::NAN);
    let t1 = Instant::now();
    let sel = strategy
        .selector(&Ga::paper())
        .select(&pool, a.poses_per_set, INDEX, a.seed)?;
    let select_s = t1.elapsed().as_secs_f64();
    let extra = status_kb("VmHWM:").unwrap_or(f64::NAN) - before;
    println!("base_kb={base}\nsetup_s={setup_s}\nsetup_peak_kb={setup_peak}\nselect_s={select_s}");
    println!(
        "select_extra_kb={extra}\nvalue={}\nevaluations={}",
        sel.value, sel.evaluations
    );
    Ok(())
}
