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
//! - **Formats**: a T-Mac (6D pose; optionally an orientation error per dwell, as a
//!   marker-based 6D estimate has), a three-SMR nest, a single SMR, or motion-capture
//!   markers (k points with their own noise and occlusions).
//!
//! Everything is drawn from one seeded ChaCha8 stream, so a config gives identical logs.
//! This module only computes; the `simulate` command writes the files.

mod motion;
mod tracker;
pub mod unmodelled;

use super::{perturb_frame, std_normal};
use crate::lie::{Se3, so3_exp};
use crate::model::Model;
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Tracker export format (values in mm in the files written): the one sensor enum.
pub use crate::measurement::Sensor;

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
    /// Number of dwell poses (random targets within `range_deg` of home; with `plan`, the
    /// planned poses instead).
    pub n_poses: usize,
    /// Plan files (`poecal plan`'s `plan.csv`, relative to the config file) whose poses the
    /// arm visits in order, file after file, each dwelling for its `dwell_s`, instead of
    /// `n_poses` random targets. `poecal simulate` reads them into `targets`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub plan: Vec<String>,
    /// The planned targets (joint values, rad or m) and dwell times (s), from `plan`.
    #[serde(skip)]
    pub targets: Vec<(Vec<f64>, f64)>,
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
    /// Per-joint compliances (rad/(N·m); m/N for a prismatic joint) acting under the gravity
    /// torques of the model's own inertias, q_link = q − c ⊙ τ_g(q) — the model poecal
    /// identifies ([`crate::model::compliance`]); needs a model with inertias. Empty: none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub joint_compliance_rad_per_nm: Vec<f64>,
    /// Encoder noise, 1σ per sample (deg).
    pub encoder_noise_deg: f64,
    /// Tracker export format.
    pub tracker_format: Sensor,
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
    /// smr1: the reflector's position in the tool frame (mm). Off the flange axis: a point
    /// on the last joint's axis cannot identify that axis.
    #[serde(skip_serializing_if = "is_zero3")]
    pub smr1_offset_mm: [f64; 3],
    /// markers: the markers' positions in the tool frame (mm), marker 1, 2, …
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub markers_mm: Vec<[f64; 3]>,
    /// markers: position noise per axis of each marker (mm; motion capture: 0.1–0.3).
    #[serde(skip_serializing_if = "is_default_marker_noise")]
    pub marker_noise_mm: f64,
    /// markers: occlusions per marker (expected per minute) and their duration range (s).
    #[serde(skip_serializing_if = "is_default_occlusion_rate")]
    pub marker_occlusions_per_min: f64,
    #[serde(skip_serializing_if = "is_default_occlusion_s")]
    pub marker_occlusion_s: [f64; 2],
    /// T-Mac / 6D: an orientation error per dwell, 1σ per axis (deg), constant within the
    /// dwell as the error of a marker-based 6D estimate is (0.3–0.5° on real cells).
    #[serde(skip_serializing_if = "is_zero")]
    pub tracker_rot_dwell_noise_deg: f64,
    /// Unmodelled errors of a real arm: backlash, gear-transmission error, link deflection,
    /// thermal drift, tracker set-up error per dwell ([`unmodelled`]); none by default.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unmodelled: Option<unmodelled::UnmodelledConfig>,
    /// `simulate --format mcap`: the JointState topic's rate (Hz) when above `joint_rate_hz`:
    /// each encoder reading republished until the next, as a `joint_state_broadcaster` running
    /// faster than its encoder feed publishes it (the session file gets `drop_repeats = true`).
    /// None: one message per reading.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bag_joint_publish_hz: Option<f64>,
    /// `simulate --format mcap`: whether the bag has message indexes (16 bytes a message;
    /// true as rosbag2 writes them).
    #[serde(skip_serializing_if = "is_true")]
    pub bag_message_indexes: bool,
}

fn is_true(x: &bool) -> bool {
    *x
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

fn is_zero3(x: &[f64; 3]) -> bool {
    x.iter().all(|v| *v == 0.0)
}

const MARKER_NOISE_MM: f64 = 0.2;
const OCCLUSIONS_PER_MIN: f64 = 3.0;
const OCCLUSION_S: [f64; 2] = [0.2, 3.0];

fn is_default_marker_noise(x: &f64) -> bool {
    *x == MARKER_NOISE_MM
}

fn is_default_occlusion_rate(x: &f64) -> bool {
    *x == OCCLUSIONS_PER_MIN
}

fn is_default_occlusion_s(x: &[f64; 2]) -> bool {
    *x == OCCLUSION_S
}

impl Default for SessionConfig {
    fn default() -> Self {
        SessionConfig {
            seed: 1,
            robot_seed: None,
            model: "../models/pa10.toml".into(),
            n_poses: 300,
            plan: Vec::new(),
            targets: Vec::new(),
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
            joint_compliance_rad_per_nm: Vec::new(),
            encoder_noise_deg: 0.001,
            tracker_format: Sensor::Tmac,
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
            smr1_offset_mm: [0.0; 3],
            markers_mm: Vec::new(),
            marker_noise_mm: MARKER_NOISE_MM,
            marker_occlusions_per_min: OCCLUSIONS_PER_MIN,
            marker_occlusion_s: OCCLUSION_S,
            tracker_rot_dwell_noise_deg: 0.0,
            unmodelled: None,
            bag_joint_publish_hz: None,
            bag_message_indexes: true,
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

/// One tracker sample: tracker-clock time and either a 6D pose or points (tracker frame).
#[derive(Clone, Debug, PartialEq)]
pub struct TrackerSample {
    pub time_s: f64,
    /// None during a beam break.
    pub pose: Option<Se3>,
    /// The points by number (nest reflectors, the SMR, markers); None inside: not seen.
    pub points: Option<Vec<Option<Vector3<f64>>>>,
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
    /// Tracker-clock intervals in which each marker was hidden (s; markers only).
    pub occlusions: Vec<Vec<(f64, f64)>>,
    /// Tracker-clock times of injected outliers (s).
    pub outliers: Vec<f64>,
}

impl Session {
    /// The measured points in the tool frame (m): the SMR, the nest's reflectors, the
    /// markers; empty for a T-Mac.
    pub fn point_offsets(&self) -> Vec<Vector3<f64>> {
        let mm = |p: &[f64; 3]| Vector3::new(p[0], p[1], p[2]) * 1e-3;
        match self.config.tracker_format {
            Sensor::Tmac => Vec::new(),
            Sensor::Smr1 => vec![mm(&self.config.smr1_offset_mm)],
            Sensor::Smr3 => self.config.smr_nest_mm.iter().map(mm).collect(),
            Sensor::Markers => self.config.markers_mm.iter().map(mm).collect(),
        }
    }

    /// The true dwell poses as calibration measurements (commanded joints, true base-frame
    /// tool pose): for truth checks that bypass ingest.
    pub fn truth_measurements(&self) -> Vec<crate::identification::Measurement> {
        self.dwells
            .iter()
            .map(|d| crate::identification::Measurement {
                pose_id: d.pose_id,
                q: d.q_cmd.clone(),
                t_meas: d.t_base_tool,
                tau: None,
            })
            .collect()
    }
}

impl Session {
    /// The points a perfect point tracker would average per dwell (smr1: the SMR, markers:
    /// every marker, smr3: the three reflectors), in the base frame; None for a T-Mac.
    pub fn truth_points(&self) -> Option<crate::measurement::PointSet> {
        let offsets = self.point_offsets();
        if offsets.is_empty() {
            return None;
        }
        Some(crate::measurement::PointSet {
            markers: (1..=offsets.len() as i64).collect(),
            poses: self
                .dwells
                .iter()
                .map(|d| crate::measurement::PointPose {
                    pose_id: d.pose_id,
                    q: d.q_cmd.clone(),
                    points: offsets
                        .iter()
                        .map(|m| Some(d.t_base_tool.transform_point(m)))
                        .collect(),
                    tau: None,
                })
                .collect(),
        })
    }
}

/// Gravity (m/s²) along −z of the robot base.
const G: f64 = 9.81;

/// Link-side joint angles under gravity: the point masses' compliance ([`compliant_joints`]),
/// then the per-joint compliances under the model's own gravity torques, q − c ⊙ τ_g(q)
/// (`joint_compliance_rad_per_nm`; τ_g at the commanded q, as [`crate::model::compliance`]).
pub fn link_side(actual: &Model, q: &[f64], cfg: &SessionConfig) -> Vec<f64> {
    let q_link = compliant_joints(actual, q, &cfg.link_masses_kg, cfg.compliance_rad_per_nm);
    let c = &cfg.joint_compliance_rad_per_nm;
    match actual.gravity_torques(q) {
        Some(tau) if !c.is_empty() => q_link
            .iter()
            .zip(c)
            .zip(&tau)
            .map(|((q, c), t)| q - c * t)
            .collect(),
        _ => q_link,
    }
}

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

impl SessionConfig {
    fn validate(&self, n: usize) -> Result<(), SimError> {
        let bad = |m: String| Err(SimError::Config(m));
        if self.n_poses == 0 && self.targets.is_empty() {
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
        if !self.joint_compliance_rad_per_nm.is_empty() && self.joint_compliance_rad_per_nm.len() != n {
            return bad(format!(
                "joint_compliance_rad_per_nm has {} values, the model has {n} joints",
                self.joint_compliance_rad_per_nm.len()
            ));
        }
        if self.link_masses_kg.len() != n + 1 {
            return bad(format!("link_masses_kg needs {} values (frames 1..n+1)", n + 1));
        }
        if !(self.dropout_s[0] > 0.0 && self.dropout_s[0] <= self.dropout_s[1]) {
            return bad("dropout_s must be [min, max] with 0 < min <= max".into());
        }
        for (name, v) in [
            ("tracker_rot_noise_deg", self.tracker_rot_noise_deg),
            ("tracker_rot_dwell_noise_deg", self.tracker_rot_dwell_noise_deg),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return bad(format!(
                    "{name} = {v}: orientation noise is set in degrees, from 0 to 1 (a T-Mac: 0.01, marker-based 6D estimates: 0.3-0.5)"
                ));
            }
        }
        if let Some(u) = &self.unmodelled {
            u.validate().map_err(SimError::Config)?;
        }
        if self.tracker_format == Sensor::Markers {
            if self.markers_mm.is_empty() {
                return bad(
                    "tracker_format = \"markers\" needs markers_mm = [[x, y, z], ...] (mm, tool frame)"
                        .into(),
                );
            }
            if !(self.marker_noise_mm >= 0.0) {
                return bad("marker_noise_mm must be zero or positive".into());
            }
            if !(self.marker_occlusion_s[0] > 0.0 && self.marker_occlusion_s[0] <= self.marker_occlusion_s[1])
            {
                return bad("marker_occlusion_s must be [min, max] with 0 < min <= max".into());
            }
        }
        Ok(())
    }
}

/// The actual robot: the nominal frames with hidden errors (the tool frame's own sizes),
/// drawn from `robot_seed`'s stream when given.
fn actual_robot(nominal: &Model, cfg: &SessionConfig, rng: &mut ChaCha8Rng) -> Model {
    let n = nominal.n_joints();
    let mut robot_rng = cfg.robot_seed.map(ChaCha8Rng::seed_from_u64);
    let mut actual = nominal.clone();
    for (i, f) in actual.frames.iter_mut().enumerate() {
        let (ts, rs) = if i == n {
            (cfg.tool_trans_std_m, cfg.tool_rot_std_rad)
        } else {
            (cfg.frame_trans_std_m, cfg.frame_rot_std_rad)
        };
        *f = perturb_frame(f, robot_rng.as_mut().unwrap_or(&mut *rng), ts, rs);
    }
    actual.name = format!("{}-actual", nominal.name);
    // The truth model carries its compliances: T(q − c ⊙ τ_g(q)) is the robot ([`link_side`]).
    if !cfg.joint_compliance_rad_per_nm.is_empty() {
        actual.compliance = Some(cfg.joint_compliance_rad_per_nm.clone());
    }
    actual
}

/// The tracker: a few metres away, looking roughly at the robot, arbitrary orientation.
fn tracker_placement(cfg: &SessionConfig, rng: &mut ChaCha8Rng) -> Se3 {
    let az = rng.random_range(0.0..std::f64::consts::TAU);
    let pos = Vector3::new(az.cos(), az.sin(), 0.0) * cfg.tracker_distance_m + Vector3::new(0.0, 0.0, 0.4);
    let axis = Vector3::new(std_normal(rng), std_normal(rng), std_normal(rng)).normalize();
    let rot = so3_exp(&(axis * rng.random_range(0.0..std::f64::consts::PI)));
    Se3::new(rot, pos)
}

/// The true dwells: commanded joints, link-side joints and the true tool pose.
fn true_dwells(
    actual: &Model,
    cfg: &SessionConfig,
    segments: &[motion::Segment],
    t_tracker_base: &Se3,
    effects: Option<&unmodelled::Effects>,
) -> Vec<TrueDwell> {
    segments
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let (q_link, t_base_tool) = match effects {
                Some(e) => e.tool_pose(actual, cfg, s, &s.to, s.t_arrive),
                None => {
                    let q = link_side(actual, &s.to, cfg);
                    let t = actual.fk_unchecked(&q).end;
                    (q, t)
                }
            };
            TrueDwell {
                pose_id: i as i64,
                t_start_ns: (s.t_arrive * 1e9).round() as i64,
                t_end_ns: (s.t_leave * 1e9).round() as i64,
                q_cmd: s.to.clone(),
                q_link,
                t_base_tool,
                t_tracker_tool: *t_tracker_base * t_base_tool,
            }
        })
        .collect()
}

/// Simulates a session of `nominal` under `cfg`. Every draw comes from one ChaCha8 stream
/// in a fixed order: the actual robot, the tracker's placement, the dwell plan, the joint
/// log, the beam breaks, (markers) the occlusions, the tracker log.
pub fn simulate(nominal: &Model, cfg: &SessionConfig) -> Result<Session, SimError> {
    cfg.validate(nominal.n_joints())?;
    if !cfg.joint_compliance_rad_per_nm.is_empty() && nominal.mass.is_none() {
        return Err(SimError::Config(format!(
            "joint_compliance_rad_per_nm acts under the gravity torques of the model's inertias, and model {} has none (poecal model from-urdf keeps a URDF's <inertial>s)",
            nominal.name
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let actual = actual_robot(nominal, cfg, &mut rng);
    let t_tracker_base = tracker_placement(cfg, &mut rng).inverse();
    let (segments, t_total) = motion::plan(nominal, cfg, &mut rng);
    let (joint_t_ns, joint_q) = motion::joint_log(cfg, &segments, t_total, &mut rng);
    let offset_s = cfg.clock_offset_ms * 1e-3;
    let drift = cfg.clock_drift_ppm * 1e-6;
    let clock = tracker::Clock {
        offset_s,
        drift,
        tau_end: offset_s + (1.0 + drift) * t_total,
    };
    let dropouts = tracker::dropouts(cfg, clock, &mut rng);
    let occlusions = tracker::occlusions(cfg, clock, &mut rng);
    let dwell_rot = tracker::dwell_rotation_errors(cfg, segments.len());
    let effects = unmodelled::Effects::draw(cfg, nominal.n_joints(), segments.len());
    let scene = tracker::Scene {
        cfg,
        actual: &actual,
        t_tracker_base,
        segments: &segments,
        clock,
        dropouts: &dropouts,
        occlusions: &occlusions,
        dwell_rot: &dwell_rot,
        effects: effects.as_ref(),
    };
    let (tracker, outliers) = tracker::log(&scene, &mut rng);
    let dwells = true_dwells(&actual, cfg, &segments, &t_tracker_base, effects.as_ref());
    Ok(Session {
        config: cfg.clone(),
        actual,
        t_tracker_base,
        joint_t_ns,
        joint_q,
        tracker,
        dwells,
        dropouts,
        occlusions,
        outliers,
    })
}

#[cfg(test)]
mod tests;
