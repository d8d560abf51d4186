//! The three analyst queries of docs/fleet.md, in eager polars over the dataset.

use super::{FleetError, read_dataset};
use crate::table::str_column;
use polars::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// Query 1, drift of the calibrated verification error per robot over dates: returns
/// robot, date, session and mean_pos_err_m, sorted by robot and date.
pub fn verification_drift(out: &Path) -> Result<DataFrame, FleetError> {
    let df = read_dataset(out, "verification_summary")?;
    let p = out.join("verification_summary");
    let (set, model) = (str_column(&df, "set", &p)?, str_column(&df, "model", &p)?);
    let mask: BooleanChunked = set
        .iter()
        .zip(&model)
        .map(|(s, m)| Some(s == "verification" && m == "calibrated"))
        .collect();
    let f = df
        .filter(&mask)?
        .select(["robot", "date", "session", "mean_pos_err_m"])?;
    Ok(f.sort(["robot", "date", "session"], SortMultipleOptions::default())?)
}

/// Query 2, sessions whose calibration got worse than the robot's previous session:
/// returns robot, date, dp_after_m and previous_dp_after_m.
pub fn got_worse(out: &Path) -> Result<DataFrame, FleetError> {
    let df =
        read_dataset(out, "sessions")?.sort(["robot", "date", "session"], SortMultipleOptions::default())?;
    let p = out.join("sessions");
    let (robot, date) = (str_column(&df, "robot", &p)?, str_column(&df, "date", &p)?);
    let dp: Vec<f64> = df
        .column("dp_after_m")?
        .f64()?
        .iter()
        .map(|v| v.unwrap_or(f64::NAN))
        .collect();
    let (mut r, mut d, mut now, mut before) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for k in 1..df.height() {
        if robot[k] == robot[k - 1] && dp[k] > dp[k - 1] {
            r.push(robot[k].clone());
            d.push(date[k].clone());
            now.push(dp[k]);
            before.push(dp[k - 1]);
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
        let Ok(df) = read_dataset(out, t) else { continue };
        let p = out.join(t);
        for (robot, reason) in str_column(&df, "robot", &p)?
            .into_iter()
            .zip(str_column(&df, "reason", &p)?)
        {
            *counts.entry((robot, reason)).or_default() += 1;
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
