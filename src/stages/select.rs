//! Stage `select`: any selection strategy on the candidate pool (see [`crate::select`]).
//! `selection_history.elapsed_s` is null unless `elapsed = true`: pipeline tables are
//! deterministic.

use super::params::{Check, ParamError};
use super::{Outputs, Port, StageCtx, StageError, StageKind};
use crate::observability::{ColumnScaling, Index, InfoPool};
use crate::select::{self, SelectError, Strategy, ga::Ga};
use crate::table::codec::{self, JointPoses};

crate::param_value_via_str!(Index, |x| x.name());
crate::param_value_via_str!(ColumnScaling, |x| x.name());
crate::param_value_via_str!(Strategy, |x| x.name());

crate::stage_params! {
    /// Parameters of stage `select` (the GA settings default to the paper's, [`Ga::paper`]).
    pub struct SelectParams, cli = SelectFlags {
        strategy: Strategy = Strategy::Ga => "ga (the paper's GA), detmax, greedy, random or hybrid (GA + exchange)",
        index: Index = Index::O2 => "O1 (D), O2 (G), O3 (E), O4 (A, paper), O5 (true A)",
        poses_per_set: usize = 20 => "set size L",
        seed: u64 = 1 => "seed of the random choices",
        scaling: ColumnScaling = ColumnScaling::None => "column scaling of the Jacobian: none (the paper) or unit",
        population: usize = Ga::paper().population => "GA population (strategy ga)",
        generations: usize = Ga::paper().generations => "GA generations (strategy ga)",
        offspring: f64 = Ga::paper().offspring_fraction => "fraction of the GA population replaced by offspring per generation",
        mutation: f64 = Ga::paper().mutation_rate => "probability that a GA offspring is mutated",
        elapsed: bool = false => "record wall time per generation in selection_history.elapsed_s (not deterministic)",
    }
}

impl SelectParams {
    pub fn ga(&self) -> Ga {
        Ga {
            population: self.population,
            generations: self.generations,
            offspring_fraction: self.offspring,
            mutation_rate: self.mutation,
            seeds: Vec::new(),
        }
    }
}

impl Check for SelectParams {
    fn check(&self) -> Result<(), ParamError> {
        if self.poses_per_set == 0 {
            return Err(ParamError::new("poses_per_set", "must be at least 1"));
        }
        // Bounds that keep memory and time finite (the paper: 200 × 200).
        for (name, v, max) in [
            ("population", self.population, 100_000),
            ("generations", self.generations, 1_000_000),
            ("poses_per_set", self.poses_per_set, 100_000),
        ] {
            if v > max {
                return Err(ParamError::new(name, format!("{v} is more than {max}")));
            }
        }
        match self.ga().validate() {
            Err(SelectError::InvalidParameter { name, message }) => Err(ParamError::new(name, message)),
            _ => Ok(()),
        }
    }
}

/// Stage kind `select`.
pub struct Select;

impl StageKind for Select {
    type Params = SelectParams;
    const NAME: &'static str = "select";
    const SUMMARY: &'static str = "choose a pose set maximising an observability index";
    const INPUTS: &'static [Port] = &[Port::one("pool", "joint_poses")];
    const OUTPUTS: &'static [Port] = &[
        Port::one("selection", "selection"),
        Port::one("selection_history", "selection_history"),
    ];

    fn run(ctx: &StageCtx, p: &SelectParams) -> Result<Outputs, StageError> {
        let input = ctx.input("pool")?;
        let JointPoses { ids, qs } = JointPoses::decode(&input.df, ctx.model.n_joints(), input.path())?;
        let pool = InfoPool::new(ctx.model, &ids, &qs, p.scaling)?;
        let t0 = std::time::Instant::now();
        let sel = p
            .strategy
            .selector(&p.ga())
            .select(&pool, p.poses_per_set, p.index, p.seed)?;
        let dt = t0.elapsed().as_secs_f64();
        let contrib = select::contributions(&pool, &sel.set, p.index);
        Ok(Outputs::new()
            .table("selection", codec::encode_selection(&sel, &ids, &contrib)?)
            .table(
                "selection_history",
                codec::encode_history(&sel.history, p.elapsed)?,
            )
            .note(format!(
                "{} selected {} of {} poses: {} ({}) = {:.6} in {dt:.3} s ({} index evaluations)",
                sel.strategy,
                sel.set.len(),
                pool.len(),
                p.index,
                p.index.paper_label(),
                sel.value,
                sel.evaluations
            )))
    }
}
