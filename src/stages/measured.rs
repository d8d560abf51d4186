//! Measurements for the stages that work through a measurement kind (`select`,
//! `calibrate`, `verify`): reading the right table for the kind, the checks that make a
//! bad point table a clear error naming the file and column, and the closed-form
//! registration before iterating.

use super::{Input, StageCtx, StageError};
use crate::identification::Measurement;
use crate::measurement::register::{Apply, Registered, register_start};
use crate::measurement::{Data, Estimate, Measure, MeasurementKind, PointPose, PointSet};
use crate::table::codec::{self, PointFrame, SelectedSet};
use std::collections::BTreeSet;

crate::param_value_via_str!(MeasurementKind, |x| x.name());

fn data_err(input: &Input, message: String) -> StageError {
    StageError::Data {
        table: input.name.clone(),
        message,
    }
}

/// 6D poses as single points (their positions): `point` on a `measured_poses` table.
pub fn points_of_poses(poses: &[Measurement]) -> PointSet {
    PointSet {
        markers: vec![1],
        poses: poses
            .iter()
            .map(|m| PointPose {
                pose_id: m.pose_id,
                q: m.q.clone(),
                points: vec![Some(m.t_meas.trans)],
                tau: m.tau.clone(),
            })
            .collect(),
    }
}

/// What a measurement table holds, decided by its schema ([`Input::schema`]: the one its
/// file records, or the port's), never by its column names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Holds {
    /// Points, one row per point seen (`measured_points`, `points`).
    Points,
    /// Poses, one row per pose (`measured_poses`, `poses`, `fk_poses`): 6D, unless the
    /// orientation holds no value in any row ([`codec::orientation_is_empty`]: the `poses`
    /// table of a point session holds positions).
    Poses,
    /// Joint vectors only (`joint_poses`, `plan`, …).
    Joints,
}

/// What `input` holds, by its schema.
pub fn holds(input: &Input) -> Result<Holds, StageError> {
    Ok(if input.provides("measured_points")? {
        Holds::Points
    } else if input.provides("measured_poses")? {
        Holds::Poses
    } else {
        Holds::Joints
    })
}

/// The measurements of one table for `kind`, with the frame they are in. A 6D kind needs a
/// table of poses (`measured_poses`); `point` takes one point per pose (or the positions of
/// a table of poses); `markers` a table of points.
pub fn decode_for(
    kind: MeasurementKind,
    input: &Input,
    n_joints: usize,
) -> Result<(Data, PointFrame), StageError> {
    let path = input.path();
    match holds(input)? {
        Holds::Joints => Err(data_err(
            input,
            format!(
                "a {} table holds joint values only, and measurement = {kind} needs measurements: bind a measured_poses or measured_points table",
                input.schema
            ),
        )),
        Holds::Points if kind.is_6d() => Err(data_err(
            input,
            format!(
                "this is a point table (schema {}: column 'marker'/'frame', no orientation), and measurement = {kind} needs 6D poses (a measured_poses table); use measurement = point or markers",
                input.schema
            ),
        )),
        Holds::Points => {
            let (set, frame) = codec::decode_measured_points(&input.df, n_joints, path)?;
            checked_points(kind, input, set, frame)
        }
        Holds::Poses => {
            let empty = codec::orientation_is_empty(&input.df);
            if kind.is_6d() {
                if empty {
                    return Err(data_err(
                        input,
                        format!(
                            "columns 'qw', 'qx', 'qy', 'qz' hold no value in any row: these poses are positions only (a point session, e.g. [measurements] kind = \"point\"), and measurement = {kind} needs 6D poses; use measurement = point"
                        ),
                    ));
                }
                let poses = codec::decode_measurements(&input.df, n_joints, path)
                    .map_err(|e| unrecorded_6d(input, kind, e))?;
                return Ok((Data::Poses(poses), PointFrame::Base));
            }
            if !empty {
                let poses = codec::decode_measurements(&input.df, n_joints, path)?;
                return Ok((Data::Points(points_of_poses(&poses)), PointFrame::Base));
            }
            let (set, mut frame) = codec::decode_measured_points(&input.df, n_joints, path)?;
            if !input.schema()?.column.iter().any(|c| c.name == "frame") {
                // A `poses` table of a point session: its positions are in the tracker frame.
                frame = PointFrame::Tracker;
            }
            checked_points(kind, input, set, frame)
        }
    }
}

/// A 6D kind's decoding error on a file that records no schema (a CSV, read as the port's
/// `measured_poses`): when an orientation column is missing it may be a point table, and the
/// error says which kinds read one.
fn unrecorded_6d(input: &Input, kind: MeasurementKind, e: crate::table::TableError) -> StageError {
    match &e {
        crate::table::TableError::MissingColumn { column, .. }
            if !input.recorded && ["qw", "qx", "qy", "qz"].contains(&column.as_str()) =>
        {
            StageError::Unrecorded {
                hint: format!(
                    "the file records no table schema (a CSV, or another tool's Parquet), so it was read as the port's {} table, and measurement = {kind} needs 6D poses (columns qw, qx, qy, qz): if this is a point table (column 'marker'/'frame'), use measurement = point or markers",
                    input.schema
                ),
                error: e,
            }
        }
        _ => e.into(),
    }
}

/// The point set of `input` if `kind` takes its number of markers.
fn checked_points(
    kind: MeasurementKind,
    input: &Input,
    set: PointSet,
    frame: PointFrame,
) -> Result<(Data, PointFrame), StageError> {
    let want = kind.points_per_pose(set.markers.len());
    if want != set.markers.len() {
        let what = if want == 1 {
            "one point".to_string()
        } else {
            format!("{want} points")
        };
        return Err(data_err(
            input,
            format!(
                "column 'marker': {} distinct markers ({}), but measurement = {kind} takes {what} per pose; use measurement = markers",
                set.markers.len(),
                ids(&set.markers)
            ),
        ));
    }
    Ok((Data::Points(set), frame))
}

fn ids(v: &[i64]) -> String {
    v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", ")
}

/// Checks of a point set for `markers`: every marker seen in at least two poses (one
/// sighting is fitted exactly by the marker's own offset), and — when the tool frame is to
/// be tied to the markers — at least three distinct markers.
pub fn check_markers(set: &PointSet, input: &Input, tie_frame: bool) -> Result<(), StageError> {
    let seen = set.sightings();
    if let Some(j) = seen.iter().position(|&n| n < 2) {
        let at = set
            .poses
            .iter()
            .find(|p| p.points[j].is_some())
            .map(|p| format!(" (pose_id {})", p.pose_id))
            .unwrap_or_default();
        return Err(data_err(
            input,
            format!(
                "column 'marker': marker {} is seen in {} pose{at}; its offset would fit that observation exactly and say nothing about the robot: drop its rows or measure it in more poses",
                set.markers[j], seen[j]
            ),
        ));
    }
    if tie_frame && set.markers.len() < 3 {
        return Err(data_err(
            input,
            format!(
                "column 'marker': {} distinct marker(s) ({}); tying the tool frame to the markers (marker_frame = true) takes at least 3 non-collinear ones: set marker_frame = false (the tool frame is held, only the offsets are estimated) or use measurement = point for one marker",
                set.markers.len(),
                ids(&set.markers)
            ),
        ));
    }
    Ok(())
}

/// Keeps the poses of input `selection`, if given.
pub fn selected(ctx: &StageCtx, data: Data, selection: &str) -> Result<Data, StageError> {
    let Some(sel) = ctx.optional(selection) else {
        return Ok(data);
    };
    let ids: BTreeSet<i64> = SelectedSet::decode(&sel.df, sel.path())?
        .pose_ids
        .into_iter()
        .collect();
    Ok(data.subset(&ids))
}

/// The starting estimate and the data to iterate on: registered in closed form (into the
/// data for tracker-frame points, into the model otherwise) or, without `register`, the
/// nominal model as it is (tracker-frame points are then an error).
pub fn start(
    ctx: &StageCtx,
    input: &Input,
    data: Data,
    frame: PointFrame,
    meas: &Measure,
    register: bool,
) -> Result<(Estimate, Data, Option<Registered>), StageError> {
    if !register {
        if frame == PointFrame::Tracker {
            return Err(data_err(
                input,
                "column 'frame': the points are in the tracker frame, never registered to the robot base; let the stage register them (register = true) or run stage register first".into(),
            ));
        }
        let mut est = Estimate::of(ctx.model);
        if meas.kind.estimates_offsets() {
            est.offsets = vec![nalgebra::Vector3::zeros(); meas.n_markers];
        }
        return Ok((est, data, None));
    }
    let apply = if frame == PointFrame::Tracker {
        Apply::ToData
    } else {
        Apply::ToModel
    };
    let (est, data, reg) = register_start(ctx.model, &data, meas, apply).ok_or_else(|| {
        data_err(
            input,
            format!(
                "the {} poses do not determine the measurement frame in closed form (too few, or all at one orientation); add poses or set register = false",
                data.len()
            ),
        )
    })?;
    Ok((est, data, Some(reg)))
}

/// One line on a registration: residual and how far the frame moved.
pub fn registration_note(stage: &str, reg: &Registered) -> String {
    format!(
        "{stage}: registered the measurement frame in closed form: {:.1} mm and {:.2}° from the model's base, tool side {:.1} mm; position residual RMS {:.3} mm, max {:.3} mm",
        reg.t_base_meas.trans.norm() * 1e3,
        crate::lie::so3_log(&reg.t_base_meas.rot).norm().to_degrees(),
        reg.tool.trans.norm() * 1e3,
        reg.rms_m * 1e3,
        reg.max_m * 1e3
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::poses::DwellPose;
    use crate::measurement::kinds;
    use nalgebra::Vector3;

    fn poses_table(quat: Option<[f64; 4]>) -> Input {
        let poses: Vec<DwellPose> = (1..=3)
            .map(|k| DwellPose {
                pose_id: k,
                t_start_ns: 0,
                t_end_ns: 0,
                q: vec![0.1 * k as f64, -0.2],
                pos_m: Vector3::new(k as f64, 0.5, 0.25),
                quat_wxyz: quat,
                n_joint_samples: 1,
                n_tracker_samples: 1,
                std_pos_m: 0.0,
                std_rot_rad: 0.0,
                tau: None,
            })
            .collect();
        Input {
            name: "poses.parquet".into(),
            df: codec::encode_dwell_poses(&poses, poses.first().map_or(0, |p| p.q.len())).unwrap(),
            schema: "poses".into(),
            recorded: true,
        }
    }

    #[test]
    fn a_poses_table_with_null_orientation_holds_points() {
        let pts = poses_table(None);
        assert_eq!(holds(&pts).unwrap(), Holds::Poses);
        assert!(codec::orientation_is_empty(&pts.df));
        let (data, frame) = decode_for(kinds::POINT, &pts, 2).unwrap();
        let Data::Points(set) = data else {
            panic!("points expected");
        };
        assert_eq!(
            (set.markers.clone(), set.poses.len(), frame),
            (vec![1], 3, PointFrame::Tracker)
        );
        assert_eq!(set.poses[2].points[0], Some(Vector3::new(3.0, 0.5, 0.25)));
        let e = decode_for(kinds::POSE, &pts, 2).unwrap_err().to_string();
        assert!(
            e.contains("hold no value in any row") && e.contains("use measurement = point"),
            "{e}"
        );
        // 6D poses still read as poses (their positions for kind point).
        let six = poses_table(Some([1.0, 0.0, 0.0, 0.0]));
        assert!(!codec::orientation_is_empty(&six.df));
        assert!(matches!(
            decode_for(kinds::POSE, &six, 2).unwrap().0,
            Data::Poses(_)
        ));
    }
}
