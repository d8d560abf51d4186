//! The measurement-kind trait and its registry (the table in [`super`]'s docs), in the
//! manner of the stage kinds: each kind ([`Kind`]) owns its rows per pose, its residual and
//! Jacobian from the identification Jacobian K of eqs. (6)/(12), its identifiable set (which
//! tool-frame components it sees, whether it estimates marker offsets), which of its rows
//! are position rows, its registration and its table (6D poses or points). Everything else
//! holds a [`MeasurementKind`], a small `Copy` handle found by name in the registry
//! ([`registered`], [`register`]): the built-in kinds live in [`six`] and [`points`], and a
//! new kind is one file implementing [`Kind`] plus one line registering it.
//!
//! K maps o to the spatial twist ξ = (v, ω) of the tool frame: δT T⁻¹ = ξ̂. A point p fixed
//! to the tool then moves by δp = v + ω × p = [I, −p̂] ξ, and the tool's rotation by ω.
//! J is exact for the position rows; for the orientation rows it is the derivative at zero
//! residual (first order, as Gauss–Newton needs).

pub mod points;
pub mod six;

use super::{Estimate, Measure, MeasurementError, Unknowns};
use crate::identification::{PoseDeviation, deviation, jacobian_from_fk};
use crate::lie::Se3;
use crate::model::FkResult;
use nalgebra::Vector3;
use std::sync::RwLock;

/// What one pose measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Observed<'a> {
    /// A 6D pose (T_0_tool, measurement frame).
    Pose(&'a Se3),
    /// Points by marker number (None: not seen in this pose).
    Points(&'a [Option<Vector3<f64>>]),
}

/// The member of the measurement table family a kind reads: 6D poses (`measured_poses`)
/// or points (`measured_points`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Shape {
    Poses,
    Points,
}

/// How stage `register` fits the measurement frame for a kind (see
/// [`super::register`]): rotation-averaged 6D poses, Umeyama on the 6D poses' positions
/// (the paper pipeline's), or the points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Registration {
    PoseAverage,
    PositionsUmeyama,
    Points,
}

/// One kind of measurement: what it reads, its rows, residual and Jacobian, and what it
/// identifies. Implement it in a file of its own and add it to [`BUILTIN`] (or, for a kind
/// defined outside the crate's kinds, call [`register`]).
pub trait Kind: Send + Sync + 'static {
    /// The name in pipelines and on the command line (`pose`, `point`, …).
    fn name(&self) -> &'static str;

    /// The table it reads.
    fn shape(&self) -> Shape;

    /// Points per pose for a point table of `n_markers` markers (0 for a 6D kind).
    fn points_per_pose(&self, n_markers: usize) -> usize;

    /// Rows of one pose's block for `n_points` points per pose (unseen points give zero
    /// rows).
    fn rows(&self, n_points: usize) -> usize {
        match self.shape() {
            Shape::Poses => 6,
            Shape::Points => 3 * n_points,
        }
    }

    /// Whether row `r` of a pose's block is a position row (m); the others are
    /// orientation rows (rad). The two get separate residual variances.
    fn is_position_row(&self, r: usize) -> bool;

    /// Whether the kind estimates one 3D offset per marker in the tool frame (and then
    /// holds the tool frame, which fixes the gauge).
    fn estimates_offsets(&self) -> bool {
        false
    }

    /// Whether the kind identifies component `c` ((v, ω) order) of the tool frame
    /// ([`super::unknowns`]' docs give the rules).
    fn identifies_tool_component(&self, c: usize) -> bool;

    /// How stage `register` fits the measurement frame.
    fn registration(&self) -> Registration;

    /// Weighted residual of one pose into `out` (`rows` values; zeros for unseen points).
    fn residual_into(&self, meas: &Measure, est: &Estimate, fk: &FkResult, obs: Observed, out: &mut [f64]);

    /// Weighted Jacobian of one pose into `out` (`rows` × `unk.len()`, row-major; zero
    /// rows for unseen points), from K (`k`: 6 × [`Unknowns::k_cols`], row-major: the frame
    /// columns, then the compliance columns; see [`kinematic_jacobian`]).
    #[allow(clippy::too_many_arguments)]
    fn jacobian_into(
        &self,
        meas: &Measure,
        est: &Estimate,
        fk: &FkResult,
        k: &[f64],
        seen: Option<&[Option<Vector3<f64>>]>,
        unk: &Unknowns,
        out: &mut [f64],
    );

    /// Whether row `r` of a pose's block was measured (a row of an unseen point was not).
    fn row_seen(&self, obs: Observed, r: usize) -> bool {
        match obs {
            Observed::Pose(_) => true,
            Observed::Points(p) => p.get(r / 3).is_some_and(|x| x.is_some()),
        }
    }

    /// The 3 × m Jacobian (unweighted) of the position the kind's uncertainty is stated
    /// for: the tool point (the first point, or the tool frame's origin without offsets).
    fn position_jacobian_into(
        &self,
        est: &Estimate,
        fk: &FkResult,
        k: &[f64],
        unk: &Unknowns,
        out: &mut [f64],
    ) {
        out.fill(0.0);
        point_block(est, fk, k, unk, 0, 1.0, out);
    }
}

/// A measurement kind: a `Copy` handle on a registered [`Kind`] (compared and hashed by
/// name; `FromStr`/`Display` by name, as stage parameters need).
#[derive(Clone, Copy)]
pub struct MeasurementKind(&'static dyn Kind);

/// `pose`: 6D pose fitted on position error and orientation error (the default).
pub const POSE: MeasurementKind = MeasurementKind(&six::Pose);
/// `pose_twist`: 6D pose fitted on eq. (5)'s spatial twist (the paper's method).
pub const POSE_TWIST: MeasurementKind = MeasurementKind(&six::PoseTwist);
/// `point`: one point (an SMR or one marker), position only.
pub const POINT: MeasurementKind = MeasurementKind(&points::Point);
/// `markers`: k markers fixed to the tool, each an unknown offset in the tool frame.
pub const MARKERS: MeasurementKind = MeasurementKind(&points::Markers);

/// The built-in kinds, in the order their names are listed.
pub const BUILTIN: [MeasurementKind; 4] = [POSE, POSE_TWIST, POINT, MARKERS];

/// Kinds registered at run time (after the built-ins).
static EXTRA: RwLock<Vec<MeasurementKind>> = RwLock::new(Vec::new());

/// Every registered kind: the built-ins, then those added by [`register`].
pub fn registered() -> Vec<MeasurementKind> {
    let mut all = BUILTIN.to_vec();
    if let Ok(extra) = EXTRA.read() {
        all.extend(extra.iter().copied());
    }
    all
}

/// Adds a kind to the registry (found by name from then on). Registering a name twice
/// returns the kind already there.
pub fn register(kind: &'static dyn Kind) -> MeasurementKind {
    if let Some(k) = registered().into_iter().find(|k| k.name() == kind.name()) {
        return k;
    }
    let k = MeasurementKind(kind);
    if let Ok(mut extra) = EXTRA.write() {
        extra.push(k);
    }
    k
}

/// The registered names as "a, b, c or d" (for help and error text).
pub fn names() -> String {
    let all: Vec<&str> = registered().iter().map(|k| k.name()).collect();
    match all.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        Some((last, _)) => last.to_string(),
        None => String::new(),
    }
}

impl MeasurementKind {
    /// The kind itself.
    pub fn get(self) -> &'static dyn Kind {
        self.0
    }

    pub fn name(self) -> &'static str {
        self.0.name()
    }

    pub fn shape(self) -> Shape {
        self.0.shape()
    }

    /// Whether the kind reads 6D poses (`measured_poses`) rather than points.
    pub fn is_6d(self) -> bool {
        self.0.shape() == Shape::Poses
    }

    /// Whether the kind estimates marker offsets (see [`Kind::estimates_offsets`]).
    pub fn estimates_offsets(self) -> bool {
        self.0.estimates_offsets()
    }

    /// Points per pose for a table of `n_markers` markers (see [`Kind::points_per_pose`]).
    pub fn points_per_pose(self, n_markers: usize) -> usize {
        self.0.points_per_pose(n_markers)
    }

    /// How stage `register` fits the measurement frame.
    pub fn registration(self) -> Registration {
        self.0.registration()
    }
}

/// The default kind for a table's data (6D: `pose`; points: `markers` when the estimate has
/// offsets, else `point`).
pub fn for_data(shape: Shape, with_offsets: bool) -> MeasurementKind {
    match shape {
        Shape::Poses => POSE,
        Shape::Points if with_offsets => MARKERS,
        Shape::Points => POINT,
    }
}

impl Default for MeasurementKind {
    fn default() -> Self {
        POSE
    }
}

impl PartialEq for MeasurementKind {
    fn eq(&self, other: &Self) -> bool {
        self.name() == other.name()
    }
}

impl Eq for MeasurementKind {}

impl std::hash::Hash for MeasurementKind {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.name().hash(state);
    }
}

impl std::fmt::Debug for MeasurementKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "MeasurementKind({})", self.name())
    }
}

impl std::str::FromStr for MeasurementKind {
    type Err = MeasurementError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        registered()
            .into_iter()
            .find(|k| k.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| MeasurementError::Unknown {
                name: s.to_string(),
                known: names(),
            })
    }
}

impl std::fmt::Display for MeasurementKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Where marker j is for the estimate: T_n m_j, or the tool origin without offsets (`point`).
pub fn marker_position(est: &Estimate, end: &Se3, j: usize) -> Vector3<f64> {
    match est.offsets.get(j) {
        Some(m) => end.transform_point(m),
        None => end.trans,
    }
}

impl Measure {
    /// Rows this pose contributes (6 for a pose, 3 per seen point).
    pub fn seen_rows(&self, obs: Observed) -> usize {
        let kind = self.kind.get();
        (0..self.rows()).filter(|&r| kind.row_seen(obs, r)).count()
    }

    /// Whether row `r` of a pose's block was measured.
    pub fn row_seen(&self, obs: Observed, r: usize) -> bool {
        self.kind.get().row_seen(obs, r)
    }

    /// Whether row `r` of a pose's block is a position row.
    pub fn is_position_row(&self, r: usize) -> bool {
        self.kind.get().is_position_row(r)
    }

    /// Weighted residual of one pose into `out` (`rows()` values; zeros for unseen markers).
    pub fn residual_into(&self, est: &Estimate, fk: &FkResult, obs: Observed, out: &mut [f64]) {
        self.kind.get().residual_into(self, est, fk, obs, out)
    }

    /// Weighted Jacobian of one pose into `out` (`rows()` × `unk.len()`, row-major; zero
    /// rows for unseen markers). `seen`: the points seen (None: every row); `tau`: the
    /// joints' torques at this pose (for the compliance columns; None: zero).
    #[allow(clippy::too_many_arguments)]
    pub fn jacobian_into(
        &self,
        est: &Estimate,
        fk: &FkResult,
        tau: Option<&[f64]>,
        seen: Option<&[Option<Vector3<f64>>]>,
        unk: &Unknowns,
        k_buf: &mut Vec<f64>,
        out: &mut [f64],
    ) {
        kinematic_jacobian(fk, est, tau, unk, k_buf);
        self.kind
            .get()
            .jacobian_into(self, est, fk, k_buf, seen, unk, out)
    }

    /// The 3 × `unk.len()` position Jacobian of the kind (see
    /// [`Kind::position_jacobian_into`]), row-major into `out`.
    pub fn position_jacobian_into(
        &self,
        est: &Estimate,
        fk: &FkResult,
        tau: Option<&[f64]>,
        unk: &Unknowns,
        k_buf: &mut Vec<f64>,
        out: &mut [f64],
    ) {
        kinematic_jacobian(fk, est, tau, unk, k_buf);
        self.kind.get().position_jacobian_into(est, fk, k_buf, unk, out)
    }
}

/// K of one pose into `k_buf` (6 × [`Unknowns::k_cols`], row-major): the frame columns of
/// eqs. (6)/(12) ([`jacobian_from_fk`]), then for each estimated compliance c_i the column
/// ∂ξ/∂c_i = −τ_i Ad_{B_i} s_i ([`crate::model::compliance`]), B_i = `fk.frames[i]` the frame
/// joint i turns in (at q − c ⊙ τ), s_i its local twist; zero without torques.
pub fn kinematic_jacobian(
    fk: &FkResult,
    est: &Estimate,
    tau: Option<&[f64]>,
    unk: &Unknowns,
    k_buf: &mut Vec<f64>,
) {
    let (nf, nk) = (unk.frames.len(), unk.k_cols());
    k_buf.clear();
    k_buf.resize(6 * nk, 0.0);
    if nk == nf {
        jacobian_from_fk(fk, &unk.frames, k_buf);
        return;
    }
    let mut frames = vec![0.0; 6 * nf];
    jacobian_from_fk(fk, &unk.frames, &mut frames);
    for r in 0..6 {
        k_buf[r * nk..r * nk + nf].copy_from_slice(&frames[r * nf..(r + 1) * nf]);
    }
    let Some(tau) = tau else { return };
    for (k, &i) in unk.compliance.iter().enumerate() {
        let col = est.model.joints[i].kind.twist();
        let xi = fk.frames[i].adjoint() * col * (-tau[i]);
        for r in 0..6 {
            k_buf[r * nk + nf + k] = xi[r];
        }
    }
}

/// Rows [I, −p̂] K (three rows, columns 0..nf, stride m), scaled by w: v + ω × p.
pub fn point_rows(k: &[f64], nf: usize, p: &Vector3<f64>, w: f64, out: &mut [f64], m: usize) {
    for c in 0..nf {
        let (v, o) = (
            Vector3::new(k[c], k[nf + c], k[2 * nf + c]),
            Vector3::new(k[3 * nf + c], k[4 * nf + c], k[5 * nf + c]),
        );
        let d = v + o.cross(p);
        for a in 0..3 {
            out[a * m + c] = w * d[a];
        }
    }
}

/// The three rows of point j (stride `unk.len()`), scaled by w: [I, −p̂_j] K on the frame
/// columns and R_n on marker j's offset columns (when the unknowns have them).
pub fn point_block(
    est: &Estimate,
    fk: &FkResult,
    k: &[f64],
    unk: &Unknowns,
    j: usize,
    w: f64,
    block: &mut [f64],
) {
    let (m, nf) = (unk.len(), unk.k_cols());
    let p = marker_position(est, &fk.end, j);
    point_rows(k, nf, &p, w, block, m);
    if j < unk.n_markers {
        for a in 0..3 {
            for b in 0..3 {
                block[a * m + unk.offset_column(j, b)] = w * fk.end.rot[(a, b)];
            }
        }
    }
}

/// The deviation of one pose, eqs. (10)–(11): position and orientation for a pose; for
/// points the mean distance over the points seen, and no orientation (NaN).
pub fn deviation_of(est: &Estimate, fk: &FkResult, obs: Observed) -> PoseDeviation {
    match obs {
        Observed::Pose(t) => deviation(t, &fk.end),
        Observed::Points(pts) => {
            let (mut sum, mut n) = (0.0, 0usize);
            for (j, p) in pts.iter().enumerate() {
                if let Some(p) = p {
                    sum += (p - marker_position(est, &fk.end, j)).norm();
                    n += 1;
                }
            }
            PoseDeviation {
                pos_m: if n > 0 { sum / n as f64 } else { f64::NAN },
                rot_rad: f64::NAN,
            }
        }
    }
}

#[cfg(test)]
mod scaled_test;
#[cfg(test)]
mod tests;
