//! One hook per table kind: a table in, Rerun archetypes out (entity layout in `mod.rs`).

use super::sdk as rerun;
use super::{Run, State, Viewer, ViewerError, f32s, rr};
use crate::lie::Se3;
use crate::model::Model;
use crate::table::codec::{Registration, columns as t};
use nalgebra::Vector3;
use std::collections::BTreeMap;

/// The robot replay samples the joint log at this period (2 Hz).
const MOTION_PERIOD_NS: i64 = 500_000_000;

/// The nominal robot thick and grey, the calibrated one thin and blue on top of it (they
/// differ by millimetres).
pub(super) const NOMINAL: (rerun::Color, f32) = (
    rerun::Color(rerun::datatypes::Rgba32::from_rgb(190, 190, 190)),
    6.0,
);
const CALIBRATED: (rerun::Color, f32) = (
    rerun::Color(rerun::datatypes::Rgba32::from_rgb(60, 140, 255)),
    2.0,
);

fn tc_time(t: impl IntoIterator<Item = i64>) -> rerun::TimeColumn {
    rerun::TimeColumn::new_duration_nanos("time", t)
}

fn tc_pose(ids: impl IntoIterator<Item = i64>) -> rerun::TimeColumn {
    rerun::TimeColumn::new_sequence("pose", ids)
}

/// The link frames of `q` as a line strip from the base origin (m).
fn strip(model: &Model, q: &[f64]) -> Vec<[f32; 3]> {
    let fk = model.fk_unchecked(q);
    let mut s = vec![[0.0f32; 3]];
    s.extend(fk.frames.iter().map(|f| f32s([f.trans.x, f.trans.y, f.trans.z])));
    s
}

pub(super) fn grey(v: u8) -> rerun::Color {
    rerun::Color::from_rgb(v, v, v)
}

impl Viewer {
    pub(super) fn run_mut<'a>(st: &'a mut State, run: &str) -> &'a mut Run {
        st.runs.entry(run.to_string()).or_default()
    }

    /// Pose ids that have a dwell time, with those times (per-pose entities go on both
    /// timelines; a pose without a dwell time is left out).
    fn timed(st: &State, ids: &[i64]) -> (Vec<usize>, Vec<i64>, Vec<i64>) {
        let (mut ks, mut ps, mut ts) = (Vec::new(), Vec::new(), Vec::new());
        for (k, id) in ids.iter().enumerate() {
            if let Some(t) = st.pose_time.get(id) {
                ks.push(k);
                ps.push(*id);
                ts.push(*t);
            }
        }
        (ks, ps, ts)
    }

    pub(super) fn joints(&self, j: &t::Joints, model: &Model) -> Result<(), ViewerError> {
        let (t, qs) = (&j.t_ns, &j.q.0);
        for (i, q) in qs.iter().enumerate() {
            let cols = rerun::Scalars::new(q.clone())
                .columns_of_unit_batches()
                .map_err(rr)?;
            self.rec
                .send_columns(format!("joints/q_{}", i + 1), [tc_time(t.iter().copied())], cols)
                .map_err(rr)?;
        }
        // The robot's motion, sampled for the replay of its nominal shape.
        let mut motion = Vec::new();
        let mut next = i64::MIN;
        for k in 0..t.len() {
            if t[k] >= next {
                motion.push((t[k], qs.iter().map(|c| c[k]).collect::<Vec<f64>>()));
                next = t[k] + MOTION_PERIOD_NS;
            }
        }
        self.robot_motion("cell/robot/nominal", model, &motion, NOMINAL)?;
        self.state.lock().map_err(rr)?.motion = motion;
        Ok(())
    }

    /// A robot shape at every sample of `motion`, on `time`.
    fn robot_motion(
        &self,
        path: &str,
        model: &Model,
        motion: &[(i64, Vec<f64>)],
        (color, width): (rerun::Color, f32),
    ) -> Result<(), ViewerError> {
        if motion.is_empty() {
            return Ok(());
        }
        let strips: Vec<Vec<[f32; 3]>> = motion.iter().map(|(_, q)| strip(model, q)).collect();
        let n = strips.len();
        let cols = rerun::LineStrips3D::new(strips)
            .with_colors(vec![color; n])
            .with_radii(vec![rerun::Radius::new_ui_points(width); n])
            .columns_of_unit_batches()
            .map_err(rr)?;
        self.rec
            .send_columns(path, [tc_time(motion.iter().map(|m| m.0))], cols)
            .map_err(rr)
    }

    /// A robot shape at every pose, on `pose`.
    pub(super) fn robot_poses(
        &self,
        path: &str,
        model: &Model,
        poses: &BTreeMap<i64, Vec<f64>>,
        (color, width): (rerun::Color, f32),
    ) -> Result<(), ViewerError> {
        if poses.is_empty() {
            return Ok(());
        }
        let strips: Vec<Vec<[f32; 3]>> = poses.values().map(|q| strip(model, q)).collect();
        let n = strips.len();
        let cols = rerun::LineStrips3D::new(strips)
            .with_colors(vec![color; n])
            .with_radii(vec![rerun::Radius::new_ui_points(width); n])
            .columns_of_unit_batches()
            .map_err(rr)?;
        self.rec
            .send_columns(path, [tc_pose(poses.keys().copied())], cols)
            .map_err(rr)
    }

    pub(super) fn tracker(&self, tr: &t::Tracker) -> Result<(), ViewerError> {
        let (t, valid, rows) = (&tr.t_ns, &tr.valid, &tr.source_row);
        let (x, y, z) = (&tr.x_m, &tr.y_m, &tr.z_m);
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
        let n = pts.len();
        let cols = rerun::Points3D::new(pts)
            .with_colors(vec![rerun::Color::from_rgb(80, 170, 255); n])
            .with_radii(vec![0.006f32; n])
            .columns_of_unit_batches()
            .map_err(rr)?;
        self.rec
            .send_columns("cell/tracker/samples", [tc_time(times)], cols)
            .map_err(rr)
    }

    pub(super) fn quarantine(&self, name: &str, q: &t::Quarantine) -> Result<(), ViewerError> {
        let reasons = &q.reason;
        let mut counts: BTreeMap<&str, usize> = Default::default();
        for r in reasons {
            *counts.entry(r.as_str()).or_default() += 1;
        }
        let text = if counts.is_empty() {
            format!("{name}: nothing quarantined")
        } else {
            let parts: Vec<String> = counts.iter().map(|(k, v)| format!("{k} {v}")).collect();
            format!("{name}: {} rows — {}", reasons.len(), parts.join(", "))
        };
        self.rec
            .log_static(
                format!("log/{name}"),
                &rerun::TextLog::new(text).with_level(rerun::TextLogLevel::WARN),
            )
            .map_err(rr)?;
        // Quarantined tracker samples that have a position: red points labelled with the reason.
        let rows = &q.row;
        let st = self.state.lock().map_err(rr)?;
        let (mut times, mut pts, mut labels) = (Vec::new(), Vec::new(), Vec::new());
        for (k, reason) in reasons.iter().enumerate() {
            if let Some((t, p)) = st.tracker_rows.get(&rows[k])
                && reason == "tracker_outlier"
            {
                times.push(*t);
                pts.push(*p);
                labels.push(reason.clone());
            }
        }
        drop(st);
        if !pts.is_empty() {
            let n = pts.len();
            let cols = rerun::Points3D::new(pts)
                .with_colors(vec![rerun::Color::from_rgb(230, 40, 40); n])
                .with_labels(labels)
                .with_radii(vec![0.006f32; n])
                .columns_of_unit_batches()
                .map_err(rr)?;
            self.rec
                .send_columns(format!("cell/tracker/quarantined/{name}"), [tc_time(times)], cols)
                .map_err(rr)?;
        }
        Ok(())
    }

    /// Remembers tool positions by pose (nominal FK or measured, base frame).
    pub(super) fn remember(
        &self,
        ids: &[i64],
        [x, y, z]: [&Vec<f64>; 3],
        nominal: bool,
    ) -> Result<(), ViewerError> {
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

    /// The candidate pool: remembered, and drawn as small grey points (measured tool).
    pub(super) fn pool(&self, ids: &[i64], xyz: [&Vec<f64>; 3]) -> Result<(), ViewerError> {
        self.remember(ids, xyz, false)?;
        let mut st = self.state.lock().map_err(rr)?;
        let pts: Vec<[f32; 3]> = ids
            .iter()
            .filter_map(|id| st.measured_tool.get(id).copied())
            .collect();
        st.pool = ids.to_vec();
        drop(st);
        let n = pts.len();
        self.rec
            .log_static(
                "cell/pool",
                &rerun::Points3D::new(pts)
                    .with_colors(vec![grey(150); n])
                    .with_radii(vec![0.005f32; n]),
            )
            .map_err(rr)
    }

    pub(super) fn poses(&self, p: &t::Poses, model: &Model) -> Result<(), ViewerError> {
        let (ids, t0, qs) = (&p.pose_id, &p.t_start_ns, &p.q.0);
        let (x, y, z) = (&p.x_m, &p.y_m, &p.z_m);
        let mut pose_q = BTreeMap::new();
        for k in 0..ids.len() {
            pose_q.insert(ids[k], qs.iter().map(|c| c[k]).collect::<Vec<f64>>());
        }
        // The mean joints of each pose, on `pose` (the raw log is on `time`).
        for (i, q) in qs.iter().enumerate() {
            let cols = rerun::Scalars::new(q.clone())
                .columns_of_unit_batches()
                .map_err(rr)?;
            self.rec
                .send_columns(
                    format!("joints/q_{}", i + 1),
                    [tc_pose(ids.iter().copied())],
                    cols,
                )
                .map_err(rr)?;
        }
        self.robot_poses("cell/robot/nominal", model, &pose_q, NOMINAL)?;
        let pts: Vec<[f32; 3]> = (0..ids.len()).map(|k| f32s([x[k], y[k], z[k]])).collect();
        let m = pts.len();
        let cols = rerun::Points3D::new(pts)
            .with_colors(vec![rerun::Color::from_rgb(255, 255, 255); m])
            .with_radii(vec![0.012f32; m])
            .columns_of_unit_batches()
            .map_err(rr)?;
        self.rec
            .send_columns(
                "cell/tracker/measured",
                [tc_time(t0.iter().copied()), tc_pose(ids.iter().copied())],
                cols,
            )
            .map_err(rr)?;
        let mut st = self.state.lock().map_err(rr)?;
        st.pose_time = ids.iter().copied().zip(t0.iter().copied()).collect();
        st.pose_q = pose_q;
        Ok(())
    }

    pub(super) fn registration(&self, reg: &Registration) -> Result<(), ViewerError> {
        let b = reg.t_base_tracker;
        let t = f32s([b.trans.x, b.trans.y, b.trans.z]);
        let [qw, qx, qy, qz] = b.quat_wxyz();
        let q = rerun::Quaternion::from_xyzw([qx as f32, qy as f32, qz as f32, qw as f32]);
        self.rec
            .log_static(
                "cell/tracker",
                &rerun::Transform3D::from_translation_rotation(t, q),
            )
            .map_err(rr)?;
        self.rec
            .log_static("cell", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())
            .map_err(rr)?;
        self.state.lock().map_err(rr)?.tracker_origin = Some(t);
        for path in ["cell/tracker", "cell/base"] {
            self.rec
                .log_static(path, &rerun::TransformAxes3D::new(0.25))
                .map_err(rr)?;
        }
        self.note(
            "log/registration",
            &format!("registration residual RMS {:.3} mm", reg.rms_residual_m * 1e3),
        )
    }

    pub(super) fn gross_errors(&self, g: &t::GrossErrors) -> Result<(), ViewerError> {
        let e = &g.err_pos_m;
        let st = self.state.lock().map_err(rr)?;
        let (ks, ps, ts) = Self::timed(&st, &g.pose_id);
        let cols = rerun::Scalars::new(ks.iter().map(|&k| e[k] * 1e3))
            .columns_of_unit_batches()
            .map_err(rr)?;
        self.rec
            .send_columns(
                "errors/gross_err_pos_mm",
                [tc_time(ts.iter().copied()), tc_pose(ps.iter().copied())],
                cols,
            )
            .map_err(rr)?;
        // The gross position error as an arrow at the nominal tool (drawn 20× longer).
        let (mut vs, mut os, mut at_t, mut at_p) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (j, id) in ps.iter().enumerate() {
            if let (Some(n), Some(m)) = (st.nominal_tool.get(id), st.measured_tool.get(id)) {
                vs.push([20.0 * (m[0] - n[0]), 20.0 * (m[1] - n[1]), 20.0 * (m[2] - n[2])]);
                os.push(*n);
                at_t.push(ts[j]);
                at_p.push(*id);
            }
        }
        drop(st);
        self.rec
            .log_static(
                "errors/gross_err_pos_mm",
                &rerun::SeriesPoints::new()
                    .with_names(["gross error ‖P_a − P_n‖"])
                    .with_colors([rerun::Color::from_rgb(200, 200, 200)])
                    .with_marker_sizes([2.0]),
            )
            .map_err(rr)?;
        if vs.is_empty() {
            return Ok(());
        }
        let n = vs.len();
        let cols = rerun::Arrows3D::from_vectors(vs)
            .with_origins(os)
            .with_colors(vec![rerun::Color::from_rgb(255, 120, 40); n])
            .columns_of_unit_batches()
            .map_err(rr)?;
        self.rec
            .send_columns("cell/robot/gross_error", [tc_time(at_t), tc_pose(at_p)], cols)
            .map_err(rr)
    }

    pub(super) fn selection(&self, run: &str, sel: &t::Selection) -> Result<(), ViewerError> {
        let (v, ids) = (&sel.index_value, &sel.pose_id);
        let label = match (sel.index_label.first(), sel.index.first()) {
            (Some(l), Some(i)) => format!("{l} ({i})"),
            _ => String::new(),
        };
        let mut st = self.state.lock().map_err(rr)?;
        let pts: Vec<[f32; 3]> = ids
            .iter()
            .filter_map(|id| st.measured_tool.get(id).copied())
            .collect();
        let r = Self::run_mut(&mut st, run);
        r.has_selection = true;
        r.index_label = Some(label.clone());
        let family = r.family;
        drop(st);
        let n = pts.len();
        self.rec
            .log_static(
                format!("cell/selected/{run}"),
                &rerun::Points3D::new(pts)
                    .with_colors(vec![rerun::Color::from_rgb(250, 200, 0); n])
                    .with_radii(vec![0.014f32; n]),
            )
            .map_err(rr)?;
        if family {
            return Ok(());
        }
        self.note(
            &format!("log/selection/{run}"),
            &format!(
                "selection {run}: {} poses, {label} = {:.6}",
                ids.len(),
                v.first().copied().unwrap_or(f64::NAN)
            ),
        )
    }

    /// The calibrated robot beside the nominal one, along the motion and at every pose
    /// (matrix-family runs are left out: they are many and never in the layout).
    pub(super) fn calibrated(
        &self,
        run: &str,
        c: &t::CalibratedFrames,
        model: &Model,
    ) -> Result<(), ViewerError> {
        let (x, y, z) = (&c.tx_m, &c.ty_m, &c.tz_m);
        let (qw, qx, qy, qz) = (&c.qw, &c.qx, &c.qy, &c.qz);
        if x.len() != model.frames.len() || Self::run_mut(&mut *self.state.lock().map_err(rr)?, run).family {
            return Ok(());
        }
        let mut cal = model.clone();
        for k in 0..x.len() {
            cal.frames[k] = Se3::from_quat_wxyz([qw[k], qx[k], qy[k], qz[k]], Vector3::new(x[k], y[k], z[k]));
        }
        let mut st = self.state.lock().map_err(rr)?;
        Self::run_mut(&mut st, run).has_calibrated = true;
        let path = format!("cell/robot/calibrated/{run}");
        self.robot_motion(&path, &cal, &st.motion, CALIBRATED)?;
        self.robot_poses(&path, &cal, &st.pose_q, CALIBRATED)
    }

    pub(super) fn verification(&self, run: &str, v: &t::Verification) -> Result<(), ViewerError> {
        let (ids, set) = (&v.pose_id, &v.set);
        let (nom, cal) = (&v.nominal_err_pos_m, &v.calibrated_err_pos_m);
        let mut st = self.state.lock().map_err(rr)?;
        for s in ["calibration", "verification"] {
            let sel: Vec<i64> = ids
                .iter()
                .zip(set)
                .filter(|(_, x)| x.as_str() == s)
                .map(|(id, _)| *id)
                .collect();
            let (ks, ps, ts) = Self::timed(&st, &sel);
            let pick = |v: &[f64]| -> Vec<f64> {
                let by: BTreeMap<i64, f64> = ids.iter().copied().zip(v.iter().copied()).collect();
                ks.iter().map(|&k| by[&sel[k]] * 1e3).collect()
            };
            for (m, v, color) in [
                ("nominal", pick(nom), rerun::Color::from_rgb(230, 90, 90)),
                ("calibrated", pick(cal), rerun::Color::from_rgb(60, 200, 120)),
            ] {
                let path = format!("errors/{run}/{s}/{m}_mm");
                let cols = rerun::Scalars::new(v).columns_of_unit_batches().map_err(rr)?;
                self.rec
                    .send_columns(
                        path.as_str(),
                        [tc_time(ts.iter().copied()), tc_pose(ps.iter().copied())],
                        cols,
                    )
                    .map_err(rr)?;
                let marker = if s == "calibration" {
                    rerun::components::MarkerShape::Circle
                } else {
                    rerun::components::MarkerShape::Diamond
                };
                self.rec
                    .log_static(
                        path.as_str(),
                        &rerun::SeriesPoints::new()
                            .with_names([format!("{s} poses, {m} (mm)")])
                            .with_colors([color])
                            .with_markers([marker])
                            .with_marker_sizes([3.0]),
                    )
                    .map_err(rr)?;
            }
        }
        // Verification residuals in 3D at the measured tool, green (small) to red (largest).
        let ver: Vec<(i64, f64)> = ids
            .iter()
            .zip(set)
            .zip(cal)
            .filter(|((_, s), _)| s.as_str() == "verification")
            .map(|((id, _), e)| (*id, *e))
            .collect();
        let max = ver
            .iter()
            .map(|v| v.1)
            .fold(0.0f64, f64::max)
            .max(f64::MIN_POSITIVE);
        let (mut pts, mut colors) = (Vec::new(), Vec::new());
        for (id, err) in &ver {
            if let Some(p) = st.measured_tool.get(id) {
                let f = (err / max).clamp(0.0, 1.0);
                pts.push(*p);
                // green (60, 200, 60) → orange-red (240, 80, 40): never the viewer's error red
                colors.push(rerun::Color::from_rgb(
                    (60.0 + 180.0 * f) as u8,
                    (200.0 - 120.0 * f) as u8,
                    (60.0 - 20.0 * f) as u8,
                ));
            }
        }
        if !ver.is_empty() {
            Self::run_mut(&mut st, run).verification_mean_m =
                Some(ver.iter().map(|v| v.1).sum::<f64>() / ver.len() as f64);
        }
        drop(st);
        self.rec
            .log_static(
                format!("cell/verification/{run}"),
                &rerun::Points3D::new(pts)
                    .with_colors(colors)
                    .with_radii([0.01f32]),
            )
            .map_err(rr)
    }
}

impl Viewer {
    /// The planner's candidates at their tool positions, coloured by rejection reason
    /// (`cell/plan/candidates/<reason>`; accepted ones grey).
    pub(super) fn plan_candidates(&self, c: &t::PlanCandidates) -> Result<(), ViewerError> {
        let (x, y, z, reason) = (&c.x_m, &c.y_m, &c.z_m, &c.reason);
        let mut by: BTreeMap<&str, Vec<[f32; 3]>> = BTreeMap::new();
        for k in 0..x.len() {
            by.entry(reason[k].as_str())
                .or_default()
                .push(f32s([x[k], y[k], z[k]]));
        }
        for (k, (r, pts)) in by.into_iter().enumerate() {
            let n = pts.len();
            let c = if r == "ok" {
                grey(170)
            } else {
                super::layout::palette(k)
            };
            self.rec
                .log_static(
                    format!("cell/plan/candidates/{r}"),
                    &rerun::Points3D::new(pts)
                        .with_colors(vec![c; n])
                        .with_radii(vec![0.004f32; n]),
                )
                .map_err(rr)?;
        }
        Ok(())
    }

    /// The planned poses (yellow) and the path between them in visiting order
    /// (`cell/plan/path`), from the nominal tool positions.
    pub(super) fn plan(&self, plan: &t::Plan, model: &Model) -> Result<(), ViewerError> {
        let pts: Vec<[f32; 3]> = (0..plan.pose_id.len())
            .map(|k| {
                let t = model.fk_unchecked(&plan.q.row(k)).end.trans;
                f32s([t.x, t.y, t.z])
            })
            .collect();
        let m = pts.len();
        self.rec
            .log_static(
                "cell/plan/path",
                &rerun::LineStrips3D::new([pts.clone()]).with_colors([rerun::Color::from_rgb(250, 200, 0)]),
            )
            .map_err(rr)?;
        self.rec
            .log_static(
                "cell/plan/chosen",
                &rerun::Points3D::new(pts)
                    .with_colors(vec![rerun::Color::from_rgb(250, 200, 0); m])
                    .with_radii(vec![0.015f32; m]),
            )
            .map_err(rr)
    }
}
