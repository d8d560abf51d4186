//! Reading files a user hands poecal without letting a damaged one take the process down.
//!
//! polars' readers panic on some damaged files (polars-parquet 0.55: failed assertions,
//! `unwrap` on Thrift errors inside data pages), and on a few they abort: a page header
//! that claims 2⁶¹ values makes the reader allocate that much, and an allocation failure
//! cannot be caught. So:
//! - [`catch`] turns a reader's panic into an error naming the file;
//! - a *guard* set by the binary ([`set_parquet_guard`]) reads a user's Parquet file in a
//!   child process first (`poecal check-parquet FILE`, with a memory limit), so that an
//!   abort or a memory blow-up becomes an error too. [`read_user_table`] applies both; the
//!   pipeline's own intermediate tables are read directly (their content hashes are in the
//!   lock file, and a damaged one is rewritten by rerunning its stage), and so is a file a
//!   user names that carries poecal's stamp with unchanged bytes ([`super::stamp`]: e.g. the
//!   tables of `poecal ingest --out DIR` read back by `poecal poses --dir DIR`).

use super::{TableError, io_err};
use polars::prelude::DataFrame;
use std::path::Path;
use std::sync::OnceLock;

/// A check of a Parquet file before it is read in this process; `Err` says why not.
pub type ParquetGuard = fn(&Path) -> Result<(), String>;

static GUARD: OnceLock<ParquetGuard> = OnceLock::new();

/// Installs the guard (once; later calls are ignored).
pub fn set_parquet_guard(g: ParquetGuard) {
    let _ = GUARD.set(g);
}

/// The guard's verdict on `path` (Ok when none is installed, and for a file poecal wrote
/// whose bytes are unchanged: see [`super::stamp`]).
pub fn check_parquet(path: &Path) -> Result<(), String> {
    match GUARD.get() {
        Some(_) if super::stamp::verified(path) => Ok(()),
        Some(g) => g(path),
        None => Ok(()),
    }
}

/// Runs a reader, turning a panic into an error naming `path`.
pub fn catch<T>(path: &Path, read: impl FnOnce() -> Result<T, TableError>) -> Result<T, TableError> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(read)) {
        Ok(r) => r,
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            Err(io_err(
                path,
                format!("the file is damaged: the reader failed on it ({msg})"),
            ))
        }
    }
}

fn is_parquet(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("parquet") || e.eq_ignore_ascii_case("pq"))
}

/// Reads a table a user named (a command-line argument, a session's log): through the
/// guard when it is Parquet, and with panics caught.
pub fn read_user_table(path: &Path) -> Result<DataFrame, TableError> {
    check_user_table(path)?;
    super::read_table(path)
}

/// [`read_user_table`], with the schema the file records ([`super::read_table_with_schema`]).
pub fn read_user_table_with_schema(path: &Path) -> Result<(DataFrame, Option<String>), TableError> {
    check_user_table(path)?;
    super::read_table_with_schema(path)
}

/// The guard's check of a table a user named, without reading it ([`read_user_table`] is
/// this, then [`super::read_table`]): lets a command check several files at once.
pub fn check_user_table(path: &Path) -> Result<(), TableError> {
    if is_parquet(path) && path.is_file() {
        check_parquet(path).map_err(|m| io_err(path, m))?;
    }
    Ok(())
}

/// The address-space limit of the child that reads a Parquet file first (4 GiB).
pub const CHILD_MEMORY_LIMIT: u64 = 4 << 30;

/// Reads `path` with `exe check-parquet PATH` in a child process limited to
/// [`CHILD_MEMORY_LIMIT`] of address space: Ok when the child read it or reported a clean
/// error (which this process will then report itself), Err when it crashed.
pub fn check_in_child(exe: &Path, path: &Path) -> Result<(), String> {
    use std::os::unix::process::CommandExt;
    let mut c = std::process::Command::new(exe);
    c.arg("check-parquet")
        .arg(path)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .env("RUST_BACKTRACE", "0");
    // SAFETY: setrlimit is async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        c.pre_exec(|| {
            let lim = libc::rlimit {
                rlim_cur: CHILD_MEMORY_LIMIT as libc::rlim_t,
                rlim_max: CHILD_MEMORY_LIMIT as libc::rlim_t,
            };
            libc::setrlimit(libc::RLIMIT_AS, &lim);
            Ok(())
        });
    }
    let out = c
        .output()
        .map_err(|e| format!("cannot start {} to check the file: {e}", exe.display()))?;
    match out.status.code() {
        Some(0) | Some(2) => Ok(()),
        code => {
            use std::os::unix::process::ExitStatusExt;
            let stderr = String::from_utf8_lossy(&out.stderr);
            let first = stderr
                .lines()
                .find(|l| !l.trim().is_empty() && !l.starts_with("note:"))
                .unwrap_or("");
            let how = match (code, out.status.signal()) {
                (_, Some(s)) => format!("signal {s}"),
                (Some(c), None) => format!("exit code {c}"),
                (None, None) => "no exit code".into(),
            };
            Err(format!(
                "the file is damaged: the Parquet reader crashed on it ({how}: {first}); poecal refuses it (re-export or re-copy the file)"
            ))
        }
    }
}
