//! Stage `socket_split`: a socket recording's configurations into the fixture positions a
//! calibration sees and those held out to verify it, whole positions at a time (as the users
//! of socket fixtures evaluate: a fixture the fit never saw).

use super::params::{Check, ParamError};
use super::{Outputs, Port, StageCtx, StageError, StageKind};
use crate::ingest::SessionSource;
use crate::table::codec::Table;
use crate::table::codec::columns::SocketConfigs;
use crate::table::codec::sockets::config_rows;

crate::stage_params! {
    /// Parameters of stage `socket_split`.
    pub struct SocketSplitParams {
        holdout: Option<Vec<String>> = None => "fixture positions held out for verification; unset: the session's [sockets] holdout, else the last position (in name order) when there are two or more; [] holds none out",
    }
}

impl Check for SocketSplitParams {}

/// Stage kind `socket_split`.
pub struct SocketSplit;

/// The fixture positions of `fixtures` (in table order) held out: `asked`, else the
/// session's, else the last in name order when there are two or more.
pub fn held_out(fixtures: &[String], asked: Option<&[String]>, session: Option<&[String]>) -> Vec<String> {
    if let Some(h) = asked.or(session) {
        return h.to_vec();
    }
    let mut names = fixtures.to_vec();
    names.sort();
    names.dedup();
    if names.len() >= 2 {
        names.last().cloned().into_iter().collect()
    } else {
        Vec::new()
    }
}

fn rows(t: &SocketConfigs, keep: impl Fn(&str) -> bool) -> SocketConfigs {
    let idx: Vec<usize> = (0..t.config_id.len()).filter(|&k| keep(&t.fixture[k])).collect();
    config_rows(t, &idx)
}

impl StageKind for SocketSplit {
    type Params = SocketSplitParams;
    const NAME: &'static str = "socket_split";
    const SUMMARY: &'static str = "fixture positions to calibrate on and to hold out for verification";
    const INPUTS: &'static [Port] = &[Port::one("configs", "socket_configs")];
    const OUTPUTS: &'static [Port] = &[
        Port::one("calibration", "socket_configs"),
        Port::one("verification", "socket_configs"),
    ];

    fn run(ctx: &StageCtx, p: &SocketSplitParams) -> Result<Outputs, StageError> {
        let input = ctx.input("configs")?;
        let t = SocketConfigs::decode(&input.df, ctx.model.n_joints(), input.path())?;
        let session = ctx.session().ok().and_then(|s| match s.file.source() {
            Ok(SessionSource::Sockets(c)) => c.holdout.clone(),
            _ => None,
        });
        let hold = held_out(&t.fixture, p.holdout.as_deref(), session.as_deref());
        if let Some(bad) = hold.iter().find(|h| !t.fixture.contains(h)) {
            let mut names = t.fixture.clone();
            names.sort();
            names.dedup();
            return Err(ParamError::new(
                "holdout",
                format!(
                    "fixture position '{bad}' is not in the recording ({})",
                    names.join(", ")
                ),
            )
            .into());
        }
        let cal = rows(&t, |f| !hold.iter().any(|h| h == f));
        if cal.config_id.is_empty() {
            return Err(ParamError::new(
                "holdout",
                "holds out every fixture position: nothing is left to calibrate on",
            )
            .into());
        }
        let ver = rows(&t, |f| hold.iter().any(|h| h == f));
        let note = format!(
            "socket_split: {} configurations to calibrate on, {} held out ({})",
            cal.config_id.len(),
            ver.config_id.len(),
            if hold.is_empty() {
                "no fixture position held out".to_string()
            } else {
                hold.join(", ")
            }
        );
        Ok(Outputs::new()
            .table("calibration", cal.encode()?)
            .table("verification", ver.encode()?)
            .note(note))
    }
}
