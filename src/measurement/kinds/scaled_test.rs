//! A measurement kind defined in a test: `point_mm`, one point per pose whose residual is
//! in millimetres (r = 1000 (p_a − p_n), J = 1000 [I, −p̂_n] K). Adding it takes this file
//! and the one `mod` line in [`super`]: it registers itself, parses by name, passes the
//! finite-difference test, and the solver — which knows nothing of it — reaches the same
//! calibration as with `point` (a uniform scale of r and J leaves the least-squares
//! solution where it was).

use super::{
    Kind, MeasurementKind, Observed, POINT, Registration, Shape, marker_position, point_block, register,
};
use crate::measurement::{CalibOptions, Data, Estimate, Measure, PointPose, PointSet, Unknowns, solve};
use crate::model::FkResult;
use crate::sim;
use crate::testkit::pa10;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Millimetres per metre.
const MM: f64 = 1e3;

struct PointMm;

impl Kind for PointMm {
    fn name(&self) -> &'static str {
        "point_mm"
    }

    fn shape(&self) -> Shape {
        Shape::Points
    }

    fn points_per_pose(&self, _: usize) -> usize {
        1
    }

    fn is_position_row(&self, _: usize) -> bool {
        true
    }

    fn identifies_tool_component(&self, c: usize) -> bool {
        c < 3
    }

    fn registration(&self) -> Registration {
        Registration::Points
    }

    fn residual_into(&self, meas: &Measure, est: &Estimate, fk: &FkResult, obs: Observed, out: &mut [f64]) {
        out.fill(0.0);
        if let Observed::Points([Some(p), ..]) = obs {
            let d = p - marker_position(est, &fk.end, 0);
            for a in 0..3 {
                out[a] = MM * meas.weight_position * d[a];
            }
        }
    }

    fn jacobian_into(
        &self,
        meas: &Measure,
        est: &Estimate,
        fk: &FkResult,
        k: &[f64],
        _: Option<&[Option<Vector3<f64>>]>,
        unk: &Unknowns,
        out: &mut [f64],
    ) {
        out.fill(0.0);
        point_block(est, fk, k, unk, 0, MM * meas.weight_position, out);
    }
}

fn point_mm() -> MeasurementKind {
    register(&PointMm)
}

#[test]
fn a_kind_defined_in_a_test_registers_parses_and_differentiates() {
    let kind = point_mm();
    assert_eq!("point_mm".parse::<MeasurementKind>(), Ok(kind));
    assert!(super::names().ends_with("point_mm"), "{}", super::names());
    assert_eq!(register(&PointMm), kind, "registering twice keeps one kind");
    super::tests::check_finite_differences(kind);
}

#[test]
fn the_solver_calibrates_with_a_kind_defined_in_a_test() {
    let kind = point_mm();
    let nominal = pa10();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let actual = sim::perturb_model(&nominal, &mut rng, &sim::ErrorProfile::default());
    let home = sim::paper_home_pose();
    let smr = Vector3::new(0.08, 0.0, 0.02);
    let poses: Vec<PointPose> = (0..40)
        .map(|i| {
            let q = sim::random_joints_near(&mut rng, &nominal, &home, 30f64.to_radians());
            let p = actual.fk_unchecked(&q).end.transform_point(&smr);
            PointPose {
                pose_id: i,
                q,
                points: vec![Some(p)],
                tau: None,
            }
        })
        .collect();
    let data = Data::Points(PointSet {
        markers: vec![1],
        poses,
    });
    let mut start = Estimate::of(&nominal);
    let n = nominal.n_joints();
    start.model.frames[n] = start.model.frames[n] * crate::lie::Se3::from_translation(smr);
    let opts = CalibOptions {
        max_iterations: 30,
        ..CalibOptions::default()
    };
    let mm = solve(&start, &data, &Measure::new(kind, 1), &opts).unwrap();
    let m = solve(&start, &data, &Measure::new(POINT, 1), &opts).unwrap();
    assert!(mm.converged && m.converged);
    assert_eq!(mm.parameters.len(), m.parameters.len());
    let before = crate::measurement::evaluate(&start, &data);
    let after = crate::measurement::evaluate(&Estimate::of(&mm.model), &data);
    let mean =
        |d: &[crate::identification::PoseDeviation]| d.iter().map(|x| x.pos_m).sum::<f64>() / d.len() as f64;
    assert!(
        mean(&after) < 1e-3 * mean(&before),
        "{} -> {} m",
        mean(&before),
        mean(&after)
    );
    for q in data.qs() {
        let (a, b) = (mm.model.fk_unchecked(&q).end, m.model.fk_unchecked(&q).end);
        let d = (a.transform_point(&Vector3::zeros()) - b.transform_point(&Vector3::zeros())).norm();
        assert!(d < 1e-8, "point_mm and point disagree by {d} m");
    }
}
