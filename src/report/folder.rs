//! The tables of an output folder, identified by their schema and grouped into runs.
//!
//! A table's kind is the `poecal.table` key of its Parquet metadata (the schema it was
//! written with); a file without it (a CSV, an older poecal) is taken by its name. Tables
//! of one kind are told apart by the folder's `poecal.lock` (which stage instance wrote
//! and read which table): the candidate pool is the `measured_poses` table the selection's
//! stage read, the dwells quarantine the one the `poses` stage wrote. A table's run is its
//! name less the kind (`verification_ga_O2` → `ga_O2`, the bare name → `main`); a table
//! written by a matrix family (the paper's Exp. 2, marked in the lock when the pipeline
//! was expanded) belongs to that family.

use super::ReportError;
use crate::pipeline::lock::Lock;
use crate::table;
use crate::table::codec::{Table, joints_in};
use polars::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One table file of the folder.
#[derive(Clone, Debug)]
pub struct Entry {
    /// Schema (from the metadata) or, without metadata, the file name's best match.
    pub kind: String,
    /// File stem.
    pub name: String,
    pub path: PathBuf,
}

/// The tables of a pipeline output folder.
pub struct Folder {
    pub dir: PathBuf,
    pub entries: Vec<Entry>,
    /// The folder's `poecal.lock`: which stage instance (of which kind) wrote and read which
    /// table (empty without one).
    lock: Lock,
}

/// The `poecal.table` key of a Parquet file's metadata, if any ([`table::recorded_schema`]).
pub fn schema_key(path: &Path) -> Result<Option<String>, ReportError> {
    Ok(table::recorded_schema(path)?)
}

pub fn read_err(path: &Path, e: impl std::fmt::Display) -> ReportError {
    ReportError::Read {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// The kind of a table named `name` without metadata: the longest schema name it starts with.
fn kind_by_name(name: &str) -> String {
    let mut best = "";
    for k in crate::schema::table_names() {
        if (name == k || name.starts_with(&format!("{k}_"))) && k.len() > best.len() {
            best = k;
        }
    }
    if best.is_empty() {
        name.to_string()
    } else {
        best.to_string()
    }
}

/// The run of table `name` of kind `kind` (see the module docs).
pub fn run_of(kind: &str, name: &str) -> String {
    match name.strip_prefix(kind) {
        Some("") => "main".into(),
        Some(rest) if rest.starts_with('_') => rest.trim_start_matches('_').to_string(),
        _ => name.to_string(),
    }
}

impl Folder {
    /// Lists and identifies the Parquet tables of `dir`.
    pub fn open(dir: &Path) -> Result<Folder, ReportError> {
        let rd = std::fs::read_dir(dir).map_err(|e| read_err(dir, e))?;
        let mut entries = Vec::new();
        for e in rd.flatten() {
            let path = e.path();
            let Some(name) = path
                .file_name()
                .and_then(|n| n.to_str())
                .and_then(|n| n.strip_suffix(".parquet"))
                .filter(|n| !n.starts_with('.'))
                .map(str::to_string)
            else {
                continue;
            };
            let kind = schema_key(&path)?.unwrap_or_else(|| kind_by_name(&name));
            entries.push(Entry { kind, name, path });
        }
        if entries.is_empty() {
            return Err(ReportError::Empty(dir.display().to_string()));
        }
        entries.sort_by(|a, b| a.name.cmp(&b.name));
        let lock_path = dir.join("poecal.lock");
        let lock = Lock::load(&lock_path).map_err(|e| read_err(&lock_path, e))?;
        Ok(Folder {
            dir: dir.to_path_buf(),
            entries,
            lock,
        })
    }

    /// Whether table `e` was written by a matrix family (the lock records the family the
    /// pipeline's expansion gave the instance).
    pub fn in_family(&self, e: &Entry) -> bool {
        self.lock
            .entries
            .values()
            .any(|i| i.family.is_some() && i.outputs.contains_key(&e.name))
    }

    /// The stage kind that wrote table `name` (from the lock).
    pub fn producer(&self, name: &str) -> Option<&str> {
        self.lock
            .entries
            .values()
            .find(|e| e.outputs.contains_key(name))
            .map(|e| e.kind.as_str())
    }

    /// The table of `kind` a run has one of (poses, registration, run_summary): the bare
    /// run's, else the first.
    pub fn one(&self, kind: &str) -> Option<&Entry> {
        let runs = self.runs(kind);
        runs.get("main").or_else(|| runs.values().next()).copied()
    }

    /// The tables of `kind` that the stage instance which wrote table `name` read (the
    /// candidate pool of a selection).
    pub fn inputs_of(&self, name: &str, kind: &str) -> Vec<&Entry> {
        let Some(inst) = self.lock.entries.values().find(|e| e.outputs.contains_key(name)) else {
            return Vec::new();
        };
        self.entries
            .iter()
            .filter(|e| e.kind == kind && inst.inputs.contains_key(&e.name))
            .collect()
    }

    /// Tables of one kind, by run (sorted by run name).
    pub fn runs(&self, kind: &str) -> BTreeMap<String, &Entry> {
        self.entries
            .iter()
            .filter(|e| e.kind == kind)
            .map(|e| (run_of(kind, &e.name), e))
            .collect()
    }

    /// The table of `kind` and `run` (e.g. the verification of run `ga_O2`).
    pub fn of_run(&self, kind: &str, run: &str) -> Option<&Entry> {
        self.runs(kind).get(run).copied()
    }
}

pub fn read(path: &Path) -> Result<DataFrame, ReportError> {
    Ok(table::read_table(path)?)
}

/// Reads and decodes the table at `path` as `T` (its joint count from its `q_{i}` columns).
pub fn load<T: Table>(path: &Path) -> Result<T, ReportError> {
    let df = read(path)?;
    Ok(T::decode(&df, joints_in(&df), path)?)
}

/// Every `part-*.parquet` below `OUT/<table>/`, decoded as `T`, with the Hive partition
/// values of its path (`robot=…/date=…/session=…`).
pub fn read_dataset<T: Table>(
    out: &Path,
    table_name: &str,
) -> Result<Vec<(BTreeMap<String, String>, T)>, ReportError> {
    let root = out.join(table_name);
    // Part files of the table (the catalog's listing: `part-*` files, sorted).
    let files: Vec<_> = crate::catalog::Dataset::at(out)
        .part_files(table_name)
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    let mut parts = Vec::new();
    for f in files {
        let rel = f.strip_prefix(&root).unwrap_or(&f).to_path_buf();
        let keys: BTreeMap<String, String> = rel
            .components()
            .filter_map(|part| {
                let s = part.as_os_str().to_string_lossy();
                s.split_once('=').map(|(k, v)| (k.to_string(), v.to_string()))
            })
            .collect();
        parts.push((keys, load::<T>(&f)?));
    }
    Ok(parts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_runs() {
        assert_eq!(kind_by_name("verification_summary_ga_O1"), "verification_summary");
        assert_eq!(kind_by_name("verification_ga_O1"), "verification");
        assert_eq!(kind_by_name("pool"), "pool");
        assert_eq!(run_of("selection", "selection"), "main");
        assert_eq!(run_of("selection", "selection_size50_3"), "size50_3");
    }
}
