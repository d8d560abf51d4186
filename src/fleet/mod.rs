//! Nightly reprocessing of many sessions into one Hive-partitioned dataset.
//!
//! A sessions root holds session folders (each with a `session.toml`), e.g.
//! `robot=pa10-01/date=2026-12-01/session=a/`. Each session runs the pipeline in its own
//! work folder `OUT/_runs/<robot>/<date>/<session>/` (with its own lock, so an unchanged
//! session skips every stage), then its tables are published to the dataset
//! ([`crate::catalog::Dataset`]: `OUT/<table>/robot=…/date=…/session=…/part-0.parquet`,
//! copied atomically, only when the content changed), and a `sessions` row records the run,
//! its figures read from the `run_summary` table the pipeline writes. A failing session is
//! recorded with its reason and never stops the others. `--shard K/N` keeps the sessions
//! whose stable hash (FNV-1a of `robot/date/session`) is K modulo N, so N tasks can share one
//! output root; a per-session lock ([`session_lock`]) keeps two runs over one root off the
//! same session, and the `sessions` row names the task that processed it ([`crate::runner`]).

pub mod history;
use crate::runner as identity;
pub mod queries;
pub mod session_lock;
pub use session_lock::IfLocked;

use crate::catalog::{self, Dataset, IoError, Partition, RunFolder};
use crate::pipeline::{self, RunOptions};
use crate::schema;
use crate::table::TableError;
use crate::table::codec::{RunSummary, SessionRow, SessionStatus};
use polars::prelude::DataFrame;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Errors that stop a fleet run (per-session failures are outcomes instead).
#[derive(Debug, thiserror::Error)]
pub enum FleetError {
    #[error(transparent)]
    Io(#[from] IoError),
    #[error(transparent)]
    Table(#[from] TableError),
    #[error(transparent)]
    Polars(#[from] polars::prelude::PolarsError),
    #[error("--shard {0}: expected K/N with 0 <= K < N")]
    Shard(String),
    #[error("{}: no part files (has the fleet run?)", .0.display())]
    NoParts(PathBuf),
    #[error("a session worker panicked")]
    Worker,
}

/// One session folder.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionRef {
    pub dir: PathBuf,
    pub robot: String,
    pub date: String,
    pub session: String,
}

impl SessionRef {
    /// `robot/date/session`.
    pub fn key(&self) -> String {
        format!("{}/{}/{}", self.robot, self.date, self.session)
    }

    pub fn partition(&self) -> Partition {
        Partition {
            robot: self.robot.clone(),
            date: self.date.clone(),
            session: self.session.clone(),
        }
    }
}

/// The shard of a session key: FNV-1a(key) mod n.
pub fn shard_of(key: &str, n: u32) -> u32 {
    (catalog::fnv1a(key.as_bytes(), catalog::FNV_OFFSET) % n as u64) as u32
}

/// Parses `K/N`.
pub fn parse_shard(s: &str) -> Result<(u32, u32), FleetError> {
    let bad = || FleetError::Shard(s.into());
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (u32, u32) = (k.parse().map_err(|_| bad())?, n.parse().map_err(|_| bad())?);
    if n == 0 || k >= n {
        return Err(bad());
    }
    Ok((k, n))
}

/// Every folder below `root` with a `session.toml`, sorted by key. Partition values come
/// from `key=value` folder names when present, else from the session file (robot,
/// recorded_at) and the folder name.
pub fn discover(root: &Path) -> Result<Vec<SessionRef>, FleetError> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        let rd = std::fs::read_dir(&d).map_err(|e| IoError::new(&d, e))?;
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|n| n == "session.toml") {
                let dir = d.clone();
                let sf = crate::ingest::SessionFile::load(&p).ok();
                let robot =
                    catalog::partition_value(&dir, "robot").or_else(|| sf.as_ref().map(|s| s.robot.clone()));
                let date = catalog::partition_value(&dir, "date")
                    .or_else(|| sf.as_ref().map(|s| s.recorded_at.clone()));
                let session = catalog::partition_value(&dir, "session")
                    .or_else(|| dir.file_name().map(|n| n.to_string_lossy().into_owned()));
                out.push(SessionRef {
                    robot: robot.unwrap_or_else(|| "unknown".into()),
                    date: date.unwrap_or_else(|| "unknown".into()),
                    session: session.unwrap_or_else(|| "unknown".into()),
                    dir,
                });
            }
        }
    }
    out.sort_by_key(|s| s.key());
    Ok(out)
}

/// Options of a fleet run.
#[derive(Clone, Debug)]
pub struct FleetOptions {
    pub out: PathBuf,
    pub jobs: usize,
    pub shard: Option<(u32, u32)>,
    pub force: bool,
    pub set: Vec<String>,
    /// What to do with a session another run holds.
    pub if_locked: IfLocked,
}

/// What happened to one session.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionOutcome {
    pub session: SessionRef,
    pub row: SessionRow,
}

/// The run summary of a finished session (the pipeline's `run_summary` table).
fn run_summary(folder: &RunFolder, report: &pipeline::RunReport) -> RunSummary {
    report
        .tables_of("run_summary")
        .first()
        .and_then(|t| folder.read_opt(t).map(|df| (t.to_string(), df)))
        .and_then(|(t, df)| RunSummary::decode(&df, &folder.table_path(&t)).ok())
        .unwrap_or_default()
}

/// Publishes every table of a session's run folder; returns how many changed.
fn publish(dataset: &Dataset, folder: &RunFolder, s: &SessionRef) -> Result<usize, IoError> {
    let mut published = 0;
    let part = s.partition();
    for name in folder.table_names() {
        if dataset.publish(&name, &part, &folder.table_path(&name))? {
            published += 1;
        }
    }
    Ok(published)
}

fn run_one(pipeline_path: &Path, s: &SessionRef, opts: &FleetOptions) -> SessionOutcome {
    let t0 = Instant::now();
    let dataset = Dataset::at(&opts.out);
    dataset.sweep(&s.partition());
    let work = opts
        .out
        .join("_runs")
        .join(&s.robot)
        .join(&s.date)
        .join(&s.session);
    let ro = RunOptions {
        out: Some(work.clone()),
        force: opts.force,
        from: None,
        set: opts.set.clone(),
        session: Some(s.dir.join("session.toml")),
        quiet_stages: true,
        on_locked: Default::default(),
    };
    let mut row = SessionRow {
        status: SessionStatus::Failed,
        reason: String::new(),
        stages_ran: 0,
        summary: RunSummary::default(),
        poecal_version: env!("CARGO_PKG_VERSION").to_string(),
        pipeline_hash: String::new(),
        wall_s: 0.0,
        shard: opts.shard.map(|(k, n)| format!("{k}/{n}")),
        runner: identity::Runner::current().clone(),
        started_at_ns: identity::now_unix_ns(),
        finished_at_ns: 0,
    };
    match pipeline::run(pipeline_path, &ro) {
        Ok(rep) => {
            let folder = RunFolder::at(&work);
            row.stages_ran = rep.stages.iter().filter(|x| x.ran).count();
            row.pipeline_hash = rep.pipeline_hash.clone();
            row.summary = run_summary(&folder, &rep);
            match publish(&dataset, &folder, s) {
                Err(e) => row.reason = format!("{}: {e}", history::PUBLISH_FAILED),
                Ok(0) if row.stages_ran == 0 => {
                    row.status = SessionStatus::Skipped;
                    row.reason = "inputs, pipeline and poecal version unchanged".into();
                }
                Ok(published) => {
                    row.status = SessionStatus::Ok;
                    row.reason = format!("{} stages ran, {published} tables published", row.stages_ran);
                }
            }
        }
        Err(e) => row.reason = e.to_string(),
    }
    row.wall_s = t0.elapsed().as_secs_f64();
    row.finished_at_ns = identity::now_unix_ns();
    SessionOutcome {
        session: s.clone(),
        row,
    }
}

/// Writes the session's `sessions` row (with the state of its published tables) and
/// appends the run to its history ([`history`]); a failure to write marks the outcome failed.
fn record(dataset: &Dataset, o: &mut SessionOutcome) {
    let state = history::tables_state(dataset, o);
    let written = schema::get("sessions").map_err(TableError::from).and_then(|sch| {
        history::sessions_row(o, &state)
            .and_then(|mut df| dataset.write("sessions", &o.session.partition(), &mut df, sch))
    });
    if let Err(e) = written {
        o.row.status = SessionStatus::Failed;
        o.row.reason = format!("writing the sessions row: {e}");
    }
    if let Err(e) = history::append(dataset, o, &state) {
        o.row.status = SessionStatus::Failed;
        o.row.reason = format!("appending to the session's history: {e}");
    }
}

/// Runs the pipeline over every session of `root` (or of one shard), `opts.jobs` at a time.
/// `progress(done, total, outcome)` is called as sessions finish.
pub fn run_fleet(
    pipeline_path: &Path,
    root: &Path,
    opts: &FleetOptions,
    progress: &(dyn Fn(usize, usize, &SessionOutcome) + Sync),
) -> Result<Vec<SessionOutcome>, FleetError> {
    let mut sessions = discover(root)?;
    if let Some((k, n)) = opts.shard {
        sessions.retain(|s| shard_of(&s.key(), n) == k);
    }
    std::fs::create_dir_all(&opts.out).map_err(|e| IoError::new(&opts.out, e))?;
    let dataset = Dataset::at(&opts.out);
    let claims = session_lock::Claims::new(&sessions, &opts.out, opts.if_locked);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<(usize, SessionOutcome)>> = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..opts.jobs.max(1).min(sessions.len().max(1)) {
            scope.spawn(|| {
                while let Some(claim) = claims.next() {
                    // The session's lock is held until `held` drops, after its row is written.
                    let (i, mut o, held) = match claim {
                        session_lock::Claim::Run(i, l) => {
                            (i, run_one(pipeline_path, &sessions[i], opts), Some(l))
                        }
                        session_lock::Claim::Busy(i, why) => (
                            i,
                            session_lock::not_run(&sessions[i], SessionStatus::Busy, why),
                            None,
                        ),
                        session_lock::Claim::Failed(i, e) => (
                            i,
                            session_lock::not_run(&sessions[i], SessionStatus::Failed, e),
                            None,
                        ),
                    };
                    if held.is_some() {
                        record(&dataset, &mut o);
                    }
                    drop(held);
                    let d = done.fetch_add(1, Ordering::SeqCst) + 1;
                    progress(d, sessions.len(), &o);
                    if let Ok(mut r) = results.lock() {
                        r.push((i, o));
                    }
                }
            });
        }
    });
    let mut r = results.into_inner().map_err(|_| FleetError::Worker)?;
    r.sort_by_key(|x| x.0);
    Ok(r.into_iter().map(|x| x.1).collect())
}

/// Reads every part file of a dataset table below `OUT/<table>/`, adding the Hive
/// partition columns (robot, date, session) from the paths — what `pl.scan_parquet` with
/// `hive_partitioning` or DuckDB's `hive_partitioning` do, for eager polars in Rust.
pub fn read_dataset(out: &Path, table_name: &str) -> Result<DataFrame, FleetError> {
    let dataset = Dataset::at(out);
    let mut acc: Option<DataFrame> = None;
    for f in dataset.part_files(table_name) {
        let mut df = crate::table::read_table(&f)?;
        let h = df.height();
        let dir = f.parent().unwrap_or(out);
        for key in ["robot", "date", "session"] {
            let v = catalog::partition_value(dir, key).unwrap_or_default();
            df.with_column(polars::prelude::Column::new(key.into(), vec![v; h]))?;
        }
        acc = Some(match acc {
            None => df,
            Some(a) => crate::table::stack_by_name(a, df, &f)?,
        });
    }
    acc.ok_or_else(|| FleetError::NoParts(out.join(table_name)))
}

/// Every part file of dataset table `table_name`, decoded as `T`, with its partition
/// (robot, date, session), in the catalog's order.
pub fn read_parts<T: crate::table::codec::Table>(
    out: &Path,
    table_name: &str,
) -> Result<Vec<([String; 3], T)>, FleetError> {
    let mut parts = Vec::new();
    for f in Dataset::at(out).part_files(table_name) {
        let df = crate::table::read_table(&f)?;
        let dir = f.parent().unwrap_or(out);
        let key = |k: &str| catalog::partition_value(dir, k).unwrap_or_default();
        let n = crate::table::codec::joints_in(&df);
        parts.push((
            [key("robot"), key("date"), key("session")],
            T::decode(&df, n, &f)?,
        ));
    }
    if parts.is_empty() {
        return Err(FleetError::NoParts(out.join(table_name)));
    }
    Ok(parts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_keys() {
        let keys: Vec<String> = (0..50)
            .map(|i| format!("r{}/2026-12-{:02}/s", i % 3, i))
            .collect();
        let n = 4;
        let mut count = 0;
        for k in 0..n {
            count += keys.iter().filter(|key| shard_of(key, n) == k).count();
        }
        assert_eq!(count, keys.len());
        assert_eq!(parse_shard("1/4").unwrap(), (1, 4));
        assert!(parse_shard("4/4").is_err() && parse_shard("x").is_err());
    }
}
