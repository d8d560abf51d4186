//! Per-session locks, so that two fleet runs over one output root — a night that overran
//! into the next, or a requeued Slurm task next to a copy still running — never process the
//! same session at once.
//!
//! The lock is an exclusive `flock(2)` on `OUT/_runs/<robot>/<date>/<session>/fleet.flock`,
//! held while the session's pipeline runs, its tables are published and its `sessions` row
//! is written. The kernel drops it when the holder dies (kill -9, an OOM kill, `scancel`),
//! so a killed run never leaves a stale lock behind; the file itself stays and names the
//! last holder. On a shared file system the lock is as good as the file system's `flock`
//! (Linux NFS clients map it to NFSv4 byte-range locks; Lustre needs `-o flock`).
//!
//! A session found locked is either deferred — the run does every other session first and
//! then waits for it ([`IfLocked::Wait`], the default: afterwards it is normally skipped as
//! unchanged) — or left to its holder ([`IfLocked::Skip`]: status `busy`, no `sessions`
//! row written). Both are logged with the holder's identity.

use super::{SessionOutcome, SessionRef};
use crate::io::flock;
use crate::runner::{Runner, now_unix_ns};
use crate::table::codec::{RunSummary, SessionRow, SessionStatus};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// What a run does with a session another run holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IfLocked {
    /// Do the other sessions first, then wait for the lock and run it.
    #[default]
    Wait,
    /// Leave it to the holder: outcome `busy`, no `sessions` row.
    Skip,
}

impl std::str::FromStr for IfLocked {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "wait" => Ok(IfLocked::Wait),
            "skip" => Ok(IfLocked::Skip),
            _ => Err(format!("{s}: expected wait or skip")),
        }
    }
}

impl SessionRef {
    /// The session's work folder `OUT/_runs/<robot>/<date>/<session>/`.
    pub fn work_dir(&self, out: &Path) -> PathBuf {
        out.join("_runs")
            .join(&self.robot)
            .join(&self.date)
            .join(&self.session)
    }
}

/// A held session lock, released when dropped (or when the process dies).
#[derive(Debug)]
pub struct SessionLock {
    _lock: flock::Lock,
}

/// Opens the session's lock file and tries (or, with `block`, waits) to lock it.
/// `Ok(None)`: another run holds it.
fn lock(out: &Path, s: &SessionRef, block: bool) -> Result<Option<SessionLock>, String> {
    let dir = s.work_dir(out);
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join("fleet.flock");
    let lock = if block {
        Some(flock::lock(&path).map_err(|e| format!("locking {e}"))?)
    } else {
        flock::try_lock(&path).map_err(|e| format!("locking {e}"))?
    };
    Ok(lock.map(|l| SessionLock { _lock: l }))
}

/// The holder a lock file names.
fn holder(out: &Path, s: &SessionRef) -> String {
    flock::holder(&s.work_dir(out).join("fleet.flock"))
}

/// A session handed to a worker.
#[derive(Debug)]
pub enum Claim {
    /// Run session `i`; the lock is held until the value is dropped.
    Run(usize, SessionLock),
    /// Session `i` is another run's (skip mode): the reason names the holder.
    Busy(usize, String),
    /// The lock file could not be created or locked.
    Failed(usize, String),
}

/// Hands out sessions to the workers of one fleet run: in order, deferring locked ones to
/// the end (wait mode) or reporting them busy (skip mode).
pub struct Claims<'a> {
    sessions: &'a [SessionRef],
    out: &'a Path,
    mode: IfLocked,
    next: AtomicUsize,
    deferred: Mutex<VecDeque<usize>>,
}

impl<'a> Claims<'a> {
    pub fn new(sessions: &'a [SessionRef], out: &'a Path, mode: IfLocked) -> Self {
        Claims {
            sessions,
            out,
            mode,
            next: AtomicUsize::new(0),
            deferred: Mutex::new(VecDeque::new()),
        }
    }

    /// The next session for a worker, `None` when every session was handed out.
    pub fn next(&self) -> Option<Claim> {
        loop {
            let i = self.next.fetch_add(1, Ordering::SeqCst);
            let Some(s) = self.sessions.get(i) else { break };
            match lock(self.out, s, false) {
                Ok(Some(l)) => return Some(Claim::Run(i, l)),
                Err(e) => return Some(Claim::Failed(i, e)),
                Ok(None) => {
                    let who = holder(self.out, s);
                    match self.mode {
                        IfLocked::Skip => {
                            tracing::warn!(
                                "busy {}: locked by {who}; left to it (--if-locked skip)",
                                s.key()
                            );
                            return Some(Claim::Busy(i, format!("locked by {who}")));
                        }
                        IfLocked::Wait => {
                            tracing::warn!(
                                "busy {}: locked by {who}; coming back to it after the other sessions",
                                s.key()
                            );
                            if let Ok(mut d) = self.deferred.lock() {
                                d.push_back(i);
                            }
                        }
                    }
                }
            }
        }
        let i = self.deferred.lock().ok()?.pop_front()?;
        let s = &self.sessions[i];
        let t0 = Instant::now();
        Some(match lock(self.out, s, true) {
            Ok(Some(l)) => {
                tracing::warn!(
                    "waited {:.2} s for the lock of {}",
                    t0.elapsed().as_secs_f64(),
                    s.key()
                );
                Claim::Run(i, l)
            }
            Ok(None) => Claim::Failed(i, "lock not acquired".into()),
            Err(e) => Claim::Failed(i, e),
        })
    }
}

/// The outcome of a session that did not run (busy or its lock failed).
pub fn not_run(s: &SessionRef, status: SessionStatus, reason: String) -> SessionOutcome {
    let now = now_unix_ns();
    SessionOutcome {
        session: s.clone(),
        row: SessionRow {
            status,
            reason,
            stages_ran: 0,
            summary: RunSummary::default(),
            poecal_version: env!("CARGO_PKG_VERSION").to_string(),
            pipeline_hash: String::new(),
            wall_s: 0.0,
            shard: None,
            runner: Runner::current().clone(),
            started_at_ns: now,
            finished_at_ns: now,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn session(robot: &str) -> SessionRef {
        SessionRef {
            dir: PathBuf::from("unused"),
            robot: robot.into(),
            date: "2026-12-01".into(),
            session: "a".into(),
        }
    }

    #[test]
    fn a_locked_session_is_deferred_or_busy() {
        let out = std::env::temp_dir().join(format!("poecal-session-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let sessions = [session("r1"), session("r2"), session("r3")];
        // Another "run" holds r1 (a second open file description conflicts like another process).
        let held = lock(&out, &sessions[0], false).unwrap().unwrap();
        assert!(lock(&out, &sessions[0], false).unwrap().is_none());
        assert!(holder(&out, &sessions[0]).starts_with(&format!("pid {}", std::process::id())));

        let skip = Claims::new(&sessions, &out, IfLocked::Skip);
        let mut seen = Vec::new();
        while let Some(c) = skip.next() {
            match c {
                Claim::Run(i, _) => seen.push(format!("run {i}")),
                Claim::Busy(i, why) => {
                    assert!(why.starts_with("locked by pid"), "{why}");
                    seen.push(format!("busy {i}"))
                }
                Claim::Failed(i, e) => panic!("{i}: {e}"),
            }
        }
        assert_eq!(seen, ["busy 0", "run 1", "run 2"]);

        // Wait mode: r1 comes last, once its holder lets go.
        let wait = Claims::new(&sessions, &out, IfLocked::Wait);
        let order: Vec<usize> = std::thread::scope(|sc| {
            let h = sc.spawn(|| {
                let mut order = Vec::new();
                while let Some(c) = wait.next() {
                    match c {
                        Claim::Run(i, _) => order.push(i),
                        other => panic!("{other:?}"),
                    }
                }
                order
            });
            std::thread::sleep(std::time::Duration::from_millis(200));
            drop(held);
            h.join().unwrap()
        });
        assert_eq!(order, [1, 2, 0]);
        let _ = std::fs::remove_dir_all(&out);
    }
}
