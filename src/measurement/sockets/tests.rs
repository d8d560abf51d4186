use super::cv::{CvOptions, cross_validate};
use super::fit::{FitOptions, SocketError, fit, identifiable_unknowns};
use super::*;
use crate::measurement::prior::Candidate;
use crate::sim::sockets::{FixtureSpec, SocketSimConfig, simulate};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The bundled Panda-like arm to its ball (`datasets/panda-sockets`), with the vendor
/// file's inertias when `mass`.
pub(crate) fn panda(mass: bool) -> Model {
    let (text, path) = if mass {
        (
            include_str!("../../../datasets/panda-sockets/vendor_inertial.urdf"),
            "vendor_inertial.urdf",
        )
    } else {
        (
            include_str!("../../../datasets/panda-sockets/robot.urdf"),
            "robot.urdf",
        )
    };
    let spec = crate::robot::urdf::ImportSpec {
        base: "panda_link0",
        tip: "ball_link",
        tool: None,
        source_path: path.into(),
    };
    crate::robot::urdf::import(text, path, &spec).unwrap()
}

pub(crate) fn three_fixtures(per_socket: usize) -> SocketSimConfig {
    let f = |name: &str, x: f64, y: f64, yaw: f64| FixtureSpec {
        name: name.into(),
        first_socket_m: Vector3::new(x, y, 0.08),
        yaw_rad: yaw,
        spacing_m: 0.05,
        configs_per_socket: vec![per_socket, per_socket],
    };
    SocketSimConfig {
        fixtures: vec![
            f("front", 0.5, 0.0, 1.57),
            f("left", 0.4, 0.3, 0.0),
            f("right", 0.4, -0.3, 0.5),
        ],
        cone_rad: 35f64.to_radians(),
        play_m: 0.0,
        encoder_rad: 0.0,
        mount_of: vec![((1, 1), 1), ((2, 0), 1), ((2, 1), 1)],
        mount_offsets_m: vec![Vector3::zeros(), Vector3::new(0.0004, -0.0003, 0.0006)],
    }
}

fn truth_of(nominal: &Model, seed: u64) -> Model {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    crate::sim::perturb_model(
        nominal,
        &mut rng,
        &crate::sim::ErrorProfile {
            trans_std_m: 0.001,
            rot_std_rad: 0.001,
        },
    )
}

#[test]
fn the_jacobian_matches_finite_differences_with_mounts_centres_distances_and_compliance() {
    let nominal = panda(true);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (data, _) = simulate(&nominal, &three_fixtures(4), 5e-5, &mut rng).unwrap();
    let opts = FitOptions {
        compliance: true,
        ..FitOptions::default()
    };
    let (unk, _) = identifiable_unknowns(&nominal, &data, &opts).unwrap();
    assert!(!unk.geo.compliance.is_empty() && unk.mounts == vec![1] && unk.sockets.len() == 6);
    // A state away from the start: every unknown moved.
    let mut st = SocketState::start(&nominal, &data);
    st.est.model.compliance = Some(vec![0.0; nominal.n_joints()]);
    st.est.freeze_torques();
    let shift: Vec<f64> = (0..unk.len())
        .map(|k| if k < unk.geo.frames.len() { 1e-3 } else { 2e-5 } * ((k % 7) as f64 - 3.0))
        .collect();
    unk.apply(&mut st, &shift);
    let noise = Noise::default();
    let j = jacobian(&st, &data, &unk, noise);
    let m = unk.len();
    let rows = n_rows(&data, &unk);
    assert_eq!(rows, 3 * data.configs.len() + 3);
    for k in 0..m {
        let h = if k >= unk.geo.frames.len() && k < unk.geo.k_cols() {
            1e-7
        } else {
            1e-6
        };
        let step = |s: f64| {
            let mut d = vec![0.0; m];
            d[k] = s;
            let mut x = st.clone();
            unk.apply(&mut x, &d);
            residual(&x, &data, &unk, noise)
        };
        let (p, q) = (step(h), step(-h));
        let norm: f64 = (0..rows).map(|r| j[r * m + k].powi(2)).sum::<f64>().sqrt();
        for r in 0..rows {
            let fd = (p[r] - q[r]) / (2.0 * h);
            assert!(
                (fd - j[r * m + k]).abs() <= 1e-5 * norm.max(1.0),
                "column {} row {r}: fd {fd} vs {}",
                unk.column_name(&nominal, &data, k),
                j[r * m + k]
            );
        }
    }
}

#[test]
fn exact_data_are_fitted_exactly_and_a_held_out_fixture_collapses() {
    let nominal = panda(false);
    let truth = truth_of(&nominal, 11);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (data, _) = simulate(&truth, &three_fixtures(12), 5e-5, &mut rng).unwrap();
    let train = data.with_fixtures(|f| f != 2);
    let held = data.with_fixtures(|f| f == 2);
    let before = pooled_consistency(&consistency(&SocketState::start(&nominal, &held), &held));
    let f = fit(&nominal, &train, &FitOptions::default()).unwrap();
    assert!(f.converged, "{} iterations", f.iterations);
    // The base frame is a gauge (its vz and wz are never candidates: joint 1 turns about its
    // z), and so is the tool frame's rotation (never a candidate for a point).
    for c in ["vx", "vy", "wx", "wy"] {
        assert!(
            f.dropped.contains(&format!("{}.{c}", nominal.frame_names[0])),
            "{:?}",
            f.dropped
        );
    }
    let after_train = pooled_consistency(&consistency(&f.state, &train));
    let after_held = pooled_consistency(&consistency(&f.state, &held));
    assert!(before > 1e-3, "nominal consistency {before}");
    assert!(after_train < 1e-8, "training consistency {after_train}");
    // The held-out fixture's mount (1) was seen in training (left/hole_1).
    assert!(
        after_held < 1e-7,
        "held-out consistency {after_held} (nominal {before})"
    );
    for (_, e) in distortion(&f.state, &data) {
        assert!(e.abs() < 1e-7, "distortion {e}");
    }
}

#[test]
fn no_known_distance_is_refused_for_its_missing_scale() {
    let nominal = panda(false);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (mut data, _) = simulate(&nominal, &three_fixtures(4), 5e-5, &mut rng).unwrap();
    data.distances.clear();
    let err = fit(&nominal, &data, &FitOptions::default()).unwrap_err();
    assert_eq!(err, SocketError::NoScale);
    assert!(err.to_string().contains("distance_mm"));
}

#[test]
fn compliance_without_inertias_or_torques_is_refused() {
    let nominal = panda(false);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (data, _) = simulate(&nominal, &three_fixtures(4), 5e-5, &mut rng).unwrap();
    let opts = FitOptions {
        compliance: true,
        ..FitOptions::default()
    };
    assert_eq!(fit(&nominal, &data, &opts).unwrap_err(), SocketError::NoTorques);
}

#[test]
fn cross_validation_leaves_fixtures_out_and_prefers_the_full_model_on_link_errors() {
    let nominal = panda(false);
    let truth = truth_of(&nominal, 11);
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut cfg = three_fixtures(10);
    cfg.play_m = 5e-5;
    let (data, _) = simulate(&truth, &cfg, 5e-5, &mut rng).unwrap();
    let opts = CvOptions {
        compliance: vec![false],
        ..CvOptions::default()
    };
    let cv = cross_validate(&nominal, &data, &opts).unwrap();
    assert_eq!(cv.scheme, cv::Scheme::LeaveFixtureOut(vec![0, 1, 2]));
    assert_eq!(cv.rows.len(), 3 * cv::LAMBDAS.len());
    let best = cv.chosen();
    assert_eq!(best.candidate, Candidate::Full);
    let ball_only = cv
        .rows
        .iter()
        .filter(|r| r.candidate == Candidate::BaseTool)
        .map(|r| r.heldout_m)
        .fold(f64::INFINITY, f64::min);
    assert!(
        best.heldout_m < 0.5 * ball_only,
        "{} vs {ball_only}",
        best.heldout_m
    );
    // Held out within a few times the play.
    assert!(best.heldout_m < 4.0 * cfg.play_m, "{}", best.heldout_m);
}

#[test]
fn one_fixture_folds_over_configurations() {
    let nominal = panda(false);
    let truth = truth_of(&nominal, 11);
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut cfg = three_fixtures(10);
    cfg.fixtures.truncate(1);
    cfg.mount_of.clear();
    cfg.play_m = 5e-5;
    let (data, _) = simulate(&truth, &cfg, 5e-5, &mut rng).unwrap();
    let opts = CvOptions {
        compliance: vec![false],
        lambdas: vec![0.0, 1e2],
        ..CvOptions::default()
    };
    let cv = cross_validate(&nominal, &data, &opts).unwrap();
    assert_eq!(cv.scheme, cv::Scheme::KFold(5));
    assert!(
        cv.rows
            .iter()
            .all(|r| r.fold_n.iter().sum::<usize>() == data.configs.len())
    );
}

/// The bundled session's simulation (datasets/panda-sockets/simulate.toml), noisy as
/// recorded and exact (no play, no encoder noise: the same draws, so the same truth and the
/// same configurations but for the noise).
fn bundled_sessions() -> (
    Model,
    crate::sim::sockets::SocketSession,
    crate::sim::sockets::SocketSession,
) {
    let cfg: crate::sim::sockets::SocketSimFile =
        toml::from_str(include_str!("../../../datasets/panda-sockets/simulate.toml")).unwrap();
    let arm = panda(true);
    let noisy = cfg.simulate(&arm).unwrap();
    let exact_cfg = crate::sim::sockets::SocketSimFile {
        play_mm: 0.0,
        encoder_noise_deg: 0.0,
        ..cfg
    };
    let exact = exact_cfg.simulate(&arm).unwrap();
    (arm, noisy, exact)
}

#[test]
fn the_bundled_sessions_estimate_is_within_its_error_bars_of_the_truth() {
    // The truth in the fit's own parameters (its gauge fixed the same way): the same fit on
    // the exact configurations. The recorded (noisy) fit must lie within 2σ of it in every
    // parameter (σ its own, from the residual variance).
    let (nominal, noisy, exact) = bundled_sessions();
    assert_eq!(noisy.data.counts(), exact.data.counts());
    let opts = FitOptions {
        compliance: true,
        prior: crate::measurement::prior::Prior {
            lambda: 1.0,
            ..Default::default()
        },
        ..FitOptions::default()
    };
    let est = fit(&nominal, &noisy.data, &opts).unwrap();
    let (unk, _) = identifiable_unknowns(&nominal, &noisy.data, &opts).unwrap();
    let truth = super::fit::fit_with(&nominal, &exact.data, &unk, &opts);
    assert_eq!(est.unknowns, truth.unknowns);
    // The exact fit reproduces the truth to a few µm (what is left: the prior's pull at λ = 1
    // and the gravity torques held at the nominal geometry's through the fit), against the
    // 0.07 mm play of the recorded session.
    let spread = pooled_consistency(&consistency(&truth.state, &exact.data));
    assert!(spread < 5e-6, "exact fit's consistency {spread}");
    let z: Vec<(f64, String)> = (0..unk.len())
        .map(|k| {
            let z = (est.values[k] - truth.values[k]).abs() / est.std[k];
            (z, unk.column_name(&nominal, &noisy.data, k))
        })
        .collect();
    let within = z.iter().filter(|x| x.0 < 2.0).count() as f64 / z.len() as f64;
    let worst = z
        .iter()
        .cloned()
        .fold((0.0, String::new()), |a, b| if b.0 > a.0 { b } else { a });
    eprintln!(
        "{} unknowns: {:.1} % within 2σ of the truth, the farthest {} at {:.2}σ",
        z.len(),
        within * 100.0,
        worst.1,
        worst.0
    );
    // Error bars that mean what they say: ~95 % within 2σ (of 46, a few may not be), none
    // beyond 3.5σ.
    assert!(within >= 0.9, "{:.1} % within 2σ", within * 100.0);
    assert!(worst.0 < 3.5, "{} is {:.2}σ from the truth", worst.1, worst.0);
    // The true compliances (simulate.toml) recovered within 2σ where estimated.
    let c = est.state.est.model.compliance.as_ref().unwrap();
    let nf = unk.geo.frames.len();
    for (k, &j) in unk.geo.compliance.iter().enumerate() {
        let t = noisy.truth.compliance.as_ref().unwrap()[j];
        assert!(
            (c[j] - t).abs() < 2.0 * est.std[nf + k] + 2e-6,
            "joint {}: {} vs {t} ± {}",
            j + 1,
            c[j],
            est.std[nf + k]
        );
    }
}
