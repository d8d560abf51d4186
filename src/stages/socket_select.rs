//! Stage `socket_select`: fewer, better configurations — `per_socket` configurations of
//! every socket of the calibration set chosen by the D-optimality of the socket Jacobian
//! with the socket centres eliminated, balanced over sockets
//! ([`crate::measurement::sockets::select`]); all of them with `per_socket = 0` (the
//! default: the bundled session's fit is best with all, `poecal bench sockets`).

use super::params::Check;
use super::{Outputs, Port, StageCtx, StageError, StageKind};
use crate::measurement::sockets::select::{d_optimality, select_per_socket};
use crate::table::codec::Table;
use crate::table::codec::columns::{SocketConfigs, SocketDistances};
use crate::table::codec::sockets::{config_rows, socket_recording};

crate::stage_params! {
    /// Parameters of stage `socket_select`.
    pub struct SocketSelectParams {
        per_socket: usize = 0 => "configurations per socket to calibrate on, chosen by D-optimality with the socket centres eliminated (0 = every configuration)",
    }
}

impl Check for SocketSelectParams {}

/// Stage kind `socket_select`.
pub struct SocketSelect;

impl StageKind for SocketSelect {
    type Params = SocketSelectParams;
    const NAME: &'static str = "socket_select";
    const SUMMARY: &'static str =
        "configurations per socket chosen by observability (D-optimality, socket centres eliminated)";
    const INPUTS: &'static [Port] = &[
        Port::one("calibration", "socket_configs"),
        Port::one("distances", "socket_distances"),
    ];
    const OUTPUTS: &'static [Port] = &[Port::one("selected", "socket_configs")];

    fn run(ctx: &StageCtx, p: &SocketSelectParams) -> Result<Outputs, StageError> {
        let n = ctx.model.n_joints();
        let ci = ctx.input("calibration")?;
        let di = ctx.input("distances")?;
        let t = SocketConfigs::decode(&ci.df, n, ci.path())?;
        if p.per_socket == 0 {
            let note = format!(
                "socket_select: every configuration ({}; per_socket = 0)",
                t.config_id.len()
            );
            return Ok(Outputs::new().table("selected", ci.df.clone()).note(note));
        }
        let distances = SocketDistances::decode(&di.df, n, di.path())?;
        let data = socket_recording(&t, &distances, ci.path())?.set;
        let chosen = select_per_socket(ctx.model, &data, p.per_socket);
        let ids: std::collections::BTreeSet<i64> =
            chosen.iter().map(|&i| data.configs[i].config_id).collect();
        let idx: Vec<usize> = (0..t.config_id.len())
            .filter(|&k| ids.contains(&t.config_id[k]))
            .collect();
        let out = config_rows(&t, &idx);
        let all: Vec<usize> = (0..data.configs.len()).collect();
        let note = format!(
            "socket_select: {} of {} configurations ({} per socket at most), D-optimality (log det) {:.2} against {:.2} for all",
            idx.len(),
            t.config_id.len(),
            p.per_socket,
            d_optimality(ctx.model, &data, &chosen),
            d_optimality(ctx.model, &data, &all)
        );
        Ok(Outputs::new().table("selected", out.encode()?).note(note))
    }
}
