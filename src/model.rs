//! Local product-of-exponentials (local POE) robot model (I.M. Chen et al. 2001).
//!
//! A serial chain of n joints with n + 1 initial local frames T_{i-1,i}(0) (the last one is
//! the tool / T-Mac frame). Joint i turns about (revolute) or slides along (prismatic) the
//! local z axis of the frame reached after T_{i-1,i}(0). Model files are TOML; their format
//! is specified in `schemas/model.toml`. A model imported from a URDF or a DH table also
//! records where it came from ([`source::ModelSource`]), so that an export can refer back.

pub mod compliance;
pub mod inertia;
pub mod source;

use crate::lie::{Se3, Twist};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Errors of model loading and evaluation.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{path}: cannot read model file: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{path}: invalid model TOML: {message}")]
    Parse { path: String, message: String },
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
    #[error("joint vector has {got} values but the model has {expected} joints")]
    JointCount { got: usize, expected: usize },
    #[error("serialising model {name}: {source}")]
    Serialize {
        name: String,
        #[source]
        source: toml::ser::Error,
    },
}

/// The longest frame translation a model may have (m).
pub const MAX_FRAME_TRANSLATION_M: f64 = 1000.0;

/// Kind of a joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    Revolute,
    Prismatic,
}

impl JointKind {
    /// Local twist of the joint in (v, ω) order: revolute (0,0,0,0,0,1), prismatic (0,0,1,0,0,0).
    pub fn twist(self) -> Twist {
        match self {
            JointKind::Revolute => Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0),
            JointKind::Prismatic => Twist::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
        }
    }
}

/// One joint: name, kind and limits (rad for revolute, m for prismatic). A continuous
/// (unlimited) revolute joint has `lower = -inf`, `upper = +inf` ([`Joint::is_continuous`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub lower: f64,
    pub upper: f64,
}

impl Joint {
    /// A revolute joint without limits (URDF `continuous`): both limits infinite.
    pub fn is_continuous(&self) -> bool {
        self.kind == JointKind::Revolute && self.lower == f64::NEG_INFINITY && self.upper == f64::INFINITY
    }
}

/// A local POE model.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub name: String,
    pub description: String,
    pub joints: Vec<Joint>,
    /// T_{i-1,i}(0) for i = 1..n+1.
    pub frames: Vec<Se3>,
    /// Names of the frames (same length as `frames`).
    pub frame_names: Vec<String>,
    /// Where the model came from (URDF or DH table), if it was imported.
    pub source: Option<source::ModelSource>,
    /// Radius of the link capsule from each frame's origin to the next one (m), for the
    /// planner's self-collision and line-of-sight checks; None: the cell's default.
    pub capsule_radius_m: Vec<Option<f64>>,
    /// The bodies' mass properties and gravity (from a URDF's `<inertial>`s), if known.
    pub mass: Option<inertia::MassProperties>,
    /// Joint compliances c_i (rad/(N·m) revolute, m/N prismatic; [`compliance`]), if
    /// identified: the kinematics are then T(q − c ⊙ τ).
    pub compliance: Option<Vec<f64>>,
}

/// Result of forward kinematics: the end pose and every intermediate frame.
#[derive(Clone, Debug)]
pub struct FkResult {
    /// T_{0,n+1}: base to tool.
    pub end: Se3,
    /// `before_joint[i]` = T_{0,i-1}(q) T_{i-1,i}(0): the frame joint i+1 turns in
    /// (i = 0..n), plus the tool frame at index n. Length n + 1; `before_joint[n] == end`.
    pub frames: Vec<Se3>,
}

impl Model {
    pub fn n_joints(&self) -> usize {
        self.joints.len()
    }

    /// Forward kinematics, eq. (1):
    /// T = T_{0,1}(0) e^{ŝ1 q1} T_{1,2}(0) e^{ŝ2 q2} … e^{ŝn qn} T_{n,n+1}(0).
    pub fn fk(&self, q: &[f64]) -> Result<FkResult, ModelError> {
        if q.len() != self.joints.len() {
            return Err(ModelError::JointCount {
                got: q.len(),
                expected: self.joints.len(),
            });
        }
        Ok(self.fk_unchecked(q))
    }

    /// [`Model::fk`] without the length check (caller guarantees `q.len() == n`).
    pub fn fk_unchecked(&self, q: &[f64]) -> FkResult {
        let n = self.joints.len();
        let mut frames = Vec::with_capacity(n + 1);
        let mut t = Se3::identity();
        for i in 0..n {
            t = t * self.frames[i];
            frames.push(t);
            t = t * joint_motion(self.joints[i].kind, q[i]);
        }
        t = t * self.frames[n];
        frames.push(t);
        FkResult { end: t, frames }
    }

    /// Loads a model TOML file (format: `schemas/model.toml`).
    pub fn from_toml_file(path: &Path) -> Result<Model, ModelError> {
        let p = path.display().to_string();
        let text = crate::textfile::read_text(path, "model file").map_err(|source| ModelError::Io {
            path: p.clone(),
            source,
        })?;
        Model::from_toml_str(&text, &p)
    }

    /// Parses model TOML; `origin` names the source in error messages.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Model, ModelError> {
        let file: ModelFile = toml::from_str(text).map_err(|e| ModelError::Parse {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        file.into_model(origin)
    }

    /// Serialises the model as TOML (frames as translation_m + quaternion_wxyz, full precision).
    pub fn to_toml_string(&self) -> Result<String, ModelError> {
        let file = ModelFile {
            format: FORMAT.to_string(),
            version: VERSION,
            name: self.name.clone(),
            description: self.description.clone(),
            gravity_m_s2: self.mass.as_ref().map(|m| m.gravity_m_s2.into()),
            payload_mass_kg: self.mass.as_ref().and_then(|m| m.payload).map(|p| p.mass_kg),
            payload_com_m: self.mass.as_ref().and_then(|m| m.payload).map(|p| p.com_m.into()),
            joint: self
                .joints
                .iter()
                .enumerate()
                .map(|(i, j)| JointEntry {
                    name: j.name.clone(),
                    kind: j.kind,
                    continuous: j.is_continuous().then_some(true),
                    limits_deg: match j.kind {
                        JointKind::Revolute if !j.is_continuous() => {
                            Some([j.lower.to_degrees(), j.upper.to_degrees()])
                        }
                        _ => None,
                    },
                    limits_rad: None,
                    limits_m: match j.kind {
                        JointKind::Revolute => None,
                        JointKind::Prismatic => Some([j.lower, j.upper]),
                    },
                    body_mass_kg: self.mass.as_ref().map(|m| m.bodies[i].mass_kg),
                    body_com_m: self.mass.as_ref().map(|m| m.bodies[i].com_m.into()),
                    body_inertia_kgm2: self.mass.as_ref().map(|m| {
                        let i = &m.bodies[i].inertia_kgm2;
                        [i[(0, 0)], i[(1, 1)], i[(2, 2)], i[(0, 1)], i[(0, 2)], i[(1, 2)]]
                    }),
                    compliance_rad_per_nm: self
                        .compliance
                        .as_ref()
                        .filter(|_| j.kind == JointKind::Revolute)
                        .map(|c| c[i]),
                    compliance_m_per_n: self
                        .compliance
                        .as_ref()
                        .filter(|_| j.kind == JointKind::Prismatic)
                        .map(|c| c[i]),
                })
                .collect(),
            frame: self
                .frames
                .iter()
                .zip(&self.frame_names)
                .enumerate()
                .map(|(k, (f, name))| FrameEntry {
                    name: name.clone(),
                    translation_m: Some([f.trans.x, f.trans.y, f.trans.z]),
                    quaternion_wxyz: Some(f.quat_wxyz()),
                    dh: None,
                    then_translation_m: None,
                    capsule_radius_m: self.capsule_radius_m.get(k).copied().flatten(),
                })
                .collect(),
            source: self.source.clone(),
        };
        let mut s =
            String::from("# poecal local POE model (format: schemas/model.toml). Frames are T_{i-1,i}(0).\n");
        s.push_str(&toml::to_string(&file).map_err(|source| ModelError::Serialize {
            name: self.name.clone(),
            source,
        })?);
        Ok(s)
    }
}

/// e^{ŝ q} for a joint along/about local z.
pub fn joint_motion(kind: JointKind, q: f64) -> Se3 {
    match kind {
        JointKind::Revolute => {
            let (s, c) = q.sin_cos();
            Se3::new(
                Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
                Vector3::zeros(),
            )
        }
        JointKind::Prismatic => Se3::from_translation(Vector3::new(0.0, 0.0, q)),
    }
}

/// Standard DH transform Rz(θ) Tz(d) Tx(a) Rx(α).
pub fn dh_standard(d_m: f64, theta_rad: f64, a_m: f64, alpha_rad: f64) -> Se3 {
    let (st, ct) = theta_rad.sin_cos();
    let (sa, ca) = alpha_rad.sin_cos();
    Se3::new(
        Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca),
        Vector3::new(a_m * ct, a_m * st, d_m),
    )
}

const FORMAT: &str = "poecal-model";
const VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    format: String,
    version: u32,
    name: String,
    #[serde(default)]
    description: String,
    /// Gravity in the base frame (m/s²), with the joints' body_* keys.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    gravity_m_s2: Option<[f64; 3]>,
    /// A payload at the tool (kg), with the joints' body_* keys.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    payload_mass_kg: Option<f64>,
    /// Its centre of mass in the tool frame (m; default the tool origin).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    payload_com_m: Option<[f64; 3]>,
    joint: Vec<JointEntry>,
    frame: Vec<FrameEntry>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    source: Option<source::ModelSource>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct JointEntry {
    name: String,
    kind: JointKind,
    /// `true`: a revolute joint without limits (then no limits_* key).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    continuous: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    limits_deg: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    limits_rad: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    limits_m: Option<[f64; 2]>,
    /// Mass of the body this joint moves (kg; see `model::inertia`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    body_mass_kg: Option<f64>,
    /// Its centre of mass in the frame the joint carries (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    body_com_m: Option<[f64; 3]>,
    /// Its inertia about the centre of mass: ixx, iyy, izz, ixy, ixz, iyz (kg m²).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    body_inertia_kgm2: Option<[f64; 6]>,
    /// Compliance of a revolute joint under the torque it holds (rad/(N·m); see
    /// `model::compliance`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    compliance_rad_per_nm: Option<f64>,
    /// Compliance of a prismatic joint (m/N).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    compliance_m_per_n: Option<f64>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FrameEntry {
    name: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    translation_m: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    quaternion_wxyz: Option<[f64; 4]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    dh: Option<DhEntry>,
    /// Extra translation applied after the DH transform (e.g. a tool offset).
    #[serde(skip_serializing_if = "Option::is_none")]
    then_translation_m: Option<[f64; 3]>,
    /// Radius of the link capsule from this frame to the next (m), for planning.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    capsule_radius_m: Option<f64>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct DhEntry {
    d_m: f64,
    a_m: f64,
    alpha_deg: f64,
    #[serde(default)]
    theta_deg: f64,
}

impl ModelFile {
    fn into_model(self, origin: &str) -> Result<Model, ModelError> {
        let invalid = |message: String| ModelError::Invalid {
            path: origin.to_string(),
            message,
        };
        if self.format != FORMAT {
            return Err(invalid(format!(
                "format = \"{}\" but expected \"{FORMAT}\"",
                self.format
            )));
        }
        if self.version != VERSION {
            return Err(invalid(format!(
                "version = {} is not supported (this poecal reads version {VERSION})",
                self.version
            )));
        }
        if self.joint.is_empty() {
            return Err(invalid("the model has no [[joint]] entries".into()));
        }
        if self.frame.len() != self.joint.len() + 1 {
            return Err(invalid(format!(
                "{} [[joint]] entries need {} [[frame]] entries (T_0_1 … T_n_n+1, the last is the tool), found {}",
                self.joint.len(),
                self.joint.len() + 1,
                self.frame.len()
            )));
        }
        let mut mass = inertia::from_entries(&self.joint, self.gravity_m_s2).map_err(invalid)?;
        match (&mut mass, self.payload_mass_kg, self.payload_com_m) {
            (_, None, None) => {}
            (Some(m), Some(kg), com)
                if kg >= 0.0 && kg.is_finite() && com.is_none_or(|c| c.iter().all(|x| x.is_finite())) =>
            {
                m.payload = Some(inertia::Body {
                    mass_kg: kg,
                    com_m: Vector3::from(com.unwrap_or([0.0; 3])),
                    inertia_kgm2: Matrix3::zeros(),
                });
            }
            (None, _, _) => {
                return Err(invalid(
                    "payload_mass_kg needs the bodies' masses (body_mass_kg on every joint): the payload adds to their gravity torques".into(),
                ));
            }
            _ => {
                return Err(invalid(
                    "payload_mass_kg must be zero or positive, payload_com_m finite, and payload_com_m needs payload_mass_kg".into(),
                ));
            }
        }
        let compliance = compliance::from_entries(&self.joint).map_err(invalid)?;
        let mut joints = Vec::with_capacity(self.joint.len());
        for (i, j) in self.joint.into_iter().enumerate() {
            let (lower, upper) =
                joint_limits(&j).map_err(|m| invalid(format!("joint {} ('{}'): {m}", i + 1, j.name)))?;
            joints.push(Joint {
                name: j.name,
                kind: j.kind,
                lower,
                upper,
            });
        }
        let mut frames = Vec::new();
        let mut frame_names = Vec::new();
        let mut capsule_radius_m = Vec::new();
        for (i, f) in self.frame.into_iter().enumerate() {
            if let Some(r) = f.capsule_radius_m
                && !(r >= 0.0 && r.is_finite())
            {
                return Err(invalid(format!(
                    "frame {} ('{}'): capsule_radius_m must be zero or positive (found {r})",
                    i + 1,
                    f.name
                )));
            }
            capsule_radius_m.push(f.capsule_radius_m);
            let t = frame_transform(&f).map_err(|m| invalid(format!("frame {} ('{}'){m}", i + 1, f.name)))?;
            frames.push(t);
            frame_names.push(f.name);
        }
        if let Some(src) = &self.source {
            src.validate(&frame_names).map_err(invalid)?;
        }
        Ok(Model {
            name: self.name,
            description: self.description,
            joints,
            frames,
            frame_names,
            source: self.source,
            capsule_radius_m,
            mass,
            compliance,
        })
    }
}

/// Limits (rad or m) of a joint entry: exactly one of limits_deg / limits_rad (revolute),
/// limits_m (prismatic), or `continuous = true` (revolute, ±inf).
fn joint_limits(j: &JointEntry) -> Result<(f64, f64), String> {
    if j.continuous == Some(true) {
        if j.kind != JointKind::Revolute {
            return Err("only a revolute joint can be continuous".into());
        }
        if j.limits_deg.is_some() || j.limits_rad.is_some() || j.limits_m.is_some() {
            return Err("a continuous joint has no limits: remove limits_* or continuous".into());
        }
        return Ok((f64::NEG_INFINITY, f64::INFINITY));
    }
    let given = [
        j.limits_deg.is_some(),
        j.limits_rad.is_some(),
        j.limits_m.is_some(),
    ];
    if given.iter().filter(|g| **g).count() != 1 {
        return Err(
            "give exactly one of limits_deg, limits_rad (revolute) or limits_m (prismatic), or continuous = true (revolute without limits)"
                .into(),
        );
    }
    let (lower, upper) = match (j.kind, j.limits_deg, j.limits_rad, j.limits_m) {
        (JointKind::Revolute, Some(d), _, _) => (d[0].to_radians(), d[1].to_radians()),
        (JointKind::Revolute, _, Some(r), _) => (r[0], r[1]),
        (JointKind::Prismatic, _, _, Some(m)) => (m[0], m[1]),
        _ => {
            return Err(format!(
                "a {:?} joint needs {} limits",
                j.kind,
                if j.kind == JointKind::Revolute {
                    "angular (limits_deg or limits_rad)"
                } else {
                    "linear (limits_m)"
                }
            ));
        }
    };
    if !(lower.is_finite() && upper.is_finite() && lower < upper) {
        return Err("limits must be finite with lower < upper".into());
    }
    Ok((lower, upper))
}

/// The transform of one `[[frame]]` entry (DH or translation + quaternion, then an optional
/// extra translation); `Err` is the message after "frame k ('name')".
fn frame_transform(f: &FrameEntry) -> Result<Se3, String> {
    let t = match (&f.dh, f.translation_m, f.quaternion_wxyz) {
        (Some(dh), None, None) => dh_standard(
            dh.d_m,
            dh.theta_deg.to_radians(),
            dh.a_m,
            dh.alpha_deg.to_radians(),
        ),
        (None, Some(p), q) => {
            let q = q.unwrap_or([1.0, 0.0, 0.0, 0.0]);
            let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(n.is_finite() && (n - 1.0).abs() < 1e-6) {
                return Err(format!(": quaternion_wxyz must have unit norm (found {n})"));
            }
            Se3::from_quat_wxyz(q, Vector3::new(p[0], p[1], p[2]))
        }
        (None, None, None) => Se3::identity(),
        _ => {
            return Err(": give either dh = {…} or translation_m (+ quaternion_wxyz), not both".into());
        }
    };
    let t = match f.then_translation_m {
        Some(p) => t * Se3::from_translation(Vector3::new(p[0], p[1], p[2])),
        None => t,
    };
    if !(t.trans.iter().all(|x| x.is_finite()) && t.rot.iter().all(|x| x.is_finite())) {
        return Err(" is not finite".into());
    }
    // A link longer than 1 km is a unit mistake (mm for m) or a corrupt value.
    if t.trans.norm() > MAX_FRAME_TRANSLATION_M {
        return Err(format!(
            ": translation of {:.3e} m (at most {MAX_FRAME_TRANSLATION_M} m): translation_m is in metres",
            t.trans.norm()
        ));
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::pa10;

    /// Mass properties survive the model file, and a file giving some joints a body and not
    /// others, a negative mass or gravity without masses is refused, naming the joint.
    #[test]
    fn mass_properties_round_trip_and_partial_bodies_are_refused() {
        let mut m = pa10();
        let bodies = (0..m.n_joints())
            .map(|i| inertia::Body {
                mass_kg: 1.0 + i as f64,
                com_m: Vector3::new(0.01 * i as f64, -0.02, 0.1),
                inertia_kgm2: Matrix3::new(0.3, 0.01, 0.02, 0.01, 0.2, 0.03, 0.02, 0.03, 0.1),
            })
            .collect();
        let mut mass = inertia::MassProperties::new(bodies);
        mass.gravity_m_s2 = Vector3::new(0.0, 0.5, -9.8);
        m.mass = Some(mass);
        let text = m.to_toml_string().unwrap();
        assert_eq!(Model::from_toml_str(&text, "m.toml").unwrap().mass, m.mass);
        let first = text.replacen("body_mass_kg = 1.0\n", "", 1);
        let e = Model::from_toml_str(&first, "m.toml").unwrap_err().to_string();
        assert!(
            e.contains("m.toml") && e.contains("joint 1") && e.contains("body_mass_kg"),
            "{e}"
        );
        let negative = text.replacen("body_mass_kg = 2.0", "body_mass_kg = -2.0", 1);
        let e = Model::from_toml_str(&negative, "m.toml").unwrap_err().to_string();
        assert!(e.contains("joint 2") && e.contains("zero or positive"), "{e}");
        let mut plain = pa10().to_toml_string().unwrap();
        plain = plain.replacen("[[joint]]", "gravity_m_s2 = [0.0, 0.0, -9.81]\n\n[[joint]]", 1);
        let e = Model::from_toml_str(&plain, "m.toml").unwrap_err().to_string();
        assert!(e.contains("gravity_m_s2"), "{e}");
    }

    #[test]
    fn pa10_loads_and_matches_dh_chain() {
        let m = pa10();
        assert_eq!(m.n_joints(), 7);
        assert_eq!(m.frames.len(), 8);
        // Straight-up home: all DH alphas cancel in pairs, so the tool sits on the base z axis.
        let fk = m.fk(&[0.0; 7]).unwrap();
        let z = 0.317 + 0.450 + 0.480 + 0.070 + 0.100;
        assert!((fk.end.trans - Vector3::new(0.0, 0.0, z)).norm() < 1e-12);
        // The same pose from a plain DH product.
        let d = [0.317, 0.0, 0.450, 0.0, 0.480, 0.0, 0.070];
        let alpha = [-90.0f64, 90.0, -90.0, 90.0, -90.0, 90.0, 0.0];
        let q = [0.1, -0.2, 0.3, 0.4, -0.5, 0.6, -0.7];
        let mut t = Se3::identity();
        for i in 0..7 {
            t = t * dh_standard(d[i], q[i], 0.0, alpha[i].to_radians());
        }
        t = t * Se3::from_translation(Vector3::new(0.0, 0.0, 0.1));
        let fk = m.fk(&q).unwrap();
        assert!((fk.end.to_matrix() - t.to_matrix()).abs().max() < 1e-12);
    }

    #[test]
    fn toml_round_trip_preserves_model() {
        let m = pa10();
        let text = m.to_toml_string().unwrap();
        let back = Model::from_toml_str(&text, "roundtrip").unwrap();
        for (a, b) in m.frames.iter().zip(&back.frames) {
            assert!((a.to_matrix() - b.to_matrix()).abs().max() < 1e-15);
        }
        assert_eq!(m.joints.len(), back.joints.len());
        assert!((m.joints[1].upper - back.joints[1].upper).abs() < 1e-15);
    }

    #[test]
    fn bad_models_are_rejected_with_a_reason() {
        let err = Model::from_toml_str(
            "format='poecal-model'\nversion=1\nname='x'\njoint=[]\nframe=[]",
            "m.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("m.toml") && err.contains("no [[joint]]"), "{err}");
        let two_frames = r#"
format = "poecal-model"
version = 1
name = "x"
[[joint]]
name = "j1"
kind = "prismatic"
limits_deg = [-1, 1]
[[frame]]
name = "a"
[[frame]]
name = "b"
"#;
        let err = Model::from_toml_str(two_frames, "p.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("linear (limits_m)"), "{err}");
        let m = pa10();
        assert!(matches!(
            m.fk(&[0.0; 3]),
            Err(ModelError::JointCount { got: 3, expected: 7 })
        ));
    }

    #[test]
    fn continuous_joints_have_infinite_limits_and_round_trip() {
        let text = r#"
format = "poecal-model"
version = 1
name = "c"
[[joint]]
name = "wheel"
kind = "revolute"
continuous = true
[[joint]]
name = "lift"
kind = "prismatic"
limits_m = [0, 0.3]
[[frame]]
name = "a"
[[frame]]
name = "b"
translation_m = [0, 0, 0.1]
[[frame]]
name = "c"
"#;
        let m = Model::from_toml_str(text, "c.toml").unwrap();
        assert!(m.joints[0].is_continuous() && !m.joints[1].is_continuous());
        assert_eq!(
            (m.joints[0].lower, m.joints[0].upper),
            (f64::NEG_INFINITY, f64::INFINITY)
        );
        let out = m.to_toml_string().unwrap();
        assert!(out.contains("continuous = true") && !out.contains("inf"), "{out}");
        assert_eq!(Model::from_toml_str(&out, "back").unwrap().joints, m.joints);
        // The simulator's clamping copes with unlimited joints.
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
        let q = crate::sim::random_joints_near(&mut rng, &m, &[10.0, 0.1], 0.2);
        assert!(q[0] > 9.7 && q[0] < 10.3 && q[1] <= 0.3, "{q:?}");
        for bad in [
            text.replace("continuous = true", "continuous = true\nlimits_deg = [-1, 1]"),
            text.replace("limits_m = [0, 0.3]", "continuous = true"),
        ] {
            let e = Model::from_toml_str(&bad, "c.toml").unwrap_err().to_string();
            assert!(e.contains("continuous"), "{e}");
        }
    }

    /// External oracle: Modern Robotics' FKinSpace on the PA-10 built from its DH table.
    #[test]
    fn fk_agrees_with_modern_robotics_fkinspace() {
        let t: toml::Table = include_str!("../tests/fixtures/modern_robotics.toml")
            .parse()
            .unwrap();
        let m = pa10();
        let cases = t["fk_pa10"].as_array().unwrap();
        assert_eq!(cases.len(), 10);
        for c in cases {
            let f = |k: &str| -> Vec<f64> {
                c[k].as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_float().unwrap())
                    .collect()
            };
            let expected = nalgebra::Matrix4::from_row_slice(&f("matrix"));
            let d = (m.fk(&f("q")).unwrap().end.to_matrix() - expected).abs().max();
            assert!(d < 1e-12, "FK differs from FKinSpace by {d}");
        }
    }
}
