//! Stage `summary`: one `run_summary` row from whatever of the run's main tables the
//! pipeline binds — poses found and quarantined (from the poses stage's table on one port,
//! `tracked`: its `poses`, or with a point tracker its `points` — the dwells that gave
//! points), the registration residual, the selection, and the errors before and after
//! calibration. The CLI's end-of-run summary and the fleet's
//! `sessions` table read it, so neither knows a pipeline's table names.

use super::measured::{Holds, holds};
use super::params::Check;
use super::{Arity, Input, Outputs, Port, Renamed, StageCtx, StageError, StageKind, TRACKED};
use crate::table::TableError;
use crate::table::codec::columns::Quarantine;
use crate::table::codec::{
    self, BeforeAfter, Registration, RunSummary, SelectedSet, Table, VerificationSummary,
};
use std::collections::BTreeSet;

crate::stage_params! {
    /// Parameters of stage `summary` (none).
    pub struct SummaryParams {}
}

impl Check for SummaryParams {}

/// Stage kind `summary`.
pub struct Summary;

fn before_after(s: &VerificationSummary, set: &str) -> Option<BeforeAfter> {
    let (b, a) = (s.get(set, "nominal")?, s.get(set, "calibrated")?);
    Some(BeforeAfter {
        n_poses: a.n_poses as i64,
        before: *b,
        after: *a,
        frames_only: s.get(set, "frames_only").copied(),
    })
}

/// Dwells the poses stage rejected: rows of a quarantine table whose source is the poses
/// stage; with a points table, the distinct dwells among them that gave no point (a dwell
/// whose 6D pose was rejected may still give points, e.g. with a marker hidden).
fn dwell_rows(q: &Input, points: Option<&BTreeSet<i64>>) -> Result<i64, TableError> {
    let Quarantine {
        source: sources,
        row: rows,
        ..
    } = Quarantine::decode(&q.df, 0, q.path())?;
    let Some(points) = points else {
        return Ok(sources.iter().filter(|s| *s == "poses").count() as i64);
    };
    let lost: BTreeSet<i64> = sources
        .iter()
        .zip(&rows)
        .filter(|(s, r)| *s == "poses" && !points.contains(r))
        .map(|(_, r)| *r)
        .collect();
    Ok(lost.len() as i64)
}

impl StageKind for Summary {
    type Params = SummaryParams;
    const NAME: &'static str = "summary";
    const SUMMARY: &'static str =
        "one run_summary row: poses, quarantine counts, registration, selection, errors before/after";
    const INPUTS: &'static [Port] = &[
        Port::of("tracked", Arity::Optional, &TRACKED),
        Port::optional("quarantine", "quarantine"),
        Port::optional("poses_quarantine", "quarantine"),
        Port::optional("registration", "registration"),
        Port::optional("selection", "selection"),
        Port::optional("verification_summary", "verification_summary"),
    ];
    const RENAMED_INPUTS: &'static [Renamed] = &[("poses", "tracked"), ("points", "tracked")];
    const OUTPUTS: &'static [Port] = &[Port::one("run_summary", "run_summary")];

    fn run(ctx: &StageCtx, _p: &SummaryParams) -> Result<Outputs, StageError> {
        // A points table counts the distinct poses that gave points; a poses table its rows.
        let tracked = ctx.optional("tracked");
        let points: Option<BTreeSet<i64>> = match tracked {
            Some(p) if holds(p)? == Holds::Points => {
                Some(codec::decode_pose_ids(&p.df, p.path())?.into_iter().collect())
            }
            _ => None,
        };
        let mut s = RunSummary {
            n_poses: match &points {
                Some(p) => Some(p.len() as i64),
                None => tracked.map(|p| p.df.height() as i64),
            },
            ..Default::default()
        };
        let ingest_q = ctx.optional("quarantine").map(|q| q.df.height() as i64);
        let poses_q = ctx.optional("poses_quarantine");
        s.n_rows_quarantined_ingest = ingest_q;
        s.n_dwells_quarantined = poses_q.map(|q| dwell_rows(q, points.as_ref())).transpose()?;
        if ingest_q.is_some() || poses_q.is_some() {
            s.n_quarantined =
                Some(ingest_q.unwrap_or(0) + poses_q.map(|q| q.df.height() as i64).unwrap_or(0));
        }
        if let Some(r) = ctx.optional("registration") {
            s.registration_rms_m = Some(Registration::decode(&r.df, r.path())?.rms_residual_m);
        }
        if let Some(sel) = ctx.optional("selection") {
            let set = SelectedSet::decode(&sel.df, sel.path())?;
            s.n_selected = Some(set.pose_ids.len() as i64);
            s.index = Some(set.index);
            s.index_value = Some(set.index_value);
        }
        if let Some(v) = ctx.optional("verification_summary") {
            let vs = VerificationSummary::decode(&v.df, v.path())?;
            s.calibration = before_after(&vs, "calibration");
            s.verification = before_after(&vs, "verification");
            s.verification_error_bar = vs
                .error_bar("verification", "calibrated")
                .filter(|b| !b.within_2sigma.is_nan())
                .copied();
        }
        Ok(Outputs::new().table("run_summary", s.encode()?))
    }
}
