//! The reference of `poecal bench ingest`: a bare polars CSV → Parquet copy of the same two
//! logs with the same compression as poecal's tables (Snappy), no validation, no unit
//! conversion, no quarantine. Timed in process, after the ingest children ran.

use anyhow::{Context, Result};
use polars::prelude::{CsvReadOptions, ParquetCompression, ParquetWriter, SerReader};
use std::path::Path;
use std::time::Instant;

/// Reads `names` (CSV files in `dir`) with polars and writes each as Snappy Parquet into
/// `out`; returns (wall s of the whole copy, wall s of reading alone).
pub fn bare_copy(dir: &Path, names: &[&str], out: &Path) -> Result<(f64, f64)> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let t0 = Instant::now();
    let mut t_read = 0.0;
    for name in names {
        let path = dir.join(name);
        let tr = Instant::now();
        let mut df = CsvReadOptions::default()
            .with_has_header(true)
            .try_into_reader_with_file_path(Some(path.clone()))
            .and_then(|r| r.finish())
            .with_context(|| format!("reading {} with polars", path.display()))?;
        t_read += tr.elapsed().as_secs_f64();
        let target = out.join(Path::new(name).with_extension("parquet"));
        let f = std::fs::File::create(&target).with_context(|| format!("creating {}", target.display()))?;
        ParquetWriter::new(f)
            .with_compression(ParquetCompression::Snappy)
            .finish(&mut df)
            .with_context(|| format!("writing {}", target.display()))?;
    }
    Ok((t0.elapsed().as_secs_f64(), t_read))
}
