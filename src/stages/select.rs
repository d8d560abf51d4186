//! Stage `select`: any selection strategy on the candidate pool (see [`crate::select`]).
//! `selection_history.elapsed_s` is left null here: pipeline tables are deterministic.

use super::{Kind, Params, StageCtx, StageError, Tables};
use crate::observability::{ColumnScaling, Index, InfoPool};
use crate::select::{self, Selector, ga::Ga};
use crate::table;
use polars::prelude::*;

pub fn kind() -> Kind {
    Kind {
        name: "select",
        summary: "choose a pose set maximising an observability index",
        params: &[
            ("strategy", "ga", "ga, detmax, greedy, random or hybrid"),
            (
                "index",
                "O2",
                "O1 (D), O2 (G), O3 (E), O4 (A, paper), O5 (true A)",
            ),
            ("poses_per_set", "20", "set size L"),
            ("seed", "1", "seed"),
            ("scaling", "none", "column scaling: none or unit"),
            ("population", "200", "GA population"),
            ("generations", "200", "GA generations"),
            ("offspring", "0.7", "GA offspring fraction"),
            ("mutation", "0.15", "GA mutation rate"),
        ],
        uses: &["pool"],
        writes: &["selection", "selection_history"],
        run,
    }
}

fn run(ctx: &StageCtx, inputs: &Tables, p: &Params) -> Result<Tables, StageError> {
    let m = super::measurements(ctx, ctx.input(inputs, 0)?, &ctx.uses[0])?;
    let ids: Vec<i64> = m.iter().map(|x| x.pose_id).collect();
    let qs: Vec<Vec<f64>> = m.iter().map(|x| x.q.clone()).collect();
    let index: Index = p.str("index", "O2")?.parse()?;
    let scaling: ColumnScaling = p.str("scaling", "none")?.parse()?;
    let strategy = p.str("strategy", "ga")?;
    let selector: Box<dyn Selector> = if strategy.eq_ignore_ascii_case("ga") {
        Box::new(Ga {
            population: p.usize("population", 200)?,
            generations: p.usize("generations", 200)?,
            offspring_fraction: p.f64("offspring", 0.7)?,
            mutation_rate: p.f64("mutation", 0.15)?,
            seeds: Vec::new(),
        })
    } else {
        select::strategy_by_name(&strategy)?
    };
    let pool = InfoPool::new(ctx.model, &ids, &qs, scaling)?;
    let l = p.usize("poses_per_set", 20)?;
    let sel = selector.select(&pool, l, index, p.u64("seed", 1)?)?;
    tracing::info!(
        "select: {} {} = {:.6} from {} poses",
        sel.strategy,
        index,
        sel.value,
        pool.len()
    );
    let contrib = select::contributions(&pool, &sel.set, index);
    let mut history = table::history_frame(&sel.history)?;
    let nulls = Float64Chunked::full_null("elapsed_s".into(), history.height());
    history
        .with_column(Column::from(nulls.into_series()))
        .map_err(|e| StageError::Other(e.to_string()))?;
    ctx.outputs(vec![table::selection_frame(&sel, &ids, &contrib)?, history])
}
