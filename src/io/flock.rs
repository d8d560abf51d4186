//! Advisory file locks (`flock(2)`) that name their holder: a run's output folder
//! (`OUT/run.flock`) and a fleet session (`fleet.flock`). The kernel drops a lock when its
//! holder dies, so a killed run leaves nothing to clean up; the file stays and names the last
//! holder.

use super::IoError;
use crate::runner::{Runner, now_unix_ns, utc_iso};
use std::fs::File;
use std::io::Write;
use std::path::Path;

/// A held lock; released when dropped (or when the process dies).
#[derive(Debug)]
pub struct Lock {
    _file: File,
}

fn open(path: &Path) -> Result<File, IoError> {
    File::options()
        .create(true)
        .truncate(false)
        .read(true)
        .write(true)
        .open(path)
        .map_err(|e| IoError::new(path, e))
}

/// Names the holder in the file, for whoever finds it locked (best effort: a full disk must
/// not stop the run here; it is reported where a table is written).
fn held(mut f: File) -> Lock {
    let who = format!(
        "{} since {}\n",
        Runner::current().describe(),
        utc_iso(now_unix_ns())
    );
    let _ = f.set_len(0).and_then(|_| f.write_all(who.as_bytes()));
    Lock { _file: f }
}

/// Opens (creating) the lock file `path` and locks it if it is free; `Ok(None)`: another
/// process (or another open of the file) holds it.
pub fn try_lock(path: &Path) -> Result<Option<Lock>, IoError> {
    let f = open(path)?;
    match f.try_lock() {
        Ok(()) => Ok(Some(held(f))),
        Err(std::fs::TryLockError::WouldBlock) => Ok(None),
        Err(std::fs::TryLockError::Error(e)) => Err(IoError::new(path, e)),
    }
}

/// Opens (creating) the lock file `path` and waits until it is locked.
pub fn lock(path: &Path) -> Result<Lock, IoError> {
    let f = open(path)?;
    f.lock().map_err(|e| IoError::new(path, e))?;
    Ok(held(f))
}

/// The holder a lock file (`OUT/run.flock`, a fleet session's `fleet.flock`) names: the
/// holder writes its name just after taking the lock, so an empty file is read again for a
/// moment before "another run" is reported.
pub fn holder(path: &Path) -> String {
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
    fn a_held_lock_is_busy_and_names_its_holder_until_dropped() {
        let d = std::env::temp_dir().join(format!("poecal-flock-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let path = d.join("x.flock");
        let held = lock(&path).unwrap();
        assert!(try_lock(&path).unwrap().is_none());
        assert!(holder(&path).contains(&format!("pid {}", std::process::id())));
        drop(held);
        assert!(try_lock(&path).unwrap().is_some());
        let _ = std::fs::remove_dir_all(&d);
    }
}
