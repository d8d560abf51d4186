//! One run at a time per output folder. Two `poecal run` on the same `--out` would sweep
//! each other's temporary files, race on `poecal.lock` and mix tables of two runs; so a run
//! holds an exclusive `flock(2)` on `OUT/run.flock` from before it touches the folder until
//! it has written its last file (the recording included). A second run waits for it
//! ([`OnLocked::Wait`]: it then normally finds every stage unchanged) or refuses with the
//! holder's name ([`OnLocked::Refuse`]). The kernel drops the lock when its holder dies, so
//! a killed run leaves nothing to clean up; the file stays and names the last holder.

use crate::io::{IoError, flock};
use std::path::{Path, PathBuf};

/// The lock file's name in the output folder.
pub const LOCK_FILE: &str = "run.flock";

/// What a run does when another run holds its output folder.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OnLocked {
    /// Wait until the other run is done, then run.
    #[default]
    Wait,
    /// Refuse: an error naming the holder.
    Refuse,
}

/// Errors of taking the lock.
#[derive(Debug, thiserror::Error)]
pub enum FolderLockError {
    #[error(
        "{}: another poecal run is writing this folder ({holder}); not run (--if-locked skip). Wait for it (--if-locked wait, the default) or choose another --out",
        root.display()
    )]
    Busy { root: PathBuf, holder: String },
    #[error(transparent)]
    Io(#[from] IoError),
}

/// A held output-folder lock; released when dropped (or when the process dies).
#[derive(Debug)]
pub struct FolderLock {
    _lock: flock::Lock,
    root: PathBuf,
}

impl FolderLock {
    /// Creates the folder if needed and locks it (waiting, or refusing, when it is held).
    pub fn acquire(root: &Path, on_locked: OnLocked) -> Result<FolderLock, FolderLockError> {
        if root.exists() && !root.is_dir() {
            let e = std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                "is a file, not an output folder (choose another --out)",
            );
            return Err(IoError::new(root, e).into());
        }
        std::fs::create_dir_all(root).map_err(|e| IoError::new(root, e))?;
        let path = root.join(LOCK_FILE);
        let not_writable = |e: IoError| match e.source.kind() {
            kind @ (std::io::ErrorKind::ReadOnlyFilesystem | std::io::ErrorKind::PermissionDenied) => {
                let why = format!(
                    "{}: the output folder is not writable (choose another --out)",
                    e.source
                );
                IoError::new(&path, std::io::Error::new(kind, why))
            }
            _ => e,
        };
        let lock = match flock::try_lock(&path).map_err(not_writable)? {
            Some(lock) => lock,
            None => {
                let holder = flock::holder(&path);
                if on_locked == OnLocked::Refuse {
                    return Err(FolderLockError::Busy {
                        root: root.to_path_buf(),
                        holder,
                    });
                }
                tracing::warn!(
                    "{}: another poecal run is writing this folder ({holder}); waiting for it",
                    root.display()
                );
                let t0 = std::time::Instant::now();
                let lock = flock::lock(&path)?;
                tracing::warn!(
                    "{}: waited {:.2} s for the other run",
                    root.display(),
                    t0.elapsed().as_secs_f64()
                );
                lock
            }
        };
        Ok(FolderLock {
            _lock: lock,
            root: root.to_path_buf(),
        })
    }

    /// The locked folder.
    pub fn root(&self) -> &Path {
        &self.root
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_refuses_or_waits() {
        let d = std::env::temp_dir().join(format!("poecal-folder-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        let held = FolderLock::acquire(&d, OnLocked::Refuse).unwrap();
        // A second open file description conflicts like another process.
        let e = FolderLock::acquire(&d, OnLocked::Refuse).unwrap_err().to_string();
        assert!(
            e.contains("another poecal run") && e.contains(&format!("pid {}", std::process::id())),
            "{e}"
        );
        let waited = std::thread::scope(|s| {
            let h = s.spawn(|| {
                let t0 = std::time::Instant::now();
                let l = FolderLock::acquire(&d, OnLocked::Wait).unwrap();
                (t0.elapsed(), l.root().to_path_buf())
            });
            std::thread::sleep(std::time::Duration::from_millis(300));
            drop(held);
            h.join().unwrap()
        });
        assert!(
            waited.0 >= std::time::Duration::from_millis(250),
            "{:?}",
            waited.0
        );
        assert_eq!(waited.1, d);
        let _ = std::fs::remove_dir_all(&d);
    }
}
