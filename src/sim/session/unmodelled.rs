//! Unmodelled errors of a real arm, which no geometric (local POE) calibration removes, and
//! which set the floor of real calibrations at millimetres (the paper: 4.9 mm after 50
//! random poses):
//!
//! - **Backlash**: the link rests `backlash_deg` away from the motor side, against the
//!   direction of the last move (friction holds it back), unless the gravity torque about
//!   the joint exceeds `backlash_preload_nm`, which holds it on the gravity side:
//!   Δq_i = b · sign(τ_i) if |τ_i| > τ_p, else −b · sign(q_to,i − q_from,i).
//! - **Gear-transmission error**: per joint a sum of harmonics of the output angle,
//!   Δq_i = Σ_h a_ih sin(h q_i + φ_ih), h in `transmission_harmonics` (cycles per output
//!   revolution; harmonics above ~6 vary within the ±15° of a session and so do not fold
//!   into a joint offset), a_ih ~ N(0, `transmission_deg`), φ uniform.
//! - **Link deflection**: each link bends under the gravity moment of what it carries,
//!   M_i = Σ_{j ≥ i} (p_j − o_i) × m_j g; its part across the joint axis (the part along
//!   it is the joint compliance of [`super::compliant_joints`]) tilts everything after
//!   joint i about o_i by θ_i = k (M_i − (M_i·z_i) z_i).
//! - **Thermal drift**: over the session the arm warms, ε(t) = 1 − e^{−t/τ}: link lengths
//!   grow by `thermal_ppm` · ε (the tool position about the first joint's origin scales)
//!   and the base (stand, floor) shifts by `thermal_drift_mm` · ε.
//! - **Tracker set-up error per dwell**: a position error constant within a dwell,
//!   1σ `tracker_pos_dwell_noise_mm` per axis (refraction, target-nest seating), beside the
//!   per-dwell orientation error `tracker_rot_dwell_noise_deg` of the session config.
//!
//! The per-joint draws come from a stream of their own (seeded by the robot's seed), so a
//! config without `[unmodelled]` draws exactly what it drew before.

use super::motion::Segment;
use super::{G, SessionConfig};
use crate::lie::{Se3, so3_exp};
use crate::model::Model;
use crate::sim::std_normal;
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The `[unmodelled]` table of a session config (all zero: no effect).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UnmodelledConfig {
    /// Backlash: the link's offset from the motor side (deg).
    pub backlash_deg: f64,
    /// Gravity torque (N·m) above which the link rests on the gravity side.
    pub backlash_preload_nm: f64,
    /// Gear-transmission error: 1σ amplitude of each harmonic (deg).
    pub transmission_deg: f64,
    /// Harmonics (cycles per output revolution).
    pub transmission_harmonics: Vec<f64>,
    /// Link bending compliance (rad/(N·m)).
    pub deflection_rad_per_nm: f64,
    /// Link length growth at the end of the warm-up (ppm) and the warm-up time constant (s).
    pub thermal_ppm: f64,
    pub thermal_tau_s: f64,
    /// Base shift at the end of the warm-up (mm, base frame).
    pub thermal_drift_mm: [f64; 3],
    /// Tracker position error per dwell, 1σ per axis (mm).
    pub tracker_pos_dwell_noise_mm: f64,
}

impl UnmodelledConfig {
    pub(super) fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("backlash_deg", self.backlash_deg),
            ("backlash_preload_nm", self.backlash_preload_nm),
            ("transmission_deg", self.transmission_deg),
            ("deflection_rad_per_nm", self.deflection_rad_per_nm),
            ("thermal_tau_s", self.thermal_tau_s),
            ("tracker_pos_dwell_noise_mm", self.tracker_pos_dwell_noise_mm),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("unmodelled.{name} = {v}: must be zero or positive"));
            }
        }
        if !(self.backlash_deg <= 1.0 && self.transmission_deg <= 1.0) {
            return Err(
                "unmodelled.backlash_deg and transmission_deg are set in degrees, from 0 to 1".into(),
            );
        }
        if (self.thermal_ppm != 0.0 || self.thermal_drift_mm.iter().any(|x| *x != 0.0))
            && self.thermal_tau_s <= 0.0
        {
            return Err("unmodelled.thermal_tau_s must be positive when a thermal drift is set".into());
        }
        Ok(())
    }
}

/// The drawn unmodelled errors of one robot and session.
#[derive(Clone, Debug, Default)]
pub struct Effects {
    cfg: UnmodelledConfig,
    /// Per joint, per harmonic: (amplitude rad, phase rad).
    harmonics: Vec<Vec<(f64, f64)>>,
    /// Per dwell: tracker position error (m, tracker frame).
    pub dwell_pos: Vec<Vector3<f64>>,
}

impl Effects {
    /// Draws the per-joint harmonics from the robot's stream and the per-dwell tracker
    /// errors from the session's; none without `[unmodelled]`.
    pub(super) fn draw(cfg: &SessionConfig, n_joints: usize, n_dwells: usize) -> Option<Effects> {
        let u = cfg.unmodelled.as_ref()?;
        let mut robot = ChaCha8Rng::seed_from_u64(cfg.robot_seed.unwrap_or(cfg.seed) ^ 0x756e_6d6f_6465_6c6c);
        let amp = u.transmission_deg.to_radians();
        let harmonics = (0..n_joints)
            .map(|_| {
                u.transmission_harmonics
                    .iter()
                    .map(|_| {
                        (
                            amp * std_normal(&mut robot),
                            robot.random_range(0.0..std::f64::consts::TAU),
                        )
                    })
                    .collect()
            })
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x6477_656c_6c5f_706f);
        let s = u.tracker_pos_dwell_noise_mm * 1e-3;
        let dwell_pos = (0..n_dwells)
            .map(|_| Vector3::new(std_normal(&mut rng), std_normal(&mut rng), std_normal(&mut rng)) * s)
            .collect();
        Some(Effects {
            cfg: u.clone(),
            harmonics,
            dwell_pos,
        })
    }

    /// Link-side joint angles: compliance, then backlash and transmission error.
    fn link_joints(&self, actual: &Model, cfg: &SessionConfig, seg: &Segment, q_cmd: &[f64]) -> Vec<f64> {
        let mut q = super::link_side(actual, q_cmd, cfg);
        let (tau, axes) = gravity_torques(actual, q_cmd, &cfg.link_masses_kg);
        let b = self.cfg.backlash_deg.to_radians();
        for (i, qi) in q.iter_mut().enumerate() {
            let (t, m) = (tau[i].dot(&axes[i]), seg.to[i] - seg.from[i]);
            let side = if t.abs() > self.cfg.backlash_preload_nm {
                t.signum()
            } else if m != 0.0 {
                -m.signum()
            } else {
                0.0
            };
            *qi += b * side;
            for (h, (a, phi)) in self.cfg.transmission_harmonics.iter().zip(&self.harmonics[i]) {
                *qi += a * (h * q_cmd[i] + phi).sin();
            }
        }
        q
    }

    /// The true tool pose in the base frame at controller time `t_s`.
    pub(super) fn tool_pose(
        &self,
        actual: &Model,
        cfg: &SessionConfig,
        seg: &Segment,
        q_cmd: &[f64],
        t_s: f64,
    ) -> (Vec<f64>, Se3) {
        let q = self.link_joints(actual, cfg, seg, q_cmd);
        let fk = actual.fk_unchecked(&q);
        let mut tool = fk.end;
        let k = self.cfg.deflection_rad_per_nm;
        if k > 0.0 {
            let (moments, axes) = gravity_torques(actual, &q, &cfg.link_masses_kg);
            for (i, (m, z)) in moments.iter().zip(&axes).enumerate() {
                let theta = (m - z * m.dot(&z)) * k;
                let r = so3_exp(&theta);
                let o = fk.frames[i].trans;
                tool = Se3::new(r * tool.rot, o + r * (tool.trans - o));
            }
        }
        let warm = if self.cfg.thermal_tau_s > 0.0 {
            1.0 - (-t_s / self.cfg.thermal_tau_s).exp()
        } else {
            0.0
        };
        let o1 = fk.frames[0].trans;
        let d = self.cfg.thermal_drift_mm;
        tool.trans = o1
            + (tool.trans - o1) * (1.0 + self.cfg.thermal_ppm * 1e-6 * warm)
            + Vector3::new(d[0], d[1], d[2]) * 1e-3 * warm;
        (q, tool)
    }
}

/// Gravity moment vectors M_i = Σ_{j > i} (p_j − o_i) × m_j g about each joint's origin
/// and the joint axes z_i (base frame), masses at the frame origins after joint i as in
/// [`super::compliant_joints`].
fn gravity_torques(model: &Model, q: &[f64], masses: &[f64]) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
    let fk = model.fk_unchecked(q);
    let n = model.n_joints();
    let g = Vector3::new(0.0, 0.0, -G);
    (0..n)
        .map(|i| {
            let o = fk.frames[i].trans;
            let m: Vector3<f64> = ((i + 1)..=n)
                .map(|j| (fk.frames[j].trans - o).cross(&(g * masses.get(j).copied().unwrap_or(0.0))))
                .sum();
            (m, fk.frames[i].rot.column(2).into_owned())
        })
        .unzip()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identification::DeviationSummary;
    use crate::measurement::{self, CalibOptions};
    use crate::sim::session::simulate;

    fn pa10() -> Model {
        Model::from_toml_str(include_str!("../../../datasets/models/pa10.toml"), "pa10").unwrap()
    }

    fn cfg(u: Option<UnmodelledConfig>) -> SessionConfig {
        SessionConfig {
            n_poses: 60,
            unmodelled: u,
            ..SessionConfig::default()
        }
    }

    fn seg(from: &[f64], to: &[f64]) -> Segment {
        Segment {
            t0: 0.0,
            t_arrive: 1.0,
            t_leave: 2.0,
            from: from.to_vec(),
            to: to.to_vec(),
            settle: vec![(0.0, 0.0); to.len()],
        }
    }

    #[test]
    fn an_empty_table_changes_nothing() {
        let m = pa10();
        let a = simulate(&m, &cfg(None)).unwrap();
        let b = simulate(&m, &cfg(Some(UnmodelledConfig::default()))).unwrap();
        assert_eq!(a.joint_q, b.joint_q);
        for (x, y) in a.dwells.iter().zip(&b.dwells) {
            assert_eq!(x.q_link, y.q_link);
            assert!((x.t_base_tool.trans - y.t_base_tool.trans).norm() < 1e-12);
        }
    }

    #[test]
    fn backlash_lags_the_move_unless_gravity_holds_it() {
        let m = pa10();
        let c = SessionConfig {
            compliance_rad_per_nm: 0.0,
            unmodelled: Some(UnmodelledConfig {
                backlash_deg: 0.1,
                backlash_preload_nm: 5.0,
                ..UnmodelledConfig::default()
            }),
            ..SessionConfig::default()
        };
        let e = Effects::draw(&c, 7, 1).unwrap();
        let q: Vec<f64> = c.home_deg.iter().map(|d| d.to_radians()).collect();
        let from: Vec<f64> = q.iter().map(|x| x - 0.1).collect();
        let link = e.link_joints(&m, &c, &seg(&from, &q), &q);
        let (tau, axes) = gravity_torques(&m, &q, &c.link_masses_kg);
        let b = 0.1f64.to_radians();
        for i in 0..7 {
            let t = tau[i].dot(&axes[i]);
            let want = if t.abs() > 5.0 { b * t.signum() } else { -b };
            assert!((link[i] - q[i] - want).abs() < 1e-15, "joint {i}: τ = {t}");
        }
        // Joint 1 (vertical axis) carries no gravity torque: it lags the move.
        assert!((link[0] - q[0] + b).abs() < 1e-15);
    }

    #[test]
    fn thermal_drift_grows_to_its_set_value() {
        let m = pa10();
        let u = UnmodelledConfig {
            thermal_drift_mm: [1.0, -2.0, 0.5],
            thermal_tau_s: 10.0,
            ..UnmodelledConfig::default()
        };
        let c = SessionConfig {
            unmodelled: Some(u),
            ..SessionConfig::default()
        };
        let e = Effects::draw(&c, 7, 1).unwrap();
        let q: Vec<f64> = c.home_deg.iter().map(|d| d.to_radians()).collect();
        let s = seg(&q, &q);
        let (_, t0) = e.tool_pose(&m, &c, &s, &q, 0.0);
        let (_, t1) = e.tool_pose(&m, &c, &s, &q, 1e4);
        let d = (t1.trans - t0.trans) * 1e3;
        assert!((d - Vector3::new(1.0, -2.0, 0.5)).norm() < 1e-9, "{d}");
        assert!(crate::lie::rotation_distance(&t0.rot, &t1.rot) < 1e-15);
    }

    /// No geometric calibration removes these errors: on the true dwell poses, the
    /// calibrated error of held-out poses stays at millimetres with them and falls to
    /// tenths without.
    #[test]
    fn unmodelled_errors_set_a_millimetre_floor() {
        let m = pa10();
        let real = UnmodelledConfig {
            backlash_deg: 0.04,
            backlash_preload_nm: 20.0,
            transmission_deg: 0.03,
            transmission_harmonics: vec![7.0, 13.0, 29.0],
            deflection_rad_per_nm: 1.5e-4,
            ..UnmodelledConfig::default()
        };
        let floor = |u: Option<UnmodelledConfig>| {
            let s = simulate(&m, &cfg(u)).unwrap();
            let meas = s.truth_measurements();
            let (cal, ver) = meas.split_at(45);
            let c = measurement::calibrate(&m, cal, &CalibOptions::default()).unwrap();
            DeviationSummary::from_deviations(&crate::measurement::evaluate(
                &crate::measurement::Estimate::of(&c.model),
                &crate::measurement::Data::Poses(ver.to_vec()),
            ))
            .mean_pos_m
        };
        let (without, with) = (floor(None), floor(Some(real)));
        assert!(without < 3e-4, "without: {without} m");
        assert!(with > 1e-3, "with: {with} m");
    }

    #[test]
    fn bad_values_are_named() {
        let u = UnmodelledConfig {
            backlash_deg: -1.0,
            ..UnmodelledConfig::default()
        };
        assert!(u.validate().unwrap_err().contains("unmodelled.backlash_deg"));
        let u = UnmodelledConfig {
            thermal_ppm: 100.0,
            ..UnmodelledConfig::default()
        };
        assert!(u.validate().unwrap_err().contains("thermal_tau_s"));
    }
}
