//! Candidate models and the MAP prior in the solver.

use super::*;
use crate::measurement::robust::Loss;
use crate::sim;
use crate::testkit::pa10;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn poses(actual: &Model, n: usize, seed: u64, noise: Option<&sim::MeasurementNoise>) -> Vec<Measurement> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let home = sim::paper_home_pose();
    (0..n)
        .map(|i| {
            let q = sim::random_joints_near(&mut rng, actual, &home, 15f64.to_radians());
            let t = actual.fk_unchecked(&q).end;
            let t_meas = match noise {
                Some(ns) => sim::add_noise(&mut rng, &t, ns),
                None => t,
            };
            Measurement {
                pose_id: i as i64,
                q,
                t_meas,
                tau: None,
            }
        })
        .collect()
}

fn fit(start: &Model, data: &[Measurement], opts: &CalibOptions) -> Calibration {
    let meas = Measure::new(crate::measurement::kinds::POSE, 0);
    solve(&Estimate::of(start), &Data::Poses(data.to_vec()), &meas, opts).unwrap()
}

fn ver_pos(model: &Model, data: &[Measurement]) -> f64 {
    DeviationSummary::from_deviations(&crate::measurement::evaluate(
        &crate::measurement::Estimate::of(model),
        &crate::measurement::Data::Poses(data.to_vec()),
    ))
    .mean_pos_m
}

#[test]
fn base_tool_candidate_recovers_base_and_tool_errors() {
    let nominal = pa10();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut actual = nominal.clone();
    let n = actual.n_joints();
    for f in [0, n] {
        actual.frames[f] = sim::perturb_frame(&actual.frames[f], &mut rng, 0.02, 0.05);
    }
    let cal = fit(
        &nominal,
        &poses(&actual, 12, 1, None),
        &CalibOptions {
            candidate: Candidate::BaseTool,
            ..CalibOptions::default()
        },
    );
    assert_eq!(cal.n_params, 12);
    assert!(cal.parameters.iter().all(|p| p.frame == 0 || p.frame == n));
    assert!(ver_pos(&cal.model, &poses(&actual, 20, 2, None)) < 1e-9);
}

#[test]
fn a_vanishing_prior_is_plain_least_squares() {
    let nominal = pa10();
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let actual = sim::perturb_model(&nominal, &mut rng, &sim::ErrorProfile::default());
    let data = poses(&actual, 30, 3, Some(&sim::MeasurementNoise::leica_tmac()));
    let plain = fit(&nominal, &data, &CalibOptions::default());
    let map = fit(
        &nominal,
        &data,
        &CalibOptions {
            prior: Prior {
                lambda: 1e-20,
                ..Prior::default()
            },
            ..CalibOptions::default()
        },
    );
    for (a, b) in plain.parameters.iter().zip(&map.parameters) {
        assert!(
            (a.value - b.value).abs() < 1e-9,
            "{}: {} vs {}",
            a.name,
            a.value,
            b.value
        );
    }
}

/// Along λ the prior's term Σ (x/σ)² shrinks and the data's fit worsens; at a strong prior
/// the link frames stay near the start while base and tool still move; with a prior, fewer
/// poses than parameters are solvable.
#[test]
fn the_prior_shrinks_the_links_towards_the_start() {
    let nominal = pa10();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let actual = sim::perturb_model(&nominal, &mut rng, &sim::ErrorProfile::default());
    let data = poses(&actual, 25, 4, Some(&sim::MeasurementNoise::leica_tmac()));
    let n = nominal.n_joints();
    let prior = |lambda: f64| Prior {
        lambda,
        ..Prior::default()
    };
    let run = |lambda: f64| {
        let c = fit(
            &nominal,
            &data,
            &CalibOptions {
                prior: prior(lambda),
                max_iterations: 30,
                ..CalibOptions::default()
            },
        );
        let unk = Candidate::Full.unknowns(&nominal, crate::measurement::kinds::POSE, 0);
        let s = prior(1.0).sigmas(&nominal, &unk);
        let pen: f64 = c
            .parameters
            .iter()
            .zip(&s)
            .map(|(p, s)| (p.value / s).powi(2))
            .sum();
        let links: f64 = c
            .parameters
            .iter()
            .filter(|p| p.frame != 0 && p.frame != n)
            .map(|p| p.value.abs())
            .fold(0.0, f64::max);
        (pen, ver_pos(&c.model, &data), links, c)
    };
    let (p1, f1, _, _) = run(1e-9);
    let (p2, f2, _, _) = run(1e-6);
    let (p3, f3, l3, c3) = run(1e-2);
    assert!(p1 > p2 && p2 > p3, "penalty {p1} {p2} {p3}");
    assert!(f1 < f2 && f2 < f3, "fit {f1} {f2} {f3}");
    assert!(l3 < 2e-4, "links moved {l3} under a strong prior");
    assert!(c3.parameters.iter().any(|p| p.frame == n && p.value.abs() > 1e-3));
    let few = fit(
        &nominal,
        &data[..4],
        &CalibOptions {
            prior: prior(1e-6),
            ..CalibOptions::default()
        },
    );
    assert_eq!(few.n_params, 34);
    assert!(few.parameters.iter().all(|p| p.value.is_finite()));
}

/// One pose 30 mm off: plain least squares spreads it over the model; Huber and Cauchy
/// (IRLS) keep the model near the clean fit and give that pose the lowest weight.
#[test]
fn a_robust_loss_isolates_an_outlier_pose() {
    let nominal = pa10();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let actual = sim::perturb_model(&nominal, &mut rng, &sim::ErrorProfile::default());
    let noise = sim::MeasurementNoise {
        pos_std_m: 2e-4,
        rot_std_rad: 2e-4,
    };
    let mut data = poses(&actual, 40, 5, Some(&noise));
    data[17].t_meas.trans.x += 0.03;
    let ver = poses(&actual, 40, 6, None);
    let plain = fit(&nominal, &data, &CalibOptions::default());
    assert!(plain.pose_weights.is_empty());
    let l2 = ver_pos(&plain.model, &ver);
    for loss in [Loss::Huber, Loss::Cauchy] {
        let c = fit(
            &nominal,
            &data,
            &CalibOptions {
                loss,
                max_iterations: 30,
                ..CalibOptions::default()
            },
        );
        let e = ver_pos(&c.model, &ver);
        assert!(e < 0.5 * l2, "{loss}: {e} vs l2 {l2}");
        let low = c.pose_weights.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        assert_eq!(low.0, 17, "{loss}: {low:?}");
        assert!(low.1 < 0.2 && low.2 > 0.02, "{loss}: {low:?}");
    }
}
