//! Stage `ingest`: validated import of a controller joint log and a laser-tracker log into
//! SI tables sorted by time, with every rejected row kept in a quarantine table.
//!
//! Inputs are described by a [`LogsConfig`] (the `[joints]` and `[tracker]` sections of a
//! session's `session.toml`): file, column mapping and input units (mm or m, deg or rad,
//! quaternion order, timestamp unit). CSV is read line by line here (so that a malformed
//! line is quarantined with its raw text instead of aborting the read); Parquet through
//! polars. Tracker formats: 6D T-Mac pose, three SMR positions (a nest frame is built:
//! origin at P1, x towards P2, P3 in the xy-plane; inter-point distances are checked), or a
//! single SMR position. This module computes; the command layer writes the tables.

pub mod poses;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Errors that make a log unusable (row-level problems go to quarantine instead).
#[derive(Debug, thiserror::Error)]
pub enum IngestError {
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    #[error(
        "{path}: missing column '{column}' (found: {found}); fix the column mapping in the session config"
    )]
    MissingColumn {
        path: String,
        column: String,
        found: String,
    },
    #[error("{path}: {message}")]
    Unusable { path: String, message: String },
    #[error("invalid log config: {0}")]
    Config(String),
}

/// Time unit of a log's timestamp column.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TimeUnit {
    Ns,
    Us,
    Ms,
    S,
}

impl TimeUnit {
    fn to_ns(self, v: f64) -> f64 {
        match self {
            TimeUnit::Ns => v,
            TimeUnit::Us => v * 1e3,
            TimeUnit::Ms => v * 1e6,
            TimeUnit::S => v * 1e9,
        }
    }
}

/// Angle unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AngleUnit {
    Deg,
    Rad,
}

/// Length unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    Mm,
    M,
}

impl LengthUnit {
    fn to_m(self, v: f64) -> f64 {
        match self {
            LengthUnit::Mm => v * 1e-3,
            LengthUnit::M => v,
        }
    }
}

/// Quaternion component order in the tracker export.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum QuatOrder {
    Wxyz,
    Xyzw,
}

/// Tracker export format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrackerKind {
    /// Position + quaternion of a T-Mac probe.
    Tmac,
    /// Three SMR reflector positions per sample (a nest on the tool).
    Smr3,
    /// One SMR reflector position per sample (position only).
    Smr1,
}

/// The controller joint log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLogConfig {
    /// File (CSV or Parquet), relative to the session folder.
    pub path: String,
    pub time_column: String,
    pub time_unit: TimeUnit,
    /// One column per joint, in chain order.
    pub columns: Vec<String>,
    pub angle_unit: AngleUnit,
}

/// The laser-tracker log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackerLogConfig {
    pub path: String,
    pub format: TrackerKind,
    pub time_column: String,
    pub time_unit: TimeUnit,
    pub length_unit: LengthUnit,
    /// tmac / smr1: the x, y, z columns.
    #[serde(default)]
    pub position: Vec<String>,
    /// tmac: the four quaternion columns, in `quaternion_order`.
    #[serde(default)]
    pub quaternion: Vec<String>,
    #[serde(default = "default_quat_order")]
    pub quaternion_order: QuatOrder,
    /// smr3: three groups of x, y, z columns (P1, P2, P3).
    #[serde(default)]
    pub points: Vec<Vec<String>>,
    /// Status column and the values that mean "valid" (empty: no status column).
    #[serde(default)]
    pub status_column: Option<String>,
    #[serde(default)]
    pub ok_status: Vec<i64>,
    /// smr3: largest allowed change of an inter-point distance from its median (m).
    #[serde(default = "default_nest_tol")]
    pub nest_tolerance_m: f64,
}

fn default_quat_order() -> QuatOrder {
    QuatOrder::Wxyz
}

fn default_nest_tol() -> f64 {
    5e-4
}

/// A session's `session.toml`: who recorded what, and how to read its logs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionFile {
    /// Robot identifier, e.g. "pa10-01".
    pub robot: String,
    /// Nominal model file, relative to the session folder.
    pub model: String,
    /// Recording date (YYYY-MM-DD).
    pub recorded_at: String,
    pub joints: JointLogConfig,
    pub tracker: TrackerLogConfig,
    /// Parameters of the poses stage (defaults when absent).
    #[serde(default)]
    pub poses: poses::PosesParams,
}

impl SessionFile {
    /// Reads and parses a session file.
    pub fn load(path: &Path) -> Result<SessionFile, IngestError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| IngestError::Io {
            path: p.clone(),
            message: e.to_string(),
        })?;
        toml::from_str(&text).map_err(|e| IngestError::Io {
            path: p,
            message: format!("invalid session file: {e}"),
        })
    }
}

/// One quarantined row or sample.
#[derive(Clone, Debug, PartialEq)]
pub struct QuarantineRow {
    pub source: String,
    /// 1-based data row (line number minus the header); 0 for a whole-dwell record.
    pub row: i64,
    pub column: String,
    pub reason: &'static str,
    pub raw: String,
}

/// Ingested joint log: SI, sorted by time, strictly increasing timestamps.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Joints {
    pub t_ns: Vec<i64>,
    /// 1-based data row of each sample in the source file.
    pub source_row: Vec<i64>,
    /// `q[j][k]`: joint j (0-based) at sample k (rad).
    pub q: Vec<Vec<f64>>,
}

/// Ingested tracker log: tracker clock, tracker frame, SI.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tracker {
    pub t_ns: Vec<i64>,
    /// 1-based data row of each sample in the source file.
    pub source_row: Vec<i64>,
    pub pos_m: Vec<Vector3<f64>>,
    /// Unit quaternion (w, x, y, z); None for position-only formats.
    pub quat_wxyz: Option<Vec<[f64; 4]>>,
    /// Samples flagged invalid by the tracker (kept with their times so that a dwell can
    /// tell it had a beam break): times (ns) and source rows.
    pub invalid_t_ns: Vec<i64>,
    pub invalid_source_row: Vec<i64>,
}

/// Rows of a CSV (streamed line by line) or Parquet file as text cells, with 1-based row
/// numbers; lines with the wrong number of fields are quarantined as `field_count`.
struct RowSource {
    header: Vec<String>,
    src: String,
    kind: SourceKind,
    line: String,
}

enum SourceKind {
    Csv {
        reader: std::io::BufReader<std::fs::File>,
        row: i64,
    },
    Parquet {
        cols: Vec<Vec<String>>,
        next: usize,
    },
}

impl RowSource {
    fn open(path: &Path, src: &str) -> Result<RowSource, IngestError> {
        use std::io::BufRead;
        let p = path.display().to_string();
        let ioe = |e: std::io::Error| IngestError::Io {
            path: p.clone(),
            message: e.to_string(),
        };
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        if ext == "parquet" {
            let (header, cols) = read_parquet_text(path)?;
            return Ok(RowSource {
                header,
                src: src.to_string(),
                kind: SourceKind::Parquet { cols, next: 0 },
                line: String::new(),
            });
        }
        let f = std::fs::File::open(path).map_err(ioe)?;
        let mut reader = std::io::BufReader::with_capacity(1 << 20, f);
        let mut first = String::new();
        if reader.read_line(&mut first).map_err(ioe)? == 0 {
            return Err(IngestError::Unusable {
                path: p,
                message: "the file is empty (no header line)".into(),
            });
        }
        let header = first
            .trim_end_matches(['\n', '\r'])
            .split(',')
            .map(|s| s.trim().to_string())
            .collect();
        Ok(RowSource {
            header,
            src: src.to_string(),
            kind: SourceKind::Csv { reader, row: 0 },
            line: String::new(),
        })
    }

    /// The next well-formed row: (row number, cells, raw line).
    fn next_row(
        &mut self,
        quarantine: &mut Vec<QuarantineRow>,
    ) -> Result<Option<(i64, Vec<&str>)>, IngestError> {
        use std::io::BufRead;
        let width = self.header.len();
        match &mut self.kind {
            SourceKind::Csv { reader, row } => loop {
                self.line.clear();
                let n = reader.read_line(&mut self.line).map_err(|e| IngestError::Io {
                    path: self.src.clone(),
                    message: e.to_string(),
                })?;
                if n == 0 {
                    return Ok(None);
                }
                *row += 1;
                let text = self.line.trim_end_matches(['\n', '\r']);
                if text.trim().is_empty() {
                    continue;
                }
                if text.split(',').count() != width {
                    quarantine.push(QuarantineRow {
                        source: self.src.clone(),
                        row: *row,
                        column: String::new(),
                        reason: "field_count",
                        raw: text.to_string(),
                    });
                    continue;
                }
                let r = *row;
                let text = self.line.trim_end_matches(['\n', '\r']);
                return Ok(Some((r, text.split(',').map(|c| c.trim()).collect())));
            },
            SourceKind::Parquet { cols, next } => {
                if cols.is_empty() || *next >= cols[0].len() {
                    return Ok(None);
                }
                let k = *next;
                *next += 1;
                self.line = cols.iter().map(|c| c[k].as_str()).collect::<Vec<_>>().join(",");
                Ok(Some((k as i64 + 1, cols.iter().map(|c| c[k].as_str()).collect())))
            }
        }
    }

    fn column_index(&self, name: &str, path: &Path) -> Result<usize, IngestError> {
        self.header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| IngestError::MissingColumn {
                path: path.display().to_string(),
                column: name.to_string(),
                found: self.header.join(", "),
            })
    }
}

fn read_parquet_text(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>), IngestError> {
    use polars::prelude::*;
    let p = path.display().to_string();
    let io = |e: PolarsError| IngestError::Io {
        path: p.clone(),
        message: e.to_string(),
    };
    let f = std::fs::File::open(path).map_err(|e| IngestError::Io {
        path: p.clone(),
        message: e.to_string(),
    })?;
    let df = ParquetReader::new(f).finish().map_err(io)?;
    let header: Vec<String> = df.get_column_names().iter().map(|s| s.to_string()).collect();
    let mut cols: Vec<Vec<String>> = Vec::with_capacity(header.len());
    for name in &header {
        let c = df.column(name).map_err(io)?.cast(&DataType::String).map_err(io)?;
        let ca = c.str().map_err(io)?.clone();
        cols.push(ca.iter().map(|v| v.unwrap_or("").to_string()).collect());
    }
    Ok((header, cols))
}

/// Parses the named cells of a row; quarantines the row on the first bad cell.
fn parse_cells(
    cells: &[&str],
    idx: &[usize],
    names: &[String],
    src: &str,
    row: i64,
    quarantine: &mut Vec<QuarantineRow>,
) -> Option<Vec<f64>> {
    let mut out = Vec::with_capacity(idx.len());
    for (&i, name) in idx.iter().zip(names) {
        let raw = cells[i];
        let reason = if raw.is_empty() {
            Some("missing_value")
        } else {
            match raw.parse::<f64>() {
                Ok(v) if v.is_finite() => {
                    out.push(v);
                    None
                }
                Ok(_) => Some("non_finite"),
                Err(_) => Some("unparsable"),
            }
        };
        if let Some(reason) = reason {
            quarantine.push(QuarantineRow {
                source: src.to_string(),
                row,
                column: name.clone(),
                reason,
                raw: cells.join(","),
            });
            return None;
        }
    }
    Some(out)
}

/// Timestamps must increase strictly: a row at or before the previous accepted one is
/// quarantined (`time_duplicate` / `time_not_monotonic`). Returns whether to keep it.
fn check_time(
    t: i64,
    last: &mut Option<i64>,
    src: &str,
    row: i64,
    col: &str,
    raw: &[&str],
    q: &mut Vec<QuarantineRow>,
) -> bool {
    if let Some(l) = *last
        && t <= l
    {
        q.push(QuarantineRow {
            source: src.to_string(),
            row,
            column: col.to_string(),
            reason: if t == l {
                "time_duplicate"
            } else {
                "time_not_monotonic"
            },
            raw: raw.join(","),
        });
        return false;
    }
    *last = Some(t);
    true
}

/// Imports the joint log. Joint limits (rad / m) come from the model.
pub fn ingest_joints(
    dir: &Path,
    cfg: &JointLogConfig,
    limits: &[(f64, f64)],
    quarantine: &mut Vec<QuarantineRow>,
) -> Result<Joints, IngestError> {
    let path = dir.join(&cfg.path);
    let src = cfg.path.clone();
    if cfg.columns.len() != limits.len() {
        return Err(IngestError::Config(format!(
            "[joints] columns lists {} joints but the model has {}",
            cfg.columns.len(),
            limits.len()
        )));
    }
    let mut rows = RowSource::open(&path, &src)?;
    let ti = rows.column_index(&cfg.time_column, &path)?;
    let qi: Vec<usize> = cfg
        .columns
        .iter()
        .map(|c| rows.column_index(c, &path))
        .collect::<Result<_, _>>()?;
    let n = cfg.columns.len();
    let mut out = Joints {
        q: vec![Vec::new(); n],
        ..Joints::default()
    };
    let mut last = None;
    let names_t = [cfg.time_column.clone()];
    while let Some((row, cells)) = rows.next_row(quarantine)? {
        let row = &row;
        let cells = &cells[..];
        let Some(t) = parse_cells(cells, &[ti], &names_t, &src, *row, quarantine) else {
            continue;
        };
        let Some(q) = parse_cells(cells, &qi, &cfg.columns, &src, *row, quarantine) else {
            continue;
        };
        let t_ns = cfg.time_unit.to_ns(t[0]).round() as i64;
        // Units: declared rad but |q| > 2π is almost surely degrees.
        let mut bad: Option<(usize, &'static str)> = None;
        let q_si: Vec<f64> = q
            .iter()
            .enumerate()
            .map(|(j, &v)| {
                let r = match cfg.angle_unit {
                    AngleUnit::Deg => v.to_radians(),
                    AngleUnit::Rad => v,
                };
                if bad.is_none() {
                    if cfg.angle_unit == AngleUnit::Rad && v.abs() > std::f64::consts::TAU {
                        bad = Some((j, "wrong_unit"));
                    } else if r < limits[j].0 || r > limits[j].1 {
                        bad = Some((j, "joint_limit"));
                    }
                }
                r
            })
            .collect();
        if let Some((j, reason)) = bad {
            quarantine.push(QuarantineRow {
                source: src.clone(),
                row: *row,
                column: cfg.columns[j].clone(),
                reason,
                raw: cells.join(","),
            });
            continue;
        }
        if !check_time(t_ns, &mut last, &src, *row, &cfg.time_column, cells, quarantine) {
            continue;
        }
        out.t_ns.push(t_ns);
        out.source_row.push(*row);
        for (j, v) in q_si.into_iter().enumerate() {
            out.q[j].push(v);
        }
    }
    if out.t_ns.len() < 2 {
        return Err(IngestError::Unusable {
            path: path.display().to_string(),
            message: format!(
                "only {} valid joint samples remain; see the quarantine table",
                out.t_ns.len()
            ),
        });
    }
    Ok(out)
}

/// Imports both logs of a session. The two are independent, so they are parsed on two
/// threads; quarantine rows are merged in a fixed order (joint log first), so the result does
/// not depend on scheduling.
pub fn ingest_session(
    dir: &Path,
    session: &SessionFile,
    limits: &[(f64, f64)],
) -> Result<(Joints, Tracker, Vec<QuarantineRow>), IngestError> {
    let (jr, tr) = std::thread::scope(|s| {
        let j = s.spawn(|| {
            let mut q = Vec::new();
            ingest_joints(dir, &session.joints, limits, &mut q).map(|j| (j, q))
        });
        let t = s.spawn(|| {
            let mut q = Vec::new();
            ingest_tracker(dir, &session.tracker, &mut q).map(|t| (t, q))
        });
        (j.join(), t.join())
    });
    let panicked = |what: &str| IngestError::Unusable {
        path: dir.display().to_string(),
        message: format!("the {what} reader panicked"),
    };
    let (joints, mut q) = jr.map_err(|_| panicked("joint-log"))??;
    let (tracker, qt) = tr.map_err(|_| panicked("tracker-log"))??;
    q.extend(qt);
    Ok((joints, tracker, q))
}

/// Quarantine counts by reason, e.g. `tracker_status 560, field_count 1` (or `none`).
pub fn count_reasons(q: &[QuarantineRow]) -> String {
    let mut m: std::collections::BTreeMap<&str, usize> = std::collections::BTreeMap::new();
    for r in q {
        *m.entry(r.reason).or_default() += 1;
    }
    if m.is_empty() {
        return "none".into();
    }
    m.iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Raw text for a row rejected after parsing: time (ns) and the parsed values.
fn join_values(t_ns: i64, v: &[f64]) -> String {
    let mut s = format!("t_ns={t_ns}");
    for x in v {
        s.push_str(&format!(",{x}"));
    }
    s
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

/// Imports the tracker log (tracker clock and frame).
pub fn ingest_tracker(
    dir: &Path,
    cfg: &TrackerLogConfig,
    quarantine: &mut Vec<QuarantineRow>,
) -> Result<Tracker, IngestError> {
    let path = dir.join(&cfg.path);
    let src = cfg.path.clone();
    let mut rows = RowSource::open(&path, &src)?;
    let ti = rows.column_index(&cfg.time_column, &path)?;
    let value_cols: Vec<String> = match cfg.format {
        TrackerKind::Tmac => {
            if cfg.position.len() != 3 || cfg.quaternion.len() != 4 {
                return Err(IngestError::Config(
                    "[tracker] tmac needs position = [x, y, z] and quaternion = [4 columns]".into(),
                ));
            }
            cfg.position.iter().chain(&cfg.quaternion).cloned().collect()
        }
        TrackerKind::Smr1 => {
            if cfg.position.len() != 3 {
                return Err(IngestError::Config(
                    "[tracker] smr1 needs position = [x, y, z]".into(),
                ));
            }
            cfg.position.clone()
        }
        TrackerKind::Smr3 => {
            if cfg.points.len() != 3 || cfg.points.iter().any(|p| p.len() != 3) {
                return Err(IngestError::Config(
                    "[tracker] smr3 needs points = [[P1 x, y, z], [P2 …], [P3 …]]".into(),
                ));
            }
            cfg.points.iter().flatten().cloned().collect()
        }
    };
    let vi: Vec<usize> = value_cols
        .iter()
        .map(|c| rows.column_index(c, &path))
        .collect::<Result<_, _>>()?;
    let si = match &cfg.status_column {
        Some(c) => Some(rows.column_index(c, &path)?),
        None => None,
    };
    let names_t = [cfg.time_column.clone()];
    let mut last = None;
    // Accepted rows, flat: row numbers, times and `width` values per row.
    let width = value_cols.len();
    let (mut acc_rows, mut acc_t, mut acc_v) = (Vec::new(), Vec::new(), Vec::<f64>::new());
    let mut invalid_t_ns = Vec::new();
    let mut invalid_source_row = Vec::new();
    while let Some((row, cells)) = rows.next_row(quarantine)? {
        let row = &row;
        let cells = &cells[..];
        let Some(t) = parse_cells(cells, &[ti], &names_t, &src, *row, quarantine) else {
            continue;
        };
        let t_ns = cfg.time_unit.to_ns(t[0]).round() as i64;
        if let Some(si) = si {
            let ok = cells[si]
                .parse::<i64>()
                .map(|s| cfg.ok_status.contains(&s))
                .unwrap_or(false);
            if !ok {
                quarantine.push(QuarantineRow {
                    source: src.clone(),
                    row: *row,
                    column: cfg.status_column.clone().unwrap_or_default(),
                    reason: "tracker_status",
                    raw: cells.join(","),
                });
                invalid_t_ns.push(t_ns);
                invalid_source_row.push(*row);
                continue;
            }
        }
        let Some(v) = parse_cells(cells, &vi, &value_cols, &src, *row, quarantine) else {
            invalid_t_ns.push(t_ns);
            invalid_source_row.push(*row);
            continue;
        };
        if !check_time(t_ns, &mut last, &src, *row, &cfg.time_column, cells, quarantine) {
            continue;
        }
        acc_rows.push(*row);
        acc_t.push(t_ns);
        acc_v.extend_from_slice(&v);
    }
    let mut out = Tracker {
        invalid_t_ns,
        invalid_source_row,
        ..Tracker::default()
    };
    let to_m = |x: f64| cfg.length_unit.to_m(x);
    let accepted =
        || (0..acc_rows.len()).map(|k| (acc_rows[k], acc_t[k], &acc_v[k * width..(k + 1) * width]));
    match cfg.format {
        TrackerKind::Tmac | TrackerKind::Smr1 => {
            let mut quats = Vec::new();
            for (row, t, v) in accepted() {
                if cfg.format == TrackerKind::Tmac {
                    let q = match cfg.quaternion_order {
                        QuatOrder::Wxyz => [v[3], v[4], v[5], v[6]],
                        QuatOrder::Xyzw => [v[6], v[3], v[4], v[5]],
                    };
                    let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
                    if (norm - 1.0).abs() > 1e-3 {
                        quarantine.push(QuarantineRow {
                            source: src.clone(),
                            row,
                            column: cfg.quaternion.join("/"),
                            reason: "quaternion_norm",
                            raw: join_values(t, v),
                        });
                        continue;
                    }
                    quats.push(q.map(|x| x / norm));
                }
                out.t_ns.push(t);
                out.source_row.push(row);
                out.pos_m.push(Vector3::new(to_m(v[0]), to_m(v[1]), to_m(v[2])));
            }
            if cfg.format == TrackerKind::Tmac {
                out.quat_wxyz = Some(quats);
            }
        }
        TrackerKind::Smr3 => {
            let pts: Vec<[Vector3<f64>; 3]> = accepted()
                .map(|(_, _, v)| {
                    [
                        Vector3::new(to_m(v[0]), to_m(v[1]), to_m(v[2])),
                        Vector3::new(to_m(v[3]), to_m(v[4]), to_m(v[5])),
                        Vector3::new(to_m(v[6]), to_m(v[7]), to_m(v[8])),
                    ]
                })
                .collect();
            let dist =
                |p: &[Vector3<f64>; 3]| [(p[0] - p[1]).norm(), (p[0] - p[2]).norm(), (p[1] - p[2]).norm()];
            let mut med = [0.0; 3];
            for (k, m) in med.iter_mut().enumerate() {
                let mut v: Vec<f64> = pts.iter().map(|p| dist(p)[k]).collect();
                *m = median(&mut v);
            }
            let mut quats = Vec::new();
            for ((row, t, v), p) in accepted().zip(&pts) {
                let d = dist(p);
                let worst = (0..3).map(|k| (d[k] - med[k]).abs()).fold(0.0, f64::max);
                let frame = crate::geometry::frame_of_three_points(&p[0], &p[1], &p[2]);
                match frame {
                    Some(f) if worst <= cfg.nest_tolerance_m => {
                        out.t_ns.push(t);
                        out.source_row.push(row);
                        out.pos_m.push(f.trans);
                        quats.push(f.quat_wxyz());
                    }
                    _ => quarantine.push(QuarantineRow {
                        source: src.clone(),
                        row,
                        column: "P1/P2/P3".into(),
                        reason: "nest_shape",
                        raw: join_values(t, v),
                    }),
                }
            }
            out.quat_wxyz = Some(quats);
        }
    }
    if out.t_ns.len() < 2 {
        return Err(IngestError::Unusable {
            path: path.display().to_string(),
            message: format!(
                "only {} valid tracker samples remain; see the quarantine table",
                out.t_ns.len()
            ),
        });
    }
    let rejected_nest = quarantine
        .iter()
        .filter(|q| q.reason == "nest_shape" && q.source == src)
        .count();
    if cfg.format == TrackerKind::Smr3 && rejected_nest * 2 > out.t_ns.len() + rejected_nest {
        return Err(IngestError::Unusable {
            path: path.display().to_string(),
            message: format!(
                "{rejected_nest} samples have a deformed SMR nest (inter-point distances off by more than {} m): a bent or swapped nest",
                cfg.nest_tolerance_m
            ),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(tag: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("poecal-ingest-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn joint_cfg() -> JointLogConfig {
        JointLogConfig {
            path: "j.csv".into(),
            time_column: "t_ns".into(),
            time_unit: TimeUnit::Ns,
            columns: vec!["a".into(), "b".into()],
            angle_unit: AngleUnit::Deg,
        }
    }

    #[test]
    fn bad_joint_rows_are_quarantined_with_reasons() {
        let d = tmp("joints");
        std::fs::write(
            d.join("j.csv"),
            "t_ns,a,b\n0,1.0,2.0\n10,1.0\n20,x,2.0\n30,NaN,1\n40,,1\n40,1,1\n40,2,2\n35,1,1\n50,500,1\n60,1,1\n",
        )
        .unwrap();
        let mut q = Vec::new();
        let lim = [(-3.0, 3.0), (-3.0, 3.0)];
        let j = ingest_joints(&d, &joint_cfg(), &lim, &mut q).unwrap();
        assert_eq!(j.t_ns, vec![0, 40, 60]);
        assert!((j.q[1][0] - 2f64.to_radians()).abs() < 1e-15);
        let reasons: Vec<(i64, &str)> = q.iter().map(|r| (r.row, r.reason)).collect();
        assert_eq!(
            reasons,
            vec![
                (2, "field_count"),
                (3, "unparsable"),
                (4, "non_finite"),
                (5, "missing_value"),
                (7, "time_duplicate"),
                (8, "time_not_monotonic"),
                (9, "joint_limit")
            ]
        );
        assert_eq!(q[1].column, "a");
        assert_eq!(q[1].raw, "20,x,2.0");
        // Declared rad but values look like degrees.
        let mut cfg = joint_cfg();
        cfg.angle_unit = AngleUnit::Rad;
        std::fs::write(d.join("j.csv"), "t_ns,a,b\n0,0.1,0.2\n1,45.0,0.2\n2,0.1,0.2\n").unwrap();
        let mut q = Vec::new();
        let lim = [(-100.0, 100.0), (-100.0, 100.0)];
        ingest_joints(&d, &cfg, &lim, &mut q).unwrap();
        assert_eq!(q[0].reason, "wrong_unit");
        // Missing column: an error naming the file and column.
        let mut cfg = joint_cfg();
        cfg.columns[1] = "c".into();
        let err = ingest_joints(&d, &cfg, &lim, &mut Vec::new())
            .unwrap_err()
            .to_string();
        assert!(err.contains("j.csv") && err.contains("'c'"), "{err}");
    }

    #[test]
    fn nest_frame_is_right_handed_and_checks_shape() {
        let f = crate::geometry::frame_of_three_points(
            &Vector3::zeros(),
            &Vector3::new(2.0, 0.0, 0.0),
            &Vector3::new(0.5, 1.0, 0.0),
        )
        .unwrap();
        assert!((f.rot - nalgebra::Matrix3::identity()).abs().max() < 1e-15);
        assert!(
            crate::geometry::frame_of_three_points(
                &Vector3::zeros(),
                &Vector3::new(1.0, 0.0, 0.0),
                &Vector3::new(2.0, 0.0, 0.0)
            )
            .is_none()
        );
        let d = tmp("smr");
        let mut text = String::from("t,p1x,p1y,p1z,p2x,p2y,p2z,p3x,p3y,p3z\n");
        for k in 0..10 {
            let bent = if k == 4 { 3.0 } else { 0.0 };
            text.push_str(&format!("{k},0,0,0,100,0,0,0,{},0\n", 100.0 + bent));
        }
        std::fs::write(d.join("t.csv"), text).unwrap();
        let cfg = TrackerLogConfig {
            path: "t.csv".into(),
            format: TrackerKind::Smr3,
            time_column: "t".into(),
            time_unit: TimeUnit::S,
            length_unit: LengthUnit::Mm,
            position: vec![],
            quaternion: vec![],
            quaternion_order: QuatOrder::Wxyz,
            points: vec![
                vec!["p1x".into(), "p1y".into(), "p1z".into()],
                vec!["p2x".into(), "p2y".into(), "p2z".into()],
                vec!["p3x".into(), "p3y".into(), "p3z".into()],
            ],
            status_column: None,
            ok_status: vec![],
            nest_tolerance_m: 5e-4,
        };
        let mut q = Vec::new();
        let t = ingest_tracker(&d, &cfg, &mut q).unwrap();
        assert_eq!(t.t_ns.len(), 9);
        assert_eq!(q.len(), 1);
        assert_eq!((q[0].row, q[0].reason), (5, "nest_shape"));
    }
}
