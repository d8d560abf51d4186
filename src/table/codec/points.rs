//! Point measurements ↔ tables: `tracker_points` (ingest), `points` (dwell means, tracker
//! frame), `measured_points` (the input of the point kinds), `marker_offsets`.

use super::{col_f64, col_i64};
use crate::ingest::TrackerPoints;
use crate::ingest::poses::DwellPoint;
use crate::measurement::{PointPose, PointSet};
use crate::schema;
use crate::table::{
    TableError, bad, f64_column, frame_from, i64_column, joint_matrix, str_column, torque_columns,
    torque_matrix, validate,
};
use nalgebra::Vector3;
use polars::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

fn xyz(cols: &mut Vec<Column>, p: &[Vector3<f64>]) {
    for (ax, name) in ["x_m", "y_m", "z_m"].iter().enumerate() {
        cols.push(col_f64(name, p.iter().map(|x| x[ax]).collect()));
    }
}

/// The frame the positions of a point table are in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointFrame {
    /// Registered to the robot base.
    Base,
    /// As measured (tracker / motion-capture frame), never registered.
    Tracker,
}

impl PointFrame {
    pub fn name(self) -> &'static str {
        match self {
            PointFrame::Base => "base",
            PointFrame::Tracker => "tracker",
        }
    }
}

/// A `tracker_points` table.
pub fn encode_tracker_points(t: &TrackerPoints) -> Result<DataFrame, TableError> {
    let mut cols = vec![
        col_i64("t_ns", t.t_ns.clone()),
        col_i64("marker", t.marker.clone()),
    ];
    xyz(&mut cols, &t.pos_m);
    cols.push(col_i64("source_row", t.source_row.clone()));
    frame_from(cols)
}

/// Point samples from a `tracker_points` table.
pub fn decode_tracker_points(df: &DataFrame, path: &Path) -> Result<TrackerPoints, TableError> {
    validate(df, schema::get("tracker_points")?, 0, path)?;
    let (x, y, z) = (
        f64_column(df, "x_m", path)?,
        f64_column(df, "y_m", path)?,
        f64_column(df, "z_m", path)?,
    );
    Ok(TrackerPoints {
        t_ns: i64_column(df, "t_ns", path)?,
        marker: i64_column(df, "marker", path)?,
        pos_m: (0..x.len()).map(|k| Vector3::new(x[k], y[k], z[k])).collect(),
        source_row: i64_column(df, "source_row", path)?,
    })
}

/// A `points` table (dwell means, tracker frame).
pub fn encode_dwell_points(p: &[DwellPoint]) -> Result<DataFrame, TableError> {
    let n = p.first().map(|x| x.q.len()).unwrap_or(0);
    let mut cols = vec![
        col_i64("pose_id", p.iter().map(|x| x.pose_id).collect()),
        col_i64("marker", p.iter().map(|x| x.marker).collect()),
    ];
    for i in 0..n {
        cols.push(col_f64(
            &format!("q_{}", i + 1),
            p.iter().map(|x| x.q[i]).collect(),
        ));
    }
    xyz(&mut cols, &p.iter().map(|x| x.pos_m).collect::<Vec<_>>());
    cols.push(Column::new("frame".into(), vec!["tracker".to_string(); p.len()]));
    cols.push(col_i64("t_start_ns", p.iter().map(|x| x.t_start_ns).collect()));
    cols.push(col_i64("t_end_ns", p.iter().map(|x| x.t_end_ns).collect()));
    cols.push(col_i64(
        "n_tracker_samples",
        p.iter().map(|x| x.n_tracker_samples as i64).collect(),
    ));
    cols.push(col_f64("std_pos_m", p.iter().map(|x| x.std_pos_m).collect()));
    cols.extend(torque_columns(super::logs::every_tau(p.iter().map(|x| &x.tau))));
    frame_from(cols)
}

/// A `measured_points` table: one row per pose and seen point, marker ids from `set`.
pub fn encode_measured_points(set: &PointSet, frame: PointFrame) -> Result<DataFrame, TableError> {
    let n = set.poses.first().map(|p| p.q.len()).unwrap_or(0);
    let (mut ids, mut markers, mut qs, mut pos) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut taus: Option<Vec<&[f64]>> = set.poses.iter().all(|p| p.tau.is_some()).then(Vec::new);
    for p in &set.poses {
        for (j, x) in p.points.iter().enumerate() {
            if let Some(x) = x {
                ids.push(p.pose_id);
                markers.push(set.markers[j]);
                qs.push(&p.q);
                pos.push(*x);
                if let (Some(t), Some(tau)) = (&mut taus, &p.tau) {
                    t.push(tau);
                }
            }
        }
    }
    let mut cols = vec![col_i64("pose_id", ids), col_i64("marker", markers)];
    for i in 0..n {
        cols.push(col_f64(
            &format!("q_{}", i + 1),
            qs.iter().map(|q| q[i]).collect(),
        ));
    }
    xyz(&mut cols, &pos);
    cols.push(Column::new(
        "frame".into(),
        vec![frame.name().to_string(); pos.len()],
    ));
    cols.extend(torque_columns(taus.filter(|_| !set.poses.is_empty())));
    frame_from(cols)
}

/// The frame column of a point table (absent: base). Every row must name the same frame.
fn decode_frame(df: &DataFrame, path: &Path) -> Result<PointFrame, TableError> {
    if df.column("frame").is_err() {
        return Ok(PointFrame::Base);
    }
    let v = str_column(df, "frame", path)?;
    let mut frame = None;
    for (row, f) in v.iter().enumerate() {
        let this = match f.as_str() {
            "base" => PointFrame::Base,
            "tracker" => PointFrame::Tracker,
            other => {
                return Err(bad(
                    path,
                    row,
                    "frame",
                    format!("'{other}' is not one of base, tracker"),
                ));
            }
        };
        if frame.is_some_and(|x| x != this) {
            return Err(bad(
                path,
                row,
                "frame",
                format!("'{f}' here but '{}' in the first row: one table, one frame", v[0]),
            ));
        }
        frame = Some(this);
    }
    Ok(frame.unwrap_or(PointFrame::Base))
}

/// Point measurements from a `measured_points`-shaped table (a `points` table too; CSV or
/// Parquet). `marker` may be missing (a single point, marker 1) and `frame` too (base).
/// Errors name the file, row and column: a missing position column, a repeated
/// (pose_id, marker), joint values that differ between the rows of one pose.
pub fn decode_measured_points(
    df: &DataFrame,
    n_joints: usize,
    path: &Path,
) -> Result<(PointSet, PointFrame), TableError> {
    validate(df, schema::get("joint_poses")?, n_joints, path)?;
    for c in ["x_m", "y_m", "z_m"] {
        if df.column(c).is_err() {
            let s = schema::get("measured_points")?;
            return Err(TableError::MissingColumn {
                path: path.display().to_string(),
                table: s.table.clone(),
                column: c.into(),
                expected: s
                    .columns(n_joints)
                    .iter()
                    .map(|c| c.name.clone())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
    }
    let frame = decode_frame(df, path)?;
    let ids = i64_column(df, "pose_id", path)?;
    let markers = match df.column("marker") {
        Ok(_) => i64_column(df, "marker", path)?,
        Err(_) => vec![1; ids.len()],
    };
    let qs = joint_matrix(df, n_joints, path)?;
    let taus = torque_matrix(df, n_joints, path)?;
    let (x, y, z) = (
        f64_column(df, "x_m", path)?,
        f64_column(df, "y_m", path)?,
        f64_column(df, "z_m", path)?,
    );
    let marker_ids: Vec<i64> = {
        let mut v = markers.clone();
        v.sort_unstable();
        v.dedup();
        v
    };
    let index: BTreeMap<i64, usize> = marker_ids.iter().enumerate().map(|(j, m)| (*m, j)).collect();
    let mut poses: Vec<PointPose> = Vec::new();
    let mut pose_of: BTreeMap<i64, (usize, usize)> = BTreeMap::new();
    let mut seen: BTreeMap<(i64, i64), usize> = BTreeMap::new();
    for row in 0..ids.len() {
        if let Some(first) = seen.insert((ids[row], markers[row]), row) {
            return Err(bad(
                path,
                row,
                "pose_id, marker",
                format!(
                    "pose_id {} marker {} repeats row {}: each point of a pose appears once",
                    ids[row],
                    markers[row],
                    first + 1
                ),
            ));
        }
        let (p, first_row) = *pose_of.entry(ids[row]).or_insert_with(|| {
            poses.push(PointPose {
                pose_id: ids[row],
                q: qs[row].clone(),
                points: vec![None; marker_ids.len()],
                tau: taus.as_ref().map(|t| t[row].clone()),
            });
            (poses.len() - 1, row)
        });
        let shared = |here: &[f64], first: &[f64], family: &str, what: &str| -> Result<(), TableError> {
            match (0..n_joints).find(|&i| here[i] != first[i]) {
                Some(i) => Err(bad(
                    path,
                    row,
                    &format!("{family}_{}", i + 1),
                    format!(
                        "pose_id {}: {} here but {} in row {}: the rows of one pose share its {what}",
                        ids[row],
                        here[i],
                        first[i],
                        first_row + 1
                    ),
                )),
                None => Ok(()),
            }
        };
        shared(&qs[row], &poses[p].q, "q", "joint values")?;
        if let (Some(t), Some(first)) = (&taus, &poses[p].tau) {
            shared(&t[row], first, "tau", "joint torques")?;
        }
        poses[p].points[index[&markers[row]]] = Some(Vector3::new(x[row], y[row], z[row]));
    }
    Ok((
        PointSet {
            markers: marker_ids,
            poses,
        },
        frame,
    ))
}

/// A `marker_offsets` table.
pub fn encode_marker_offsets(
    ids: &[i64],
    offsets: &[Vector3<f64>],
    n_poses: &[usize],
) -> Result<DataFrame, TableError> {
    let mut cols = vec![col_i64("marker", ids.to_vec())];
    xyz(&mut cols, offsets);
    cols.push(col_i64("n_poses", n_poses.iter().map(|n| *n as i64).collect()));
    frame_from(cols)
}

/// Marker ids and offsets from a `marker_offsets` table.
pub fn decode_marker_offsets(
    df: &DataFrame,
    path: &Path,
) -> Result<(Vec<i64>, Vec<Vector3<f64>>), TableError> {
    validate(df, schema::get("marker_offsets")?, 0, path)?;
    let ids = i64_column(df, "marker", path)?;
    let (x, y, z) = (
        f64_column(df, "x_m", path)?,
        f64_column(df, "y_m", path)?,
        f64_column(df, "z_m", path)?,
    );
    Ok((
        ids,
        (0..x.len()).map(|k| Vector3::new(x[k], y[k], z[k])).collect(),
    ))
}
