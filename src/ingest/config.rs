//! The session file (`session.toml`) and the log configurations it holds: which files,
//! which columns, which units.

use super::IngestError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Time unit of a log's timestamp column.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TimeUnit {
    Ns,
    Us,
    Ms,
    S,
}

impl TimeUnit {
    pub fn to_ns(self, v: f64) -> f64 {
        match self {
            TimeUnit::Ns => v,
            TimeUnit::Us => v * 1e3,
            TimeUnit::Ms => v * 1e6,
            TimeUnit::S => v * 1e9,
        }
    }
}

/// Angle unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AngleUnit {
    Deg,
    Rad,
}

/// Length unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    Mm,
    M,
}

impl LengthUnit {
    pub fn to_m(self, v: f64) -> f64 {
        match self {
            LengthUnit::Mm => v * 1e-3,
            LengthUnit::M => v,
        }
    }
}

/// Quaternion component order in the tracker export.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum QuatOrder {
    Wxyz,
    Xyzw,
}

/// Tracker export format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrackerKind {
    /// Position + quaternion of a T-Mac probe.
    Tmac,
    /// Three SMR reflector positions per sample (a nest on the tool).
    Smr3,
    /// One SMR reflector position per sample (position only).
    Smr1,
}

/// The controller joint log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLogConfig {
    /// File (CSV or Parquet), relative to the session folder.
    pub path: String,
    pub time_column: String,
    pub time_unit: TimeUnit,
    /// One column per joint, in chain order.
    pub columns: Vec<String>,
    pub angle_unit: AngleUnit,
}

/// The laser-tracker log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackerLogConfig {
    pub path: String,
    pub format: TrackerKind,
    pub time_column: String,
    pub time_unit: TimeUnit,
    pub length_unit: LengthUnit,
    /// tmac / smr1: the x, y, z columns.
    #[serde(default)]
    pub position: Vec<String>,
    /// tmac: the four quaternion columns, in `quaternion_order`.
    #[serde(default)]
    pub quaternion: Vec<String>,
    #[serde(default = "default_quat_order")]
    pub quaternion_order: QuatOrder,
    /// smr3: three groups of x, y, z columns (P1, P2, P3).
    #[serde(default)]
    pub points: Vec<Vec<String>>,
    /// Status column and the values that mean "valid" (empty: no status column).
    #[serde(default)]
    pub status_column: Option<String>,
    #[serde(default)]
    pub ok_status: Vec<i64>,
    /// smr3: largest allowed change of an inter-point distance from its median (m).
    #[serde(default = "default_nest_tol")]
    pub nest_tolerance_m: f64,
}

fn default_quat_order() -> QuatOrder {
    QuatOrder::Wxyz
}

fn default_nest_tol() -> f64 {
    5e-4
}

/// A session's `session.toml`: who recorded what, and how to read its logs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionFile {
    /// Robot identifier, e.g. "pa10-01".
    pub robot: String,
    /// Nominal model file, relative to the session folder.
    pub model: String,
    /// Recording date (YYYY-MM-DD).
    pub recorded_at: String,
    pub joints: JointLogConfig,
    pub tracker: TrackerLogConfig,
    /// Parameters of the poses stage (defaults when absent).
    #[serde(default)]
    pub poses: super::poses::PosesParams,
}

impl SessionFile {
    /// Reads and parses a session file.
    pub fn load(path: &Path) -> Result<SessionFile, IngestError> {
        let p = path.display().to_string();
        let text = crate::textfile::read_text(path, "session file").map_err(|e| IngestError::Io {
            path: p.clone(),
            message: e.to_string(),
        })?;
        let s: SessionFile = toml::from_str(&text).map_err(|e| IngestError::Io {
            path: p,
            message: format!("invalid session file: {e}"),
        })?;
        s.check(path)?;
        Ok(s)
    }
}
