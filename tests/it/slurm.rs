//! The nightly fleet on a real scheduler: a local single-node Slurm
//! (`deploy/slurm/local-cluster.sh`, started here when it is not up, stopped afterwards)
//! runs `deploy/slurm/nightly.sbatch` as a 4-element job array over a fleet generated with
//! `poecal simulate` (`deploy/slurm/make-fleet.sh`, 24 sessions):
//! - the 4 concurrent elements give the tables of one `--jobs 1` run;
//! - an element cancelled (scancel) and another killed (kill -9 of its poecal) mid-run, both
//!   requeued (scontrol requeue), finish with identical tables and no temporary files;
//! - two arrays over one root at once do not corrupt each other (per-session locks).
//!
//! Skipped, with a message, where Slurm is not installed or does not start (set
//! POECAL_REQUIRE_SLURM=1, as `.ci/run` does once its cluster is up, to make that a failure).
//! `a_locked_session_waits_or_is_left_busy` checks the lock through the CLI alone.

use crate::common::{poecal, root, s, tmp};

use poecal::fleet::{self, shard_of};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const N: u32 = 4;
const SCRIPT: &str = "deploy/slurm/local-cluster.sh";

/// The local cluster; stopped on drop when this test started it.
struct Cluster {
    conf: String,
    started_here: bool,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if self.started_here {
            let _ = Command::new(root().join(SCRIPT)).arg("stop").output();
        }
    }
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The cluster, or None (test skipped) when Slurm is missing or does not start.
fn cluster() -> Option<Cluster> {
    let required = std::env::var("POECAL_REQUIRE_SLURM").is_ok_and(|v| v == "1");
    let skip = |why: String| -> Option<Cluster> {
        assert!(!required, "POECAL_REQUIRE_SLURM=1 but {why}");
        eprintln!("SKIPPED tests/it/slurm.rs: {why}");
        None
    };
    let script = root().join(SCRIPT);
    let have = Command::new("sh")
        .args([
            "-c",
            "command -v sbatch && command -v slurmctld && command -v munged",
        ])
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        return skip(format!(
            "Slurm is not installed (`{SCRIPT} install` installs Debian's slurm-wlm and munge; .ci/run does)"
        ));
    }
    let env = Command::new(&script).arg("env").output().unwrap();
    let conf = text(&env)
        .trim()
        .strip_prefix("export SLURM_CONF=")
        .unwrap_or_default()
        .to_string();
    let up = Command::new(&script).arg("status").output().unwrap();
    if up.status.success() {
        return Some(Cluster {
            conf,
            started_here: false,
        });
    }
    let start = Command::new(&script).arg("start").output().unwrap();
    if !start.status.success() {
        return skip(format!("the local Slurm did not start: {}", text(&start)));
    }
    Some(Cluster {
        conf,
        started_here: true,
    })
}

impl Cluster {
    fn cmd(&self, prog: &str, args: &[&str]) -> Output {
        Command::new(prog)
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .current_dir(root())
            .output()
            .unwrap_or_else(|e| panic!("{prog}: {e}"))
    }

    fn ok(&self, prog: &str, args: &[&str]) -> String {
        let o = self.cmd(prog, args);
        assert!(o.status.success(), "{prog} {args:?}: {}", text(&o));
        String::from_utf8_lossy(&o.stdout).into_owned()
    }

    /// Submits the nightly array over `sessions` into `out`; returns the array job id.
    fn submit(&self, sessions: &Path, out: &Path, logs: &Path, sbatch: &[&str], extra: &[&str]) -> String {
        let array = format!("--array=0-{}", N - 1);
        let output = format!("--output={}/%x-%A_%a.out", s(logs));
        let mut args = vec!["--parsable", &array, &output];
        args.extend_from_slice(sbatch);
        args.extend(["deploy/slurm/nightly.sbatch", s(sessions), s(out)]);
        args.extend_from_slice(extra);
        let o = Command::new("sbatch")
            .args(&args)
            .env("SLURM_CONF", &self.conf)
            .env("POECAL_BIN", env!("CARGO_BIN_EXE_poecal"))
            .current_dir(root())
            .output()
            .unwrap();
        assert!(o.status.success(), "sbatch: {}", text(&o));
        String::from_utf8_lossy(&o.stdout).trim().to_string()
    }

    /// The array's elements: task → (state, restarts, raw job id). Empty while the array is
    /// still one pending record.
    fn elements(&self, job: &str) -> BTreeMap<u32, (String, u32, String)> {
        let o = self.cmd("scontrol", &["show", "job", "-o", job]);
        let mut m = BTreeMap::new();
        for line in String::from_utf8_lossy(&o.stdout).lines() {
            let field = |k: &str| {
                line.split_whitespace()
                    .find_map(|w| w.strip_prefix(&format!("{k}=")))
                    .unwrap_or("")
                    .to_string()
            };
            if let Ok(task) = field("ArrayTaskId").parse::<u32>() {
                let restarts = field("Restarts").parse().unwrap_or(0);
                m.insert(task, (field("JobState"), restarts, field("JobId")));
            }
        }
        m
    }

    /// Waits until every element is in one of `states`; returns the most elements seen
    /// RUNNING at once.
    fn wait_all(&self, job: &str, states: &[&str], timeout: Duration) -> usize {
        let t0 = Instant::now();
        let mut most = 0;
        loop {
            let e = self.elements(job);
            most = most.max(e.values().filter(|x| x.0 == "RUNNING").count());
            if e.len() == N as usize && e.values().all(|x| states.contains(&x.0.as_str())) {
                return most;
            }
            assert!(
                t0.elapsed() < timeout,
                "job {job} not {states:?} after {timeout:?}: {e:?}"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

/// Content hashes of every dataset file except the sessions table and the work folders.
fn tables(out: &Path) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    for f in files(out) {
        let rel = f.strip_prefix(out).unwrap().to_string_lossy().into_owned();
        if !rel.starts_with("_runs") && !rel.starts_with("sessions") && rel != "report.html" {
            m.insert(rel, poecal::catalog::hash_file(&f).unwrap());
        }
    }
    m
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            if e.path().is_dir() {
                stack.push(e.path());
            } else {
                v.push(e.path());
            }
        }
    }
    v
}

fn no_temporaries(out: &Path) {
    for f in files(out) {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        assert!(!name.contains(".tmp-"), "temporary file left: {}", f.display());
    }
}

/// One sessions row: the result columns, and the bookkeeping ones the comparison leaves out.
#[derive(Debug)]
struct Row {
    key: String,
    results: String,
    status: String,
    shard: Option<String>,
    job_id: Option<String>,
    task_id: Option<i64>,
    restart_count: Option<i64>,
    host: String,
    started: i64,
    finished: i64,
}

fn rows(out: &Path) -> Vec<Row> {
    let df = fleet::read_dataset(out, "sessions").unwrap();
    let str_col = |c: &str| -> Vec<Option<String>> {
        df.column(c)
            .unwrap()
            .str()
            .unwrap()
            .iter()
            .map(|x| x.map(|v| v.to_string()))
            .collect()
    };
    let i64_col = |c: &str| -> Vec<Option<i64>> { df.column(c).unwrap().i64().unwrap().iter().collect() };
    let f64_col = |c: &str| -> Vec<f64> {
        df.column(c)
            .unwrap()
            .f64()
            .unwrap()
            .iter()
            .map(|x| x.unwrap_or(f64::NAN))
            .collect()
    };
    let (robot, date, session) = (str_col("robot"), str_col("date"), str_col("session"));
    let (status, shard, job, host) = (
        str_col("status"),
        str_col("shard"),
        str_col("job_id"),
        str_col("host"),
    );
    let (ver, hash) = (str_col("poecal_version"), str_col("pipeline_hash"));
    let (task, restart) = (i64_col("task_id"), i64_col("restart_count"));
    let (started, finished) = (i64_col("started_at_ns"), i64_col("finished_at_ns"));
    let (np, nq) = (i64_col("n_poses"), i64_col("n_quarantined"));
    let figs: Vec<Vec<f64>> = [
        "dp_before_m",
        "dp_after_m",
        "dr_before_rad",
        "dr_after_rad",
        "index_value",
    ]
    .iter()
    .map(|c| f64_col(c))
    .collect();
    let mut v: Vec<Row> = (0..df.height())
        .map(|k| Row {
            key: format!(
                "{}/{}/{}",
                robot[k].clone().unwrap(),
                date[k].clone().unwrap(),
                session[k].clone().unwrap()
            ),
            results: format!(
                "{:?} {:?} {:?} {:?} {:?}",
                np[k],
                nq[k],
                figs.iter().map(|f| f[k].to_bits()).collect::<Vec<_>>(),
                ver[k],
                hash[k]
            ),
            status: status[k].clone().unwrap(),
            shard: shard[k].clone(),
            job_id: job[k].clone(),
            task_id: task[k],
            restart_count: restart[k],
            host: host[k].clone().unwrap(),
            started: started[k].unwrap(),
            finished: finished[k].unwrap(),
        })
        .collect();
    v.sort_by(|a, b| a.key.cmp(&b.key));
    v
}

/// key → result columns (the `sessions` table without status/reason/stages_ran, wall time,
/// times and task columns).
fn results(out: &Path) -> BTreeMap<String, String> {
    rows(out).into_iter().map(|r| (r.key, r.results)).collect()
}

fn make_fleet(dir: &Path, robots: u32, days: u32) -> PathBuf {
    let o = Command::new(root().join("deploy/slurm/make-fleet.sh"))
        .args([s(dir), &robots.to_string(), &days.to_string(), "40"])
        .env("POECAL_BIN", env!("CARGO_BIN_EXE_poecal"))
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success(), "make-fleet.sh: {}", text(&o));
    dir.to_path_buf()
}

fn logs_of(logs: &Path, job: &str) -> String {
    let mut t = String::new();
    for f in files(logs) {
        if f.file_name()
            .unwrap()
            .to_string_lossy()
            .contains(&format!("-{job}_"))
        {
            t.push_str(&std::fs::read_to_string(&f).unwrap());
        }
    }
    t
}

/// The sessions row files of a shard present in `out`.
fn rows_written(out: &Path, keys: &[String]) -> usize {
    keys.iter()
        .filter(|k| {
            let p: Vec<&str> = k.split('/').collect();
            out.join(format!(
                "sessions/robot={}/date={}/session={}/part-0.parquet",
                p[0], p[1], p[2]
            ))
            .exists()
        })
        .count()
}

#[test]
fn nightly_job_array_on_slurm() {
    let Some(c) = cluster() else { return };
    let base = tmp("slurm");
    let logs = base.join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    let fleet_root = make_fleet(&base.join("sessions"), 4, 6);
    let keys: Vec<String> = fleet::discover(&fleet_root)
        .unwrap()
        .iter()
        .map(|x| x.key())
        .collect();
    assert_eq!(keys.len(), 24);
    let shard_keys: Vec<Vec<String>> = (0..N)
        .map(|k| keys.iter().filter(|x| shard_of(x, N) == k).cloned().collect())
        .collect();
    assert!(
        shard_keys.iter().all(|v| v.len() >= 2),
        "every shard needs sessions: {shard_keys:?}"
    );

    // The reference: one --jobs 1 run.
    let reference = base.join("ref");
    let (ok, o, e) = poecal(&[
        "run",
        "pipelines/nightly.toml",
        "--sessions",
        s(&fleet_root),
        "--out",
        s(&reference),
        "--jobs",
        "1",
        "-q",
    ]);
    assert!(ok && o.contains("24 sessions: 24 ok"), "{o}{e}");
    let want_tables = tables(&reference);
    let want_results = results(&reference);
    assert!(want_tables.len() > 24 * 10, "{}", want_tables.len());

    concurrent_array(&c, &fleet_root, &base, &logs, &want_tables, &want_results);
    killed_and_requeued(
        &c,
        &fleet_root,
        &base,
        &logs,
        &shard_keys,
        &want_tables,
        &want_results,
    );
    two_arrays_at_once(&c, &fleet_root, &base, &logs, &want_tables, &want_results);
    let _ = std::fs::remove_dir_all(&base);
}

/// 4 concurrent elements on one root = one --jobs 1 run; the sessions rows name them.
fn concurrent_array(
    c: &Cluster,
    fleet_root: &Path,
    base: &Path,
    logs: &Path,
    want_tables: &BTreeMap<String, String>,
    want_results: &BTreeMap<String, String>,
) {
    let out = base.join("array");
    let t0 = Instant::now();
    let job = c.submit(fleet_root, &out, logs, &[], &[]);
    let most = c.wait_all(&job, &["COMPLETED"], Duration::from_secs(300));
    eprintln!(
        "array {job}: 4 elements done in {:.1} s, {most} running at once",
        t0.elapsed().as_secs_f64()
    );
    assert_eq!(most, N as usize, "the 4 elements ran concurrently");
    assert_eq!(
        &tables(&out),
        want_tables,
        "the array's tables are the single run's"
    );
    assert_eq!(&results(&out), want_results);
    let rows = rows(&out);
    for r in &rows {
        let k = shard_of(&r.key, N);
        assert_eq!(r.status, "ok", "{r:?}");
        assert_eq!(r.shard.as_deref(), Some(format!("{k}/{N}").as_str()), "{r:?}");
        assert_eq!(
            (r.job_id.as_deref(), r.task_id, r.restart_count),
            (Some(job.as_str()), Some(k as i64), Some(0))
        );
        assert!(
            !r.host.is_empty() && r.started <= r.finished && r.started > 1_700_000_000_000_000_000,
            "{r:?}"
        );
    }
    // The elements' session runs overlapped in time.
    let span = |k: i64| {
        let v: Vec<&Row> = rows.iter().filter(|r| r.task_id == Some(k)).collect();
        (
            v.iter().map(|r| r.started).min().unwrap(),
            v.iter().map(|r| r.finished).max().unwrap(),
        )
    };
    let spans: Vec<(i64, i64)> = (0..N as i64).map(span).collect();
    let overlapping = spans
        .iter()
        .filter(|a| spans.iter().any(|b| *a != b && a.0 < b.1 && b.0 < a.1))
        .count();
    assert!(
        overlapping >= 2,
        "no two elements worked at the same time: {spans:?}"
    );
    no_temporaries(&out);
}

/// scancel of one element and kill -9 of another's poecal, both requeued: same tables,
/// finished sessions skipped on the rerun, no temporary files.
fn killed_and_requeued(
    c: &Cluster,
    fleet_root: &Path,
    base: &Path,
    logs: &Path,
    shard_keys: &[Vec<String>],
    want_tables: &BTreeMap<String, String>,
    want_results: &BTreeMap<String, String>,
) {
    let out = base.join("killed");
    // The two biggest shards are the victims: `cancel` by scancel, `kill` by kill -9.
    let mut by_size: Vec<u32> = (0..N).collect();
    by_size.sort_by_key(|&k| std::cmp::Reverse(shard_keys[k as usize].len()));
    let (cancel, kill) = (by_size[0], by_size[1]);
    let job = c.submit(fleet_root, &out, logs, &[], &[]);
    let (mut cancelled, mut killed) = (false, false);
    let t0 = Instant::now();
    while !(cancelled && killed) {
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "victims never seen mid-run"
        );
        for (victim, done) in [(cancel, &mut cancelled), (kill, &mut killed)] {
            let n = rows_written(&out, &shard_keys[victim as usize]);
            if *done || n == 0 {
                continue;
            }
            assert!(
                n < shard_keys[victim as usize].len(),
                "element {victim} finished its {n} sessions before it could be killed"
            );
            if victim == cancel {
                c.ok("scancel", &[&format!("{job}_{victim}")]);
            } else {
                let raw = c.elements(&job)[&victim].2.clone();
                let pids = c.ok("scontrol", &["listpids", &raw]);
                let pid = pids
                    .lines()
                    .filter_map(|l| l.split_whitespace().next()?.parse::<u32>().ok())
                    .find(|p| {
                        std::fs::read_to_string(format!("/proc/{p}/comm")).is_ok_and(|c| c.trim() == "poecal")
                    })
                    .unwrap_or_else(|| panic!("no poecal process in job {raw}: {pids}"));
                c.ok("kill", &["-9", &pid.to_string()]);
            }
            eprintln!(
                "element {victim} stopped after {n} of {} sessions",
                shard_keys[victim as usize].len()
            );
            *done = true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let final_states = ["COMPLETED", "CANCELLED", "FAILED"];
    c.wait_all(&job, &final_states, Duration::from_secs(300));
    let e = c.elements(&job);
    assert_eq!(e[&cancel].0, "CANCELLED", "{e:?}");
    assert_eq!(e[&kill].0, "FAILED", "kill -9 fails the element: {e:?}");
    assert_ne!(tables(&out), *want_tables, "the killed elements left work undone");
    for victim in [cancel, kill] {
        let id = format!("{job}_{victim}");
        c.ok("scontrol", &["requeue", &id]);
        // A requeued job waits for the credential lifetime (120 s); start it now.
        c.ok("scontrol", &["update", &format!("JobId={id}"), "StartTime=now"]);
    }
    c.wait_all(&job, &["COMPLETED"], Duration::from_secs(300));
    let e = c.elements(&job);
    assert_eq!(
        (e[&cancel].1, e[&kill].1),
        (1, 1),
        "each victim restarted once: {e:?}"
    );
    assert_eq!(
        &tables(&out),
        want_tables,
        "requeued elements complete the dataset"
    );
    assert_eq!(&results(&out), want_results);
    no_temporaries(&out);
    let rows = rows(&out);
    for victim in [cancel, kill] {
        let mine: Vec<&Row> = rows.iter().filter(|r| r.task_id == Some(victim as i64)).collect();
        assert_eq!(mine.len(), shard_keys[victim as usize].len());
        assert!(mine.iter().all(|r| r.restart_count == Some(1)), "{mine:?}");
        assert!(
            mine.iter().any(|r| r.status == "skipped"),
            "sessions finished before the kill are skipped on the rerun: {mine:?}"
        );
    }
    let log = logs_of(logs, &job);
    assert!(
        log.contains("(restart 0)") && log.contains("(restart 1)"),
        "{log}"
    );
}

/// Two arrays over one root at once (wait and skip modes): the per-session locks keep them
/// apart and the dataset is the single run's.
fn two_arrays_at_once(
    c: &Cluster,
    fleet_root: &Path,
    base: &Path,
    logs: &Path,
    want_tables: &BTreeMap<String, String>,
    want_results: &BTreeMap<String, String>,
) {
    let out = base.join("overrun");
    // Held, then released together, so that both start in the same scheduling pass.
    let a = c.submit(fleet_root, &out, logs, &["--hold"], &[]);
    let b = c.submit(fleet_root, &out, logs, &["--hold"], &["--if-locked", "skip"]);
    c.ok("scontrol", &["release", &a, &b]);
    c.wait_all(&a, &["COMPLETED"], Duration::from_secs(300));
    c.wait_all(&b, &["COMPLETED"], Duration::from_secs(300));
    assert_eq!(
        &tables(&out),
        want_tables,
        "two arrays at once: the single run's tables"
    );
    assert_eq!(&results(&out), want_results);
    no_temporaries(&out);
    let rows = rows(&out);
    assert_eq!(rows.len(), 24);
    let jobs: BTreeSet<String> = rows.iter().filter_map(|r| r.job_id.clone()).collect();
    assert!(jobs.iter().all(|j| *j == a || *j == b), "{jobs:?}");
    let (la, lb) = (logs_of(logs, &a), logs_of(logs, &b));
    // The logged reasons: " WARN busy KEY: locked by pid … (slurm job J task K, …) since …".
    let busy = |log: &str, other: &str, then: &str| -> usize {
        let v: Vec<&str> = log.lines().filter(|l| l.contains("WARN busy ")).collect();
        for l in &v {
            assert!(
                l.contains("locked by pid") && l.contains(&format!("(slurm job {other} task")),
                "the holder is named: {l}"
            );
            assert!(l.contains(then), "{l}");
        }
        v.len()
    };
    // a (--if-locked wait) comes back to a busy session; b (skip) leaves it to a.
    let (na, nb) = (busy(&la, &b, "coming back to it"), busy(&lb, &a, "left to it"));
    eprintln!("two arrays: {na} + {nb} busy sessions logged; rows by job {jobs:?}");
    assert!(na + nb > 0, "the arrays never met on a session:\n{la}\n{lb}");
}

/// The lock through the CLI alone: a session whose lock another process holds is left
/// busy with --if-locked skip, and waited for (after the others) by default.
#[test]
fn a_locked_session_waits_or_is_left_busy() {
    let base = tmp("flock");
    let fleet_root = make_fleet(&base.join("sessions"), 1, 3);
    let out = base.join("out");
    let key = "pa10-01/2026-11-02/a";
    let work = out.join("_runs/pa10-01/2026-11-02/a");
    std::fs::create_dir_all(&work).unwrap();
    let lock = std::fs::File::create(work.join("fleet.flock")).unwrap();
    lock.lock().unwrap();
    std::fs::write(work.join("fleet.flock"), "the test process\n").unwrap();
    let args = [
        "run",
        "pipelines/nightly.toml",
        "--sessions",
        s(&fleet_root),
        "--out",
        s(&out),
    ];
    let mut skip = args.to_vec();
    skip.extend(["--if-locked", "skip"]);
    let (ok, o, e) = poecal(&skip);
    assert!(ok, "{o}{e}");
    assert!(o.contains("3 sessions: 2 ok, 0 skipped, 0 failed, 1 busy"), "{o}");
    assert!(
        e.contains(&format!("busy {key}: locked by the test process")),
        "{e}"
    );
    assert!(
        !out.join("sessions/robot=pa10-01/date=2026-11-02").exists(),
        "no row for a busy session"
    );
    // Default: wait for it after the others.
    let child = Command::new(env!("CARGO_BIN_EXE_poecal"))
        .args(args)
        .current_dir(root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    assert!(
        !out.join("sessions/robot=pa10-01/date=2026-11-02").exists(),
        "ran a locked session"
    );
    drop(lock);
    let r = child.wait_with_output().unwrap();
    let (o, e) = (
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr),
    );
    assert!(r.status.success(), "{o}{e}");
    assert!(o.contains("3 sessions: 1 ok, 2 skipped, 0 failed in"), "{o}");
    assert!(
        e.contains(&format!(
            "busy {key}: locked by the test process; coming back to it"
        )) && e.contains("waited"),
        "{e}"
    );
    let rows = rows(&out);
    assert_eq!(rows.len(), 3);
    assert!(
        rows.iter().all(|r| r.shard.is_none() && r.task_id.is_none()),
        "{rows:?}"
    );
    let _ = std::fs::remove_dir_all(&base);
}
