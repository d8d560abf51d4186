//! Stage `socket_verify`: consistency and distortion ([`crate::measurement::sockets`]) of
//! the nominal and the calibrated model, fixture position by fixture position, on the
//! configurations the calibration saw and on the held-out positions it never saw.

use super::params::Check;
use super::{Outputs, Port, StageCtx, StageError, StageKind};
use crate::measurement::sockets::experiment::with_unseen_mounts;
use crate::measurement::sockets::{SocketSet, SocketState, consistency, distortion, pooled_consistency};
use crate::table::codec::columns::{
    JointCompliance, SocketConfigs, SocketDistances, SocketMounts, SocketVerification,
};
use crate::table::codec::compliance::with_joint_compliance;
use crate::table::codec::{self, Table, sockets::socket_recording};
use nalgebra::Vector3;

crate::stage_params! {
    /// Parameters of stage `socket_verify` (none).
    pub struct SocketVerifyParams {}
}

impl Check for SocketVerifyParams {}

/// Stage kind `socket_verify`.
pub struct SocketVerify;

/// One line of the summary: the pooled consistency of a set under both models and the
/// largest |distortion|.
#[derive(Clone, Debug, PartialEq)]
pub struct SetSummary {
    pub set: &'static str,
    pub n: usize,
    pub nominal_m: f64,
    pub calibrated_m: f64,
    pub nominal_distortion_m: f64,
    pub calibrated_distortion_m: f64,
}

/// Appends the rows of `st` on `data` (one model, one set) to `t`.
fn push_rows(t: &mut SocketVerification, model: &str, set: &str, st: &SocketState, data: &SocketSet) {
    for f in data.used_fixtures() {
        let one = data.with_fixtures(|x| x == f);
        let spreads = consistency(st, &one);
        let mut push = |item: String, metric: &str, n: usize, v: f64| {
            t.model.push(model.into());
            t.set.push(set.into());
            t.fixture.push(data.fixtures[f].clone());
            t.item.push(item);
            t.metric.push(metric.into());
            t.n.push(n as i64);
            t.value_m.push(v);
        };
        for s in &spreads {
            push(
                data.sockets[s.socket].name.clone(),
                "consistency_rms",
                s.n,
                s.rms_m,
            );
        }
        push(
            "all".into(),
            "consistency_rms",
            spreads.iter().map(|s| s.n).sum(),
            pooled_consistency(&spreads),
        );
        let counts = one.counts();
        for (d, e) in distortion(st, &one) {
            let item = format!("{}-{}", data.sockets[d.a].name, data.sockets[d.b].name);
            push(item, "distortion", counts[d.a] + counts[d.b], e);
        }
    }
}

fn max_abs(v: impl Iterator<Item = f64>) -> f64 {
    v.map(f64::abs).fold(f64::NAN, f64::max)
}

impl StageKind for SocketVerify {
    type Params = SocketVerifyParams;
    const NAME: &'static str = "socket_verify";
    const SUMMARY: &'static str =
        "consistency and distortion of the nominal and calibrated models per fixture position";
    const INPUTS: &'static [Port] = &[
        Port::one("calibrated_frames", "calibrated_frames"),
        Port::one("mounts", "socket_mounts"),
        Port::one("compliance", "joint_compliance"),
        Port::one("calibration", "socket_configs"),
        Port::one("verification", "socket_configs"),
        Port::one("distances", "socket_distances"),
    ];
    const OUTPUTS: &'static [Port] = &[Port::one("socket_verification", "socket_verification")];

    fn run(ctx: &StageCtx, _p: &SocketVerifyParams) -> Result<Outputs, StageError> {
        let model = ctx.model;
        let n = model.n_joints();
        let fr = ctx.input("calibrated_frames")?;
        let calibrated = codec::decode_calibrated_frames(model, &fr.df, fr.path())?;
        let ci = ctx.input("compliance")?;
        let comp = JointCompliance::decode(&ci.df, n, ci.path())?;
        let calibrated = with_joint_compliance(calibrated, &comp, ci.path())?;
        let mi = ctx.input("mounts")?;
        let mounts = SocketMounts::decode(&mi.df, n, mi.path())?;
        let di = ctx.input("distances")?;
        let distances = SocketDistances::decode(&di.df, n, di.path())?;
        let mut t = SocketVerification {
            model: Vec::new(),
            set: Vec::new(),
            fixture: Vec::new(),
            item: Vec::new(),
            metric: Vec::new(),
            n: Vec::new(),
            value_m: Vec::new(),
        };
        let mut summary = Vec::new();
        let mut unseen_mounts = Vec::new();
        for (role, set) in [("calibration", "calibration"), ("verification", "held_out")] {
            let input = ctx.input(role)?;
            let configs = SocketConfigs::decode(&input.df, n, input.path())?;
            if configs.config_id.is_empty() {
                continue;
            }
            let data = socket_recording(&configs, &distances, input.path())?.set;
            let nominal = SocketState::start(model, &data);
            let mut cal = SocketState::start(&calibrated, &data);
            let mut seen = Vec::new();
            for (m, name) in data.mounts.iter().enumerate() {
                match mounts.mount.iter().position(|x| x == name) {
                    Some(k) => {
                        cal.mounts[m] = Vector3::new(mounts.dx_m[k], mounts.dy_m[k], mounts.dz_m[k]);
                        seen.push(m);
                    }
                    None if data.used_mounts().contains(&m) => unseen_mounts.push(name.clone()),
                    None => {}
                }
            }
            let cal = with_unseen_mounts(&cal, &data, &seen);
            push_rows(&mut t, "nominal", set, &nominal, &data);
            push_rows(&mut t, "calibrated", set, &cal, &data);
            summary.push(SetSummary {
                set,
                n: data.configs.len(),
                nominal_m: pooled_consistency(&consistency(&nominal, &data)),
                calibrated_m: pooled_consistency(&consistency(&cal, &data)),
                nominal_distortion_m: max_abs(distortion(&nominal, &data).into_iter().map(|x| x.1)),
                calibrated_distortion_m: max_abs(distortion(&cal, &data).into_iter().map(|x| x.1)),
            });
        }
        let mut out = Outputs::new().table("socket_verification", t.encode()?);
        for s in &summary {
            out = out.note(format!(
                "socket_verify {}: {} configurations, consistency (RMS) nominal {:.3} mm → calibrated {:.3} mm; largest |distortion| {:.3} → {:.3} mm",
                s.set,
                s.n,
                s.nominal_m * 1e3,
                s.calibrated_m * 1e3,
                s.nominal_distortion_m * 1e3,
                s.calibrated_distortion_m * 1e3
            ));
        }
        if !unseen_mounts.is_empty() {
            out = out.note(format!(
                "socket_verify: mount(s) {} not seen in calibration: their ball offset was fitted on the held-out configurations (3 numbers each; the geometry held)",
                unseen_mounts.join(", ")
            ));
        }
        Ok(out)
    }
}
