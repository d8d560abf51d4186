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
    let dir = ctx.session_dir.as_path();
    let (jr, tr) = std::thread::scope(|s| {
        let j = s.spawn(|| {
            let mut q = Vec::new();
            ingest::ingest_joints(dir, &ctx.session.joints, &limits, &mut q).map(|j| (j, q))
        });
        let t = s.spawn(|| {
            let mut q = Vec::new();
            ingest::ingest_tracker(dir, &ctx.session.tracker, &mut q).map(|t| (t, q))
        });
        (j.join(), t.join())
    });
    let (joints, mut q) = jr.map_err(|_| StageError::Other("the joint-log reader panicked".into()))??;
    let (tracker, qt) = tr.map_err(|_| StageError::Other("the tracker-log reader panicked".into()))??;
    q.extend(qt);
    ctx.outputs(vec![
        table::joints_frame(joints)?,
        table::tracker_frame(&tracker)?,
        table::quarantine_frame(&q)?,
    ])
}
