//! Stage `ingest`: the session's raw joint and tracker logs → `joints`, `tracker`,
//! `quarantine` (see [`crate::ingest`]).

use super::{Kind, Params, StageCtx, StageError, Tables};
use crate::{ingest, table};

pub fn kind() -> Kind {
    Kind {
        name: "ingest",
        summary: "validated import of the session's joint and tracker logs (files from session.toml)",
        params: &[],
        uses: &[],
        writes: &["joints", "tracker", "quarantine"],
        run,
    }
}

fn run(ctx: &StageCtx, _inputs: &Tables, _p: &Params) -> Result<Tables, StageError> {
    let limits: Vec<(f64, f64)> = ctx.model.joints.iter().map(|j| (j.lower, j.upper)).collect();
    let (joints, tracker, q) = ingest::ingest_session(&ctx.session_dir, ctx.session, &limits)?;
    ctx.outputs(vec![
        table::joints_frame(joints)?,
        table::tracker_frame(&tracker)?,
        table::quarantine_frame(&q)?,
    ])
}
