//! `poecal bench select`: every strategy on every index on one random pool (the paper's
//! configuration by default), timed in the same run, then per index which strategy is best
//! and whether the default strategy of `select` is within 0.1 % of the best value (of all,
//! and of the best of the paper's GA, DETMAX and the hybrid) and within 100 ms.

use super::bench::{kind_setup, median};
use super::load_model;
use crate::cli::BenchSelectArgs;
use anyhow::{Context, Result};
use poecal::observability::{ColumnScaling, Index, InfoPool, Workspace};
use poecal::select::{self, Selector, Strategy, exchange::Exchange, ga::Ga};
use poecal::sim;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// One strategy on one index: name, value, min s, median s.
struct Row {
    name: &'static str,
    value: f64,
    tmin: f64,
    tmed: f64,
}

/// The strategies compared.
fn strategies(only: &[String]) -> Vec<Box<dyn Selector>> {
    let all: Vec<Box<dyn Selector>> = vec![
        Box::new(Ga::paper()),
        Box::new(select::detmax::Detmax::default()),
        Box::new(select::hybrid::Hybrid::default()),
        Box::new(select::greedy::Greedy),
        Box::new(Exchange::default()),
    ];
    let mut all = all;
    // Tuning aid: POECAL_EXCHANGE_VARIANTS="restarts:o1_full_swap:shortlist[:o1_first],…"
    // adds exchange variants (e.g. "0:1:0,1:0:50,0:0:50:0").
    for v in std::env::var("POECAL_EXCHANGE_VARIANTS")
        .unwrap_or_default()
        .split(',')
    {
        let f: Vec<&str> = v.split(':').collect();
        if f.len() >= 3 {
            all.push(Box::new(Exchange {
                restarts: f[0].parse().unwrap_or(0),
                small_pool_work: 0,
                o1_full_swap: f[1] == "1",
                swap_shortlist: f[2].parse().unwrap_or(0),
                o1_first: f.get(3) != Some(&"0"),
                subsample: f.get(4).and_then(|x| x.parse().ok()).unwrap_or(0.0),
            }));
        }
    }
    all.into_iter()
        .filter(|s| only.is_empty() || only.iter().any(|o| o.eq_ignore_ascii_case(s.name())))
        .collect()
}

pub fn select(a: BenchSelectArgs) -> Result<()> {
    if !a.scale_child.is_empty() || !a.pools.is_empty() {
        return super::bench_select_scale::scale(&a);
    }
    let model = load_model(&a.model)?;
    let (l, repeats, seed) = (a.poses_per_set, a.repeats.max(1), a.seed);
    let home = sim::paper_home_pose();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let qs: Vec<Vec<f64>> = (0..a.pool)
        .map(|_| sim::random_joints_near(&mut rng, &model, &home, 15f64.to_radians()))
        .collect();
    let ids: Vec<i64> = (0..a.pool as i64).collect();
    let t0 = Instant::now();
    let (est, meas) = kind_setup(&model, a.measurement);
    let pool = InfoPool::for_kind(&est, &meas, &ids, &qs, None, ColumnScaling::None)?;
    let t_pool = t0.elapsed().as_secs_f64();
    println!(
        "bench select: pool {} random {} poses within ±15° of home, L = {}, measurement {} ({} rows per pose), m = {} parameters, unscaled columns, {} threads",
        a.pool,
        model.name,
        l,
        a.measurement,
        pool.rows,
        pool.m,
        rayon::current_num_threads()
    );
    println!(
        "pool set-up (Jacobians + information matrices): {:.1} ms\n",
        t_pool * 1e3
    );
    let mut ws = Workspace::new(pool.m);
    println!("random baseline over {} sets (mean ± std):", a.random_sets);
    for idx in Index::ALL {
        let (mean, std, _, max) = select::random::random_stats(&pool, l, idx, a.random_sets, seed + 1);
        println!("  {idx}: {mean:.5} ± {std:.5} (best {max:.5})");
    }
    println!();
    println!(
        "{:<8} {:<4} {:>9} {:>10} {:>12} {:>11} {:>9} {:>9} {:>8}",
        "strategy", "idx", "min ms", "median ms", "evals", "evals/s", "value", "its O1", "its O2"
    );
    let strategies = strategies(&a.only);
    let mut table: Vec<(Index, Vec<Row>)> = Vec::new();
    for idx in Index::ALL {
        let mut rows = Vec::new();
        for s in &strategies {
            let mut times = Vec::with_capacity(repeats);
            let mut last = None;
            for _ in 0..repeats {
                let t = Instant::now();
                let sel = s.select(&pool, l, idx, seed)?;
                times.push(t.elapsed().as_secs_f64());
                last = Some(sel);
            }
            let sel = last.context("no repetition ran")?;
            let tmin = times.iter().cloned().fold(f64::INFINITY, f64::min);
            let tmed = median(&mut times);
            println!(
                "{:<8} {:<4} {:>9.1} {:>10.1} {:>12} {:>11.0} {:>9.5} {:>9.5} {:>8.5}",
                s.name(),
                idx.name(),
                tmin * 1e3,
                tmed * 1e3,
                sel.evaluations,
                sel.evaluations as f64 / tmed,
                sel.value,
                pool.index_of(&sel.set, Index::O1, &mut ws),
                pool.index_of(&sel.set, Index::O2, &mut ws),
            );
            rows.push(Row {
                name: s.name(),
                value: sel.value,
                tmin,
                tmed,
            });
        }
        table.push((idx, rows));
    }
    summary(&table);
    Ok(())
}

/// Per index: every strategy's value and median time, the best one, and whether the
/// default strategy of `select` is within 0.1 % of the best (of all, and of GA / DETMAX /
/// hybrid) and 100 ms. (The first row named like the default is the default's settings.)
fn summary(table: &[(Index, Vec<Row>)]) {
    let dname = poecal::stages::select::SelectParams::default().strategy.name();
    println!("\nper index (value @ median ms); checked: {dname}, the default strategy of `select`");
    let mut all_ok = true;
    for (idx, rows) in table {
        let cells: Vec<String> = rows
            .iter()
            .map(|r| format!("{} {:.5} @ {:.0}", r.name, r.value, r.tmed * 1e3))
            .collect();
        let best = rows.iter().fold(None::<&Row>, |b, r| match b {
            Some(b) if b.value >= r.value => Some(b),
            _ => Some(r),
        });
        let ref_best = rows
            .iter()
            .filter(|r| {
                [Strategy::Ga, Strategy::Detmax, Strategy::Hybrid]
                    .iter()
                    .any(|s| s.name() == r.name)
            })
            .map(|r| r.value)
            .fold(f64::NEG_INFINITY, f64::max);
        let Some(best) = best else { continue };
        let verdict = match rows.iter().find(|r| r.name == dname) {
            Some(d) => {
                let gap = |v: f64| 100.0 * (v - d.value) / v;
                let ok = d.value >= best.value * (1.0 - 1e-3)
                    && d.value >= ref_best * (1.0 - 1e-3)
                    && d.tmed <= 0.1;
                all_ok &= ok;
                format!(
                    "default {dname}: {:+.3} % below best, {:+.3} % below best of ga/detmax/hybrid, {:.0} ms (min {:.0}) → {}",
                    gap(best.value),
                    gap(ref_best),
                    d.tmed * 1e3,
                    d.tmin * 1e3,
                    if ok { "OK" } else { "MISSED" }
                )
            }
            None => {
                all_ok = false;
                format!("{dname} not run")
            }
        };
        println!("  {idx}: {} | best {} | {verdict}", cells.join(", "), best.name);
    }
    println!(
        "default ({dname}) within 0.1 % of the best value and within 100 ms on every index: {}",
        if all_ok { "yes" } else { "no" }
    );
}
