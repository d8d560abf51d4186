//! Atomic file writes: every file poecal writes goes to a temporary name beside its target
//! (`.NAME.tmp-PID`) and is renamed into place, so a killed run never leaves a half-written
//! file; [`sweep`] removes the temporaries a killed run left.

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
    if let (Ok(a), Ok(b)) = (super::hash::hash_file(src), super::hash::hash_file(dst))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_writes_leave_no_temporaries_and_sweep_finds_stale_ones() {
        let d = std::env::temp_dir().join(format!("poecal-atomic-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        let f = d.join("a/b.txt");
        super::write_text(&f, "hello").unwrap();
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "hello");
        assert_eq!(super::sweep(&d.join("a")), 0);
        // A failing fill leaves the old content and no temporary.
        let r: Result<(), IoError> =
            super::write_with(&f, |_| Err(IoError::new(&f, std::io::Error::other("disk full"))));
        assert!(r.is_err());
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "hello");
        std::fs::write(d.join("a/.b.txt.tmp-99"), "partial").unwrap();
        assert_eq!(super::sweep(&d.join("a")), 1);
        assert!(super::copy_if_changed(&f, &d.join("c/b.txt")).unwrap());
        assert!(!super::copy_if_changed(&f, &d.join("c/b.txt")).unwrap());
        let mut h = super::super::hash::Hasher::default();
        h.update(b"hello");
        assert_eq!(
            super::super::hash::hash_file(&f).unwrap(),
            super::super::hash::hex(h.finish().0)
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}
