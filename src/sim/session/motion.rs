//! The arm's motion: dwell targets within ±range of home (or a plan's poses), minimum-jerk moves, a decaying
//! settling oscillation after each arrival, and the controller's joint log.

use super::SessionConfig;
use crate::model::Model;
use crate::sim::{random_joints_near, std_normal};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

fn minimum_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

/// One move and the dwell after it (controller clock, s).
pub(super) struct Segment {
    pub t0: f64,
    pub t_arrive: f64,
    pub t_leave: f64,
    pub from: Vec<f64>,
    pub to: Vec<f64>,
    /// Per joint: settling amplitude (rad) and phase (rad).
    pub settle: Vec<(f64, f64)>,
}

/// The targets and timing of every dwell: per pose a target, the dwell duration and the
/// settling of each joint, drawn in that order; and the session's end (s).
pub(super) fn plan(nominal: &Model, cfg: &SessionConfig, rng: &mut ChaCha8Rng) -> (Vec<Segment>, f64) {
    let n = nominal.n_joints();
    let home: Vec<f64> = cfg.home_deg.iter().map(|d| d.to_radians()).collect();
    let range = cfg.range_deg.to_radians();
    let vmax = cfg.max_joint_speed_deg_s.to_radians();
    let planned = !cfg.targets.is_empty();
    let n_poses = if planned { cfg.targets.len() } else { cfg.n_poses };
    let mut segments: Vec<Segment> = Vec::with_capacity(n_poses);
    let mut t = 0.0;
    let mut prev: Option<Vec<f64>> = None;
    for k in 0..n_poses {
        let target = match cfg.targets.get(k) {
            Some((q, _)) => q.clone(),
            None => random_joints_near(rng, nominal, &home, range),
        };
        let from = prev.clone().unwrap_or_else(|| target.clone());
        let dq = from
            .iter()
            .zip(&target)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let t_move = if prev.is_none() {
            0.0
        } else {
            (1.875 * dq / vmax).max(cfg.min_move_s)
        };
        let dwell = match cfg.targets.get(k) {
            Some((_, d)) => *d,
            None => rng.random_range(cfg.dwell_s[0]..=cfg.dwell_s[1]),
        };
        let settle = (0..n)
            .map(|_| {
                (
                    cfg.settle_amplitude_deg.to_radians() * std_normal(rng),
                    rng.random_range(0.0..std::f64::consts::TAU),
                )
            })
            .collect();
        segments.push(Segment {
            t0: t,
            t_arrive: t + t_move,
            t_leave: t + t_move + dwell,
            from,
            to: target.clone(),
            settle,
        });
        t += t_move + dwell;
        prev = Some(target);
    }
    (segments, t)
}

/// The commanded joints at controller time t within `seg`: the minimum-jerk move, then the
/// target plus the decaying settling oscillation.
pub(super) fn q_cmd_at(cfg: &SessionConfig, seg: &Segment, t: f64) -> Vec<f64> {
    if t < seg.t_arrive {
        let s = minimum_jerk((t - seg.t0) / (seg.t_arrive - seg.t0).max(1e-12));
        seg.from
            .iter()
            .zip(&seg.to)
            .map(|(a, b)| a + (b - a) * s)
            .collect()
    } else {
        let dt = t - seg.t_arrive;
        let decay = (-dt / cfg.settle_tau_s.max(1e-9)).exp();
        let w = std::f64::consts::TAU * cfg.settle_freq_hz;
        seg.to
            .iter()
            .zip(&seg.settle)
            .map(|(q, (amp, ph))| q + amp * decay * ((w * dt + ph).sin() - ph.sin() * (-dt * 50.0).exp()))
            .collect()
    }
}

/// The controller joint log: times (ns) and encoder readings with noise.
pub(super) fn joint_log(
    cfg: &SessionConfig,
    segments: &[Segment],
    t_total: f64,
    rng: &mut ChaCha8Rng,
) -> (Vec<i64>, Vec<Vec<f64>>) {
    let enc = cfg.encoder_noise_deg.to_radians();
    let dt_joint = 1.0 / cfg.joint_rate_hz;
    let n_joint = (t_total / dt_joint).floor() as usize + 1;
    let mut joint_t_ns = Vec::with_capacity(n_joint);
    let mut joint_q = Vec::with_capacity(n_joint);
    let mut seg_i = 0;
    for k in 0..n_joint {
        let t = k as f64 * dt_joint;
        while seg_i + 1 < segments.len() && t >= segments[seg_i].t_leave {
            seg_i += 1;
        }
        let q = q_cmd_at(cfg, &segments[seg_i], t);
        joint_t_ns.push((t * 1e9).round() as i64);
        joint_q.push(q.iter().map(|x| x + enc * std_normal(rng)).collect());
    }
    (joint_t_ns, joint_q)
}
