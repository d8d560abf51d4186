//! Nightly reprocessing of many sessions into one Hive-partitioned dataset.
//!
//! A sessions root holds session folders (each with a `session.toml`), e.g.
//! `robot=pa10-01/date=2026-12-01/session=a/`. Each session runs the pipeline in its own
//! work folder `OUT/_runs/<robot>/<date>/<session>/` (with its own lock, so an unchanged
//! session skips every stage), then its tables are published to
//! `OUT/<table>/robot=…/date=…/session=…/part-0.parquet` (copied atomically, only when the
//! content changed), and a `sessions` row records the run. A failing session is recorded
//! with its reason and never stops the others. `--shard K/N` keeps the sessions whose stable
//! hash (FNV-1a of `robot/date/session`) is K modulo N, so N tasks can share one output root;
//! a per-session lock ([`session_lock`]) keeps two runs over one root off the same session,
//! and the `sessions` row names the task that processed it ([`identity`]).

pub mod identity;
pub mod session_lock;
pub use session_lock::IfLocked;

use crate::pipeline::{self, RunOptions, lock};
use crate::{schema, table};
use polars::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Errors that stop a fleet run (per-session failures are outcomes instead).
#[derive(Debug, thiserror::Error)]
pub enum FleetError {
    #[error("{0}")]
    Io(String),
    #[error("--shard {0}: expected K/N with 0 <= K < N")]
    Shard(String),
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

    fn partition(&self) -> PathBuf {
        PathBuf::from(format!("robot={}", self.robot))
            .join(format!("date={}", self.date))
            .join(format!("session={}", self.session))
    }
}

/// The shard of a session key: FNV-1a(key) mod n.
pub fn shard_of(key: &str, n: u32) -> u32 {
    (lock::fnv1a(key.as_bytes(), lock::FNV_OFFSET) % n as u64) as u32
}

/// Parses `K/N`.
pub fn parse_shard(s: &str) -> Result<(u32, u32), FleetError> {
    let (k, n) = s.split_once('/').ok_or_else(|| FleetError::Shard(s.into()))?;
    let (k, n): (u32, u32) = (
        k.parse().map_err(|_| FleetError::Shard(s.into()))?,
        n.parse().map_err(|_| FleetError::Shard(s.into()))?,
    );
    if n == 0 || k >= n {
        return Err(FleetError::Shard(s.into()));
    }
    Ok((k, n))
}

fn component(dir: &Path, key: &str) -> Option<String> {
    dir.components()
        .filter_map(|c| c.as_os_str().to_str())
        .find_map(|c| c.strip_prefix(&format!("{key}=")).map(|v| v.to_string()))
}

/// Every folder below `root` with a `session.toml`, sorted by key. Partition values come
/// from `key=value` folder names when present, else from the session file (robot,
/// recorded_at) and the folder name.
pub fn discover(root: &Path) -> Result<Vec<SessionRef>, FleetError> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        let rd = std::fs::read_dir(&d).map_err(|e| FleetError::Io(format!("{}: {e}", d.display())))?;
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|n| n == "session.toml") {
                let dir = d.clone();
                let sf = crate::ingest::SessionFile::load(&p).ok();
                let robot = component(&dir, "robot").or_else(|| sf.as_ref().map(|s| s.robot.clone()));
                let date = component(&dir, "date").or_else(|| sf.as_ref().map(|s| s.recorded_at.clone()));
                let session = component(&dir, "session")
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
    /// ok, skipped or failed.
    pub status: &'static str,
    pub reason: String,
    pub stages_ran: usize,
    pub n_poses: i64,
    pub n_quarantined: i64,
    pub dp_before_m: f64,
    pub dp_after_m: f64,
    pub dr_before_rad: f64,
    pub dr_after_rad: f64,
    pub index_value: f64,
    pub pipeline_hash: String,
    pub wall_s: f64,
    /// Wall-clock start and end of the session's run (ns since the Unix epoch, UTC).
    pub started_at_ns: i64,
    pub finished_at_ns: i64,
}

fn copy_atomic(src: &Path, dst: &Path) -> Result<bool, String> {
    if let (Ok(a), Ok(b)) = (lock::hash_file(src), lock::hash_file(dst))
        && a == b
    {
        return Ok(false);
    }
    if let Some(d) = dst.parent() {
        std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))?;
    }
    let tmp = dst.with_file_name(format!(".part-0.parquet.tmp-{}", std::process::id()));
    std::fs::copy(src, &tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, dst).map_err(|e| format!("{}: {e}", dst.display()))?;
    Ok(true)
}

fn read_opt(dir: &Path, name: &str) -> Option<DataFrame> {
    let p = dir.join(format!("{name}.parquet"));
    p.exists().then(|| table::read_table(&p).ok()).flatten()
}

/// Figures of a finished session for its `sessions` row.
fn figures(work: &Path) -> (i64, i64, [f64; 4], f64) {
    let n_poses = read_opt(work, "poses").map(|d| d.height() as i64).unwrap_or(0);
    let n_q = read_opt(work, "quarantine")
        .map(|d| d.height() as i64)
        .unwrap_or(0)
        + read_opt(work, "poses_quarantine")
            .map(|d| d.height() as i64)
            .unwrap_or(0);
    let mut f = [f64::NAN; 4];
    if let Some(v) = read_opt(work, "verification_summary") {
        let p = Path::new("verification_summary");
        if let (Ok(set), Ok(model), Ok(dp), Ok(dr)) = (
            v.column("set").and_then(|c| c.str().cloned()),
            v.column("model").and_then(|c| c.str().cloned()),
            table::f64_column(&v, "mean_pos_err_m", p),
            table::f64_column(&v, "mean_rot_err_rad", p),
        ) {
            for k in 0..v.height() {
                if set.get(k) == Some("verification") {
                    match model.get(k) {
                        Some("nominal") => {
                            f[0] = dp[k];
                            f[2] = dr[k];
                        }
                        Some("calibrated") => {
                            f[1] = dp[k];
                            f[3] = dr[k];
                        }
                        _ => {}
                    }
                }
            }
        }
    }
    let idx = read_opt(work, "selection")
        .and_then(|s| table::f64_column(&s, "index_value", Path::new("selection")).ok())
        .and_then(|v| v.first().copied())
        .unwrap_or(f64::NAN);
    (n_poses, n_q, f, idx)
}

/// Removes temporary files a killed run left in this session's partitions. Only the
/// session's own partitions are swept: another shard may be writing its own right now.
fn clean_partitions(out: &Path, s: &SessionRef) {
    let Ok(tables) = std::fs::read_dir(out) else {
        return;
    };
    for t in tables.flatten() {
        let dir = t.path().join(s.partition());
        let Ok(files) = std::fs::read_dir(&dir) else {
            continue;
        };
        for f in files.flatten() {
            let name = f.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && name.contains(".tmp-") {
                let _ = std::fs::remove_file(f.path());
            }
        }
    }
}

fn run_one(pipeline_path: &Path, s: &SessionRef, opts: &FleetOptions) -> SessionOutcome {
    let t0 = Instant::now();
    clean_partitions(&opts.out, s);
    let work = s.work_dir(&opts.out);
    let ro = RunOptions {
        out: Some(work.clone()),
        force: opts.force,
        from: None,
        set: opts.set.clone(),
        session: Some(s.dir.join("session.toml")),
        quiet_stages: true,
    };
    let mut outcome = SessionOutcome {
        session: s.clone(),
        status: "failed",
        reason: String::new(),
        stages_ran: 0,
        n_poses: 0,
        n_quarantined: 0,
        dp_before_m: f64::NAN,
        dp_after_m: f64::NAN,
        dr_before_rad: f64::NAN,
        dr_after_rad: f64::NAN,
        index_value: f64::NAN,
        pipeline_hash: String::new(),
        wall_s: 0.0,
        started_at_ns: identity::now_unix_ns(),
        finished_at_ns: 0,
    };
    match pipeline::run(pipeline_path, &ro) {
        Ok(rep) => {
            outcome.stages_ran = rep.stages.iter().filter(|x| x.ran).count();
            outcome.pipeline_hash = rep.pipeline_hash.clone();
            // Publish every table of the session's run.
            let mut published = 0;
            let mut err = None;
            if let Ok(rd) = std::fs::read_dir(&work) {
                let mut files: Vec<PathBuf> = rd
                    .flatten()
                    .map(|e| e.path())
                    .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
                    .collect();
                files.sort();
                for f in files {
                    let name = f
                        .file_stem()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default();
                    let dst = opts.out.join(&name).join(s.partition()).join("part-0.parquet");
                    match copy_atomic(&f, &dst) {
                        Ok(true) => published += 1,
                        Ok(false) => {}
                        Err(e) => err = Some(e),
                    }
                }
            }
            let (n, q, f, idx) = figures(&work);
            outcome.n_poses = n;
            outcome.n_quarantined = q;
            outcome.dp_before_m = f[0];
            outcome.dp_after_m = f[1];
            outcome.dr_before_rad = f[2];
            outcome.dr_after_rad = f[3];
            outcome.index_value = idx;
            match err {
                Some(e) => outcome.reason = format!("publishing failed: {e}"),
                None if outcome.stages_ran == 0 && published == 0 => {
                    outcome.status = "skipped";
                    outcome.reason = "inputs, pipeline and poecal version unchanged".into();
                }
                None => {
                    outcome.status = "ok";
                    outcome.reason =
                        format!("{} stages ran, {published} tables published", outcome.stages_ran);
                }
            }
        }
        Err(e) => outcome.reason = e.to_string(),
    }
    outcome.wall_s = t0.elapsed().as_secs_f64();
    outcome.finished_at_ns = identity::now_unix_ns();
    outcome
}

/// The `sessions` table row of an outcome.
fn sessions_row(o: &SessionOutcome, shard: Option<(u32, u32)>) -> Result<DataFrame, table::TableError> {
    let c = |n: &str, v: f64| Column::new(n.into(), vec![v]);
    let mut cols = vec![
        Column::new("status".into(), vec![o.status.to_string()]),
        Column::new("reason".into(), vec![o.reason.clone()]),
        Column::new("stages_ran".into(), vec![o.stages_ran as i64]),
        Column::new("n_poses".into(), vec![o.n_poses]),
        Column::new("n_quarantined".into(), vec![o.n_quarantined]),
        c("dp_before_m", o.dp_before_m),
        c("dp_after_m", o.dp_after_m),
        c("dr_before_rad", o.dr_before_rad),
        c("dr_after_rad", o.dr_after_rad),
        c("index_value", o.index_value),
        Column::new(
            "poecal_version".into(),
            vec![env!("CARGO_PKG_VERSION").to_string()],
        ),
        Column::new("pipeline_hash".into(), vec![o.pipeline_hash.clone()]),
        c("wall_s", o.wall_s),
    ];
    cols.extend(identity::columns(
        identity::Runner::current(),
        shard,
        o.started_at_ns,
        o.finished_at_ns,
    ));
    table::frame_from(cols)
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
    std::fs::create_dir_all(&opts.out).map_err(|e| FleetError::Io(format!("{}: {e}", opts.out.display())))?;
    let claims = session_lock::Claims::new(&sessions, &opts.out, opts.if_locked);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<(usize, SessionOutcome)>> = Mutex::new(Vec::new());
    let sch = schema::get("sessions").map_err(|e| FleetError::Io(e.to_string()))?;
    std::thread::scope(|scope| {
        for _ in 0..opts.jobs.max(1).min(sessions.len().max(1)) {
            scope.spawn(|| {
                while let Some(claim) = claims.next() {
                    // The session's lock is held until `held` drops, after its row is written.
                    let (i, mut o, held) = match claim {
                        session_lock::Claim::Run(i, l) => {
                            (i, run_one(pipeline_path, &sessions[i], opts), Some(l))
                        }
                        session_lock::Claim::Busy(i, why) => {
                            (i, session_lock::not_run(&sessions[i], "busy", why), None)
                        }
                        session_lock::Claim::Failed(i, e) => {
                            (i, session_lock::not_run(&sessions[i], "failed", e), None)
                        }
                    };
                    let dst = opts
                        .out
                        .join("sessions")
                        .join(sessions[i].partition())
                        .join("part-0.parquet");
                    if held.is_some()
                        && let Err(e) = sessions_row(&o, opts.shard)
                            .and_then(|mut df| table::write_table(&mut df, &dst, sch, 0))
                    {
                        o.status = "failed";
                        o.reason = format!("writing the sessions row: {e}");
                    }
                    let d = done.fetch_add(1, Ordering::SeqCst) + 1;
                    progress(d, sessions.len(), &o);
                    if let Ok(mut r) = results.lock() {
                        r.push((i, o));
                    }
                }
            });
        }
    });
    let mut r = results
        .into_inner()
        .map_err(|_| FleetError::Io("a worker panicked".into()))?;
    r.sort_by_key(|x| x.0);
    Ok(r.into_iter().map(|x| x.1).collect())
}

/// Reads every `part-*.parquet` of a dataset table below `OUT/<table>/`, adding the Hive
/// partition columns (robot, date, session) from the paths — what `pl.scan_parquet` or
/// DuckDB's `hive_partitioning` do, for eager polars in Rust.
pub fn read_dataset(out: &Path, table_name: &str) -> Result<DataFrame, FleetError> {
    let root = out.join(table_name);
    let mut files = Vec::new();
    let mut stack = vec![root.clone()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else { continue };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p
                .file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("part-"))
            {
                files.push(p);
            }
        }
    }
    files.sort();
    let mut acc: Option<DataFrame> = None;
    for f in files {
        let mut df = table::read_table(&f).map_err(|e| FleetError::Io(e.to_string()))?;
        let h = df.height();
        for key in ["robot", "date", "session"] {
            let v = component(f.parent().unwrap_or(&root), key).unwrap_or_default();
            df.with_column(Column::new(key.into(), vec![v; h]))
                .map_err(|e| FleetError::Io(e.to_string()))?;
        }
        acc = Some(match acc {
            None => df,
            Some(a) => a.vstack(&df).map_err(|e| FleetError::Io(e.to_string()))?,
        });
    }
    acc.ok_or_else(|| FleetError::Io(format!("{}: no part files", root.display())))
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

/// The three analyst queries of the README, in eager polars over the dataset.
pub mod queries {
    use super::{FleetError, read_dataset};
    use polars::prelude::*;
    use std::collections::BTreeMap;
    use std::path::Path;

    fn err(e: PolarsError) -> FleetError {
        FleetError::Io(e.to_string())
    }

    fn strs(df: &DataFrame, c: &str) -> Result<Vec<String>, FleetError> {
        Ok(df
            .column(c)
            .map_err(err)?
            .str()
            .map_err(err)?
            .iter()
            .map(|s| s.unwrap_or("").to_string())
            .collect())
    }

    fn f64s(df: &DataFrame, c: &str) -> Result<Vec<f64>, FleetError> {
        Ok(df
            .column(c)
            .map_err(err)?
            .f64()
            .map_err(err)?
            .iter()
            .map(|v| v.unwrap_or(f64::NAN))
            .collect())
    }

    /// Query 1, drift of the calibrated verification error per robot over dates: returns
    /// robot, date, session and mean_pos_err_m, sorted by robot and date.
    pub fn verification_drift(out: &Path) -> Result<DataFrame, FleetError> {
        let df = read_dataset(out, "verification_summary")?;
        let set = df.column("set").map_err(err)?.str().map_err(err)?.clone();
        let model = df.column("model").map_err(err)?.str().map_err(err)?.clone();
        let mask: BooleanChunked = set
            .iter()
            .zip(model.iter())
            .map(|(s, m)| Some(s == Some("verification") && m == Some("calibrated")))
            .collect();
        let f = df.filter(&mask).map_err(err)?;
        let f = f
            .select(["robot", "date", "session", "mean_pos_err_m"])
            .map_err(err)?;
        f.sort(["robot", "date", "session"], SortMultipleOptions::default())
            .map_err(err)
    }

    /// Query 2, sessions whose calibration got worse than the robot's previous session:
    /// returns robot, date, dp_after_m and previous_dp_after_m.
    pub fn got_worse(out: &Path) -> Result<DataFrame, FleetError> {
        let df = read_dataset(out, "sessions")?
            .sort(["robot", "date", "session"], SortMultipleOptions::default())
            .map_err(err)?;
        let (robot, date, dp) = (strs(&df, "robot")?, strs(&df, "date")?, f64s(&df, "dp_after_m")?);
        let (mut r, mut d, mut now, mut before) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for k in 1..df.height() {
            if robot[k] == robot[k - 1] && dp[k] > dp[k - 1] {
                r.push(robot[k].clone());
                d.push(date[k].clone());
                now.push(dp[k]);
                before.push(dp[k - 1]);
            }
        }
        DataFrame::new(
            r.len(),
            vec![
                Column::new("robot".into(), r),
                Column::new("date".into(), d),
                Column::new("dp_after_m".into(), now),
                Column::new("previous_dp_after_m".into(), before),
            ],
        )
        .map_err(err)
    }

    /// Query 3, quarantine reasons by robot over the ingest and poses quarantines: returns
    /// robot, reason and count, sorted.
    pub fn quarantine_by_robot(out: &Path) -> Result<DataFrame, FleetError> {
        let mut counts: BTreeMap<(String, String), i64> = BTreeMap::new();
        for t in ["quarantine", "poses_quarantine"] {
            let Ok(df) = read_dataset(out, t) else { continue };
            for (robot, reason) in strs(&df, "robot")?.into_iter().zip(strs(&df, "reason")?) {
                *counts.entry((robot, reason)).or_default() += 1;
            }
        }
        let (mut r, mut q, mut c) = (Vec::new(), Vec::new(), Vec::new());
        for ((robot, reason), n) in counts {
            r.push(robot);
            q.push(reason);
            c.push(n);
        }
        DataFrame::new(
            r.len(),
            vec![
                Column::new("robot".into(), r),
                Column::new("reason".into(), q),
                Column::new("count".into(), c),
            ],
        )
        .map_err(err)
    }
}
