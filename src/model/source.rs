//! Provenance of an imported model: the `[source]` table of a model file (format in
//! `schemas/model.toml`). It names the URDF (path, SHA-256 of its bytes, base and tip links,
//! the tool offset) or the DH table the model was built from, and for every local frame the
//! URDF joints folded into it, so that `poecal model to-urdf` can write calibrated frames
//! back into the original file.

use serde::{Deserialize, Serialize};

/// What a model was imported from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SourceKind {
    Urdf,
    Dh,
}

/// The `[source]` table of a model file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSource {
    pub kind: SourceKind,
    /// Path of the source file, relative to the model file's folder when both were given
    /// relative (as written by `poecal model from-urdf` / `from-dh`).
    pub path: String,
    /// SHA-256 of the source file's bytes (hex).
    pub sha256: String,
    /// URDF: the chain's base link.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_link: Option<String>,
    /// URDF: the chain's tip link.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip_link: Option<String>,
    /// DH: "standard" or "modified".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub convention: Option<String>,
    /// Tool offset after the tip (m, rad): x y z roll pitch yaw, R = Rz(yaw) Ry(pitch) Rx(roll).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tool_xyz_rpy: Option<[f64; 6]>,
    /// One entry per model frame T_{i-1,i}(0), i = 1..n+1 (URDF sources).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub frame: Vec<FrameSource>,
}

/// The URDF joints folded into one local frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameSource {
    /// Name of the model frame (as in `[[frame]]`).
    pub frame: String,
    /// URDF joints whose origins make up this frame, base side first: fixed joints, then the
    /// moving joint i (none for the tool frame, whose entries are the fixed joints after the
    /// last moving joint).
    pub urdf_joints: Vec<String>,
    /// The URDF link at the end of the frame: the child link of its last joint (for the tool
    /// frame without fixed joints, the child link of the last moving joint).
    pub link: String,
}

impl ModelSource {
    /// Checks the table against the model's frame names.
    pub fn validate(&self, frame_names: &[String]) -> Result<(), String> {
        if self.sha256.len() != 64 || !self.sha256.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(format!(
                "[source] sha256 = \"{}\" is not 64 hex digits",
                self.sha256
            ));
        }
        if self.kind == SourceKind::Urdf {
            if self.base_link.is_none() || self.tip_link.is_none() {
                return Err("[source] kind = \"urdf\" needs base_link and tip_link".into());
            }
            if self.frame.len() != frame_names.len() {
                return Err(format!(
                    "[source] has {} [[source.frame]] entries, the model has {} frames",
                    self.frame.len(),
                    frame_names.len()
                ));
            }
            for (f, name) in self.frame.iter().zip(frame_names) {
                if &f.frame != name {
                    return Err(format!(
                        "[[source.frame]] '{}' does not match the model frame '{name}' at the same position",
                        f.frame
                    ));
                }
            }
        }
        if let Some(t) = self.tool_xyz_rpy
            && !t.iter().all(|x| x.is_finite())
        {
            return Err("[source] tool_xyz_rpy must be finite".into());
        }
        Ok(())
    }
}
