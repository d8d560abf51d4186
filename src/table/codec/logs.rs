//! Logs and their products ↔ tables: `joints`, `tracker`, `quarantine`, `poses`.

use super::{col_f64, col_i64};
use crate::ingest::poses::DwellPose;
use crate::ingest::{Joints, QuarantineRow, Tracker};
use crate::schema;
use crate::table::{
    TableError, f64_column, f64_values, for_each_i64, for_kept_f64, frame_from, i64_column, i64_values,
    io_err, take_column, validate,
};
use nalgebra::Vector3;
use polars::prelude::*;
use std::path::Path;

fn opt_f64(name: &str, v: Vec<Option<f64>>) -> Column {
    Column::new(name.into(), v)
}

/// `joints` table (consumes the columns).
pub fn encode_joints(j: Joints) -> Result<DataFrame, TableError> {
    let mut cols = vec![col_i64("t_ns", j.t_ns)];
    for (i, q) in j.q.into_iter().enumerate() {
        cols.push(col_f64(&format!("q_{}", i + 1), q));
    }
    cols.push(col_i64("source_row", j.source_row));
    frame_from(cols)
}

/// Joints from a `joints` table (consumed: each column is freed once copied, so the peak
/// holds the table and one column more).
pub fn decode_joints(mut df: DataFrame, n_joints: usize, path: &Path) -> Result<Joints, TableError> {
    validate(&df, schema::get("joints")?, n_joints, path)?;
    let mut i64s = |name: &str| i64_values(&take_column(&mut df, name, path)?, name, path);
    let (t_ns, source_row) = (i64s("t_ns")?, i64s("source_row")?);
    let q = (1..=n_joints)
        .map(|i| {
            let name = format!("q_{i}");
            f64_values(&take_column(&mut df, &name, path)?, &name, path)
        })
        .collect::<Result<_, _>>()?;
    Ok(Joints { t_ns, source_row, q })
}

/// The rows of the `tracker` table in order of (time, source row): index k < n for valid
/// sample k, n + i for flagged sample i (n valid samples). The valid samples are sorted (ingest
/// keeps strictly increasing times), so the flagged ones are sorted and merged in — the
/// order a stable sort of valid then flagged samples by (time, row) gives, ties to the valid
/// one; unsorted valid samples are sorted like that.
fn tracker_row_order(t: &Tracker) -> Vec<usize> {
    let n = t.t_ns.len();
    let key = |k: usize| {
        if k < n {
            (t.t_ns[k], t.source_row[k])
        } else {
            (t.invalid_t_ns[k - n], t.invalid_source_row[k - n])
        }
    };
    let total = n + t.invalid_t_ns.len();
    if !(1..n).all(|k| key(k - 1) <= key(k)) {
        let mut order: Vec<usize> = (0..total).collect();
        order.sort_by_key(|&k| key(k));
        return order;
    }
    let mut flagged: Vec<usize> = (n..total).collect();
    flagged.sort_by_key(|&k| key(k));
    let mut order = Vec::with_capacity(total);
    let (mut v, mut f) = (0, 0);
    while v < n || f < flagged.len() {
        if f == flagged.len() || (v < n && key(v) <= key(flagged[f])) {
            order.push(v);
            v += 1;
        } else {
            order.push(flagged[f]);
            f += 1;
        }
    }
    order
}

/// A nullable f64 column from its values and the validity of the rows (no validity mask when
/// every row is valid, as the builder of `Vec<Option<f64>>` gives).
fn masked_f64(name: &str, values: Vec<f64>, valid: &BooleanChunked, all_valid: bool) -> Column {
    let mask = (!all_valid)
        .then(|| valid.downcast_iter().next().map(|a| a.values().clone()))
        .flatten();
    Float64Chunked::from_vec_validity(name.into(), values, mask).into_column()
}

/// `tracker` table: valid samples and flagged ones (valid = false, null values), by time.
pub fn encode_tracker(t: &Tracker) -> Result<DataFrame, TableError> {
    let n = t.t_ns.len();
    let order = tracker_row_order(t);
    let valid = BooleanChunked::from_iter_values("valid".into(), order.iter().map(|&k| k < n));
    let all_valid = order.len() == n;
    let pos = |ax: usize| -> Vec<f64> {
        order
            .iter()
            .map(|&k| if k < n { t.pos_m[k][ax] } else { 0.0 })
            .collect()
    };
    let quat = |c: usize| -> Column {
        let name = ["qw", "qx", "qy", "qz"][c];
        match &t.quat_wxyz {
            Some(q) => {
                let v = order.iter().map(|&k| if k < n { q[k][c] } else { 0.0 }).collect();
                masked_f64(name, v, &valid, all_valid)
            }
            None => opt_f64(name, vec![None; order.len()]),
        }
    };
    let times_rows = || {
        let t_ns = order
            .iter()
            .map(|&k| if k < n { t.t_ns[k] } else { t.invalid_t_ns[k - n] })
            .collect();
        let rows = order
            .iter()
            .map(|&k| {
                if k < n {
                    t.source_row[k]
                } else {
                    t.invalid_source_row[k - n]
                }
            })
            .collect();
        (col_i64("t_ns", t_ns), col_i64("source_row", rows))
    };
    let axis = |ax: usize| masked_f64(["x_m", "y_m", "z_m"][ax], pos(ax), &valid, all_valid);
    // Two halves of the columns on the rayon pool (each column a plain copy: the same table
    // whatever the thread count).
    let (((t_ns, rows), x), ([y, z], [qw, qx, qy, qz])) = rayon::join(
        || rayon::join(times_rows, || axis(0)),
        || rayon::join(|| [1, 2].map(axis), || [0, 1, 2, 3].map(quat)),
    );
    frame_from(vec![
        t_ns,
        x,
        y,
        z,
        qw,
        qx,
        qy,
        qz,
        valid.clone().into_column(),
        rows,
    ])
}

/// Tracker samples from a `tracker` table (consumed: each column is freed once decoded, to
/// keep the peak memory low).
pub fn decode_tracker(mut df: DataFrame, path: &Path) -> Result<Tracker, TableError> {
    validate(&df, schema::get("tracker")?, 0, path)?;
    let valid: Vec<bool> = {
        let c = take_column(&mut df, "valid", path)?;
        let b = c.bool().map_err(|e| io_err(path, e))?;
        b.iter().map(|v| v.unwrap_or(false)).collect()
    };
    let n_valid = valid.iter().filter(|&&v| v).count();
    let mut out = Tracker {
        t_ns: Vec::with_capacity(n_valid),
        source_row: Vec::with_capacity(n_valid),
        ..Tracker::default()
    };
    // Times and rows split into valid and flagged samples straight from the columns (a
    // table's columns are all as long as `valid`).
    let mut split = |name: &str, ok: &mut Vec<i64>, flagged: &mut Vec<i64>| {
        let col = take_column(&mut df, name, path)?;
        for_each_i64(&col, name, path, |k, v| match valid.get(k) {
            Some(true) => ok.push(v),
            _ => flagged.push(v),
        })
    };
    split("t_ns", &mut out.t_ns, &mut out.invalid_t_ns)?;
    split("source_row", &mut out.source_row, &mut out.invalid_source_row)?;
    out.pos_m = vec![Vector3::zeros(); n_valid];
    for (c, name) in ["x_m", "y_m", "z_m"].into_iter().enumerate() {
        let col = take_column(&mut df, name, path)?;
        for_kept_f64(&col, &valid, path, "a valid sample has no position", |i, v| {
            out.pos_m[i][c] = v
        })?;
    }
    // Orientation when any valid sample has one (then every valid sample needs it).
    let qw = take_column(&mut df, "qw", path)?;
    let has_quat = qw
        .is_not_null()
        .iter()
        .zip(&valid)
        .any(|(q, &v)| v && q == Some(true));
    if has_quat {
        let mut quats = vec![[0.0; 4]; n_valid];
        for (c, name) in ["qw", "qx", "qy", "qz"].into_iter().enumerate() {
            let col = if c == 0 {
                qw.clone()
            } else {
                take_column(&mut df, name, path)?
            };
            for_kept_f64(&col, &valid, path, "a valid sample has no orientation", |i, v| {
                quats[i][c] = v
            })?;
        }
        out.quat_wxyz = Some(quats);
    }
    Ok(out)
}

/// `quarantine` table.
pub fn encode_quarantine(q: &[QuarantineRow]) -> Result<DataFrame, TableError> {
    let s = |f: fn(&QuarantineRow) -> String| q.iter().map(f).collect::<Vec<String>>();
    frame_from(vec![
        Column::new("source".into(), s(|r| r.source.clone())),
        col_i64("row", q.iter().map(|r| r.row).collect()),
        Column::new("column".into(), s(|r| r.column.clone())),
        Column::new("reason".into(), s(|r| r.reason.to_string())),
        Column::new("raw".into(), s(|r| r.raw.clone())),
    ])
}

/// `poses` table of a model with `n_joints` joints (its q columns even when no dwell gave a
/// pose, so an empty table still has the schema).
pub fn encode_dwell_poses(p: &[DwellPose], n_joints: usize) -> Result<DataFrame, TableError> {
    let n = n_joints;
    let mut cols = vec![
        col_i64("pose_id", p.iter().map(|x| x.pose_id).collect()),
        col_i64("t_start_ns", p.iter().map(|x| x.t_start_ns).collect()),
        col_i64("t_end_ns", p.iter().map(|x| x.t_end_ns).collect()),
    ];
    for i in 0..n {
        cols.push(col_f64(
            &format!("q_{}", i + 1),
            p.iter().map(|x| x.q[i]).collect(),
        ));
    }
    for (ax, name) in ["x_m", "y_m", "z_m"].iter().enumerate() {
        cols.push(col_f64(name, p.iter().map(|x| x.pos_m[ax]).collect()));
    }
    for (c, name) in ["qw", "qx", "qy", "qz"].iter().enumerate() {
        cols.push(opt_f64(
            name,
            p.iter().map(|x| x.quat_wxyz.map(|q| q[c])).collect(),
        ));
    }
    cols.push(col_i64(
        "n_joint_samples",
        p.iter().map(|x| x.n_joint_samples as i64).collect(),
    ));
    cols.push(col_i64(
        "n_tracker_samples",
        p.iter().map(|x| x.n_tracker_samples as i64).collect(),
    ));
    cols.push(col_f64("std_pos_m", p.iter().map(|x| x.std_pos_m).collect()));
    cols.push(col_f64("std_rot_rad", p.iter().map(|x| x.std_rot_rad).collect()));
    cols.extend(crate::table::torque_columns(every_tau(p.iter().map(|x| &x.tau))));
    frame_from(cols)
}

/// The torques of every row when each has them (the optional `tau_{i}` columns), else None.
pub(crate) fn every_tau<'a>(taus: impl Iterator<Item = &'a Option<Vec<f64>>>) -> Option<Vec<&'a [f64]>> {
    let v: Option<Vec<&[f64]>> = taus.map(|t| t.as_deref()).collect();
    v.filter(|v| !v.is_empty())
}

/// Dwell poses from a `poses` table (orientation None where the tracker measured none).
pub fn decode_dwell_poses(
    df: &DataFrame,
    n_joints: usize,
    path: &Path,
) -> Result<Vec<DwellPose>, TableError> {
    validate(df, schema::get("poses")?, n_joints, path)?;
    let ids = i64_column(df, "pose_id", path)?;
    let (t0, t1) = (
        i64_column(df, "t_start_ns", path)?,
        i64_column(df, "t_end_ns", path)?,
    );
    let qs = crate::table::joint_matrix(df, n_joints, path)?;
    let (x, y, z) = (
        f64_column(df, "x_m", path)?,
        f64_column(df, "y_m", path)?,
        f64_column(df, "z_m", path)?,
    );
    let opt = |name: &str| -> Result<Vec<Option<f64>>, TableError> {
        let c = df.column(name).map_err(|e| io_err(path, e))?;
        let c = c.cast(&DataType::Float64).map_err(|e| io_err(path, e))?;
        Ok(c.f64().map_err(|e| io_err(path, e))?.iter().collect())
    };
    let quat: Vec<Vec<Option<f64>>> = ["qw", "qx", "qy", "qz"]
        .iter()
        .map(|n| opt(n))
        .collect::<Result<_, _>>()?;
    let (nj, nt) = (
        i64_column(df, "n_joint_samples", path)?,
        i64_column(df, "n_tracker_samples", path)?,
    );
    let (sp, sr) = (
        f64_column(df, "std_pos_m", path)?,
        f64_column(df, "std_rot_rad", path)?,
    );
    let taus = crate::table::torque_matrix(df, n_joints, path)?;
    Ok((0..ids.len())
        .zip(qs)
        .map(|(k, q)| DwellPose {
            pose_id: ids[k],
            t_start_ns: t0[k],
            t_end_ns: t1[k],
            q,
            pos_m: Vector3::new(x[k], y[k], z[k]),
            quat_wxyz: match (quat[0][k], quat[1][k], quat[2][k], quat[3][k]) {
                (Some(w), Some(a), Some(b), Some(c)) => Some([w, a, b, c]),
                _ => None,
            },
            n_joint_samples: nj[k].max(0) as usize,
            n_tracker_samples: nt[k].max(0) as usize,
            std_pos_m: sp[k],
            std_rot_rad: sr[k],
            tau: taus.as_ref().map(|t| t[k].clone()),
        })
        .collect())
}
