//! Identification and iterative calibration of the local POE model (paper eqs. 5–11).
//!
//! Per pose, the gross error l = log(T_a T_n⁻¹)^∨ (eq. 5, spatial frame) is linear in the
//! frame perturbations δp_i through the identification Jacobian K (eqs. 6, 12). Only a
//! reduced, identifiable subset of the 6(n+1) components is estimated (see
//! [`ParameterSet`]); each least-squares step (eq. 7, solved by SVD) updates the frames by
//! T_{i-1,i}(0) ← T_{i-1,i}(0) e^{δp̂_i} (eq. 8) until the pose error stops changing.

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
    let fk = model.fk_unchecked(q);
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

/// One measured pose: joint vector (rad / m) and the measured end pose T_0_tool.
#[derive(Clone, Debug, PartialEq)]
pub struct Measurement {
    pub pose_id: i64,
    pub q: Vec<f64>,
    pub t_meas: Se3,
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
        s
    }
}

/// Deviations of `model` against measured poses.
pub fn evaluate(model: &Model, poses: &[Measurement]) -> Vec<PoseDeviation> {
    poses
        .iter()
        .map(|p| deviation(&p.t_meas, &model.fk_unchecked(&p.q).end))
        .collect()
}

/// Options of [`calibrate`].
#[derive(Clone, Debug, PartialEq)]
pub struct CalibOptions {
    /// Stop when the mean position (m) and orientation (rad) errors change by less than this.
    pub tolerance: f64,
    /// Maximum number of least-squares iterations.
    pub max_iterations: usize,
    /// Row weight of the three translational rows of every pose (1 = unweighted).
    pub weight_position: f64,
    /// Row weight of the three rotational rows of every pose (1 = unweighted).
    pub weight_orientation: f64,
    /// Singular values below `rank_tolerance · σ_max` count as zero.
    pub rank_tolerance: f64,
}

impl Default for CalibOptions {
    fn default() -> Self {
        CalibOptions {
            tolerance: 1e-9,
            max_iterations: 10,
            weight_position: 1.0,
            weight_orientation: 1.0,
            rank_tolerance: 1e-10,
        }
    }
}

/// One row of the per-iteration record (Fig. 4). Iteration 0 is the starting model.
#[derive(Clone, Debug, PartialEq)]
pub struct IterationRecord {
    pub iteration: usize,
    pub summary: DeviationSummary,
    /// ‖δ‖ of the step that produced this model (0 for iteration 0).
    pub step_norm: f64,
    /// Condition number σ_max/σ_min of the stacked reduced K used for the step (0 for iteration 0).
    pub condition_number: f64,
}

/// One estimated parameter: total correction relative to the starting model and its
/// standard deviation from the residual variance and (KᵀK)⁻¹.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterEstimate {
    pub name: String,
    pub frame: usize,
    pub component: usize,
    /// Component of log(T_start⁻¹ T_calibrated) of this frame, (v, ω) order (m or rad).
    pub value: f64,
    /// Estimated standard deviation (m or rad); NaN when there are no spare equations.
    pub std: f64,
}

/// Result of [`calibrate`].
#[derive(Clone, Debug)]
pub struct Calibration {
    pub model: Model,
    pub iterations: Vec<IterationRecord>,
    pub rank: usize,
    pub n_params: usize,
    pub parameters: Vec<ParameterEstimate>,
    /// Whether the tolerance was reached before `max_iterations`.
    pub converged: bool,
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

/// Builds the stacked weighted system A δ = b over all poses at the current model.
fn stacked_system(
    model: &Model,
    poses: &[Measurement],
    params: &ParameterSet,
    opts: &CalibOptions,
) -> (DMatrix<f64>, DVector<f64>) {
    let m = params.len();
    let mut a = DMatrix::zeros(6 * poses.len(), m);
    let mut b = DVector::zeros(6 * poses.len());
    let mut buf = vec![0.0; 6 * m];
    for (j, p) in poses.iter().enumerate() {
        let fk = model.fk_unchecked(&p.q);
        let l = gross_error(&p.t_meas, &fk.end);
        jacobian_into(model, &p.q, params, &mut buf);
        for r in 0..6 {
            let w = if r < 3 {
                opts.weight_position
            } else {
                opts.weight_orientation
            };
            b[6 * j + r] = w * l[r];
            for k in 0..m {
                a[(6 * j + r, k)] = w * buf[r * m + k];
            }
        }
    }
    (a, b)
}

/// Rank and condition number of a matrix from its singular values.
fn rank_and_condition(sv: &DVector<f64>, rel_tol: f64) -> (usize, f64) {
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

/// Iterative local POE calibration (Fig. 2): solve eq. (7) by SVD, update by eq. (8),
/// repeat until the mean pose errors change by less than `opts.tolerance` or
/// `opts.max_iterations` is reached.
pub fn calibrate(
    start: &Model,
    poses: &[Measurement],
    opts: &CalibOptions,
) -> Result<Calibration, CalibError> {
    validate_measurements(start, poses)?;
    let params = ParameterSet::identifiable(start);
    let m = params.len();
    if 6 * poses.len() < m {
        return Err(CalibError::TooFewPoses {
            poses: poses.len(),
            rows: 6 * poses.len(),
            params: m,
            min_poses: m.div_ceil(6),
        });
    }
    let mut model = start.clone();
    let mut iterations = vec![IterationRecord {
        iteration: 0,
        summary: DeviationSummary::from_deviations(&evaluate(&model, poses)),
        step_norm: 0.0,
        condition_number: 0.0,
    }];
    let mut converged = false;
    let mut rank = 0;
    for it in 1..=opts.max_iterations {
        let (a, b) = stacked_system(&model, poses, &params, opts);
        let svd = a.svd(true, true);
        let (r, cond) = rank_and_condition(&svd.singular_values, opts.rank_tolerance);
        rank = r;
        if r < m {
            return Err(CalibError::RankDeficient {
                rank: r,
                required: m,
                poses: poses.len(),
            });
        }
        let delta = svd
            .solve(&b, 0.0)
            .map_err(|_| CalibError::Diverged { iteration: it })?;
        apply_update(&mut model, &params, delta.as_slice());
        let summary = DeviationSummary::from_deviations(&evaluate(&model, poses));
        if !(summary.mean_pos_m.is_finite() && summary.mean_rot_rad.is_finite()) {
            return Err(CalibError::Diverged { iteration: it });
        }
        let prev = iterations[iterations.len() - 1].summary;
        iterations.push(IterationRecord {
            iteration: it,
            summary,
            step_norm: delta.norm(),
            condition_number: cond,
        });
        let change = (prev.mean_pos_m - summary.mean_pos_m)
            .abs()
            .max((prev.mean_rot_rad - summary.mean_rot_rad).abs());
        if change < opts.tolerance {
            converged = true;
            break;
        }
    }
    let parameters = parameter_estimates(start, &model, poses, &params, opts);
    Ok(Calibration {
        model,
        iterations,
        rank,
        n_params: m,
        parameters,
        converged,
    })
}

/// Totals log(T_start⁻¹ T_cal) per reduced parameter and their standard deviations
/// σ̂ · sqrt(diag((AᵀA)⁻¹)), σ̂² = ‖b − A δ‖² / (rows − m), at the calibrated model.
fn parameter_estimates(
    start: &Model,
    cal: &Model,
    poses: &[Measurement],
    params: &ParameterSet,
    opts: &CalibOptions,
) -> Vec<ParameterEstimate> {
    let (a, b) = stacked_system(cal, poses, params, opts);
    let m = params.len();
    let dof = a.nrows().saturating_sub(m);
    let svd = a.clone().svd(true, true);
    let residual_sq = match svd.solve(&b, 0.0) {
        Ok(d) => (&b - &a * d).norm_squared(),
        Err(_) => f64::NAN,
    };
    let sigma2 = if dof > 0 {
        residual_sq / dof as f64
    } else {
        f64::NAN
    };
    // (AᵀA)⁻¹ = V Σ⁻² Vᵀ
    let var_diag: Vec<f64> = match &svd.v_t {
        Some(vt) => (0..m)
            .map(|k| {
                (0..svd.singular_values.len())
                    .map(|i| {
                        let s = svd.singular_values[i];
                        if s > 0.0 {
                            (vt[(i, k)] / s).powi(2)
                        } else {
                            f64::INFINITY
                        }
                    })
                    .sum()
            })
            .collect(),
        None => vec![f64::NAN; m],
    };
    let totals: Vec<Twist> = start
        .frames
        .iter()
        .zip(&cal.frames)
        .map(|(s, c)| (s.inverse() * *c).log())
        .collect();
    params
        .columns
        .iter()
        .enumerate()
        .map(|(k, &(f, c))| ParameterEstimate {
            name: params.column_name(start, k),
            frame: f,
            component: c,
            value: totals[f][c],
            std: (sigma2 * var_diag[k]).sqrt(),
        })
        .collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::sim;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    pub(crate) fn pa10() -> Model {
        Model::from_toml_str(include_str!("../datasets/models/pa10.toml"), "pa10").unwrap()
    }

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

    fn measure(actual: &Model, qs: &[Vec<f64>]) -> Vec<Measurement> {
        qs.iter()
            .enumerate()
            .map(|(i, q)| Measurement {
                pose_id: i as i64,
                q: q.clone(),
                t_meas: actual.fk_unchecked(q).end,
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
        let before = DeviationSummary::from_deviations(&evaluate(&nominal, &ver_poses));
        assert!(before.mean_pos_m > 1e-3, "perturbation too small: {before:?}");
        let cal = calibrate(&nominal, &cal_poses, &CalibOptions::default()).unwrap();
        assert!(cal.converged);
        assert!(
            cal.iterations.len() - 1 <= 5,
            "took {} iterations",
            cal.iterations.len() - 1
        );
        assert_eq!(cal.rank, 34);
        let after = DeviationSummary::from_deviations(&evaluate(&cal.model, &ver_poses));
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
        let after = DeviationSummary::from_deviations(&evaluate(&cal.model, &ver_poses));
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
}
