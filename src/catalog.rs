//! The catalog (Kedro's idea): the one place that knows where tables live and how files are
//! written.
//!
//! - [`atomic`]: every file poecal writes goes to a temporary name beside its target and is
//!   renamed into place, so a killed run never leaves a half-written file; [`atomic::sweep`]
//!   removes the temporaries a killed run left.
//! - [`hash_file`]: content hashes ([`hash`], 64 bit) for the lock file and the stamps.
//! - [`RunFolder`]: a pipeline run's output folder, one `<table>.parquet` per table.
//! - [`Dataset`]: the fleet's Hive-partitioned dataset, `<table>/robot=…/date=…/session=…/part-0.parquet`.

pub mod hash;

use crate::schema::Schema;
use crate::table::{self, TableError};
use polars::prelude::DataFrame;
use std::path::{Path, PathBuf};

/// FNV-1a (64 bit) of bytes, continuing from `h`. Not cryptographic: it detects changes.
pub fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The FNV-1a offset basis (the hash of no bytes).
pub const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a of a string as 16 hex digits.
pub fn hash_str(text: &str) -> String {
    format!("{:016x}", fnv1a(text.as_bytes(), FNV_OFFSET))
}

/// The content hash the lock file records ([`hash`]); a lock written with another one
/// (FNV-1a, before) is stale as a whole.
pub const CONTENT_HASH: &str = "poecal-lanes64-v1";

/// Content hash of a file ([`hash::Hasher`]), as 16 hex digits.
pub fn hash_file(path: &Path) -> std::io::Result<String> {
    let (h, _) = hash::hash_reader(std::fs::File::open(path)?)?;
    Ok(hex(h))
}

/// A content hash as 16 hex digits.
pub fn hex(h: u64) -> String {
    format!("{h:016x}")
}

/// An I/O error with the path it happened on.
#[derive(Debug, thiserror::Error)]
#[error("{}: {source}", path.display())]
pub struct IoError {
    pub path: PathBuf,
    #[source]
    pub source: std::io::Error,
}

impl IoError {
    pub fn new(path: &Path, source: std::io::Error) -> Self {
        IoError {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Atomic file writes: temporary file beside the target, then rename.
pub mod atomic {
    use super::IoError;
    use std::path::{Path, PathBuf};

    /// The temporary name of `path` while it is written: `.NAME.tmp-PID` in the same folder.
    pub fn tmp_path(path: &Path) -> PathBuf {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
    }

    /// Whether a file name is one of [`tmp_path`]'s temporaries.
    pub fn is_temporary(name: &str) -> bool {
        name.starts_with('.') && name.contains(".tmp-")
    }

    fn create_parent(path: &Path) -> Result<(), IoError> {
        match path.parent().filter(|d| !d.as_os_str().is_empty()) {
            Some(dir) => std::fs::create_dir_all(dir).map_err(|e| IoError::new(dir, e)),
            None => Ok(()),
        }
    }

    /// Writes `path` through `fill` (which writes the temporary file), syncs and renames it
    /// into place; on any error the temporary file is removed and `path` is untouched.
    pub fn write_with<E: From<IoError>>(
        path: &Path,
        fill: impl FnOnce(&mut std::fs::File) -> Result<(), E>,
    ) -> Result<(), E> {
        create_parent(path)?;
        let tmp = tmp_path(path);
        let result = (|| -> Result<(), E> {
            let mut f = std::fs::File::create(&tmp).map_err(|e| IoError::new(&tmp, e))?;
            fill(&mut f)?;
            f.sync_all().map_err(|e| IoError::new(&tmp, e))?;
            std::fs::rename(&tmp, path).map_err(|e| IoError::new(path, e))?;
            Ok(())
        })();
        if result.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        result
    }

    /// Writes a text file atomically.
    pub fn write_text(path: &Path, text: &str) -> Result<(), IoError> {
        write_with(path, |f| {
            use std::io::Write;
            f.write_all(text.as_bytes()).map_err(|e| IoError::new(path, e))
        })
    }

    /// Copies `src` to `dst` atomically unless `dst` already has the same content; returns
    /// whether it copied.
    pub fn copy_if_changed(src: &Path, dst: &Path) -> Result<bool, IoError> {
        if let (Ok(a), Ok(b)) = (super::hash_file(src), super::hash_file(dst))
            && a == b
        {
            return Ok(false);
        }
        create_parent(dst)?;
        let tmp = tmp_path(dst);
        let result = std::fs::copy(src, &tmp)
            .map_err(|e| IoError::new(src, e))
            .and_then(|_| std::fs::rename(&tmp, dst).map_err(|e| IoError::new(dst, e)));
        if result.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        result.map(|_| true)
    }

    /// Removes the temporaries a killed run left in `dir` (not below it); returns how many.
    pub fn sweep(dir: &Path) -> usize {
        let Ok(rd) = std::fs::read_dir(dir) else {
            return 0;
        };
        let mut n = 0;
        for e in rd.flatten() {
            if is_temporary(&e.file_name().to_string_lossy()) && std::fs::remove_file(e.path()).is_ok() {
                n += 1;
            }
        }
        n
    }
}

/// A pipeline run's output folder: `<root>/<table>.parquet`, plus the lock file and the
/// recording.
#[derive(Clone, Debug)]
pub struct RunFolder {
    root: PathBuf,
}

impl RunFolder {
    /// Opens (creating) the folder and sweeps the temporaries a killed run left.
    pub fn open(root: &Path) -> Result<RunFolder, IoError> {
        std::fs::create_dir_all(root).map_err(|e| IoError::new(root, e))?;
        atomic::sweep(root);
        Ok(RunFolder {
            root: root.to_path_buf(),
        })
    }

    /// A folder that is only read (it need not exist).
    pub fn at(root: &Path) -> RunFolder {
        RunFolder {
            root: root.to_path_buf(),
        }
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The file of table `name`.
    pub fn table_path(&self, name: &str) -> PathBuf {
        self.root.join(format!("{name}.parquet"))
    }

    /// Another file of the run (`poecal.lock`, `recording.rrd`, …).
    pub fn file(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }

    pub fn read(&self, name: &str) -> Result<DataFrame, TableError> {
        table::read_table(&self.table_path(name))
    }

    /// The table if it exists and reads.
    pub fn read_opt(&self, name: &str) -> Option<DataFrame> {
        let p = self.table_path(name);
        p.exists().then(|| table::read_table(&p).ok()).flatten()
    }

    /// Validates `df` against `schema`, writes it atomically, and returns its content hash.
    pub fn write(
        &self,
        name: &str,
        df: &mut DataFrame,
        schema: &Schema,
        n_joints: usize,
    ) -> Result<String, TableError> {
        let file = self.table_path(name);
        table::validate(df, schema, n_joints, &file)?;
        // the hash of the bytes as they were written (the same as hash_file of the file)
        Ok(hex(table::write_table(df, &file, schema, n_joints)?))
    }

    /// Content hash of table `name`.
    pub fn hash(&self, name: &str) -> std::io::Result<String> {
        hash_file(&self.table_path(name))
    }

    /// The tables in the folder (names, sorted).
    pub fn table_names(&self) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(&self.root)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
            .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
            .collect();
        v.sort();
        v
    }
}

/// The Hive partition of one session: `robot=…/date=…/session=…`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Partition {
    pub robot: String,
    pub date: String,
    pub session: String,
}

impl Partition {
    pub fn path(&self) -> PathBuf {
        PathBuf::from(format!("robot={}", self.robot))
            .join(format!("date={}", self.date))
            .join(format!("session={}", self.session))
    }
}

/// The fleet's dataset: one Hive-partitioned folder per table below `root`.
#[derive(Clone, Debug)]
pub struct Dataset {
    root: PathBuf,
}

impl Dataset {
    pub fn at(root: &Path) -> Dataset {
        Dataset {
            root: root.to_path_buf(),
        }
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The part file of `table` in `partition`.
    pub fn part_path(&self, table: &str, partition: &Partition) -> PathBuf {
        self.root
            .join(table)
            .join(partition.path())
            .join("part-0.parquet")
    }

    /// Publishes a run's table file into its partition (atomic; only when changed).
    pub fn publish(&self, table: &str, partition: &Partition, src: &Path) -> Result<bool, IoError> {
        atomic::copy_if_changed(src, &self.part_path(table, partition))
    }

    /// Writes a table into its partition (validated, atomic).
    pub fn write(
        &self,
        table: &str,
        partition: &Partition,
        df: &mut DataFrame,
        schema: &Schema,
    ) -> Result<(), TableError> {
        let file = self.part_path(table, partition);
        table::validate(df, schema, 0, &file)?;
        table::write_table(df, &file, schema, 0).map(|_| ())
    }

    /// Removes temporaries a killed run left in this partition of every table. Only this
    /// partition: another shard may be writing its own right now.
    pub fn sweep(&self, partition: &Partition) -> usize {
        let Ok(tables) = std::fs::read_dir(&self.root) else {
            return 0;
        };
        tables
            .flatten()
            .map(|t| atomic::sweep(&t.path().join(partition.path())))
            .sum()
    }

    /// Every part file of `table`, sorted.
    pub fn part_files(&self, table: &str) -> Vec<PathBuf> {
        let mut files = Vec::new();
        let mut stack = vec![self.root.join(table)];
        while let Some(d) = stack.pop() {
            let Ok(rd) = std::fs::read_dir(&d) else { continue };
            for e in rd.flatten() {
                let p = e.path();
                if p.is_dir() {
                    stack.push(p);
                } else if p
                    .file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with("part-"))
                {
                    files.push(p);
                }
            }
        }
        files.sort();
        files
    }
}

/// The value of `key=value` among the components of `dir` (Hive partition folders).
pub fn partition_value(dir: &Path, key: &str) -> Option<String> {
    dir.components()
        .filter_map(|c| c.as_os_str().to_str())
        .find_map(|c| c.strip_prefix(&format!("{key}=")).map(|v| v.to_string()))
}

/// The holder a lock file (`OUT/run.flock`, a fleet session's `fleet.flock`) names: the
/// holder writes its name just after taking the lock, so an empty file is read again for a
/// moment before "another run" is reported.
pub fn lock_holder(path: &Path) -> String {
    for attempt in 0..20 {
        let text = std::fs::read_to_string(path)
            .map(|t| t.trim().to_string())
            .unwrap_or_default();
        if !text.is_empty() {
            return text;
        }
        if attempt < 19 {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
    }
    "another run".into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_writes_leave_no_temporaries_and_sweep_finds_stale_ones() {
        let d = std::env::temp_dir().join(format!("poecal-catalog-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        let f = d.join("a/b.txt");
        atomic::write_text(&f, "hello").unwrap();
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "hello");
        assert_eq!(atomic::sweep(&d.join("a")), 0);
        // A failing fill leaves the old content and no temporary.
        let r: Result<(), IoError> =
            atomic::write_with(&f, |_| Err(IoError::new(&f, std::io::Error::other("disk full"))));
        assert!(r.is_err());
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "hello");
        std::fs::write(d.join("a/.b.txt.tmp-99"), "partial").unwrap();
        assert_eq!(atomic::sweep(&d.join("a")), 1);
        assert!(atomic::copy_if_changed(&f, &d.join("c/b.txt")).unwrap());
        assert!(!atomic::copy_if_changed(&f, &d.join("c/b.txt")).unwrap());
        let mut h = hash::Hasher::default();
        h.update(b"hello");
        assert_eq!(hash_file(&f).unwrap(), hex(h.finish().0));
        let _ = std::fs::remove_dir_all(&d);
    }
}
