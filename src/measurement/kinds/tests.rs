//! Tests of the kinds: every registered kind's Jacobian against finite differences of its
//! residual, names, and the point deviation.

use super::*;
use crate::sim;
use crate::testkit::pa10;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The prediction of one pose as a measurement (what a perfect sensor reads).
fn predict(est: &Estimate, q: &[f64], n: usize) -> (Se3, Vec<Option<Vector3<f64>>>) {
    let end = est.fk(q).end;
    let pts = (0..n).map(|j| Some(marker_position(est, &end, j))).collect();
    (end, pts)
}

/// Central differences of `kind`'s residual against −J (r = measured − predicted), at the
/// estimate's own prediction (zero residual) and, with several points, one unseen; for
/// three markers when the kind reads points.
pub(super) fn check_finite_differences(kind: MeasurementKind) {
    check_finite_differences_of(kind, false);
    check_finite_differences_of(kind, true);
}

/// [`check_finite_differences`] of a rigid PA-10, or of one with point masses and joint
/// compliances (then with a compliance column per loaded joint, the torques held).
fn check_finite_differences_of(kind: MeasurementKind, compliant: bool) {
    let model = if compliant {
        let mut m = crate::testkit::pa10_with_mass();
        m.compliance = Some((0..7).map(|i| 2e-4 * (i + 1) as f64).collect());
        m
    } else {
        pa10()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let home = sim::paper_home_pose();
    let offsets = [
        Vector3::new(0.05, 0.0, 0.02),
        Vector3::new(-0.03, 0.04, 0.0),
        Vector3::new(0.0, -0.06, 0.03),
    ];
    let meas = Measure::new(kind, 3).weighted(1.0, 0.5);
    let n_off = if kind.estimates_offsets() {
        meas.n_markers
    } else {
        0
    };
    let mut unk = Unknowns::full(&model, n_off);
    if compliant {
        unk.compliance = vec![1, 2, 3, 4, 5, 6];
    }
    let mut est = Estimate::of(&model).with_frozen_torques();
    if kind.estimates_offsets() {
        est.offsets = offsets[..n_off].to_vec();
    }
    for _ in 0..3 {
        let q = sim::random_joints_near(&mut rng, &model, &home, 15f64.to_radians());
        let (t, mut pts) = predict(&est, &q, meas.n_markers);
        if pts.len() > 1 {
            pts[1] = None;
        }
        let obs = match kind.shape() {
            Shape::Poses => Observed::Pose(&t),
            Shape::Points => Observed::Points(&pts),
        };
        let (rows, m) = (meas.rows(), unk.len());
        let mut j = vec![0.0; rows * m];
        let (fk, tau) = est.fk_loaded(&q, None);
        meas.jacobian_into(
            &est,
            &fk,
            tau.as_deref(),
            Some(&pts),
            &unk,
            &mut Vec::new(),
            &mut j,
        );
        let h = 1e-6;
        for col in 0..m {
            let mut rs = [vec![0.0; rows], vec![0.0; rows]];
            for (s, r) in [h, -h].iter().zip(rs.iter_mut()) {
                let mut d = vec![0.0; m];
                d[col] = *s;
                let mut e = est.clone();
                unk.apply(&mut e, &d);
                meas.residual_into(&e, &e.fk(&q), obs, r);
            }
            for r in 0..rows {
                let fd = (rs[1][r] - rs[0][r]) / (2.0 * h);
                let jr = j[r * m + col];
                assert!(
                    (fd - jr).abs() < 1e-7 * (1.0 + jr.abs()),
                    "{kind} (compliant: {compliant}): J[{r},{col}] = {jr} but finite difference {fd}"
                );
            }
        }
    }
}

#[test]
fn every_jacobian_matches_finite_differences_of_its_residual() {
    for kind in registered() {
        check_finite_differences(kind);
    }
}

#[test]
fn kinds_parse_by_name_and_list_the_registry_in_errors() {
    for kind in BUILTIN {
        assert_eq!(kind.name().parse::<MeasurementKind>(), Ok(kind));
        assert_eq!(kind.to_string(), kind.name());
    }
    let e = "posee".parse::<MeasurementKind>().unwrap_err().to_string();
    assert!(
        e.starts_with("unknown measurement kind 'posee': use pose, pose_twist, point")
            && e.contains("markers"),
        "{e}"
    );
}

#[test]
fn point_deviation_is_the_mean_distance_over_seen_markers() {
    let model = pa10();
    let q = sim::paper_home_pose();
    let est = Estimate {
        model: model.clone(),
        torques: None,
        offsets: vec![Vector3::zeros(), Vector3::new(0.1, 0.0, 0.0)],
    };
    let fk = model.fk_unchecked(&q);
    let p0 = fk.end.trans + Vector3::new(0.003, 0.0, 0.0);
    let d = deviation_of(&est, &fk, Observed::Points(&[Some(p0), None]));
    assert!((d.pos_m - 0.003).abs() < 1e-12 && d.rot_rad.is_nan());
}
