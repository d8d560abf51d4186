use super::*;
use crate::identification::DeviationSummary;
use crate::measurement::{self, CalibOptions};

fn pa10() -> Model {
    Model::from_toml_str(include_str!("../../../datasets/models/pa10.toml"), "pa10").unwrap()
}

fn small(format: Sensor) -> SessionConfig {
    SessionConfig {
        n_poses: 80,
        tracker_format: format,
        ..SessionConfig::default()
    }
}

#[test]
fn same_seed_same_session() {
    let m = pa10();
    let a = simulate(&m, &small(Sensor::Tmac)).unwrap();
    let b = simulate(&m, &small(Sensor::Tmac)).unwrap();
    assert_eq!(a.joint_q, b.joint_q);
    assert_eq!(a.tracker, b.tracker);
    assert_eq!(a.dwells, b.dwells);
    let c = simulate(
        &m,
        &SessionConfig {
            seed: 2,
            ..small(Sensor::Tmac)
        },
    )
    .unwrap();
    assert_ne!(a.dwells[0].q_cmd, c.dwells[0].q_cmd);
}

#[test]
fn tracker_samples_match_truth_within_noise() {
    let m = pa10();
    let cfg = small(Sensor::Tmac);
    let s = simulate(&m, &cfg).unwrap();
    let offset = cfg.clock_offset_ms * 1e-3;
    let drift = cfg.clock_drift_ppm * 1e-6;
    let mut checked = 0;
    let mut sum_sq = 0.0;
    for d in &s.dwells {
        // Samples well inside the dwell (after settling), mapped to the controller clock.
        let (a, b) = (d.t_start_ns as f64 * 1e-9 + 0.5, d.t_end_ns as f64 * 1e-9 - 0.05);
        for smp in &s.tracker {
            let t = (smp.time_s - offset) / (1.0 + drift);
            if t < a || t > b || s.outliers.contains(&smp.time_s) {
                continue;
            }
            if let Some(p) = &smp.pose {
                let e = (p.trans - d.t_tracker_tool.trans).norm();
                sum_sq += e * e;
                checked += 1;
                assert!(e < 2e-4, "sample {e} m from the true dwell pose");
                assert!(crate::lie::rotation_distance(&p.rot, &d.t_tracker_tool.rot) < 1e-3);
            }
        }
    }
    assert!(checked > 500, "{checked}");
    // ≈ √3 · (15 + 6·d) µm with d ≈ 3 m: about 57 µm RMS in 3D.
    let rms = (sum_sq / checked as f64).sqrt();
    assert!(rms > 3e-5 && rms < 9e-5, "RMS tracker error {rms}");
    assert!(!s.dropouts.is_empty());
    assert!(s.tracker.iter().any(|x| x.status == 1 && x.pose.is_none()));
}

#[test]
fn smr_nest_keeps_its_shape() {
    let m = pa10();
    let s = simulate(&m, &small(Sensor::Smr3)).unwrap();
    let cfg = small(Sensor::Smr3);
    let d12 = {
        let a = cfg.smr_nest_mm[0];
        let b = cfg.smr_nest_mm[1];
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt() * 1e-3
    };
    let mut n = 0;
    for smp in &s.tracker {
        if let Some(p) = &smp.points
            && !s.outliers.contains(&smp.time_s)
        {
            assert!(((p[0].unwrap() - p[1].unwrap()).norm() - d12).abs() < 4e-4);
            n += 1;
        }
    }
    assert!(n > 1000);
}

/// The default profile gives a paper-like pre-calibration error, and calibrating on the
/// true dwell poses (bypassing ingest) leaves only the unmodelled floor.
#[test]
fn error_profile_and_calibration_floor() {
    let m = pa10();
    let cfg = SessionConfig {
        n_poses: 110,
        ..SessionConfig::default()
    };
    let s = simulate(&m, &cfg).unwrap();
    let meas = s.truth_measurements();
    let (cal, ver) = meas.split_at(50);
    let before = DeviationSummary::from_deviations(&crate::measurement::evaluate(
        &crate::measurement::Estimate::of(&m),
        &crate::measurement::Data::Poses(ver.to_vec()),
    ));
    assert!(
        before.mean_pos_m > 0.006 && before.mean_pos_m < 0.02,
        "{before:?}"
    );
    assert!(
        before.mean_rot_rad > 0.03 && before.mean_rot_rad < 0.12,
        "{before:?}"
    );
    let c = measurement::calibrate(&m, cal, &CalibOptions::default()).unwrap();
    let after = DeviationSummary::from_deviations(&crate::measurement::evaluate(
        &crate::measurement::Estimate::of(&c.model),
        &crate::measurement::Data::Poses(ver.to_vec()),
    ));
    // Compliance is not a geometric error: a floor remains, far below the start.
    assert!(after.mean_pos_m < 0.05 * before.mean_pos_m, "{after:?}");
    assert!(after.mean_pos_m > 1e-6, "the floor should not be zero: {after:?}");
    // Without compliance the same calibration is exact.
    let exact = simulate(
        &m,
        &SessionConfig {
            compliance_rad_per_nm: 0.0,
            ..cfg
        },
    )
    .unwrap();
    let meas = exact.truth_measurements();
    let c = measurement::calibrate(&m, &meas[..50], &CalibOptions::default()).unwrap();
    let e = DeviationSummary::from_deviations(&crate::measurement::evaluate(
        &crate::measurement::Estimate::of(&c.model),
        &crate::measurement::Data::Poses(meas[50..].to_vec()),
    ));
    assert!(e.max_pos_m < 1e-9, "{e:?}");
}

/// A smr1 / markers sample against the truth: every point within 5σ of its true position,
/// hidden markers exactly during their occlusions.
#[test]
fn point_formats_follow_the_truth() {
    let m = pa10();
    let cfg = SessionConfig {
        n_poses: 40,
        tracker_format: Sensor::Markers,
        markers_mm: vec![[60.0, 0.0, 10.0], [-30.0, 52.0, 10.0], [-30.0, -52.0, 30.0]],
        marker_occlusions_per_min: 10.0,
        ..SessionConfig::default()
    };
    let s = simulate(&m, &cfg).unwrap();
    let offsets = s.point_offsets();
    let (offset, drift) = (cfg.clock_offset_ms * 1e-3, cfg.clock_drift_ppm * 1e-6);
    let (mut hidden, mut checked) = (0, 0);
    for d in &s.dwells {
        let (a, b) = (d.t_start_ns as f64 * 1e-9 + 0.5, d.t_end_ns as f64 * 1e-9 - 0.05);
        for smp in &s.tracker {
            let t = (smp.time_s - offset) / (1.0 + drift);
            if t < a || t > b || s.outliers.contains(&smp.time_s) {
                continue;
            }
            let Some(pts) = &smp.points else { continue };
            for (j, p) in pts.iter().enumerate() {
                let occluded = s.occlusions[j]
                    .iter()
                    .any(|&(x, y)| smp.time_s >= x && smp.time_s < y);
                assert_eq!(p.is_none(), occluded);
                match p {
                    None => hidden += 1,
                    Some(p) => {
                        let e = (p - d.t_tracker_tool.transform_point(&offsets[j])).norm();
                        assert!(e < 5.0 * 0.2e-3 * 3f64.sqrt() + 1e-4, "marker {j}: {e} m");
                        checked += 1;
                    }
                }
            }
        }
    }
    assert!(
        hidden > 20 && checked > 1000,
        "{hidden} hidden, {checked} checked"
    );
    let one = simulate(
        &m,
        &SessionConfig {
            n_poses: 20,
            tracker_format: Sensor::Smr1,
            smr1_offset_mm: [80.0, 0.0, 20.0],
            ..SessionConfig::default()
        },
    )
    .unwrap();
    assert_eq!(one.point_offsets().len(), 1);
    assert!(
        one.tracker
            .iter()
            .all(|x| x.points.as_ref().is_none_or(|p| p.len() == 1))
    );
}

/// An orientation error per dwell: constant within the dwell, about the size asked for, and
/// nothing else of the session changes.
#[test]
fn dwell_orientation_error_changes_only_the_orientations() {
    let m = pa10();
    let base = small(Sensor::Tmac);
    let noisy = SessionConfig {
        tracker_rot_dwell_noise_deg: 0.3,
        ..base.clone()
    };
    let (a, b) = (simulate(&m, &base).unwrap(), simulate(&m, &noisy).unwrap());
    assert_eq!(a.joint_q, b.joint_q);
    let mut angles = Vec::new();
    for (x, y) in a.tracker.iter().zip(&b.tracker) {
        match (&x.pose, &y.pose) {
            (Some(p), Some(q)) => {
                assert_eq!(p.trans, q.trans);
                angles.push(crate::lie::rotation_distance(&p.rot, &q.rot));
            }
            (None, None) => {}
            _ => panic!("a sample appeared or vanished"),
        }
    }
    let mean = angles.iter().sum::<f64>() / angles.len() as f64;
    // |e| of a 3D normal with σ = 0.3° per axis: about 1.6 σ = 0.0083 rad on average.
    assert!(mean > 0.004 && mean < 0.014, "{mean}");
    let e = simulate(
        &m,
        &SessionConfig {
            tracker_rot_noise_deg: 3.0,
            ..base.clone()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("tracker_rot_noise_deg = 3"), "{e}");
    let e = simulate(
        &m,
        &SessionConfig {
            tracker_format: Sensor::Markers,
            ..base
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("markers_mm"), "{e}");
}
