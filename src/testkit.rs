//! Fixtures shared by the unit tests of several modules (compiled for tests only): the
//! bundled PA-10 model, random poses of it within ±15° of the paper's home pose (the paper's
//! pool), and information pools of them for the selection and observability tests.

use crate::measurement::{Estimate, Measure, MeasurementKind};
use crate::model::Model;
use crate::observability::{ColumnScaling, InfoPool};
use crate::sim;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The bundled PA-10 model (`datasets/models/pa10.toml`).
pub(crate) fn pa10() -> Model {
    Model::from_toml_str(include_str!("../datasets/models/pa10.toml"), "pa10").unwrap()
}

/// The PA-10 with the simulator's default point masses (`link_masses_kg`) as its bodies.
pub(crate) fn pa10_with_mass() -> Model {
    let mut m = pa10();
    let masses = crate::sim::session::SessionConfig::default().link_masses_kg;
    m.mass = Some(crate::model::inertia::MassProperties::point_masses_at_frames(
        &m, &masses,
    ));
    m
}

/// `n` random PA-10 joint vectors within ±15° of the paper's home pose (seeded).
pub(crate) fn pa10_poses(n: usize, seed: u64) -> Vec<Vec<f64>> {
    let model = pa10();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let home = sim::paper_home_pose();
    (0..n)
        .map(|_| sim::random_joints_near(&mut rng, &model, &home, 15f64.to_radians()))
        .collect()
}

/// A 6D (paper K) pool of [`pa10_poses`], pose ids 1000, 1001, …, columns unscaled.
pub(crate) fn pool(n: usize, seed: u64) -> InfoPool {
    let ids: Vec<i64> = (0..n as i64).map(|i| 1000 + i).collect();
    InfoPool::new(&pa10(), &ids, &pa10_poses(n, seed), ColumnScaling::None).unwrap()
}

/// A pool of `kind` on [`pa10_poses`] (ids 0, 1, …): an SMR 60 mm off the flange axis for
/// `point`, three markers (every fourth sighting missing) for `markers`.
pub(crate) fn kind_pool(kind: MeasurementKind, n: usize, seed: u64, scaling: ColumnScaling) -> InfoPool {
    let model = pa10();
    let qs = pa10_poses(n, seed);
    let ids: Vec<i64> = (0..n as i64).collect();
    let k = if kind.estimates_offsets() { 3 } else { 1 };
    let mut est = Estimate::of(&model);
    est.model.frames[7] =
        est.model.frames[7] * crate::lie::Se3::from_translation(Vector3::new(0.06, 0.0, 0.0));
    if kind.estimates_offsets() {
        est.offsets = vec![
            Vector3::new(0.05, 0.0, 0.0),
            Vector3::new(0.0, 0.05, 0.0),
            Vector3::new(0.0, 0.0, 0.05),
        ];
    }
    let seen: Vec<Vec<Option<Vector3<f64>>>> = (0..n)
        .map(|p| {
            (0..k)
                .map(|j| (!kind.estimates_offsets() || (p + j) % 4 != 0).then(Vector3::zeros))
                .collect()
        })
        .collect();
    InfoPool::for_kind(&est, &Measure::new(kind, k), &ids, &qs, Some(&seen), scaling).unwrap()
}
