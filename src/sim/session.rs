//! Simulated calibration-cell session: the raw logs a robot controller and a laser tracker
//! record while the arm visits dwell poses, with the hidden ground truth kept apart.
//!
//! - The **actual robot** is the nominal model with hidden errors in every T_{i-1,i}(0)
//!   (link frames and, larger in rotation, the tool/T-Mac mounting), plus **unmodelled
//!   errors** no geometric calibration removes: joint compliance under gravity (the link
//!   angle is the encoder angle plus c·τ_gravity(q)) and encoder noise.
//! - The **tracker** stands `tracker_distance_m` away with an arbitrary orientation; its clock
//!   runs τ = offset + (1 + drift)·t against the controller clock t.
//! - **Motion**: targets within ±range of a home pose; minimum-jerk moves; a decaying
//!   settling oscillation after each arrival; dwells of `dwell_s` seconds.
//! - **Tracker faults**: beam-break dropouts (runs of samples flagged 1 with empty fields) and
//!   rare gross outliers (status 0, so only a consistency check can catch them).
//!
//! Everything is drawn from one seeded ChaCha8 stream, so a config gives identical logs.
//! This module only computes; the `simulate` command writes the files.

use super::{perturb_frame, random_joints_near, std_normal};
use crate::lie::{Se3, so3_exp};
use crate::model::Model;
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Tracker export format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrackerFormat {
    /// 6D pose of a T-Mac probe: position (mm) + unit quaternion (w, x, y, z).
    Tmac,
    /// Three SMR reflector positions (mm) per sample, from a nest on the tool.
    Smr3,
}

/// Session parameters (the TOML of `poecal simulate --config`). Units are in the names.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SessionConfig {
    /// Seed of every random draw.
    pub seed: u64,
    /// Seed of the hidden geometric errors only, so that several sessions of one robot share
    /// its geometry (default: drawn from `seed` like everything else).
    pub robot_seed: Option<u64>,
    /// Nominal model file, relative to the config file.
    pub model: String,
    /// Number of dwell poses.
    pub n_poses: usize,
    /// Home pose (deg) around which targets are drawn.
    pub home_deg: Vec<f64>,
    /// Targets are uniform within ±range_deg of home (the paper's tracker constraint: 15°).
    pub range_deg: f64,
    /// Controller joint log rate (Hz).
    pub joint_rate_hz: f64,
    /// Tracker sample rate (Hz).
    pub tracker_rate_hz: f64,
    /// Dwell duration range (s).
    pub dwell_s: [f64; 2],
    /// Peak joint speed of the minimum-jerk moves (deg/s).
    pub max_joint_speed_deg_s: f64,
    /// Shortest move (s).
    pub min_move_s: f64,
    /// Settling oscillation after arrival: amplitude (deg), decay time (s), frequency (Hz).
    pub settle_amplitude_deg: f64,
    pub settle_tau_s: f64,
    pub settle_freq_hz: f64,
    /// Hidden error, 1σ per component, of link frames T_{i-1,i}(0), i = 1..n.
    pub frame_trans_std_m: f64,
    pub frame_rot_std_rad: f64,
    /// Hidden error, 1σ per component, of the tool (T-Mac / nest) frame T_{n,n+1}(0).
    pub tool_trans_std_m: f64,
    pub tool_rot_std_rad: f64,
    /// Joint compliance (rad/(N·m)), the same for every joint.
    pub compliance_rad_per_nm: f64,
    /// Point masses (kg) at the origins of frames 1..n+1 (gravity load for compliance).
    pub link_masses_kg: Vec<f64>,
    /// Encoder noise, 1σ per sample (deg).
    pub encoder_noise_deg: f64,
    /// Tracker export format.
    pub tracker_format: TrackerFormat,
    /// Distance of the tracker from the robot base (m).
    pub tracker_distance_m: f64,
    /// Tracker position noise per axis: constant (µm) plus a distance-proportional part (µm/m).
    pub tracker_pos_noise_um: f64,
    pub tracker_pos_noise_um_per_m: f64,
    /// T-Mac orientation noise per axis (deg).
    pub tracker_rot_noise_deg: f64,
    /// Tracker clock: τ = offset + (1 + drift)·t.
    pub clock_offset_ms: f64,
    pub clock_drift_ppm: f64,
    /// Beam breaks: expected number per minute and duration range (s).
    pub dropouts_per_min: f64,
    pub dropout_s: [f64; 2],
    /// Probability that a tracker sample is a gross outlier, and the outlier size (mm).
    pub outlier_probability: f64,
    pub outlier_mm: f64,
    /// SMR nest: reflector positions in the tool frame (mm).
    pub smr_nest_mm: [[f64; 3]; 3],
}

impl Default for SessionConfig {
    fn default() -> Self {
        SessionConfig {
            seed: 1,
            robot_seed: None,
            model: "../models/pa10.toml".into(),
            n_poses: 300,
            home_deg: vec![0.0, 30.0, 0.0, 60.0, 0.0, 30.0, 0.0],
            range_deg: 15.0,
            joint_rate_hz: 50.0,
            tracker_rate_hz: 20.0,
            dwell_s: [1.0, 3.0],
            max_joint_speed_deg_s: 30.0,
            min_move_s: 0.5,
            settle_amplitude_deg: 0.02,
            settle_tau_s: 0.15,
            settle_freq_hz: 4.0,
            frame_trans_std_m: 0.0028,
            frame_rot_std_rad: 0.001,
            tool_trans_std_m: 0.0028,
            tool_rot_std_rad: 0.055,
            compliance_rad_per_nm: 2e-5,
            link_masses_kg: vec![5.0, 5.0, 4.0, 4.0, 2.5, 2.5, 1.0, 1.5],
            encoder_noise_deg: 0.001,
            tracker_format: TrackerFormat::Tmac,
            tracker_distance_m: 3.0,
            tracker_pos_noise_um: 15.0,
            tracker_pos_noise_um_per_m: 6.0,
            tracker_rot_noise_deg: 0.01,
            clock_offset_ms: 37.0,
            clock_drift_ppm: 20.0,
            dropouts_per_min: 2.0,
            dropout_s: [0.2, 1.5],
            outlier_probability: 0.002,
            outlier_mm: 5.0,
            smr_nest_mm: [[50.0, 0.0, 0.0], [-25.0, 43.3, 0.0], [-25.0, -43.3, 0.0]],
        }
    }
}

/// Errors of session simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("invalid simulation config: {0}")]
    Config(String),
    #[error("rendering {file}: {source}")]
    Render {
        file: &'static str,
        #[source]
        source: toml::ser::Error,
    },
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
}

/// One true dwell (controller clock).
#[derive(Clone, Debug, PartialEq)]
pub struct TrueDwell {
    pub pose_id: i64,
    pub t_start_ns: i64,
    pub t_end_ns: i64,
    /// Commanded joint vector = mean encoder reading (rad).
    pub q_cmd: Vec<f64>,
    /// Link-side joint vector with gravity compliance (rad).
    pub q_link: Vec<f64>,
    /// True tool pose in the robot base frame.
    pub t_base_tool: Se3,
    /// True tool pose in the tracker frame.
    pub t_tracker_tool: Se3,
}

/// One tracker sample: tracker-clock time and either a 6D pose or three points (tracker frame).
#[derive(Clone, Debug, PartialEq)]
pub struct TrackerSample {
    pub time_s: f64,
    /// None during a beam break.
    pub pose: Option<Se3>,
    pub points: Option<[Vector3<f64>; 3]>,
    pub status: i32,
}

/// A simulated session: raw logs and hidden truth.
#[derive(Clone, Debug)]
pub struct Session {
    pub config: SessionConfig,
    pub actual: Model,
    pub t_tracker_base: Se3,
    pub joint_t_ns: Vec<i64>,
    /// Encoder readings (rad), one Vec per sample.
    pub joint_q: Vec<Vec<f64>>,
    pub tracker: Vec<TrackerSample>,
    pub dwells: Vec<TrueDwell>,
    /// Tracker-clock intervals of beam breaks (s).
    pub dropouts: Vec<(f64, f64)>,
    /// Tracker-clock times of injected outliers (s).
    pub outliers: Vec<f64>,
}

impl Session {
    /// The true dwell poses as calibration measurements (commanded joints, true base-frame
    /// tool pose): for truth checks that bypass ingest.
    pub fn truth_measurements(&self) -> Vec<crate::identification::Measurement> {
        self.dwells
            .iter()
            .map(|d| crate::identification::Measurement {
                pose_id: d.pose_id,
                q: d.q_cmd.clone(),
                t_meas: d.t_base_tool,
            })
            .collect()
    }
}

/// Gravity (m/s²) along −z of the robot base.
const G: f64 = 9.81;

/// Link-side joint angles: encoder angles plus compliance · gravity torque about each axis,
/// τ_i = Σ_{j ≥ i} ((p_j − o_i) × m_j g) · z_i, masses at the frame origins after joint i.
pub fn compliant_joints(model: &Model, q: &[f64], masses: &[f64], c: f64) -> Vec<f64> {
    if c == 0.0 {
        return q.to_vec();
    }
    let fk = model.fk_unchecked(q);
    let n = model.n_joints();
    let g = Vector3::new(0.0, 0.0, -G);
    (0..n)
        .map(|i| {
            let axis_frame = fk.frames[i]; // joint i+1 turns about its z
            let o = axis_frame.trans;
            let z = axis_frame.rot.column(2).into_owned();
            let mut tau = 0.0;
            for j in (i + 1)..=n {
                let m = masses.get(j).copied().unwrap_or(0.0);
                tau += (fk.frames[j].trans - o).cross(&(g * m)).dot(&z);
            }
            q[i] + c * tau
        })
        .collect()
}

fn minimum_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

struct Segment {
    t0: f64,
    t_arrive: f64,
    t_leave: f64,
    from: Vec<f64>,
    to: Vec<f64>,
    settle: Vec<(f64, f64)>, // per joint (amplitude rad, phase rad)
}

impl SessionConfig {
    fn validate(&self, n: usize) -> Result<(), SimError> {
        let bad = |m: String| Err(SimError::Config(m));
        if self.n_poses == 0 {
            return bad("n_poses must be at least 1".into());
        }
        if self.home_deg.len() != n {
            return bad(format!(
                "home_deg has {} values, the model has {n} joints",
                self.home_deg.len()
            ));
        }
        if !(self.joint_rate_hz > 0.0 && self.tracker_rate_hz > 0.0) {
            return bad("joint_rate_hz and tracker_rate_hz must be positive".into());
        }
        if !(self.dwell_s[0] > 0.0 && self.dwell_s[0] <= self.dwell_s[1]) {
            return bad("dwell_s must be [min, max] with 0 < min <= max".into());
        }
        if !(self.max_joint_speed_deg_s > 0.0 && self.min_move_s > 0.0) {
            return bad("max_joint_speed_deg_s and min_move_s must be positive".into());
        }
        if self.link_masses_kg.len() != n + 1 {
            return bad(format!("link_masses_kg needs {} values (frames 1..n+1)", n + 1));
        }
        if !(self.dropout_s[0] > 0.0 && self.dropout_s[0] <= self.dropout_s[1]) {
            return bad("dropout_s must be [min, max] with 0 < min <= max".into());
        }
        Ok(())
    }
}

/// Simulates a session of `nominal` under `cfg`.
pub fn simulate(nominal: &Model, cfg: &SessionConfig) -> Result<Session, SimError> {
    let n = nominal.n_joints();
    cfg.validate(n)?;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    // The actual robot.
    let mut robot_rng = cfg.robot_seed.map(ChaCha8Rng::seed_from_u64);
    let mut actual = nominal.clone();
    for (i, f) in actual.frames.iter_mut().enumerate() {
        let (ts, rs) = if i == n {
            (cfg.tool_trans_std_m, cfg.tool_rot_std_rad)
        } else {
            (cfg.frame_trans_std_m, cfg.frame_rot_std_rad)
        };
        *f = perturb_frame(f, robot_rng.as_mut().unwrap_or(&mut rng), ts, rs);
    }
    actual.name = format!("{}-actual", nominal.name);
    // The tracker: a few metres away, looking roughly at the robot, arbitrary orientation.
    let az = rng.random_range(0.0..std::f64::consts::TAU);
    let pos = Vector3::new(az.cos(), az.sin(), 0.0) * cfg.tracker_distance_m + Vector3::new(0.0, 0.0, 0.4);
    let axis = Vector3::new(std_normal(&mut rng), std_normal(&mut rng), std_normal(&mut rng)).normalize();
    let rot = so3_exp(&(axis * rng.random_range(0.0..std::f64::consts::PI)));
    let t_base_tracker = Se3::new(rot, pos);
    let t_tracker_base = t_base_tracker.inverse();

    // Targets and timing.
    let home: Vec<f64> = cfg.home_deg.iter().map(|d| d.to_radians()).collect();
    let range = cfg.range_deg.to_radians();
    let vmax = cfg.max_joint_speed_deg_s.to_radians();
    let mut segments: Vec<Segment> = Vec::with_capacity(cfg.n_poses);
    let mut t = 0.0;
    let mut prev: Option<Vec<f64>> = None;
    for _ in 0..cfg.n_poses {
        let target = random_joints_near(&mut rng, nominal, &home, range);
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
        let dwell = rng.random_range(cfg.dwell_s[0]..=cfg.dwell_s[1]);
        let settle = (0..n)
            .map(|_| {
                (
                    cfg.settle_amplitude_deg.to_radians() * std_normal(&mut rng),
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
    let t_total = t;
    let q_cmd_at = |seg: &Segment, t: f64| -> Vec<f64> {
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
    };

    // Joint log (controller clock), encoder noise.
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
        let q = q_cmd_at(&segments[seg_i], t);
        joint_t_ns.push((t * 1e9).round() as i64);
        joint_q.push(q.iter().map(|x| x + enc * std_normal(&mut rng)).collect());
    }

    // Beam breaks (tracker clock): a Poisson process.
    let offset_s = cfg.clock_offset_ms * 1e-3;
    let drift = cfg.clock_drift_ppm * 1e-6;
    let tau_end = offset_s + (1.0 + drift) * t_total;
    let mut dropouts = Vec::new();
    if cfg.dropouts_per_min > 0.0 {
        let rate = cfg.dropouts_per_min / 60.0;
        let mut tau = offset_s;
        loop {
            let u: f64 = 1.0 - rng.random_range(0.0..1.0);
            tau += -u.ln() / rate;
            if tau >= tau_end {
                break;
            }
            let len = rng.random_range(cfg.dropout_s[0]..=cfg.dropout_s[1]);
            dropouts.push((tau, tau + len));
            tau += len;
        }
    }

    // Tracker log.
    let dt_tr = 1.0 / cfg.tracker_rate_hz;
    let first = (offset_s / dt_tr).ceil() as i64;
    let last = (tau_end / dt_tr).floor() as i64;
    let mut tracker = Vec::with_capacity((last - first + 1).max(0) as usize);
    let mut outliers = Vec::new();
    let rot_noise = cfg.tracker_rot_noise_deg.to_radians();
    let nest: Vec<Vector3<f64>> = cfg
        .smr_nest_mm
        .iter()
        .map(|p| Vector3::new(p[0], p[1], p[2]) * 1e-3)
        .collect();
    let mut seg_i = 0;
    let mut drop_i = 0;
    for k in first..=last {
        let tau = k as f64 * dt_tr;
        let t = (tau - offset_s) / (1.0 + drift);
        while seg_i + 1 < segments.len() && t >= segments[seg_i].t_leave {
            seg_i += 1;
        }
        while drop_i < dropouts.len() && tau >= dropouts[drop_i].1 {
            drop_i += 1;
        }
        let q_cmd = q_cmd_at(&segments[seg_i], t);
        let q_link = compliant_joints(&actual, &q_cmd, &cfg.link_masses_kg, cfg.compliance_rad_per_nm);
        let t_tr_tool = t_tracker_base * actual.fk_unchecked(&q_link).end;
        // Noise draws happen for every sample (also during dropouts) so that a fault does not
        // shift the random stream of later samples.
        let dist = (t_tr_tool.trans).norm();
        let sp = (cfg.tracker_pos_noise_um + cfg.tracker_pos_noise_um_per_m * dist) * 1e-6;
        let noise3 = |rng: &mut ChaCha8Rng| Vector3::new(std_normal(rng), std_normal(rng), std_normal(rng));
        let dp = noise3(&mut rng) * sp;
        let dw = noise3(&mut rng) * rot_noise;
        let dps = [
            noise3(&mut rng) * sp,
            noise3(&mut rng) * sp,
            noise3(&mut rng) * sp,
        ];
        let is_outlier = rng.random_range(0.0..1.0) < cfg.outlier_probability;
        let outlier_dir = noise3(&mut rng).normalize() * cfg.outlier_mm * 1e-3;
        let in_dropout = drop_i < dropouts.len() && tau >= dropouts[drop_i].0 && tau < dropouts[drop_i].1;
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
        let sample = match cfg.tracker_format {
            TrackerFormat::Tmac => TrackerSample {
                time_s: tau,
                pose: Some(Se3::new(
                    t_tr_tool.rot * so3_exp(&dw),
                    t_tr_tool.trans + dp + jump,
                )),
                points: None,
                status: 0,
            },
            TrackerFormat::Smr3 => TrackerSample {
                time_s: tau,
                pose: None,
                points: Some([
                    t_tr_tool.transform_point(&nest[0]) + dps[0] + jump,
                    t_tr_tool.transform_point(&nest[1]) + dps[1],
                    t_tr_tool.transform_point(&nest[2]) + dps[2],
                ]),
                status: 0,
            },
        };
        tracker.push(sample);
    }

    let dwells = segments
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let q_link = compliant_joints(&actual, &s.to, &cfg.link_masses_kg, cfg.compliance_rad_per_nm);
            let t_base_tool = actual.fk_unchecked(&q_link).end;
            TrueDwell {
                pose_id: i as i64,
                t_start_ns: (s.t_arrive * 1e9).round() as i64,
                t_end_ns: (s.t_leave * 1e9).round() as i64,
                q_cmd: s.to.clone(),
                q_link,
                t_base_tool,
                t_tracker_tool: t_tracker_base * t_base_tool,
            }
        })
        .collect();
    Ok(Session {
        config: cfg.clone(),
        actual,
        t_tracker_base,
        joint_t_ns,
        joint_q,
        tracker,
        dwells,
        dropouts,
        outliers,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identification::{self, DeviationSummary};
    use crate::measurement::{self, CalibOptions};

    fn pa10() -> Model {
        Model::from_toml_str(include_str!("../../datasets/models/pa10.toml"), "pa10").unwrap()
    }

    fn small(format: TrackerFormat) -> SessionConfig {
        SessionConfig {
            n_poses: 80,
            tracker_format: format,
            ..SessionConfig::default()
        }
    }

    #[test]
    fn same_seed_same_session() {
        let m = pa10();
        let a = simulate(&m, &small(TrackerFormat::Tmac)).unwrap();
        let b = simulate(&m, &small(TrackerFormat::Tmac)).unwrap();
        assert_eq!(a.joint_q, b.joint_q);
        assert_eq!(a.tracker, b.tracker);
        assert_eq!(a.dwells, b.dwells);
        let c = simulate(
            &m,
            &SessionConfig {
                seed: 2,
                ..small(TrackerFormat::Tmac)
            },
        )
        .unwrap();
        assert_ne!(a.dwells[0].q_cmd, c.dwells[0].q_cmd);
    }

    #[test]
    fn tracker_samples_match_truth_within_noise() {
        let m = pa10();
        let cfg = small(TrackerFormat::Tmac);
        let s = simulate(&m, &cfg).unwrap();
        let offset = cfg.clock_offset_ms * 1e-3;
        let drift = cfg.clock_drift_ppm * 1e-6;
        let mut checked = 0;
        let mut sum_sq = 0.0;
        for d in &s.dwells {
            // Samples well inside the dwell (after settling), mapped to the controller clock.
            let (a, b) = (d.t_start_ns as f64 * 1e-9 + 0.5, d.t_end_ns as f64 * 1e-9 - 0.05);
            for smp in &s.tracker {
                let t = (smp.time_s - offset) / (1.0 + drift);
                if t < a || t > b || s.outliers.contains(&smp.time_s) {
                    continue;
                }
                if let Some(p) = &smp.pose {
                    let e = (p.trans - d.t_tracker_tool.trans).norm();
                    sum_sq += e * e;
                    checked += 1;
                    assert!(e < 2e-4, "sample {e} m from the true dwell pose");
                    assert!(crate::lie::rotation_distance(&p.rot, &d.t_tracker_tool.rot) < 1e-3);
                }
            }
        }
        assert!(checked > 500, "{checked}");
        // ≈ √3 · (15 + 6·d) µm with d ≈ 3 m: about 57 µm RMS in 3D.
        let rms = (sum_sq / checked as f64).sqrt();
        assert!(rms > 3e-5 && rms < 9e-5, "RMS tracker error {rms}");
        assert!(!s.dropouts.is_empty());
        assert!(s.tracker.iter().any(|x| x.status == 1 && x.pose.is_none()));
    }

    #[test]
    fn smr_nest_keeps_its_shape() {
        let m = pa10();
        let s = simulate(&m, &small(TrackerFormat::Smr3)).unwrap();
        let cfg = small(TrackerFormat::Smr3);
        let d12 = {
            let a = cfg.smr_nest_mm[0];
            let b = cfg.smr_nest_mm[1];
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt() * 1e-3
        };
        let mut n = 0;
        for smp in &s.tracker {
            if let Some(p) = &smp.points
                && !s.outliers.contains(&smp.time_s)
            {
                assert!(((p[0] - p[1]).norm() - d12).abs() < 4e-4);
                n += 1;
            }
        }
        assert!(n > 1000);
    }

    /// The default profile gives a paper-like pre-calibration error, and calibrating on the
    /// true dwell poses (bypassing ingest) leaves only the unmodelled floor.
    #[test]
    fn error_profile_and_calibration_floor() {
        let m = pa10();
        let cfg = SessionConfig {
            n_poses: 110,
            ..SessionConfig::default()
        };
        let s = simulate(&m, &cfg).unwrap();
        let meas = s.truth_measurements();
        let (cal, ver) = meas.split_at(50);
        let before = DeviationSummary::from_deviations(&identification::evaluate(&m, ver));
        assert!(
            before.mean_pos_m > 0.006 && before.mean_pos_m < 0.02,
            "{before:?}"
        );
        assert!(
            before.mean_rot_rad > 0.03 && before.mean_rot_rad < 0.12,
            "{before:?}"
        );
        let c = measurement::calibrate(&m, cal, &CalibOptions::default()).unwrap();
        let after = DeviationSummary::from_deviations(&identification::evaluate(&c.model, ver));
        // Compliance is not a geometric error: a floor remains, far below the start.
        assert!(after.mean_pos_m < 0.05 * before.mean_pos_m, "{after:?}");
        assert!(after.mean_pos_m > 1e-6, "the floor should not be zero: {after:?}");
        // Without compliance the same calibration is exact.
        let exact = simulate(
            &m,
            &SessionConfig {
                compliance_rad_per_nm: 0.0,
                ..cfg
            },
        )
        .unwrap();
        let meas = exact.truth_measurements();
        let c = measurement::calibrate(&m, &meas[..50], &CalibOptions::default()).unwrap();
        let e = DeviationSummary::from_deviations(&identification::evaluate(&c.model, &meas[50..]));
        assert!(e.max_pos_m < 1e-9, "{e:?}");
    }
}
