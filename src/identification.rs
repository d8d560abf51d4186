//! Identification of the local POE model (paper eqs. 5–6, 8–12): the pieces every
//! measurement kind is built from.
//!
//! Per pose, the gross error l = log(T_a T_n⁻¹)^∨ (eq. 5, spatial frame) is linear in the
//! frame perturbations δp_i through the identification Jacobian K (eqs. 6, 12). Only a
//! reduced, identifiable subset of the 6(n+1) components is estimated (see
//! [`ParameterSet`]); a step updates the frames by T_{i-1,i}(0) ← T_{i-1,i}(0) e^{δp̂_i}
//! (eq. 8). The residuals and Jacobians of the measurement kinds and the iterative
//! calibration (eq. 7) are in [`crate::measurement`]; the deviations of eqs. (9)–(11) here.

use crate::lie::{Se3, Twist, rotation_distance};
use crate::model::{JointKind, Model};
use nalgebra::{DMatrix, DVector};

/// Errors of identification and calibration.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CalibError {
    #[error(
        "too few poses: {poses} poses give {rows} equations but the model has {params} identifiable parameters; measure at least {min_poses} poses"
    )]
    TooFewPoses {
        poses: usize,
        rows: usize,
        params: usize,
        min_poses: usize,
    },
    #[error(
        "rank-deficient pose set: the identification Jacobian of {poses} poses has rank {rank}, but {required} is required; add poses that move every joint"
    )]
    RankDeficient {
        rank: usize,
        required: usize,
        poses: usize,
    },
    #[error("pose {pose_id}: {what} is not finite")]
    NonFinite { pose_id: i64, what: String },
    #[error("pose {pose_id}: {got} joint values but the model has {expected} joints")]
    JointCount {
        pose_id: i64,
        got: usize,
        expected: usize,
    },
    #[error("calibration diverged at iteration {iteration}: the pose error became non-finite")]
    Diverged { iteration: usize },
    #[error(
        "rank-deficient: every measured point is on the last joint's axis (within 1 mm), so that joint's motion does not move it and the axis' direction is not identifiable; mount the SMR or markers off the flange axis, or measure 6D poses"
    )]
    PointsOnLastAxis,
    #[error("measurement kind does not fit the data: {0}")]
    KindMismatch(String),
    #[error("cross-validation: {0}")]
    CrossValidation(String),
    #[error(
        "joint compliance needs the bodies' masses, and model {model} has none: import the robot with `poecal model from-urdf` from a URDF with <inertial>s, give a DH table mass_kg and com_* columns, or add body_mass_kg / body_com_m to the model file's joints; or give the joint torques measured at each pose (tau_1 … tau_n columns of the pose table)"
    )]
    NoInertias { model: String },
}

/// Names of the six twist components in (v, ω) order.
pub const COMPONENT_NAMES: [&str; 6] = ["vx", "vy", "vz", "wx", "wy", "wz"];

/// The identifiable parameter set: which components (frame, component) of o = [δp_1 … δp_{n+1}]
/// are estimated.
///
/// Rule: for joint i the components of δp_i (the perturbation of T_{i-1,i}(0), applied just
/// before e^{ŝ_i q_i}) that commute with the joint motion can be pushed into δp_{i+1}, so
/// they are dropped: for a revolute joint, translation along and rotation about local z
/// (vz, wz); for a prismatic joint, all translations and the rotation about z
/// (vx, vy, vz, wz). The tool frame δp_{n+1} keeps all six. That leaves 4R + 2P + 6.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParameterSet {
    /// (frame index 0..=n, component index 0..6), sorted.
    pub columns: Vec<(usize, usize)>,
    pub n_frames: usize,
}

impl ParameterSet {
    /// The reduced identifiable set for `model` (see the type docs).
    pub fn identifiable(model: &Model) -> Self {
        let n = model.n_joints();
        let mut columns = Vec::new();
        for f in 0..=n {
            let dropped: &[usize] = if f < n {
                match model.joints[f].kind {
                    JointKind::Revolute => &[2, 5],
                    JointKind::Prismatic => &[0, 1, 2, 5],
                }
            } else {
                &[]
            };
            for c in 0..6 {
                if !dropped.contains(&c) {
                    columns.push((f, c));
                }
            }
        }
        ParameterSet {
            columns,
            n_frames: n + 1,
        }
    }

    /// All 6(n+1) components (not identifiable; for tests and diagnostics).
    pub fn full(model: &Model) -> Self {
        let n_frames = model.n_joints() + 1;
        ParameterSet {
            columns: (0..n_frames).flat_map(|f| (0..6).map(move |c| (f, c))).collect(),
            n_frames,
        }
    }

    pub fn len(&self) -> usize {
        self.columns.len()
    }

    pub fn is_empty(&self) -> bool {
        self.columns.is_empty()
    }

    /// Human-readable name of column k, e.g. `T_1_2.wx`.
    pub fn column_name(&self, model: &Model, k: usize) -> String {
        let (f, c) = self.columns[k];
        format!("{}.{}", model.frame_names[f], COMPONENT_NAMES[c])
    }
}

/// Gross kinematic error, eq. (5): l = log(T_a T_n⁻¹)^∨ (spatial frame, (v, ω) order).
pub fn gross_error(measured: &Se3, nominal: &Se3) -> Twist {
    (*measured * nominal.inverse()).log()
}

/// Identification Jacobian of one pose, eqs. (6)/(12), restricted to `params`:
/// K = [Ad_{T_{0,1}(0)}, Ad_{T_{0,1}} Ad_{T_{1,2}(0)}, …, Ad_{T_{0,n}} Ad_{T_{n,n+1}(0)}].
/// Block i is Ad of T_{0,i-1}(q) T_{i-1,i}(0), the frame just before joint i.
/// Written row-major into `out` (6 rows × params.len() columns).
pub fn jacobian_into(model: &Model, q: &[f64], params: &ParameterSet, out: &mut [f64]) {
    jacobian_from_fk(&model.fk_unchecked(q), params, out);
}

/// [`jacobian_into`] from a forward-kinematics result already at hand (K depends on q only
/// through the frames T_{0,i-1}(q) T_{i-1,i}(0)).
pub fn jacobian_from_fk(fk: &crate::model::FkResult, params: &ParameterSet, out: &mut [f64]) {
    let m = params.len();
    let mut last_frame = usize::MAX;
    let mut ad = nalgebra::Matrix6::zeros();
    for (k, &(f, c)) in params.columns.iter().enumerate() {
        if f != last_frame {
            ad = fk.frames[f].adjoint();
            last_frame = f;
        }
        for r in 0..6 {
            out[r * m + k] = ad[(r, c)];
        }
    }
}

/// [`jacobian_into`] as a 6 × m matrix.
pub fn jacobian(model: &Model, q: &[f64], params: &ParameterSet) -> DMatrix<f64> {
    let m = params.len();
    let mut buf = vec![0.0; 6 * m];
    jacobian_into(model, q, params, &mut buf);
    DMatrix::from_row_slice(6, m, &buf)
}

/// Applies eq. (8): T_{i-1,i}(0) ← T_{i-1,i}(0) e^{δp̂_i}, with δp scattered from `delta`.
pub fn apply_update(model: &mut Model, params: &ParameterSet, delta: &[f64]) {
    let mut dp = vec![Twist::zeros(); params.n_frames];
    for (k, &(f, c)) in params.columns.iter().enumerate() {
        dp[f][c] += delta[k];
    }
    for (f, d) in dp.iter().enumerate() {
        if d.iter().any(|x| *x != 0.0) {
            model.frames[f] = model.frames[f] * Se3::exp(d);
        }
    }
}

/// One measured pose: joint vector (rad / m), the measured end pose T_0_tool and, from a
/// torque-sensing arm, the joint torques measured with it (N·m / N; `tau_{i}` columns).
#[derive(Clone, Debug, PartialEq)]
pub struct Measurement {
    pub pose_id: i64,
    pub q: Vec<f64>,
    pub t_meas: Se3,
    /// Measured joint torques, which load a compliant model instead of τ_g(q).
    pub tau: Option<Vec<f64>>,
}

/// Position and orientation deviation between an actual and a model pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseDeviation {
    /// ‖P_a − P_c‖ (m).
    pub pos_m: f64,
    /// ‖log(R_aᵀ R_c)‖ (rad).
    pub rot_rad: f64,
}

/// Per-pose deviation, eqs. (10)–(11) (the paper's eq. (11) has a stray log; the position
/// deviation is the Euclidean distance).
pub fn deviation(actual: &Se3, model_pose: &Se3) -> PoseDeviation {
    PoseDeviation {
        pos_m: (actual.trans - model_pose.trans).norm(),
        rot_rad: rotation_distance(&actual.rot, &model_pose.rot),
    }
}

/// Mean, RMS and max of position and orientation deviations over a pose set (eqs. 9–11).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct DeviationSummary {
    pub n_poses: usize,
    pub mean_pos_m: f64,
    pub rms_pos_m: f64,
    pub max_pos_m: f64,
    pub mean_rot_rad: f64,
    pub rms_rot_rad: f64,
    pub max_rot_rad: f64,
}

impl DeviationSummary {
    pub fn from_deviations(d: &[PoseDeviation]) -> Self {
        let n = d.len().max(1) as f64;
        let mut s = DeviationSummary {
            n_poses: d.len(),
            ..Default::default()
        };
        for x in d {
            s.mean_pos_m += x.pos_m / n;
            s.rms_pos_m += x.pos_m * x.pos_m / n;
            s.max_pos_m = s.max_pos_m.max(x.pos_m);
            s.mean_rot_rad += x.rot_rad / n;
            s.rms_rot_rad += x.rot_rad * x.rot_rad / n;
            s.max_rot_rad = s.max_rot_rad.max(x.rot_rad);
        }
        s.rms_pos_m = s.rms_pos_m.sqrt();
        s.rms_rot_rad = s.rms_rot_rad.sqrt();
        // Points measure no orientation (NaN): then none of the orientation figures exist.
        if d.iter().any(|x| x.rot_rad.is_nan()) {
            s.max_rot_rad = f64::NAN;
        }
        s
    }
}

/// Checks a pose list against a model: joint counts and finiteness.
pub fn validate_measurements(model: &Model, poses: &[Measurement]) -> Result<(), CalibError> {
    for p in poses {
        if p.q.len() != model.n_joints() {
            return Err(CalibError::JointCount {
                pose_id: p.pose_id,
                got: p.q.len(),
                expected: model.n_joints(),
            });
        }
        if p.q.iter().any(|x| !x.is_finite()) {
            return Err(CalibError::NonFinite {
                pose_id: p.pose_id,
                what: "a joint value".into(),
            });
        }
        if p.t_meas
            .trans
            .iter()
            .chain(p.t_meas.rot.iter())
            .any(|x| !x.is_finite())
        {
            return Err(CalibError::NonFinite {
                pose_id: p.pose_id,
                what: "the measured pose".into(),
            });
        }
    }
    Ok(())
}

/// Rank and condition number of a matrix from its singular values.
pub fn rank_and_condition(sv: &DVector<f64>, rel_tol: f64) -> (usize, f64) {
    let max = sv.iter().cloned().fold(0.0, f64::max);
    let rank = sv.iter().filter(|s| **s > rel_tol * max).count();
    let min = sv.iter().cloned().fold(f64::INFINITY, f64::min);
    (rank, if min > 0.0 { max / min } else { f64::INFINITY })
}

/// Rank and condition number of the stacked reduced Jacobian of a pose set.
pub fn identifiability(model: &Model, qs: &[Vec<f64>], params: &ParameterSet, rel_tol: f64) -> (usize, f64) {
    let m = params.len();
    let mut a = DMatrix::zeros(6 * qs.len(), m);
    let mut buf = vec![0.0; 6 * m];
    for (j, q) in qs.iter().enumerate() {
        jacobian_into(model, q, params, &mut buf);
        for r in 0..6 {
            for k in 0..m {
                a[(6 * j + r, k)] = buf[r * m + k];
            }
        }
    }
    let sv = a.singular_values();
    rank_and_condition(&sv, rel_tol)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::sim;
    use crate::testkit::pa10;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn jacobian_matches_finite_differences_of_fk() {
        let model = pa10();
        let params = ParameterSet::full(&model);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let home = sim::paper_home_pose();
        for _ in 0..5 {
            let q = sim::random_joints_near(&mut rng, &model, &home, 15f64.to_radians());
            let k = jacobian(&model, &q, &params);
            let t0 = model.fk_unchecked(&q).end;
            let h = 1e-6;
            for col in 0..params.len() {
                let mut d = vec![0.0; params.len()];
                d[col] = h;
                let mut plus = model.clone();
                apply_update(&mut plus, &params, &d);
                d[col] = -h;
                let mut minus = model.clone();
                apply_update(&mut minus, &params, &d);
                // l(±h) = log(T(±h) T0⁻¹); central difference approximates column `col`.
                let lp = gross_error(&plus.fk_unchecked(&q).end, &t0);
                let lm = gross_error(&minus.fk_unchecked(&q).end, &t0);
                let fd = (lp - lm) / (2.0 * h);
                for r in 0..6 {
                    assert!(
                        (fd[r] - k[(r, col)]).abs() < 1e-8,
                        "K[{r},{col}] = {} but finite difference {}",
                        k[(r, col)],
                        fd[r]
                    );
                }
            }
        }
    }

    fn random_qs(model: &Model, n: usize, seed: u64) -> Vec<Vec<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let home = sim::paper_home_pose();
        (0..n)
            .map(|_| sim::random_joints_near(&mut rng, model, &home, 15f64.to_radians()))
            .collect()
    }

    #[test]
    fn reduced_set_is_exactly_identifiable() {
        let model = pa10();
        let qs = random_qs(&model, 60, 11);
        let full = ParameterSet::full(&model);
        let (rank_full, _) = identifiability(&model, &qs, &full, 1e-10);
        assert_eq!(full.len(), 48);
        assert_eq!(rank_full, 34, "full K must have rank 4R + 2P + 6 = 34");
        let reduced = ParameterSet::identifiable(&model);
        assert_eq!(reduced.len(), 34);
        let (rank, cond) = identifiability(&model, &qs, &reduced, 1e-10);
        assert_eq!(rank, 34, "reduced K must have full column rank");
        assert!(cond.is_finite() && cond < 1e6, "condition number {cond}");
        // The easy mistake: drop vz, wz from δp_{i+1} (frame after the joint) instead.
        let mut wrong = ParameterSet::full(&model);
        wrong
            .columns
            .retain(|&(f, c)| !((1..=7).contains(&f) && (c == 2 || c == 5)));
        assert_eq!(wrong.len(), 34);
        let (rank_wrong, _) = identifiability(&model, &qs, &wrong, 1e-10);
        assert_eq!(rank_wrong, 32, "dropping from δp_(i+1) loses two directions");
    }

    #[test]
    fn prismatic_joint_drops_four_components() {
        let text = include_str!("../datasets/models/pa10.toml").replacen(
            "name = \"E2\"\nkind = \"revolute\"\nlimits_deg = [-255, 255]",
            "name = \"E2\"\nkind = \"prismatic\"\nlimits_m = [-0.5, 0.5]",
            1,
        );
        let model = Model::from_toml_str(&text, "pa10-p").unwrap();
        assert_eq!(model.joints[4].kind, JointKind::Prismatic);
        let reduced = ParameterSet::identifiable(&model);
        assert_eq!(reduced.len(), 4 * 6 + 2 + 6);
        let (rank_full, _) = identifiability(
            &model,
            &random_qs(&model, 60, 5),
            &ParameterSet::full(&model),
            1e-10,
        );
        assert_eq!(rank_full, reduced.len());
        let (rank, _) = identifiability(&model, &random_qs(&model, 60, 5), &reduced, 1e-10);
        assert_eq!(rank, reduced.len());
    }
}
