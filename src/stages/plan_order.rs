//! Stage `plan_order`: the selected poses in a short visiting order from the home pose
//! (nearest neighbour + 2-opt on move times at the cell's joint speeds, see
//! [`crate::plan::order`]), timed with the cell's dwell: the `plan` table.

use super::params::Check;
use super::plan_pool::{cell, home};
use super::{External, Outputs, Port, StageCtx, StageError, StageKind};
use crate::model::JointKind;
use crate::plan::order;
use crate::table::codec::{self, JointPoses, PlanRow, SelectedSet};

crate::stage_params! {
    /// Parameters of stage `plan_order`.
    pub struct PlanOrderParams {
        home_deg: Vec<f64> = Vec::new() => "start pose, deg (empty: the cell file's [robot] home_deg, or zero)",
    }
}

impl Check for PlanOrderParams {}

/// Stage kind `plan_order`.
pub struct PlanOrder;

impl StageKind for PlanOrder {
    type Params = PlanOrderParams;
    const NAME: &'static str = "plan_order";
    const SUMMARY: &'static str = "the selected poses in a short joint-space visiting order, timed";
    const INPUTS: &'static [Port] = &[
        Port::one("pool", "joint_poses"),
        Port::one("selection", "selection"),
    ];
    const OUTPUTS: &'static [Port] = &[Port::one("plan", "plan")];
    const EXTERNAL: &'static [External] = &[External::SessionLogs];

    fn run(ctx: &StageCtx, p: &PlanOrderParams) -> Result<Outputs, StageError> {
        let cell = cell(ctx)?;
        let (pool, sel) = (ctx.input("pool")?, ctx.input("selection")?);
        let all = JointPoses::decode(&pool.df, ctx.model.n_joints(), pool.path())?;
        let chosen = SelectedSet::decode(&sel.df, sel.path())?.pose_ids;
        let (ids, qs): (Vec<i64>, Vec<Vec<f64>>) = all
            .ids
            .iter()
            .zip(&all.qs)
            .filter(|(id, _)| chosen.contains(id))
            .map(|(id, q)| (*id, q.clone()))
            .unzip();
        let speed: Vec<f64> = ctx
            .model
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| {
                let v = cell.robot.joint_speed_deg_s.get(i);
                match j.kind {
                    JointKind::Revolute => v.to_radians(),
                    JointKind::Prismatic => v,
                }
            })
            .collect();
        let start = home(ctx.model, &cell, &p.home_deg);
        let tour = order::order(&start, &qs, &speed);
        let (mut at, mut t) = (start.clone(), 0.0);
        let mut rows = Vec::with_capacity(tour.len());
        for (k, &i) in tour.iter().enumerate() {
            let m = order::move_time(&at, &qs[i], &speed);
            t += m;
            rows.push(PlanRow {
                order: k as i64 + 1,
                pose_id: ids[i],
                q: qs[i].clone(),
                move_s: m,
                arrive_s: t,
                dwell_s: cell.robot.dwell_s,
            });
            t += cell.robot.dwell_s;
            at = qs[i].clone();
        }
        let moving: f64 = rows.iter().map(|r| r.move_s).sum();
        let note = format!(
            "plan_order: {} poses, {:.1} s of moves + {:.1} s of dwells = {:.1} s ({:.1} min)",
            rows.len(),
            moving,
            cell.robot.dwell_s * rows.len() as f64,
            t,
            t / 60.0
        );
        Ok(Outputs::new()
            .table("plan", codec::encode_plan(&rows)?)
            .note(note))
    }
}
