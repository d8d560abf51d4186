//! poecal's integration tests: one binary (as ripgrep does), one module per feature, each
//! running the `poecal` binary on small data or the library on bundled sessions. The index
//! from feature to module is `tests/README.md`; shared helpers are in [`common`] (running the
//! binary, scratch folders, reading summaries) and [`screen`] (screenshots).
//!
//! Run one feature with a filter: `cargo test --release --test it golden::`.

mod common;
mod screen;

mod accuracy;
mod bag;
mod cli;
mod compliance;
mod conditions;
mod docs;
mod fleet;
// The fuzz entry points are behind the library's `fuzzing` feature, which the tests turn on
// (Cargo.toml's dev-dependency on poecal itself).
mod fuzz_readers;
mod golden;
mod hostile;
mod ingest;
mod kinds;
mod lab_sets;
mod layering;
mod pipeline;
mod plan;
mod plan_loop;
mod readme_queries;
mod report;
mod robot;
mod slurm;
mod sockets;
mod table_session;
mod viewer;
