//! Streaming the pipeline's tables to the Rerun viewer (feature `viewer`).
//!
//! The runner calls [`Viewer::on_table`] for every table after its stage completed (or was
//! skipped); one hook per table kind turns the table into Rerun archetypes. Nothing here is
//! called from the math. Entity paths and timelines:
//!
//! | entity | what | timeline |
//! |---|---|---|
//! | `raw/joints/q_{i}` | encoder readings (rad), `send_columns` | `time` (controller ns) |
//! | `cell/tracker/samples` | tracker samples, tracker frame (m), `send_columns` | `time` (tracker ns) |
//! | `cell/tracker` | T_base_tracker from `register` | static |
//! | `cell/robot/nominal` | nominal link frames of each pose as a line strip | `pose` |
//! | `cell/tracker/measured` | the measured T-Mac position of each pose | `pose` |
//! | `cell/robot/selected/<table>` | nominal tool positions of the selected poses (yellow) | static |
//! | `cell/robot/gross_error` | gross position error as an arrow at the tool, 20× | `pose` |
//! | `cell/verification/<table>` | verification residuals, green → red by size | static |
//! | `cell/tracker/quarantined/<table>` | quarantined tracker outliers, red, labelled | `time` |
//! | `gross_error/err_pos_mm` | ‖l‖ position part per pose | `pose` |
//! | `selection/<table>/{best,mean,worst}` | GA fitness (Fig. 6), `send_columns` | `generation` |
//! | `calibration/<table>/{dP_mm,dR_rad}` | per-iteration errors (Fig. 4) | `iteration` |
//! | `calibration/<table>/corrections` | δp per identified parameter, bar chart | static |
//! | `verification/<table>/calibrated_err_pos_mm` | per pose, coloured residual points | `pose` |
//! | `log/run` | quarantine counts and the run summary | static |

use crate::model::Model;
use crate::table;
use polars::prelude::*;
use rerun::blueprint::{Blueprint, Horizontal, Spatial3DView, TextLogView, TimeSeriesView, Vertical};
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
}

/// Positions remembered across tables, by pose_id (base frame) and tracker source row.
#[derive(Default)]
struct State {
    nominal_tool: std::collections::BTreeMap<i64, [f32; 3]>,
    measured_tool: std::collections::BTreeMap<i64, [f32; 3]>,
    tracker_rows: std::collections::BTreeMap<i64, (i64, [f32; 3])>,
}

fn blueprint() -> Blueprint {
    Blueprint::new(Horizontal::new([
        Spatial3DView::new("cell").with_origin("cell").into(),
        Vertical::new([
            TimeSeriesView::new("selection fitness (Fig. 6)")
                .with_origin("selection")
                .into(),
            TimeSeriesView::new("calibration ΔP, ΔR (Fig. 4)")
                .with_origin("calibration")
                .into(),
            TimeSeriesView::new("raw joints").with_origin("raw").into(),
            TextLogView::new("run log").with_origin("log").into(),
        ])
        .into(),
    ]))
}

fn f32s(p: [f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

fn col(df: &DataFrame, name: &str) -> Result<Vec<f64>, ViewerError> {
    Ok(table::f64_column(df, name, Path::new(name))?)
}

fn icol(df: &DataFrame, name: &str) -> Result<Vec<i64>, ViewerError> {
    Ok(table::i64_column(df, name, Path::new(name))?)
}

impl Viewer {
    /// Opens a recording for `app` (None for `Sink::Off`), with the default layout.
    pub fn new(sink: &Sink, app: &str) -> Result<Option<Viewer>, ViewerError> {
        let app_id = rerun::ApplicationId::try_from(app.to_string()).map_err(rr)?;
        let b = rerun::RecordingStreamBuilder::new(app_id).with_blueprint(blueprint());
        let (rec, save) = match sink {
            Sink::Off => return Ok(None),
            Sink::Save(p) => {
                if let Some(d) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(d).map_err(rr)?;
                }
                let name = p
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                // A killed run may have left a partial recording: it is never renamed into place.
                let dir = p
                    .parent()
                    .filter(|d| !d.as_os_str().is_empty())
                    .unwrap_or(Path::new("."));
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
                (b.save(&tmp).map_err(rr)?, Some((tmp, p.clone())))
            }
            Sink::Spawn => (b.spawn().map_err(rr)?, None),
            Sink::Connect(None) => (b.connect_grpc().map_err(rr)?, None),
            Sink::Connect(Some(url)) => (b.connect_grpc_opts(url.clone()).map_err(rr)?, None),
        };
        Ok(Some(Viewer {
            rec,
            state: Default::default(),
            save,
        }))
    }

    /// A line of the run log.
    pub fn log_text(&self, text: &str) -> Result<(), ViewerError> {
        self.rec
            .log_static("log/run", &rerun::TextLog::new(text.to_string()))
            .map_err(rr)
    }

    /// Flushes and, for a saved recording, moves it into place.
    pub fn finish(self) -> Result<(), ViewerError> {
        self.rec.flush_blocking().map_err(rr)?;
        let save = self.save;
        drop(self.rec);
        if let Some((tmp, path)) = save {
            std::fs::rename(&tmp, &path).map_err(rr)?;
        }
        Ok(())
    }

    /// The hook of one table, chosen by its schema; `name` is the table.
    pub fn on_table(
        &self,
        schema: &str,
        name: &str,
        df: &DataFrame,
        model: &Model,
    ) -> Result<(), ViewerError> {
        match schema {
            "joints" => self.joints(df, model),
            "tracker" => self.tracker(df),
            "quarantine" => self.quarantine(name, df),
            "poses" => self.poses(df, model),
            "fk_poses" => self.remember(df, true),
            "measured_poses" => self.remember(df, false),
            "registration" => self.registration(df),
            "gross_errors" => self.gross_errors(df),
            "selection_history" => self.history(name, df),
            "selection" => self.selection(name, df),
            "calibration_iterations" => self.iterations(name, df),
            "parameters" => self.parameters(name, df),
            "verification" => self.verification(name, df),
            _ => Ok(()),
        }
    }

    fn joints(&self, df: &DataFrame, model: &Model) -> Result<(), ViewerError> {
        let t = icol(df, "t_ns")?;
        for i in 1..=model.n_joints() {
            let q = col(df, &format!("q_{i}"))?;
            let times = rerun::TimeColumn::new_duration_nanos("time", t.iter().copied());
            let cols = rerun::Scalars::new(q).columns_of_unit_batches().map_err(rr)?;
            self.rec
                .send_columns(format!("raw/joints/q_{i}"), [times], cols)
                .map_err(rr)?;
        }
        Ok(())
    }

    fn tracker(&self, df: &DataFrame) -> Result<(), ViewerError> {
        let t = icol(df, "t_ns")?;
        let valid: Vec<bool> = df
            .column("valid")
            .map_err(rr)?
            .bool()
            .map_err(rr)?
            .iter()
            .map(|v| v.unwrap_or(false))
            .collect();
        let get = |c: &str| -> Result<Vec<Option<f64>>, ViewerError> {
            Ok(df.column(c).map_err(rr)?.f64().map_err(rr)?.iter().collect())
        };
        let (x, y, z) = (get("x_m")?, get("y_m")?, get("z_m")?);
        let rows = icol(df, "source_row")?;
        let (mut times, mut pts) = (Vec::new(), Vec::new());
        let mut st = self.state.lock().map_err(rr)?;
        for k in 0..t.len() {
            if let (true, Some(a), Some(b), Some(c)) = (valid[k], x[k], y[k], z[k]) {
                times.push(t[k]);
                pts.push([a as f32, b as f32, c as f32]);
                st.tracker_rows
                    .insert(rows[k], (t[k], [a as f32, b as f32, c as f32]));
            }
        }
        drop(st);
        let tc = rerun::TimeColumn::new_duration_nanos("time", times);
        let cols = rerun::Points3D::new(pts).columns_of_unit_batches().map_err(rr)?;
        self.rec
            .send_columns("cell/tracker/samples", [tc], cols)
            .map_err(rr)
    }

    fn quarantine(&self, name: &str, df: &DataFrame) -> Result<(), ViewerError> {
        let reasons = df.column("reason").map_err(rr)?.str().map_err(rr)?.clone();
        let mut counts: std::collections::BTreeMap<String, usize> = Default::default();
        for r in reasons.iter().flatten() {
            *counts.entry(r.to_string()).or_default() += 1;
        }
        let text = if counts.is_empty() {
            format!("{name}: nothing quarantined")
        } else {
            let parts: Vec<String> = counts.iter().map(|(k, v)| format!("{k} {v}")).collect();
            format!("{name}: {} rows — {}", df.height(), parts.join(", "))
        };
        self.rec
            .log_static(
                format!("log/{name}"),
                &rerun::TextLog::new(text).with_level(rerun::TextLogLevel::WARN),
            )
            .map_err(rr)?;
        // Quarantined tracker samples that have a position: red points labelled with the reason.
        let rows = icol(df, "row")?;
        let st = self.state.lock().map_err(rr)?;
        let (mut times, mut pts, mut labels) = (Vec::new(), Vec::new(), Vec::new());
        for (k, r) in reasons.iter().enumerate() {
            if let (Some(reason), Some((t, p))) = (r, st.tracker_rows.get(&rows[k])) {
                if reason == "tracker_outlier" {
                    times.push(*t);
                    pts.push(*p);
                    labels.push(reason.to_string());
                }
            }
        }
        drop(st);
        if !pts.is_empty() {
            let n = pts.len();
            let tc = rerun::TimeColumn::new_duration_nanos("time", times);
            let cols = rerun::Points3D::new(pts)
                .with_colors(vec![rerun::Color::from_rgb(230, 40, 40); n])
                .with_labels(labels)
                .with_radii(vec![0.006f32; n])
                .columns_of_unit_batches()
                .map_err(rr)?;
            self.rec
                .send_columns(format!("cell/tracker/quarantined/{name}"), [tc], cols)
                .map_err(rr)?;
        }
        Ok(())
    }

    /// Remembers tool positions by pose (nominal FK or measured, base frame).
    fn remember(&self, df: &DataFrame, nominal: bool) -> Result<(), ViewerError> {
        let ids = icol(df, "pose_id")?;
        let (x, y, z) = (col(df, "x_m")?, col(df, "y_m")?, col(df, "z_m")?);
        let mut st = self.state.lock().map_err(rr)?;
        let map = if nominal {
            &mut st.nominal_tool
        } else {
            &mut st.measured_tool
        };
        for k in 0..ids.len() {
            map.insert(ids[k], f32s([x[k], y[k], z[k]]));
        }
        Ok(())
    }

    fn poses(&self, df: &DataFrame, model: &Model) -> Result<(), ViewerError> {
        let ids = icol(df, "pose_id")?;
        let n = model.n_joints();
        let qs: Vec<Vec<f64>> = (1..=n)
            .map(|i| col(df, &format!("q_{i}")))
            .collect::<Result<_, _>>()?;
        let (x, y, z) = (col(df, "x_m")?, col(df, "y_m")?, col(df, "z_m")?);
        for k in 0..ids.len() {
            let q: Vec<f64> = qs.iter().map(|c| c[k]).collect();
            let fk = model.fk_unchecked(&q);
            let mut strip = vec![[0.0f32; 3]];
            strip.extend(fk.frames.iter().map(|f| f32s([f.trans.x, f.trans.y, f.trans.z])));
            self.rec.set_time_sequence("pose", ids[k]);
            self.rec
                .log("cell/robot/nominal", &rerun::LineStrips3D::new([strip]))
                .map_err(rr)?;
            self.rec
                .log(
                    "cell/tracker/measured",
                    &rerun::Points3D::new([f32s([x[k], y[k], z[k]])]).with_radii([0.01]),
                )
                .map_err(rr)?;
        }
        Ok(())
    }

    fn registration(&self, df: &DataFrame) -> Result<(), ViewerError> {
        let g = |c: &str| col(df, c).map(|v| v[0]);
        let t = [g("tx_m")? as f32, g("ty_m")? as f32, g("tz_m")? as f32];
        let q = rerun::Quaternion::from_xyzw([
            g("qx")? as f32,
            g("qy")? as f32,
            g("qz")? as f32,
            g("qw")? as f32,
        ]);
        self.rec
            .log_static(
                "cell/tracker",
                &rerun::Transform3D::from_translation_rotation(t, q),
            )
            .map_err(rr)?;
        self.log_text(&format!(
            "registration residual RMS {:.3} mm",
            g("rms_residual_m")? * 1e3
        ))
    }

    fn gross_errors(&self, df: &DataFrame) -> Result<(), ViewerError> {
        let ids = icol(df, "pose_id")?;
        let e = col(df, "err_pos_m")?;
        let tc = rerun::TimeColumn::new_sequence("pose", ids.iter().copied());
        let cols = rerun::Scalars::new(e.iter().map(|v| v * 1e3))
            .columns_of_unit_batches()
            .map_err(rr)?;
        self.rec
            .send_columns("gross_error/err_pos_mm", [tc], cols)
            .map_err(rr)?;
        // The gross position error as an arrow at the nominal tool (drawn 20× longer).
        let st = self.state.lock().map_err(rr)?;
        for id in &ids {
            if let (Some(n), Some(m)) = (st.nominal_tool.get(id), st.measured_tool.get(id)) {
                let v = [20.0 * (m[0] - n[0]), 20.0 * (m[1] - n[1]), 20.0 * (m[2] - n[2])];
                self.rec.set_time_sequence("pose", *id);
                self.rec
                    .log(
                        "cell/robot/gross_error",
                        &rerun::Arrows3D::from_vectors([v]).with_origins([*n]),
                    )
                    .map_err(rr)?;
            }
        }
        Ok(())
    }

    fn history(&self, name: &str, df: &DataFrame) -> Result<(), ViewerError> {
        let gens = icol(df, "generation")?;
        for c in ["best", "mean", "worst"] {
            let v = col(df, c)?;
            let tc = rerun::TimeColumn::new_sequence("generation", gens.iter().copied());
            let cols = rerun::Scalars::new(v).columns_of_unit_batches().map_err(rr)?;
            self.rec
                .send_columns(format!("selection/{name}/{c}"), [tc], cols)
                .map_err(rr)?;
        }
        Ok(())
    }

    fn selection(&self, name: &str, df: &DataFrame) -> Result<(), ViewerError> {
        let v = col(df, "index_value")?;
        let ids = icol(df, "pose_id")?;
        let st = self.state.lock().map_err(rr)?;
        let pts: Vec<[f32; 3]> = ids
            .iter()
            .filter_map(|id| st.nominal_tool.get(id).copied())
            .collect();
        drop(st);
        let n = pts.len();
        self.rec
            .log_static(
                format!("cell/robot/selected/{name}"),
                &rerun::Points3D::new(pts)
                    .with_colors(vec![rerun::Color::from_rgb(250, 200, 0); n])
                    .with_radii(vec![0.012f32; n]),
            )
            .map_err(rr)?;
        self.log_text(&format!(
            "{name}: {} poses, index value {:.6}",
            df.height(),
            v.first().copied().unwrap_or(f64::NAN)
        ))
    }

    fn iterations(&self, name: &str, df: &DataFrame) -> Result<(), ViewerError> {
        let it = icol(df, "iteration")?;
        let dp = col(df, "mean_pos_err_m")?;
        let dr = col(df, "mean_rot_err_rad")?;
        for (c, v) in [
            ("dP_mm", dp.iter().map(|x| x * 1e3).collect::<Vec<_>>()),
            ("dR_rad", dr),
        ] {
            let tc = rerun::TimeColumn::new_sequence("iteration", it.iter().copied());
            let cols = rerun::Scalars::new(v).columns_of_unit_batches().map_err(rr)?;
            self.rec
                .send_columns(format!("calibration/{name}/{c}"), [tc], cols)
                .map_err(rr)?;
        }
        Ok(())
    }

    fn parameters(&self, name: &str, df: &DataFrame) -> Result<(), ViewerError> {
        let v = col(df, "value")?;
        self.rec
            .log_static(
                format!("calibration/{name}/corrections"),
                &rerun::BarChart::new(v),
            )
            .map_err(rr)
    }

    fn verification(&self, name: &str, df: &DataFrame) -> Result<(), ViewerError> {
        let ids = icol(df, "pose_id")?;
        let e = col(df, "calibrated_err_pos_m")?;
        let tc = rerun::TimeColumn::new_sequence("pose", ids.iter().copied());
        let cols = rerun::Scalars::new(e.iter().map(|v| v * 1e3))
            .columns_of_unit_batches()
            .map_err(rr)?;
        self.rec
            .send_columns(format!("verification/{name}/calibrated_err_pos_mm"), [tc], cols)
            .map_err(rr)?;
        // Residuals in 3D at the measured tool positions, green (small) to red (largest).
        let max = e.iter().cloned().fold(0.0f64, f64::max).max(f64::MIN_POSITIVE);
        let st = self.state.lock().map_err(rr)?;
        let (mut pts, mut colors) = (Vec::new(), Vec::new());
        for (id, err) in ids.iter().zip(&e) {
            if let Some(p) = st.measured_tool.get(id) {
                let f = (err / max).clamp(0.0, 1.0);
                pts.push(*p);
                colors.push(rerun::Color::from_rgb(
                    (255.0 * f) as u8,
                    (255.0 * (1.0 - f)) as u8,
                    60,
                ));
            }
        }
        drop(st);
        self.rec
            .log_static(
                format!("cell/verification/{name}"),
                &rerun::Points3D::new(pts)
                    .with_colors(colors)
                    .with_radii([0.008f32]),
            )
            .map_err(rr)
    }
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
}
