//! The identifiable set of each measurement kind: which components of o = [δp_1 … δp_{n+1}]
//! (eq. 8's frame perturbations, (v, ω) order) and which marker offsets are estimated.
//!
//! - `pose`, `pose_twist`: the 6D rule of [`ParameterSet::identifiable`]: for joint i the
//!   components of δp_i that commute with the joint motion are dropped (revolute: vz, wz;
//!   prismatic: vx, vy, vz, wz); the tool frame keeps all six. 4R + 2P + 6 components. Both
//!   residuals have the same null space: [[I, −p̂],[0, I]] is invertible.
//! - `point`: a point at the tool frame's origin does not move when the tool frame turns
//!   about its origin (p' = p + R v for T e^{δp̂}), so the tool frame's ωx, ωy, ωz drop:
//!   4R + 2P + 3. The 6D set applied to points is rank-deficient by exactly those 3. This
//!   needs the point off the last joint's axis: a point on it (an SMR on the flange axis)
//!   does not move when the last joint turns, and the axis' direction (2 more components)
//!   is lost too — [`on_last_axis`] detects that layout.
//! - `markers` (k markers, offsets m_j in the tool frame): marker j is at T_{0,n+1} m_j, so
//!   any change of the tool frame e^{ξ̂} is undone by m_j ← e^{−ξ̂} m_j for every marker at
//!   once — a 6-dimensional null space whatever the layout. The tool frame is therefore held
//!   (it fixes the gauge) and the offsets are estimated: 4R + 2P + 3k. This set has full rank
//!   for any layout (one marker, two, collinear, coincident), provided every marker is seen
//!   in some pose; a marker seen in one pose only is exactly fitted by its own offset and
//!   says nothing about the robot. What the layout decides is the *tool frame*: fixed to
//!   the markers by a rigid fit of their offsets, it has 6 identified components with ≥ 3
//!   non-collinear markers, 5 with two or collinear markers (no rotation about their line),
//!   3 with one (no rotation at all) — [`tool_components_identified`]. The tests below prove
//!   each of these statements by rank tests on the stacked Jacobian.

use crate::identification::{COMPONENT_NAMES, ParameterSet};
use crate::model::Model;
use nalgebra::Vector3;

/// The estimated quantities of a kind: frame components, joint compliances and `n_markers`
/// 3D offsets, in that column order. The frame and compliance columns are the columns of K
/// (both move the tool by a spatial twist: [`Unknowns::k_cols`]); marker j's offset is at
/// columns k_cols + 3j .. + 3.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Unknowns {
    pub frames: ParameterSet,
    /// Joints (0-based, sorted) whose compliance c_i is estimated
    /// ([`crate::model::compliance`]); empty for a geometric fit.
    pub compliance: Vec<usize>,
    pub n_markers: usize,
}

impl Unknowns {
    /// Every frame component and every offset (for rank tests).
    pub fn full(model: &Model, n_markers: usize) -> Self {
        Unknowns {
            frames: ParameterSet::full(model),
            compliance: Vec::new(),
            n_markers,
        }
    }

    pub fn len(&self) -> usize {
        self.k_cols() + 3 * self.n_markers
    }

    /// Columns of K: the frame components, then the compliances.
    pub fn k_cols(&self) -> usize {
        self.frames.len() + self.compliance.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Column of offset component `axis` of marker `j`.
    pub fn offset_column(&self, j: usize, axis: usize) -> usize {
        self.k_cols() + 3 * j + axis
    }

    /// Name of column k: `T_1_2.wx`, `<joint>.c` for a compliance, or `marker_<id>.mx` for
    /// an offset.
    pub fn column_name(&self, model: &Model, marker_ids: &[i64], k: usize) -> String {
        if k < self.frames.len() {
            return self.frames.column_name(model, k);
        }
        if k < self.k_cols() {
            let i = self.compliance[k - self.frames.len()];
            return format!("{}.{}", model.joints[i].name, COMPLIANCE_NAME);
        }
        let (j, axis) = ((k - self.k_cols()) / 3, (k - self.k_cols()) % 3);
        let id = marker_ids.get(j).copied().unwrap_or(j as i64 + 1);
        format!("marker_{id}.{}", OFFSET_NAMES[axis])
    }

    /// Frame components of 6(n+1) not in the set, as names (what the kind cannot identify
    /// or holds fixed).
    pub fn dropped(&self, model: &Model) -> Vec<String> {
        let full = ParameterSet::full(model);
        full.columns
            .iter()
            .filter(|c| !self.frames.columns.contains(c))
            .map(|&(f, c)| format!("{}.{}", model.frame_names[f], COMPONENT_NAMES[c]))
            .collect()
    }

    /// Applies a step: frames by eq. (8), compliances and offsets additively.
    pub fn apply(&self, est: &mut super::Estimate, delta: &[f64]) {
        let (nf, nk) = (self.frames.len(), self.k_cols());
        crate::identification::apply_update(&mut est.model, &self.frames, &delta[..nf]);
        if !self.compliance.is_empty() {
            let n = est.model.n_joints();
            let c = est.model.compliance.get_or_insert_with(|| vec![0.0; n]);
            for (k, &i) in self.compliance.iter().enumerate() {
                c[i] += delta[nf + k];
            }
        }
        for (j, m) in est.offsets.iter_mut().enumerate().take(self.n_markers) {
            for a in 0..3 {
                m[a] += delta[nk + 3 * j + a];
            }
        }
    }
}

/// Whether every point (tool-frame offsets; none: the tool origin) lies within `tol_m` of
/// the last joint's axis when the last joint is revolute — the layout for which `point` and
/// `markers` cannot identify that axis (see the module docs).
pub fn on_last_axis(model: &Model, offsets: &[Vector3<f64>], tol_m: f64) -> bool {
    let n = model.n_joints();
    if n == 0 || model.joints[n - 1].kind != crate::model::JointKind::Revolute {
        return false;
    }
    // In the frame of the last joint (it turns about its z), the points are T_{n,n+1}(0) m_j.
    let tool = model.frames[n];
    let origin = [Vector3::zeros()];
    let pts = if offsets.is_empty() { &origin[..] } else { offsets };
    pts.iter().all(|m| {
        let p = tool.transform_point(m);
        (p.x * p.x + p.y * p.y).sqrt() < tol_m
    })
}

/// Names of the offset components (m).
pub const OFFSET_NAMES: [&str; 3] = ["mx", "my", "mz"];

/// Name of a joint's compliance component (rad/(N·m) or m/N).
pub const COMPLIANCE_NAME: &str = "c";

/// The component index of a compliance (after the twist's 0–5 and the offset's 6–8).
pub const COMPLIANCE_COMPONENT: usize = 9;

/// Component names by index: 0–5 the twist components, 6–8 the offset components, 9 a
/// joint's compliance.
pub fn component_name(c: usize) -> &'static str {
    match c {
        0..6 => COMPONENT_NAMES[c],
        COMPLIANCE_COMPONENT => COMPLIANCE_NAME,
        _ => OFFSET_NAMES[(c - 6) % 3],
    }
}

/// How many of the tool frame's 6 components a marker layout fixes when the tool frame is
/// tied to the markers by a rigid fit: 6 with ≥ 3 non-collinear markers, 5 with two distinct
/// or collinear ones, 3 with one (or coincident ones), 0 without markers. `tol_m`: points
/// closer than this count as one, a layout thinner than this as a line.
pub fn tool_components_identified(offsets: &[Vector3<f64>], tol_m: f64) -> usize {
    let Some(first) = offsets.first() else {
        return 0;
    };
    let Some(far) = offsets.iter().map(|m| m - first).find(|d| d.norm() > tol_m) else {
        return 3;
    };
    let axis = far.normalize();
    let off_line = offsets
        .iter()
        .any(|m| (m - first - axis * axis.dot(&(m - first))).norm() > tol_m);
    if off_line { 6 } else { 5 }
}

#[cfg(test)]
mod tests;
