//! The three analyst queries of docs/fleet.md, in eager polars over the dataset.

use super::{FleetError, read_parts};
use crate::table::codec::VerificationSummary;
use crate::table::codec::columns::{Quarantine, Sessions};
use polars::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// Query 1, drift of the calibrated verification error per robot over dates: returns
/// robot, date, session and mean_pos_err_m, sorted by robot and date.
pub fn verification_drift(out: &Path) -> Result<DataFrame, FleetError> {
    let mut rows: Vec<([String; 3], f64)> = Vec::new();
    for (part, vs) in read_parts::<VerificationSummary>(out, "verification_summary")? {
        if let Some(d) = vs.get("verification", "calibrated") {
            rows.push((part, d.mean_pos_m));
        }
    }
    rows.sort_by(|a, b| a.0.cmp(&b.0));
    let part_col = |k: usize| rows.iter().map(|r| r.0[k].clone()).collect::<Vec<_>>();
    Ok(DataFrame::new(
        rows.len(),
        vec![
            Column::new("robot".into(), part_col(0)),
            Column::new("date".into(), part_col(1)),
            Column::new("session".into(), part_col(2)),
            Column::new(
                "mean_pos_err_m".into(),
                rows.iter().map(|r| r.1).collect::<Vec<_>>(),
            ),
        ],
    )?)
}

/// Query 2, sessions whose calibration got worse than the robot's previous session:
/// returns robot, date, dp_after_m and previous_dp_after_m.
pub fn got_worse(out: &Path) -> Result<DataFrame, FleetError> {
    let mut rows: Vec<([String; 3], f64)> = Vec::new();
    for (part, s) in read_parts::<Sessions>(out, "sessions")? {
        for dp in s.dp_after_m {
            rows.push((part.clone(), dp.unwrap_or(f64::NAN)));
        }
    }
    rows.sort_by(|a, b| a.0.cmp(&b.0));
    let (mut r, mut d, mut now, mut before) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for k in 1..rows.len() {
        let ((p, dp), (q, prev)) = (&rows[k], &rows[k - 1]);
        if p[0] == q[0] && dp > prev {
            r.push(p[0].clone());
            d.push(p[1].clone());
            now.push(*dp);
            before.push(*prev);
        }
    }
    Ok(DataFrame::new(
        r.len(),
        vec![
            Column::new("robot".into(), r),
            Column::new("date".into(), d),
            Column::new("dp_after_m".into(), now),
            Column::new("previous_dp_after_m".into(), before),
        ],
    )?)
}

/// Query 3, quarantine reasons by robot over the ingest and poses quarantines: returns
/// robot, reason and count, sorted.
pub fn quarantine_by_robot(out: &Path) -> Result<DataFrame, FleetError> {
    let mut counts: BTreeMap<(String, String), i64> = BTreeMap::new();
    for t in ["quarantine", "poses_quarantine"] {
        let Ok(parts) = read_parts::<Quarantine>(out, t) else {
            continue;
        };
        for ([robot, ..], q) in parts {
            for reason in q.reason {
                *counts.entry((robot.clone(), reason)).or_default() += 1;
            }
        }
    }
    let (mut r, mut q, mut c) = (Vec::new(), Vec::new(), Vec::new());
    for ((robot, reason), n) in counts {
        r.push(robot);
        q.push(reason);
        c.push(n);
    }
    Ok(DataFrame::new(
        r.len(),
        vec![
            Column::new("robot".into(), r),
            Column::new("reason".into(), q),
            Column::new("count".into(), c),
        ],
    )?)
}
