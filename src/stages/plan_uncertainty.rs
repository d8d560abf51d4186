//! Stage `plan_uncertainty`: what the planned set is expected to give with the cell's sensor
//! noise — every parameter's standard deviation and the tool's predicted position σ at test
//! poses over the accepted workspace (see [`crate::plan::uncertainty`]). A 6D target (T-Mac)
//! measures poses, an SMR or marker points.

use super::params::{Check, ParamError};
use super::plan_pool::cell;
use super::{External, Outputs, Port, StageCtx, StageError, StageKind};
use crate::identification::COMPONENT_NAMES;
use crate::plan::uncertainty;
use crate::table::codec::{self, GridRow, JointPoses, SelectedSet};

crate::stage_params! {
    /// Parameters of stage `plan_uncertainty`.
    pub struct PlanUncertaintyParams {
        grid: usize = 300 => "test poses (every k-th accepted candidate)",
    }
}

impl Check for PlanUncertaintyParams {
    fn check(&self) -> Result<(), ParamError> {
        if self.grid == 0 {
            return Err(ParamError::new("grid", "must be at least 1"));
        }
        Ok(())
    }
}

/// Stage kind `plan_uncertainty`.
pub struct PlanUncertainty;

impl StageKind for PlanUncertainty {
    type Params = PlanUncertaintyParams;
    const NAME: &'static str = "plan_uncertainty";
    const SUMMARY: &'static str =
        "expected parameter std and workspace position uncertainty of the planned set";
    const INPUTS: &'static [Port] = &[
        Port::one("pool", "joint_poses"),
        Port::one("selection", "selection"),
    ];
    const OUTPUTS: &'static [Port] = &[
        Port::one("parameters", "plan_parameters"),
        Port::one("grid", "plan_grid"),
    ];
    const EXTERNAL: &'static [External] = &[External::SessionLogs];

    fn run(ctx: &StageCtx, p: &PlanUncertaintyParams) -> Result<Outputs, StageError> {
        let cell = cell(ctx)?;
        let (pool, sel) = (ctx.input("pool")?, ctx.input("selection")?);
        let all = JointPoses::decode(&pool.df, ctx.model.n_joints(), pool.path())?;
        let chosen = SelectedSet::decode(&sel.df, sel.path())?.pose_ids;
        let qs: Vec<Vec<f64>> = all
            .ids
            .iter()
            .zip(&all.qs)
            .filter(|(id, _)| chosen.contains(id))
            .map(|(_, q)| q.clone())
            .collect();
        let kind = cell.target.kind.planned_kind();
        let (sp, sr) = (cell.tracker.noise_pos_m, cell.tracker.noise_rot_deg.to_radians());
        let (cov, rank) = uncertainty::covariance(ctx.model, &qs, kind, sp, sr);
        let params = uncertainty::parameters(ctx.model, kind);
        let prows: Vec<(String, i64, String, f64)> = params
            .columns
            .iter()
            .enumerate()
            .map(|(k, &(f, c))| {
                (
                    params.column_name(ctx.model, k),
                    f as i64 + 1,
                    COMPONENT_NAMES[c].to_string(),
                    cov[(k, k)].max(0.0).sqrt(),
                )
            })
            .collect();
        let step = (all.ids.len() / p.grid).max(1);
        let test: Vec<usize> = (0..all.ids.len()).step_by(step).take(p.grid).collect();
        let test_qs: Vec<Vec<f64>> = test.iter().map(|&k| all.qs[k].clone()).collect();
        let sigma = uncertainty::position_sigma(ctx.model, &cov, &test_qs, kind);
        let grid: Vec<GridRow> = test
            .iter()
            .zip(&sigma)
            .map(|(&k, s)| {
                let t = ctx.model.fk_unchecked(&all.qs[k]).end.trans;
                GridRow {
                    pose_id: all.ids[k],
                    pos_m: [t.x, t.y, t.z],
                    sigma_pos_m: *s,
                    selected: chosen.contains(&all.ids[k]),
                }
            })
            .collect();
        let mut sorted = sigma.clone();
        sorted.sort_by(f64::total_cmp);
        let note = format!(
            "plan_uncertainty: {} poses identify {rank} of {} parameters; predicted position 1σ over {} test poses: median {:.1} µm, max {:.1} µm",
            qs.len(),
            params.len(),
            sorted.len(),
            sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN) * 1e6,
            sorted.last().copied().unwrap_or(f64::NAN) * 1e6
        );
        Ok(Outputs::new()
            .table("parameters", codec::encode_plan_parameters(&prows)?)
            .table("grid", codec::encode_grid(&grid)?)
            .note(note))
    }
}
