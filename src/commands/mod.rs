//! Subcommand implementations, one file per family: [`run`] (pipelines and fleets),
//! [`stage`] (the single-stage commands, which run the stage kinds), [`sim`] (simulate,
//! roundtrip), [`bench`], [`bench_kinds`] and [`bench_accuracy`] (benchmarks) and [`inspect`] (stages, tables, schema).

mod bench;
mod bench_accuracy;
mod bench_kinds;
mod inspect;
pub mod model;
pub mod plan;
mod run;
mod sim;
mod stage;

use crate::cli::{BenchWhat, Cli, Command};
use anyhow::Result;
use poecal::model::Model;
use std::path::Path;

pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run(a) => run::run_pipeline(a, cli.quiet),
        Command::Stages => inspect::stages(),
        Command::Tables { dir } => inspect::tables(&dir),
        Command::Schema { table } => inspect::schema(table.as_deref()),
        Command::Roundtrip(a) => sim::roundtrip(a),
        Command::Simulate(a) => sim::simulate(a),
        Command::Fk(a) => stage::fk(a),
        Command::Calibrate(a) => stage::calibrate(a),
        Command::Select(a) => stage::select(a),
        Command::Ingest(a) => stage::ingest(a),
        Command::Poses(a) => stage::poses(a),
        Command::Model(a) => model::run(a),
        Command::Plan(a) => plan::run(a, cli.quiet),
        Command::Bench(b) => match b.what {
            BenchWhat::Fleet(a) => bench::fleet(a),
            BenchWhat::Ingest(a) => bench::ingest(a),
            BenchWhat::Select(a) => bench::select(a),
            BenchWhat::Plan(a) => bench::plan(a),
            BenchWhat::Kinds(a) => bench_kinds::kinds(a),
            BenchWhat::Accuracy(a) => bench_accuracy::accuracy(a),
        },
    }
}

fn load_model(path: &Path) -> Result<Model> {
    Ok(Model::from_toml_file(path)?)
}

/// Peak resident set size of this process (kB), from /proc/self/status.
pub fn peak_rss_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
}
