//! Streaming the pipeline's tables to the Rerun viewer (feature `viewer`).
//!
//! The runner calls [`Viewer::on_table`] for every table after its stage completed (or was
//! skipped); one hook per table kind (`hooks.rs`, the figures in `figures.rs`) turns the
//! table into Rerun archetypes, and [`Viewer::finish`] sends the layout (`layout.rs`) chosen
//! from what was recorded. Nothing here is called from the math.
//!
//! Design: a view can only show data on the viewer's one active timeline, so the recording
//! has exactly two timelines and every temporal entity is on both of them — `time` (the
//! session clock, ns; the viewer opens on it, paused at its start) and `pose` (pose_id) —,
//! while whatever has no place in the session's time (GA generations, least-squares
//! iterations, parameter corrections, the candidate pool, the selected poses, verification
//! residuals, the tracker frame, the log) is static and drawn as bar charts with its own
//! x axis or as 3D points. So every view shows data on open and on either timeline.
//!
//! | entity | what | timelines |
//! |---|---|---|
//! | `joints/q_{i}` | encoder readings (rad), `send_columns`; the pose means on `pose` | time, pose |
//! | `cell/base` | base frame axes | static |
//! | `cell/tracker` | T_base_tracker from `register`, with axes | static |
//! | `cell/tracker/samples` | tracker samples, tracker frame (m), `send_columns` | time |
//! | `cell/tracker/measured` | the measured T-Mac position of each pose | time, pose |
//! | `cell/tracker/quarantined/<table>` | quarantined tracker outliers, red, labelled | time |
//! | `cell/robot/nominal` | nominal link frames as a line strip: the motion (2 Hz) and each pose | time, pose |
//! | `cell/robot/calibrated/<run>` | the same with the calibrated model, blue | time, pose |
//! | `cell/robot/gross_error` | gross position error as an arrow at the tool, 20× | time, pose |
//! | `cell/pool` | nominal tool positions of the candidate pool, grey | static |
//! | `cell/selected/<run>` | the selected poses, yellow | static |
//! | `cell/verification/<run>` | verification residuals at the measured poses, green → red | static |
//! | `errors/gross_err_pos_mm` | ‖l‖ position part per pose | time, pose |
//! | `errors/<run>/{calibration,verification}/{nominal,calibrated}_mm` | residual per pose | time, pose |
//! | `selection/<run>/{best,mean}` | search history, best and mean per generation (GA) or step (Fig. 6), bar charts | static |
//! | `calibration/<run>/{dP_mm,dR_rad}` | errors per iteration (Fig. 4), grouped bars | static |
//! | `calibration/<run>/{correction,two_sigma}` | δp per identified parameter (mm, mrad) and 2σ | static |
//! | `cell/sockets/{nominal,calibrated}` | a socket run's predicted ball centres, one colour per socket | static |
//! | `spread/{nominal,calibrated}` | every socket's ball centres about their mean, magnified, one socket per place | static |
//! | `log/…` | run summary, registration, selection and calibration per run, quarantine counts | static |
//!
//! `<run>` is the table name less its kind (`selection_history_ga_O2` → `ga_O2`; `main` for
//! the bare name). Runs written by a matrix family (marked by the pipeline's expansion, the
//! paper's Exp. 2) are recorded but left out of the layout.

mod figures;
mod hooks;
mod layout;
mod sdk;
mod sockets;

use sdk as rerun;

use crate::model::Model;
use crate::table;
use crate::table::codec::{self, Table, columns as t};
use polars::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Errors of recording.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    #[error("rerun: {0}")]
    Rerun(String),
    #[error("--rerun {0}: use save:PATH, spawn, connect[:URL] or off")]
    Sink(String),
    #[error("{0}")]
    Table(#[from] table::TableError),
}

fn rr(e: impl std::fmt::Display) -> ViewerError {
    ViewerError::Rerun(e.to_string())
}

/// Where the recording goes.
#[derive(Clone, Debug, PartialEq)]
pub enum Sink {
    Save(PathBuf),
    Spawn,
    Connect(Option<String>),
    Off,
}

impl std::str::FromStr for Sink {
    type Err = ViewerError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "spawn" => Ok(Sink::Spawn),
            "off" => Ok(Sink::Off),
            "connect" => Ok(Sink::Connect(None)),
            _ => {
                if let Some(p) = s.strip_prefix("save:") {
                    Ok(Sink::Save(PathBuf::from(p)))
                } else if let Some(u) = s.strip_prefix("connect:") {
                    Ok(Sink::Connect(Some(u.to_string())))
                } else {
                    Err(ViewerError::Sink(s.to_string()))
                }
            }
        }
    }
}

/// A live recording.
pub struct Viewer {
    rec: rerun::RecordingStream,
    /// What later hooks need from earlier tables (hooks run in dependency order).
    state: std::sync::Mutex<State>,
    /// (temporary file, final path) of a saved recording, renamed on [`Viewer::finish`].
    save: Option<(PathBuf, PathBuf)>,
    app: rerun::ApplicationId,
}

/// Per run (see the module docs): what the layout and the figures logged at the end need.
#[derive(Default, Debug)]
pub(crate) struct Run {
    /// GA history rows (generations + 1); 0 without a history.
    history_rows: usize,
    /// Index label of the selection ("G-Optimality (O2)").
    index_label: Option<String>,
    /// (iteration, ΔP m, ΔR rad) of the calibration.
    iterations: Vec<(i64, f64, f64)>,
    /// Mean calibrated position error on the verification poses (m).
    verification_mean_m: Option<f64>,
    has_parameters: bool,
    has_calibrated: bool,
    has_selection: bool,
    /// Written by a matrix family ([`crate::pipeline::Instance::family`]): recorded, left
    /// out of the layout.
    family: bool,
}

/// Positions remembered across tables, by pose_id (base frame) and tracker source row.
#[derive(Default)]
struct State {
    nominal_tool: BTreeMap<i64, [f32; 3]>,
    measured_tool: BTreeMap<i64, [f32; 3]>,
    tracker_rows: BTreeMap<i64, (i64, [f32; 3])>,
    /// Start of each pose's dwell (controller ns) and its mean joints.
    pose_time: BTreeMap<i64, i64>,
    pose_q: BTreeMap<i64, Vec<f64>>,
    /// The joint motion, decimated for the robot replay: (t_ns, q).
    motion: Vec<(i64, Vec<f64>)>,
    pool: Vec<i64>,
    runs: BTreeMap<String, Run>,
    /// Origin of the tracker frame in the base frame (m).
    tracker_origin: Option<[f32; 3]>,
    /// A socket run's configurations and calibration.
    sockets: sockets::SocketRun,
}

/// The 3D camera: looking at the middle of the base, the measured poses and the tracker,
/// from the front-right and above, far enough to see them all (z up).
fn eye(st: &State) -> Option<([f32; 3], [f32; 3])> {
    let n = st.measured_tool.len();
    if n == 0 {
        return None;
    }
    let mut tool = [0.0f32; 3];
    for p in st.measured_tool.values() {
        for i in 0..3 {
            tool[i] += p[i] / n as f32;
        }
    }
    let pts: Vec<[f32; 3]> = [Some([0.0; 3]), Some(tool), st.tracker_origin]
        .into_iter()
        .flatten()
        .collect();
    let c: Vec<f32> = (0..3)
        .map(|i| pts.iter().map(|p| p[i]).sum::<f32>() / pts.len() as f32)
        .collect();
    let r = pts
        .iter()
        .map(|p| ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt())
        .fold(0.5f32, f32::max);
    let d = [0.35f32, -0.85, 0.40];
    let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let at = [c[0], c[1], c[2]];
    Some((
        [
            at[0] + 2.6 * r * d[0] / norm,
            at[1] + 2.6 * r * d[1] / norm,
            at[2] + 2.6 * r * d[2] / norm,
        ],
        at,
    ))
}

/// The run key of table `name` of schema `schema`: the name less the schema and its `_`
/// (`selection_ga_O2` → `ga_O2`; `main` for the table named as its schema).
pub(crate) fn run_of(schema: &str, name: &str) -> String {
    match name.strip_prefix(schema) {
        Some("") => "main".into(),
        Some(rest) if rest.starts_with('_') => rest.trim_start_matches('_').to_string(),
        _ => name.to_string(),
    }
}

/// The magnification of a socket run's spread view: ball centres about their socket's mean
/// ×100 (a millimetre shows as 10 cm).
const MAGNIFY: f64 = 100.0;

fn f32s(p: [f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

impl Viewer {
    /// Opens a recording for `app` (None for `Sink::Off`). A live viewer gets the generic
    /// layout at once; every sink gets the layout fitted to the recorded runs on `finish`.
    pub fn new(sink: &Sink, app: &str) -> Result<Option<Viewer>, ViewerError> {
        let app_id = rerun::ApplicationId::try_from(app.to_string()).map_err(rr)?;
        let b = rerun::RecordingStreamBuilder::new(app_id.clone());
        let (rec, save) = match sink {
            Sink::Off => return Ok(None),
            Sink::Save(p) => {
                let (tmp, path) = temporary_for(p)?;
                (b.save(&tmp).map_err(rr)?, Some((tmp, path)))
            }
            Sink::Spawn => (b.spawn().map_err(rr)?, None),
            Sink::Connect(None) => (b.connect_grpc().map_err(rr)?, None),
            Sink::Connect(Some(url)) => (b.connect_grpc_opts(url.clone()).map_err(rr)?, None),
        };
        // Only our two timelines: no `log_time` on which half the data would be missing.
        rec.set_log_time_enabled(false);
        rec.set_log_tick_enabled(false);
        if save.is_none() {
            layout::send(&rec, &app_id, &BTreeMap::new(), None, false)?;
        }
        Ok(Some(Viewer {
            rec,
            state: Default::default(),
            save,
            app: app_id,
        }))
    }

    /// A line of the run log (`log/run`).
    pub fn log_text(&self, text: &str) -> Result<(), ViewerError> {
        self.note("log/run", text)
    }

    /// A static line of the log under its own entity (a static entity holds one value).
    fn note(&self, path: &str, text: &str) -> Result<(), ViewerError> {
        self.rec
            .log_static(path, &rerun::TextLog::new(text.to_string()))
            .map_err(rr)
    }

    /// Logs the figures that need every run (grouped bars), sends the layout, flushes and,
    /// for a saved recording, moves it into place.
    pub fn finish(self) -> Result<(), ViewerError> {
        {
            let st = self.state.lock().map_err(rr)?;
            self.iteration_bars(&st.runs)?;
            let sockets = st.sockets.is_socket_run();
            let eye = if sockets { None } else { eye(&st) };
            layout::send(&self.rec, &self.app, &st.runs, eye, sockets)?;
        }
        self.rec.flush_blocking().map_err(rr)?;
        let save = self.save;
        drop(self.rec);
        if let Some((tmp, path)) = save {
            std::fs::rename(&tmp, &path).map_err(rr)?;
        }
        Ok(())
    }

    /// The hook of one table, chosen by its schema (and, for measured poses, the role of the
    /// port that wrote it: the candidate pool is drawn apart); `name` is the table, `family`
    /// the matrix family of the stage instance that wrote it.
    pub fn on_table(
        &self,
        schema: &str,
        role: &str,
        name: &str,
        family: Option<&str>,
        df: &DataFrame,
        model: &Model,
    ) -> Result<(), ViewerError> {
        let run = run_of(schema, name);
        if family.is_some() {
            Self::run_mut(&mut *self.state.lock().map_err(rr)?, &run).family = true;
        }
        let (p, n) = (Path::new(name), model.n_joints());
        match schema {
            "joints" => self.joints(&t::Joints::decode(df, n, p)?, model),
            "tracker" => self.tracker(&t::Tracker::decode(df, n, p)?),
            "quarantine" => self.quarantine(name, &t::Quarantine::decode(df, n, p)?),
            "poses" => self.poses(&t::Poses::decode(df, n, p)?, model),
            "fk_poses" => {
                let f = t::FkPoses::decode(df, n, p)?;
                self.remember(&f.pose_id, [&f.x_m, &f.y_m, &f.z_m], true)
            }
            "measured_poses" => {
                let m = t::MeasuredPoses::decode(df, n, p)?;
                let xyz = [&m.x_m, &m.y_m, &m.z_m];
                if role == "pool" {
                    // The candidate pool is drawn apart.
                    self.pool(&m.pose_id, xyz)
                } else {
                    self.remember(&m.pose_id, xyz, false)
                }
            }
            "registration" => self.registration(&<codec::Registration as Table>::decode(df, n, p)?),
            "gross_errors" => self.gross_errors(&t::GrossErrors::decode(df, n, p)?),
            "selection_history" => self.history(&run, &t::SelectionHistory::decode(df, n, p)?),
            "selection" => self.selection(&run, &t::Selection::decode(df, n, p)?),
            "calibration_iterations" => {
                // How the solver ended: the status of the last row, when the codec reads it.
                let status = codec::decode_iterations(df, p)
                    .ok()
                    .and_then(|r| r.last().and_then(|x| x.status));
                self.iterations(&run, &t::CalibrationIterations::decode(df, n, p)?, status)
            }
            "calibrated_frames" => {
                let c = t::CalibratedFrames::decode(df, n, p)?;
                self.socket_model(&c, model)?;
                self.calibrated(&run, &c, model)
            }
            "socket_configs" if role == "configs" => {
                self.socket_configs(&t::SocketConfigs::decode(df, n, p)?, model)
            }
            "socket_mounts" => self.socket_mounts(&t::SocketMounts::decode(df, n, p)?),
            "joint_compliance" => self.socket_compliance(&t::JointCompliance::decode(df, n, p)?),
            "socket_verification" => self.socket_verification(&t::SocketVerification::decode(df, n, p)?),
            "parameters" => self.parameters(&run, &t::Parameters::decode(df, n, p)?),
            "verification" => self.verification(&run, &t::Verification::decode(df, n, p)?),
            "plan_candidates" => self.plan_candidates(&t::PlanCandidates::decode(df, n, p)?),
            "plan" => self.plan(&t::Plan::decode(df, n, p)?, model),
            _ => Ok(()),
        }
    }
}

/// The temporary file a saved recording is written to (renamed on finish); sweeps the
/// partial recordings a killed run left (they are never renamed into place).
fn temporary_for(p: &Path) -> Result<(PathBuf, PathBuf), ViewerError> {
    let dir = p
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(rr)?;
    let name = p
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            if e.file_name()
                .to_string_lossy()
                .starts_with(&format!(".{name}.writing-"))
            {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    let tmp = p.with_file_name(format!(".{name}.writing-{}", std::process::id()));
    Ok((tmp, p.to_path_buf()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sinks_parse() {
        assert_eq!("off".parse::<Sink>().unwrap(), Sink::Off);
        assert_eq!(
            "save:a/b.rrd".parse::<Sink>().unwrap(),
            Sink::Save("a/b.rrd".into())
        );
        assert_eq!(
            "connect:rerun+http://127.0.0.1:9876/proxy"
                .parse::<Sink>()
                .unwrap(),
            Sink::Connect(Some("rerun+http://127.0.0.1:9876/proxy".into()))
        );
        assert!("tcp".parse::<Sink>().is_err());
    }

    #[test]
    fn runs_of_tables() {
        assert_eq!(run_of("selection_history", "selection_history"), "main");
        assert_eq!(run_of("selection_history", "selection_history_ga_O2"), "ga_O2");
        assert_eq!(run_of("verification", "verification_size50_3"), "size50_3");
        assert_eq!(run_of("verification", "holdout"), "holdout");
    }
}
