//! The session file (`session.toml`) and the log configurations it holds: which files,
//! which columns, which units.

use super::IngestError;
pub use super::bag::rows::Stamp;
use super::units::{AngleUnit, LengthUnit, QuatOrder, TimeUnit};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Tracker export format: the one sensor enum ([`crate::measurement::Sensor`]).
pub use crate::measurement::Sensor;

fn default_time_unit() -> TimeUnit {
    TimeUnit::Ns
}

/// The controller joint log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLogConfig {
    /// File (CSV or Parquet), or a ROS 2 bag (an `.mcap` file or a rosbag2 folder) with
    /// `topic` set; relative to the session folder.
    pub path: String,
    /// CSV / Parquet: the time column (a bag: not used, see `stamp`).
    #[serde(default)]
    pub time_column: String,
    #[serde(default = "default_time_unit")]
    pub time_unit: TimeUnit,
    /// One column per joint, in chain order; for a bag, the `JointState.name` entry of each
    /// of the model's joints, in chain order (other names in the messages are ignored).
    #[serde(alias = "joint_names")]
    pub columns: Vec<String>,
    pub angle_unit: AngleUnit,
    /// A bag: the `sensor_msgs/msg/JointState` topic.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub topic: Option<String>,
    /// A bag: the message type the topic must have (default: `sensor_msgs/msg/JointState`).
    #[serde(default, rename = "type", skip_serializing_if = "Option::is_none")]
    pub msg_type: Option<String>,
    /// A bag: which time is the sample's (`header` stamp or the bag's `log` time).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stamp: Option<Stamp>,
    /// Whether a row whose joint values repeat the previous row's exactly (every joint, bit
    /// for bit) is the same reading published again — a `joint_state_broadcaster` running
    /// faster than the encoder feed it republishes — and is dropped: the reading counts once,
    /// at the time of its first row. Off by default: an arm standing still with a noiseless
    /// encoder repeats its counts too, and those are readings of their own.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub drop_repeats: bool,
}

/// The laser-tracker log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackerLogConfig {
    /// File (CSV or Parquet), or a ROS 2 bag with `topic` set; relative to the session folder.
    pub path: String,
    pub format: Sensor,
    /// CSV / Parquet: the time column (a bag: not used, see `stamp`).
    #[serde(default)]
    pub time_column: String,
    #[serde(default = "default_time_unit")]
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
    /// markers: one group of x, y, z columns per marker (marker 1, 2, …); a marker whose three
    /// cells are empty was not seen in that sample.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub markers: Vec<Vec<String>>,
    /// Status column and the values that mean "valid" (empty: no status column).
    #[serde(default)]
    pub status_column: Option<String>,
    #[serde(default)]
    pub ok_status: Vec<i64>,
    /// smr3: largest allowed change of an inter-point distance from its median (m).
    #[serde(default = "default_nest_tol")]
    pub nest_tolerance_m: f64,
    /// A bag: the tracker's topic (`geometry_msgs/msg/PoseStamped`, `TransformStamped` or
    /// `tf2_msgs/msg/TFMessage` for format tmac; `geometry_msgs/msg/PointStamped` for smr1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub topic: Option<String>,
    /// A bag: the message type the topic must have (default: any of those of the format).
    #[serde(default, rename = "type", skip_serializing_if = "Option::is_none")]
    pub msg_type: Option<String>,
    /// A bag: the `header.frame_id` the samples must have (TF: the parent frame).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame_id: Option<String>,
    /// A bag: the `child_frame_id` of the transform (TF, TransformStamped).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub child_frame_id: Option<String>,
    /// A bag: which time is the sample's (`header` stamp or the bag's `log` time).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stamp: Option<Stamp>,
}

impl JointLogConfig {
    /// The `source` of its quarantine rows: the file, or `bag:topic`.
    pub fn source_name(&self) -> String {
        match &self.topic {
            Some(t) => format!("{}:{t}", self.path),
            None => self.path.clone(),
        }
    }
}

impl TrackerLogConfig {
    /// The `source` of its quarantine rows: the file, or `bag:topic`.
    pub fn source_name(&self) -> String {
        match &self.topic {
            Some(t) => format!("{}:{t}", self.path),
            None => self.path.clone(),
        }
    }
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
    /// The raw controller log (with `tracker`), or none for a measurement-table session.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joints: Option<JointLogConfig>,
    /// The raw tracker log (with `joints`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracker: Option<TrackerLogConfig>,
    /// A table of already-extracted measurements, instead of the raw logs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measurements: Option<super::table_session::MeasurementTable>,
    /// A ball-in-socket recording (no tracker): per-socket files or one table.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sockets: Option<SocketsConfig>,
    /// The cell file (tracker placement, floor, keep-out boxes), relative to the session
    /// folder: what the planner plans with. A planning session has a cell and nothing else.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cell: Option<String>,
    /// Parameters of the poses stage (defaults when absent).
    #[serde(default)]
    pub poses: super::poses::PosesParams,
}

/// What a session provides.
#[derive(Clone, Copy, Debug)]
pub enum SessionSource<'a> {
    /// Raw controller and tracker logs (stages ingest and poses extract the dwells).
    Logs {
        joints: &'a JointLogConfig,
        tracker: &'a TrackerLogConfig,
    },
    /// A table of measurements, one row per pose.
    Table(&'a super::table_session::MeasurementTable),
    /// A ball-in-socket recording: joint angles per fixture and socket, no tracker.
    Sockets(&'a SocketsConfig),
    /// Nothing recorded yet: a cell to plan a session in.
    Plan(&'a str),
}

impl SessionFile {
    /// Reads and parses a session file.
    pub fn load(path: &Path) -> Result<SessionFile, IngestError> {
        let p = path.display().to_string();
        let text = crate::textfile::read_text(path, "session file").map_err(|e| IngestError::Io {
            path: p.clone(),
            message: e.to_string(),
        })?;
        let sf: SessionFile = toml::from_str(&text).map_err(|e| IngestError::Io {
            path: p.clone(),
            message: format!("invalid session file: {e}"),
        })?;
        sf.source()
            .map_err(|message| IngestError::Io { path: p, message })?;
        sf.check(path)?;
        Ok(sf)
    }

    /// The session's source: raw logs (`[joints]` and `[tracker]`) or a measurement table
    /// (`[measurements]`); exactly one of the two.
    pub fn source(&self) -> Result<SessionSource<'_>, String> {
        if let Some(s) = &self.sockets {
            if self.joints.is_some() || self.tracker.is_some() || self.measurements.is_some() {
                return Err("a session gives raw logs ([joints] and [tracker]), a [measurements] table or a [sockets] recording, one of them".into());
            }
            return s.check().map(|_| SessionSource::Sockets(s));
        }
        match (&self.joints, &self.tracker, &self.measurements) {
            (Some(joints), Some(tracker), None) => Ok(SessionSource::Logs { joints, tracker }),
            (None, None, Some(t)) => t.check().map(|_| SessionSource::Table(t)),
            (_, _, Some(_)) => Err(
                "a session gives either raw logs ([joints] and [tracker]) or a [measurements] table, not both".into(),
            ),
            (None, None, None) if self.cell.is_some() => Ok(SessionSource::Plan(self.cell.as_deref().unwrap_or(""))),
            _ => Err(
                "the session names no input: give [joints] and [tracker] (raw logs), [measurements] (a table of poses), [sockets] (a ball-in-socket recording) or cell = \"cell.toml\" (a cell to plan in)"
                    .into(),
            ),
        }
    }

    /// Checks the session against its model (one joint column per joint); the error names
    /// the session file (`path`) and the model file (`model_path`).
    pub fn check_model(
        &self,
        model: &crate::model::Model,
        model_path: &Path,
        path: &Path,
    ) -> Result<(), IngestError> {
        let r = match self.source() {
            Ok(SessionSource::Logs { joints, .. }) if joints.columns.len() != model.n_joints() => {
                Err(format!(
                    "[joints] columns lists {} joints but the model {} ({}) has {}; list one column per joint, in chain order",
                    joints.columns.len(),
                    model.name,
                    model_path.display(),
                    model.n_joints()
                ))
            }
            Ok(SessionSource::Table(t)) => t.check_model(model),
            Ok(_) => Ok(()),
            Err(e) => Err(e),
        };
        r.map_err(|message| IngestError::Io {
            path: path.display().to_string(),
            message,
        })
    }

    /// The files the session reads (relative to its folder `dir`), for content hashes; a
    /// rosbag2 folder stands for its metadata.yaml and split files, and a bag both sections
    /// read is listed once.
    pub fn input_files(&self, dir: &Path) -> Vec<String> {
        let mut files = match self.source() {
            Ok(SessionSource::Logs { joints, tracker }) => {
                let mut f = super::bag::input_files(dir, &joints.path);
                for t in super::bag::input_files(dir, &tracker.path) {
                    if !f.contains(&t) {
                        f.push(t);
                    }
                }
                f
            }
            Ok(SessionSource::Table(t)) => vec![t.path.clone()],
            Ok(SessionSource::Sockets(s)) => s.input_files(dir),
            Ok(SessionSource::Plan(_)) | Err(_) => Vec::new(),
        };
        files.extend(self.cell.clone());
        files
    }

    /// The file quarantined tracker samples are attributed to (the tracker log or the table).
    pub fn measurement_file(&self) -> &str {
        match self.source() {
            Ok(SessionSource::Logs { tracker, .. }) => &tracker.path,
            Ok(SessionSource::Table(t)) => &t.path,
            Ok(SessionSource::Sockets(s)) => s.files.as_deref().or(s.table.as_deref()).unwrap_or(""),
            Ok(SessionSource::Plan(_)) | Err(_) => "",
        }
    }
}

/// The `[sockets]` section of a session file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SocketsConfig {
    /// Shape 1: a pattern of per-socket files under the session folder, with `{fixture}`
    /// and `{socket}` in it (e.g. `"{fixture}/{socket}.csv"`, `"rec/{fixture}/hole_{socket}.csv"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub files: Option<String>,
    /// Whether the per-socket files have a header row (shape 1; default false).
    #[serde(default)]
    pub header: bool,
    /// Shape 2: one table (CSV or Parquet, with a header).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table: Option<String>,
    /// Shape 3: a raw joint log of the whole session (CSV, Parquet or a ROS 2 bag).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log: Option<JointLogConfig>,
    /// Shape 3: the event table of the log (t_start_s, t_end_s, fixture, socket[, mount]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub events: Option<String>,
    /// The joint columns in chain order: needed for a table, and for files with a header;
    /// header-less files have one column per joint, in chain order.
    #[serde(default)]
    pub joints: Vec<String>,
    #[serde(default = "rad")]
    pub angle_unit: AngleUnit,
    #[serde(default = "fixture_col")]
    pub fixture_column: String,
    #[serde(default = "socket_col")]
    pub socket_column: String,
    /// A table's mount column (None: one mount, unless `mounts` says otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mount_column: Option<String>,
    /// The known distance between neighbouring sockets (in name order) of every fixture (mm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distance_mm: Option<f64>,
    /// Per fixture, overriding `distance_mm`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub distances_mm: BTreeMap<String, f64>,
    /// 1σ of the known distances (mm).
    #[serde(default = "sigma_mm")]
    pub distance_sigma_mm: f64,
    /// Mount of a fixture or fixture/socket (default mount: "1").
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub mounts: BTreeMap<String, String>,
    /// Fixtures held out for verification (None: the last one, when there are two or more).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub holdout: Option<Vec<String>>,
}

fn rad() -> AngleUnit {
    AngleUnit::Rad
}
fn fixture_col() -> String {
    "fixture".into()
}
fn socket_col() -> String {
    "socket".into()
}
fn sigma_mm() -> f64 {
    0.05
}

impl SocketsConfig {
    /// Checks what can be checked without the files.
    pub fn check(&self) -> Result<(), String> {
        let shapes = [self.files.is_some(), self.table.is_some(), self.log.is_some()];
        match (shapes.iter().filter(|x| **x).count(), &self.log, &self.events) {
            (n, _, _) if n > 1 => {
                return Err("[sockets] gives one recording: files (one CSV per socket), table, or log with events, not two of them".into());
            }
            (0, _, _) => {
                return Err("[sockets] names no recording: give files = \"{fixture}/{socket}.csv\" (one CSV per socket), table = \"configs.csv\" or log = { … } with events = \"events.csv\"".into());
            }
            (_, Some(_), None) => {
                return Err("[sockets] log needs events = \"events.csv\": the time spans (t_start_s, t_end_s) with the fixture and socket the ball was in".into());
            }
            _ => {}
        }
        match (&self.files, &self.table) {
            (Some(p), None) if !(p.contains("{fixture}") && p.contains("{socket}")) => {
                return Err(format!(
                    "[sockets] files = \"{p}\" needs both {{fixture}} and {{socket}} in it (e.g. \"{{fixture}}/{{socket}}.csv\")"
                ));
            }
            (None, Some(_)) if self.joints.is_empty() => {
                return Err("[sockets] table needs joints = [...]: its joint columns, in chain order".into());
            }
            _ => {}
        }
        if self.distance_mm.is_none() && self.distances_mm.is_empty() {
            return Err("[sockets] needs the fixture's known distance between its sockets: distance_mm = 50.0 (or distances_mm = { front = 50.0, … }); without it socket data cannot fix the scale".into());
        }
        let bad = |x: f64| !(x.is_finite() && x > 0.0);
        if self.distance_mm.is_some_and(bad)
            || self.distances_mm.values().any(|&x| bad(x))
            || bad(self.distance_sigma_mm)
        {
            return Err("[sockets] distance_mm, distances_mm and distance_sigma_mm must be positive".into());
        }
        Ok(())
    }

    /// The files the recording reads (relative to the session folder), sorted.
    pub fn input_files(&self, dir: &Path) -> Vec<String> {
        match (&self.files, &self.table) {
            (Some(p), _) => super::pattern::matching_files(dir, p)
                .into_iter()
                .map(|m| m.rel)
                .collect(),
            (_, Some(t)) => vec![t.clone()],
            _ => {
                let mut f = self
                    .log
                    .as_ref()
                    .map(|l| super::bag::input_files(dir, &l.path))
                    .unwrap_or_default();
                f.extend(self.events.clone());
                f
            }
        }
    }

    pub(super) fn mount_of(&self, fixture: &str, socket: &str) -> Option<String> {
        self.mounts
            .get(&format!("{fixture}/{socket}"))
            .or_else(|| self.mounts.get(fixture))
            .cloned()
    }
}
