//! Convergence of the solver on an ill-conditioned problem of the kind real data sets have:
//! a 9-joint torso + arm whose last three axes meet in a point (a spherical wrist), one
//! marker ~92 mm from that point, 61 noisy points with a smooth unmodelled error.

use super::*;
use crate::lie::Se3;
use crate::measurement::{PointPose, PointSet};
use crate::model::JointKind;
use crate::robot::dh::{self, Convention, DhRow};
use crate::sim;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::FRAC_PI_2;

/// A humanoid torso (yaw, pitch) and a 7-joint arm with a spherical wrist (standard DH:
/// a = 0 and d = 0 between the three wrist axes), the tool 92 mm from the wrist centre.
pub(crate) fn humanoid() -> Model {
    let row = |name: &str, d_m: f64, a_m: f64, alpha_rad: f64| DhRow {
        name: name.into(),
        kind: JointKind::Revolute,
        a_m,
        alpha_rad,
        d_m,
        theta_rad: 0.0,
        lower: -2.5,
        upper: 2.5,
    };
    let rows = vec![
        row("torso_yaw", 0.25, 0.0, FRAC_PI_2),
        row("torso_pitch", 0.0, 0.35, 0.0),
        row("shoulder_pitch", 0.12, 0.0, -FRAC_PI_2),
        row("shoulder_roll", 0.0, 0.0, FRAC_PI_2),
        row("shoulder_yaw", 0.28, 0.0, -FRAC_PI_2),
        row("elbow", 0.0, 0.0, FRAC_PI_2),
        row("wrist_yaw", 0.24, 0.0, -FRAC_PI_2),
        row("wrist_pitch", 0.0, 0.0, FRAC_PI_2),
        row("wrist_roll", 0.0, 0.0, 0.0),
    ];
    chain("humanoid", rows, Vector3::new(0.02, 0.012, 0.089))
}

/// A mobile manipulator: a prismatic torso lift and a 7-joint arm whose first axis (the
/// shoulder pan) is parallel to the lift, the marker at the tool origin 15 cm past the
/// last joint.
pub(crate) fn mobile() -> Model {
    let row = |name: &str, kind: JointKind, d_m: f64, a_m: f64, alpha_rad: f64| DhRow {
        name: name.into(),
        kind,
        a_m,
        alpha_rad,
        d_m,
        theta_rad: 0.0,
        lower: if kind == JointKind::Prismatic { 0.0 } else { -2.5 },
        upper: if kind == JointKind::Prismatic { 0.4 } else { 2.5 },
    };
    let r = JointKind::Revolute;
    let rows = vec![
        row("torso_lift_joint", JointKind::Prismatic, 0.35, 0.0, 0.0),
        row("shoulder_pan_joint", r, 0.1, 0.12, -FRAC_PI_2),
        row("shoulder_lift_joint", r, 0.0, 0.0, FRAC_PI_2),
        row("upperarm_roll_joint", r, 0.35, 0.0, -FRAC_PI_2),
        row("elbow_flex_joint", r, 0.0, 0.0, FRAC_PI_2),
        row("forearm_roll_joint", r, 0.32, 0.0, -FRAC_PI_2),
        row("wrist_flex_joint", r, 0.0, 0.0, FRAC_PI_2),
        row("wrist_roll_joint", r, 0.0, 0.0, 0.0),
    ];
    chain("mobile", rows, Vector3::new(0.03, 0.02, 0.15))
}

fn chain(name: &str, rows: Vec<DhRow>, tool_m: Vector3<f64>) -> Model {
    let tool = Se3::from_translation(tool_m);
    dh::model_of(name.into(), String::new(), &rows, Convention::Standard, &tool)
}

/// `n` points of the actual robot (1 mm / 2 mrad frame errors) at random poses within ±40°
/// of `home` (prismatic joints clipped to their limits), with 0.3 mm noise per axis and a
/// smooth joint error the geometry cannot hold (0.3 mrad · sin 2q), so that the calibrated
/// residual is of the real sets' scale.
pub(crate) fn simulated_points(nominal: &Model, home: &[f64], seed: u64, n: usize) -> Data {
    simulated_points_within(nominal, home, seed, n, 40f64.to_radians())
}

/// [`simulated_points`] within ±`range` (rad) of home.
pub(crate) fn simulated_points_within(
    nominal: &Model,
    home: &[f64],
    seed: u64,
    n: usize,
    range: f64,
) -> Data {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let profile = sim::ErrorProfile {
        trans_std_m: 0.001,
        rot_std_rad: 0.002,
    };
    let actual = sim::perturb_model(nominal, &mut rng, &profile);
    let poses = (0..n)
        .map(|i| {
            let q = sim::random_joints_near(&mut rng, nominal, home, range);
            let q_eff: Vec<f64> = q.iter().map(|x| x + 3e-4 * (2.0 * x).sin()).collect();
            let mut p = actual.fk_unchecked(&q_eff).end.trans;
            for k in 0..3 {
                p[k] += 3e-4 * sim::std_normal(&mut rng);
            }
            PointPose {
                pose_id: i as i64,
                q,
                points: vec![Some(p)],
                tau: None,
            }
        })
        .collect();
    Data::Points(PointSet {
        markers: vec![1],
        poses,
    })
}

pub(crate) const HUMANOID_HOME: [f64; 9] = [0.1, 0.2, -0.4, 0.5, 0.3, 1.2, 0.2, 0.6, 0.1];
pub(crate) const MOBILE_HOME: [f64; 8] = [0.2, 0.3, -0.5, 0.4, 1.3, 0.2, 0.7, 0.1];

#[test]
#[ignore]
fn experiment_humanoid_convergence() {
    let nominal = humanoid();
    let meas = Measure::new(crate::measurement::kinds::POINT, 1);
    for range_deg in [5.0, 10.0, 20.0, 40.0] {
        let data = simulated_points_within(&nominal, &HUMANOID_HOME, 5, 61, f64::to_radians(range_deg));
        for max_iterations in [10, 300] {
            let opts = CalibOptions {
                max_iterations,
                ..CalibOptions::default()
            };
            let t = std::time::Instant::now();
            let cal = solve(&Estimate::of(&nominal), &data, &meas, &opts).unwrap();
            let last = cal.iterations.last().unwrap();
            eprintln!(
                "±{range_deg}° max {max_iterations}: {} iterations ({} damped), {}, cond {:.3e}, gradient {:.1e}, ΔP {:.6} mm, {:?}",
                cal.iterations.len() - 1,
                cal.damped_steps,
                cal.status.describe(),
                last.condition_number,
                last.gradient,
                last.summary.mean_pos_m * 1e3,
                t.elapsed()
            );
        }
    }
}

/// The rule-built candidate `offsets_base_tool` on a robot whose prismatic lift runs along
/// the next joint's axis: the rule's 15 columns for one point have rank 14; the candidate is
/// the identifiable subset (14), and it fits.
#[test]
fn candidates_are_identifiable_on_a_prismatic_torso() {
    use crate::measurement::prior::Candidate;
    let nominal = mobile();
    let data = simulated_points(&nominal, &MOBILE_HOME, 3, 34);
    let meas = Measure::new(crate::measurement::kinds::POINT, 1);
    let unk = Candidate::OffsetsBaseTool.unknowns(&nominal, crate::measurement::kinds::POINT, 1);
    assert_eq!(unk.len(), 14, "{:?}", unk.frames.columns);
    // The base's ωz is kept; the shoulder pan's offset (frame 1's ωz) duplicates it.
    assert!(unk.frames.columns.contains(&(0, 5)) && !unk.frames.columns.contains(&(1, 5)));
    for candidate in Candidate::ALL {
        let opts = CalibOptions {
            candidate,
            max_iterations: 100,
            ..CalibOptions::default()
        };
        let cal = solve(&Estimate::of(&nominal), &data, &meas, &opts)
            .unwrap_or_else(|e| panic!("{candidate}: {e}"));
        assert_eq!(cal.rank, cal.n_params, "{candidate}");
    }
    // The PA-10's candidates are full rank as built: nothing is dropped there.
    let pa10 = crate::testkit::pa10();
    assert_eq!(
        Candidate::OffsetsBaseTool
            .unknowns(&pa10, crate::measurement::kinds::POSE, 0)
            .len(),
        17
    );
}
