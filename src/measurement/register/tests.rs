use super::*;
use crate::lie::{Twist, rotation_distance, so3_exp};
use crate::measurement::PointPose;
use crate::sim;
use crate::testkit::pa10;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn qs(model: &Model, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let home = sim::paper_home_pose();
    (0..n)
        .map(|_| sim::random_joints_near(&mut rng, model, &home, 15f64.to_radians()))
        .collect()
}

/// A measurement frame far away: 2.3 m, turned 160° about a skew axis.
fn far_frame() -> Se3 {
    Se3::new(
        so3_exp(&(Vector3::new(0.3, -0.8, 0.5).normalize() * 160f64.to_radians())),
        Vector3::new(1.9, -1.1, 0.7),
    )
}

fn points_of(model: &Model, qs: &[Vec<f64>], t_m_b: &Se3, offsets: &[Vector3<f64>]) -> PointSet {
    PointSet {
        markers: (1..=offsets.len() as i64).collect(),
        poses: qs
            .iter()
            .enumerate()
            .map(|(i, q)| {
                let end = model.fk_unchecked(q).end;
                PointPose {
                    pose_id: i as i64,
                    q: q.clone(),
                    // marker 2 hidden in every third pose
                    points: offsets
                        .iter()
                        .enumerate()
                        .map(|(j, m)| {
                            (!(j == 1 && i % 3 == 0)).then(|| t_m_b.transform_point(&end.transform_point(m)))
                        })
                        .collect(),
                    tau: None,
                }
            })
            .collect(),
    }
}

#[test]
fn points_register_from_any_rotation_and_distance() {
    let model = pa10();
    let q = qs(&model, 30, 1);
    let t_b_m = far_frame();
    let offsets = vec![
        Vector3::new(0.08, 0.02, 0.05),
        Vector3::new(-0.04, 0.07, 0.0),
        Vector3::new(-0.03, -0.06, 0.04),
    ];
    for k in [1usize, 3] {
        let set = points_of(&model, &q, &t_b_m.inverse(), &offsets[..k]);
        let r = register_points(&model, &set, 5).unwrap();
        assert!(
            (r.t_base_meas.to_matrix() - t_b_m.to_matrix()).abs().max() < 1e-9,
            "k = {k}"
        );
        for (a, b) in r.offsets.iter().zip(&offsets) {
            assert!((a - b).norm() < 1e-9, "k = {k}: {a} vs {b}");
        }
        assert!(r.rms_m < 1e-9);
    }
    // Too few points: no registration rather than a wrong one.
    let set = points_of(&model, &q[..1], &t_b_m.inverse(), &offsets[..1]);
    assert!(register_points(&model, &set, 5).is_none());
}

#[test]
fn points_of_a_perturbed_robot_register_to_its_error_level() {
    let nominal = pa10();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let actual = sim::perturb_model(&nominal, &mut rng, &sim::ErrorProfile::default());
    let q = qs(&nominal, 40, 2);
    let t_b_m = far_frame();
    let offsets = vec![Vector3::new(0.1, 0.0, 0.0), Vector3::new(0.0, 0.1, 0.02)];
    let set = points_of(&actual, &q, &t_b_m.inverse(), &offsets);
    let r = register_points(&nominal, &set, 5).unwrap();
    // The fit absorbs part of the hidden millimetre errors; the frame is close, not exact.
    assert!(
        rotation_distance(&r.t_base_meas.rot, &t_b_m.rot) < 0.02,
        "{}",
        r.t_base_meas.rot
    );
    assert!((r.t_base_meas.trans - t_b_m.trans).norm() < 0.05);
    assert!(r.rms_m < 0.01, "{}", r.rms_m);
}

#[test]
fn poses_register_the_tracker_and_the_tool_side() {
    let model = pa10();
    let q = qs(&model, 30, 4);
    let t_b_m = far_frame();
    // The measured frame 100 mm and 40° from the tool frame.
    let off = Se3::exp(&Twist::new(0.06, -0.05, 0.06, 0.4, -0.5, 0.2));
    assert!((off.trans.norm() - 0.1).abs() < 0.01);
    let meas: Vec<Se3> = q
        .iter()
        .map(|x| t_b_m.inverse() * model.fk_unchecked(x).end * off)
        .collect();
    let r = register_pose(&model, &q, &meas, 1.0, 5).unwrap();
    assert!((r.t_base_meas.to_matrix() - t_b_m.to_matrix()).abs().max() < 1e-9);
    assert!((r.tool.to_matrix() - off.to_matrix()).abs().max() < 1e-9);
    // The paper's registration without tool offset cannot see the offset's rotation.
    let legacy = register_pose_twist(&model, &q, &meas, false, 5);
    assert_eq!(legacy.tool, Se3::identity());
}
