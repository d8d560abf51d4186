//! A calibrated model against the hidden truth of a simulated session: what the model
//! predicts for a measured pose vs what a perfect sensor would have read there, in the
//! registered measurement frame. Pure computation (the tables are read by the caller).

use super::session::{Session, TrueDwell};
use crate::identification::{PoseDeviation, deviation};
use crate::lie::Se3;
use crate::measurement::{Estimate, kinds::marker_position};

/// The true dwell whose window contains the middle of [t_start_ns, t_end_ns] (controller
/// clock), if any.
pub fn dwell_at(s: &Session, t_start_ns: i64, t_end_ns: i64) -> Option<&TrueDwell> {
    let mid = (t_start_ns + t_end_ns) / 2;
    s.dwells.iter().find(|d| d.t_start_ns <= mid && mid <= d.t_end_ns)
}

/// Deviation of the estimate at joints `q` from the truth of `dwell`, in the frame the
/// pipeline registered: T_reg = T_base_tracker of the registration, so a true tool pose
/// T_base_tool reads T_reg T_tracker_base T_base_tool. `offsets`: the true points in the
/// tool frame (none: a 6D pose, position and orientation deviations); for points the mean
/// distance over them, the estimate's marker j against true point j.
pub fn deviation_from_truth(
    s: &Session,
    t_reg: &Se3,
    dwell: &TrueDwell,
    est: &Estimate,
    q: &[f64],
    offsets: &[nalgebra::Vector3<f64>],
) -> PoseDeviation {
    let truth = *t_reg * s.t_tracker_base * dwell.t_base_tool;
    let end = est.model.fk_unchecked(q).end;
    if offsets.is_empty() {
        return deviation(&truth, &end);
    }
    let sum: f64 = offsets
        .iter()
        .enumerate()
        .map(|(j, m)| (truth.transform_point(m) - marker_position(est, &end, j)).norm())
        .sum();
    PoseDeviation {
        pos_m: sum / offsets.len() as f64,
        rot_rad: f64::NAN,
    }
}
