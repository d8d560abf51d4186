//! The bad-input corpus: `tests/corpus/cases.toml` lists damaged copies of a session, its
//! logs, models, a URDF, pose tables, pipeline files and command lines, each with what a
//! user must see. Every case starts from a fresh work folder (the bundled UR10e session in
//! `s/`, the models in `models/`, `p/ur10.toml` on that session, pose tables in `t/`),
//! applies its edits, runs one `poecal` command there and checks:
//!
//! - the exit code;
//! - that the output names the file (`names`) and the row/line/column where there is one
//!   (`expect`: substrings of stderr + stdout);
//! - for row-level defects, that every data row of a log is kept or quarantined
//!   (`rows`: data lines of the file = rows kept in the table + quarantine rows for it)
//!   and that the expected quarantine rows are there (`quarantine`);
//! - that a failed command left no temporary file behind.
//!
//! `cargo test --release --test it hostile:: -- --nocapture` prints the corpus size.

use crate::common::root;

use poecal::table::read_table;
use serde::Deserialize;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Corpus {
    case: Vec<Case>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    /// What is damaged: session, log, model, urdf, pose table, pipeline, cli.
    family: String,
    /// The kind of damage: encoding, delimiter, truncation, nan, units, empty, huge,
    /// duplicate, order, type, missing, unknown key, absurd, …
    kind: String,
    #[serde(default)]
    edit: Vec<Edit>,
    args: Vec<String>,
    code: i32,
    /// The file the message must name (when the command fails or warns).
    #[serde(default)]
    names: Option<String>,
    #[serde(default)]
    expect: Vec<String>,
    #[serde(default)]
    rows: Vec<Rows>,
    #[serde(default)]
    quarantine: Vec<Quarantined>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Rows {
    /// The log file (in the work folder) and its name in the quarantine table.
    file: String,
    source: String,
    /// The table the kept rows are in, and the quarantine table.
    table: String,
    quarantine: String,
    /// Count only rows with valid = true (the tracker table keeps flagged samples too).
    #[serde(default)]
    valid_only: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Quarantined {
    table: String,
    source: String,
    row: i64,
    reason: String,
    #[serde(default)]
    column: Option<String>,
}

/// Edits on the work folder. Text is UTF-8 with `\xHH` for any byte.
#[derive(Debug, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case", deny_unknown_fields)]
enum Edit {
    Prepend {
        file: String,
        text: String,
    },
    Append {
        file: String,
        text: String,
    },
    Write {
        file: String,
        text: String,
    },
    /// Replace the first occurrence (or all) of `from`.
    Replace {
        file: String,
        from: String,
        to: String,
        #[serde(default)]
        all: bool,
    },
    /// Replace line `line` (1-based, the header is line 1).
    SetLine {
        file: String,
        line: usize,
        text: String,
    },
    InsertLine {
        file: String,
        line: usize,
        text: String,
    },
    DeleteLines {
        file: String,
        from: usize,
        to: usize,
    },
    /// Repeat line `line` `times` more times.
    RepeatLine {
        file: String,
        line: usize,
        times: usize,
    },
    SwapLines {
        file: String,
        a: usize,
        b: usize,
    },
    /// Keep the first `fraction` of the bytes.
    Truncate {
        file: String,
        fraction: f64,
    },
    /// Multiply the numeric cells of columns `columns` (0-based) by `by`.
    Scale {
        file: String,
        columns: Vec<usize>,
        by: f64,
    },
    /// Insert a line of `bytes` digits before line `line`.
    LongLine {
        file: String,
        line: usize,
        bytes: usize,
    },
    /// Grow the file to `bytes` (zeros; sparse).
    Grow {
        file: String,
        bytes: u64,
    },
    /// Re-encode the file as UTF-16LE with a byte-order mark.
    Utf16 {
        file: String,
    },
    Remove {
        file: String,
    },
    /// Replace the file by a folder.
    Folder {
        file: String,
    },
}

/// `\xHH` escapes to bytes.
fn bytes_of(text: &str) -> Vec<u8> {
    let b = text.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'\\'
            && i + 4 <= b.len()
            && b[i + 1] == b'x'
            && let Some(v) = std::str::from_utf8(&b[i + 2..i + 4])
                .ok()
                .and_then(|h| u8::from_str_radix(h, 16).ok())
        {
            out.push(v);
            i += 4;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    out
}

fn lines(data: &[u8]) -> Vec<Vec<u8>> {
    let mut v: Vec<Vec<u8>> = data.split(|&b| b == b'\n').map(|l| l.to_vec()).collect();
    if data.ends_with(b"\n") {
        v.pop();
    }
    v
}

fn unlines(v: &[Vec<u8>]) -> Vec<u8> {
    let mut out = v.join(&b'\n');
    out.push(b'\n');
    out
}

fn apply(work: &Path, e: &Edit) {
    let path = |f: &str| work.join(f);
    let read = |f: &str| std::fs::read(path(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    let write = |f: &str, b: &[u8]| {
        // A file in a folder the work folder does not have yet (a socket session's
        // front/hole_0.csv) gets its folder.
        if let Some(parent) = path(f).parent() {
            std::fs::create_dir_all(parent).unwrap();
        }
        std::fs::write(path(f), b).unwrap()
    };
    match e {
        Edit::Prepend { file, text } => {
            let mut b = bytes_of(text);
            b.extend(read(file));
            write(file, &b);
        }
        Edit::Append { file, text } => {
            let mut b = read(file);
            b.extend(bytes_of(text));
            write(file, &b);
        }
        Edit::Write { file, text } => write(file, &bytes_of(text)),
        Edit::Replace { file, from, to, all } => {
            let (b, from, to) = (read(file), bytes_of(from), bytes_of(to));
            let mut out = Vec::new();
            let mut i = 0;
            let mut done = false;
            while i < b.len() {
                if (!done || *all) && b[i..].starts_with(&from) {
                    out.extend(&to);
                    i += from.len();
                    done = true;
                } else {
                    out.push(b[i]);
                    i += 1;
                }
            }
            assert!(done, "{file}: '{}' not found", String::from_utf8_lossy(&from));
            write(file, &out);
        }
        Edit::SetLine { file, line, text } => {
            let mut v = lines(&read(file));
            v[line - 1] = bytes_of(text);
            write(file, &unlines(&v));
        }
        Edit::InsertLine { file, line, text } => {
            let mut v = lines(&read(file));
            v.insert(line - 1, bytes_of(text));
            write(file, &unlines(&v));
        }
        Edit::DeleteLines { file, from, to } => {
            let mut v = lines(&read(file));
            v.drain(from - 1..*to);
            write(file, &unlines(&v));
        }
        Edit::RepeatLine { file, line, times } => {
            let mut v = lines(&read(file));
            let l = v[line - 1].clone();
            for _ in 0..*times {
                v.insert(*line, l.clone());
            }
            write(file, &unlines(&v));
        }
        Edit::SwapLines { file, a, b } => {
            let mut v = lines(&read(file));
            v.swap(a - 1, b - 1);
            write(file, &unlines(&v));
        }
        Edit::Truncate { file, fraction } => {
            let b = read(file);
            write(file, &b[..(b.len() as f64 * fraction) as usize]);
        }
        Edit::Scale { file, columns, by } => {
            let text = String::from_utf8(read(file)).unwrap();
            let mut out = String::new();
            for (k, l) in text.lines().enumerate() {
                let cells: Vec<String> = l
                    .split(',')
                    .enumerate()
                    .map(|(i, c)| match (k, columns.contains(&i), c.parse::<f64>()) {
                        (k, true, Ok(v)) if k > 0 => format!("{:.9}", v * by),
                        _ => c.to_string(),
                    })
                    .collect();
                out.push_str(&cells.join(","));
                out.push('\n');
            }
            write(file, out.as_bytes());
        }
        Edit::LongLine { file, line, bytes } => {
            let mut v = lines(&read(file));
            v.insert(line - 1, vec![b'9'; *bytes]);
            write(file, &unlines(&v));
        }
        Edit::Grow { file, bytes } => {
            let f = std::fs::OpenOptions::new().write(true).open(path(file)).unwrap();
            f.set_len(*bytes).unwrap();
        }
        Edit::Utf16 { file } => {
            let text = String::from_utf8(read(file)).unwrap();
            let mut b = vec![0xFF, 0xFE];
            for u in text.encode_utf16() {
                b.extend(u.to_le_bytes());
            }
            write(file, &b);
        }
        Edit::Remove { file } => std::fs::remove_file(path(file)).unwrap(),
        Edit::Folder { file } => {
            std::fs::remove_file(path(file)).unwrap();
            std::fs::create_dir_all(path(file)).unwrap();
        }
    }
}

/// A fresh work folder: `s/` (the UR10e session), `models/`, `p/ur10.toml`, `t/` pose tables.
fn work_folder(dir: &Path) {
    let r = root();
    let copy = |from: &str, to: &str| {
        let to = dir.join(to);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(r.join(from), &to).unwrap_or_else(|e| panic!("{from}: {e}"));
    };
    for f in ["session.toml", "joints.csv", "tracker.csv"] {
        copy(&format!("datasets/ur10e-sim/{f}"), &format!("s/{f}"));
    }
    for f in ["ur10e.toml", "ur10e.urdf", "pa10.toml"] {
        copy(&format!("datasets/models/{f}"), &format!("models/{f}"));
    }
    copy("tests/corpus/measured_ur10e.csv", "t/measured.csv");
    copy("tests/corpus/measured_ur10e.parquet", "t/measured.parquet");
    let p = std::fs::read_to_string(r.join("pipelines/ur10.toml"))
        .unwrap()
        .replace("../datasets/ur10e-sim/session.toml", "../s/session.toml");
    std::fs::create_dir_all(dir.join("p")).unwrap();
    std::fs::write(dir.join("p/ur10.toml"), p).unwrap();
    std::fs::create_dir_all(dir.join("o")).unwrap();
}

/// Data rows of a log as the reader counts them: non-blank lines after the header.
fn data_rows(bytes: &[u8]) -> usize {
    let body = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    body.split(|&b| b == b'\n')
        .skip(1)
        .filter(|l| std::str::from_utf8(l).map_or(true, |s| !s.trim().is_empty()))
        .count()
}

fn str_col(df: &polars::prelude::DataFrame, c: &str) -> Vec<String> {
    df.column(c)
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|v| v.unwrap_or("").to_string())
        .collect()
}

fn temporaries(dir: &Path, found: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            temporaries(&p, found);
        } else if e.file_name().to_string_lossy().contains(".tmp-") {
            found.push(p);
        }
    }
}

/// Runs one case; returns the problems found.
fn run_case(c: &Case, base: &Path) -> Vec<String> {
    let work = base.join(&c.name);
    let _ = std::fs::remove_dir_all(&work);
    work_folder(&work);
    for e in &c.edit {
        apply(&work, e);
    }
    let out = Command::new(env!("CARGO_BIN_EXE_poecal"))
        .args(&c.args)
        .current_dir(&work)
        .env("POECAL_DATA_DIR", work.join("data"))
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    let mut bad = Vec::new();
    let code = out.status.code().unwrap_or(-1);
    if code != c.code {
        bad.push(format!("exit code {code}, expected {}", c.code));
    }
    if let Some(f) = &c.names
        && !text.contains(f.as_str())
    {
        bad.push(format!("the output does not name {f}"));
    }
    if c.code != 0 && c.names.is_none() {
        bad.push("a failing case must say which file (or argument) the message names".into());
    }
    for e in &c.expect {
        if !text.contains(e.as_str()) {
            bad.push(format!("the output lacks '{e}'"));
        }
    }
    if text.contains("panicked") {
        bad.push("poecal panicked".into());
    }
    for r in &c.rows {
        let Ok(df) = read_table(&work.join(&r.table)) else {
            bad.push(format!("{} not written", r.table));
            continue;
        };
        let kept = if r.valid_only {
            df.column("valid")
                .unwrap()
                .bool()
                .unwrap()
                .iter()
                .filter(|v| *v == Some(true))
                .count()
        } else {
            df.height()
        };
        let q = read_table(&work.join(&r.quarantine)).unwrap();
        let quarantined = str_col(&q, "source").iter().filter(|s| **s == r.source).count();
        let read = data_rows(&std::fs::read(work.join(&r.file)).unwrap());
        if kept + quarantined != read {
            bad.push(format!(
                "{}: {read} rows read but {kept} kept + {quarantined} quarantined",
                r.file
            ));
        }
    }
    for want in &c.quarantine {
        let Ok(q) = read_table(&work.join(&want.table)) else {
            bad.push(format!("{} not written", want.table));
            continue;
        };
        let (src, reason, col) = (
            str_col(&q, "source"),
            str_col(&q, "reason"),
            str_col(&q, "column"),
        );
        let rows: Vec<i64> = q
            .column("row")
            .unwrap()
            .i64()
            .unwrap()
            .iter()
            .map(|v| v.unwrap_or(-1))
            .collect();
        let found = (0..q.height()).any(|k| {
            src[k] == want.source
                && rows[k] == want.row
                && reason[k] == want.reason
                && want.column.as_ref().is_none_or(|c| *c == col[k])
        });
        if !found {
            bad.push(format!("no quarantine row {want:?}"));
        }
    }
    let mut tmps = Vec::new();
    temporaries(&work, &mut tmps);
    if !tmps.is_empty() {
        bad.push(format!("temporary files left: {tmps:?}"));
    }
    if bad.is_empty() {
        let _ = std::fs::remove_dir_all(&work);
        Vec::new()
    } else {
        bad.into_iter()
            .map(|b| {
                format!(
                    "{} ({} / {}): {b}\n    output: {}",
                    c.name,
                    c.family,
                    c.kind,
                    text.trim()
                )
            })
            .collect()
    }
}

#[test]
fn every_bad_input_gets_a_clear_answer() {
    let text = std::fs::read_to_string(root().join("tests/corpus/cases.toml")).unwrap();
    let corpus: Corpus = toml::from_str(&text).unwrap();
    let names: BTreeSet<&str> = corpus.case.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names.len(), corpus.case.len(), "case names repeat");
    let base = crate::common::tmp("hostile");
    // Two workers: every case is a process of its own.
    let problems: Vec<String> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..2)
            .map(|w| {
                let cases = &corpus.case;
                let base = &base;
                s.spawn(move || {
                    cases
                        .iter()
                        .skip(w)
                        .step_by(2)
                        .flat_map(|c| run_case(c, base))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        workers.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    let families: BTreeSet<&str> = corpus.case.iter().map(|c| c.family.as_str()).collect();
    let kinds: BTreeSet<(&str, &str)> = corpus
        .case
        .iter()
        .map(|c| (c.family.as_str(), c.kind.as_str()))
        .collect();
    println!(
        "bad-input corpus: {} cases, {} (family, kind) pairs, families: {}",
        corpus.case.len(),
        kinds.len(),
        families.iter().copied().collect::<Vec<_>>().join(", ")
    );
    assert!(
        problems.is_empty(),
        "{} problems:\n{}",
        problems.len(),
        problems.join("\n")
    );
    assert!(
        corpus.case.len() >= 40,
        "the corpus has {} cases",
        corpus.case.len()
    );
    let _ = std::fs::remove_dir_all(&base);
}
