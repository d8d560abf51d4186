//! Stage `poses`, step 3: one averaged pose per dwell window, and for a point tracker one
//! averaged point per marker and dwell (see [`super::poses`] for steps 1–2). One function
//! per step: the joint mean, beam breaks, the samples in the window, outliers, mean and
//! dispersion.

use super::poses::{
    DwellPoint, DwellPose, PosesError, PosesParams, PosesResult, dwell_windows, estimate_clock,
};
use super::{Joints, QuarantineRow, Tracker, TrackerPoints};
use crate::model::Model;
use nalgebra::Vector3;
use std::collections::BTreeMap;

/// A dwell window with its mean joints.
struct Window {
    pose_id: i64,
    a: i64,
    b: i64,
    q: Vec<f64>,
    n_joint_samples: usize,
}

/// Mean joint vector over [a, b] (the joint log's times are sorted: found by binary search).
fn joint_mean(j: &Joints, n: usize, a: i64, b: i64) -> (Vec<f64>, usize) {
    let mut q = vec![0.0; n];
    let mut nj = 0;
    let mut k = j.t_ns.partition_point(|&t| t < a);
    while k < j.t_ns.len() && j.t_ns[k] <= b {
        for (i, qi) in q.iter_mut().enumerate() {
            *qi += j.q[i][k];
        }
        nj += 1;
        k += 1;
    }
    q.iter_mut().for_each(|x| *x /= nj.max(1) as f64);
    (q, nj)
}

/// Indices of the (time-sorted) samples with controller time in [a, b].
fn window_samples(t_ctrl: &[f64], a: i64, b: i64) -> Vec<usize> {
    let lo = t_ctrl.partition_point(|&t| t < a as f64);
    let hi = lo + t_ctrl[lo..].partition_point(|&t| t <= b as f64);
    (lo..hi).collect()
}

/// Per-axis median of the positions (upper median).
fn median_position(pos: &[Vector3<f64>], idx: &[usize]) -> Vector3<f64> {
    let mut c = [Vec::new(), Vec::new(), Vec::new()];
    for &i in idx {
        for (ax, v) in c.iter_mut().enumerate() {
            v.push(pos[i][ax]);
        }
    }
    let mut m = Vector3::zeros();
    for (ax, v) in c.iter_mut().enumerate() {
        let half = v.len() / 2;
        m[ax] = if v.is_empty() {
            0.0
        } else {
            *v.select_nth_unstable_by(half, |x, y| x.total_cmp(y)).1
        };
    }
    m
}

/// Samples farther than `outlier_m` from the median are quarantined (`tracker_outlier`);
/// the rest are returned.
fn drop_outliers(
    pos: &[Vector3<f64>],
    rows: &[i64],
    idx: &[usize],
    p: &PosesParams,
    what: &str,
    column: &str,
    src: &str,
    quarantine: &mut Vec<QuarantineRow>,
) -> Vec<usize> {
    let med = median_position(pos, idx);
    let mut kept = Vec::with_capacity(idx.len());
    for &i in idx {
        if (pos[i] - med).norm() > p.outlier_m {
            quarantine.push(QuarantineRow {
                source: src.to_string(),
                row: rows[i],
                column: column.to_string(),
                reason: "tracker_outlier",
                raw: format!(
                    "{what} {:.3} mm from the dwell median",
                    (pos[i] - med).norm() * 1e3
                ),
            });
        } else {
            kept.push(i);
        }
    }
    kept
}

/// Mean position and RMS distance from it.
fn mean_and_spread(pos: &[Vector3<f64>], kept: &[usize]) -> (Vector3<f64>, f64) {
    let mut mean = Vector3::zeros();
    for &i in kept {
        mean += pos[i];
    }
    mean /= kept.len() as f64;
    let std = (kept.iter().map(|&i| (pos[i] - mean).norm_squared()).sum::<f64>() / kept.len() as f64).sqrt();
    (mean, std)
}

/// Eigen-mean orientation and RMS angle from it; (None, 0) without orientations.
fn mean_orientation(quats: Option<&Vec<[f64; 4]>>, kept: &[usize]) -> (Option<[f64; 4]>, f64) {
    let Some(qs) = quats else {
        return (None, 0.0);
    };
    let sel: Vec<[f64; 4]> = kept.iter().map(|&i| qs[i]).collect();
    let m = crate::geometry::mean_quaternion(&sel);
    let s = (sel
        .iter()
        .map(|x| crate::geometry::quat_angle(x, &m).powi(2))
        .sum::<f64>()
        / sel.len() as f64)
        .sqrt();
    (Some(m), s)
}

fn dwell_row(w: &Window, reason: &'static str, detail: String) -> QuarantineRow {
    QuarantineRow {
        source: "poses".into(),
        row: w.pose_id,
        column: String::new(),
        reason,
        raw: format!(
            "pose_id={} t_start_ns={} t_end_ns={} {detail}",
            w.pose_id, w.a, w.b
        ),
    }
}

/// The pose of one (beam-break free) dwell from the tracker samples `idx`, or None (the
/// reason quarantined).
fn dwell_pose(
    w: &Window,
    tr: &Tracker,
    idx: &[usize],
    p: &PosesParams,
    src: &str,
    q: &mut Vec<QuarantineRow>,
) -> Option<DwellPose> {
    let what = format!("pose_id={}", w.pose_id);
    let kept = drop_outliers(&tr.pos_m, &tr.source_row, idx, p, &what, "", src, q);
    if kept.len() < p.min_tracker_samples {
        let detail = format!("{} tracker samples, {} needed", kept.len(), p.min_tracker_samples);
        q.push(dwell_row(w, "dwell_few_samples", detail));
        return None;
    }
    let (mean, std_pos) = mean_and_spread(&tr.pos_m, &kept);
    let (quat, std_rot) = mean_orientation(tr.quat_wxyz.as_ref(), &kept);
    if std_pos > p.max_std_pos_m || std_rot > p.max_std_rot_rad {
        q.push(dwell_row(
            w,
            "dwell_dispersion",
            format!("std_pos_m={std_pos:.3e} std_rot_rad={std_rot:.3e}"),
        ));
        return None;
    }
    Some(DwellPose {
        pose_id: w.pose_id,
        t_start_ns: w.a,
        t_end_ns: w.b,
        q: w.q.clone(),
        pos_m: mean,
        quat_wxyz: quat,
        n_joint_samples: w.n_joint_samples,
        n_tracker_samples: kept.len(),
        std_pos_m: std_pos,
        std_rot_rad: std_rot,
        tau: None,
    })
}

/// The points of one dwell, one per marker seen in at least `min_tracker_samples` samples
/// (fewer: quarantined `marker_few_samples`; a dispersion above `max_std_pos_m`:
/// `marker_dispersion`). `idx` are the dwell's point samples.
fn dwell_points(
    w: &Window,
    tp: &TrackerPoints,
    idx: &[usize],
    p: &PosesParams,
    src: &str,
    q: &mut Vec<QuarantineRow>,
) -> Vec<DwellPoint> {
    let mut by_marker: BTreeMap<i64, Vec<usize>> = BTreeMap::new();
    for &i in idx {
        by_marker.entry(tp.marker[i]).or_default().push(i);
    }
    let mut out = Vec::new();
    for (marker, ix) in by_marker {
        let what = format!("pose_id={} marker={marker}", w.pose_id);
        let kept = drop_outliers(
            &tp.pos_m,
            &tp.source_row,
            &ix,
            p,
            &what,
            &format!("marker {marker}"),
            src,
            q,
        );
        if kept.len() < p.min_tracker_samples {
            let detail = format!(
                "marker {marker}: {} samples, {} needed",
                kept.len(),
                p.min_tracker_samples
            );
            q.push(dwell_row(w, "marker_few_samples", detail));
            continue;
        }
        let (mean, std) = mean_and_spread(&tp.pos_m, &kept);
        if std > p.max_std_pos_m {
            q.push(dwell_row(
                w,
                "marker_dispersion",
                format!("marker {marker}: std_pos_m={std:.3e}"),
            ));
            continue;
        }
        out.push(DwellPoint {
            pose_id: w.pose_id,
            marker,
            t_start_ns: w.a,
            t_end_ns: w.b,
            q: w.q.clone(),
            pos_m: mean,
            n_tracker_samples: kept.len(),
            std_pos_m: std,
            tau: None,
        });
    }
    out
}

/// A marker averaged in one dwell only would be fitted exactly by its own offset and says
/// nothing about the robot: its point is quarantined (`marker_seen_once`).
fn drop_single_sightings(points: Vec<DwellPoint>, q: &mut Vec<QuarantineRow>) -> Vec<DwellPoint> {
    let mut count: BTreeMap<i64, usize> = BTreeMap::new();
    for x in &points {
        *count.entry(x.marker).or_default() += 1;
    }
    let (keep, once): (Vec<DwellPoint>, Vec<DwellPoint>) =
        points.into_iter().partition(|x| count[&x.marker] > 1);
    for x in once {
        q.push(QuarantineRow {
            source: "poses".into(),
            row: x.pose_id,
            column: "marker".into(),
            reason: "marker_seen_once",
            raw: format!(
                "pose_id={} marker={}: the only dwell in which this marker was averaged",
                x.pose_id, x.marker
            ),
        });
    }
    keep
}

/// Runs the stage: dwells, clock, one pose per usable dwell and (point trackers) one point
/// per marker and dwell; quarantines the rest. Pose quarantine rows come first, in dwell
/// order, then those of the points.
pub fn extract_poses(
    model: &Model,
    j: &Joints,
    tr: &Tracker,
    p: &PosesParams,
    tracker_source: &str,
    quarantine: &mut Vec<QuarantineRow>,
) -> Result<PosesResult, PosesError> {
    let windows = dwell_windows(j, p);
    if windows.is_empty() {
        return Err(PosesError::NoDwells {
            min_dwell_s: p.min_dwell_s,
            max_speed_rad_s: p.max_speed_rad_s,
        });
    }
    let clock = estimate_clock(model, j, tr, p)?;
    let t_ctrl: Vec<f64> = tr.t_ns.iter().map(|&t| clock.to_controller(t)).collect();
    // sorted, so that a window's beam breaks are counted by two binary searches
    let mut invalid_ctrl: Vec<f64> = tr.invalid_t_ns.iter().map(|&t| clock.to_controller(t)).collect();
    invalid_ctrl.sort_by(f64::total_cmp);
    // Each window on its own (on the rayon pool), collected in window order.
    let per_window: Vec<(Window, bool, Option<DwellPose>, Vec<QuarantineRow>)> = {
        use rayon::prelude::*;
        windows
            .par_iter()
            .enumerate()
            .map(|(id, &(a, b))| {
                let (q, n_joint_samples) = joint_mean(j, model.n_joints(), a, b);
                let w = Window {
                    pose_id: id as i64,
                    a,
                    b,
                    q,
                    n_joint_samples,
                };
                let mut rows = Vec::new();
                let breaks = invalid_ctrl
                    .partition_point(|&t| t <= b as f64)
                    .saturating_sub(invalid_ctrl.partition_point(|&t| t < a as f64));
                if breaks > 0 {
                    let detail = format!("{breaks} invalid tracker samples in the window");
                    rows.push(dwell_row(&w, "dwell_dropout", detail));
                    return (w, false, None, rows);
                }
                let idx = window_samples(&t_ctrl, a, b);
                let pose = dwell_pose(&w, tr, &idx, p, tracker_source, &mut rows);
                (w, true, pose, rows)
            })
            .collect()
    };
    let mut clean = Vec::new();
    let mut poses = Vec::new();
    for (w, is_clean, pose, rows) in per_window {
        quarantine.extend(rows);
        poses.extend(pose);
        if is_clean {
            clean.push(w);
        }
    }
    let mut points = Vec::new();
    if let Some(tp) = &tr.points {
        let tp_ctrl: Vec<f64> = tp.t_ns.iter().map(|&t| clock.to_controller(t)).collect();
        for w in &clean {
            let idx = window_samples(&tp_ctrl, w.a, w.b);
            points.extend(dwell_points(w, tp, &idx, p, tracker_source, quarantine));
        }
        points = drop_single_sightings(points, quarantine);
    }
    Ok(PosesResult {
        poses,
        points,
        clock,
        n_dwells: windows.len(),
    })
}
