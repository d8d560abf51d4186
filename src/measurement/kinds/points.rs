//! The point kinds, on a `measured_points` table (every row a position row):
//! - `point`: r = p_a − p_n, J = [I, −p̂_n] K; it sees the tool frame's translation only;
//! - `markers`: r_j = p_a,j − T_n m_j and J_j = [[I, −p̂_j] K, R_n] for every seen marker j
//!   (p_j = T_n m_j; the offset columns of marker j hold R_n = ∂(T_n m_j)/∂m_j); it holds
//!   the tool frame and estimates the offsets.

use super::{Kind, Observed, Registration, Shape, marker_position, point_block};
use crate::measurement::{Estimate, Measure, Unknowns};
use crate::model::FkResult;
use nalgebra::Vector3;

/// `point`: one point per pose, at the tool frame's origin.
pub struct Point;

/// `markers`: k markers, each an unknown offset in the tool frame.
pub struct Markers;

/// r_j = w (p_a,j − p_j) for the first `n` points seen.
fn points_residual(meas: &Measure, est: &Estimate, fk: &FkResult, obs: Observed, out: &mut [f64]) {
    out.fill(0.0);
    if let Observed::Points(pts) = obs {
        for (j, p) in pts.iter().enumerate().take(meas.rows() / 3) {
            if let Some(p) = p {
                let d = p - marker_position(est, &fk.end, j);
                for a in 0..3 {
                    out[3 * j + a] = meas.weight_position * d[a];
                }
            }
        }
    }
}

/// The blocks of the points seen (zero rows for the others).
fn points_jacobian(
    meas: &Measure,
    est: &Estimate,
    fk: &FkResult,
    k: &[f64],
    seen: Option<&[Option<Vector3<f64>>]>,
    unk: &Unknowns,
    out: &mut [f64],
) {
    let m = unk.len();
    out.fill(0.0);
    for j in 0..meas.rows() / 3 {
        if seen.is_some_and(|s| s.get(j).is_none_or(|x| x.is_none())) {
            continue;
        }
        point_block(
            est,
            fk,
            k,
            unk,
            j,
            meas.weight_position,
            &mut out[3 * j * m..3 * (j + 1) * m],
        );
    }
}

impl Kind for Point {
    fn name(&self) -> &'static str {
        "point"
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
        points_residual(meas, est, fk, obs, out)
    }

    fn jacobian_into(
        &self,
        meas: &Measure,
        est: &Estimate,
        fk: &FkResult,
        k: &[f64],
        seen: Option<&[Option<Vector3<f64>>]>,
        unk: &Unknowns,
        out: &mut [f64],
    ) {
        points_jacobian(meas, est, fk, k, seen, unk, out)
    }
}

impl Kind for Markers {
    fn name(&self) -> &'static str {
        "markers"
    }

    fn shape(&self) -> Shape {
        Shape::Points
    }

    fn points_per_pose(&self, n_markers: usize) -> usize {
        n_markers
    }

    fn is_position_row(&self, _: usize) -> bool {
        true
    }

    fn estimates_offsets(&self) -> bool {
        true
    }

    fn identifies_tool_component(&self, _: usize) -> bool {
        false
    }

    fn registration(&self) -> Registration {
        Registration::Points
    }

    fn residual_into(&self, meas: &Measure, est: &Estimate, fk: &FkResult, obs: Observed, out: &mut [f64]) {
        points_residual(meas, est, fk, obs, out)
    }

    fn jacobian_into(
        &self,
        meas: &Measure,
        est: &Estimate,
        fk: &FkResult,
        k: &[f64],
        seen: Option<&[Option<Vector3<f64>>]>,
        unk: &Unknowns,
        out: &mut [f64],
    ) {
        points_jacobian(meas, est, fk, k, seen, unk, out)
    }
}
