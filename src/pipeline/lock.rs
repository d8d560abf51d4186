//! The lock file `poecal.lock` of an output folder: per stage instance, its kind, the hash
//! of its definition, the params it read, the content hashes of its inputs and outputs and
//! the poecal version. TOML, written atomically.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

/// One stage instance's record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LockEntry {
    pub kind: String,
    pub definition: String,
    pub params: toml::Table,
    pub inputs: BTreeMap<String, String>,
    pub outputs: BTreeMap<String, String>,
    pub poecal_version: String,
}

/// The whole lock file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Lock {
    #[serde(default)]
    pub entries: BTreeMap<String, LockEntry>,
}

/// FNV-1a (64 bit) of bytes, as 16 hex digits. Not cryptographic: it detects changes.
pub fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

pub const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// Content hash of a file.
pub fn hash_file(path: &Path) -> std::io::Result<String> {
    let mut f = std::fs::File::open(path)?;
    let mut buf = vec![0u8; 1 << 20];
    let mut h = FNV_OFFSET;
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        h = fnv1a(&buf[..n], h);
    }
    Ok(format!("{h:016x}"))
}

impl Lock {
    pub fn load(path: &Path) -> Result<Lock, String> {
        match std::fs::read_to_string(path) {
            Ok(text) => {
                toml::from_str(&text).map_err(|e| format!("{}: {e} (delete it to rebuild)", path.display()))
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Lock::default()),
            Err(e) => Err(format!("{}: {e}", path.display())),
        }
    }

    pub fn save(&self, path: &Path) -> Result<(), String> {
        let text = format!(
            "# poecal lock file: what each stage instance read and wrote (do not edit)\n{}",
            toml::to_string(self).map_err(|e| e.to_string())?
        );
        crate::table::write_text_atomic(path, &text).map_err(|e| e.to_string())
    }

    /// Why the instance must run, or None when its lock entry still holds.
    pub fn stale_reason(
        &self,
        name: &str,
        definition: &str,
        inputs: &BTreeMap<String, String>,
        out: &Path,
    ) -> Option<String> {
        let Some(e) = self.entries.get(name) else {
            return Some("no lock entry (first run)".into());
        };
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
            match hash_file(&out.join(format!("{t}.parquet"))) {
                Ok(now) if &now == h => {}
                Ok(_) => return Some(format!("output '{t}' was modified")),
                Err(_) => return Some(format!("output '{t}' is missing")),
            }
        }
        None
    }
}
