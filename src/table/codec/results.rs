//! Results ↔ tables: `calibration_iterations`, `parameters`, `selection`,
//! `selection_history`, `verification`, `verification_summary`, `paper_table1`,
//! `run_summary`, `sessions`.

use super::col_f64;
use crate::identification::{DeviationSummary, PoseDeviation};
use crate::measurement::solve::lm::Status;
use crate::measurement::unknowns::component_name;
use crate::measurement::{IterationRecord, ParameterEstimate};
use crate::schema;
use crate::select::{GenerationRecord, Selection};
use crate::table::{
    TableError, f64_column, f64_column_nan, frame_from, i64_column, io_err, str_column, validate,
};
use polars::prelude::*;
use std::path::Path;

fn col_str(name: &str, v: Vec<String>) -> Column {
    Column::new(name.into(), v)
}

/// A `calibration_iterations` table.
pub fn encode_iterations(its: &[IterationRecord]) -> Result<DataFrame, TableError> {
    let f = |g: fn(&IterationRecord) -> f64| its.iter().map(g).collect::<Vec<f64>>();
    frame_from(vec![
        Column::new(
            "iteration".into(),
            its.iter().map(|r| r.iteration as i64).collect::<Vec<_>>(),
        ),
        col_f64("mean_pos_err_m", f(|r| r.summary.mean_pos_m)),
        col_f64("rms_pos_err_m", f(|r| r.summary.rms_pos_m)),
        col_f64("max_pos_err_m", f(|r| r.summary.max_pos_m)),
        col_f64("mean_rot_err_rad", f(|r| r.summary.mean_rot_rad)),
        col_f64("rms_rot_err_rad", f(|r| r.summary.rms_rot_rad)),
        col_f64("max_rot_err_rad", f(|r| r.summary.max_rot_rad)),
        col_f64("step_norm", f(|r| r.step_norm)),
        col_f64("condition_number", f(|r| r.condition_number)),
        col_f64("cost", f(|r| r.cost)),
        col_f64("gradient", f(|r| r.gradient)),
        col_f64("damping", f(|r| r.damping)),
        col_str(
            "status",
            its.iter()
                .map(|r| r.status.map_or("step", |s| s.name()).to_string())
                .collect(),
        ),
        col_str(
            "stop_test",
            its.iter()
                .map(|r| r.status.map_or("", |s| s.test_name()).to_string())
                .collect(),
        ),
    ])
}

/// Iteration records from a `calibration_iterations` table.
pub fn decode_iterations(df: &DataFrame, path: &Path) -> Result<Vec<IterationRecord>, TableError> {
    validate(df, schema::get("calibration_iterations")?, 0, path)?;
    let it = i64_column(df, "iteration", path)?;
    let c: Vec<Vec<f64>> = [
        "mean_pos_err_m",
        "rms_pos_err_m",
        "max_pos_err_m",
        "mean_rot_err_rad",
        "rms_rot_err_rad",
        "max_rot_err_rad",
        "step_norm",
        "condition_number",
        "cost",
        "gradient",
        "damping",
    ]
    .iter()
    .map(|n| f64_column_nan(df, n, path))
    .collect::<Result<_, _>>()?;
    let (status, test) = (
        str_column(df, "status", path)?,
        str_column(df, "stop_test", path)?,
    );
    Ok((0..it.len())
        .map(|k| IterationRecord {
            iteration: it[k].max(0) as usize,
            summary: DeviationSummary {
                n_poses: 0,
                mean_pos_m: c[0][k],
                rms_pos_m: c[1][k],
                max_pos_m: c[2][k],
                mean_rot_rad: c[3][k],
                rms_rot_rad: c[4][k],
                max_rot_rad: c[5][k],
            },
            step_norm: c[6][k],
            condition_number: c[7][k],
            cost: c[8][k],
            gradient: c[9][k],
            damping: c[10][k],
            status: Status::parse(&status[k], &test[k]),
        })
        .collect())
}

/// A `parameters` table.
pub fn encode_parameters(ps: &[ParameterEstimate]) -> Result<DataFrame, TableError> {
    frame_from(vec![
        col_str("name", ps.iter().map(|p| p.name.clone()).collect()),
        Column::new(
            "frame".into(),
            ps.iter().map(|p| p.frame as i64 + 1).collect::<Vec<_>>(),
        ),
        col_str(
            "component",
            ps.iter()
                .map(|p| component_name(p.component).to_string())
                .collect(),
        ),
        col_f64("value", ps.iter().map(|p| p.value).collect()),
        col_f64("std", ps.iter().map(|p| p.std).collect()),
    ])
}

/// A `selection` table: one row per chosen pose, sorted by pose_id; `contributions` are
/// (contribution, rank) in the order of `sel.set`.
pub fn encode_selection(
    sel: &Selection,
    pose_ids: &[i64],
    contributions: &[(f64, usize)],
) -> Result<DataFrame, TableError> {
    let n = sel.set.len();
    let mut rows: Vec<(i64, usize, f64)> = sel
        .set
        .iter()
        .zip(contributions)
        .map(|(&p, &(c, r))| (pose_ids[p], r, c))
        .collect();
    rows.sort_by_key(|r| r.0);
    frame_from(vec![
        Column::new("pose_id".into(), rows.iter().map(|r| r.0).collect::<Vec<_>>()),
        Column::new("rank".into(), rows.iter().map(|r| r.1 as i64).collect::<Vec<_>>()),
        col_f64("contribution", rows.iter().map(|r| r.2).collect()),
        col_str("index", vec![sel.index.name().to_string(); n]),
        col_str("index_label", vec![sel.index.paper_label().to_string(); n]),
        col_f64("index_value", vec![sel.value; n]),
        col_str("strategy", vec![sel.strategy.to_string(); n]),
    ])
}

/// The chosen pose ids of a `selection` table, with the index name and value.
#[derive(Clone, Debug, PartialEq)]
pub struct SelectedSet {
    pub pose_ids: Vec<i64>,
    pub index: String,
    pub index_value: f64,
}

impl SelectedSet {
    pub fn decode(df: &DataFrame, path: &Path) -> Result<Self, TableError> {
        validate(df, schema::get("selection")?, 0, path)?;
        let v = f64_column(df, "index_value", path)?;
        Ok(SelectedSet {
            pose_ids: i64_column(df, "pose_id", path)?,
            index: str_column(df, "index", path)?
                .into_iter()
                .next()
                .unwrap_or_default(),
            index_value: v.first().copied().unwrap_or(f64::NAN),
        })
    }
}

/// A `selection_history` table; without `elapsed` its `elapsed_s` column is null (pipeline
/// tables are deterministic).
pub fn encode_history(h: &[GenerationRecord], elapsed: bool) -> Result<DataFrame, TableError> {
    let mut df = frame_from(vec![
        Column::new(
            "generation".into(),
            h.iter().map(|r| r.generation as i64).collect::<Vec<_>>(),
        ),
        col_f64("best", h.iter().map(|r| r.best).collect()),
        col_f64("mean", h.iter().map(|r| r.mean).collect()),
        col_f64("worst", h.iter().map(|r| r.worst).collect()),
        Column::new(
            "evaluations".into(),
            h.iter().map(|r| r.evaluations as i64).collect::<Vec<_>>(),
        ),
        col_f64("elapsed_s", h.iter().map(|r| r.elapsed_s).collect()),
    ])?;
    if !elapsed {
        let nulls = Float64Chunked::full_null("elapsed_s".into(), df.height());
        df.with_column(Column::from(nulls.into_series()))
            .map_err(|e| io_err(Path::new("<selection_history>"), e))?;
    }
    Ok(df)
}

/// One row of `verification`: a pose's deviation under the nominal and calibrated models.
#[derive(Clone, Debug, PartialEq)]
pub struct VerificationRow {
    pub pose_id: i64,
    pub set: String,
    pub nominal: PoseDeviation,
    pub calibrated: PoseDeviation,
    /// Predicted 1σ position uncertainty σ_P of the calibrated model at the pose (m); NaN
    /// without a parameter covariance.
    pub calibrated_pos_std_m: f64,
}

/// A `verification` table.
pub fn encode_verification(rows: &[VerificationRow]) -> Result<DataFrame, TableError> {
    let f = |g: fn(&VerificationRow) -> f64| rows.iter().map(g).collect::<Vec<f64>>();
    frame_from(vec![
        Column::new(
            "pose_id".into(),
            rows.iter().map(|r| r.pose_id).collect::<Vec<_>>(),
        ),
        col_str("set", rows.iter().map(|r| r.set.clone()).collect()),
        col_f64("nominal_err_pos_m", f(|r| r.nominal.pos_m)),
        col_f64("nominal_err_rot_rad", f(|r| r.nominal.rot_rad)),
        col_f64("calibrated_err_pos_m", f(|r| r.calibrated.pos_m)),
        col_f64("calibrated_err_rot_rad", f(|r| r.calibrated.rot_rad)),
        col_f64("calibrated_pos_std_m", f(|r| r.calibrated_pos_std_m)),
    ])
}

/// How well a set's errors sit inside their predicted error bars: the mean predicted σ_P and
/// the fraction of poses whose position error is at most 2σ_P. NaN without a parameter
/// covariance, and for the nominal model (it has no error bar).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorBar {
    pub mean_pos_std_m: f64,
    pub within_2sigma: f64,
}

impl ErrorBar {
    pub const NONE: ErrorBar = ErrorBar {
        mean_pos_std_m: f64::NAN,
        within_2sigma: f64::NAN,
    };

    /// The error bar of position errors `err_m` against their σ_P `std_m` (NONE when any σ_P
    /// is NaN or there are no poses).
    pub fn of(err_m: &[f64], std_m: &[f64]) -> Self {
        if err_m.is_empty() || std_m.iter().any(|s| s.is_nan()) {
            return ErrorBar::NONE;
        }
        let n = err_m.len() as f64;
        ErrorBar {
            mean_pos_std_m: std_m.iter().sum::<f64>() / n,
            within_2sigma: err_m.iter().zip(std_m).filter(|(e, s)| **e <= 2.0 * **s).count() as f64 / n,
        }
    }
}

/// The rows of a `verification_summary` table: (set, model, deviations).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VerificationSummary {
    pub rows: Vec<(String, String, DeviationSummary, ErrorBar)>,
}

impl VerificationSummary {
    /// The row of `set` (calibration / verification) and `model` (nominal / calibrated).
    pub fn get(&self, set: &str, model: &str) -> Option<&DeviationSummary> {
        self.rows
            .iter()
            .find(|r| r.0 == set && r.1 == model)
            .map(|r| &r.2)
    }

    /// The error bar of `set` under `model`.
    pub fn error_bar(&self, set: &str, model: &str) -> Option<&ErrorBar> {
        self.rows
            .iter()
            .find(|r| r.0 == set && r.1 == model)
            .map(|r| &r.3)
    }

    pub fn encode(&self) -> Result<DataFrame, TableError> {
        let g = |f: fn(&DeviationSummary) -> f64| self.rows.iter().map(|s| f(&s.2)).collect::<Vec<f64>>();
        frame_from(vec![
            col_str("set", self.rows.iter().map(|s| s.0.clone()).collect()),
            col_str("model", self.rows.iter().map(|s| s.1.clone()).collect()),
            Column::new(
                "n_poses".into(),
                self.rows.iter().map(|s| s.2.n_poses as i64).collect::<Vec<_>>(),
            ),
            col_f64("mean_pos_err_m", g(|s| s.mean_pos_m)),
            col_f64("rms_pos_err_m", g(|s| s.rms_pos_m)),
            col_f64("max_pos_err_m", g(|s| s.max_pos_m)),
            col_f64("mean_rot_err_rad", g(|s| s.mean_rot_rad)),
            col_f64("rms_rot_err_rad", g(|s| s.rms_rot_rad)),
            col_f64("max_rot_err_rad", g(|s| s.max_rot_rad)),
            col_f64(
                "mean_pos_std_m",
                self.rows.iter().map(|s| s.3.mean_pos_std_m).collect(),
            ),
            col_f64(
                "within_2sigma",
                self.rows.iter().map(|s| s.3.within_2sigma).collect(),
            ),
        ])
    }

    pub fn decode(df: &DataFrame, path: &Path) -> Result<Self, TableError> {
        validate(df, schema::get("verification_summary")?, 0, path)?;
        let (set, model) = (str_column(df, "set", path)?, str_column(df, "model", path)?);
        let n = i64_column(df, "n_poses", path)?;
        let c: Vec<Vec<f64>> = [
            "mean_pos_err_m",
            "rms_pos_err_m",
            "max_pos_err_m",
            "mean_rot_err_rad",
            "rms_rot_err_rad",
            "max_rot_err_rad",
            "mean_pos_std_m",
            "within_2sigma",
        ]
        .iter()
        .map(|name| f64_column_nan(df, name, path))
        .collect::<Result<_, _>>()?;
        let rows = (0..df.height())
            .map(|k| {
                (
                    set[k].clone(),
                    model[k].clone(),
                    DeviationSummary {
                        n_poses: n[k].max(0) as usize,
                        mean_pos_m: c[0][k],
                        rms_pos_m: c[1][k],
                        max_pos_m: c[2][k],
                        mean_rot_rad: c[3][k],
                        rms_rot_rad: c[4][k],
                        max_rot_rad: c[5][k],
                    },
                    ErrorBar {
                        mean_pos_std_m: c[6][k],
                        within_2sigma: c[7][k],
                    },
                )
            })
            .collect();
        Ok(VerificationSummary { rows })
    }
}

/// One row of a `paper_table1` table (Table 1 of the paper, or Fig. 5's means).
#[derive(Clone, Debug, PartialEq)]
pub struct Table1Row {
    pub label: String,
    pub source: String,
    pub n_calibration_poses: i64,
    pub calibration_pos_err_m: f64,
    pub calibration_rot_err_rad: f64,
    pub verification_pos_err_m: f64,
    pub verification_rot_err_rad: f64,
}

/// A `paper_table1` table (errors in mm there, as in the paper).
pub fn encode_table1(rows: &[Table1Row]) -> Result<DataFrame, TableError> {
    let f = |g: fn(&Table1Row) -> f64| rows.iter().map(g).collect::<Vec<f64>>();
    frame_from(vec![
        col_str("type", rows.iter().map(|r| r.label.clone()).collect()),
        col_str("source", rows.iter().map(|r| r.source.clone()).collect()),
        Column::new(
            "n_calibration_poses".into(),
            rows.iter().map(|r| r.n_calibration_poses).collect::<Vec<_>>(),
        ),
        col_f64(
            "calibration_pos_err_mm",
            f(|r| r.calibration_pos_err_m).iter().map(|x| x * 1e3).collect(),
        ),
        col_f64("calibration_rot_err_rad", f(|r| r.calibration_rot_err_rad)),
        col_f64(
            "verification_pos_err_mm",
            f(|r| r.verification_pos_err_m).iter().map(|x| x * 1e3).collect(),
        ),
        col_f64("verification_rot_err_rad", f(|r| r.verification_rot_err_rad)),
    ])
}

/// Rows of a `paper_table1` table.
pub fn decode_table1(df: &DataFrame, path: &Path) -> Result<Vec<Table1Row>, TableError> {
    validate(df, schema::get("paper_table1")?, 0, path)?;
    let (label, source) = (str_column(df, "type", path)?, str_column(df, "source", path)?);
    let n = i64_column(df, "n_calibration_poses", path)?;
    let f = |c: &str| f64_column_nan(df, c, path);
    let (a, b, c, d) = (
        f("calibration_pos_err_mm")?,
        f("calibration_rot_err_rad")?,
        f("verification_pos_err_mm")?,
        f("verification_rot_err_rad")?,
    );
    Ok((0..df.height())
        .map(|k| Table1Row {
            label: label[k].clone(),
            source: source[k].clone(),
            n_calibration_poses: n[k],
            calibration_pos_err_m: a[k] * 1e-3,
            calibration_rot_err_rad: b[k],
            verification_pos_err_m: c[k] * 1e-3,
            verification_rot_err_rad: d[k],
        })
        .collect())
}
