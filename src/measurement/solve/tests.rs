//! The paper's calibration round trips and its rejections of bad pose sets, and far starts
//! through registration and damping for every kind.

use super::*;
use crate::measurement::MeasurementKind;
use crate::sim;
use crate::testkit::pa10;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn random_qs(model: &Model, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let home = sim::paper_home_pose();
    (0..n)
        .map(|_| sim::random_joints_near(&mut rng, model, &home, 15f64.to_radians()))
        .collect()
}

fn evaluate6(model: &Model, poses: &[Measurement]) -> Vec<crate::identification::PoseDeviation> {
    crate::measurement::evaluate(
        &crate::measurement::Estimate::of(model),
        &crate::measurement::Data::Poses(poses.to_vec()),
    )
}

fn measure(actual: &Model, qs: &[Vec<f64>]) -> Vec<Measurement> {
    qs.iter()
        .enumerate()
        .map(|(i, q)| Measurement {
            pose_id: i as i64,
            q: q.clone(),
            t_meas: actual.fk_unchecked(q).end,
            tau: None,
        })
        .collect()
}

#[test]
fn exact_round_trip_recovers_the_actual_robot() {
    let nominal = pa10();
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let actual = sim::perturb_model(&nominal, &mut rng, &sim::ErrorProfile::default());
    let cal_poses = measure(&actual, &random_qs(&nominal, 50, 1));
    let ver_poses = measure(&actual, &random_qs(&nominal, 60, 2));
    let before = DeviationSummary::from_deviations(&evaluate6(&nominal, &ver_poses));
    assert!(before.mean_pos_m > 1e-3, "perturbation too small: {before:?}");
    let cal = calibrate(&nominal, &cal_poses, &CalibOptions::default()).unwrap();
    assert!(cal.converged);
    assert!(
        cal.iterations.len() - 1 <= 5,
        "took {} iterations",
        cal.iterations.len() - 1
    );
    assert_eq!(cal.rank, 34);
    let after = DeviationSummary::from_deviations(&evaluate6(&cal.model, &ver_poses));
    assert!(after.max_pos_m < 1e-9, "verification error {after:?}");
    assert!(after.max_rot_rad < 1e-9, "verification error {after:?}");
}

#[test]
fn noisy_round_trip_lands_near_noise_level() {
    let nominal = pa10();
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    let actual = sim::perturb_model(&nominal, &mut rng, &sim::ErrorProfile::default());
    let noise = sim::MeasurementNoise::leica_tmac();
    let mut cal_poses = measure(&actual, &random_qs(&nominal, 50, 3));
    for p in &mut cal_poses {
        p.t_meas = sim::add_noise(&mut rng, &p.t_meas, &noise);
    }
    let ver_poses = measure(&actual, &random_qs(&nominal, 60, 4));
    let cal = calibrate(&nominal, &cal_poses, &CalibOptions::default()).unwrap();
    let after = DeviationSummary::from_deviations(&evaluate6(&cal.model, &ver_poses));
    // Noise: 15 µm per axis → ~26 µm 3D; 0.01° ≈ 1.7e-4 rad. The calibrated model's
    // prediction error should be of that order, far below the mm-level start.
    assert!(after.mean_pos_m < 1e-4, "{after:?}");
    assert!(after.mean_rot_rad < 3e-4, "{after:?}");
    // Standard deviations are finite and small relative to the corrections.
    assert!(cal.parameters.iter().all(|p| p.std.is_finite() && p.std < 1e-3));
}

#[test]
fn too_few_and_degenerate_pose_sets_are_rejected() {
    let nominal = pa10();
    let poses = measure(&nominal, &random_qs(&nominal, 5, 9));
    let err = calibrate(&nominal, &poses, &CalibOptions::default()).unwrap_err();
    assert_eq!(
        err,
        CalibError::TooFewPoses {
            poses: 5,
            rows: 30,
            params: 34,
            min_poses: 6
        }
    );
    // Ten copies of one pose: enough rows, but rank 6.
    let q = random_qs(&nominal, 1, 10)[0].clone();
    let poses = measure(&nominal, &vec![q; 10]);
    let err = calibrate(&nominal, &poses, &CalibOptions::default()).unwrap_err();
    match err {
        CalibError::RankDeficient { rank, required, .. } => {
            assert_eq!(required, 34);
            assert!(rank <= 6, "rank {rank}");
            assert!(err.to_string().contains("rank"));
        }
        e => panic!("unexpected {e}"),
    }
    let mut bad = measure(&nominal, &random_qs(&nominal, 10, 9));
    bad[3].q[2] = f64::NAN;
    assert!(matches!(
        calibrate(&nominal, &bad, &CalibOptions::default()),
        Err(CalibError::NonFinite { pose_id: 3, .. })
    ));
}

mod far_starts {
    use super::*;
    use crate::lie::{Se3, Twist, so3_exp};
    use crate::measurement::register::{Apply, register_start};
    use crate::measurement::{MeasurementKind, PointPose, PointSet};
    use nalgebra::Vector3;

    /// The measurement frame: 0.5 m from the base, turned 150° about a skew axis.
    fn meas_frame() -> Se3 {
        Se3::new(
            so3_exp(&(Vector3::new(-0.4, 0.7, 0.6).normalize() * 150f64.to_radians())),
            Vector3::new(0.3, -0.3, 0.26),
        )
    }

    /// The measured frame on the tool: 100 mm and 40° from the tool frame.
    fn tool_offset() -> Se3 {
        let w = Vector3::new(0.5, -0.6, 0.3).normalize() * 40f64.to_radians();
        let t = Vector3::new(0.06, -0.05, 0.06).normalize() * 0.1;
        Se3::new(so3_exp(&w), t)
    }

    const OFFSETS: [[f64; 3]; 3] = [[0.1, 0.0, 0.0], [-0.02, 0.09, 0.03], [-0.04, -0.07, 0.05]];

    /// Data of the actual robot in the measurement frame (small noise), and the near start:
    /// the nominal model with the true measurement frame and tool side.
    fn case(kind: MeasurementKind, seed: u64) -> (Data, Estimate, Model, Measure) {
        let nominal = pa10();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let actual = sim::perturb_model(&nominal, &mut rng, &sim::ErrorProfile::default());
        let (t_m_b, off) = (meas_frame().inverse(), tool_offset());
        let qs = random_qs(&nominal, 40, seed + 1);
        let noise = sim::MeasurementNoise::leica_tmac();
        let k = kind.points_per_pose(3);
        let offsets: Vec<Vector3<f64>> = OFFSETS[..k]
            .iter()
            .map(|o| Vector3::new(o[0], o[1], o[2]))
            .collect();
        let data = if kind.is_6d() {
            Data::Poses(
                qs.iter()
                    .enumerate()
                    .map(|(i, q)| Measurement {
                        pose_id: i as i64,
                        q: q.clone(),
                        t_meas: sim::add_noise(&mut rng, &(t_m_b * actual.fk_unchecked(q).end * off), &noise),
                        tau: None,
                    })
                    .collect(),
            )
        } else {
            let poses = qs
                .iter()
                .enumerate()
                .map(|(i, q)| {
                    let end = t_m_b * actual.fk_unchecked(q).end;
                    PointPose {
                        pose_id: i as i64,
                        q: q.clone(),
                        points: offsets
                            .iter()
                            .map(|m| {
                                Some(
                                    end.transform_point(m)
                                        + Vector3::new(1.0, -1.0, 0.5) * 2e-5 * (i % 3) as f64,
                                )
                            })
                            .collect(),
                        tau: None,
                    }
                })
                .collect();
            Data::Points(PointSet {
                markers: (1..=k as i64).collect(),
                poses,
            })
        };
        let mut near = Estimate::of(&nominal);
        near.model.frames[0] = t_m_b * near.model.frames[0];
        match (kind.shape(), kind.estimates_offsets()) {
            (crate::measurement::Shape::Points, true) => near.offsets = offsets,
            (crate::measurement::Shape::Points, false) => {
                near.model.frames[7] = near.model.frames[7] * Se3::from_translation(offsets[0])
            }
            _ => near.model.frames[7] = near.model.frames[7] * off,
        }
        (data, near, actual, Measure::new(kind, k))
    }

    /// Largest difference of two estimates' predictions (positions, and rotations for 6D).
    fn disagreement(a: &Calibration, b: &Calibration, qs: &[Vec<f64>]) -> (f64, f64) {
        let (mut dp, mut dr) = (0.0f64, 0.0f64);
        for q in qs {
            let (ta, tb) = (a.model.fk_unchecked(q).end, b.model.fk_unchecked(q).end);
            dr = dr.max(crate::lie::rotation_distance(&ta.rot, &tb.rot));
            let n = a.offsets.len().max(1);
            for j in 0..n {
                let pa = a.offsets.get(j).map_or(ta.trans, |m| ta.transform_point(m));
                let pb = b.offsets.get(j).map_or(tb.trans, |m| tb.transform_point(m));
                dp = dp.max((pa - pb).norm());
            }
        }
        (dp, dr)
    }

    #[test]
    fn every_kind_reaches_the_near_start_model_from_a_far_start() {
        let nominal = pa10();
        let ver = random_qs(&nominal, 30, 99);
        for (i, kind) in crate::measurement::kinds::BUILTIN.into_iter().enumerate() {
            let (data, near, _, meas) = case(kind, 40 + i as u64);
            let opts = CalibOptions {
                max_iterations: 30,
                ..CalibOptions::default()
            };
            let from_near = solve(&near, &data, &meas, &opts).unwrap();
            let (far, data_r, reg) = register_start(&nominal, &data, &meas, Apply::ToModel).unwrap();
            let from_far = solve(&far, &data_r, &meas, &opts).unwrap();
            assert!(from_near.converged && from_far.converged, "{kind}");
            let (dp, dr) = disagreement(&from_near, &from_far, &ver);
            assert!(
                dp < 1e-7,
                "{kind}: predictions differ by {dp} m (registration residual {} m)",
                reg.rms_m
            );
            if kind.is_6d() {
                assert!(dr < 1e-7, "{kind}: orientations differ by {dr} rad");
            }
        }
    }

    #[test]
    fn damping_rescues_a_point_start_90_degrees_off_that_gauss_newton_loses() {
        // Without registration: the base frame turned 90° (and 0.5 m away) from the data's.
        let (data, near, _, meas) = case(crate::measurement::kinds::POINT, 7);
        let mut start = near.clone();
        let turn = so3_exp(&(Vector3::new(0.2, 0.5, 0.8).normalize() * 90f64.to_radians()));
        start.model.frames[0] = Se3::new(turn, Vector3::new(0.3, 0.3, 0.2)) * start.model.frames[0];
        let opts = CalibOptions {
            max_iterations: 40,
            ..CalibOptions::default()
        };
        let reference = solve(&near, &data, &meas, &opts).unwrap();
        let damped = solve(&start, &data, &meas, &opts).unwrap();
        let plain = solve(
            &start,
            &data,
            &meas,
            &CalibOptions {
                damping: false,
                ..opts
            },
        )
        .unwrap();
        let ver = random_qs(&pa10(), 20, 98);
        let (dp, _) = disagreement(&reference, &damped, &ver);
        assert!(
            damped.converged && dp < 1e-7,
            "{dp} m after {} damped steps",
            damped.damped_steps
        );
        assert!(damped.damped_steps > 0);
        let (dp_plain, _) = disagreement(&reference, &plain, &ver);
        assert!(
            dp_plain > 1e-3,
            "Gauss–Newton alone got there too ({dp_plain} m): the case shows nothing"
        );
        let _ = Twist::zeros();
    }
}

/// With 0.3° of orientation noise per pose (a marker-based 6D estimate), the spatial twist
/// of eq. (5) turns the noise into position error through ω × p; the pose residual does not.
#[test]
fn pose_beats_pose_twist_under_orientation_noise() {
    let nominal = pa10();
    let mut rng = ChaCha8Rng::seed_from_u64(61);
    let actual = sim::perturb_model(&nominal, &mut rng, &sim::ErrorProfile::default());
    let noise = sim::MeasurementNoise {
        pos_std_m: 20e-6,
        rot_std_rad: 0.3f64.to_radians(),
    };
    let mut cal = measure(&actual, &random_qs(&nominal, 40, 62));
    for p in &mut cal {
        p.t_meas = sim::add_noise(&mut rng, &p.t_meas, &noise);
    }
    let ver = measure(&actual, &random_qs(&nominal, 60, 63));
    let data = Data::Poses(cal);
    let dp = |kind: MeasurementKind| {
        let c = solve(
            &Estimate::of(&nominal),
            &data,
            &Measure::new(kind, 0),
            &CalibOptions::default(),
        )
        .unwrap();
        DeviationSummary::from_deviations(&evaluate6(&c.model, &ver)).mean_pos_m
    };
    let (pose, twist) = (
        dp(crate::measurement::kinds::POSE),
        dp(crate::measurement::kinds::POSE_TWIST),
    );
    assert!(pose < 0.6 * twist, "pose {pose} m vs pose_twist {twist} m");
}
