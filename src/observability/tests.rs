//! Tests of the pool and the indices: against direct SVDs of the stack (every kind), the
//! paper's pool, rank-deficient sets, eigenvalues, index names, and a pool from measured
//! torques against the inertias'.

use super::*;
use crate::measurement::kinds;
use crate::sim;
use crate::testkit::{kind_pool, pa10, pa10_poses};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub(crate) fn pool(n: usize, seed: u64, scaling: ColumnScaling) -> InfoPool {
    let ids: Vec<i64> = (0..n as i64).collect();
    InfoPool::new(&pa10(), &ids, &pa10_poses(n, seed), scaling).unwrap()
}

/// A pool of `kind` at an estimate of the PA-10: `point` 60 mm off the flange axis,
/// `markers` three markers, each unseen in about a quarter of the poses.
#[test]
fn indices_match_direct_svd_of_the_stack_for_every_kind() {
    for kind in kinds::BUILTIN {
        for scaling in [ColumnScaling::None, ColumnScaling::Unit] {
            let p = kind_pool(kind, 150, 3, scaling);
            assert_eq!(
                p.rows,
                if kind.is_6d() {
                    6
                } else if kind == kinds::POINT {
                    3
                } else {
                    9
                }
            );
            let mut rng = ChaCha8Rng::seed_from_u64(4);
            let mut ws = Workspace::new(p.m);
            for l in [12usize, 20, 50] {
                let set: Vec<usize> = rand::seq::index::sample(&mut rng, p.len(), l).into_vec();
                let sv = p.stacked(&set).singular_values();
                // The stack has zero rows for unseen markers; its m singular values are the same.
                for idx in Index::ALL {
                    let direct = idx.from_singular_values(sv.as_slice(), l);
                    let fast = p.index_of(&set, idx, &mut ws);
                    assert!(
                        direct > 0.0 && (direct - fast).abs() <= 1e-9 * direct.abs(),
                        "{kind} {idx} L={l} {scaling:?}: svd {direct} vs info {fast}"
                    );
                }
            }
        }
    }
}

/// Measured torques stand in for the inertias: a massless PA-10 given the torques τ_g of
/// the PA-10 with masses gets the same compliance columns, the same blocks, as that one.
#[test]
fn measured_torques_give_the_pool_the_inertias_would() {
    let massive = crate::testkit::pa10_with_mass();
    let mut massless = massive.clone();
    massless.mass = None;
    let qs = pa10_poses(40, 6);
    let ids: Vec<i64> = (0..40).collect();
    let taus: Vec<Vec<f64>> = qs.iter().map(|q| massive.gravity_torques(q).unwrap()).collect();
    let meas = Measure::new(kinds::POSE, 0).with_compliance(true);
    // for_kind is for_kind_loaded without torques.
    let pool = |model: &crate::model::Model, taus: Option<&[Vec<f64>]>| {
        InfoPool::for_kind_loaded(
            &Estimate::of(model),
            &meas,
            &ids,
            &qs,
            None,
            taus,
            ColumnScaling::None,
        )
        .unwrap()
    };
    let (want, got, rigid) = (
        pool(&massive, None),
        pool(&massless, Some(&taus)),
        pool(&massless, None),
    );
    assert!(want.m > rigid.m, "{} compliance columns", want.m - rigid.m);
    assert_eq!(got.m, want.m);
    let worst = got
        .k
        .iter()
        .zip(&want.k)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst <= 1e-12, "blocks differ by {worst:e}");
}

#[test]
fn pose_twist_pool_is_the_papers_pool() {
    let model = pa10();
    let p = pool(30, 8, ColumnScaling::None);
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let home = sim::paper_home_pose();
    let qs: Vec<Vec<f64>> = (0..30)
        .map(|_| sim::random_joints_near(&mut rng, &model, &home, 15f64.to_radians()))
        .collect();
    let ids: Vec<i64> = (0..30).collect();
    let meas = Measure::new(kinds::POSE_TWIST, 0);
    let q = InfoPool::for_kind(&Estimate::of(&model), &meas, &ids, &qs, None, ColumnScaling::None).unwrap();
    assert_eq!((p.k == q.k, p.info == q.info), (true, true));
}

#[test]
fn indices_match_direct_svd_of_the_stack() {
    for scaling in [ColumnScaling::None, ColumnScaling::Unit] {
        let p = pool(200, 3, scaling);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut ws = Workspace::new(p.m);
        for l in [6usize, 10, 20, 50] {
            let set: Vec<usize> = rand::seq::index::sample(&mut rng, p.len(), l).into_vec();
            let sv = p.stacked(&set).singular_values();
            for idx in Index::ALL {
                let direct = idx.from_singular_values(sv.as_slice(), l);
                let fast = p.index_of(&set, idx, &mut ws);
                assert!(
                    (direct - fast).abs() <= 1e-9 * direct.abs().max(1e-300),
                    "{idx} L={l} {scaling:?}: svd {direct} vs info {fast}"
                );
            }
        }
    }
}

#[test]
fn rank_deficient_sets_score_zero() {
    let p = pool(20, 5, ColumnScaling::None);
    let mut ws = Workspace::new(p.m);
    // 5 poses: 30 rows < 34 parameters.
    for idx in Index::ALL {
        assert_eq!(p.index_of(&[0, 1, 2, 3, 4], idx, &mut ws), 0.0, "{idx}");
    }
}

#[test]
fn eigenvalues_of_random_symmetric_matrices() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for m in [1usize, 2, 3, 7, 34] {
        let b = nalgebra::DMatrix::from_fn(m, m, |_, _| rng.random_range(-1.0..1.0));
        let a = &b * b.transpose();
        let eig = a.clone().symmetric_eigenvalues();
        let lmin = eig.iter().cloned().fold(f64::INFINITY, f64::min);
        let lmax = eig.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let mut data = vec![0.0; packed_len(m)];
        for i in 0..m {
            for j in 0..=i {
                data[row_offset(i) + j] = a[(i, j)];
            }
        }
        let mut ws = Workspace::new(m);
        let (fmin, fmax) = extreme_eigenvalues(&data, m, &mut ws);
        assert!((fmin - lmin).abs() < 1e-10 * lmax, "m={m}: {fmin} vs {lmin}");
        assert!((fmax - lmax).abs() < 1e-10 * lmax, "m={m}: {fmax} vs {lmax}");
    }
}

#[test]
fn index_names_parse() {
    assert_eq!("o2".parse::<Index>().unwrap(), Index::O2);
    assert_eq!("G".parse::<Index>().unwrap(), Index::O2);
    let err = "O9".parse::<Index>().unwrap_err();
    assert!(err.to_string().contains("O9"));
    assert!("bogus".parse::<ColumnScaling>().is_err());
}
