//! The mass properties of a URDF: each link's `<inertial>` read as a body in the link's
//! frame, and the chain's bodies gathered from them (see [`crate::model::inertia`]).

use super::{UrdfRobot, chain, invalid, numbers};
use crate::lie::Se3;
use crate::model::inertia::{Body, MassProperties};
use crate::robot::RobotError;
use std::collections::HashMap;

/// `<origin xyz rpy>` of element `n` (identity when absent).
fn parse_origin(n: roxmltree::Node, path: &str) -> Result<Se3, RobotError> {
    let doc = n.document();
    let Some(o) = n
        .children()
        .find(|c| c.is_element() && c.tag_name().name() == "origin")
    else {
        return Ok(Se3::identity());
    };
    let line = doc.text_pos_at(o.range().start).row;
    let get = |k: &str| {
        o.attribute(k)
            .map(|t| numbers::<3>(path, line, k, t))
            .transpose()
            .map(|v| v.unwrap_or([0.0; 3]))
    };
    let (p, r) = (get("xyz")?, get("rpy")?);
    Ok(chain::xyz_rpy([p[0], p[1], p[2], r[0], r[1], r[2]]))
}

/// A link's `<inertial>` (mass, centre of mass, inertia) as a [`Body`] in the link's frame:
/// the centre of mass at the inertial's origin, the inertia turned from its axes into the
/// link's. None when the link has no `<inertial>`.
pub(super) fn parse_inertial(link: roxmltree::Node, path: &str) -> Result<Option<Body>, RobotError> {
    let doc = link.document();
    let Some(n) = link
        .children()
        .find(|c| c.is_element() && c.tag_name().name() == "inertial")
    else {
        return Ok(None);
    };
    let line = doc.text_pos_at(n.range().start).row;
    let name = link.attribute("name").unwrap_or("?");
    let child = |tag: &str| {
        n.children()
            .find(|c| c.is_element() && c.tag_name().name() == tag)
    };
    let mass = match child("mass").and_then(|m| m.attribute("value")) {
        Some(t) => numbers::<1>(path, line, "mass value", t)?[0],
        None => {
            return Err(invalid(
                path,
                line,
                format!("link '{name}': <inertial> without <mass value=\"…\"/>"),
            ));
        }
    };
    if !(mass >= 0.0 && mass.is_finite()) {
        return Err(invalid(
            path,
            line,
            format!("link '{name}': <mass value=\"{mass}\"/> must be zero or positive"),
        ));
    }
    let mut k = [0.0; 6];
    if let Some(i) = child("inertia") {
        for (slot, key) in k.iter_mut().zip(["ixx", "iyy", "izz", "ixy", "ixz", "iyz"]) {
            if let Some(t) = i.attribute(key) {
                *slot = numbers::<1>(path, line, key, t)?[0];
            }
        }
    }
    let body = Body {
        mass_kg: mass,
        com_m: nalgebra::Vector3::zeros(),
        inertia_kgm2: nalgebra::Matrix3::new(k[0], k[3], k[4], k[3], k[1], k[5], k[4], k[5], k[2]),
    };
    Ok(Some(body.transformed(&parse_origin(n, path)?)))
}

impl UrdfRobot {
    /// The mass properties of the chain whose moving joints are `moving` (indices into
    /// `joints`, base first) and whose local POE frames are `frames`:
    /// body i gathers every link below moving joint i's child that is not below moving joint
    /// i + 1's child (side branches, fixed tools, joints outside the chain held at zero), each
    /// link's `<inertial>` placed by the tree at q = 0 and expressed in the frame joint i
    /// carries at q = 0. None when no link below the base has an `<inertial>`.
    pub fn bodies(&self, base: &str, moving: &[usize], frames: &[Se3]) -> Option<MassProperties> {
        let parent_joint: HashMap<&str, usize> = self
            .joints
            .iter()
            .enumerate()
            .map(|(k, j)| (j.child.as_str(), k))
            .collect();
        let body_of_child: HashMap<&str, usize> = moving
            .iter()
            .enumerate()
            .map(|(b, &k)| (self.joints[k].child.as_str(), b))
            .collect();
        let n = moving.len();
        let mut placed: Vec<Body> = vec![Body::massless(); n];
        let mut any = false;
        for (link, inertial) in self.links.iter().zip(&self.inertials) {
            let Some(inertial) = inertial else { continue };
            // Up the tree: the link's pose in the base frame at q = 0, and its body.
            let (mut t, mut at, mut body) = (Se3::identity(), link.as_str(), None);
            while at != base {
                if body.is_none() {
                    body = body_of_child.get(at).copied();
                }
                let Some(&k) = parent_joint.get(at) else { break };
                t = self.joints[k].origin * t;
                at = self.joints[k].parent.as_str();
            }
            let (true, Some(b)) = (at == base, body) else {
                continue;
            };
            any = true;
            placed[b] = placed[b].combined(&inertial.transformed(&t));
        }
        if !any {
            return None;
        }
        // Body frames at q = 0: T_{0,1}(0) … T_{i-1,i}(0) (every joint motion is identity).
        let mut t = Se3::identity();
        let mut bodies = Vec::with_capacity(n);
        for (i, b) in placed.iter().enumerate() {
            t = t * frames[i];
            bodies.push(b.transformed(&t.inverse()).tidied());
        }
        Some(MassProperties::new(bodies))
    }
}
