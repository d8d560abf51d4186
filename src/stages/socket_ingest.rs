//! Stage `socket_ingest`: a ball-in-socket session's recording ([`crate::ingest::sockets`])
//! → `socket_configs` (one row per configuration, SI), `socket_distances` (the fixture's
//! known distances) and `quarantine` (the rows rejected, with a reason).

use super::params::Check;
use super::{External, Outputs, Port, StageCtx, StageError, StageKind};
use crate::ingest::{IngestError, SessionSource, count_reasons, sockets};
use crate::table::codec::{self, Table, sockets::socket_tables};

crate::stage_params! {
    /// Parameters of stage `socket_ingest` (none: the session's [sockets] says what to read).
    pub struct SocketIngestParams {}
}

impl Check for SocketIngestParams {}

/// Stage kind `socket_ingest`.
pub struct SocketIngest;

impl StageKind for SocketIngest {
    type Params = SocketIngestParams;
    const NAME: &'static str = "socket_ingest";
    const SUMMARY: &'static str = "validated import of a ball-in-socket recording (per-socket files or one table, from session.toml's [sockets])";
    const INPUTS: &'static [Port] = &[];
    const OUTPUTS: &'static [Port] = &[
        Port::one("configs", "socket_configs"),
        Port::one("distances", "socket_distances"),
        Port::one("quarantine", "quarantine"),
    ];
    const EXTERNAL: &'static [External] = &[External::SessionLogs];

    fn run(ctx: &StageCtx, _p: &SocketIngestParams) -> Result<Outputs, StageError> {
        let s = ctx.session()?;
        let SessionSource::Sockets(cfg) = s.file.source().map_err(IngestError::Config)? else {
            return Err(IngestError::Config(
                "stage socket_ingest reads a [sockets] recording, and the session has none: use the default pipeline (poecal run --session …) for tracker sessions".into(),
            )
            .into());
        };
        let mut q = Vec::new();
        let rec = sockets::read_sockets(s.dir, cfg, ctx.model, &mut q)?;
        let counts = rec.set.counts();
        let note = format!(
            "socket_ingest {}: {} configurations in {} sockets of {} fixture positions ({} per socket), {} mount(s), {} known distance(s); quarantined {} rows: {}",
            s.file.robot,
            rec.set.configs.len(),
            rec.set.used_sockets().len(),
            rec.set.used_fixtures().len(),
            {
                let used: Vec<usize> = counts.iter().copied().filter(|&n| n > 0).collect();
                format!(
                    "{}–{}",
                    used.iter().min().unwrap_or(&0),
                    used.iter().max().unwrap_or(&0)
                )
            },
            rec.set.used_mounts().len(),
            rec.set.distances.len(),
            q.len(),
            count_reasons(&q)
        );
        let (configs, distances) = socket_tables(&rec);
        Ok(Outputs::new()
            .table("configs", configs.encode()?)
            .table("distances", distances.encode()?)
            .table("quarantine", codec::encode_quarantine(&q)?)
            .note(note))
    }
}
