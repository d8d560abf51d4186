//! Mass properties of a chain's moving bodies and its static gravity torques τ_g(q).
//!
//! Body i is everything joint i moves until joint i + 1 (for the last joint: everything up
//! to and past the tool), held in the frame joint i carries, B_i(q) = T_{0,i-1}(q)
//! T_{i-1,i}(0) e^{ŝ_i q_i} (see [`crate::model::Model::fk`]): its mass m_i, its centre of mass
//! c_i and its inertia I_i about c_i, both in B_i. Gravity g is a vector in the base frame.
//!
//! The gravity torques are the static pass of recursive Newton–Euler: with every velocity and
//! acceleration zero, the wrench joint i transmits is the weight of bodies i..n, so with
//! M_i = Σ_{j≥i} m_j and S_i = Σ_{j≥i} m_j c_j (base frame),
//!
//! - revolute, axis z_i through p_i: τ_i = −(z_i × (S_i − M_i p_i)) · g,
//! - prismatic, along z_i: τ_i = −M_i (z_i · g),
//!
//! the torque (force) a joint must exert to hold the arm still, τ = ∂U/∂q with U = −Σ m_j gᵀ c_j:
//! the sign of Pinocchio's `computeGeneralizedGravity`. The inertias do not enter a static
//! torque; they are kept so that a model carries what the URDF gave. Math only: no files.

use super::JointEntry;
use super::{JointKind, Model, joint_motion};
use crate::lie::Se3;
use nalgebra::{Matrix3, Vector3};

/// The default gravity: 9.81 m/s² along the base's −z (Pinocchio's default too).
pub const DEFAULT_GRAVITY_M_S2: [f64; 3] = [0.0, 0.0, -9.81];

/// Mass properties of one rigid body, in the frame it is given in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Body {
    pub mass_kg: f64,
    /// Centre of mass (m).
    pub com_m: Vector3<f64>,
    /// Inertia about the centre of mass, in the frame's axes (kg m²).
    pub inertia_kgm2: Matrix3<f64>,
}

impl Body {
    /// A body without mass (e.g. a link the URDF gave no `<inertial>`).
    pub fn massless() -> Self {
        Body {
            mass_kg: 0.0,
            com_m: Vector3::zeros(),
            inertia_kgm2: Matrix3::zeros(),
        }
    }

    /// The same body in frame a, given `t_a_b` (this body's frame b seen from a):
    /// c_a = T_a_b c_b, I_a = R I_b Rᵀ.
    pub fn transformed(&self, t_a_b: &Se3) -> Body {
        Body {
            mass_kg: self.mass_kg,
            com_m: t_a_b.transform_point(&self.com_m),
            inertia_kgm2: t_a_b.rot * self.inertia_kgm2 * t_a_b.rot.transpose(),
        }
    }

    /// With the rounding noise of frame changes removed: components of the centre of mass
    /// below 1e-12 m and of the inertia below 1e-12 of its largest entry set to zero (what a
    /// rotation by a multiple of π/2 leaves as 1e-17 in a model file).
    pub fn tidied(&self) -> Body {
        let scale = self.inertia_kgm2.abs().max();
        Body {
            mass_kg: self.mass_kg,
            com_m: self.com_m.map(|x| if x.abs() < 1e-12 { 0.0 } else { x }),
            inertia_kgm2: self
                .inertia_kgm2
                .map(|x| if x.abs() < 1e-12 * scale { 0.0 } else { x }),
        }
    }

    /// Two bodies given in one frame as one: m = m_a + m_b, c = (m_a c_a + m_b c_b)/m,
    /// I = Σ I_k + m_k (|d_k|² 1 − d_k d_kᵀ) with d_k = c_k − c (parallel axes).
    pub fn combined(&self, other: &Body) -> Body {
        let m = self.mass_kg + other.mass_kg;
        if !(m > 0.0) {
            return Body::massless();
        }
        let c = (self.com_m * self.mass_kg + other.com_m * other.mass_kg) / m;
        let shift = |b: &Body| {
            let d = b.com_m - c;
            b.inertia_kgm2 + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * b.mass_kg
        };
        Body {
            mass_kg: m,
            com_m: c,
            inertia_kgm2: shift(self) + shift(other),
        }
    }
}

/// The mass properties of a model: one body per joint (see the module docs) and gravity.
#[derive(Clone, Debug, PartialEq)]
pub struct MassProperties {
    /// Body i in the frame joint i carries (n entries).
    pub bodies: Vec<Body>,
    /// Gravity in the base frame (m/s²).
    pub gravity_m_s2: Vector3<f64>,
    /// A payload held at the tool: its mass and centre of mass in the tool frame T_{0,n+1}
    /// (None: no payload). It loads the last joint's body.
    pub payload: Option<Body>,
}

impl MassProperties {
    /// Point masses at the origins of the frames after each joint: `masses_kg[j]` at the origin
    /// of T_{j-1,j}(0)'s child frame (j = 1..n; index 0, the base's, is not moved by any joint
    /// and ignored), carried by joint j — the loads of the simulator's `link_masses_kg`.
    pub fn point_masses_at_frames(model: &Model, masses_kg: &[f64]) -> Self {
        let bodies = (0..model.n_joints())
            .map(|i| Body {
                mass_kg: masses_kg.get(i + 1).copied().unwrap_or(0.0),
                com_m: model.frames[i + 1].trans,
                inertia_kgm2: Matrix3::zeros(),
            })
            .collect();
        MassProperties::new(bodies)
    }

    /// Bodies with the default gravity.
    pub fn new(bodies: Vec<Body>) -> Self {
        MassProperties {
            payload: None,
            bodies,
            gravity_m_s2: Vector3::from(DEFAULT_GRAVITY_M_S2),
        }
    }
}

/// The static gravity torques τ_g(q) of `model` with mass properties `mass` (the module
/// docs' recursion): N m for a revolute joint, N for a prismatic one. `q.len()` and
/// `mass.bodies.len()` must be the model's joint count (the caller checks).
pub fn gravity_torques(model: &Model, mass: &MassProperties, q: &[f64]) -> Vec<f64> {
    let n = model.n_joints();
    // The frame joint i turns in (before its motion), and body i's frame (after it).
    let mut before = Vec::with_capacity(n);
    let mut t = Se3::identity();
    for i in 0..n {
        t = t * model.frames[i];
        before.push(t);
        t = t * joint_motion(model.joints[i].kind, q[i]);
    }
    let g = mass.gravity_m_s2;
    let (mut m_sum, mut s_sum) = (0.0, Vector3::zeros());
    let mut tau = vec![0.0; n];
    for i in (0..n).rev() {
        let carried = before[i] * joint_motion(model.joints[i].kind, q[i]);
        let b = &mass.bodies[i];
        m_sum += b.mass_kg;
        s_sum += carried.transform_point(&b.com_m) * b.mass_kg;
        if let (Some(p), true) = (&mass.payload, i + 1 == n) {
            // The payload's centre of mass in the base frame: T_{0,n+1} c_p.
            let tool = carried * model.frames[n];
            m_sum += p.mass_kg;
            s_sum += tool.transform_point(&p.com_m) * p.mass_kg;
        }
        let z = before[i].rot.column(2).into_owned();
        tau[i] = match model.joints[i].kind {
            JointKind::Revolute => -z.cross(&(s_sum - before[i].trans * m_sum)).dot(&g),
            JointKind::Prismatic => -m_sum * z.dot(&g),
        };
    }
    tau
}

/// The mass properties of a model file's `[[joint]]` entries' body_* keys: on every joint or none;
/// masses zero or positive, everything finite; `gravity` defaults to 9.81 m/s² along −z.
pub(super) fn from_entries(
    joints: &[JointEntry],
    gravity: Option<[f64; 3]>,
) -> Result<Option<MassProperties>, String> {
    let given =
        |j: &JointEntry| j.body_mass_kg.is_some() || j.body_com_m.is_some() || j.body_inertia_kgm2.is_some();
    if !joints.iter().any(given) {
        return match gravity {
            Some(_) => Err("gravity_m_s2 is given but no joint has body_mass_kg: give the bodies' masses too, or remove gravity_m_s2".into()),
            None => Ok(None),
        };
    }
    let mut bodies = Vec::with_capacity(joints.len());
    for (i, j) in joints.iter().enumerate() {
        let at = || format!("joint {} ('{}')", i + 1, j.name);
        let Some(m) = j.body_mass_kg else {
            return Err(format!(
                "{}: no body_mass_kg, but other joints have one: give every joint's body (body_mass_kg = 0.0 for none) or none",
                at()
            ));
        };
        if !(m >= 0.0 && m.is_finite()) {
            return Err(format!(
                "{}: body_mass_kg must be zero or positive (found {m})",
                at()
            ));
        }
        let c = j.body_com_m.unwrap_or([0.0; 3]);
        let k = j.body_inertia_kgm2.unwrap_or([0.0; 6]);
        if !c.iter().chain(&k).all(|x| x.is_finite()) {
            return Err(format!(
                "{}: body_com_m and body_inertia_kgm2 must be finite",
                at()
            ));
        }
        bodies.push(Body {
            mass_kg: m,
            com_m: Vector3::from(c),
            inertia_kgm2: Matrix3::new(k[0], k[3], k[4], k[3], k[1], k[5], k[4], k[5], k[2]),
        });
    }
    let mut mass = MassProperties::new(bodies);
    if let Some(g) = gravity {
        if !g.iter().all(|x| x.is_finite()) {
            return Err("gravity_m_s2 must be finite".into());
        }
        mass.gravity_m_s2 = Vector3::from(g);
    }
    Ok(Some(mass))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Joint;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn model_of(kinds: &[JointKind], rng: &mut ChaCha8Rng) -> Model {
        let mut frames = Vec::new();
        for _ in 0..=kinds.len() {
            let w = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let p = Vector3::new(
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.3..0.3),
            );
            frames.push(Se3::new(crate::lie::so3_exp(&w), p));
        }
        Model {
            name: "random".into(),
            description: String::new(),
            joints: kinds
                .iter()
                .enumerate()
                .map(|(i, &kind)| Joint {
                    name: format!("j{i}"),
                    kind,
                    lower: -3.0,
                    upper: 3.0,
                })
                .collect(),
            frame_names: (0..=kinds.len()).map(|i| format!("f{i}")).collect(),
            frames,
            source: None,
            capsule_radius_m: vec![None; kinds.len() + 1],
            mass: None,
            compliance: None,
        }
    }

    fn random_body(rng: &mut ChaCha8Rng) -> Body {
        let a = Matrix3::from_fn(|_, _| rng.random_range(-0.1..0.1));
        Body {
            mass_kg: rng.random_range(0.5..5.0),
            com_m: Vector3::new(
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.2..0.2),
            ),
            inertia_kgm2: a * a.transpose(),
        }
    }

    /// The potential energy U(q) = −Σ m_j gᵀ c_j(q), the bodies placed by FK.
    fn potential(model: &Model, mass: &MassProperties, q: &[f64]) -> f64 {
        let mut t = Se3::identity();
        let mut u = 0.0;
        for i in 0..model.n_joints() {
            t = t * model.frames[i] * joint_motion(model.joints[i].kind, q[i]);
            let b = &mass.bodies[i];
            u -= b.mass_kg * mass.gravity_m_s2.dot(&t.transform_point(&b.com_m));
        }
        u
    }

    /// τ_g = ∂U/∂q by central differences, for revolute and prismatic joints and any gravity.
    #[test]
    fn gravity_torques_are_the_gradient_of_the_potential_energy() {
        use JointKind::*;
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for kinds in [
            &[Revolute; 6][..],
            &[Prismatic, Revolute, Revolute, Prismatic, Revolute][..],
        ] {
            let model = model_of(kinds, &mut rng);
            let mut mass = MassProperties::new((0..kinds.len()).map(|_| random_body(&mut rng)).collect());
            mass.gravity_m_s2 = Vector3::new(0.3, -1.2, -9.7);
            for _ in 0..5 {
                let q: Vec<f64> = (0..kinds.len()).map(|_| rng.random_range(-2.0..2.0)).collect();
                let tau = gravity_torques(&model, &mass, &q);
                for i in 0..q.len() {
                    let h = 1e-6;
                    let (mut a, mut b) = (q.clone(), q.clone());
                    a[i] += h;
                    b[i] -= h;
                    let fd = (potential(&model, &mass, &a) - potential(&model, &mass, &b)) / (2.0 * h);
                    assert!(
                        (fd - tau[i]).abs() < 1e-6 * (1.0 + fd.abs()),
                        "joint {i}: τ {} vs ∂U/∂q {fd}",
                        tau[i]
                    );
                }
            }
        }
    }

    /// Combining is associative with the body split anywhere, and moving a body then
    /// combining equals combining then moving (the same rigid mass distribution).
    /// A payload at the tool loads the chain as the same mass folded into the last body.
    #[test]
    fn a_payload_is_the_last_body_made_heavier() {
        use JointKind::*;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let model = model_of(&[Revolute, Revolute, Prismatic, Revolute], &mut rng);
        let mut mass = MassProperties::new(vec![Body::massless(); 4]);
        let payload = Body {
            mass_kg: 2.5,
            com_m: Vector3::new(0.01, -0.02, 0.08),
            inertia_kgm2: Matrix3::zeros(),
        };
        let mut folded = mass.clone();
        folded.bodies[3] = payload.transformed(&model.frames[4]);
        mass.payload = Some(payload);
        let q = [0.3, -0.7, 0.05, 1.1];
        let (a, b) = (
            gravity_torques(&model, &mass, &q),
            gravity_torques(&model, &folded, &q),
        );
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-12 * (1.0 + y.abs()), "{a:?} vs {b:?}");
        }
        assert!(a.iter().any(|t| t.abs() > 1.0), "{a:?}");
    }

    #[test]
    fn combined_bodies_keep_mass_centre_and_inertia() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (a, b, c) = (
            random_body(&mut rng),
            random_body(&mut rng),
            random_body(&mut rng),
        );
        let (x, y) = (a.combined(&b).combined(&c), a.combined(&b.combined(&c)));
        assert!((x.mass_kg - y.mass_kg).abs() < 1e-12);
        assert!((x.com_m - y.com_m).norm() < 1e-12);
        assert!((x.inertia_kgm2 - y.inertia_kgm2).norm() < 1e-12);
        let t = Se3::new(
            crate::lie::so3_exp(&Vector3::new(0.4, -0.2, 1.1)),
            Vector3::new(0.1, 0.2, -0.3),
        );
        let moved = a.combined(&b).transformed(&t);
        let apart = a.transformed(&t).combined(&b.transformed(&t));
        assert!((moved.com_m - apart.com_m).norm() < 1e-12);
        assert!((moved.inertia_kgm2 - apart.inertia_kgm2).norm() < 1e-12);
        // Two point masses 1 m apart: I = m1 m2 / (m1 + m2) · d² about the axes across.
        let p = |m: f64, x: f64| Body {
            mass_kg: m,
            com_m: Vector3::new(x, 0.0, 0.0),
            inertia_kgm2: Matrix3::zeros(),
        };
        let two = p(1.0, 0.0).combined(&p(3.0, 1.0));
        assert!((two.com_m.x - 0.75).abs() < 1e-12 && (two.inertia_kgm2[(1, 1)] - 0.75).abs() < 1e-12);
        assert_eq!(two.inertia_kgm2[(0, 0)], 0.0);
    }
}
