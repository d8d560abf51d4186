//! Planning the next calibration session (the paper's future work: constrain the end
//! effector in task space, the tracker's measurable volume, instead of a joint box).
//!
//! - [`cell`]: the cell file — tracker pose and range, target, floor, keep-out boxes, speeds.
//! - [`constraints`]: is a joint vector measurable and collision free (and if not, why)?
//! - [`sample_pool`] (here): a seeded candidate pool, every sample with its reason.
//! - [`order`]: a short joint-space path through the chosen poses.
//! - [`uncertainty`]: expected parameter standard deviations and workspace position σ.
//!
//! Selection itself is the selectors' ([`crate::select`]) on the accepted pool.

pub mod capsule;
pub mod cell;
pub mod constraints;
pub mod order;
pub mod uncertainty;

use crate::model::Model;
use cell::Cell;
use constraints::{Reason, Sight};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::collections::BTreeMap;

/// Errors of planning.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error(transparent)]
    Cell(#[from] cell::CellError),
    #[error(
        "no candidate passed the constraints in {samples} samples ({counts}): {worst} rejected the most ({share:.0} %); widen it in the cell file or move the tracker"
    )]
    EmptyPool {
        samples: usize,
        counts: String,
        worst: &'static str,
        share: f64,
    },
    #[error("{0}")]
    Spec(String),
}

/// How candidates are drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum Sampling {
    /// Uniform within the model's limits and the cell's joint boxes (task-space pool).
    Limits,
    /// Within ±range (rad) of a home pose (the paper's joint-space pool), still checked
    /// against the cell.
    AroundHome { home: Vec<f64>, range_rad: f64 },
}

/// A candidate pool request.
#[derive(Clone, Debug, PartialEq)]
pub struct PoolSpec {
    /// Accepted candidates wanted.
    pub accepted: usize,
    /// Give up after this many samples.
    pub max_samples: usize,
    pub seed: u64,
    pub sampling: Sampling,
}

/// Every sample drawn, in order, with its verdict.
#[derive(Clone, Debug)]
pub struct Pool {
    pub samples: Vec<(Vec<f64>, Sight)>,
    /// Rejections by reason (every reason present, zero included).
    pub rejected: BTreeMap<Reason, usize>,
}

impl Pool {
    pub fn accepted(&self) -> impl Iterator<Item = (usize, &Vec<f64>, &Sight)> {
        self.samples
            .iter()
            .enumerate()
            .filter(|(_, s)| s.1.reason == Reason::Ok)
            .map(|(k, s)| (k, &s.0, &s.1))
    }

    /// `floor 12, keep_out 0, …`.
    pub fn rejected_text(&self) -> String {
        self.rejected
            .iter()
            .map(|(r, n)| format!("{} {n}", r.name()))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

const CHUNK: usize = 1024;

fn draw(model: &Model, cell: &Cell, sampling: &Sampling, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let boxes = cell.robot.joint_box.as_ref();
    model
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let (mut lo, mut hi) = match sampling {
                Sampling::Limits => (j.lower, j.upper),
                Sampling::AroundHome { home, range_rad } => (home[i] - range_rad, home[i] + range_rad),
            };
            if let Some(b) = boxes {
                let to_si = |x: f64| match j.kind {
                    crate::model::JointKind::Revolute => x.to_radians(),
                    crate::model::JointKind::Prismatic => x,
                };
                lo = lo.max(to_si(b[i][0]));
                hi = hi.min(to_si(b[i][1]));
            }
            // A continuous joint covers one turn.
            let pi = std::f64::consts::PI;
            let (lo, hi) = (lo.max(j.lower).max(-pi), hi.min(j.upper).min(pi));
            if hi > lo { rng.random_range(lo..=hi) } else { lo }
        })
        .collect()
}

/// Draws candidates until `spec.accepted` pass the cell's constraints (or `max_samples` were
/// drawn). Chunk c draws from ChaCha8(seed, stream c) and is checked in parallel, so the
/// pool is the same whatever the number of threads.
pub fn sample_pool(model: &Model, cell: &Cell, spec: &PoolSpec) -> Result<Pool, PlanError> {
    if let Sampling::AroundHome { home, .. } = &spec.sampling
        && home.len() != model.n_joints()
    {
        return Err(PlanError::Spec(format!(
            "the home pose has {} joints, the model {}",
            home.len(),
            model.n_joints()
        )));
    }
    let mut samples: Vec<(Vec<f64>, Sight)> = Vec::new();
    let mut accepted = 0;
    let mut chunk = 0u64;
    while accepted < spec.accepted && samples.len() < spec.max_samples {
        let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
        rng.set_stream(chunk);
        let n = CHUNK.min(spec.max_samples - samples.len());
        let qs: Vec<Vec<f64>> = (0..n)
            .map(|_| draw(model, cell, &spec.sampling, &mut rng))
            .collect();
        let sights: Vec<Sight> = qs
            .par_iter()
            .map(|q| constraints::check(model, cell, q))
            .collect();
        for (q, s) in qs.into_iter().zip(sights) {
            if accepted == spec.accepted {
                break;
            }
            if s.reason == Reason::Ok {
                accepted += 1;
            }
            samples.push((q, s));
        }
        chunk += 1;
    }
    let mut rejected: BTreeMap<Reason, usize> = Reason::REJECTIONS.iter().map(|r| (*r, 0)).collect();
    for (_, s) in &samples {
        if s.reason != Reason::Ok {
            *rejected.entry(s.reason).or_default() += 1;
        }
    }
    let pool = Pool { samples, rejected };
    if accepted == 0 {
        let (worst, n) = pool
            .rejected
            .iter()
            .max_by_key(|(r, n)| (**n, std::cmp::Reverse(**r)))
            .map(|(r, n)| (r.name(), *n))
            .unwrap_or(("nothing", 0));
        return Err(PlanError::EmptyPool {
            samples: pool.samples.len(),
            counts: pool.rejected_text(),
            worst,
            share: 100.0 * n as f64 / pool.samples.len().max(1) as f64,
        });
    }
    Ok(pool)
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn cell_text() -> &'static str {
        r#"
[tracker]
position_m = [2.6, 0.3, 0.4]
rpy_deg = [0, 0, 180]
distance_m = [1.0, 6.0]
elevation_deg = [-45, 60]

[target]
kind = "tmac"
cone_deg = 60

[robot]
floor_z_m = -0.3
default_capsule_radius_m = 0.06

[[keep_out]]
name = "table"
min_m = [0.5, -0.4, -0.3]
max_m = [0.9, 0.4, 0.0]
"#
    }

    fn cell(model: &Model, text: &str) -> Result<Cell, cell::CellError> {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let k = N.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        let p = std::env::temp_dir().join(format!("poecal-cell-{}-{k}.toml", std::process::id()));
        std::fs::write(&p, text).unwrap();
        Cell::load(&p, model)
    }

    #[test]
    fn pools_are_seeded_reasoned_and_thread_independent() {
        let model = crate::testkit::pa10();
        let c = cell(&model, cell_text()).unwrap();
        let spec = PoolSpec {
            accepted: 300,
            max_samples: 50_000,
            seed: 4,
            sampling: Sampling::Limits,
        };
        let a = sample_pool(&model, &c, &spec).unwrap();
        assert_eq!(a.accepted().count(), 300);
        assert!(a.rejected.values().sum::<usize>() + 300 == a.samples.len());
        assert!(
            a.rejected[&Reason::Incidence] > 0 && a.rejected[&Reason::KeepOut] > 0,
            "{}",
            a.rejected_text()
        );
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let b = one.install(|| sample_pool(&model, &c, &spec).unwrap());
        assert_eq!(a.samples.len(), b.samples.len());
        assert!(
            a.samples
                .iter()
                .zip(&b.samples)
                .all(|(x, y)| x.0 == y.0 && x.1 == y.1)
        );
        // Every accepted candidate satisfies what its reason says.
        for (_, _, s) in a.accepted() {
            assert!(s.distance_m >= 1.0 && s.distance_m <= 6.0 && s.incidence_rad <= 60f64.to_radians());
        }
    }

    #[test]
    fn bad_cells_are_clear_errors() {
        let model = crate::testkit::pa10();
        let inside = cell_text().replace("position_m = [2.6, 0.3, 0.4]", "position_m = [0.0, 0.0, 0.5]");
        let e = cell(&model, &inside).unwrap_err().to_string();
        assert!(e.contains("inside the robot"), "{e}");
        let unknown = cell_text().replace("cone_deg = 60", "cone_deg = 60\nconus = 3");
        assert!(
            cell(&model, &unknown)
                .unwrap_err()
                .to_string()
                .contains("unknown field `conus`")
        );
        let far = cell_text().replace("distance_m = [1.0, 6.0]", "distance_m = [20.0, 30.0]");
        let c = cell(&model, &far).unwrap();
        let spec = PoolSpec {
            accepted: 10,
            max_samples: 2000,
            seed: 1,
            sampling: Sampling::Limits,
        };
        let e = sample_pool(&model, &c, &spec).unwrap_err().to_string();
        assert!(
            e.contains("no candidate passed") && e.contains("distance rejected the most"),
            "{e}"
        );
    }
}
