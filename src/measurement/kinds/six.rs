//! The 6D kinds, on a `measured_poses` table:
//! - `pose_twist`: r = log(T_a T_n⁻¹)^∨ (eq. 5), J = K (eq. 6: l = K o);
//! - `pose`: r = [p_a − p_n ; log(R_a R_nᵀ)^∨], J = [[I, −p̂_n], [0, I]] K.
//!
//! Rows 0–2 are position (v, or the tool origin's displacement), rows 3–5 orientation.
//! Both see all six components of the tool frame and estimate no marker offsets.

use super::{Kind, Observed, Registration, Shape, point_rows};
use crate::identification::gross_error;
use crate::lie::so3_log;
use crate::measurement::{Estimate, Measure, Unknowns};
use crate::model::FkResult;
use nalgebra::Vector3;

/// `pose`: position error and orientation error.
pub struct Pose;

/// `pose_twist`: eq. (5)'s spatial twist.
pub struct PoseTwist;

/// Rows 3–5 as ω of K, scaled by w (stride m).
fn orientation_rows(k: &[f64], nf: usize, w: f64, out: &mut [f64], m: usize) {
    for r in 3..6 {
        for c in 0..nf {
            out[r * m + c] = w * k[r * nf + c];
        }
    }
}

/// The tool origin's rows [I, −p̂_n] K (unweighted) — the position both 6D kinds state
/// their uncertainty for.
fn tool_origin_rows(fk: &FkResult, k: &[f64], unk: &Unknowns, out: &mut [f64]) {
    out.fill(0.0);
    point_rows(k, unk.k_cols(), &fk.end.trans, 1.0, out, unk.len());
}

impl Kind for Pose {
    fn name(&self) -> &'static str {
        "pose"
    }

    fn shape(&self) -> Shape {
        Shape::Poses
    }

    fn points_per_pose(&self, _: usize) -> usize {
        0
    }

    fn is_position_row(&self, r: usize) -> bool {
        r < 3
    }

    fn identifies_tool_component(&self, _: usize) -> bool {
        true
    }

    fn registration(&self) -> Registration {
        Registration::PoseAverage
    }

    fn residual_into(&self, meas: &Measure, _: &Estimate, fk: &FkResult, obs: Observed, out: &mut [f64]) {
        out.fill(0.0);
        if let Observed::Pose(t) = obs {
            let (wp, wr) = (meas.weight_position, meas.weight_orientation);
            let dp = t.trans - fk.end.trans;
            let dw = so3_log(&(t.rot * fk.end.rot.transpose()));
            for a in 0..3 {
                out[a] = wp * dp[a];
                out[3 + a] = wr * dw[a];
            }
        }
    }

    fn jacobian_into(
        &self,
        meas: &Measure,
        _: &Estimate,
        fk: &FkResult,
        k: &[f64],
        _: Option<&[Option<Vector3<f64>>]>,
        unk: &Unknowns,
        out: &mut [f64],
    ) {
        let (m, nf) = (unk.len(), unk.k_cols());
        out.fill(0.0);
        point_rows(k, nf, &fk.end.trans, meas.weight_position, &mut out[..3 * m], m);
        orientation_rows(k, nf, meas.weight_orientation, out, m);
    }

    fn position_jacobian_into(
        &self,
        _: &Estimate,
        fk: &FkResult,
        k: &[f64],
        unk: &Unknowns,
        out: &mut [f64],
    ) {
        tool_origin_rows(fk, k, unk, out);
    }
}

impl Kind for PoseTwist {
    fn name(&self) -> &'static str {
        "pose_twist"
    }

    fn shape(&self) -> Shape {
        Shape::Poses
    }

    fn points_per_pose(&self, _: usize) -> usize {
        0
    }

    fn is_position_row(&self, r: usize) -> bool {
        r < 3
    }

    fn identifies_tool_component(&self, _: usize) -> bool {
        true
    }

    fn registration(&self) -> Registration {
        Registration::PositionsUmeyama
    }

    fn residual_into(&self, meas: &Measure, _: &Estimate, fk: &FkResult, obs: Observed, out: &mut [f64]) {
        out.fill(0.0);
        if let Observed::Pose(t) = obs {
            let l = gross_error(t, &fk.end);
            for r in 0..6 {
                out[r] = if r < 3 {
                    meas.weight_position
                } else {
                    meas.weight_orientation
                } * l[r];
            }
        }
    }

    fn jacobian_into(
        &self,
        meas: &Measure,
        _: &Estimate,
        _: &FkResult,
        k: &[f64],
        _: Option<&[Option<Vector3<f64>>]>,
        unk: &Unknowns,
        out: &mut [f64],
    ) {
        let (m, nf) = (unk.len(), unk.k_cols());
        out.fill(0.0);
        for r in 0..3 {
            for c in 0..nf {
                out[r * m + c] = meas.weight_position * k[r * nf + c];
            }
        }
        orientation_rows(k, nf, meas.weight_orientation, out, m);
    }

    fn position_jacobian_into(
        &self,
        _: &Estimate,
        fk: &FkResult,
        k: &[f64],
        unk: &Unknowns,
        out: &mut [f64],
    ) {
        tool_origin_rows(fk, k, unk, out);
    }
}
