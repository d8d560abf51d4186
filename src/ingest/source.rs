//! Reading log rows: CSV line by line (a malformed line is quarantined with its raw text
//! instead of aborting the read), Parquet through polars, a bag topic a run at a time;
//! checking time order. The cells are parsed in [`super::cells`].
//!
//! CSV lines are read as bytes and decoded one at a time, so that a line that is not UTF-8
//! (`not_utf8`) or longer than [`MAX_LINE_BYTES`] (`line_too_long`) is quarantined with its
//! line number while the rest of the file is kept. A UTF-8 byte-order mark before the header
//! is dropped; UTF-16 and binary files, and headers separated by `;` or tabs, are refused
//! with what they are. Cells may be quoted (`"1.5"`). Blank lines are skipped.

use super::bag::rows::Batch;
use super::cells::{Cells, cell, cell_span};
use super::{IngestError, QuarantineRow};
use std::io::BufRead;
use std::path::Path;

/// The longest CSV line read (64 KiB, hundreds of columns); a longer one is quarantined as
/// `line_too_long`, so that a file without line breaks cannot exhaust memory.
pub const MAX_LINE_BYTES: usize = 64 << 10;

/// The raw text kept of a line quarantined for its bytes (`not_utf8`, `line_too_long`).
const MAX_RAW_CHARS: usize = 512;

/// Rows of a CSV (streamed line by line) or Parquet file as text cells, with 1-based row
/// numbers; lines with the wrong number of fields are quarantined as `field_count`.
pub(super) struct RowSource {
    header: Vec<String>,
    /// Whether [`Self::next_rows`] gives a bag topic's rows a run at a time.
    runs: bool,
    src: String,
    kind: SourceKind,
    line: String,
    /// Byte ranges of the current row's cells in `line` (reused: no allocation per row).
    spans: Vec<(usize, usize)>,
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
    /// A topic of a ROS 2 bag (see [`super::bag`]).
    Bag(Box<BagSource>),
}

/// What [`RowSource::next_rows`] gives: one row, or a bag topic's run of rows.
pub(super) enum Rows<'a> {
    One(i64, Cells<'a>),
    /// The rows of a run: the reader hands out the quarantine rows among them in their place
    /// ([`Batch::quarantine_before`]), all of them by the end of the run.
    Run(&'a mut Batch),
}

/// A bag topic's rows, a run at a time: the run read and the next row in it.
pub(super) struct BagSource {
    rows: super::bag::rows::BagRows,
    batch: Batch,
    at: usize,
}

/// Reads one line (through its `\n`) into `buf`, keeping at most `cap` bytes of it; returns
/// the bytes consumed (0 at the end of the file) and whether the line was longer than `cap`.
fn read_line_capped(r: &mut impl BufRead, buf: &mut Vec<u8>, cap: usize) -> std::io::Result<(usize, bool)> {
    buf.clear();
    let (mut total, mut long) = (0, false);
    loop {
        let avail = match r.fill_buf() {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if avail.is_empty() {
            return Ok((total, long));
        }
        let (n, done) = match memchr::memchr(b'\n', avail) {
            Some(i) => (i + 1, true),
            None => (avail.len(), false),
        };
        let room = cap.saturating_sub(buf.len());
        if n > room {
            long = true;
        }
        buf.extend_from_slice(&avail[..n.min(room)]);
        r.consume(n);
        total += n;
        if done {
            return Ok((total, long));
        }
    }
}

/// At most [`MAX_RAW_CHARS`] characters of a line, for the quarantine's `raw` column.
fn clip(bytes: &[u8]) -> String {
    let text = String::from_utf8_lossy(bytes);
    let text = text.trim_end_matches(['\n', '\r']);
    match text.char_indices().nth(MAX_RAW_CHARS) {
        Some((i, _)) => format!("{}…", &text[..i]),
        None => text.to_string(),
    }
}

/// A quarantine row to `q`.
pub(super) fn push(
    q: &mut Vec<QuarantineRow>,
    src: &str,
    row: i64,
    column: String,
    reason: &'static str,
    raw: String,
) {
    q.push(QuarantineRow {
        source: src.to_string(),
        row,
        column,
        reason,
        raw,
    });
}

impl RowSource {
    pub(super) fn open(path: &Path, src: &str) -> Result<RowSource, IngestError> {
        let p = path.display().to_string();
        let ioe = |e: std::io::Error| IngestError::Io {
            path: p.clone(),
            message: crate::textfile::open_error(e, "log file").to_string(),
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
                runs: true,
                src: src.to_string(),
                kind: SourceKind::Parquet { cols, next: 0 },
                line: String::new(),
                spans: Vec::new(),
            });
        }
        if path.is_dir() {
            return Err(IngestError::Unusable {
                path: p,
                message: "is a folder, not a log file".into(),
            });
        }
        let f = std::fs::File::open(path).map_err(ioe)?;
        let mut reader = std::io::BufReader::with_capacity(1 << 20, f);
        let mut first = Vec::new();
        let (n, long) = read_line_capped(&mut reader, &mut first, MAX_LINE_BYTES).map_err(ioe)?;
        if n == 0 {
            return Err(IngestError::Unusable {
                path: p,
                message: "the file is empty (no header line)".into(),
            });
        }
        let unusable = |message: String| IngestError::Unusable {
            path: p.clone(),
            message,
        };
        if long {
            return Err(unusable(format!(
                "line 1 (the header) is longer than {} KiB: is this a CSV log?",
                MAX_LINE_BYTES >> 10
            )));
        }
        let text = crate::textfile::decode(&first, "CSV log")
            .map_err(|m| unusable(format!("line 1 (the header): {m}")))?;
        let text = text.trim_end_matches(['\n', '\r']);
        if !text.contains(',')
            && let Some(sep) = [(';', "semicolons"), ('\t', "tabs"), ('|', "'|'")]
                .iter()
                .find(|(c, _)| text.contains(*c))
        {
            return Err(unusable(format!(
                "the header line has no commas but {}: poecal reads comma-separated CSV with '.' decimals; export the log as that (header: {})",
                sep.1,
                clip(text.as_bytes())
            )));
        }
        let header = text.split(',').map(|s| cell(s).to_string()).collect();
        Ok(RowSource {
            header,
            runs: true,
            src: src.to_string(),
            kind: SourceKind::Csv { reader, row: 0 },
            line: String::new(),
            spans: Vec::new(),
        })
    }

    /// A log that is a bag's topic (`spec`), or else the file (CSV, Parquet) as [`Self::open`].
    pub(super) fn open_log(
        path: &Path,
        src: &str,
        spec: Option<super::bag::rows::BagSpec>,
        feed: Option<super::bag::rows::Feed>,
    ) -> Result<RowSource, IngestError> {
        let Some(spec) = spec else {
            if super::bag::files::is_bag_path(path) {
                return Err(IngestError::Unusable {
                    path: path.display().to_string(),
                    message: "is a ROS 2 bag, but the section names no topic: add topic = \"/…\" (`poecal bag info` lists the bag's topics)".into(),
                });
            }
            return RowSource::open(path, src);
        };
        let rows = super::bag::rows::BagRows::open(path, src, spec, feed)?;
        Ok(RowSource {
            header: rows.header.clone(),
            runs: true,
            src: src.to_string(),
            kind: SourceKind::Bag(Box::new(BagSource {
                rows,
                batch: Default::default(),
                at: 0,
            })),
            line: String::new(),
            spans: Vec::new(),
        })
    }

    /// The source, its rows given one by one by [`Self::next_rows`] too (what a bag topic's
    /// runs are checked against).
    pub(super) fn row_by_row(mut self, yes: bool) -> RowSource {
        self.runs &= !yes;
        self
    }

    /// The next row as [`Self::next_row`], but a bag topic's rows a run at a time (reading
    /// them costs a loop over the run, not a call for each row).
    pub(super) fn next_rows(
        &mut self,
        quarantine: &mut Vec<QuarantineRow>,
    ) -> Result<Option<Rows<'_>>, IngestError> {
        let whole = self.runs && matches!(&self.kind, SourceKind::Bag(b) if b.at >= b.batch.len());
        if whole {
            return match &mut self.kind {
                SourceKind::Bag(b) => b.next_run(quarantine),
                _ => Ok(None),
            };
        }
        Ok(self
            .next_row(quarantine)?
            .map(|(row, cells)| Rows::One(row, cells)))
    }

    /// The next well-formed row: (row number, cells).
    pub(super) fn next_row(
        &mut self,
        quarantine: &mut Vec<QuarantineRow>,
    ) -> Result<Option<(i64, Cells<'_>)>, IngestError> {
        if matches!(self.kind, SourceKind::Bag(_)) {
            return match &mut self.kind {
                SourceKind::Bag(b) => b.next_row(quarantine),
                _ => Ok(None),
            };
        }
        let width = self.header.len();
        let mut bytes = std::mem::take(&mut self.line).into_bytes();
        self.spans.clear();
        match &mut self.kind {
            SourceKind::Csv { reader, row } => loop {
                let (n, long) =
                    read_line_capped(reader, &mut bytes, MAX_LINE_BYTES).map_err(|e| IngestError::Io {
                        path: self.src.clone(),
                        message: e.to_string(),
                    })?;
                if n == 0 {
                    return Ok(None);
                }
                *row += 1;
                let r = *row;
                if long {
                    let raw = clip(&bytes);
                    let column = String::new();
                    push(quarantine, &self.src, r, column, "line_too_long", raw);
                    continue;
                }
                match String::from_utf8(bytes) {
                    Ok(s) => self.line = s,
                    Err(e) => {
                        // The column holding the first bad byte.
                        let at = e.utf8_error().valid_up_to();
                        bytes = e.into_bytes();
                        let k = memchr::memchr_iter(b',', &bytes[..at]).count();
                        let column = self.header.get(k).cloned().unwrap_or_default();
                        let raw = clip(&bytes);
                        push(quarantine, &self.src, r, column, "not_utf8", raw);
                        continue;
                    }
                }
                let text = self.line.trim_end_matches(['\n', '\r']);
                if text.trim().is_empty() {
                    bytes = std::mem::take(&mut self.line).into_bytes();
                    continue;
                }
                // Fields found with memchr (no split of a line that is then refused).
                let mut a = 0;
                for c in memchr::memchr_iter(b',', text.as_bytes()) {
                    self.spans.push((a, c));
                    a = c + 1;
                }
                self.spans.push((a, text.len()));
                if self.spans.len() != width {
                    let raw = text.to_string();
                    push(quarantine, &self.src, r, String::new(), "field_count", raw);
                    self.spans.clear();
                    bytes = std::mem::take(&mut self.line).into_bytes();
                    continue;
                }
                for s in self.spans.iter_mut() {
                    *s = cell_span(text, s.0, s.1);
                }
                let cells = Cells::text(&self.line, &self.spans);
                return Ok(Some((r, cells)));
            },
            SourceKind::Parquet { cols, next } => {
                if cols.is_empty() || *next >= cols[0].len() {
                    return Ok(None);
                }
                let k = *next;
                *next += 1;
                // The cells one after the other (a cell may hold commas).
                let mut line = String::from_utf8(bytes).unwrap_or_default();
                line.clear();
                for c in cols.iter() {
                    let a = line.len();
                    line.push_str(&c[k]);
                    self.spans.push((a, line.len()));
                }
                self.line = line;
                let cells = Cells::text(&self.line, &self.spans);
                Ok(Some((k as i64 + 1, cells)))
            }
            // (Read above.)
            SourceKind::Bag(_) => Ok(None),
        }
    }

    pub(super) fn column_index(&self, name: &str, path: &Path) -> Result<usize, IngestError> {
        let mut at = self
            .header
            .iter()
            .enumerate()
            .filter(|(_, h)| *h == name)
            .map(|(i, _)| i);
        match (at.next(), at.next()) {
            (Some(i), None) => Ok(i),
            (Some(i), Some(j)) => Err(IngestError::Unusable {
                path: path.display().to_string(),
                message: format!(
                    "column '{name}' appears twice in the header (fields {} and {}); rename one",
                    i + 1,
                    j + 1
                ),
            }),
            _ => Err(IngestError::MissingColumn {
                path: path.display().to_string(),
                column: name.to_string(),
                found: self.header.join(", "),
            }),
        }
    }
}

impl BagSource {
    /// The next run whole (what is left of the one before handed out first).
    fn next_run(&mut self, quarantine: &mut Vec<QuarantineRow>) -> Result<Option<Rows<'_>>, IngestError> {
        self.batch.quarantine_before(self.batch.len(), quarantine);
        if !self.rows.fill(&mut self.batch)? {
            return Ok(None);
        }
        self.at = self.batch.len();
        Ok(Some(Rows::Run(&mut self.batch)))
    }

    /// The next row of the run read (the rows quarantined before it first), or of the next.
    fn next_row(
        &mut self,
        quarantine: &mut Vec<QuarantineRow>,
    ) -> Result<Option<(i64, Cells<'_>)>, IngestError> {
        loop {
            self.batch.quarantine_before(self.at, quarantine);
            let k = self.at;
            if k < self.batch.index.len() {
                self.at += 1;
                let cells = Cells::nums(self.batch.values(k), self.batch.t_ns[k]);
                return Ok(Some((self.batch.index[k], cells)));
            }
            self.at = 0;
            if !self.rows.fill(&mut self.batch)? {
                return Ok(None);
            }
        }
    }
}

/// A Parquet log as text cells: through the Parquet guard (see
/// [`crate::table::guard`]), with a reader's panic turned into an error.
pub(super) fn read_parquet_text(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>), IngestError> {
    let p = path.display().to_string();
    if path.is_file() {
        crate::table::guard::check_parquet(path).map_err(|message| IngestError::Io {
            path: p.clone(),
            message,
        })?;
    }
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read_parquet_cells(path))).unwrap_or_else(|_| {
        Err(IngestError::Io {
            path: p,
            message: "the file is damaged: the Parquet reader failed on it".into(),
        })
    })
}

fn read_parquet_cells(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>), IngestError> {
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

/// Which rows to keep so that timestamps increase strictly: the longest strictly
/// increasing subsequence of `t`, and of several equally long ones the one of the earliest
/// rows. Sorted data is kept whole, a repeated timestamp loses to its first occurrence, and
/// one row far ahead of its neighbours costs that row — not every row after it, as a
/// check against the last kept row would. O(n log n).
pub(super) fn increasing_rows(t: &[i64]) -> Vec<bool> {
    if t.windows(2).all(|w| w[0] < w[1]) {
        return vec![true; t.len()];
    }
    // longest[i]: the longest strictly increasing subsequence starting at row i. best[k]:
    // the largest first value of one of length k + 1 among the rows after i (decreasing in k).
    let mut longest = vec![0usize; t.len()];
    let mut best: Vec<i64> = Vec::new();
    for i in (0..t.len()).rev() {
        let m = best.partition_point(|&b| b > t[i]);
        longest[i] = m + 1;
        if m == best.len() {
            best.push(t[i]);
        } else {
            best[m] = t[i];
        }
    }
    let mut need = best.len();
    let mut prev: Option<i64> = None;
    let mut keep = vec![false; t.len()];
    for i in 0..t.len() {
        if need > 0 && longest[i] == need && prev.is_none_or(|p| t[i] > p) {
            keep[i] = true;
            prev = Some(t[i]);
            need -= 1;
        }
    }
    keep
}

/// Quarantines the rows [`increasing_rows`] drops (`time_duplicate` when a kept row has the
/// same time, else `time_not_monotonic`; `raw(k)` is the raw text of candidate k) and keeps
/// the quarantine in row order. Returns the mask of kept rows.
pub(super) fn check_time_order(
    t: &[i64],
    rows: &[i64],
    src: &str,
    col: &str,
    raw: impl Fn(usize) -> String,
    q: &mut Vec<QuarantineRow>,
    first_of_mine: usize,
) -> Vec<bool> {
    let keep = increasing_rows(t);
    if keep.iter().all(|&k| k) {
        return keep;
    }
    let kept: Vec<i64> = (0..t.len()).filter(|&k| keep[k]).map(|k| t[k]).collect();
    let before = q.len();
    for k in (0..t.len()).filter(|&k| !keep[k]) {
        q.push(QuarantineRow {
            source: src.to_string(),
            row: rows[k],
            column: col.to_string(),
            reason: if kept.binary_search(&t[k]).is_ok() {
                "time_duplicate"
            } else {
                "time_not_monotonic"
            },
            raw: raw(k),
        });
    }
    if q.len() > before {
        q[first_of_mine..].sort_by_key(|r| r.row);
    }
    keep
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

/// The error of a log with fewer than two usable samples: how many remain and why the
/// others were rejected (the quarantine table is not written when ingest fails).
pub(super) fn too_few(
    path: &Path,
    what: &str,
    kept: usize,
    quarantine: &[QuarantineRow],
    src: &str,
    hint: &str,
) -> IngestError {
    let mine: Vec<QuarantineRow> = quarantine.iter().filter(|r| r.source == src).cloned().collect();
    let first = mine
        .first()
        .map(|r| match r.column.as_str() {
            "" => format!("; the first: row {}, {}", r.row, r.reason),
            c => format!("; the first: row {}, column '{c}', {}", r.row, r.reason),
        })
        .unwrap_or_default();
    IngestError::Unusable {
        path: path.display().to_string(),
        message: format!(
            "only {kept} valid {what} samples remain; rejected rows: {}{first}{hint}",
            super::count_reasons(&mine)
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_order_keeps_the_longest_increasing_run_of_earliest_rows() {
        let keep = |t: &[i64]| -> Vec<usize> {
            let m = increasing_rows(t);
            (0..t.len()).filter(|&k| m[k]).collect()
        };
        assert_eq!(keep(&[1, 2, 3]), [0, 1, 2]);
        // One row far ahead costs itself only.
        assert_eq!(keep(&[100, 2, 3, 4, 5]), [1, 2, 3, 4]);
        // A duplicate loses to its first occurrence; a step back is dropped.
        assert_eq!(keep(&[0, 40, 40, 35, 60]), [0, 1, 4]);
        // A clock reset: the longer part stays.
        assert_eq!(keep(&[10, 11, 12, 1, 2, 3, 4]), [3, 4, 5, 6]);
        assert_eq!(keep(&[]), Vec::<usize>::new());
        assert_eq!(keep(&[5, 5, 5]), [0]);
    }
}
