//! Stage `select`: any selection strategy on the candidate pool (see [`crate::select`]),
//! the observability indices taken on the measurement kind's Jacobian (r-row blocks: 6 for
//! the 6D kinds, 3 per point).
//! `selection_history.elapsed_s` is null unless `elapsed = true`: pipeline tables are
//! deterministic.

use super::Input;
use super::measured::{Holds, check_markers, decode_for, holds, registration_note, start};
use super::params::{Check, ParamError};
use super::{Outputs, Port, StageCtx, StageError, StageKind};
use crate::measurement::{Data, Estimate, Measure, MeasurementKind, kinds};
use crate::observability::{ColumnScaling, Index, InfoPool};
use crate::select::{self, SelectError, Strategy, ga::Ga};
use crate::table::codec::{self, JointPoses};
use nalgebra::Vector3;

crate::param_value_via_str!(Index, |x| x.name());
crate::param_value_via_str!(ColumnScaling, |x| x.name());
crate::param_value_via_str!(Strategy, |x| x.name());

crate::stage_params! {
    /// Parameters of stage `select` (strategy `exchange` by default; the GA settings default to
    /// the paper's, [`Ga::paper`]).
    pub struct SelectParams {
        measurement: MeasurementKind = kinds::POSE => "the measurement kind whose Jacobian the indices are of: pose, pose_twist (the paper's K), point or markers",
        register: bool = true => "register the measurement frame in closed form first, when the pool has measurements (the Jacobian is then taken at the registered tool point / marker offsets)",
        weight_position: f64 = 1.0 => "row weight of the position rows (1/m)",
        weight_orientation: f64 = 1.0 => "row weight of the orientation rows (1/rad)",
        strategy: Strategy = Strategy::Exchange => "exchange (greedy starts + exchange: the best of GA, DETMAX and hybrid on every index in about the GA's time; the default), ga (the paper's GA), detmax, greedy, random or hybrid (GA + exchange)",
        index: Index = Index::O2 => "O1 (D), O2 (G), O3 (E), O4 (A, paper), O5 (true A)",
        poses_per_set: usize = 20 => "set size L",
        seed: u64 = 1 => "seed of the random choices",
        scaling: ColumnScaling = ColumnScaling::None => "column scaling of the Jacobian: none (the paper) or unit",
        population: usize = Ga::paper().population => "GA population (strategy ga)",
        generations: usize = Ga::paper().generations => "GA generations (strategy ga)",
        offspring: f64 = Ga::paper().offspring_fraction => "fraction of the GA population replaced by offspring per generation",
        mutation: f64 = Ga::paper().mutation_rate => "probability that a GA offspring is mutated",
        elapsed: bool = false => "record wall time per generation in selection_history.elapsed_s (not deterministic)",
        compliance: bool = true => "when the model has inertias (or the pool carries measured joint torques, tau_i), include the joints' compliances under gravity in the Jacobian (as calibrate cross-validates them), so the set excites the gravity torques",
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
        super::params::positive(&[
            ("weight_position", self.weight_position),
            ("weight_orientation", self.weight_orientation),
        ])?;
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

/// The candidate pool of the kind: Jacobian blocks at the nominal model, or at the
/// registered start when the table has measurements and `register` is on.
fn pool_of(
    ctx: &StageCtx,
    input: &Input,
    p: &SelectParams,
) -> Result<(Vec<i64>, InfoPool, Option<String>), StageError> {
    let n = ctx.model.n_joints();
    // Whether the pool holds measurements (not just joint vectors) is its schema's to say.
    if holds(input)? == Holds::Joints {
        if p.measurement.estimates_offsets() {
            let unrecorded = if input.recorded {
                String::new()
            } else {
                format!(
                    " (the file records no table schema — a CSV, or another tool's Parquet — so it was read as the port's {}; give a measured_points table written by poecal, or name its schema: `poecal select --schema measured_points`)",
                    input.schema
                )
            };
            return Err(StageError::Data {
                table: input.name.clone(),
                message: format!(
                    "measurement = {} needs a measured_points table (which markers each pose saw); this {} table has joint values only{unrecorded}",
                    p.measurement, input.schema
                ),
            });
        }
        let JointPoses { ids, qs } = JointPoses::decode(&input.df, n, input.path())?;
        let meas = Measure::new(p.measurement, 1)
            .weighted(p.weight_position, p.weight_orientation)
            .with_compliance(p.compliance && ctx.model.mass.is_some());
        let pool = InfoPool::for_kind(&Estimate::of(ctx.model), &meas, &ids, &qs, None, p.scaling)?;
        return Ok((ids, pool, None));
    }
    let (data, frame) = decode_for(p.measurement, input, n)?;
    if let Data::Points(set) = &data {
        check_markers(set, input, false)?;
    }
    let meas = Measure::new(p.measurement, data.n_markers())
        .weighted(p.weight_position, p.weight_orientation)
        .with_compliance(p.compliance && (ctx.model.mass.is_some() || data.has_torques()));
    let (est, data, reg) = start(ctx, input, data, frame, &meas, p.register)?;
    let ids: Vec<i64> = (0..data.len()).map(|i| data.pose_id(i)).collect();
    let seen: Option<Vec<Vec<Option<Vector3<f64>>>>> = match &data {
        Data::Points(s) => Some(s.poses.iter().map(|x| x.points.clone()).collect()),
        Data::Poses(_) => None,
    };
    // Measured joint torques (the table's tau_{i}) load the joints instead of τ_g.
    let taus: Option<Vec<Vec<f64>>> = data.has_torques().then(|| {
        (0..data.len())
            .filter_map(|i| data.tau(i).map(<[f64]>::to_vec))
            .collect()
    });
    let pool = InfoPool::for_kind_loaded(
        &est,
        &meas,
        &ids,
        &data.qs(),
        seen.as_deref(),
        taus.as_deref(),
        p.scaling,
    )?;
    Ok((ids, pool, reg.map(|r| registration_note("select", &r))))
}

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
        let (ids, pool, note) = pool_of(ctx, input, p)?;
        let t0 = std::time::Instant::now();
        let mut out = Outputs::new();
        // A pool no larger than the set: every pose is calibrated on (min(L, pool)).
        let sel = if pool.len() <= p.poses_per_set {
            select::check_request(&pool, pool.len())?;
            out = out.note(format!(
                "select: the pool has {} poses, no more than the {} poses per set asked: all of them are used (nothing to choose)",
                pool.len(),
                p.poses_per_set
            ));
            select::whole_pool(&pool, p.index)
        } else {
            p.strategy
                .selector(&p.ga())
                .select(&pool, p.poses_per_set, p.index, p.seed)?
        };
        let dt = t0.elapsed().as_secs_f64();
        let contrib = select::contributions(&pool, &sel.set, p.index);
        if let Some(n) = note {
            out = out.note(n);
        }
        Ok(out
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
