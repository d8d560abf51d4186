//! Reading log rows: CSV line by line (a malformed line is quarantined with its raw text
//! instead of aborting the read) or Parquet through polars; parsing cells, checking time order.

use super::{IngestError, QuarantineRow};
use std::path::Path;

/// Rows of a CSV (streamed line by line) or Parquet file as text cells, with 1-based row
/// numbers; lines with the wrong number of fields are quarantined as `field_count`.
pub(super) struct RowSource {
    header: Vec<String>,
    src: String,
    kind: SourceKind,
    line: String,
}

pub(super) enum SourceKind {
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
    pub(super) fn open(path: &Path, src: &str) -> Result<RowSource, IngestError> {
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
    pub(super) fn next_row(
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

    pub(super) fn column_index(&self, name: &str, path: &Path) -> Result<usize, IngestError> {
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

pub(super) fn read_parquet_text(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>), IngestError> {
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
pub(super) fn parse_cells(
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
pub(super) fn check_time(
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

/// Raw text for a row rejected after parsing: time (ns) and the parsed values.
pub(super) fn join_values(t_ns: i64, v: &[f64]) -> String {
    let mut s = format!("t_ns={t_ns}");
    for x in v {
        s.push_str(&format!(",{x}"));
    }
    s
}

pub(super) fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}
