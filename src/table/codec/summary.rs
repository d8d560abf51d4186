//! Run summaries ↔ tables: `run_summary` (one row per pipeline run, written by stage
//! `summary`) and `sessions` (one row per fleet session).

use crate::identification::DeviationSummary;
use crate::runner::Runner;
use crate::schema;
use crate::table::{TableError, frame_from, validate};
use polars::prelude::*;
use std::path::Path;

/// The deviations of one pose set before and after calibration, and with the base and tool
/// frames fitted only (what a correct set-up gives without calibrating the links).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BeforeAfter {
    pub n_poses: i64,
    pub before: DeviationSummary,
    pub after: DeviationSummary,
    pub frames_only: Option<DeviationSummary>,
}

/// What a run found, one row: whatever of poses, registration, selection and verification
/// the pipeline has (absent parts are null).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunSummary {
    pub n_poses: Option<i64>,
    pub n_dwells_quarantined: Option<i64>,
    pub n_rows_quarantined_ingest: Option<i64>,
    /// Rows of the ingest and poses quarantines together.
    pub n_quarantined: Option<i64>,
    pub registration_rms_m: Option<f64>,
    pub n_selected: Option<i64>,
    pub index: Option<String>,
    pub index_value: Option<f64>,
    pub calibration: Option<BeforeAfter>,
    pub verification: Option<BeforeAfter>,
    /// The calibrated model's predicted error bar on the verification poses (None without a
    /// parameter covariance).
    pub verification_error_bar: Option<super::ErrorBar>,
}

fn opt_i64(name: &str, v: Option<i64>) -> Column {
    Column::new(name.into(), vec![v])
}

fn opt_f64(name: &str, v: Option<f64>) -> Column {
    Column::new(name.into(), vec![v])
}

fn set_columns(prefix: &str, s: Option<BeforeAfter>) -> Vec<Column> {
    let g = |f: fn(&BeforeAfter) -> f64| s.as_ref().map(f);
    vec![
        opt_i64(&format!("{prefix}_n_poses"), s.map(|x| x.n_poses)),
        opt_f64(&format!("{prefix}_dp_before_m"), g(|x| x.before.mean_pos_m)),
        opt_f64(&format!("{prefix}_dp_after_m"), g(|x| x.after.mean_pos_m)),
        opt_f64(&format!("{prefix}_dr_before_rad"), g(|x| x.before.mean_rot_rad)),
        opt_f64(&format!("{prefix}_dr_after_rad"), g(|x| x.after.mean_rot_rad)),
        opt_f64(
            &format!("{prefix}_dp_frames_only_m"),
            s.and_then(|x| x.frames_only).map(|d| d.mean_pos_m),
        ),
        opt_f64(
            &format!("{prefix}_dr_frames_only_rad"),
            s.and_then(|x| x.frames_only).map(|d| d.mean_rot_rad),
        ),
    ]
}

fn get_i64(df: &DataFrame, name: &str) -> Option<i64> {
    df.column(name)
        .ok()?
        .cast(&DataType::Int64)
        .ok()?
        .i64()
        .ok()?
        .get(0)
}

fn get_f64(df: &DataFrame, name: &str) -> Option<f64> {
    df.column(name)
        .ok()?
        .cast(&DataType::Float64)
        .ok()?
        .f64()
        .ok()?
        .get(0)
}

fn get_set(df: &DataFrame, prefix: &str) -> Option<BeforeAfter> {
    let mean = |what: &str| get_f64(df, &format!("{prefix}_{what}"));
    Some(BeforeAfter {
        n_poses: get_i64(df, &format!("{prefix}_n_poses"))?,
        before: DeviationSummary {
            mean_pos_m: mean("dp_before_m")?,
            mean_rot_rad: mean("dr_before_rad")?,
            ..Default::default()
        },
        after: DeviationSummary {
            mean_pos_m: mean("dp_after_m")?,
            mean_rot_rad: mean("dr_after_rad")?,
            ..Default::default()
        },
        frames_only: mean("dp_frames_only_m").map(|mean_pos_m| DeviationSummary {
            mean_pos_m,
            mean_rot_rad: mean("dr_frames_only_rad").unwrap_or(f64::NAN),
            ..Default::default()
        }),
    })
}

impl RunSummary {
    pub fn encode(&self) -> Result<DataFrame, TableError> {
        let mut cols = vec![
            opt_i64("n_poses", self.n_poses),
            opt_i64("n_dwells_quarantined", self.n_dwells_quarantined),
            opt_i64("n_rows_quarantined_ingest", self.n_rows_quarantined_ingest),
            opt_i64("n_quarantined", self.n_quarantined),
            opt_f64("registration_rms_m", self.registration_rms_m),
            opt_i64("n_selected", self.n_selected),
            Column::new("index".into(), vec![self.index.clone()]),
            opt_f64("index_value", self.index_value),
        ];
        cols.extend(set_columns("calibration", self.calibration));
        cols.extend(set_columns("verification", self.verification));
        let bar = self.verification_error_bar;
        cols.push(opt_f64("verification_pos_std_m", bar.map(|b| b.mean_pos_std_m)));
        cols.push(opt_f64(
            "verification_within_2sigma",
            bar.map(|b| b.within_2sigma),
        ));
        frame_from(cols)
    }

    pub fn decode(df: &DataFrame, path: &Path) -> Result<Self, TableError> {
        validate(df, schema::get("run_summary")?, 0, path)?;
        let index = df
            .column("index")
            .ok()
            .and_then(|c| c.str().ok().and_then(|s| s.get(0).map(|x| x.to_string())));
        Ok(RunSummary {
            n_poses: get_i64(df, "n_poses"),
            n_dwells_quarantined: get_i64(df, "n_dwells_quarantined"),
            n_rows_quarantined_ingest: get_i64(df, "n_rows_quarantined_ingest"),
            n_quarantined: get_i64(df, "n_quarantined"),
            registration_rms_m: get_f64(df, "registration_rms_m"),
            n_selected: get_i64(df, "n_selected"),
            index,
            index_value: get_f64(df, "index_value"),
            calibration: get_set(df, "calibration"),
            verification: get_set(df, "verification"),
            verification_error_bar: match (
                get_f64(df, "verification_pos_std_m"),
                get_f64(df, "verification_within_2sigma"),
            ) {
                (Some(mean_pos_std_m), Some(within_2sigma)) => Some(super::ErrorBar {
                    mean_pos_std_m,
                    within_2sigma,
                }),
                _ => None,
            },
        })
    }
}

/// The status of a session's latest nightly run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SessionStatus {
    /// Stages ran (or tables were published) and everything succeeded.
    Ok,
    /// Nothing changed since the last run.
    Skipped,
    /// The session could not be processed (the reason says why).
    Failed,
    /// Another run holds the session (`--if-locked skip`); it gets no `sessions` row.
    Busy,
}

impl SessionStatus {
    /// The value in the `status` column (one of the schema's `values`).
    pub fn as_str(self) -> &'static str {
        match self {
            SessionStatus::Ok => "ok",
            SessionStatus::Skipped => "skipped",
            SessionStatus::Failed => "failed",
            SessionStatus::Busy => "busy",
        }
    }
}

impl std::fmt::Display for SessionStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.as_str())
    }
}

/// One row of `sessions`.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionRow {
    pub status: SessionStatus,
    pub reason: String,
    pub stages_ran: usize,
    pub summary: RunSummary,
    pub poecal_version: String,
    pub pipeline_hash: String,
    pub wall_s: f64,
    /// `--shard K/N` of the run, if any.
    pub shard: Option<String>,
    /// The process (and scheduler task) that processed the session.
    pub runner: Runner,
    /// Wall-clock start and end of the session's run (ns since the Unix epoch, UTC).
    pub started_at_ns: i64,
    pub finished_at_ns: i64,
}

/// What a `sessions` row says beyond the run itself: this run's id and the state of the
/// session's published tables after it (see `fleet::history`).
#[derive(Clone, Copy, Debug)]
pub struct RowState<'a> {
    pub run_id: &'a str,
    /// current, stale, partial or none.
    pub tables_state: &'a str,
    /// The run whose outputs the published tables are.
    pub tables_run_id: Option<&'a str>,
}

impl SessionRow {
    pub fn encode(&self, st: RowState) -> Result<DataFrame, TableError> {
        let s = &self.summary;
        let (v, eb) = (s.verification, s.verification_error_bar);
        let nan = |x: Option<f64>| x.unwrap_or(f64::NAN);
        let c = |n: &str, x: f64| Column::new(n.into(), vec![x]);
        frame_from(vec![
            Column::new("status".into(), vec![self.status.as_str().to_string()]),
            Column::new("reason".into(), vec![self.reason.clone()]),
            Column::new("stages_ran".into(), vec![self.stages_ran as i64]),
            Column::new("n_poses".into(), vec![s.n_poses.unwrap_or(0)]),
            Column::new("n_quarantined".into(), vec![s.n_quarantined.unwrap_or(0)]),
            c("dp_before_m", nan(v.map(|x| x.before.mean_pos_m))),
            c("dp_after_m", nan(v.map(|x| x.after.mean_pos_m))),
            c("dr_before_rad", nan(v.map(|x| x.before.mean_rot_rad))),
            c("dr_after_rad", nan(v.map(|x| x.after.mean_rot_rad))),
            c("verification_pos_std_m", nan(eb.map(|e| e.mean_pos_std_m))),
            c("verification_within_2sigma", nan(eb.map(|e| e.within_2sigma))),
            c("index_value", nan(s.index_value)),
            Column::new("poecal_version".into(), vec![self.poecal_version.clone()]),
            Column::new("pipeline_hash".into(), vec![self.pipeline_hash.clone()]),
            c("wall_s", self.wall_s),
            Column::new("shard".into(), vec![self.shard.clone()]),
            Column::new("scheduler".into(), vec![self.runner.scheduler.clone()]),
            Column::new("job_id".into(), vec![self.runner.job_id.clone()]),
            Column::new("task_id".into(), vec![self.runner.task_id]),
            Column::new("restart_count".into(), vec![self.runner.restart_count]),
            Column::new("host".into(), vec![self.runner.host.clone()]),
            Column::new("pid".into(), vec![self.runner.pid]),
            Column::new("started_at_ns".into(), vec![self.started_at_ns]),
            Column::new("finished_at_ns".into(), vec![self.finished_at_ns]),
            Column::new("run_id".into(), vec![st.run_id.to_string()]),
            Column::new("tables_state".into(), vec![st.tables_state.to_string()]),
            Column::new("tables_run_id".into(), vec![st.tables_run_id.map(str::to_string)]),
        ])
    }
}
