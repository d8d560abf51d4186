//! Simulation: building blocks (random poses near a home pose, hidden geometric errors of an
//! "actual" robot, laser-tracker noise), all seeded by the caller's RNG, and whole recorded
//! sessions ([`session`]).

pub mod files;
pub mod plan_file;
pub mod session;
pub mod sockets;
pub mod truth;

use crate::lie::{Se3, Twist};
use crate::model::Model;
use nalgebra::Vector3;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// Home pose (rad) around which the paper's ±15° poses are drawn: a bent, non-singular
/// PA-10 posture (S2 = 30°, E1 = 60°, W1 = 30°). The paper does not give its home pose.
pub fn paper_home_pose() -> Vec<f64> {
    [0.0f64, 30.0, 0.0, 60.0, 0.0, 30.0, 0.0]
        .iter()
        .map(|d| d.to_radians())
        .collect()
}

/// A standard normal sample (Box–Muller; deterministic for a given RNG state).
pub fn std_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random_range(0.0..1.0); // (0, 1]
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Uniform random joint vector within ±`range` of `home`, clipped to the joint limits.
pub fn random_joints_near(rng: &mut ChaCha8Rng, model: &Model, home: &[f64], range: f64) -> Vec<f64> {
    model
        .joints
        .iter()
        .zip(home)
        .map(|(j, h)| (h + rng.random_range(-range..=range)).clamp(j.lower, j.upper))
        .collect()
}

/// Magnitudes of the hidden geometric errors added to every T_{i-1,i}(0).
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorProfile {
    /// Standard deviation of each translational component (m).
    pub trans_std_m: f64,
    /// Standard deviation of each rotational component (rad).
    pub rot_std_rad: f64,
}

impl Default for ErrorProfile {
    fn default() -> Self {
        ErrorProfile {
            trans_std_m: 0.002,
            rot_std_rad: 0.002,
        }
    }
}

/// T e^{δ̂} with δ ~ N(0, σ) per component: σ_t (m) for v, σ_r (rad) for ω.
pub fn perturb_frame(t: &Se3, rng: &mut ChaCha8Rng, trans_std_m: f64, rot_std_rad: f64) -> Se3 {
    let mut d = Twist::zeros();
    for c in 0..6 {
        let s = if c < 3 { trans_std_m } else { rot_std_rad };
        d[c] = s * std_normal(rng);
    }
    *t * Se3::exp(&d)
}

/// The "actual" robot: every frame T_{i-1,i}(0) e^{δ̂}, δ ~ N(0, profile) per component.
pub fn perturb_model(nominal: &Model, rng: &mut ChaCha8Rng, profile: &ErrorProfile) -> Model {
    let mut actual = nominal.clone();
    for f in &mut actual.frames {
        *f = perturb_frame(f, rng, profile.trans_std_m, profile.rot_std_rad);
    }
    actual.name = format!("{}-actual", nominal.name);
    actual
}

/// Laser-tracker noise on a measured pose.
#[derive(Clone, Debug, PartialEq)]
pub struct MeasurementNoise {
    /// Per-axis position noise (m).
    pub pos_std_m: f64,
    /// Per-axis orientation noise (rad).
    pub rot_std_rad: f64,
}

impl MeasurementNoise {
    /// Leica tracker + T-Mac: about 15 µm position, 0.01° orientation.
    pub fn leica_tmac() -> Self {
        MeasurementNoise {
            pos_std_m: 15e-6,
            rot_std_rad: 0.01f64.to_radians(),
        }
    }
}

/// Adds position noise in the base frame and orientation noise in the tool frame.
pub fn add_noise(rng: &mut ChaCha8Rng, t: &Se3, noise: &MeasurementNoise) -> Se3 {
    let dp = Vector3::new(std_normal(rng), std_normal(rng), std_normal(rng)) * noise.pos_std_m;
    let dw = Vector3::new(std_normal(rng), std_normal(rng), std_normal(rng)) * noise.rot_std_rad;
    Se3::new(t.rot * crate::lie::so3_exp(&dw), t.trans + dp)
}
