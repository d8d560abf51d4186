//! The units and orders a session file names for its logs' columns (time, angle, length,
//! quaternion order): what the log readers and the table session convert from.

use serde::{Deserialize, Serialize};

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
