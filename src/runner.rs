//! Who is running, and when (the leaf layer: no poecal imports): the scheduler task identity (a Slurm job-array
//! element, a Kubernetes Indexed Job pod, or a plain process) and wall-clock times, as the
//! `sessions` table's bookkeeping columns — what a night that failed on one node needs.

use std::sync::OnceLock;

/// The process's place in a scheduler, read once from its environment.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Runner {
    /// `slurm` (SLURM_JOB_ID set), `kubernetes` (JOB_COMPLETION_INDEX set) or none.
    pub scheduler: Option<String>,
    /// Slurm: SLURM_ARRAY_JOB_ID (the array's id), else SLURM_JOB_ID; Kubernetes: JOB_NAME
    /// when the manifest passes it (downward API).
    pub job_id: Option<String>,
    /// SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX.
    pub task_id: Option<i64>,
    /// Slurm: SLURM_RESTART_COUNT (0 when unset: never requeued).
    pub restart_count: Option<i64>,
    pub host: String,
    pub pid: i64,
}

impl Runner {
    /// The identity from a variable lookup (the environment, or a map in tests).
    pub fn from_vars(var: impl Fn(&str) -> Option<String>, host: String, pid: i64) -> Runner {
        let int = |k: &str| var(k).and_then(|v| v.trim().parse::<i64>().ok());
        if var("SLURM_JOB_ID").is_some() {
            Runner {
                scheduler: Some("slurm".into()),
                job_id: var("SLURM_ARRAY_JOB_ID").or_else(|| var("SLURM_JOB_ID")),
                task_id: int("SLURM_ARRAY_TASK_ID"),
                restart_count: Some(int("SLURM_RESTART_COUNT").unwrap_or(0)),
                host,
                pid,
            }
        } else if var("JOB_COMPLETION_INDEX").is_some() {
            Runner {
                scheduler: Some("kubernetes".into()),
                job_id: var("JOB_NAME"),
                task_id: int("JOB_COMPLETION_INDEX"),
                restart_count: None,
                host,
                pid,
            }
        } else {
            Runner {
                scheduler: None,
                job_id: None,
                task_id: None,
                restart_count: None,
                host,
                pid,
            }
        }
    }

    /// This process's identity (read once).
    pub fn current() -> &'static Runner {
        static R: OnceLock<Runner> = OnceLock::new();
        R.get_or_init(|| {
            Runner::from_vars(
                |k| std::env::var(k).ok().filter(|v| !v.is_empty()),
                hostname(),
                std::process::id() as i64,
            )
        })
    }

    /// One line for logs and lock files: `pid 12 on node1 (slurm job 40 task 3, restart 1)`.
    pub fn describe(&self) -> String {
        let mut s = format!("pid {} on {}", self.pid, self.host);
        if let Some(sch) = &self.scheduler {
            s.push_str(&format!(" ({sch}"));
            if let Some(j) = &self.job_id {
                s.push_str(&format!(" job {j}"));
            }
            if let Some(t) = self.task_id {
                s.push_str(&format!(" task {t}"));
            }
            if let Some(r) = self.restart_count {
                s.push_str(&format!(", restart {r}"));
            }
            s.push(')');
        }
        s
    }
}

/// The host name (the kernel's, else $HOSTNAME, else "unknown").
pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// Wall-clock time as nanoseconds since the Unix epoch (UTC).
pub fn now_unix_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as i64)
        .unwrap_or(0)
}

/// `YYYY-MM-DDTHH:MM:SS.mmmZ` of nanoseconds since the Unix epoch (civil-from-days, UTC).
pub fn utc_iso(ns: i64) -> String {
    let (secs, ms) = (
        ns.div_euclid(1_000_000_000),
        ns.rem_euclid(1_000_000_000) / 1_000_000,
    );
    let (days, sod) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Howard Hinnant's days-to-civil algorithm.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}.{ms:03}Z",
        sod / 3600,
        sod % 3600 / 60,
        sod % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn runner(vars: &[(&str, &str)]) -> Runner {
        let m: HashMap<String, String> = vars.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        Runner::from_vars(|k| m.get(k).cloned(), "node1".into(), 42)
    }

    #[test]
    fn slurm_array_element() {
        let r = runner(&[
            ("SLURM_JOB_ID", "57"),
            ("SLURM_ARRAY_JOB_ID", "54"),
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_RESTART_COUNT", "1"),
        ]);
        assert_eq!(r.scheduler.as_deref(), Some("slurm"));
        assert_eq!(r.job_id.as_deref(), Some("54"));
        assert_eq!((r.task_id, r.restart_count), (Some(3), Some(1)));
        assert_eq!(r.describe(), "pid 42 on node1 (slurm job 54 task 3, restart 1)");
        // A plain batch job (no array), never requeued.
        let r = runner(&[("SLURM_JOB_ID", "9")]);
        assert_eq!(
            (r.job_id.as_deref(), r.task_id, r.restart_count),
            (Some("9"), None, Some(0))
        );
    }

    #[test]
    fn kubernetes_and_plain_process() {
        let r = runner(&[("JOB_COMPLETION_INDEX", "2"), ("JOB_NAME", "poecal-nightly")]);
        assert_eq!(r.scheduler.as_deref(), Some("kubernetes"));
        assert_eq!(
            (r.job_id.as_deref(), r.task_id),
            (Some("poecal-nightly"), Some(2))
        );
        let r = runner(&[]);
        assert_eq!((r.scheduler.clone(), r.task_id), (None, None));
        assert_eq!(r.describe(), "pid 42 on node1");
    }

    #[test]
    fn iso_times() {
        assert_eq!(utc_iso(0), "1970-01-01T00:00:00.000Z");
        // date -u -d @1797277804.5 +%FT%T: 2026-12-14T19:50:04
        assert_eq!(utc_iso(1_797_277_804_500_000_000), "2026-12-14T19:50:04.500Z");
        assert_eq!(utc_iso(951_782_400_000_000_000), "2000-02-29T00:00:00.000Z");
    }
}
