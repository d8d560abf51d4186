//! The stamp poecal puts on each Parquet file it writes, so that reading it back can skip the
//! Parquet guard's child (see [`super::guard`]).
//!
//! A stamp is the file's length and a 64-bit content hash, kept in the file's extended
//! attribute `user.poecal.stamp` (it moves with the file on a rename, and a plain copy drops
//! it). [`verified`] recomputes both from the bytes on disk: a file whose bytes are exactly
//! those poecal wrote cannot crash the reader, whatever happened to its name or time stamps;
//! one changed by a single byte, truncated or appended to, is read in the guard child as any
//! other file. Where extended attributes are not supported nothing is stamped and every file
//! goes through the guard. Not a security boundary: it tells poecal's own output from files of
//! unknown history.
//!
//! The hash is the content hash ([`crate::io::hash`]), computed while the
//! table is written; checking the stamp of a 230 MB table costs a fraction of reading it in a
//! child process.

pub use crate::io::hash::{HashingWriter, hash_reader};
use std::os::fd::AsRawFd;
use std::path::Path;

/// The extended attribute that holds the stamp.
const ATTR: &std::ffi::CStr = c"user.poecal.stamp";

fn value(hash: u64, len: u64) -> String {
    format!("poecal-v1 len={len} hash={hash:016x}")
}

/// Stamps the open file `f` whose bytes hash to `(hash, len)` (`HashingWriter::finish`);
/// false when the file system keeps no extended attributes (the file is then guarded as
/// any other).
pub fn set(f: &std::fs::File, (hash, len): (u64, u64)) -> bool {
    let v = value(hash, len);
    // SAFETY: the fd is open for the duration of the call; name is NUL-terminated; the value
    // pointer and length describe a live byte slice.
    let rc = unsafe { libc::fsetxattr(f.as_raw_fd(), ATTR.as_ptr(), v.as_ptr().cast(), v.len(), 0) };
    rc == 0
}

/// The stamp of `f`, if it has one.
fn get(f: &std::fs::File) -> Option<String> {
    let mut buf = [0u8; 128];
    // SAFETY: the fd is open for the duration of the call; name is NUL-terminated; buf is a
    // live, writable buffer of the length passed.
    let n = unsafe { libc::fgetxattr(f.as_raw_fd(), ATTR.as_ptr(), buf.as_mut_ptr().cast(), buf.len()) };
    let n = usize::try_from(n).ok()?;
    String::from_utf8(buf.get(..n)?.to_vec()).ok()
}

/// Whether `path` carries a stamp and its bytes are exactly the stamped ones (its length is
/// compared first, then its content hash).
pub fn verified(path: &Path) -> bool {
    let Ok(f) = std::fs::File::open(path) else {
        return false;
    };
    let Some(stamp) = get(&f) else {
        return false;
    };
    let Ok(meta) = f.metadata() else {
        return false;
    };
    if !stamp.contains(&format!(" len={} ", meta.len())) {
        return false;
    }
    matches!(hash_reader(&f), Ok((h, n)) if value(h, n) == stamp)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn bytes(n: usize) -> Vec<u8> {
        (0..n).map(|i| ((i * 7919 + i / 13) % 251) as u8).collect()
    }

    #[test]
    fn a_stamped_file_verifies_until_a_byte_changes() {
        let dir = std::env::temp_dir().join(format!("poecal-stamp-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.parquet");
        let data = bytes(70_000);
        let mut f = std::fs::File::create(&p).unwrap();
        let mut w = HashingWriter::new(&mut f);
        w.write_all(&data).unwrap();
        let h = w.finish();
        if !set(&f, h) {
            eprintln!("no extended attributes here: nothing to test");
            return;
        }
        drop(f);
        assert!(verified(&p));
        // renamed: still verified (the attribute moves with the file)
        let q = dir.join("u.parquet");
        std::fs::rename(&p, &q).unwrap();
        assert!(verified(&q));
        // one byte changed in place, same length: not verified
        let mut d = data.clone();
        d[40_000] ^= 0x10;
        std::fs::OpenOptions::new()
            .write(true)
            .open(&q)
            .and_then(|mut f| f.write_all(&d))
            .unwrap();
        assert!(!verified(&q));
        // an unstamped file is not verified
        std::fs::write(dir.join("v.parquet"), &data).unwrap();
        assert!(!verified(&dir.join("v.parquet")));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
