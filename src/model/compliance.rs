//! Joint compliance under gravity: each joint deflects in proportion to the torque it holds,
//!
//!   q_eff = q − c ⊙ τ,
//!
//! q the encoder (motor-side) joint vector, c_i the compliance of joint i (rad/(N·m) for a
//! revolute joint, m/N for a prismatic one) and τ_i the torque (force) joint i exerts: the
//! static gravity torques τ_g(q) of the model's own inertias ([`super::inertia`], the sign
//! of Pinocchio's `computeGeneralizedGravity`), or torques measured with the pose. The
//! kinematics are then T(q_eff) (eq. 1). A model without compliance is rigid: q_eff = q.
//!
//! The identification Jacobian gains one column per estimated compliance: with the spatial
//! twist of joint i's motion Ad_{B_i} s_i (B_i the frame joint i turns in, s_i its local
//! twist; [`crate::identification`]), ∂ξ/∂c_i = −τ_i Ad_{B_i} s_i, evaluated at q_eff.
//! Math only: no files.

use super::JointEntry;
use super::{FkResult, JointKind, Model, inertia};
use std::borrow::Cow;

/// Joint i's torque varying by less than this (N·m, or N) over the poses: its compliance is
/// not estimated. A torque that does not vary either vanishes (a vertical first axis holds
/// no gravity torque) or is constant (a vertical lift holds the same weight in every pose):
/// then c_i τ_i is a constant joint offset, which the geometry already has.
pub const TORQUE_FLOOR_NM: f64 = 1e-6;

impl Model {
    /// Whether the model has joint compliances.
    pub fn is_compliant(&self) -> bool {
        self.compliance.is_some()
    }

    /// τ_g(q) of the model's inertias (None without mass properties).
    pub fn gravity_torques(&self, q: &[f64]) -> Option<Vec<f64>> {
        self.mass.as_ref().map(|m| inertia::gravity_torques(self, m, q))
    }

    /// The link-side joint vector q − c ⊙ τ, with τ the given torques or else τ_g(q); q
    /// itself for a rigid model, or a compliant one without torques and inertias.
    pub fn loaded_joints<'a>(&self, q: &'a [f64], tau: Option<&[f64]>) -> Cow<'a, [f64]> {
        let Some(c) = &self.compliance else {
            return Cow::Borrowed(q);
        };
        let own;
        let tau = match tau {
            Some(t) => t,
            None => match self.gravity_torques(q) {
                Some(t) => {
                    own = t;
                    &own
                }
                None => return Cow::Borrowed(q),
            },
        };
        Cow::Owned(q.iter().zip(c).zip(tau).map(|((q, c), t)| q - c * t).collect())
    }

    /// Forward kinematics under load: T(q − c ⊙ τ) (see the module docs; [`Model::fk_unchecked`]
    /// for a rigid model). `tau`: the joints' torques, None for τ_g(q).
    pub fn fk_loaded(&self, q: &[f64], tau: Option<&[f64]>) -> FkResult {
        self.fk_unchecked(&self.loaded_joints(q, tau))
    }

    /// The joints whose compliance the poses `qs` can tell from the geometry (0-based,
    /// sorted): those whose gravity torque varies over the poses by more than
    /// [`TORQUE_FLOOR_NM`]. Empty without inertias.
    pub fn loaded_joints_of(&self, qs: &[&[f64]]) -> Vec<usize> {
        let Some(mass) = &self.mass else {
            return Vec::new();
        };
        varying_joints(
            self.n_joints(),
            qs.iter().map(|q| inertia::gravity_torques(self, mass, q)),
        )
    }
}

/// The joints (0-based, sorted) whose torque varies over `taus` (one torque vector per pose,
/// e.g. measured) by more than [`TORQUE_FLOOR_NM`].
pub fn varying_joints(n: usize, taus: impl IntoIterator<Item = impl AsRef<[f64]>>) -> Vec<usize> {
    let (mut lo, mut hi) = (vec![f64::INFINITY; n], vec![f64::NEG_INFINITY; n]);
    for tau in taus {
        for (i, t) in tau.as_ref().iter().take(n).enumerate() {
            (lo[i], hi[i]) = (lo[i].min(*t), hi[i].max(*t));
        }
    }
    (0..n).filter(|&i| hi[i] - lo[i] > TORQUE_FLOOR_NM).collect()
}

/// The unit of a joint's compliance: "rad/(N·m)" or "m/N".
pub fn unit(kind: JointKind) -> &'static str {
    match kind {
        JointKind::Revolute => "rad/(N·m)",
        JointKind::Prismatic => "m/N",
    }
}

/// A model file's joint compliances (its `[[joint]]` entries' compliance_* keys): on every
/// joint or none, the key of the joint's kind (compliance_rad_per_nm, compliance_m_per_n),
/// finite. A model with compliances but no masses (calibrated from measured joint torques)
/// deflects only where torques are given with the pose ([`Model::loaded_joints`]).
pub(super) fn from_entries(joints: &[JointEntry]) -> Result<Option<Vec<f64>>, String> {
    let of = |j: &JointEntry| j.compliance_rad_per_nm.or(j.compliance_m_per_n);
    if !joints.iter().any(|j| of(j).is_some()) {
        return Ok(None);
    }
    let mut out = Vec::with_capacity(joints.len());
    for (i, j) in joints.iter().enumerate() {
        let at = || format!("joint {} ('{}')", i + 1, j.name);
        let (right, wrong) = match j.kind {
            JointKind::Revolute => (
                j.compliance_rad_per_nm,
                j.compliance_m_per_n.map(|_| "compliance_m_per_n"),
            ),
            JointKind::Prismatic => (
                j.compliance_m_per_n,
                j.compliance_rad_per_nm.map(|_| "compliance_rad_per_nm"),
            ),
        };
        if let Some(key) = wrong {
            let want = if j.kind == JointKind::Revolute {
                "compliance_rad_per_nm"
            } else {
                "compliance_m_per_n"
            };
            return Err(format!("{}: {key} is for the other joint kind: use {want}", at()));
        }
        let Some(c) = right else {
            return Err(format!(
                "{}: no compliance, but other joints have one: give every joint's (0.0 for a stiff one) or none",
                at()
            ));
        };
        if !c.is_finite() {
            return Err(format!("{}: compliance must be finite (found {c})", at()));
        }
        out.push(c);
    }
    Ok(Some(out))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::pa10;

    fn with_mass(mut m: Model) -> Model {
        let bodies = (0..m.n_joints())
            .map(|i| inertia::Body {
                mass_kg: 2.0 + i as f64,
                com_m: nalgebra::Vector3::new(0.05, 0.02, 0.1),
                inertia_kgm2: nalgebra::Matrix3::zeros(),
            })
            .collect();
        m.mass = Some(inertia::MassProperties::new(bodies));
        m
    }

    #[test]
    fn rigid_models_and_zero_compliance_change_nothing() {
        let m = with_mass(pa10());
        let q = [0.1, 0.5, -0.3, 0.2, 0.4, -0.1, 0.3];
        assert!(matches!(m.loaded_joints(&q, None), Cow::Borrowed(_)));
        let mut c = m.clone();
        c.compliance = Some(vec![0.0; 7]);
        assert_eq!(c.loaded_joints(&q, None).as_ref(), &q[..]);
    }

    #[test]
    fn loaded_joints_subtract_compliance_times_torque() {
        let mut m = with_mass(pa10());
        let q = [0.1, 0.5, -0.3, 0.2, 0.4, -0.1, 0.3];
        let c: Vec<f64> = (0..7).map(|i| 1e-4 * (i + 1) as f64).collect();
        m.compliance = Some(c.clone());
        let tau = m.gravity_torques(&q).unwrap();
        let eff = m.loaded_joints(&q, None);
        for i in 0..7 {
            assert!((eff[i] - (q[i] - c[i] * tau[i])).abs() < 1e-15);
        }
        let given = [1.0; 7];
        let eff = m.loaded_joints(&q, Some(&given));
        assert!((eff[3] - (q[3] - c[3])).abs() < 1e-15);
        // The PA-10's first axis is vertical: it holds no gravity torque.
        assert!(tau[0].abs() < 1e-12, "{tau:?}");
        let other = [0.3, -0.2, 0.6, -0.4, 0.1, 0.5, -0.2];
        let qs = [&q[..], &other[..]];
        assert_eq!(m.loaded_joints_of(&qs), vec![1, 2, 3, 4, 5, 6]);
        // One pose: no torque varies, nothing to tell from a joint offset.
        assert!(m.loaded_joints_of(&qs[..1]).is_empty());
        assert!(pa10().loaded_joints_of(&qs).is_empty());
    }
}
