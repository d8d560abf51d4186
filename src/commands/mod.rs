//! Subcommand implementations, one file per family: [`run`] (pipelines and fleets),
//! [`stage`] (the single-stage commands, which run the stage kinds), [`sim`] (simulate,
//! roundtrip), [`bench`], [`bench_kinds`] and [`bench_accuracy`] (benchmarks) and [`inspect`] (stages, tables, schema).

mod bag;
mod bench;
mod bench_accuracy;
mod bench_bag;
mod bench_copy;
mod bench_defaults;
mod bench_kinds;
mod bench_select;
mod bench_select_scale;
mod bench_sockets;
mod inspect;
pub mod model;
pub mod plan;
mod run;
mod sim;
mod stage;

use crate::cli::{BenchWhat, Cli, Command};
use anyhow::{Context, Result, bail};
use poecal::model::Model;
use std::path::Path;

pub fn run(cli: Cli) -> Result<()> {
    if !matches!(cli.command, Command::CheckParquet { .. }) {
        poecal::table::guard::set_parquet_guard(parquet_in_child);
    }
    match cli.command {
        Command::Run(a) => run::run_pipeline(a, cli.quiet),
        Command::Stages => inspect::stages(),
        Command::Tables { dir } => inspect::tables(&dir),
        Command::Schema { table } => inspect::schema(table.as_deref()),
        Command::CheckParquet { file } => Ok(poecal::table::read_parquet_by_column(&file)?),
        Command::Roundtrip(a) => sim::roundtrip(a),
        Command::Simulate(a) => sim::simulate(a),
        Command::SimulateSockets(a) => sim::simulate_sockets(a),
        Command::Fk(a) => stage::fk(a),
        Command::Calibrate(a) => stage::calibrate(a),
        Command::Select(a) => stage::select(a),
        Command::Ingest(a) => stage::ingest(a),
        Command::Poses(a) => stage::poses(a),
        Command::Model(a) => model::run(a),
        Command::Bag(a) => bag::run(a),
        Command::Plan(a) => plan::run(a, cli.quiet),
        Command::Bench(b) => match b.what {
            BenchWhat::Fleet(a) => bench::fleet(a),
            BenchWhat::Ingest(a) => bench::ingest(a),
            BenchWhat::Select(a) => bench_select::select(a),
            BenchWhat::Plan(a) => bench::plan(a),
            BenchWhat::Kinds(a) => bench_kinds::kinds(a),
            BenchWhat::Accuracy(a) => bench_accuracy::accuracy(a),
            BenchWhat::Defaults(a) => bench_defaults::defaults(a),
            BenchWhat::Sockets(a) => bench_sockets::sockets(a),
        },
    }
}

/// A model file; a default like `datasets/models/pa10.toml` that is not here (poecal run
/// outside a checkout) is the copy built into poecal.
fn load_model(path: &Path) -> Result<Model> {
    if !path.exists()
        && let Some(bytes) = path.to_str().and_then(crate::bundled::file)
    {
        let text = std::str::from_utf8(bytes)?;
        return Ok(Model::from_toml_str(
            text,
            &format!("{} (bundled)", path.display()),
        )?);
    }
    Ok(Model::from_toml_file(path)?)
}

/// The Parquet guard: the file is read in a child `poecal check-parquet` first.
fn parquet_in_child(path: &Path) -> std::result::Result<(), String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find the poecal binary: {e}"))?;
    poecal::table::guard::check_in_child(&exe, path)
}

/// Runs this binary as a child; returns (wall s, stdout, peak RSS kB).
pub(crate) fn timed_child(args: &[&str]) -> Result<(f64, String, Option<u64>)> {
    let exe = std::env::current_exe().context("locating the poecal binary")?;
    let t0 = std::time::Instant::now();
    let out = std::process::Command::new(exe)
        .args(args)
        .arg("--report-peak-memory")
        .output()
        .context("running a child poecal")?;
    let dt = t0.elapsed().as_secs_f64();
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        bail!("child poecal {:?} failed: {stderr}", args);
    }
    let kb = stderr
        .lines()
        .find_map(|l| l.strip_prefix("peak_rss_kb="))
        .and_then(|v| v.parse().ok());
    Ok((dt, String::from_utf8_lossy(&out.stdout).into_owned(), kb))
}

/// Runs `poecal ARGS` as a child; its stdout.
pub(crate) fn child(args: &[&str]) -> Result<String> {
    let exe = std::env::current_exe().context("locating the poecal binary")?;
    let out = std::process::Command::new(exe)
        .args(args)
        .output()
        .context("running a child poecal")?;
    if !out.status.success() {
        bail!(
            "poecal {:?} failed: {}",
            args,
            String::from_utf8_lossy(&out.stderr)
        );
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// The calibration iterations as a table on stdout (`poecal calibrate`, `poecal roundtrip`).
fn print_iterations(its: &[poecal::measurement::IterationRecord]) {
    println!("  iter   ΔP mean (mm)   ΔP max (mm)   ΔR mean (rad)   ΔR max (rad)   cond(K)");
    for r in its {
        println!(
            "  {:>4}   {:>12.6}   {:>11.6}   {:>13.3e}   {:>12.3e}   {:>7.1}",
            r.iteration,
            r.summary.mean_pos_m * 1e3,
            r.summary.max_pos_m * 1e3,
            r.summary.mean_rot_rad,
            r.summary.max_rot_rad,
            r.condition_number
        );
    }
    if let Some((r, s)) = its.last().and_then(|r| r.status.map(|s| (r, s))) {
        println!(
            "  {} after {} iterations (scaled gradient {:.1e})",
            s.describe(),
            r.iteration,
            r.gradient
        );
    }
}

/// Peak resident set size of this process (kB), from /proc/self/status.
pub fn peak_rss_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
}
