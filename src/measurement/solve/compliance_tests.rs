//! Joint compliance in the fit ([`crate::model::compliance`]): recovered from exact poses,
//! within 2σ from noisy points, the geometric fit left with what it cannot
//! hold; a model without inertias refuses it.

use super::*;
use crate::identification::Measurement;
use crate::measurement::{Data, PointPose, PointSet, kinds};
use crate::sim;
use crate::testkit::pa10_with_mass;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The PA-10 with point masses, its identifiable frame components perturbed (a few mm and
/// mrad: the components the fit has, so that the bodies ride where the fit puts them), and
/// compliances 1e-4 … 7e-4 rad/(N·m).
fn compliant_actual(seed: u64) -> (Model, Model) {
    let nominal = pa10_with_mass();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut actual = nominal.clone();
    let set = crate::identification::ParameterSet::identifiable(&nominal);
    let delta: Vec<f64> = (0..set.len()).map(|_| 3e-3 * sim::std_normal(&mut rng)).collect();
    crate::identification::apply_update(&mut actual, &set, &delta);
    actual.compliance = Some((0..7).map(|i| 1e-4 * (i + 1) as f64).collect());
    (nominal, actual)
}

/// Joint vectors over ±40° of the paper's home pose: gravity torques that vary.
fn wide_qs(model: &Model, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let home = sim::paper_home_pose();
    (0..n)
        .map(|_| sim::random_joints_near(&mut rng, model, &home, 40f64.to_radians()))
        .collect()
}

fn poses(actual: &Model, qs: &[Vec<f64>], noise: Option<(&mut ChaCha8Rng, f64)>) -> Data {
    let mut noise = noise;
    Data::Poses(
        qs.iter()
            .enumerate()
            .map(|(i, q)| {
                let mut t = actual.fk_loaded(q, None).end;
                if let Some((rng, s)) = noise.as_mut() {
                    let n = sim::MeasurementNoise {
                        pos_std_m: *s,
                        rot_std_rad: *s,
                    };
                    t = sim::add_noise(rng, &t, &n);
                }
                Measurement {
                    pose_id: i as i64,
                    q: q.clone(),
                    t_meas: t,
                    tau: None,
                }
            })
            .collect(),
    )
}

/// The joints (0-based) whose compliance the fit estimated.
fn estimated(cal: &Calibration) -> Vec<usize> {
    cal.parameters
        .iter()
        .filter(|p| p.component == crate::measurement::unknowns::COMPLIANCE_COMPONENT)
        .map(|p| p.frame)
        .collect()
}

fn with_compliance() -> CalibOptions {
    CalibOptions {
        compliance: true,
        ..CalibOptions::default()
    }
}

#[test]
fn exact_poses_give_back_every_loaded_joints_compliance() {
    let (nominal, actual) = compliant_actual(5);
    let data = poses(&actual, &wide_qs(&nominal, 40, 1), None);
    let meas = Measure::new(kinds::POSE, 0);
    let cal = solve(&Estimate::of(&nominal), &data, &meas, &with_compliance()).unwrap();
    assert!(cal.converged, "{:?}", cal.status);
    // Joint 1's axis is vertical and joint 7 turns a tool whose mass is on its axis: no
    // gravity torque acts on either, so no compliance is estimated for them.
    let est = estimated(&cal);
    assert_eq!(est, vec![1, 2, 3, 4, 5]);
    assert_eq!(cal.n_params, 34 + 5);
    let (got, want) = (
        cal.model.compliance.clone().unwrap(),
        actual.compliance.clone().unwrap(),
    );
    // To 0.2 % of each value and 10 µm on the poses, not to rounding: the torques are held
    // within each iteration and follow the geometry between them (the Jacobian leaves out
    // ∂τ/∂geometry), and that fixed-point iteration stops, on its error test, about 2 µm
    // from the exact fit (measured: training ΔP 1.6 µm mean, c within 0.13 %).
    for i in 1..6 {
        assert!(
            (got[i] - want[i]).abs() < 2e-3 * want[i],
            "joint {}: {} vs {}",
            i + 1,
            got[i],
            want[i]
        );
    }
    let fit = Estimate::of(&cal.model);
    let ver = poses(&actual, &wide_qs(&nominal, 30, 2), None);
    let e = DeviationSummary::from_deviations(&evaluate(&fit, &ver));
    assert!(e.max_pos_m < 1e-5, "{e:?}");
    // The geometric fit cannot hold the deflections.
    let rigid = solve(&Estimate::of(&nominal), &data, &meas, &CalibOptions::default()).unwrap();
    let e = DeviationSummary::from_deviations(&evaluate(&Estimate::of(&rigid.model), &ver));
    assert!(e.mean_pos_m > 1e-5, "{e:?}");
}

#[test]
fn noisy_points_recover_compliance_within_two_sigma() {
    let (nominal, actual) = compliant_actual(8);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let qs = wide_qs(&nominal, 60, 4);
    let smr = nalgebra::Vector3::new(0.06, 0.0, 0.02);
    let n = nominal.n_joints();
    let point = |m: &Model| {
        let mut m = m.clone();
        m.frames[n] = m.frames[n] * crate::lie::Se3::from_translation(smr);
        m
    };
    let (nominal, actual) = (point(&nominal), point(&actual));
    let noise = 2e-4;
    let set = PointSet {
        markers: vec![1],
        poses: qs
            .iter()
            .enumerate()
            .map(|(i, q)| {
                let p = actual.fk_loaded(q, None).end.trans
                    + nalgebra::Vector3::from_fn(|_, _| noise * sim::std_normal(&mut rng));
                PointPose {
                    pose_id: i as i64,
                    q: q.clone(),
                    points: vec![Some(p)],
                    tau: None,
                }
            })
            .collect(),
    };
    let meas = Measure::new(kinds::POINT, 1);
    let cal = solve(
        &Estimate::of(&nominal),
        &Data::Points(set),
        &meas,
        &with_compliance(),
    )
    .unwrap();
    let want = actual.compliance.clone().unwrap();
    let mut outside = 0;
    for p in cal
        .parameters
        .iter()
        .filter(|p| p.component == crate::measurement::unknowns::COMPLIANCE_COMPONENT)
    {
        let z = (p.value - want[p.frame]) / p.std;
        assert!(p.std.is_finite() && p.std > 0.0, "{p:?}");
        outside += (z.abs() > 2.0) as usize;
    }
    // Five estimates: at 2σ, at most one outside by chance.
    assert!(
        outside <= 1,
        "{outside} of 5 compliances outside 2σ: {:?}",
        cal.parameters
    );
}

#[test]
fn compliance_needs_the_models_inertias() {
    let nominal = crate::testkit::pa10();
    let data = poses(&nominal, &wide_qs(&nominal, 10, 1), None);
    let e = solve(
        &Estimate::of(&nominal),
        &data,
        &Measure::new(kinds::POSE, 0),
        &with_compliance(),
    )
    .unwrap_err();
    assert!(matches!(e, CalibError::NoInertias { .. }), "{e}");
    assert!(e.to_string().contains("from-urdf"), "{e}");
}

/// Measured joint torques (a torque-sensing arm: the `tau_{i}` columns) load the joints in
/// place of τ_g(q): the model needs no inertias, and the torques do not move with the
/// geometry, so the Jacobian is exact and the fit lands on the truth to rounding.
#[test]
fn measured_torques_need_no_inertias_and_give_an_exact_fit() {
    let (nominal, actual) = compliant_actual(5);
    let qs = wide_qs(&nominal, 40, 1);
    let Data::Poses(mut ms) = poses(&actual, &qs, None) else {
        unreachable!()
    };
    for m in &mut ms {
        m.tau = actual.gravity_torques(&m.q);
    }
    let data = Data::Poses(ms);
    assert!(data.has_torques());
    let mut massless = nominal.clone();
    massless.mass = None;
    let meas = Measure::new(kinds::POSE, 0);
    let cal = solve(&Estimate::of(&massless), &data, &meas, &with_compliance()).unwrap();
    assert!(cal.converged, "{:?}", cal.status);
    let (got, want) = (
        cal.model.compliance.clone().unwrap(),
        actual.compliance.clone().unwrap(),
    );
    // The loaded joints are those whose measured torque varies: joint 7 turns a tool whose
    // mass is on its axis; joint 1's axis tilts by the actual's mrad errors, so it holds a
    // small varying torque (not 0, as under the nominal's vertical axis).
    let est = estimated(&cal);
    assert_eq!(est, vec![0, 1, 2, 3, 4, 5]);
    for i in 1..6 {
        assert!(
            (got[i] - want[i]).abs() < 1e-6 * want[i],
            "joint {}: {} vs {}",
            i + 1,
            got[i],
            want[i]
        );
    }
    let e = DeviationSummary::from_deviations(&evaluate(&Estimate::of(&cal.model), &data));
    assert!(e.max_pos_m < 1e-9, "{e:?}");
    // Without the torques the massless model cannot load its joints.
    let Data::Poses(mut bare) = data.clone() else {
        unreachable!()
    };
    bare.iter_mut().for_each(|m| m.tau = None);
    let e = solve(
        &Estimate::of(&massless),
        &Data::Poses(bare),
        &meas,
        &with_compliance(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("tau_1"), "{e}");
}
