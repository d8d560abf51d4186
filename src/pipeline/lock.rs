//! The lock file `poecal.lock` of an output folder: per stage instance, its kind, the hash
//! of its definition, the (resolved) params, the content hashes of its inputs and outputs
//! and the poecal version. TOML, written atomically.

use crate::catalog::{IoError, RunFolder, atomic};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Errors of the lock file.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    #[error("{}: {message} (delete it to rebuild)", path.display())]
    Parse { path: PathBuf, message: String },
    #[error(transparent)]
    Io(#[from] IoError),
    #[error("serialising the lock file: {0}")]
    Serialize(#[from] toml::ser::Error),
}

/// One stage instance's record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LockEntry {
    pub kind: String,
    pub definition: String,
    pub params: toml::Table,
    pub inputs: BTreeMap<String, String>,
    pub outputs: BTreeMap<String, String>,
    pub poecal_version: String,
    /// The matrix family of the instance ([`super::expand::Instance::family`]): what tells a
    /// reader of the folder (the report) which tables belong to a family.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub family: Option<String>,
}

/// The whole lock file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Lock {
    /// The content hash its hashes were made with ([`crate::catalog::CONTENT_HASH`]; empty
    /// in a lock written before the field: FNV-1a).
    #[serde(default)]
    pub content_hash: String,
    #[serde(default)]
    pub entries: BTreeMap<String, LockEntry>,
}

impl Lock {
    pub fn load(path: &Path) -> Result<Lock, LockError> {
        match std::fs::read_to_string(path) {
            // The lock is a record of what ran, not an input: one that no longer parses
            // (edited by hand, a foreign file) is set aside and every stage reruns.
            Ok(text) => match toml::from_str(&text) {
                Ok(lock) => Ok(lock),
                Err(e) => {
                    tracing::warn!(
                        "{}: unreadable lock file ({}); running every stage",
                        path.display(),
                        e.to_string().lines().next().unwrap_or("")
                    );
                    Ok(Lock::default())
                }
            },
            Err(e) if e.kind() == std::io::ErrorKind::InvalidData => {
                tracing::warn!(
                    "{}: the lock file is not UTF-8 text; running every stage",
                    path.display()
                );
                Ok(Lock::default())
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Lock::default()),
            Err(e) => Err(IoError::new(path, e).into()),
        }
    }

    pub fn save(&self, path: &Path) -> Result<(), LockError> {
        let mut lock = self.clone();
        lock.content_hash = crate::catalog::CONTENT_HASH.into();
        let text = format!(
            "# poecal lock file: what each stage instance read and wrote (do not edit)\n{}",
            toml::to_string(&lock)?
        );
        Ok(atomic::write_text(path, &text)?)
    }

    /// Why the instance must run, or None when its lock entry still holds.
    pub fn stale_reason(
        &self,
        name: &str,
        definition: &str,
        inputs: &BTreeMap<String, String>,
        folder: &RunFolder,
    ) -> Option<String> {
        let Some(e) = self.entries.get(name) else {
            return Some("no lock entry (first run)".into());
        };
        if self.content_hash != crate::catalog::CONTENT_HASH {
            return Some(format!(
                "the lock's hashes were made with another content hash ({} -> {})",
                if self.content_hash.is_empty() {
                    "fnv1a"
                } else {
                    &self.content_hash
                },
                crate::catalog::CONTENT_HASH
            ));
        }
        if e.poecal_version != env!("CARGO_PKG_VERSION") {
            return Some(format!(
                "poecal version changed ({} -> {})",
                e.poecal_version,
                env!("CARGO_PKG_VERSION")
            ));
        }
        if e.definition != definition {
            return Some("definition or params changed".into());
        }
        for (k, h) in inputs {
            match e.inputs.get(k) {
                Some(old) if old == h => {}
                Some(_) => return Some(format!("input '{k}' changed")),
                None => return Some(format!("new input '{k}'")),
            }
        }
        if e.inputs.len() != inputs.len() {
            return Some("inputs changed".into());
        }
        for (t, h) in &e.outputs {
            match folder.hash(t) {
                Ok(now) if &now == h => {}
                Ok(_) => return Some(format!("output '{t}' was modified")),
                Err(_) => return Some(format!("output '{t}' is missing")),
            }
        }
        None
    }
}
