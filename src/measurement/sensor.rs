//! The sensors poecal reads, simulates and plans for — one enum for the session file's
//! `[tracker] format`, the simulator's `tracker_format` and the cell file's `[target] kind`
//! — and the measurement kind each produces.
//!
//! | sensor | table | kind it calibrates with | kind the planner predicts |
//! |---|---|---|---|
//! | `tmac` | 6D poses | `pose` | `pose` |
//! | `smr3` | 6D poses (the nest's frame) | `pose` | `pose` |
//! | `smr1` (cell: `smr`) | points, one per pose | `point` | `point` |
//! | `markers` (cell: `marker`) | points, k per pose | `markers` | `point` (one marker) |

use super::kinds::{self, MeasurementKind, Shape};
use serde::{Deserialize, Serialize};

/// A tracker or camera system and its target on the tool.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sensor {
    /// 6D pose of a T-Mac probe: position + unit quaternion (w, x, y, z) per sample; the
    /// probe must face the tracker.
    Tmac,
    /// Three SMR reflector positions per sample, from a nest on the tool.
    Smr3,
    /// One SMR reflector per sample (position only); the beam must enter within its
    /// acceptance cone (±30° for a common 1.5" SMR). Cell files call it `smr`.
    #[serde(alias = "smr")]
    Smr1,
    /// Motion-capture markers: k positions per sample, a marker may be missing (empty
    /// cells); the marker body faces the cameras. Cell files call it `marker`.
    #[serde(alias = "marker")]
    Markers,
}

impl Sensor {
    pub const ALL: [Sensor; 4] = [Sensor::Tmac, Sensor::Smr3, Sensor::Smr1, Sensor::Markers];

    pub fn name(self) -> &'static str {
        match self {
            Sensor::Tmac => "tmac",
            Sensor::Smr3 => "smr3",
            Sensor::Smr1 => "smr1",
            Sensor::Markers => "markers",
        }
    }

    /// The measurement table its samples become: 6D poses or points.
    pub fn shape(self) -> Shape {
        self.kind().shape()
    }

    /// The measurement kind a session of this sensor calibrates with.
    pub fn kind(self) -> MeasurementKind {
        match self {
            Sensor::Tmac | Sensor::Smr3 => kinds::POSE,
            Sensor::Smr1 => kinds::POINT,
            Sensor::Markers => kinds::MARKERS,
        }
    }

    /// The kind the planner predicts with before anything is measured (a marker body is
    /// planned as one point: its layout is not known yet).
    pub fn planned_kind(self) -> MeasurementKind {
        match self.shape() {
            Shape::Poses => kinds::POSE,
            Shape::Points => kinds::POINT,
        }
    }
}

impl std::fmt::Display for Sensor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Deserialize)]
    struct T {
        s: Sensor,
    }

    #[test]
    fn session_and_cell_names_read_as_one_sensor() {
        for s in Sensor::ALL {
            let t: T = toml::from_str(&format!("s = \"{}\"", s.name())).unwrap();
            assert_eq!(t.s, s);
        }
        let smr: T = toml::from_str("s = \"smr\"").unwrap();
        let marker: T = toml::from_str("s = \"marker\"").unwrap();
        assert_eq!((smr.s, marker.s), (Sensor::Smr1, Sensor::Markers));
        assert_eq!(Sensor::Markers.kind().name(), "markers");
        assert_eq!(Sensor::Markers.planned_kind().name(), "point");
        assert!(Sensor::Smr3.kind().is_6d());
    }
}
