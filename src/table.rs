//! Tables on disk: Parquet or CSV (by file extension) through polars, validated against
//! the schemas in `schemas/`, written atomically (temporary file + rename) with the schema's
//! key-value metadata in Parquet files.

use crate::identification::Measurement;
use crate::lie::Se3;
use crate::schema::{self, ColumnType, Schema};
use nalgebra::Vector3;
use polars::prelude::*;
use std::path::{Path, PathBuf};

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
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> TableError {
    TableError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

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

/// Reads a Parquet or CSV file.
pub fn read_table(path: &Path) -> Result<DataFrame, TableError> {
    match format_of(path)? {
        Format::Parquet => {
            let f = std::fs::File::open(path).map_err(|e| io_err(path, e))?;
            ParquetReader::new(f).finish().map_err(|e| io_err(path, e))
        }
        Format::Csv => CsvReadOptions::default()
            .with_has_header(true)
            .with_infer_schema_length(None)
            .try_into_reader_with_file_path(Some(path.to_path_buf()))
            .and_then(|r| r.finish())
            .map_err(|e| io_err(path, e)),
    }
}

/// Writes `df` atomically to `path` (Parquet with the schema's metadata, or CSV).
pub fn write_table(
    df: &mut DataFrame,
    path: &Path,
    schema: &Schema,
    n_joints: usize,
) -> Result<(), TableError> {
    let format = format_of(path)?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| io_err(path, e))?;
    }
    let tmp = tmp_path(path);
    let result = (|| -> Result<(), TableError> {
        let mut f = std::fs::File::create(&tmp).map_err(|e| io_err(&tmp, e))?;
        match format {
            Format::Parquet => {
                let md = KeyValueMetadata::from_static(schema.parquet_metadata(n_joints));
                // Snappy: fast, and read by every Parquet reader (polars, pyarrow, DuckDB).
                ParquetWriter::new(&mut f)
                    .with_compression(ParquetCompression::Snappy)
                    .with_key_value_metadata(Some(md))
                    .finish(df)
                    .map_err(|e| io_err(path, e))?;
            }
            Format::Csv => {
                CsvWriter::new(&mut f)
                    .include_header(true)
                    .finish(df)
                    .map_err(|e| io_err(path, e))?;
            }
        }
        f.sync_all().map_err(|e| io_err(&tmp, e))?;
        std::fs::rename(&tmp, path).map_err(|e| io_err(path, e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes a text file atomically (temporary file + rename).
pub fn write_text_atomic(path: &Path, text: &str) -> Result<(), TableError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| io_err(path, e))?;
    }
    let tmp = tmp_path(path);
    std::fs::write(&tmp, text).map_err(|e| io_err(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_err(path, e)
    })
}

fn tmp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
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
        if !ok {
            return Err(TableError::WrongType {
                path: path.display().to_string(),
                column: c.name.clone(),
                found: col.dtype().to_string(),
                expected: format!("{:?}", c.spec.dtype).to_lowercase(),
            });
        }
    }
    Ok(())
}

/// A numeric column as f64 values; nulls and non-finite values are errors naming the row.
pub fn f64_column(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<f64>, TableError> {
    let col = df.column(name).map_err(|e| io_err(path, e))?;
    let cast;
    let ca = if col.dtype() == &DataType::Float64 {
        col.f64().map_err(|e| io_err(path, e))?
    } else {
        cast = col.cast(&DataType::Float64).map_err(|e| io_err(path, e))?;
        cast.f64().map_err(|e| io_err(path, e))?
    };
    ca.iter()
        .enumerate()
        .map(|(row, v)| match v {
            Some(x) if x.is_finite() => Ok(x),
            Some(x) => Err(bad(path, row, name, format!("value {x} is not finite"))),
            None => Err(bad(path, row, name, "value is missing".into())),
        })
        .collect()
}

/// An integer column as i64 values (no nulls).
pub fn i64_column(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<i64>, TableError> {
    let col = df.column(name).map_err(|e| io_err(path, e))?;
    let cast = col.cast(&DataType::Int64).map_err(|e| io_err(path, e))?;
    let ca = cast.i64().map_err(|e| io_err(path, e))?;
    ca.iter()
        .enumerate()
        .map(|(row, v)| v.ok_or_else(|| bad(path, row, name, "value is missing".into())))
        .collect()
}

fn bad(path: &Path, row: usize, column: &str, message: String) -> TableError {
    TableError::BadValue {
        path: path.display().to_string(),
        // 1-based data row, as a spreadsheet or `sed -n` would count it after the header
        row: row + 1,
        column: column.to_string(),
        message,
    }
}

fn joint_matrix(df: &DataFrame, n: usize, path: &Path) -> Result<Vec<Vec<f64>>, TableError> {
    let cols: Vec<Vec<f64>> = (1..=n)
        .map(|i| f64_column(df, &format!("q_{i}"), path))
        .collect::<Result<_, _>>()?;
    Ok((0..df.height())
        .map(|r| cols.iter().map(|c| c[r]).collect())
        .collect())
}

fn check_unique(ids: &[i64], path: &Path) -> Result<(), TableError> {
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

/// Reads a `joint_poses` table (pose_id, q_1..q_n).
pub fn read_joint_poses(path: &Path, n_joints: usize) -> Result<(Vec<i64>, Vec<Vec<f64>>), TableError> {
    let df = read_table(path)?;
    validate(&df, schema::get("joint_poses")?, n_joints, path)?;
    let ids = i64_column(&df, "pose_id", path)?;
    check_unique(&ids, path)?;
    Ok((ids, joint_matrix(&df, n_joints, path)?))
}

/// Reads a `measured_poses` table into measurements (quaternions are normalised; a
/// quaternion far from unit norm is an error).
pub fn read_measured_poses(path: &Path, n_joints: usize) -> Result<Vec<Measurement>, TableError> {
    measurements_from_df(&read_table(path)?, n_joints, path)
}

/// Measurements from a `measured_poses`-shaped table; `path` names it in errors.
pub fn measurements_from_df(
    df: &DataFrame,
    n_joints: usize,
    path: &Path,
) -> Result<Vec<Measurement>, TableError> {
    let df = df.clone();
    validate(&df, schema::get("measured_poses")?, n_joints, path)?;
    let ids = i64_column(&df, "pose_id", path)?;
    check_unique(&ids, path)?;
    let qs = joint_matrix(&df, n_joints, path)?;
    let get = |n: &str| f64_column(&df, n, path);
    let (x, y, z) = (get("x_m")?, get("y_m")?, get("z_m")?);
    let (qw, qx, qy, qz) = (get("qw")?, get("qx")?, get("qy")?, get("qz")?);
    let mut out = Vec::with_capacity(ids.len());
    for r in 0..ids.len() {
        let norm = (qw[r] * qw[r] + qx[r] * qx[r] + qy[r] * qy[r] + qz[r] * qz[r]).sqrt();
        if (norm - 1.0).abs() > 1e-3 {
            return Err(bad(
                path,
                r,
                "qw",
                format!("quaternion (qw, qx, qy, qz) has norm {norm}, expected 1"),
            ));
        }
        out.push(Measurement {
            pose_id: ids[r],
            q: qs[r].clone(),
            t_meas: Se3::from_quat_wxyz([qw[r], qx[r], qy[r], qz[r]], Vector3::new(x[r], y[r], z[r])),
        });
    }
    Ok(out)
}

fn col_f64(name: &str, v: Vec<f64>) -> polars::prelude::Column {
    polars::prelude::Column::new(name.into(), v)
}

/// Builds an `fk_poses` / `measured_poses` table from ids, joints and poses.
pub fn poses_frame(ids: &[i64], qs: &[Vec<f64>], poses: &[Se3]) -> Result<DataFrame, TableError> {
    let n = qs.first().map(|q| q.len()).unwrap_or(0);
    let mut cols = vec![polars::prelude::Column::new("pose_id".into(), ids.to_vec())];
    for i in 0..n {
        cols.push(col_f64(
            &format!("q_{}", i + 1),
            qs.iter().map(|q| q[i]).collect(),
        ));
    }
    for (k, name) in ["x_m", "y_m", "z_m"].iter().enumerate() {
        cols.push(col_f64(name, poses.iter().map(|t| t.trans[k]).collect()));
    }
    let quats: Vec<[f64; 4]> = poses.iter().map(|t| t.quat_wxyz()).collect();
    for (k, name) in ["qw", "qx", "qy", "qz"].iter().enumerate() {
        cols.push(col_f64(name, quats.iter().map(|q| q[k]).collect()));
    }
    DataFrame::new(ids.len(), cols).map_err(|e| io_err(Path::new("<fk_poses>"), e))
}

/// Builds a `joint_poses` table.
pub fn joint_poses_frame(ids: &[i64], qs: &[Vec<f64>]) -> Result<DataFrame, TableError> {
    let n = qs.first().map(|q| q.len()).unwrap_or(0);
    let mut cols = vec![polars::prelude::Column::new("pose_id".into(), ids.to_vec())];
    for i in 0..n {
        cols.push(col_f64(
            &format!("q_{}", i + 1),
            qs.iter().map(|q| q[i]).collect(),
        ));
    }
    DataFrame::new(ids.len(), cols).map_err(|e| io_err(Path::new("<joint_poses>"), e))
}

/// Builds a table from named columns of equal length (helper for result tables).
pub fn frame_from(columns: Vec<polars::prelude::Column>) -> Result<DataFrame, TableError> {
    let h = columns.first().map(|c| c.len()).unwrap_or(0);
    DataFrame::new(h, columns).map_err(|e| io_err(Path::new("<table>"), e))
}

/// `calibration_iterations` table of a calibration.
pub fn iterations_frame(its: &[crate::identification::IterationRecord]) -> Result<DataFrame, TableError> {
    let f = |g: fn(&crate::identification::IterationRecord) -> f64| its.iter().map(g).collect::<Vec<f64>>();
    frame_from(vec![
        polars::prelude::Column::new(
            "iteration".into(),
            its.iter().map(|r| r.iteration as i64).collect::<Vec<_>>(),
        ),
        col_f64("mean_pos_err_m", f(|r| r.summary.mean_pos_m)),
        col_f64("rms_pos_err_m", f(|r| r.summary.rms_pos_m)),
        col_f64("max_pos_err_m", f(|r| r.summary.max_pos_m)),
        col_f64("mean_rot_err_rad", f(|r| r.summary.mean_rot_rad)),
        col_f64("rms_rot_err_rad", f(|r| r.summary.rms_rot_rad)),
        col_f64("max_rot_err_rad", f(|r| r.summary.max_rot_rad)),
        col_f64("step_norm", f(|r| r.step_norm)),
        col_f64("condition_number", f(|r| r.condition_number)),
    ])
}

/// `parameters` table of a calibration.
pub fn parameters_frame(ps: &[crate::identification::ParameterEstimate]) -> Result<DataFrame, TableError> {
    frame_from(vec![
        polars::prelude::Column::new(
            "name".into(),
            ps.iter().map(|p| p.name.clone()).collect::<Vec<_>>(),
        ),
        polars::prelude::Column::new(
            "frame".into(),
            ps.iter().map(|p| p.frame as i64 + 1).collect::<Vec<_>>(),
        ),
        polars::prelude::Column::new(
            "component".into(),
            ps.iter()
                .map(|p| crate::identification::COMPONENT_NAMES[p.component].to_string())
                .collect::<Vec<_>>(),
        ),
        col_f64("value", ps.iter().map(|p| p.value).collect()),
        col_f64("std", ps.iter().map(|p| p.std).collect()),
    ])
}

/// `selection` table: one row per chosen pose, sorted by pose_id.
pub fn selection_frame(
    sel: &crate::select::Selection,
    pose_ids: &[i64],
    contributions: &[(f64, usize)],
) -> Result<DataFrame, TableError> {
    let n = sel.set.len();
    let mut rows: Vec<(i64, usize, f64)> = sel
        .set
        .iter()
        .zip(contributions)
        .map(|(&p, &(c, r))| (pose_ids[p], r, c))
        .collect();
    rows.sort_by_key(|r| r.0);
    frame_from(vec![
        polars::prelude::Column::new("pose_id".into(), rows.iter().map(|r| r.0).collect::<Vec<_>>()),
        polars::prelude::Column::new("rank".into(), rows.iter().map(|r| r.1 as i64).collect::<Vec<_>>()),
        col_f64("contribution", rows.iter().map(|r| r.2).collect()),
        polars::prelude::Column::new("index".into(), vec![sel.index.name().to_string(); n]),
        polars::prelude::Column::new("index_label".into(), vec![sel.index.paper_label().to_string(); n]),
        col_f64("index_value", vec![sel.value; n]),
        polars::prelude::Column::new("strategy".into(), vec![sel.strategy.to_string(); n]),
    ])
}

/// `selection_history` table.
pub fn history_frame(h: &[crate::select::GenerationRecord]) -> Result<DataFrame, TableError> {
    frame_from(vec![
        polars::prelude::Column::new(
            "generation".into(),
            h.iter().map(|r| r.generation as i64).collect::<Vec<_>>(),
        ),
        col_f64("best", h.iter().map(|r| r.best).collect()),
        col_f64("mean", h.iter().map(|r| r.mean).collect()),
        col_f64("worst", h.iter().map(|r| r.worst).collect()),
        polars::prelude::Column::new(
            "evaluations".into(),
            h.iter().map(|r| r.evaluations as i64).collect::<Vec<_>>(),
        ),
        col_f64("elapsed_s", h.iter().map(|r| r.elapsed_s).collect()),
    ])
}

fn opt_f64(name: &str, v: Vec<Option<f64>>) -> polars::prelude::Column {
    // (small tables only; large ones build chunked arrays from iterators)
    polars::prelude::Column::new(name.into(), v)
}

fn col_i64(name: &str, v: Vec<i64>) -> polars::prelude::Column {
    polars::prelude::Column::new(name.into(), v)
}

/// `joints` table (consumes the columns).
pub fn joints_frame(j: crate::ingest::Joints) -> Result<DataFrame, TableError> {
    let mut cols = vec![col_i64("t_ns", j.t_ns)];
    for (i, q) in j.q.into_iter().enumerate() {
        cols.push(col_f64(&format!("q_{}", i + 1), q));
    }
    cols.push(col_i64("source_row", j.source_row));
    frame_from(cols)
}

/// Reads a `joints` table back.
pub fn read_joints(path: &Path, n_joints: usize) -> Result<crate::ingest::Joints, TableError> {
    joints_from_df(&read_table(path)?, n_joints, path)
}

/// Joints from a `joints` table.
pub fn joints_from_df(
    df: &DataFrame,
    n_joints: usize,
    path: &Path,
) -> Result<crate::ingest::Joints, TableError> {
    validate(df, schema::get("joints")?, n_joints, path)?;
    Ok(crate::ingest::Joints {
        t_ns: i64_column(df, "t_ns", path)?,
        source_row: i64_column(df, "source_row", path)?,
        q: (1..=n_joints)
            .map(|i| f64_column(df, &format!("q_{i}"), path))
            .collect::<Result<_, _>>()?,
    })
}

/// `tracker` table: valid samples and flagged ones (valid = false, null values), by time.
pub fn tracker_frame(t: &crate::ingest::Tracker) -> Result<DataFrame, TableError> {
    let mut rows: Vec<(i64, i64, Option<usize>)> = t
        .t_ns
        .iter()
        .zip(&t.source_row)
        .enumerate()
        .map(|(k, (&tn, &r))| (tn, r, Some(k)))
        .collect();
    for (&tn, &r) in t.invalid_t_ns.iter().zip(&t.invalid_source_row) {
        rows.push((tn, r, None));
    }
    rows.sort_by_key(|r| (r.0, r.1));
    let pos = |ax: usize| {
        rows.iter()
            .map(|r| r.2.map(|k| t.pos_m[k][ax]))
            .collect::<Vec<_>>()
    };
    let quat = |c: usize| {
        rows.iter()
            .map(|r| r.2.and_then(|k| t.quat_wxyz.as_ref().map(|q| q[k][c])))
            .collect::<Vec<_>>()
    };
    frame_from(vec![
        col_i64("t_ns", rows.iter().map(|r| r.0).collect()),
        opt_f64("x_m", pos(0)),
        opt_f64("y_m", pos(1)),
        opt_f64("z_m", pos(2)),
        opt_f64("qw", quat(0)),
        opt_f64("qx", quat(1)),
        opt_f64("qy", quat(2)),
        opt_f64("qz", quat(3)),
        polars::prelude::Column::new(
            "valid".into(),
            rows.iter().map(|r| r.2.is_some()).collect::<Vec<bool>>(),
        ),
        col_i64("source_row", rows.iter().map(|r| r.1).collect()),
    ])
}

/// Reads a `tracker` table back.
pub fn read_tracker(path: &Path) -> Result<crate::ingest::Tracker, TableError> {
    tracker_from_df(read_table(path)?, path)
}

/// Tracker samples from a `tracker` table (consumed to keep the peak memory low).
pub fn tracker_from_df(df: DataFrame, path: &Path) -> Result<crate::ingest::Tracker, TableError> {
    validate(&df, schema::get("tracker")?, 0, path)?;
    let t_ns = i64_column(&df, "t_ns", path)?;
    let rows = i64_column(&df, "source_row", path)?;
    let valid: Vec<bool> = df
        .column("valid")
        .map_err(|e| io_err(path, e))?
        .bool()
        .map_err(|e| io_err(path, e))?
        .iter()
        .map(|v| v.unwrap_or(false))
        .collect();
    let col = |name: &str| -> Result<Float64Chunked, TableError> {
        let c = df.column(name).map_err(|e| io_err(path, e))?;
        let c = c.cast(&DataType::Float64).map_err(|e| io_err(path, e))?;
        Ok(c.f64().map_err(|e| io_err(path, e))?.clone())
    };
    let (x, y, z) = (col("x_m")?, col("y_m")?, col("z_m")?);
    let (qw, qx, qy, qz) = (col("qw")?, col("qx")?, col("qy")?, col("qz")?);
    drop(df);
    let mut out = crate::ingest::Tracker::default();
    let has_quat = qw.iter().zip(&valid).any(|(q, v)| *v && q.is_some());
    let mut quats = Vec::new();
    let mut it = x
        .iter()
        .zip(y.iter())
        .zip(z.iter())
        .zip(qw.iter().zip(qx.iter()).zip(qy.iter().zip(qz.iter())));
    for k in 0..t_ns.len() {
        let (((xv, yv), zv), ((wv, iv), (jv, lv))) = it.next().unwrap_or_default();
        if !valid[k] {
            out.invalid_t_ns.push(t_ns[k]);
            out.invalid_source_row.push(rows[k]);
            continue;
        }
        let (Some(a), Some(b), Some(c)) = (xv, yv, zv) else {
            return Err(bad(path, k, "x_m", "a valid sample has no position".into()));
        };
        out.t_ns.push(t_ns[k]);
        out.source_row.push(rows[k]);
        out.pos_m.push(Vector3::new(a, b, c));
        if has_quat {
            match (wv, iv, jv, lv) {
                (Some(w), Some(i), Some(j), Some(l)) => quats.push([w, i, j, l]),
                _ => return Err(bad(path, k, "qw", "a valid sample has no orientation".into())),
            }
        }
    }
    if has_quat {
        out.quat_wxyz = Some(quats);
    }
    Ok(out)
}

/// `quarantine` table.
pub fn quarantine_frame(q: &[crate::ingest::QuarantineRow]) -> Result<DataFrame, TableError> {
    let s = |f: fn(&crate::ingest::QuarantineRow) -> String| q.iter().map(f).collect::<Vec<String>>();
    frame_from(vec![
        polars::prelude::Column::new("source".into(), s(|r| r.source.clone())),
        col_i64("row", q.iter().map(|r| r.row).collect()),
        polars::prelude::Column::new("column".into(), s(|r| r.column.clone())),
        polars::prelude::Column::new("reason".into(), s(|r| r.reason.to_string())),
        polars::prelude::Column::new("raw".into(), s(|r| r.raw.clone())),
    ])
}

/// `poses` table.
pub fn poses_table(p: &[crate::ingest::poses::DwellPose]) -> Result<DataFrame, TableError> {
    let n = p.first().map(|x| x.q.len()).unwrap_or(0);
    let mut cols = vec![
        col_i64("pose_id", p.iter().map(|x| x.pose_id).collect()),
        col_i64("t_start_ns", p.iter().map(|x| x.t_start_ns).collect()),
        col_i64("t_end_ns", p.iter().map(|x| x.t_end_ns).collect()),
    ];
    for i in 0..n {
        cols.push(col_f64(
            &format!("q_{}", i + 1),
            p.iter().map(|x| x.q[i]).collect(),
        ));
    }
    for (ax, name) in ["x_m", "y_m", "z_m"].iter().enumerate() {
        cols.push(col_f64(name, p.iter().map(|x| x.pos_m[ax]).collect()));
    }
    for (c, name) in ["qw", "qx", "qy", "qz"].iter().enumerate() {
        cols.push(opt_f64(
            name,
            p.iter().map(|x| x.quat_wxyz.map(|q| q[c])).collect(),
        ));
    }
    cols.push(col_i64(
        "n_joint_samples",
        p.iter().map(|x| x.n_joint_samples as i64).collect(),
    ));
    cols.push(col_i64(
        "n_tracker_samples",
        p.iter().map(|x| x.n_tracker_samples as i64).collect(),
    ));
    cols.push(col_f64("std_pos_m", p.iter().map(|x| x.std_pos_m).collect()));
    cols.push(col_f64("std_rot_rad", p.iter().map(|x| x.std_rot_rad).collect()));
    frame_from(cols)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmpdir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("poecal-table-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn poses_round_trip_parquet_and_csv_with_metadata() {
        let dir = tmpdir("rt");
        let ids = vec![3i64, 1, 2];
        let qs = vec![vec![0.1, 0.2], vec![0.3, 0.4], vec![-0.5, 0.6]];
        let poses: Vec<Se3> = (0..3)
            .map(|i| {
                Se3::exp(&crate::lie::Twist::new(
                    0.1 * i as f64,
                    0.2,
                    0.3,
                    0.4,
                    -0.1,
                    0.2 * i as f64,
                ))
            })
            .collect();
        let schema = schema::get("measured_poses").unwrap();
        for ext in ["parquet", "csv"] {
            let p = dir.join(format!("m.{ext}"));
            let mut df = poses_frame(&ids, &qs, &poses).unwrap();
            write_table(&mut df, &p, schema, 2).unwrap();
            let back = read_measured_poses(&p, 2).unwrap();
            assert_eq!(back.len(), 3);
            assert_eq!(back[0].pose_id, 3);
            assert!((back[2].t_meas.to_matrix() - poses[2].to_matrix()).abs().max() < 1e-12);
        }
        // no temporary files are left behind
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .contains(".tmp-")
            })
            .collect();
        assert!(leftovers.is_empty());
    }

    #[test]
    fn errors_name_file_row_and_column() {
        let dir = tmpdir("err");
        let p = dir.join("j.csv");
        std::fs::write(&p, "pose_id,q_1\n1,0.1\n2,0.2\n").unwrap();
        let err = read_joint_poses(&p, 2).unwrap_err().to_string();
        assert!(err.contains("j.csv") && err.contains("q_2"), "{err}");
        std::fs::write(&p, "pose_id,q_1,q_2\n1,0.1,0.2\n2,NaN,0.2\n").unwrap();
        let err = read_joint_poses(&p, 2).unwrap_err().to_string();
        assert!(
            err.contains("row 2") && err.contains("q_1") && err.contains("not finite"),
            "{err}"
        );
        std::fs::write(&p, "pose_id,q_1,q_2\n1,0.1,0.2\n1,0.3,0.2\n").unwrap();
        let err = read_joint_poses(&p, 2).unwrap_err().to_string();
        assert!(err.contains("pose_id 1 repeats"), "{err}");
        let err = read_joint_poses(&dir.join("x.txt"), 2).unwrap_err().to_string();
        assert!(err.contains("extension"), "{err}");
    }
}
