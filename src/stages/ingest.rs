//! Stage `ingest`: the session's raw joint and tracker logs → `joints`, `tracker`,
//! `quarantine`, and for a point tracker (smr1, smr3, markers) `tracker_points` (see
//! [`crate::ingest`]).

use super::params::Check;
use super::{External, Outputs, Port, StageCtx, StageError, StageKind};
use crate::ingest;
use crate::table::codec;

crate::stage_params! {
    /// Parameters of stage `ingest` (none: the session file says what to read).
    pub struct IngestParams, cli = IngestFlags {}
}

impl Check for IngestParams {}

/// Stage kind `ingest`.
pub struct Ingest;

impl StageKind for Ingest {
    type Params = IngestParams;
    const NAME: &'static str = "ingest";
    const SUMMARY: &'static str =
        "validated import of the session's joint and tracker logs (files from session.toml)";
    const INPUTS: &'static [Port] = &[];
    const OUTPUTS: &'static [Port] = &[
        Port::one("joints", "joints"),
        Port::one("tracker", "tracker"),
        Port::one("quarantine", "quarantine"),
        Port::optional("tracker_points", "tracker_points"),
    ];
    const EXTERNAL: &'static [External] = &[External::SessionLogs];

    fn run(ctx: &StageCtx, _p: &IngestParams) -> Result<Outputs, StageError> {
        let s = ctx.session()?;
        let limits: Vec<(f64, f64)> = ctx.model.joints.iter().map(|j| (j.lower, j.upper)).collect();
        let (joints, tracker, q) = ingest::ingest_session(s.dir, s.file, &limits)?;
        let note = format!(
            "ingest {}: {} joint samples, {} tracker samples ({} flagged invalid); quarantined {} rows: {}",
            s.file.robot,
            joints.t_ns.len(),
            tracker.t_ns.len(),
            tracker.invalid_t_ns.len(),
            q.len(),
            ingest::count_reasons(&q)
        );
        let mut out = Outputs::new()
            .table("joints", codec::encode_joints(joints)?)
            .table("tracker", codec::encode_tracker(&tracker)?)
            .table("quarantine", codec::encode_quarantine(&q)?)
            .note(note);
        if let Some(points) = &tracker.points {
            out = out.table("tracker_points", codec::encode_tracker_points(points)?);
        }
        Ok(out)
    }
}
