//! Tables on disk: Parquet or CSV (by file extension) through polars, validated against
//! the schemas in `schemas/`, written atomically (through [`crate::io::atomic`]) with the
//! schema's key-value metadata in Parquet files. [`codec`] turns domain types into tables and
//! back.

pub mod codec;
pub mod guard;
pub mod stamp;
pub use guard::{read_user_table, read_user_table_with_schema};

use crate::schema::{self, ColumnType, Schema};
use polars::prelude::*;
use std::path::Path;

/// Errors of table I/O and validation. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    #[error(
        "{path}: missing column '{column}' (table '{table}' needs: {expected}); rename the column or fix the export"
    )]
    MissingColumn {
        path: String,
        table: String,
        column: String,
        expected: String,
    },
    #[error("{path}: column '{column}' has type {found}, expected {expected}")]
    WrongType {
        path: String,
        column: String,
        found: String,
        expected: String,
    },
    #[error("{path}: row {row}, column '{column}': {message}")]
    BadValue {
        path: String,
        row: usize,
        column: String,
        message: String,
    },
    #[error("{path}: unsupported file extension (use .parquet or .csv)")]
    Extension { path: String },
    #[error(transparent)]
    Schema(#[from] schema::SchemaError),
    #[error(transparent)]
    File(#[from] crate::io::IoError),
}

pub(crate) fn io_err(path: &Path, e: impl std::fmt::Display) -> TableError {
    TableError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Format {
    Parquet,
    Csv,
}

fn format_of(path: &Path) -> Result<Format, TableError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
    {
        Some(e) if e == "parquet" || e == "pq" => Ok(Format::Parquet),
        Some(e) if e == "csv" => Ok(Format::Csv),
        _ => Err(TableError::Extension {
            path: path.display().to_string(),
        }),
    }
}

/// Reads a Parquet or CSV file (a reader's panic on a damaged file is an error; for files
/// a user names see [`read_user_table`]).
pub fn read_table(path: &Path) -> Result<DataFrame, TableError> {
    read_table_with_schema(path).map(|(df, _)| df)
}

/// [`read_table`], with the schema the file records: the `poecal.table` key of a Parquet
/// file's metadata (written by [`write_table`]); None for a CSV file and for a Parquet file
/// without the key (another tool's).
pub fn read_table_with_schema(path: &Path) -> Result<(DataFrame, Option<String>), TableError> {
    guard::catch(path, || read_table_unguarded(path))
}

/// The `poecal.table` key of Parquet key-value metadata.
const SCHEMA_KEY: &str = "poecal.table";

/// The schema a Parquet file records in its metadata (None without the key); reads the
/// footer only.
pub fn recorded_schema(path: &Path) -> Result<Option<String>, TableError> {
    guard::catch(path, || {
        let f = std::fs::File::open(path).map_err(|e| io_err(path, e))?;
        let mut r = ParquetReader::new(f);
        Ok(schema_of(&mut r, path)?)
    })
}

fn schema_of(r: &mut ParquetReader<std::fs::File>, path: &Path) -> Result<Option<String>, TableError> {
    let md = r.get_metadata().map_err(|e| io_err(path, e))?;
    Ok(md.key_value_metadata().as_ref().and_then(|kv| {
        kv.iter()
            .find(|k| k.key == SCHEMA_KEY)
            .and_then(|k| k.value.clone())
    }))
}

fn read_table_unguarded(path: &Path) -> Result<(DataFrame, Option<String>), TableError> {
    match format_of(path)? {
        Format::Parquet => {
            let f = std::fs::File::open(path).map_err(|e| io_err(path, e))?;
            let mut r = ParquetReader::new(f);
            // The footer is read once: the reader keeps the metadata it fetched.
            let schema = schema_of(&mut r, path)?;
            Ok((r.finish().map_err(|e| io_err(path, e))?, schema))
        }
        Format::Csv => {
            let df = CsvReadOptions::default()
                .with_has_header(true)
                .with_infer_schema_length(None)
                .try_into_reader_with_file_path(Some(path.to_path_buf()))
                .and_then(|r| r.finish())
                .map_err(|e| csv_error(path, e))?;
            check_delimiter(&df, path)?;
            Ok((df, None))
        }
    }
}

/// Reads every column of a Parquet file, one column at a time, and drops it (panics are
/// errors): what the Parquet guard's child does. Each page is decoded as by
/// [`read_table`], but the memory holds one column at most, so the check of a large log
/// costs a fraction of the page faults of reading it whole.
pub fn read_parquet_by_column(path: &Path) -> Result<(), TableError> {
    guard::catch(path, || {
        let open = || std::fs::File::open(path).map_err(|e| io_err(path, e));
        let mut first = ParquetReader::new(open()?);
        let n = first.schema().map_err(|e| io_err(path, e))?.len();
        let meta = first.get_metadata().map_err(|e| io_err(path, e))?.clone();
        for i in 0..n {
            let mut r = ParquetReader::new(open()?);
            r.set_metadata(meta.clone());
            r.with_projection(Some(vec![i]))
                .finish()
                .map_err(|e| io_err(path, e))?;
        }
        Ok(())
    })
}

/// A CSV read error, located when the cause is bytes that are not UTF-8 (polars does not
/// say where).
fn csv_error(path: &Path, e: PolarsError) -> TableError {
    if let Ok(bytes) = std::fs::read(path)
        && let Err(m) = crate::textfile::decode(&bytes, "table")
    {
        return io_err(path, m);
    }
    io_err(path, e)
}

/// A table read as one column whose name holds `;` or tabs was written with another
/// separator.
fn check_delimiter(df: &DataFrame, path: &Path) -> Result<(), TableError> {
    let names = df.get_column_names();
    let [only] = names.as_slice() else {
        return Ok(());
    };
    for (c, name) in [(';', "semicolons"), ('\t', "tabs")] {
        if only.contains(c) {
            return Err(io_err(
                path,
                format!(
                    "the header line has no commas but {name}: poecal reads comma-separated CSV with '.' decimals"
                ),
            ));
        }
    }
    Ok(())
}

/// The first row of `col` that keeps it from having type `want` (for a type error).
fn first_offender(col: &Column, want: ColumnType) -> Option<String> {
    if want == ColumnType::I64 && col.dtype().is_float() {
        let f = col.cast(&DataType::Float64).ok()?;
        let r = f
            .f64()
            .ok()?
            .iter()
            .position(|v| v.is_some_and(|x| x.fract() != 0.0 || !x.is_finite()))?;
        let v = f.f64().ok()?.get(r)?;
        return Some(format!(" (row {}: {v} is not an integer)", r + 1));
    }
    let as_str = col.cast(&DataType::String).ok()?;
    let ca = as_str.str().ok()?;
    ca.iter().enumerate().find_map(|(r, v)| {
        let v = v?;
        let ok = match want {
            ColumnType::I64 => v.trim().parse::<i64>().is_ok(),
            ColumnType::F64 => v.trim().parse::<f64>().is_ok(),
            _ => true,
        };
        (!ok).then(|| format!(" (row {}: '{}')", r + 1, v.chars().take(40).collect::<String>()))
    })
}

/// Writes `df` atomically to `path` (Parquet with the schema's metadata, or CSV) and
/// returns the content hash of the bytes written ([`crate::io::hash`]).
pub fn write_table(
    df: &mut DataFrame,
    path: &Path,
    schema: &Schema,
    n_joints: usize,
) -> Result<u64, TableError> {
    let format = format_of(path)?;
    let mut hash = 0;
    crate::io::atomic::write_with(path, |f| -> Result<(), TableError> {
        let mut w = stamp::HashingWriter::new(&mut *f);
        match format {
            Format::Parquet => {
                let present = |c: &str| df.column(c).is_ok();
                let md = KeyValueMetadata::from_static(schema.parquet_metadata(n_joints, &present));
                // Snappy: fast, and read by every Parquet reader (polars, pyarrow, DuckDB).
                ParquetWriter::new(&mut w)
                    .with_compression(ParquetCompression::Snappy)
                    .with_key_value_metadata(Some(md))
                    .finish(df)
                    .map_err(|e| io_err(path, e))?;
            }
            Format::Csv => CsvWriter::new(&mut w)
                .include_header(true)
                .finish(df)
                .map_err(|e| io_err(path, e))?,
        }
        let h = w.finish();
        hash = h.0;
        // The stamp tells poecal's own Parquet tables from files that may be damaged.
        if format == Format::Parquet {
            stamp::set(f, h);
        }
        Ok(())
    })?;
    Ok(hash)
}

/// Checks that `df` has every column of `schema` with a compatible type.
pub fn validate(df: &DataFrame, schema: &Schema, n_joints: usize, path: &Path) -> Result<(), TableError> {
    let cols = schema.columns(n_joints);
    let expected = cols
        .iter()
        .map(|c| c.name.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    for c in &cols {
        // An optional column may be absent; a repeated optional family all or none.
        if c.spec.optional && df.column(&c.name).is_err() {
            let mut family = cols.iter().filter(|o| std::ptr::eq(o.spec, c.spec));
            if family.all(|o| df.column(&o.name).is_err()) {
                continue;
            }
        }
        let col = df.column(&c.name).map_err(|_| TableError::MissingColumn {
            path: path.display().to_string(),
            table: schema.table.clone(),
            column: c.name.clone(),
            expected: expected.clone(),
        })?;
        let ok = match c.spec.dtype {
            ColumnType::I64 => col.dtype().is_integer(),
            ColumnType::F64 => col.dtype().is_primitive_numeric(),
            ColumnType::Str => matches!(col.dtype(), DataType::String),
            ColumnType::Bool => matches!(col.dtype(), DataType::Boolean),
        };
        // An empty table's column types are unknown (a CSV of a header only reads as str).
        if !ok && df.height() > 0 {
            return Err(TableError::WrongType {
                path: path.display().to_string(),
                column: c.name.clone(),
                found: format!(
                    "{}{}",
                    col.dtype(),
                    first_offender(col, c.spec.dtype).unwrap_or_default()
                ),
                expected: format!("{:?}", c.spec.dtype).to_lowercase(),
            });
        }
        if !c.spec.values.is_empty()
            && let Ok(ca) = col.str()
            && let Some((row, v)) = ca.iter().enumerate().find_map(|(r, v)| {
                v.filter(|v| !c.spec.values.iter().any(|x| x == v))
                    .map(|v| (r, v))
            })
        {
            return Err(bad(
                path,
                row,
                &c.name,
                format!("value '{v}' is not one of {}", c.spec.values.join(", ")),
            ));
        }
    }
    Ok(())
}

/// A numeric column as f64 values; nulls and non-finite values are errors naming the row.
pub fn f64_column(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<f64>, TableError> {
    f64_values(df.column(name).map_err(|e| io_err(path, e))?, name, path)
}

/// A numeric column as f64 chunks (cast when it is not f64; a shared copy when it is).
fn as_f64(col: &Column, path: &Path) -> Result<Float64Chunked, TableError> {
    let c = col.cast(&DataType::Float64).map_err(|e| io_err(path, e))?;
    Ok(c.f64().map_err(|e| io_err(path, e))?.clone())
}

/// An integer column as i64 chunks (cast when it is not i64; a shared copy when it is).
fn as_i64(col: &Column, path: &Path) -> Result<Int64Chunked, TableError> {
    let c = col.cast(&DataType::Int64).map_err(|e| io_err(path, e))?;
    Ok(c.i64().map_err(|e| io_err(path, e))?.clone())
}

/// The values of a column without nulls, chunk by chunk into one vector.
fn copy_values<T: PolarsNumericType>(ca: &ChunkedArray<T>) -> Vec<T::Native> {
    let mut out = Vec::with_capacity(ca.len());
    for arr in ca.downcast_iter() {
        out.extend_from_slice(arr.values().as_slice());
    }
    out
}

/// [`f64_column`] of a column taken out of its table.
pub fn f64_values(col: &Column, name: &str, path: &Path) -> Result<Vec<f64>, TableError> {
    let ca = as_f64(col, path)?;
    // Chunks without nulls and with finite values only (the common case) are copied whole.
    if ca.null_count() == 0 {
        let out = copy_values(&ca);
        if out.iter().all(|x| x.is_finite()) {
            return Ok(out);
        }
    }
    ca.iter()
        .enumerate()
        .map(|(row, v)| match v {
            Some(x) if x.is_finite() => Ok(x),
            Some(x) => Err(bad(path, row, name, format!("value {x} is not finite"))),
            None => Err(bad(path, row, name, "value is missing".into())),
        })
        .collect()
}

/// Visits the values of a numeric column at the rows where `keep` is true, in order, as
/// (index among the kept rows, value); a null at a kept row is an error naming the row, with
/// `missing` as the message. Other rows may be null.
pub fn for_kept_f64(
    col: &Column,
    keep: &[bool],
    path: &Path,
    missing: &str,
    mut visit: impl FnMut(usize, f64),
) -> Result<(), TableError> {
    let name = col.name().to_string();
    let ca = as_f64(col, path)?;
    let (mut row, mut kept) = (0, 0);
    for arr in ca.downcast_iter() {
        let values = arr.values().as_slice();
        let validity = arr.validity();
        for (k, &v) in values.iter().enumerate() {
            if keep.get(row).copied().unwrap_or(false) {
                if validity.is_some_and(|b| !b.get_bit(k)) {
                    return Err(bad(path, row, &name, missing.into()));
                }
                visit(kept, v);
                kept += 1;
            }
            row += 1;
        }
    }
    Ok(())
}

/// A numeric column whose NaN means "not measured" (the orientation errors of point
/// measurements): like [`f64_column`], but NaN is kept (±inf and nulls are still errors).
pub fn f64_column_nan(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<f64>, TableError> {
    let ca = as_f64(df.column(name).map_err(|e| io_err(path, e))?, path)?;
    ca.iter()
        .enumerate()
        .map(|(row, v)| match v {
            Some(x) if x.is_finite() || x.is_nan() => Ok(x),
            Some(x) => Err(bad(path, row, name, format!("value {x} is not finite"))),
            None => Err(bad(path, row, name, "value is missing".into())),
        })
        .collect()
}

/// An integer column as i64 values (no nulls).
pub fn i64_column(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<i64>, TableError> {
    i64_values(df.column(name).map_err(|e| io_err(path, e))?, name, path)
}

/// [`i64_column`] of a column taken out of its table.
pub fn i64_values(col: &Column, name: &str, path: &Path) -> Result<Vec<i64>, TableError> {
    let ca = as_i64(col, path)?;
    if ca.null_count() == 0 {
        return Ok(copy_values(&ca));
    }
    ca.iter()
        .enumerate()
        .map(|(row, v)| v.ok_or_else(|| bad(path, row, name, "value is missing".into())))
        .collect()
}

/// Visits the values of an integer column in order, as (row, value), without copying the
/// column; a null is an error naming its row.
pub fn for_each_i64(
    col: &Column,
    name: &str,
    path: &Path,
    mut visit: impl FnMut(usize, i64),
) -> Result<(), TableError> {
    let ca = as_i64(col, path)?;
    if ca.null_count() > 0 {
        let row = ca.iter().position(|v| v.is_none()).unwrap_or(0);
        return Err(bad(path, row, name, "value is missing".into()));
    }
    let mut row = 0;
    for arr in ca.downcast_iter() {
        for &v in arr.values().as_slice() {
            visit(row, v);
            row += 1;
        }
    }
    Ok(())
}

/// Takes column `name` out of `df` (so that it is freed once its values are copied).
pub fn take_column(df: &mut DataFrame, name: &str, path: &Path) -> Result<Column, TableError> {
    df.drop_in_place(name).map_err(|e| io_err(path, e))
}

pub(crate) fn bad(path: &Path, row: usize, column: &str, message: String) -> TableError {
    TableError::BadValue {
        path: path.display().to_string(),
        // 1-based data row, as a spreadsheet or `sed -n` would count it after the header
        row: row + 1,
        column: column.to_string(),
        message,
    }
}

pub(crate) fn joint_matrix(df: &DataFrame, n: usize, path: &Path) -> Result<Vec<Vec<f64>>, TableError> {
    let cols: Vec<Vec<f64>> = (1..=n)
        .map(|i| f64_column(df, &format!("q_{i}"), path))
        .collect::<Result<_, _>>()?;
    Ok((0..df.height())
        .map(|r| cols.iter().map(|c| c[r]).collect())
        .collect())
}

/// The measured joint torques `tau_1 … tau_n` by row, None when the table has none of
/// them; a table with some but not all is an error naming the first one missing, and a
/// null or non-finite value one naming its row.
pub(crate) fn torque_matrix(
    df: &DataFrame,
    n: usize,
    path: &Path,
) -> Result<Option<Vec<Vec<f64>>>, TableError> {
    let names: Vec<String> = (1..=n).map(|i| format!("tau_{i}")).collect();
    if names.iter().all(|c| df.column(c).is_err()) {
        return Ok(None);
    }
    if let Some(missing) = names.iter().find(|c| df.column(c).is_err()) {
        return Err(TableError::MissingColumn {
            path: path.display().to_string(),
            table: "measured joint torques".into(),
            column: missing.clone(),
            expected: format!("{} (every joint's torque, or none)", names.join(", ")),
        });
    }
    let cols: Vec<Vec<f64>> = names
        .iter()
        .map(|c| f64_column(df, c, path))
        .collect::<Result<_, _>>()?;
    Ok(Some(
        (0..df.height())
            .map(|r| cols.iter().map(|c| c[r]).collect())
            .collect(),
    ))
}

/// The columns `tau_1 … tau_n` of `taus` (rows as in the table); none when `taus` is None.
pub(crate) fn torque_columns(taus: Option<Vec<&[f64]>>) -> Vec<Column> {
    let Some(taus) = taus else {
        return Vec::new();
    };
    let n = taus.first().map(|t| t.len()).unwrap_or(0);
    (0..n)
        .map(|i| {
            Column::new(
                format!("tau_{}", i + 1).into(),
                taus.iter().map(|t| t[i]).collect::<Vec<f64>>(),
            )
        })
        .collect()
}

pub(crate) fn check_unique(ids: &[i64], path: &Path) -> Result<(), TableError> {
    let mut seen = std::collections::HashMap::with_capacity(ids.len());
    for (row, id) in ids.iter().enumerate() {
        if let Some(first) = seen.insert(*id, row) {
            return Err(bad(
                path,
                row,
                "pose_id",
                format!("pose_id {id} repeats row {}", first + 1),
            ));
        }
    }
    Ok(())
}

/// A string column as values (nulls are errors naming the row).
pub fn str_column(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<String>, TableError> {
    let col = df.column(name).map_err(|e| io_err(path, e))?;
    let ca = col.str().map_err(|e| io_err(path, e))?;
    ca.iter()
        .enumerate()
        .map(|(row, v)| {
            v.map(|s| s.to_string())
                .ok_or_else(|| bad(path, row, name, "value is missing".into()))
        })
        .collect()
}

/// A boolean column as values (nulls read as false).
pub fn bool_column(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<bool>, TableError> {
    let col = df.column(name).map_err(|e| io_err(path, e))?;
    Ok(col
        .bool()
        .map_err(|e| io_err(path, e))?
        .iter()
        .map(|v| v.unwrap_or(false))
        .collect())
}

/// A table from named columns of equal length.
pub fn frame_from(columns: Vec<Column>) -> Result<DataFrame, TableError> {
    let h = columns.first().map(|c| c.len()).unwrap_or(0);
    DataFrame::new(h, columns).map_err(|e| io_err(Path::new("<table>"), e))
}

/// `row` with the column order and types of `like`, columns matched by name (a table written
/// before keeps its layout; nulls in a new row must not change a column's type); a column
/// `like` has and `row` lacks, or one that does not cast, is left out.
pub fn conform(row: &DataFrame, like: &DataFrame) -> DataFrame {
    let cols: Vec<Column> = like
        .columns()
        .iter()
        .filter_map(|c| {
            let mine = row.column(c.name()).ok()?;
            let dt: &DataType = c.dtype();
            mine.cast(dt).ok()
        })
        .collect();
    DataFrame::new(row.height(), cols).unwrap_or_else(|_| row.clone())
}

/// `a` over `b` (read from `path`), columns matched by name: a column one of them lacks
/// (robots with different joint counts have different `q_i` columns) is null there, as
/// `union_by_name` does.
pub fn stack_by_name(mut a: DataFrame, mut b: DataFrame, path: &Path) -> Result<DataFrame, TableError> {
    let missing = |from: &DataFrame, to: &DataFrame| -> Vec<(String, DataType)> {
        from.columns()
            .iter()
            .filter(|c| to.column(c.name()).is_err())
            .map(|c| (c.name().to_string(), c.dtype().clone()))
            .collect()
    };
    for (name, dtype) in missing(&a, &b) {
        let nulls = Series::full_null(name.as_str().into(), b.height(), &dtype);
        b.with_column(Column::from(nulls)).map_err(|e| io_err(path, e))?;
    }
    for (name, dtype) in missing(&b, &a) {
        let nulls = Series::full_null(name.as_str().into(), a.height(), &dtype);
        a.with_column(Column::from(nulls)).map_err(|e| io_err(path, e))?;
    }
    let order: Vec<String> = a.get_column_names().iter().map(|s| s.to_string()).collect();
    let b = b.select(order).map_err(|e| io_err(path, e))?;
    a.vstack(&b).map_err(|e| io_err(path, e))
}
