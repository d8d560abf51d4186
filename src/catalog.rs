//! The catalog (Kedro's idea): the one place that knows where tables live and how files are
//! written.
//!
//! - [`atomic`] and [`hash_file`] (re-exported from the leaf layer [`crate::io`]): every file
//!   poecal writes goes to a temporary name beside its target and is renamed into place;
//!   content hashes for the lock file and the stamps.
//! - [`RunFolder`]: a pipeline run's output folder, one `<table>.parquet` per table.
//! - [`Dataset`]: the fleet's Hive-partitioned dataset, `<table>/robot=…/date=…/session=…/part-0.parquet`.

pub use crate::io::hash::{self, CONTENT_HASH, FNV_OFFSET, fnv1a, hash_file, hash_str, hex};
pub use crate::io::{IoError, atomic};
use crate::schema::Schema;
use crate::table::{self, TableError};
use polars::prelude::DataFrame;
use std::path::{Path, PathBuf};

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

    /// Table `name` with the schema its file records ([`table::read_table_with_schema`]).
    pub fn read_with_schema(&self, name: &str) -> Result<(DataFrame, Option<String>), TableError> {
        table::read_table_with_schema(&self.table_path(name))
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
