//! Hints appended to errors whose likely cause lies upstream of the stage that reports
//! them: a rank-deficient pose set whose joints barely move is most often a joint log in
//! radians read as degrees (or a session that never moved the robot).

use super::StageError;
use crate::identification::CalibError;
use crate::model::{JointKind, Model};

/// Below this range (rad) on every revolute joint, a pose set "barely moves" (2°).
const TINY_RANGE_RAD: f64 = 0.035;

/// The calibration error, with a hint when the pose set is rank-deficient and no revolute
/// joint moves more than [`TINY_RANGE_RAD`] across it. `poses` are the joint values of the
/// calibration poses; `pool` names the pose table.
pub fn calibration_error(e: CalibError, poses: &[&[f64]], model: &Model, pool: &str) -> StageError {
    let hint = match &e {
        CalibError::RankDeficient { .. } => tiny_motion(poses, model),
        _ => None,
    };
    match hint {
        Some(h) => StageError::Data {
            table: pool.to_string(),
            message: format!("{e}. {h}"),
        },
        None => e.into(),
    }
}

/// Refuses a calibration pose set on which no revolute joint moves more than
/// [`TINY_RANGE_RAD`]: its joint offsets are unidentifiable in all but name (the system is
/// nearly rank-deficient), and the commonest cause is a unit mistake upstream.
pub fn check_motion(poses: &[&[f64]], model: &Model, pool: &str) -> Result<(), StageError> {
    match tiny_motion(poses, model) {
        Some(h) => Err(StageError::Data {
            table: pool.to_string(),
            message: format!(
                "the calibration poses barely move, a nearly rank-deficient pose set: the result would fit noise. {h} Otherwise select poses that move every joint"
            ),
        }),
        None => Ok(()),
    }
}

fn tiny_motion(poses: &[&[f64]], model: &Model) -> Option<String> {
    let mut widest: Option<(f64, usize)> = None;
    for (j, joint) in model.joints.iter().enumerate() {
        if joint.kind != JointKind::Revolute {
            continue;
        }
        let vals = poses.iter().filter_map(|q| q.get(j).copied());
        let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
            (l.min(x), h.max(x))
        });
        let range = hi - lo;
        if !range.is_finite() {
            return None;
        }
        if widest.is_none_or(|(w, _)| range > w) {
            widest = Some((range, j));
        }
    }
    let (w, j) = widest?;
    (w < TINY_RANGE_RAD).then(|| {
        format!(
            "No joint moves more than {:.3}° across these {} poses (widest: joint {}, '{}'): were the joint angles logged in radians while the session declares [joints] angle_unit = \"deg\"?",
            w.to_degrees(),
            poses.len(),
            j + 1,
            model.joints[j].name
        )
    })
}
