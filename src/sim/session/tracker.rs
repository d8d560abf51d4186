//! The tracker's log: its clock, beam breaks, marker occlusions, and one sample per tick in
//! the format of the session (T-Mac pose, SMR nest, single SMR, motion-capture markers).
//!
//! Per sample the same draws happen in the same order whatever the format (position noise,
//! orientation noise, three point noises, the outlier draw and direction), also during beam
//! breaks, so that a fault does not shift the random stream of later samples; motion-capture
//! markers draw their own noise after these.

use super::motion::{Segment, q_cmd_at};
use super::{Sensor, SessionConfig, TrackerSample, link_side};
use crate::lie::{Se3, so3_exp};
use crate::model::Model;
use crate::sim::std_normal;
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The tracker clock: τ = offset + (1 + drift)·t, and the end of the session in τ.
#[derive(Clone, Copy)]
pub(super) struct Clock {
    pub offset_s: f64,
    pub drift: f64,
    pub tau_end: f64,
}

/// Intervals [τ0, τ1) of a Poisson process of `per_min` events with durations in `len_s`.
fn poisson_intervals(per_min: f64, len_s: [f64; 2], clock: Clock, rng: &mut ChaCha8Rng) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    if per_min > 0.0 {
        let rate = per_min / 60.0;
        let mut tau = clock.offset_s;
        loop {
            let u: f64 = 1.0 - rng.random_range(0.0..1.0);
            tau += -u.ln() / rate;
            if tau >= clock.tau_end {
                break;
            }
            let len = rng.random_range(len_s[0]..=len_s[1]);
            out.push((tau, tau + len));
            tau += len;
        }
    }
    out
}

/// Beam breaks (tracker clock).
pub(super) fn dropouts(cfg: &SessionConfig, clock: Clock, rng: &mut ChaCha8Rng) -> Vec<(f64, f64)> {
    poisson_intervals(cfg.dropouts_per_min, cfg.dropout_s, clock, rng)
}

/// Occlusions of each motion-capture marker (none for the other formats: no draws).
pub(super) fn occlusions(cfg: &SessionConfig, clock: Clock, rng: &mut ChaCha8Rng) -> Vec<Vec<(f64, f64)>> {
    if cfg.tracker_format != Sensor::Markers {
        return Vec::new();
    }
    (0..cfg.markers_mm.len())
        .map(|_| poisson_intervals(cfg.marker_occlusions_per_min, cfg.marker_occlusion_s, clock, rng))
        .collect()
}

/// A rotation error per dwell (constant within the dwell, as the error of a marker-based 6D
/// estimate is), from a stream of its own so the other draws are unchanged; empty when
/// `tracker_rot_dwell_noise_deg` is 0.
pub(super) fn dwell_rotation_errors(cfg: &SessionConfig, n: usize) -> Vec<Vector3<f64>> {
    if !(cfg.tracker_rot_dwell_noise_deg > 0.0) {
        return Vec::new();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x6477_656c_6c5f_726f);
    let s = cfg.tracker_rot_dwell_noise_deg.to_radians();
    (0..n)
        .map(|_| Vector3::new(std_normal(&mut rng), std_normal(&mut rng), std_normal(&mut rng)) * s)
        .collect()
}

/// What the tracker log is made of.
pub(super) struct Scene<'a> {
    pub cfg: &'a SessionConfig,
    pub actual: &'a Model,
    pub t_tracker_base: Se3,
    pub segments: &'a [Segment],
    pub clock: Clock,
    pub dropouts: &'a [(f64, f64)],
    pub occlusions: &'a [Vec<(f64, f64)>],
    pub dwell_rot: &'a [Vector3<f64>],
    /// Unmodelled errors (None: compliance only).
    pub effects: Option<&'a super::unmodelled::Effects>,
}

fn noise3(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::new(std_normal(rng), std_normal(rng), std_normal(rng))
}

fn within(iv: &[(f64, f64)], tau: f64) -> bool {
    iv.iter().any(|&(a, b)| tau >= a && tau < b)
}

/// The sample of one tick (not in a beam break): the true tool pose in the tracker frame,
/// the common noises, and the format.
fn sample(
    sc: &Scene,
    tau: f64,
    seg_i: usize,
    t_tr_tool: &Se3,
    d: &Draws,
    rng: &mut ChaCha8Rng,
) -> TrackerSample {
    let cfg = sc.cfg;
    let mm = |p: &[f64; 3]| Vector3::new(p[0], p[1], p[2]) * 1e-3;
    let (pose, points) = match cfg.tracker_format {
        Sensor::Tmac => {
            let mut rot = t_tr_tool.rot * so3_exp(&d.dw);
            if let Some(e) = sc.dwell_rot.get(seg_i) {
                rot *= so3_exp(e);
            }
            (Some(Se3::new(rot, t_tr_tool.trans + d.dp + d.jump)), None)
        }
        Sensor::Smr3 => {
            let nest: Vec<Vector3<f64>> = cfg.smr_nest_mm.iter().map(mm).collect();
            let pts = vec![
                Some(t_tr_tool.transform_point(&nest[0]) + d.dps[0] + d.jump),
                Some(t_tr_tool.transform_point(&nest[1]) + d.dps[1]),
                Some(t_tr_tool.transform_point(&nest[2]) + d.dps[2]),
            ];
            (None, Some(pts))
        }
        Sensor::Smr1 => {
            let p = t_tr_tool.transform_point(&mm(&cfg.smr1_offset_mm)) + d.dp + d.jump;
            (None, Some(vec![Some(p)]))
        }
        Sensor::Markers => {
            let s = cfg.marker_noise_mm * 1e-3;
            let pts = cfg
                .markers_mm
                .iter()
                .enumerate()
                .map(|(j, m)| {
                    let e = noise3(rng) * s + if j == 0 { d.jump } else { Vector3::zeros() };
                    let hidden = sc.occlusions.get(j).is_some_and(|iv| within(iv, tau));
                    (!hidden).then(|| t_tr_tool.transform_point(&mm(m)) + e)
                })
                .collect();
            (None, Some(pts))
        }
    };
    TrackerSample {
        time_s: tau,
        pose,
        points,
        status: 0,
    }
}

/// The draws every sample makes, in order.
struct Draws {
    dp: Vector3<f64>,
    dw: Vector3<f64>,
    dps: [Vector3<f64>; 3],
    jump: Vector3<f64>,
}

/// The tracker log and the times of the injected outliers.
pub(super) fn log(sc: &Scene, rng: &mut ChaCha8Rng) -> (Vec<TrackerSample>, Vec<f64>) {
    let cfg = sc.cfg;
    let dt_tr = 1.0 / cfg.tracker_rate_hz;
    let (offset_s, drift) = (sc.clock.offset_s, sc.clock.drift);
    let first = (offset_s / dt_tr).ceil() as i64;
    let last = (sc.clock.tau_end / dt_tr).floor() as i64;
    let mut tracker = Vec::with_capacity((last - first + 1).max(0) as usize);
    let mut outliers = Vec::new();
    let rot_noise = cfg.tracker_rot_noise_deg.to_radians();
    let (mut seg_i, mut drop_i) = (0, 0);
    for k in first..=last {
        let tau = k as f64 * dt_tr;
        let t = (tau - offset_s) / (1.0 + drift);
        while seg_i + 1 < sc.segments.len() && t >= sc.segments[seg_i].t_leave {
            seg_i += 1;
        }
        while drop_i < sc.dropouts.len() && tau >= sc.dropouts[drop_i].1 {
            drop_i += 1;
        }
        let q_cmd = q_cmd_at(cfg, &sc.segments[seg_i], t);
        let t_base_tool = match sc.effects {
            Some(e) => e.tool_pose(sc.actual, cfg, &sc.segments[seg_i], &q_cmd, t).1,
            None => {
                let q_link = link_side(sc.actual, &q_cmd, cfg);
                sc.actual.fk_unchecked(&q_link).end
            }
        };
        let mut t_tr_tool = sc.t_tracker_base * t_base_tool;
        if let Some(e) = sc.effects.and_then(|e| e.dwell_pos.get(seg_i)) {
            t_tr_tool.trans += e;
        }
        let dist = (t_tr_tool.trans).norm();
        let sp = (cfg.tracker_pos_noise_um + cfg.tracker_pos_noise_um_per_m * dist) * 1e-6;
        let dp = noise3(rng) * sp;
        let dw = noise3(rng) * rot_noise;
        let dps = [noise3(rng) * sp, noise3(rng) * sp, noise3(rng) * sp];
        let is_outlier = rng.random_range(0.0..1.0) < cfg.outlier_probability;
        let outlier_dir = noise3(rng).normalize() * cfg.outlier_mm * 1e-3;
        let in_dropout =
            drop_i < sc.dropouts.len() && tau >= sc.dropouts[drop_i].0 && tau < sc.dropouts[drop_i].1;
        if in_dropout {
            tracker.push(TrackerSample {
                time_s: tau,
                pose: None,
                points: None,
                status: 1,
            });
            continue;
        }
        let jump = if is_outlier {
            outliers.push(tau);
            outlier_dir
        } else {
            Vector3::zeros()
        };
        let draws = Draws { dp, dw, dps, jump };
        tracker.push(sample(sc, tau, seg_i, &t_tr_tool, &draws, rng));
    }
    (tracker, outliers)
}
