//! Parameter covariance ↔ the `parameter_covariance` table (one row per pair of parameters),
//! and a robust calibration's pose weights → the `pose_weights` table.

use crate::measurement::uncertainty::NamedCovariance;
use crate::schema;
use crate::table::{TableError, f64_column_nan, frame_from, str_column, validate};
use nalgebra::DMatrix;
use polars::prelude::*;
use std::path::Path;

/// A `parameter_covariance` table: rows (i, j) for i, then j, in the parameters' order.
pub fn encode_parameter_covariance(c: &NamedCovariance) -> Result<DataFrame, TableError> {
    let m = c.names.len();
    let pairs = || (0..m).flat_map(move |i| (0..m).map(move |j| (i, j)));
    frame_from(vec![
        Column::new(
            "row".into(),
            pairs().map(|(i, _)| c.names[i].clone()).collect::<Vec<_>>(),
        ),
        Column::new(
            "col".into(),
            pairs().map(|(_, j)| c.names[j].clone()).collect::<Vec<_>>(),
        ),
        Column::new(
            "covariance".into(),
            pairs().map(|(i, j)| c.covariance[(i, j)]).collect::<Vec<f64>>(),
        ),
        Column::new("residual_pos_var_m2".into(), vec![c.position_variance; m * m]),
    ])
}

/// Reads a `parameter_covariance` table back: the parameters in the order of their first
/// appearance as `row`; every (row, col) pair must be there exactly once.
pub fn decode_parameter_covariance(df: &DataFrame, path: &Path) -> Result<NamedCovariance, TableError> {
    validate(df, schema::get("parameter_covariance")?, 0, path)?;
    let (rows, cols) = (str_column(df, "row", path)?, str_column(df, "col", path)?);
    let (cov, var) = (
        f64_column_nan(df, "covariance", path)?,
        f64_column_nan(df, "residual_pos_var_m2", path)?,
    );
    let mut names: Vec<String> = Vec::new();
    for r in &rows {
        if !names.contains(r) {
            names.push(r.clone());
        }
    }
    let m = names.len();
    let bad = |row: usize, column: &str, message: String| TableError::BadValue {
        path: path.display().to_string(),
        row: row + 1,
        column: column.into(),
        message,
    };
    if rows.len() != m * m {
        return Err(bad(
            rows.len().saturating_sub(1),
            "row",
            format!(
                "{} rows for {m} parameters: a covariance table has one row per pair ({}); write it with stage calibrate",
                rows.len(),
                m * m
            ),
        ));
    }
    let mut matrix = DMatrix::from_element(m, m, f64::NAN);
    let mut seen = vec![false; m * m];
    for k in 0..rows.len() {
        let i = names.iter().position(|n| *n == rows[k]).unwrap_or(0);
        let Some(j) = names.iter().position(|n| *n == cols[k]) else {
            return Err(bad(
                k,
                "col",
                format!("'{}' is not a parameter of any row", cols[k]),
            ));
        };
        if std::mem::replace(&mut seen[i * m + j], true) {
            return Err(bad(
                k,
                "col",
                format!("pair ({}, {}) appears twice", rows[k], cols[k]),
            ));
        }
        matrix[(i, j)] = cov[k];
    }
    Ok(NamedCovariance {
        names,
        covariance: matrix,
        position_variance: var.first().copied().unwrap_or(f64::NAN),
    })
}

/// A `pose_weights` table from (pose_id, weight, residual norm) and each pose's position
/// error, sorted by pose_id.
pub fn encode_pose_weights(weights: &[(i64, f64, f64)], err_pos_m: &[f64]) -> Result<DataFrame, TableError> {
    let mut rows: Vec<(i64, f64, f64, f64)> = weights
        .iter()
        .zip(err_pos_m)
        .map(|(&(id, w, e), &p)| (id, w, e, p))
        .collect();
    rows.sort_by_key(|r| r.0);
    frame_from(vec![
        Column::new("pose_id".into(), rows.iter().map(|r| r.0).collect::<Vec<_>>()),
        Column::new("weight".into(), rows.iter().map(|r| r.1).collect::<Vec<_>>()),
        Column::new(
            "residual_norm".into(),
            rows.iter().map(|r| r.2).collect::<Vec<_>>(),
        ),
        Column::new("err_pos_m".into(), rows.iter().map(|r| r.3).collect::<Vec<_>>()),
        Column::new(
            "weighted_down".into(),
            rows.iter().map(|r| r.1 < LOW_WEIGHT).collect::<Vec<_>>(),
        ),
    ])
}

/// A pose whose final IRLS weight is below this was treated as an outlier.
pub const LOW_WEIGHT: f64 = 0.5;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn covariance_round_trips_and_matches_its_schema() {
        let c = NamedCovariance {
            names: vec!["T_0_1.vx".into(), "T_1_2.wz".into(), "marker_3.mx".into()],
            covariance: DMatrix::from_fn(3, 3, |i, j| (1 + i + j) as f64 * 1e-8),
            position_variance: 4e-8,
        };
        let df = encode_parameter_covariance(&c).unwrap();
        let s = schema::get("parameter_covariance").unwrap();
        let want: Vec<String> = s.columns(0).iter().map(|c| c.name.clone()).collect();
        let got: Vec<String> = df.get_column_names().iter().map(|c| c.to_string()).collect();
        assert_eq!(got, want);
        assert_eq!(
            decode_parameter_covariance(&df, Path::new("c.parquet")).unwrap(),
            c
        );
        let short = df.slice(0, 8);
        let e = decode_parameter_covariance(&short, Path::new("c.parquet")).unwrap_err();
        assert!(
            e.to_string()
                .contains("c.parquet: row 8, column 'row': 8 rows for 3 parameters"),
            "{e}"
        );
    }

    #[test]
    fn pose_weights_are_sorted_and_flag_low_weights() {
        let df = encode_pose_weights(&[(7, 0.2, 3.0), (3, 1.0, 0.5)], &[2e-3, 1e-4]).unwrap();
        let s = schema::get("pose_weights").unwrap();
        validate(&df, s, 0, Path::new("w")).unwrap();
        let ids: Vec<Option<i64>> = df.column("pose_id").unwrap().i64().unwrap().iter().collect();
        assert_eq!(ids, [Some(3), Some(7)]);
        let low: Vec<Option<bool>> = df
            .column("weighted_down")
            .unwrap()
            .bool()
            .unwrap()
            .iter()
            .collect();
        assert_eq!(low, [Some(false), Some(true)]);
    }
}
