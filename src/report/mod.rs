//! `report.html`: one self-contained page per output folder (inline SVG charts, inline CSS,
//! no JavaScript, no network) that a calibration engineer opens instead of reading tables.
//!
//! The report reads only the tables of a folder: each `*.parquet` is identified by the
//! `poecal.table` key of its Parquet metadata (its schema), falling back to the file name,
//! and grouped into runs by the name's suffix (`verification_ga_O2` → run `ga_O2`, see
//! [`folder`]). It knows nothing of the runner. [`write_run`] writes the page of a
//! pipeline run (`folder.rs` → `run.rs`, and `paper.rs` when the folder holds the paper's
//! experiments); [`write_fleet`] the page of a nightly dataset (`fleet.rs`). Charts are drawn
//! by `plot.rs` (plotters' SVG backend); the page by `html.rs`.
//!
//! Every figure is a `<figure class="plot">` whose border colour encodes its number
//! (`rgb(200, 200, 100 + k)`), so a screenshot test can find each chart's rectangle.

mod fleet;
mod folder;
mod html;
mod paper;
mod plan;
mod plot;
mod run;
mod sockets;

use std::path::{Path, PathBuf};

/// Errors of writing a report; each names the file or chart at fault.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{0}")]
    Table(#[from] crate::table::TableError),
    #[error("{path}: {message}")]
    Read { path: String, message: String },
    #[error("chart '{chart}': {message}")]
    Chart { chart: String, message: String },
    #[error("{0}: no tables to report on (is this a poecal output folder?)")]
    Empty(String),
    #[error(transparent)]
    Write(#[from] crate::catalog::IoError),
}

/// Writes `OUT/report.html` for the pipeline run in `out`; returns its path.
pub fn write_run(out: &Path) -> Result<PathBuf, ReportError> {
    let f = folder::Folder::open(out)?;
    let page = run::page(&f)?;
    let path = out.join("report.html");
    crate::catalog::atomic::write_text(&path, &page)?;
    Ok(path)
}

/// Writes `OUT/report.html` for the nightly dataset in `out` (Hive-partitioned tables);
/// returns its path.
pub fn write_fleet(out: &Path) -> Result<PathBuf, ReportError> {
    let page = fleet::page(out)?;
    let path = out.join("report.html");
    crate::catalog::atomic::write_text(&path, &page)?;
    Ok(path)
}
