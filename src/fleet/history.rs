//! The state of a session's published tables and the history of its runs.
//!
//! A session whose run fails keeps the tables an earlier run published (an analyst's query
//! still finds them), so the `sessions` row says which run they come from and whether they
//! are current: `tables_state` is `current` after a run that succeeded (or found nothing
//! changed), `stale` after a failed run that left earlier tables in place, `partial` when
//! publishing itself failed half-way (some tables are this run's, `tables_run_id`, the
//! others an earlier run's; the next run completes them), `none` when nothing was ever published; and
//! `tables_run_id` names the run that produced them. Every run of a session that got its
//! lock appends a row to `OUT/sessions_history/robot=…/date=…/session=…/part-0.parquet`
//! (run id, times, poecal version, pipeline hash, status, reason, the tables' state after
//! it, host, pid, scheduler job and task), so that a session's story can be read back.
//! Both are written under the session's lock.

use super::SessionOutcome;
use crate::catalog::{Dataset, Partition};
use crate::runner::{Runner, now_unix_ns, utc_iso};
use crate::schema;
use crate::table::codec::SessionStatus;
use crate::table::{TableError, frame_from, read_table};
use polars::prelude::{Column, DataFrame};
use std::sync::OnceLock;

/// The start of a session row's reason when its tables could not be published.
pub const PUBLISH_FAILED: &str = "publishing failed";

/// The dataset table of the runs of each session.
pub const HISTORY_TABLE: &str = "sessions_history";

/// This process's run id: UTC start, host and pid (`20261214T031500Z-node1-4711`).
pub fn run_id() -> &'static str {
    static ID: OnceLock<String> = OnceLock::new();
    ID.get_or_init(|| {
        let iso = utc_iso(now_unix_ns());
        let compact: String = iso[..19].chars().filter(|c| *c != '-' && *c != ':').collect();
        let r = Runner::current();
        format!("{compact}Z-{}-{}", r.host, r.pid)
    })
}

/// What the published tables of a session are after a run.
#[derive(Clone, Debug, PartialEq)]
pub struct TablesState {
    /// current, stale, partial or none.
    pub state: &'static str,
    /// The run whose outputs they are.
    pub run_id: Option<String>,
}

/// The previous `sessions` row's `tables_run_id` (or its `run_id` for a row of schema
/// version 2, which had none: unknown, so None).
fn previous_tables_run(dataset: &Dataset, part: &Partition) -> Option<String> {
    use crate::table::codec::{Table, columns::Sessions};
    let path = dataset.part_path("sessions", part);
    let row = Sessions::decode(&read_table(&path).ok()?, 0, &path).ok()?;
    row.tables_run_id.into_iter().next().flatten()
}

/// Whether any table (other than the bookkeeping ones) has a part file for the session.
fn has_published_tables(dataset: &Dataset, part: &Partition) -> bool {
    let Ok(rd) = std::fs::read_dir(dataset.root()) else {
        return false;
    };
    rd.flatten()
        .filter(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            !n.starts_with('_') && !n.starts_with('.') && n != "sessions" && n != HISTORY_TABLE
        })
        .any(|e| e.path().join(part.path()).join("part-0.parquet").is_file())
}

/// The tables' state after outcome `o` (before its row is written).
pub fn tables_state(dataset: &Dataset, o: &SessionOutcome) -> TablesState {
    let part = o.session.partition();
    let previous = previous_tables_run(dataset, &part);
    match o.row.status {
        SessionStatus::Ok => TablesState {
            state: "current",
            run_id: Some(run_id().to_string()),
        },
        SessionStatus::Skipped => TablesState {
            state: "current",
            run_id: previous,
        },
        SessionStatus::Failed | SessionStatus::Busy => {
            if o.row.reason.starts_with(PUBLISH_FAILED) {
                // The pipeline ran: the tables published so far are this run's outputs.
                TablesState {
                    state: "partial",
                    run_id: Some(run_id().to_string()),
                }
            } else if has_published_tables(dataset, &part) {
                TablesState {
                    state: "stale",
                    run_id: previous,
                }
            } else {
                TablesState {
                    state: "none",
                    run_id: None,
                }
            }
        }
    }
}

/// The `sessions` row of outcome `o` as a table, with the run id and the tables' state.
pub fn sessions_row(o: &SessionOutcome, t: &TablesState) -> Result<DataFrame, TableError> {
    o.row.encode(crate::table::codec::RowState {
        run_id: run_id(),
        tables_state: t.state,
        tables_run_id: t.run_id.as_deref(),
    })
}

/// One `sessions_history` row for outcome `o`.
fn history_row(o: &SessionOutcome, t: &TablesState) -> Result<DataFrame, TableError> {
    let r = &o.row;
    let s = |n: &str, v: &str| Column::new(n.into(), vec![v.to_string()]);
    frame_from(vec![
        s("run_id", run_id()),
        Column::new("started_at_ns".into(), vec![r.started_at_ns]),
        Column::new("finished_at_ns".into(), vec![r.finished_at_ns]),
        s("poecal_version", &r.poecal_version),
        s("pipeline_hash", &r.pipeline_hash),
        s("status", r.status.as_str()),
        s("reason", &r.reason),
        s("tables_state", t.state),
        Column::new("tables_run_id".into(), vec![t.run_id.clone()]),
        s("host", &r.runner.host),
        Column::new("pid".into(), vec![r.runner.pid]),
        Column::new("job_id".into(), vec![r.runner.job_id.clone()]),
        Column::new("task_id".into(), vec![r.runner.task_id]),
    ])
}

/// Appends outcome `o` to its session's history (read, append, atomic rewrite). A history
/// file that cannot be read is kept beside the new one as `_unreadable-<ns>.parquet`.
pub fn append(dataset: &Dataset, o: &SessionOutcome, t: &TablesState) -> Result<(), TableError> {
    let part = o.session.partition();
    let path = dataset.part_path(HISTORY_TABLE, &part);
    let row = history_row(o, t)?;
    let mut df = match path.is_file().then(|| read_table(&path)) {
        None => row,
        Some(Ok(old)) => match old.vstack(&crate::table::conform(&row, &old)) {
            Ok(df) => df,
            Err(e) => return Err(crate::table::io_err(&path, e)),
        },
        Some(Err(e)) => {
            let aside = path.with_file_name(format!("_unreadable-{}.parquet", now_unix_ns()));
            tracing::warn!(
                "{e}; keeping it as {} and starting a new history",
                aside.display()
            );
            std::fs::rename(&path, &aside).map_err(|e| crate::table::io_err(&path, e))?;
            row
        }
    };
    let sch = schema::get(HISTORY_TABLE)?;
    dataset.write(HISTORY_TABLE, &part, &mut df, sch)
}
