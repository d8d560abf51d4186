//! Measurement kinds, in the manner of kalibr: each kind of sensor reading ([`kinds::Kind`],
//! found by name in [`kinds`]' registry) has a dimension, a residual and a Jacobian, all obtained from the identification Jacobian K of eqs. (6)
//! and (12) (the spatial twist of the tool frame, ξ = K δp). Everything downstream —
//! identifiable set ([`unknowns`]), observability blocks, selection, registration
//! ([`register`]), calibration ([`solve`]) and verification — goes through a [`Measure`].
//!
//! | kind | rows per pose | residual r | Jacobian J |
//! |---|---|---|---|
//! | `pose_twist` | 6 | eq. (5): log(T_a T_n⁻¹)^∨ | K |
//! | `pose` | 6 | [p_a − p_n ; log(R_a R_nᵀ)^∨] | [[I, −p̂_n], [0, I]] K |
//! | `point` | 3 | p_a − p_n | [I, −p̂_n] K |
//! | `markers` | 3 per seen marker | p_a,j − T_n m_j | [[I, −p̂_j] K, R_n] |
//!
//! p_n is the model's tool position, p̂ its skew matrix, T_n = T_{0,n+1}(q) the tool frame,
//! m_j marker j's offset in the tool frame. The row weights `weight_position` and
//! `weight_orientation` multiply the position and orientation rows (r and J alike; metres
//! and radians, 1 and 1 by default). J is the derivative of the model's prediction with
//! respect to o = [δp_1 … δp_{n+1}] (eq. 8's update) and the marker offsets; Gauss–Newton
//! solves J δ = r (eq. 7). Math only: no files, no tables.

pub mod cv;
pub mod identifiable;
pub mod kinds;
pub mod markers;
pub mod prior;
pub mod register;
pub mod robust;
pub mod sensor;
pub mod sockets;
pub mod solve;
pub mod uncertainty;
pub mod unknowns;

pub use kinds::{MeasurementKind, Observed, Shape, deviation_of};
pub use sensor::Sensor;
pub use solve::{
    CalibOptions, Calibration, IterationRecord, ParameterEstimate, Solution, SolveOptions, calibrate, solve,
};
pub use unknowns::Unknowns;

use crate::identification::Measurement;
use crate::lie::Se3;
use crate::model::{FkResult, Model};
use nalgebra::Vector3;
use std::sync::Arc;

/// Errors of measurement setup.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MeasurementError {
    #[error("unknown measurement kind '{name}': use {known}")]
    Unknown { name: String, known: String },
}

/// A measurement kind with its row weights and (points, markers) number of points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measure {
    pub kind: MeasurementKind,
    /// Weight of the position rows (1/m).
    pub weight_position: f64,
    /// Weight of the orientation rows (1/rad).
    pub weight_orientation: f64,
    /// Points per pose: 1 for `point`, k for `markers`, 0 for the 6D kinds.
    pub n_markers: usize,
    /// Whether the unknowns include the joints' compliances (a model with inertias; see
    /// [`Unknowns::compliance`]): the observability of a selection that excites gravity.
    pub compliance: bool,
}

impl Measure {
    /// A kind with unit weights; `n_markers` becomes the kind's points per pose
    /// ([`kinds::Kind::points_per_pose`]: 1 for `point`, 0 for 6D kinds).
    pub fn new(kind: MeasurementKind, n_markers: usize) -> Self {
        Measure {
            kind,
            weight_position: 1.0,
            weight_orientation: 1.0,
            n_markers: kind.points_per_pose(n_markers),
            compliance: false,
        }
    }

    /// With the joints' compliances among the unknowns (when the model has inertias).
    pub fn with_compliance(mut self, on: bool) -> Self {
        self.compliance = on;
        self
    }

    /// With row weights.
    pub fn weighted(mut self, position: f64, orientation: f64) -> Self {
        self.weight_position = position;
        self.weight_orientation = orientation;
        self
    }

    /// Rows of one pose's block (unseen markers give zero rows): 6, 3 or 3k.
    pub fn rows(&self) -> usize {
        self.kind.get().rows(self.n_markers)
    }

    /// The estimated quantities of this kind for `model` (the identifiable set; with
    /// [`Measure::compliance`], one compliance per joint loaded in some pose of `qs`).
    pub fn unknowns_at(&self, model: &Model, qs: &[Vec<f64>]) -> Unknowns {
        let mut unk = Unknowns::for_kind(model, self.kind, self.n_markers);
        if self.compliance {
            let qs: Vec<&[f64]> = qs.iter().map(|q| q.as_slice()).collect();
            unk.compliance = model.loaded_joints_of(&qs);
        }
        unk
    }

    /// The geometric unknowns of this kind for `model` (the identifiable set).
    pub fn unknowns(&self, model: &Model) -> Unknowns {
        Unknowns::for_kind(model, self.kind, self.n_markers)
    }
}

/// One pose of a point measurement: joints and the positions of the points it saw (index =
/// marker number in [`PointSet::markers`]; None = not seen), and the joint torques measured
/// with it, if any (as [`Measurement::tau`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PointPose {
    pub pose_id: i64,
    pub q: Vec<f64>,
    pub points: Vec<Option<Vector3<f64>>>,
    pub tau: Option<Vec<f64>>,
}

/// Point measurements: the marker ids (sorted) and, per pose, the points seen.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct PointSet {
    pub markers: Vec<i64>,
    pub poses: Vec<PointPose>,
}

impl PointSet {
    /// How many poses saw each marker.
    pub fn sightings(&self) -> Vec<usize> {
        let mut n = vec![0; self.markers.len()];
        for p in &self.poses {
            for (j, x) in p.points.iter().enumerate() {
                if x.is_some() {
                    n[j] += 1;
                }
            }
        }
        n
    }

    /// The poses whose id is in `ids`, in table order.
    pub fn subset(&self, ids: &std::collections::BTreeSet<i64>) -> PointSet {
        PointSet {
            markers: self.markers.clone(),
            poses: self
                .poses
                .iter()
                .filter(|p| ids.contains(&p.pose_id))
                .cloned()
                .collect(),
        }
    }

    /// Every point mapped by `t` (e.g. tracker → base).
    pub fn transformed(&self, t: &Se3) -> PointSet {
        let mut out = self.clone();
        for p in &mut out.poses {
            for x in p.points.iter_mut().flatten() {
                *x = t.transform_point(x);
            }
        }
        out
    }
}

/// The measurements of a calibration: 6D poses or points.
#[derive(Clone, Debug, PartialEq)]
pub enum Data {
    Poses(Vec<Measurement>),
    Points(PointSet),
}

impl Data {
    pub fn len(&self) -> usize {
        match self {
            Data::Poses(p) => p.len(),
            Data::Points(p) => p.poses.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn pose_id(&self, i: usize) -> i64 {
        match self {
            Data::Poses(p) => p[i].pose_id,
            Data::Points(p) => p.poses[i].pose_id,
        }
    }

    pub fn q(&self, i: usize) -> &[f64] {
        match self {
            Data::Poses(p) => &p[i].q,
            Data::Points(p) => &p.poses[i].q,
        }
    }

    /// The joint torques measured with pose `i` (a table's `tau_{i}` columns), if any.
    pub fn tau(&self, i: usize) -> Option<&[f64]> {
        match self {
            Data::Poses(p) => p[i].tau.as_deref(),
            Data::Points(p) => p.poses[i].tau.as_deref(),
        }
    }

    /// Whether every pose carries measured joint torques (and there is at least one pose).
    pub fn has_torques(&self) -> bool {
        !self.is_empty() && (0..self.len()).all(|i| self.tau(i).is_some())
    }

    pub fn observed(&self, i: usize) -> Observed<'_> {
        match self {
            Data::Poses(p) => Observed::Pose(&p[i].t_meas),
            Data::Points(p) => Observed::Points(&p.poses[i].points),
        }
    }

    /// Joint vectors of every pose.
    pub fn qs(&self) -> Vec<Vec<f64>> {
        (0..self.len()).map(|i| self.q(i).to_vec()).collect()
    }

    /// Number of points per pose (0 for poses).
    pub fn n_markers(&self) -> usize {
        match self {
            Data::Poses(_) => 0,
            Data::Points(p) => p.markers.len(),
        }
    }

    /// The poses whose id is in `ids`.
    pub fn subset(&self, ids: &std::collections::BTreeSet<i64>) -> Data {
        match self {
            Data::Poses(p) => Data::Poses(p.iter().filter(|m| ids.contains(&m.pose_id)).cloned().collect()),
            Data::Points(p) => Data::Points(p.subset(ids)),
        }
    }
}

/// Deviations of the estimate against every pose (eqs. 10–11; 6D poses: position and
/// orientation, points: the mean distance over the points seen).
pub fn evaluate(est: &Estimate, data: &Data) -> Vec<crate::identification::PoseDeviation> {
    (0..data.len())
        .map(|i| deviation_of(est, &est.fk_of(data, i), data.observed(i)))
        .collect()
}

/// The estimated state: the model and, for `markers`, the marker offsets in the tool frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    pub model: Model,
    pub offsets: Vec<Vector3<f64>>,
    /// The model whose gravity torques τ_g(q) load a compliant model's joints
    /// ([`crate::model::compliance`]): the start of a fit, held fixed through it so that τ
    /// does not move with the geometry being fitted. None: `model`'s own.
    pub torques: Option<Arc<Model>>,
}

impl Estimate {
    /// A model without marker offsets.
    pub fn of(model: &Model) -> Self {
        Estimate::new(model.clone(), Vec::new())
    }

    /// A model and its marker offsets, loaded by its own gravity torques.
    pub fn new(model: Model, offsets: Vec<Vector3<f64>>) -> Self {
        Estimate {
            model,
            offsets,
            torques: None,
        }
    }

    /// The torques loading the joints at `q`: None for a rigid model, else the `measured`
    /// ones when given, else τ_g(q) of [`Estimate::torques`] or of the model (None without
    /// inertias).
    pub fn torques_at(&self, q: &[f64], measured: Option<&[f64]>) -> Option<Vec<f64>> {
        self.model.compliance.as_ref()?;
        match measured {
            Some(t) => Some(t.to_vec()),
            None => self.torques.as_deref().unwrap_or(&self.model).gravity_torques(q),
        }
    }

    /// Forward kinematics of pose `q` under load: T(q − c ⊙ τ) (the rigid T(q) without
    /// compliance), and the torques used (`measured`, or τ_g(q): [`Estimate::torques_at`]).
    pub fn fk_loaded(&self, q: &[f64], measured: Option<&[f64]>) -> (FkResult, Option<Vec<f64>>) {
        match self.torques_at(q, measured) {
            None => (self.model.fk_unchecked(q), None),
            Some(tau) => (self.model.fk_loaded(q, Some(&tau)), Some(tau)),
        }
    }

    /// [`Estimate::fk_loaded`] of a joint vector without measured torques.
    pub fn fk(&self, q: &[f64]) -> FkResult {
        self.fk_loaded(q, None).0
    }

    /// [`Estimate::fk_loaded`] of pose `i` of `data`, under its measured torques if any.
    pub fn fk_of(&self, data: &Data, i: usize) -> FkResult {
        self.fk_loaded(data.q(i), data.tau(i)).0
    }

    /// With the torques held at those of the current model, for a compliant model;
    /// unchanged otherwise.
    pub fn with_frozen_torques(mut self) -> Self {
        self.freeze_torques();
        self
    }

    /// Holds the torques at those of the current model (a compliant model only). A fit does
    /// this at each iteration: within one, residual, Jacobian and the cost of every trial
    /// step share the torques, so the Jacobian is exact; over the iterations they follow the
    /// geometry, so the fit ends where the model's own τ_g(q) explains the data.
    pub fn freeze_torques(&mut self) {
        if self.model.compliance.is_some() {
            self.torques = Some(Arc::new(self.model.clone()));
        }
    }
}
