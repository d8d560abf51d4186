//! Joint vectors, poses and frames ↔ tables: `joint_poses`, `measured_poses` / `fk_poses`,
//! `frames`, `calibrated_frames`, `registration`, `gross_errors`.

use crate::identification::Measurement;
use crate::lie::Se3;
use crate::model::Model;
use crate::schema;
use crate::table::{
    TableError, bad, check_unique, f64_column, frame_from, i64_column, joint_matrix, torque_columns,
    torque_matrix, validate,
};
use nalgebra::Vector3;
use polars::prelude::*;
use std::path::Path;

fn f64_col(name: &str, v: Vec<f64>) -> Column {
    Column::new(name.into(), v)
}

/// The joint columns `q_1 … q_n` of `qs`.
fn joint_columns(qs: &[Vec<f64>]) -> Vec<Column> {
    let n = qs.first().map(|q| q.len()).unwrap_or(0);
    (0..n)
        .map(|i| f64_col(&format!("q_{}", i + 1), qs.iter().map(|q| q[i]).collect()))
        .collect()
}

/// Position and quaternion columns (`x_m, y_m, z_m, qw, qx, qy, qz`, or with a prefix and
/// `t` names for frames: `tx_m, …`).
fn pose_columns(poses: &[Se3], names: [&str; 7]) -> Vec<Column> {
    let quats: Vec<[f64; 4]> = poses.iter().map(|t| t.quat_wxyz()).collect();
    let mut cols = Vec::with_capacity(7);
    for (k, name) in names[..3].iter().enumerate() {
        cols.push(f64_col(name, poses.iter().map(|t| t.trans[k]).collect()));
    }
    for (k, name) in names[3..].iter().enumerate() {
        cols.push(f64_col(name, quats.iter().map(|q| q[k]).collect()));
    }
    cols
}

/// The farthest position a pose table may hold (m): a laser tracker measures to about 80 m.
pub const MAX_POSITION_M: f64 = 10_000.0;

const POSE: [&str; 7] = ["x_m", "y_m", "z_m", "qw", "qx", "qy", "qz"];
const FRAME: [&str; 7] = ["tx_m", "ty_m", "tz_m", "qw", "qx", "qy", "qz"];

/// Reads poses from position and quaternion columns; a quaternion far from unit norm is an
/// error naming the row (quaternions are normalised).
fn read_poses(df: &DataFrame, names: [&str; 7], path: &Path) -> Result<Vec<Se3>, TableError> {
    let c: Vec<Vec<f64>> = names
        .iter()
        .map(|n| f64_column(df, n, path))
        .collect::<Result<_, _>>()?;
    (0..df.height())
        .map(|r| {
            let q = [c[3][r], c[4][r], c[5][r], c[6][r]];
            let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            if (norm - 1.0).abs() > 1e-3 {
                return Err(bad(
                    path,
                    r,
                    names[3],
                    format!("quaternion (qw, qx, qy, qz) has norm {norm}, expected 1"),
                ));
            }
            let p = Vector3::new(c[0][r], c[1][r], c[2][r]);
            if p.norm() > MAX_POSITION_M {
                return Err(bad(
                    path,
                    r,
                    names[0],
                    format!(
                        "position ({}, {}, {}) is {:.3e} m from the origin (at most {MAX_POSITION_M} m): positions are in metres",
                        p.x,
                        p.y,
                        p.z,
                        p.norm()
                    ),
                ));
            }
            Ok(Se3::from_quat_wxyz(q, p))
        })
        .collect()
}

/// Joint vectors by pose (a `joint_poses` table).
#[derive(Clone, Debug, PartialEq)]
pub struct JointPoses {
    pub ids: Vec<i64>,
    pub qs: Vec<Vec<f64>>,
}

impl JointPoses {
    /// From any table with `pose_id, q_1 … q_n` (validated, unique ids).
    pub fn decode(df: &DataFrame, n_joints: usize, path: &Path) -> Result<Self, TableError> {
        validate(df, schema::get("joint_poses")?, n_joints, path)?;
        let ids = i64_column(df, "pose_id", path)?;
        check_unique(&ids, path)?;
        Ok(JointPoses {
            ids,
            qs: joint_matrix(df, n_joints, path)?,
        })
    }

    pub fn encode(&self) -> Result<DataFrame, TableError> {
        let mut cols = vec![Column::new("pose_id".into(), self.ids.clone())];
        cols.extend(joint_columns(&self.qs));
        frame_from(cols)
    }
}

/// Whether the orientation columns (`qw, qx, qy, qz`) of a poses-family table hold no value
/// in any row, and the table has rows: the `poses` table of a point session (kind `point`:
/// a measurement table of positions, or a point tracker) has the columns, every value null.
pub fn orientation_is_empty(df: &DataFrame) -> bool {
    let h = df.height();
    h > 0
        && POSE[3..]
            .iter()
            .all(|c| df.column(c).is_ok_and(|col| col.null_count() == h))
}

/// The `pose_id` column of any table of the `joint_poses` family, row by row (repeats kept:
/// a points table has one row per point of a pose).
pub fn decode_pose_ids(df: &DataFrame, path: &Path) -> Result<Vec<i64>, TableError> {
    // With no joints the family's schema is `pose_id` alone.
    validate(df, schema::get("joint_poses")?, 0, path)?;
    i64_column(df, "pose_id", path)
}

/// Measurements from a `measured_poses`-shaped table (validated, unique ids).
pub fn decode_measurements(
    df: &DataFrame,
    n_joints: usize,
    path: &Path,
) -> Result<Vec<Measurement>, TableError> {
    validate(df, schema::get("measured_poses")?, n_joints, path)?;
    let JointPoses { ids, qs } = JointPoses::decode(df, n_joints, path)?;
    let poses = read_poses(df, POSE, path)?;
    let mut taus = torque_matrix(df, n_joints, path)?.map(Vec::into_iter);
    Ok(ids
        .into_iter()
        .zip(qs)
        .zip(poses)
        .map(|((pose_id, q), t_meas)| Measurement {
            pose_id,
            q,
            t_meas,
            tau: taus.as_mut().and_then(|t| t.next()),
        })
        .collect())
}

/// An `fk_poses` / `measured_poses` table from ids, joint vectors and end poses.
pub fn encode_poses(ids: &[i64], qs: &[Vec<f64>], poses: &[Se3]) -> Result<DataFrame, TableError> {
    encode_poses_with_torques(ids, qs, poses, None)
}

/// A `measured_poses` table as [`encode_poses`], with the measured joint torques of each
/// pose (`tau_{i}`) when given.
pub fn encode_poses_with_torques(
    ids: &[i64],
    qs: &[Vec<f64>],
    poses: &[Se3],
    taus: Option<&[Vec<f64>]>,
) -> Result<DataFrame, TableError> {
    let mut cols = vec![Column::new("pose_id".into(), ids.to_vec())];
    cols.extend(joint_columns(qs));
    cols.extend(pose_columns(poses, POSE));
    cols.extend(torque_columns(
        taus.map(|t| t.iter().map(|v| v.as_slice()).collect()),
    ));
    frame_from(cols)
}

/// A `frames` table: every link frame (base frame) of every pose, frame = 1..n+1.
pub fn encode_link_frames(ids: &[i64], frames: &[Vec<Se3>]) -> Result<DataFrame, TableError> {
    let mut pid = Vec::new();
    let mut frame = Vec::new();
    let mut all = Vec::new();
    for (id, fs) in ids.iter().zip(frames) {
        for (k, t) in fs.iter().enumerate() {
            pid.push(*id);
            frame.push(k as i64 + 1);
            all.push(*t);
        }
    }
    let mut cols = vec![
        Column::new("pose_id".into(), pid),
        Column::new("frame".into(), frame),
    ];
    cols.extend(pose_columns(&all, POSE));
    frame_from(cols)
}

/// A `calibrated_frames` table: the model's local frames T_{i-1,i}(0).
pub fn encode_calibrated_frames(model: &Model) -> Result<DataFrame, TableError> {
    let f = &model.frames;
    let mut cols = vec![
        Column::new("frame".into(), (1..=f.len() as i64).collect::<Vec<_>>()),
        Column::new("name".into(), model.frame_names.clone()),
    ];
    cols.extend(pose_columns(f, FRAME));
    frame_from(cols)
}

/// The calibrated model: `nominal` with its frames replaced by a `calibrated_frames` table.
pub fn decode_calibrated_frames(nominal: &Model, df: &DataFrame, path: &Path) -> Result<Model, TableError> {
    validate(df, schema::get("calibrated_frames")?, nominal.n_joints(), path)?;
    let frames = read_poses(df, FRAME, path)?;
    if frames.len() != nominal.frames.len() {
        return Err(TableError::Io {
            path: path.display().to_string(),
            message: format!(
                "{} frames, but the model {} has {}",
                frames.len(),
                nominal.name,
                nominal.frames.len()
            ),
        });
    }
    let mut m = nominal.clone();
    m.frames = frames;
    m.name = format!("{}-calibrated", nominal.name);
    Ok(m)
}

/// The result of registering the measurement frame (one row of `registration`).
#[derive(Clone, Debug, PartialEq)]
pub struct Registration {
    pub n_poses: usize,
    /// T_base_tracker.
    pub t_base_tracker: Se3,
    pub rms_residual_m: f64,
    pub max_residual_m: f64,
    /// T_tool_meas: the measured frame in the model's tool frame (identity without offset).
    pub tool_offset: Se3,
}

impl Registration {
    pub fn encode(&self) -> Result<DataFrame, TableError> {
        let one = |name: &str, v: f64| f64_col(name, vec![v]);
        let (b, o) = (self.t_base_tracker, self.tool_offset);
        let (qb, qo) = (b.quat_wxyz(), o.quat_wxyz());
        frame_from(vec![
            Column::new("n_poses".into(), vec![self.n_poses as i64]),
            one("tx_m", b.trans.x),
            one("ty_m", b.trans.y),
            one("tz_m", b.trans.z),
            one("qw", qb[0]),
            one("qx", qb[1]),
            one("qy", qb[2]),
            one("qz", qb[3]),
            one("rms_residual_m", self.rms_residual_m),
            one("max_residual_m", self.max_residual_m),
            one("tool_tx_m", o.trans.x),
            one("tool_ty_m", o.trans.y),
            one("tool_tz_m", o.trans.z),
            one("tool_qw", qo[0]),
            one("tool_qx", qo[1]),
            one("tool_qy", qo[2]),
            one("tool_qz", qo[3]),
        ])
    }

    pub fn decode(df: &DataFrame, path: &Path) -> Result<Self, TableError> {
        validate(df, schema::get("registration")?, 0, path)?;
        let first = |c: &str| -> Result<f64, TableError> {
            f64_column(df, c, path)?
                .first()
                .copied()
                .ok_or_else(|| bad(path, 0, c, "the table has no row".into()))
        };
        let n = i64_column(df, "n_poses", path)?;
        let pose = |p: &str| -> Result<Se3, TableError> {
            let q = [
                first(&format!("{p}qw"))?,
                first(&format!("{p}qx"))?,
                first(&format!("{p}qy"))?,
                first(&format!("{p}qz"))?,
            ];
            let t = Vector3::new(
                first(&format!("{p}tx_m"))?,
                first(&format!("{p}ty_m"))?,
                first(&format!("{p}tz_m"))?,
            );
            Ok(Se3::from_quat_wxyz(q, t))
        };
        Ok(Registration {
            n_poses: n.first().copied().unwrap_or(0).max(0) as usize,
            t_base_tracker: pose("")?,
            rms_residual_m: first("rms_residual_m")?,
            max_residual_m: first("max_residual_m")?,
            tool_offset: pose("tool_")?,
        })
    }
}

/// One row of `gross_errors`: eq. (5)'s l and the pose deviation.
#[derive(Clone, Debug, PartialEq)]
pub struct GrossErrorRow {
    pub pose_id: i64,
    pub l: crate::lie::Twist,
    pub err_pos_m: f64,
    pub err_rot_rad: f64,
}

/// A `gross_errors` table.
pub fn encode_gross_errors(rows: &[GrossErrorRow]) -> Result<DataFrame, TableError> {
    let mut cols = vec![Column::new(
        "pose_id".into(),
        rows.iter().map(|r| r.pose_id).collect::<Vec<_>>(),
    )];
    for (c, n) in ["l_vx", "l_vy", "l_vz", "l_wx", "l_wy", "l_wz"]
        .iter()
        .enumerate()
    {
        cols.push(f64_col(n, rows.iter().map(|r| r.l[c]).collect()));
    }
    cols.push(f64_col("err_pos_m", rows.iter().map(|r| r.err_pos_m).collect()));
    cols.push(f64_col(
        "err_rot_rad",
        rows.iter().map(|r| r.err_rot_rad).collect(),
    ));
    frame_from(cols)
}
