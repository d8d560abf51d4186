//! Planning tables: `plan_candidates`, `plan`, `plan_parameters`, `plan_grid`.

use super::col_f64;
use crate::plan::constraints::{Reason, Sight};
use crate::schema;
use crate::table::{TableError, bool_column, f64_column, frame_from, i64_column, joint_matrix, validate};
use polars::prelude::*;
use std::path::Path;

fn joint_columns(qs: &[&Vec<f64>], n: usize) -> Vec<Column> {
    (0..n)
        .map(|i| col_f64(&format!("q_{}", i + 1), qs.iter().map(|q| q[i]).collect()))
        .collect()
}

/// A `plan_candidates` table: every sample with its sight and verdict.
pub fn encode_candidates(samples: &[(Vec<f64>, Sight)], n_joints: usize) -> Result<DataFrame, TableError> {
    let qs: Vec<&Vec<f64>> = samples.iter().map(|s| &s.0).collect();
    let f = |g: fn(&Sight) -> f64| samples.iter().map(|s| g(&s.1)).collect::<Vec<f64>>();
    let mut cols = vec![Column::new(
        "pose_id".into(),
        (0..samples.len() as i64).collect::<Vec<_>>(),
    )];
    cols.extend(joint_columns(&qs, n_joints));
    cols.extend([
        col_f64("x_m", f(|s| s.target_m.x)),
        col_f64("y_m", f(|s| s.target_m.y)),
        col_f64("z_m", f(|s| s.target_m.z)),
        col_f64("distance_m", f(|s| s.distance_m)),
        col_f64("elevation_rad", f(|s| s.elevation_rad)),
        col_f64("incidence_rad", f(|s| s.incidence_rad)),
        Column::new(
            "accepted".into(),
            samples
                .iter()
                .map(|s| s.1.reason == Reason::Ok)
                .collect::<Vec<bool>>(),
        ),
        Column::new(
            "reason".into(),
            samples
                .iter()
                .map(|s| s.1.reason.name().to_string())
                .collect::<Vec<_>>(),
        ),
    ]);
    frame_from(cols)
}

/// One planned visit.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanRow {
    pub order: i64,
    pub pose_id: i64,
    pub q: Vec<f64>,
    pub move_s: f64,
    pub arrive_s: f64,
    pub dwell_s: f64,
}

/// A `plan` table.
pub fn encode_plan(rows: &[PlanRow]) -> Result<DataFrame, TableError> {
    let n = rows.first().map(|r| r.q.len()).unwrap_or(0);
    let qs: Vec<&Vec<f64>> = rows.iter().map(|r| &r.q).collect();
    let mut cols = vec![
        Column::new("order".into(), rows.iter().map(|r| r.order).collect::<Vec<_>>()),
        Column::new(
            "pose_id".into(),
            rows.iter().map(|r| r.pose_id).collect::<Vec<_>>(),
        ),
    ];
    cols.extend(joint_columns(&qs, n));
    cols.extend([
        col_f64("move_s", rows.iter().map(|r| r.move_s).collect()),
        col_f64("arrive_s", rows.iter().map(|r| r.arrive_s).collect()),
        col_f64("dwell_s", rows.iter().map(|r| r.dwell_s).collect()),
    ]);
    frame_from(cols)
}

/// The rows of a `plan` table, in visiting order.
pub fn decode_plan(df: &DataFrame, n_joints: usize, path: &Path) -> Result<Vec<PlanRow>, TableError> {
    validate(df, schema::get("plan")?, n_joints, path)?;
    let (order, ids) = (i64_column(df, "order", path)?, i64_column(df, "pose_id", path)?);
    let qs = joint_matrix(df, n_joints, path)?;
    let (m, a, d) = (
        f64_column(df, "move_s", path)?,
        f64_column(df, "arrive_s", path)?,
        f64_column(df, "dwell_s", path)?,
    );
    let mut rows: Vec<PlanRow> = (0..df.height())
        .zip(qs)
        .map(|(k, q)| PlanRow {
            order: order[k],
            pose_id: ids[k],
            q,
            move_s: m[k],
            arrive_s: a[k],
            dwell_s: d[k],
        })
        .collect();
    rows.sort_by_key(|r| r.order);
    Ok(rows)
}

/// A `plan_parameters` table: (name, frame 1-based, component, std).
pub fn encode_plan_parameters(rows: &[(String, i64, String, f64)]) -> Result<DataFrame, TableError> {
    frame_from(vec![
        Column::new(
            "name".into(),
            rows.iter().map(|r| r.0.clone()).collect::<Vec<_>>(),
        ),
        Column::new("frame".into(), rows.iter().map(|r| r.1).collect::<Vec<_>>()),
        Column::new(
            "component".into(),
            rows.iter().map(|r| r.2.clone()).collect::<Vec<_>>(),
        ),
        col_f64("std", rows.iter().map(|r| r.3).collect()),
    ])
}

/// One test pose of `plan_grid`.
#[derive(Clone, Debug, PartialEq)]
pub struct GridRow {
    pub pose_id: i64,
    pub pos_m: [f64; 3],
    pub sigma_pos_m: f64,
    pub selected: bool,
}

/// A `plan_grid` table.
pub fn encode_grid(rows: &[GridRow]) -> Result<DataFrame, TableError> {
    let p = |k: usize| rows.iter().map(|r| r.pos_m[k]).collect::<Vec<f64>>();
    frame_from(vec![
        Column::new(
            "pose_id".into(),
            rows.iter().map(|r| r.pose_id).collect::<Vec<_>>(),
        ),
        col_f64("x_m", p(0)),
        col_f64("y_m", p(1)),
        col_f64("z_m", p(2)),
        col_f64("sigma_pos_m", rows.iter().map(|r| r.sigma_pos_m).collect()),
        Column::new(
            "selected".into(),
            rows.iter().map(|r| r.selected).collect::<Vec<bool>>(),
        ),
    ])
}

/// The accepted flags of a `plan_candidates` table.
pub fn decode_accepted(df: &DataFrame, path: &Path) -> Result<Vec<bool>, TableError> {
    bool_column(df, "accepted", path)
}
