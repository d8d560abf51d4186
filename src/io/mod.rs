//! The leaf layer's file I/O (no poecal imports): [`atomic`] writes, the content [`hash`],
//! [`flock`] locks that name their holder, and [`IoError`], an I/O error with its path.

pub mod atomic;
pub mod flock;
pub mod hash;

use std::path::{Path, PathBuf};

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
