//! Rank tests proving the identifiable set of every kind (see the module docs): the stacked
//! Jacobian of 60 random poses over *all* 6(n+1) frame components (and every offset) has
//! the rank the set claims, and the set itself has full column rank.

use super::*;
use crate::measurement::{Estimate, Measure};
use crate::model::JointKind;
use crate::sim;
use crate::testkit::pa10;
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_qs(model: &Model, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let home = sim::paper_home_pose();
    (0..n)
        .map(|_| sim::random_joints_near(&mut rng, model, &home, 15f64.to_radians()))
        .collect()
}

/// Stacked Jacobian; `seen[p][j]` says whether pose p saw marker j (None: all seen).
fn stacked(
    est: &Estimate,
    meas: &Measure,
    unk: &Unknowns,
    qs: &[Vec<f64>],
    seen: Option<&[Vec<bool>]>,
) -> DMatrix<f64> {
    let (r, m) = (meas.rows(), unk.len());
    let mut data = Vec::with_capacity(r * m * qs.len());
    let mut buf = vec![0.0; r * m];
    let mut k = Vec::new();
    for (p, q) in qs.iter().enumerate() {
        let (fk, tau) = est.fk_loaded(q, None);
        let pts: Vec<Option<Vector3<f64>>> = (0..meas.n_markers.max(1))
            .map(|j| seen.is_none_or(|s| s[p][j]).then(Vector3::zeros))
            .collect();
        meas.jacobian_into(est, &fk, tau.as_deref(), Some(&pts), unk, &mut k, &mut buf);
        data.extend_from_slice(&buf);
    }
    DMatrix::from_row_slice(r * qs.len(), m, &data)
}

/// The model with its tool point moved 60 mm off the flange axis (an SMR on a bracket).
fn off_axis(model: &Model) -> Model {
    let mut m = model.clone();
    let n = m.n_joints();
    m.frames[n] = m.frames[n] * crate::lie::Se3::from_translation(Vector3::new(0.06, 0.02, 0.0));
    m
}

fn rank(a: &DMatrix<f64>) -> usize {
    let sv = a.singular_values();
    let max = sv.iter().cloned().fold(0.0, f64::max);
    sv.iter().filter(|s| **s > 1e-10 * max).count()
}

fn markers_est(model: &Model, offsets_mm: &[[f64; 3]]) -> Estimate {
    Estimate {
        model: model.clone(),
        torques: None,
        offsets: offsets_mm
            .iter()
            .map(|m| Vector3::new(m[0], m[1], m[2]) * 1e-3)
            .collect(),
    }
}

#[test]
fn six_d_kinds_identify_4r_2p_6() {
    let model = pa10();
    let qs = random_qs(&model, 60, 11);
    for kind in [
        crate::measurement::kinds::POSE,
        crate::measurement::kinds::POSE_TWIST,
    ] {
        let meas = Measure::new(kind, 0);
        let est = Estimate::of(&model);
        assert_eq!(
            rank(&stacked(&est, &meas, &Unknowns::full(&model, 0), &qs, None)),
            34,
            "{kind}"
        );
        let set = meas.unknowns(&model);
        assert_eq!(set.len(), 4 * 7 + 6);
        assert_eq!(rank(&stacked(&est, &meas, &set, &qs, None)), 34, "{kind}");
    }
}

#[test]
fn point_identifies_4r_2p_3_and_the_6d_rule_is_rank_deficient() {
    let model = pa10();
    let qs = random_qs(&model, 60, 12);
    let meas = Measure::new(crate::measurement::kinds::POINT, 1);
    // The nominal tool point is on the last joint's axis (170 mm along the flange z): turning
    // joint 7 does not move it, so its axis direction is lost too — two more components.
    let on_axis = Estimate::of(&model);
    assert_eq!(
        rank(&stacked(&on_axis, &meas, &Unknowns::full(&model, 0), &qs, None)),
        29
    );
    let est = Estimate::of(&off_axis(&model));
    let full = rank(&stacked(&est, &meas, &Unknowns::full(&model, 0), &qs, None));
    assert_eq!(full, 4 * 7 + 3, "the point Jacobian over all 48 components");
    assert!(on_last_axis(&model, &[], 1e-3) && !on_last_axis(&off_axis(&model), &[], 1e-3));
    let set = meas.unknowns(&model);
    assert_eq!(set.len(), 31);
    assert_eq!(
        rank(&stacked(&est, &meas, &set, &qs, None)),
        31,
        "point set: full column rank"
    );
    assert_eq!(set.dropped(&model).len(), 48 - 31);
    assert!(set.dropped(&model).contains(&"T_7_8.wx".to_string()));
    // The 6D rule applied to points: 34 columns, rank 31 (the tool frame's ω is invisible).
    let six = Measure::new(crate::measurement::kinds::POSE, 0).unknowns(&model);
    assert_eq!(rank(&stacked(&est, &meas, &six, &qs, None)), 31);
    // A prismatic joint: 4·6 + 2 + 3.
    let text = include_str!("../../../datasets/models/pa10.toml").replacen(
        "name = \"E2\"\nkind = \"revolute\"\nlimits_deg = [-255, 255]",
        "name = \"E2\"\nkind = \"prismatic\"\nlimits_m = [-0.5, 0.5]",
        1,
    );
    let pm = Model::from_toml_str(&text, "pa10-p").unwrap();
    assert_eq!(pm.joints[4].kind, JointKind::Prismatic);
    let qs = random_qs(&pm, 60, 13);
    let est = Estimate::of(&off_axis(&pm));
    assert_eq!(
        rank(&stacked(&est, &meas, &Unknowns::full(&pm, 0), &qs, None)),
        29
    );
    let set = meas.unknowns(&pm);
    assert_eq!(
        (set.len(), rank(&stacked(&est, &meas, &set, &qs, None))),
        (29, 29)
    );
}

/// Layouts (mm in the tool frame), with the rank of the tool frame when the layout is known.
const LAYOUTS: [(&str, &[[f64; 3]], usize); 5] = [
    ("one marker", &[[40.0, 10.0, 30.0]], 3),
    ("two markers", &[[40.0, 0.0, 30.0], [-30.0, 20.0, 10.0]], 5),
    (
        "three collinear",
        &[[0.0, 0.0, 0.0], [50.0, 20.0, 10.0], [100.0, 40.0, 20.0]],
        5,
    ),
    (
        "three general",
        &[[50.0, 0.0, 0.0], [-25.0, 43.3, 0.0], [-25.0, -43.3, 10.0]],
        6,
    ),
    (
        "four general",
        &[
            [60.0, 0.0, 20.0],
            [-20.0, 50.0, 0.0],
            [-20.0, -50.0, 0.0],
            [0.0, 0.0, 80.0],
        ],
        6,
    ),
];

#[test]
fn markers_identify_4r_2p_3k_for_every_layout() {
    let model = pa10();
    let qs = random_qs(&model, 60, 14);
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    for (name, layout, _) in LAYOUTS {
        let k = layout.len();
        let est = markers_est(&model, layout);
        let meas = Measure::new(crate::measurement::kinds::MARKERS, k);
        // Every marker seen everywhere, and each marker missing in about 30 % of the poses.
        let all = vec![vec![true; k]; qs.len()];
        let gaps: Vec<Vec<bool>> = (0..qs.len())
            .map(|p| {
                (0..k)
                    .map(|j| p == j || rng.random_range(0.0..1.0) > 0.3)
                    .collect()
            })
            .collect();
        for seen in [&all, &gaps] {
            let full = rank(&stacked(&est, &meas, &Unknowns::full(&model, k), &qs, Some(seen)));
            assert_eq!(full, 28 + 3 * k, "{name}: all frame components and offsets");
            let set = meas.unknowns(&model);
            assert_eq!(set.len(), 28 + 3 * k);
            assert_eq!(
                rank(&stacked(&est, &meas, &set, &qs, Some(seen))),
                28 + 3 * k,
                "{name}"
            );
        }
    }
}

#[test]
fn the_layout_decides_the_tool_frame() {
    let model = pa10();
    let qs = random_qs(&model, 60, 16);
    for (name, layout, tool) in LAYOUTS {
        let k = layout.len();
        let est = markers_est(&model, layout);
        let meas = Measure::new(crate::measurement::kinds::MARKERS, k);
        // Offsets known (held), the tool frame's six components estimated.
        let mut frames = ParameterSet::identifiable(&model);
        frames.columns.retain(|&(f, _)| f != 7);
        frames.columns.extend((0..6).map(|c| (7, c)));
        let unk = Unknowns {
            frames,
            compliance: Vec::new(),
            n_markers: 0,
        };
        assert_eq!(rank(&stacked(&est, &meas, &unk, &qs, None)), 28 + tool, "{name}");
        assert_eq!(tool_components_identified(&est.offsets, 1e-6), tool, "{name}");
    }
    assert_eq!(tool_components_identified(&[], 1e-6), 0);
    let same = [Vector3::new(0.1, 0.0, 0.0); 3];
    assert_eq!(
        tool_components_identified(&same, 1e-6),
        3,
        "coincident markers are one"
    );
}

#[test]
fn a_marker_seen_once_says_nothing_and_one_never_seen_breaks_the_rank() {
    let model = pa10();
    let qs = random_qs(&model, 40, 17);
    let layout = &LAYOUTS[3].1;
    let est = markers_est(&model, layout);
    let meas = Measure::new(crate::measurement::kinds::MARKERS, 3);
    let set = meas.unknowns(&model);
    // Marker 3 only in pose 0: rank still full, but its rows add exactly its own 3 columns.
    let once: Vec<Vec<bool>> = (0..qs.len()).map(|p| vec![true, true, p == 0]).collect();
    let without: Vec<Vec<bool>> = (0..qs.len()).map(|_| vec![true, true, false]).collect();
    let r_once = rank(&stacked(&est, &meas, &set, &qs, Some(&once)));
    let r_without = rank(&stacked(&est, &meas, &set, &qs, Some(&without)));
    assert_eq!(r_once, set.len());
    assert_eq!(
        r_without,
        set.len() - 3,
        "a marker never seen: its 3 columns are zero"
    );
    assert_eq!(r_once - r_without, 3);
}
