//! Stage `ingest`: the session's raw joint and tracker logs → `joints`, `tracker`,
//! `quarantine`, and for a point tracker (smr1, smr3, markers) `tracker_points` (see
//! [`crate::ingest`]). For a session given as a measurement table
//! ([`crate::ingest::table_session`]) it checks the table's rows (quarantine) and writes
//! empty `joints` and `tracker` tables (and for kind `point` an empty `tracker_points`).

use super::params::Check;
use super::{External, Outputs, Port, StageCtx, StageError, StageKind};
use crate::ingest::{self, IngestError, SessionSource, table_session};
use crate::table::codec;

crate::stage_params! {
    /// Parameters of stage `ingest` (none: the session file says what to read).
    pub struct IngestParams {}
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
        let source = s.file.source().map_err(IngestError::Config)?;
        let (joints, tracker, q, counts) = match source {
            SessionSource::Logs { joints, tracker } => {
                let limits: Vec<(f64, f64)> = ctx.model.joints.iter().map(|j| (j.lower, j.upper)).collect();
                let (j, t, q) = ingest::ingest_session(s.dir, joints, tracker, &limits)?;
                let counts = format!(
                    "{} joint samples, {} tracker samples ({} flagged invalid)",
                    j.t_ns.len(),
                    t.t_ns.len(),
                    t.invalid_t_ns.len()
                );
                (j, t, q, counts)
            }
            SessionSource::Sockets(_) => {
                return Err(IngestError::Config(
                    "the session is a ball-in-socket recording ([sockets]): run the bundled sockets pipeline (poecal run --session … picks it), whose stage socket_ingest reads it".into(),
                )
                .into());
            }
            SessionSource::Plan(cell) => {
                return Err(IngestError::Config(format!(
                    "the session is a planning cell ({cell}) with nothing recorded: run a planning pipeline (pipelines/plan.toml), or give the session [joints] and [tracker] or [measurements]"
                ))
                .into());
            }
            SessionSource::Table(table) => {
                // No streams: the poses stage reads the table itself; here its rows are checked.
                let mut q = Vec::new();
                let poses = table_session::read_measurement_table(s.dir, table, ctx.model, &mut q)?;
                let j = ingest::Joints {
                    q: vec![Vec::new(); ctx.model.n_joints()],
                    ..Default::default()
                };
                let counts = format!("{} measurements in {}", poses.len(), table.path);
                // A point table: an empty `tracker_points` table (the points are in the
                // table, one per row, and go straight to the poses stage's `points`), so a
                // point pipeline (pipelines/points.toml) binds the same ports as for logs.
                let tracker = ingest::Tracker {
                    points: (table.kind == table_session::TableKind::Point)
                        .then(ingest::TrackerPoints::default),
                    ..Default::default()
                };
                (j, tracker, q, counts)
            }
        };
        let note = format!(
            "ingest {}: {counts}; quarantined {} rows: {}",
            s.file.robot,
            q.len(),
            ingest::count_reasons(&q)
        );
        // The two large tables are encoded on two threads (each independent of the other).
        let (jdf, tdf) = std::thread::scope(|sc| {
            let t = sc.spawn(|| codec::encode_tracker(&tracker));
            let j = codec::encode_joints(joints);
            (j, t.join())
        });
        let tdf = tdf.map_err(|_| StageError::Data {
            table: "tracker".into(),
            message: "encoding the tracker table panicked".into(),
        })?;
        let mut out = Outputs::new()
            .table("joints", jdf?)
            .table("tracker", tdf?)
            .table("quarantine", codec::encode_quarantine(&q)?)
            .note(note);
        if let Some(points) = &tracker.points {
            out = out.table("tracker_points", codec::encode_tracker_points(points)?);
        }
        Ok(out)
    }
}
