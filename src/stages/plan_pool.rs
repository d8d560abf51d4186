//! Stage `plan_pool`: candidate joint vectors for a session not yet recorded, drawn within
//! the model's limits (task-space pool: the cell decides what is measurable) or within ±range
//! of a home pose (the paper's joint-space pool), each checked against the session's cell
//! (see [`crate::plan::constraints`]). Writes every sample with its reason, and the accepted
//! ones as the pool to select from.

use super::params::{Check, ParamError};
use super::{External, Outputs, Port, StageCtx, StageError, StageKind};
use crate::plan::{self, PoolSpec, Sampling};
use crate::table::codec::{self, JointPoses};

crate::stage_params! {
    /// Parameters of stage `plan_pool`.
    pub struct PlanPoolParams {
        candidates: usize = 5000 => "accepted candidates wanted",
        max_samples: usize = 500_000 => "give up after this many samples",
        seed: u64 = 1 => "seed of the samples",
        mode: String = "task".into() => "task (within the joint limits; the cell decides) or joint_box (within range_deg of home_deg, the paper)",
        home_deg: Vec<f64> = Vec::new() => "home pose of joint_box mode, deg (empty: the cell file's [robot] home_deg, or zero)",
        range_deg: f64 = 15.0 => "half-width of joint_box mode, deg",
    }
}

impl Check for PlanPoolParams {
    fn check(&self) -> Result<(), ParamError> {
        if self.mode != "task" && self.mode != "joint_box" {
            return Err(ParamError::new(
                "mode",
                format!("'{}': use task or joint_box", self.mode),
            ));
        }
        if self.candidates == 0 || self.max_samples < self.candidates {
            return Err(ParamError::new(
                "max_samples",
                "must be at least candidates (> 0)",
            ));
        }
        if !(self.range_deg > 0.0) {
            return Err(ParamError::new("range_deg", "must be positive"));
        }
        Ok(())
    }
}

/// The home pose of a planning session (rad): the parameter, else the cell file's
/// `[robot] home_deg`, else zero.
pub fn home(model: &crate::model::Model, cell: &plan::cell::Cell, home_deg: &[f64]) -> Vec<f64> {
    let deg = match (home_deg, &cell.robot.home_deg) {
        ([], Some(cell_home)) => cell_home.as_slice(),
        ([], None) => return vec![0.0; model.n_joints()],
        (param, _) => param,
    };
    deg.iter().map(|d| d.to_radians()).collect()
}

/// The session's cell.
pub(crate) fn cell(ctx: &StageCtx) -> Result<plan::cell::Cell, StageError> {
    let s = ctx.session()?;
    let name = s.file.cell.as_deref().ok_or_else(|| StageError::Data {
        table: "session.toml".into(),
        message: "the planning stages need a cell: add cell = \"cell.toml\" to the session file".into(),
    })?;
    Ok(plan::cell::Cell::load(&s.dir.join(name), ctx.model).map_err(plan::PlanError::from)?)
}

/// Stage kind `plan_pool`.
pub struct PlanPool;

impl StageKind for PlanPool {
    type Params = PlanPoolParams;
    const NAME: &'static str = "plan_pool";
    const SUMMARY: &'static str =
        "candidate poses checked against the cell (measurable, collision free), with reasons";
    const INPUTS: &'static [Port] = &[];
    const OUTPUTS: &'static [Port] = &[
        Port::one("candidates", "plan_candidates"),
        Port::one("pool", "joint_poses"),
    ];
    const EXTERNAL: &'static [External] = &[External::SessionLogs];

    fn run(ctx: &StageCtx, p: &PlanPoolParams) -> Result<Outputs, StageError> {
        let cell = cell(ctx)?;
        let sampling = match p.mode.as_str() {
            "joint_box" => Sampling::AroundHome {
                home: home(ctx.model, &cell, &p.home_deg),
                range_rad: p.range_deg.to_radians(),
            },
            _ => Sampling::Limits,
        };
        let spec = PoolSpec {
            accepted: p.candidates,
            max_samples: p.max_samples,
            seed: p.seed,
            sampling,
        };
        let pool = plan::sample_pool(ctx.model, &cell, &spec)?;
        let (ids, qs): (Vec<i64>, Vec<Vec<f64>>) =
            pool.accepted().map(|(k, q, _)| (k as i64, q.clone())).unzip();
        let note = format!(
            "plan_pool: {} of {} samples accepted ({} mode); rejected: {}",
            ids.len(),
            pool.samples.len(),
            p.mode,
            pool.rejected_text()
        );
        Ok(Outputs::new()
            .table(
                "candidates",
                codec::encode_candidates(&pool.samples, ctx.model.n_joints())?,
            )
            .table("pool", JointPoses { ids, qs }.encode()?)
            .note(note))
    }
}
