//! Sessions given as a table of already-extracted measurements (exported by another tool)
//! instead of raw logs: a `[measurements]` section in `session.toml` names the file (CSV or
//! Parquet), the joint columns in chain order with their unit, the position columns with
//! theirs and, for 6D measurements, the orientation — a quaternion (wxyz or xyzw), a rotation
//! matrix (9 columns, row-major) or roll-pitch-yaw with its convention. Rows are converted
//! to SI and checked (finite values, joint limits, unit quaternion, proper rotation, unique
//! pose ids); rejected rows go to the quarantine with a reason, like raw-log rows.
//!
//! Stages `ingest` and `poses` read such a session themselves (the pipeline is the same):
//! `ingest` writes the quarantine (and empty `joints` / `tracker` tables: there are no
//! streams; for kind `point` an empty `tracker_points` too), `poses` writes one pose per
//! accepted row and, for kind `point`, one point per row (`points`, marker 1, tracker frame).

use super::cells::{Cells, parse_cells};
use super::poses::{DwellPoint, DwellPose};
use super::source::RowSource;
use super::{AngleUnit, IngestError, LengthUnit, QuarantineRow, QuatOrder};
use crate::lie::Se3;
use crate::model::{JointKind, Model};
use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What each row measures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TableKind {
    /// Position and orientation of the tool frame (6D).
    #[default]
    Pose,
    /// Position of one point on the tool (one SMR or marker).
    Point,
}

/// Convention of roll-pitch-yaw angles (r, p, y).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RpyConvention {
    /// Rotations about the fixed x, y, z axes in that order: R = R_z(y) R_y(p) R_x(r) (URDF,
    /// ROS); the same as intrinsic z-y'-x''.
    #[serde(alias = "intrinsic_zyx")]
    ExtrinsicXyz,
    /// Rotations about the moving x, y', z'' axes: R = R_x(r) R_y(p) R_z(y).
    IntrinsicXyz,
}

/// How the orientation is given.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "format", rename_all = "lowercase", deny_unknown_fields)]
pub enum Orientation {
    Quaternion {
        columns: Vec<String>,
        order: QuatOrder,
    },
    /// R11, R12, R13, R21, …, R33.
    Matrix {
        columns: Vec<String>,
    },
    Rpy {
        columns: Vec<String>,
        unit: AngleUnit,
        convention: RpyConvention,
    },
}

/// The `[measurements]` section of a session file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasurementTable {
    /// File (CSV or Parquet), relative to the session folder.
    pub path: String,
    #[serde(default)]
    pub kind: TableKind,
    /// Column with the pose ids (default: the data row number).
    #[serde(default)]
    pub pose_id_column: Option<String>,
    /// One column per joint, in chain order (revolute joints in `angle_unit`, prismatic ones
    /// in `length_unit`).
    pub joints: Vec<String>,
    pub angle_unit: AngleUnit,
    pub length_unit: LengthUnit,
    /// The x, y, z columns of the measured position (measurement frame).
    pub position: Vec<String>,
    /// The orientation (kind `pose` only).
    #[serde(default)]
    pub orientation: Option<Orientation>,
    /// The joint torques measured with each pose (a torque-sensing arm), one column per
    /// joint in chain order, in N·m (N for a prismatic joint); none by default. A compliant
    /// model is loaded by these instead of the gravity torques of its inertias.
    #[serde(default)]
    pub torques: Vec<String>,
}

impl Orientation {
    fn columns(&self) -> &[String] {
        match self {
            Orientation::Quaternion { columns, .. }
            | Orientation::Matrix { columns }
            | Orientation::Rpy { columns, .. } => columns,
        }
    }

    /// The rotation of a row's orientation values, or the quarantine reason.
    fn rotation(&self, v: &[f64]) -> Result<Matrix3<f64>, &'static str> {
        match self {
            Orientation::Quaternion { order, .. } => {
                let q = match order {
                    QuatOrder::Wxyz => [v[0], v[1], v[2], v[3]],
                    QuatOrder::Xyzw => [v[3], v[0], v[1], v[2]],
                };
                let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
                if (norm - 1.0).abs() > 1e-3 {
                    return Err("quaternion_norm");
                }
                Ok(Se3::from_quat_wxyz(q.map(|x| x / norm), Vector3::zeros()).rot)
            }
            Orientation::Matrix { .. } => {
                let r = Matrix3::from_row_slice(v);
                let orthonormal = (r.transpose() * r - Matrix3::identity()).abs().max() <= 1e-3;
                if !orthonormal || r.determinant() <= 0.0 {
                    return Err("rotation_not_proper");
                }
                Ok(crate::geometry::project_so3(&r))
            }
            Orientation::Rpy { unit, convention, .. } => {
                let a = |x: f64| match unit {
                    AngleUnit::Deg => x.to_radians(),
                    AngleUnit::Rad => x,
                };
                let (rx, ry, rz) = (
                    Rotation3::from_axis_angle(&Vector3::x_axis(), a(v[0])),
                    Rotation3::from_axis_angle(&Vector3::y_axis(), a(v[1])),
                    Rotation3::from_axis_angle(&Vector3::z_axis(), a(v[2])),
                );
                Ok(match convention {
                    RpyConvention::ExtrinsicXyz => rz * ry * rx,
                    RpyConvention::IntrinsicXyz => rx * ry * rz,
                }
                .into_inner())
            }
        }
    }

    fn width(&self) -> usize {
        match self {
            Orientation::Quaternion { .. } => 4,
            Orientation::Matrix { .. } => 9,
            Orientation::Rpy { .. } => 3,
        }
    }
}

impl MeasurementTable {
    /// Checks what can be checked without the model (columns per kind).
    pub fn check(&self) -> Result<(), String> {
        if self.position.len() != 3 {
            return Err("[measurements] position needs 3 columns (x, y, z)".into());
        }
        match (self.kind, &self.orientation) {
            (TableKind::Pose, None) => Err(
                "[measurements] kind = \"pose\" needs an [measurements.orientation] (format = quaternion, matrix or rpy); a position-only table is kind = \"point\"".into(),
            ),
            (TableKind::Point, Some(_)) => Err("[measurements] kind = \"point\" takes no orientation".into()),
            (_, Some(o)) if o.columns().len() != o.width() => Err(format!(
                "[measurements.orientation] needs {} columns, {} given",
                o.width(),
                o.columns().len()
            )),
            _ => Ok(()),
        }
    }

    /// Checks the table against the model (one joint column per joint).
    pub fn check_model(&self, model: &Model) -> Result<(), String> {
        if self.joints.len() != model.n_joints() {
            return Err(format!(
                "[measurements] joints lists {} columns but the model {} has {} joints",
                self.joints.len(),
                model.name,
                model.n_joints()
            ));
        }
        if !self.torques.is_empty() && self.torques.len() != model.n_joints() {
            return Err(format!(
                "[measurements] torques lists {} columns but the model {} has {} joints: give one torque column per joint, in chain order, or none",
                self.torques.len(),
                model.name,
                model.n_joints()
            ));
        }
        Ok(())
    }
}

fn quarantine(src: &str, row: i64, column: &str, reason: &'static str, cells: &Cells) -> QuarantineRow {
    QuarantineRow {
        source: src.to_string(),
        row,
        column: column.to_string(),
        reason,
        raw: cells.join(","),
    }
}

/// Reads a measurement table: one pose per accepted row (tracker frame; orientation None for
/// points); rejected rows are added to `q`.
pub fn read_measurement_table(
    dir: &Path,
    cfg: &MeasurementTable,
    model: &Model,
    q: &mut Vec<QuarantineRow>,
) -> Result<Vec<DwellPose>, IngestError> {
    cfg.check()
        .and_then(|_| cfg.check_model(model))
        .map_err(IngestError::Config)?;
    let path = dir.join(&cfg.path);
    let src = cfg.path.clone();
    let mut rows = RowSource::open(&path, &src)?;
    let mut names: Vec<String> = cfg.joints.iter().chain(&cfg.position).cloned().collect();
    if let Some(o) = &cfg.orientation {
        names.extend(o.columns().iter().cloned());
    }
    let tau_at = names.len();
    names.extend(cfg.torques.iter().cloned());
    let idx: Vec<usize> = names
        .iter()
        .map(|c| rows.column_index(c, &path))
        .collect::<Result<_, _>>()?;
    let id_col = match &cfg.pose_id_column {
        Some(c) => Some(rows.column_index(c, &path)?),
        None => None,
    };
    let n = model.n_joints();
    let length = |x: f64| cfg.length_unit.to_m(x);
    let mut seen = std::collections::BTreeSet::new();
    let mut out = Vec::new();
    while let Some((row, cells)) = rows.next_row(q)? {
        let Some(v) = parse_cells(&cells, &idx, &names, &src, row, q) else {
            continue;
        };
        let pose_id = match id_col {
            Some(i) => match cells[i].parse::<i64>() {
                Ok(id) => id,
                Err(_) => {
                    q.push(quarantine(&src, row, &names_id(cfg), "unparsable", &cells));
                    continue;
                }
            },
            None => row,
        };
        let qv: Vec<f64> = model
            .joints
            .iter()
            .zip(&v[..n])
            .map(|(j, x)| match (j.kind, cfg.angle_unit) {
                (JointKind::Prismatic, _) => length(*x),
                (JointKind::Revolute, AngleUnit::Deg) => x.to_radians(),
                (JointKind::Revolute, AngleUnit::Rad) => *x,
            })
            .collect();
        if let Some(k) = (0..n).find(|&k| qv[k] < model.joints[k].lower || qv[k] > model.joints[k].upper) {
            q.push(quarantine(&src, row, &cfg.joints[k], "joint_limit", &cells));
            continue;
        }
        let rot = match &cfg.orientation {
            Some(o) => match o.rotation(&v[n + 3..]) {
                Ok(r) => Some(r),
                Err(reason) => {
                    q.push(quarantine(&src, row, &o.columns().join("/"), reason, &cells));
                    continue;
                }
            },
            None => None,
        };
        if !seen.insert(pose_id) {
            q.push(quarantine(&src, row, &names_id(cfg), "pose_id_duplicate", &cells));
            continue;
        }
        let pos = Vector3::new(length(v[n]), length(v[n + 1]), length(v[n + 2]));
        out.push(DwellPose {
            pose_id,
            t_start_ns: 0,
            t_end_ns: 0,
            q: qv,
            pos_m: pos,
            quat_wxyz: rot.map(|r| Se3::new(r, pos).quat_wxyz()),
            n_joint_samples: 1,
            n_tracker_samples: 1,
            std_pos_m: 0.0,
            std_rot_rad: 0.0,
            tau: (!cfg.torques.is_empty()).then(|| v[tau_at..].to_vec()),
        });
    }
    if out.len() < 3 {
        return Err(IngestError::Unusable {
            path: path.display().to_string(),
            message: format!("only {} usable measurements; see the quarantine table", out.len()),
        });
    }
    out.sort_by_key(|p| p.pose_id);
    Ok(out)
}

/// The points of a point table's poses (kind `point`, no orientation): one per pose, marker
/// 1, tracker frame, with the pose's joints and statistics (a `points` table).
pub fn points_of_rows(poses: &[DwellPose]) -> Vec<DwellPoint> {
    poses
        .iter()
        .map(|p| DwellPoint {
            pose_id: p.pose_id,
            marker: 1,
            t_start_ns: p.t_start_ns,
            t_end_ns: p.t_end_ns,
            q: p.q.clone(),
            pos_m: p.pos_m,
            n_tracker_samples: p.n_tracker_samples,
            std_pos_m: p.std_pos_m,
            tau: p.tau.clone(),
        })
        .collect()
}

fn names_id(cfg: &MeasurementTable) -> String {
    cfg.pose_id_column.clone().unwrap_or_else(|| "pose_id".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rot(o: &Orientation, v: &[f64]) -> Matrix3<f64> {
        o.rotation(v).unwrap()
    }

    #[test]
    fn orientations_agree_and_bad_ones_are_rejected() {
        let r = Rotation3::from_euler_angles(0.3, -0.4, 1.1).into_inner(); // Rz(1.1) Ry(-0.4) Rx(0.3)
        let q = Se3::new(r, Vector3::zeros()).quat_wxyz();
        let quat = Orientation::Quaternion {
            columns: vec![],
            order: QuatOrder::Xyzw,
        };
        assert!((rot(&quat, &[q[1], q[2], q[3], q[0]]) - r).abs().max() < 1e-12);
        let m = Orientation::Matrix { columns: vec![] };
        let flat: Vec<f64> = (0..3).flat_map(|i| (0..3).map(move |j| r[(i, j)])).collect();
        assert!((rot(&m, &flat) - r).abs().max() < 1e-12);
        let rpy = |convention| Orientation::Rpy {
            columns: vec![],
            unit: AngleUnit::Deg,
            convention,
        };
        let deg = [0.3f64.to_degrees(), (-0.4f64).to_degrees(), 1.1f64.to_degrees()];
        assert!((rot(&rpy(RpyConvention::ExtrinsicXyz), &deg) - r).abs().max() < 1e-12);
        let intrinsic = rot(&rpy(RpyConvention::IntrinsicXyz), &deg);
        assert!((intrinsic - r).abs().max() > 1e-3, "the two conventions differ");
        let mut mirrored = flat.clone();
        for x in &mut mirrored[6..] {
            *x = -*x;
        }
        assert_eq!(m.rotation(&mirrored), Err("rotation_not_proper"));
        let wxyz = Orientation::Quaternion {
            columns: vec![],
            order: QuatOrder::Wxyz,
        };
        assert_eq!(wxyz.rotation(&[1.0, 0.1, 0.0, 0.0]), Err("quaternion_norm"));
    }
}
