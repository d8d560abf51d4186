//! Calibrated URDF export.
//!
//! - **Into the original URDF** ([`patch_template`]): for the chain the model was imported
//!   from, only the `<origin>` elements of the joints that carry a calibrated frame are
//!   replaced (byte ranges from the parser), so meshes, inertias, other links, gazebo tags,
//!   comments and formatting stay byte-for-byte. Axes are kept, so child links (and what is
//!   attached to them) move with the calibrated frames; the new origins come from
//!   [`chain::origin_updates`]. When the tip link is the child of a moving joint, a fixed
//!   joint and link `<tip>_calibrated` are appended before `</robot>` for the tool frame.
//! - **A fresh kinematic URDF** ([`fresh_urdf`]): every local frame T_{i-1,i}(0) as a joint
//!   origin with the axis along local z.
//!
//! Both return text; the caller writes it. Each changed joint origin is reported as a
//! [`JointChange`] relative to the original (translation in the parent link frame, rotation
//! vector of R_oldᵀ R_new).

use super::RobotError;
use super::chain;
use super::urdf::{self, ImportSpec};
use crate::lie::{Se3, so3_log};
use crate::model::source::SourceKind;
use crate::model::{JointKind, Model};
use std::fmt::Write;

/// The change of one URDF joint origin, relative to the original file.
#[derive(Clone, Debug, PartialEq)]
pub struct JointChange {
    /// Model frame number i of T_{i-1,i}(0), 1-based.
    pub frame: usize,
    pub frame_name: String,
    /// The URDF joint whose origin changed (for an appended tool joint, its new name).
    pub urdf_joint: String,
    pub parent_link: String,
    pub child_link: String,
    /// False when `keep_tip` left the tool frame as it was (the row says what it would be).
    pub written: bool,
    /// New minus old origin translation, in the parent link frame (m).
    pub dp_m: [f64; 3],
    /// Rotation vector of R_oldᵀ R_new, in the joint frame (rad).
    pub dr_rad: [f64; 3],
}

/// Result of [`patch_template`].
#[derive(Clone, Debug)]
pub struct Patched {
    pub text: String,
    pub changes: Vec<JointChange>,
    /// Things the user should know (template differs from the import source, appended joint).
    pub notes: Vec<String>,
}

/// Formats a number for a URDF attribute: shortest round-trip form, exponent outside
/// [1e-5, 1e6).
pub fn num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 {
        "0".into()
    } else if (1e-5..1e6).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// `<origin xyz="…" rpy="…"/>` of a transform.
pub fn origin_element(t: &Se3) -> String {
    let v = chain::to_xyz_rpy(t);
    format!(
        "<origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>",
        num(v[0]),
        num(v[1]),
        num(v[2]),
        num(v[3]),
        num(v[4]),
        num(v[5])
    )
}

fn change_of(old: &Se3, new: &Se3) -> ([f64; 3], [f64; 3]) {
    let dp = new.trans - old.trans;
    let dr = so3_log(&(old.rot.transpose() * new.rot));
    ([dp.x, dp.y, dp.z], [dr.x, dr.y, dr.z])
}

/// The template's chain for `model` (checked against the model's `[source]`), with notes.
struct TemplateChain<'a> {
    robot: urdf::UrdfRobot,
    idx: Vec<usize>,
    chain: Vec<chain::ChainJoint>,
    tool: Se3,
    tip: &'a str,
    notes: Vec<String>,
}

fn template_chain<'a>(template: &str, path: &str, model: &'a Model) -> Result<TemplateChain<'a>, RobotError> {
    let err = |message: String| RobotError::Other {
        path: path.into(),
        message,
    };
    let src = model
        .source
        .as_ref()
        .filter(|s| s.kind == SourceKind::Urdf)
        .ok_or_else(|| {
            err(format!(
                "model '{}' was not imported from a URDF (no [source] kind = \"urdf\"): --template needs a model made by `poecal model from-urdf` (or calibrated from one)",
                model.name
            ))
        })?;
    let (base, tip) = (
        src.base_link.as_deref().unwrap_or_default(),
        src.tip_link.as_deref().unwrap_or_default(),
    );
    let robot = urdf::parse(template, path)?;
    let idx = robot.chain(base, tip, path)?;
    let chain = robot.chain_joints(&idx, path)?;
    let tool = super::tool_of(Some(src));
    let (nominal, groups) = chain::local_frames(&chain, &tool);
    let names: Vec<Vec<&str>> = groups
        .iter()
        .map(|g| g.iter().map(|&k| chain[k].name.as_str()).collect())
        .collect();
    let recorded: Vec<Vec<&str>> = src
        .frame
        .iter()
        .map(|f| f.urdf_joints.iter().map(|s| s.as_str()).collect())
        .collect();
    if names != recorded || nominal.len() != model.frames.len() {
        return Err(err(format!(
            "the chain {base} → {tip} of this URDF has the joints {names:?} per frame, but the model was imported from {recorded:?}: use the URDF the model came from ({})",
            src.path
        )));
    }
    let mut notes = Vec::new();
    let sha = super::sha256_hex(template.as_bytes());
    if sha != src.sha256 {
        notes.push(format!(
            "{path} is not the file the model was imported from ({}: sha256 {} vs {}); the chain matches, changes are relative to {path}",
            src.path,
            &sha[..12],
            &src.sha256[..12.min(src.sha256.len())]
        ));
    }
    Ok(TemplateChain {
        robot,
        idx,
        chain,
        tool,
        tip,
        notes,
    })
}

/// Writes the calibrated frames of `model` into `template` (the URDF it was imported from).
pub fn patch_template(
    template: &str,
    path: &str,
    model: &Model,
    keep_tip: bool,
) -> Result<Patched, RobotError> {
    let TemplateChain {
        robot,
        idx,
        chain,
        tool,
        tip,
        mut notes,
    } = template_chain(template, path, model)?;
    let updates = chain::origin_updates(&chain, &model.frames, &tool, false);
    let mut edits: Vec<(std::ops::Range<usize>, String)> = Vec::new();
    let mut changes = Vec::new();
    let mut tip_now = tip.to_string();
    let last_frame = model.frames.len() - 1;
    for u in &updates {
        let written = !(keep_tip && u.frame == last_frame);
        match u.joint {
            Some(k) => {
                let j = &robot.joints[idx[k]];
                let (dp, dr) = change_of(&chain[k].origin, &u.origin);
                changes.push(JointChange {
                    frame: u.frame + 1,
                    frame_name: model.frame_names[u.frame].clone(),
                    urdf_joint: j.name.clone(),
                    parent_link: j.parent.clone(),
                    child_link: j.child.clone(),
                    written,
                    dp_m: dp,
                    dr_rad: dr,
                });
                if written {
                    let el = origin_element(&u.origin);
                    match &j.origin_span {
                        Some(r) => edits.push((r.clone(), el)),
                        None => edits.push((j.insert_at..j.insert_at, format!("{el}{}", j.indent))),
                    }
                }
            }
            None => {
                let link = unused_name(&robot.links, &format!("{tip}_calibrated"));
                let joint = format!("{link}_joint");
                let (dp, dr) = change_of(&Se3::identity(), &u.origin);
                changes.push(JointChange {
                    frame: u.frame + 1,
                    frame_name: model.frame_names[u.frame].clone(),
                    urdf_joint: joint.clone(),
                    parent_link: tip.into(),
                    child_link: link.clone(),
                    written,
                    dp_m: dp,
                    dr_rad: dr,
                });
                if written {
                    tip_now = link.clone();
                    notes.push(format!(
                        "the tip link '{tip}' is the child of a moving joint: the calibrated tool frame is the new link '{link}' (fixed joint '{joint}', appended before </robot>)"
                    ));
                    let body = format!(
                        "  <!-- added by poecal model to-urdf: the calibrated tool frame -->\n  <link name=\"{link}\"/>\n  <joint name=\"{joint}\" type=\"fixed\">\n    <parent link=\"{tip}\"/>\n    <child link=\"{link}\"/>\n    {}\n  </joint>\n",
                        origin_element(&u.origin)
                    );
                    edits.push((robot.end_of_robot..robot.end_of_robot, body));
                }
            }
        }
    }
    let text = apply_edits(template, edits);
    check_export(&text, path, model, keep_tip, &tip_now)?;
    Ok(Patched { text, changes, notes })
}

fn unused_name(links: &[String], want: &str) -> String {
    let mut name = want.to_string();
    let mut k = 2;
    while links.contains(&name) {
        name = format!("{want}_{k}");
        k += 1;
    }
    name
}

/// Applies non-overlapping (range, replacement) edits; everything else is copied verbatim.
fn apply_edits(text: &str, mut edits: Vec<(std::ops::Range<usize>, String)>) -> String {
    edits.sort_by_key(|(r, _)| (r.start, r.end));
    let mut out = String::with_capacity(text.len() + 256);
    let mut at = 0;
    for (r, s) in edits {
        out.push_str(&text[at..r.start]);
        out.push_str(&s);
        at = r.end;
    }
    out.push_str(&text[at..]);
    out
}

/// Re-imports the exported chain (base → `tip`) and checks it reproduces the model's frames
/// (to 1e-12; the tool frame only when it was written).
fn check_export(text: &str, path: &str, model: &Model, keep_tip: bool, tip: &str) -> Result<(), RobotError> {
    let Some(src) = &model.source else { return Ok(()) };
    let spec = ImportSpec {
        base: src.base_link.as_deref().unwrap_or(""),
        tip,
        tool: src.tool_xyz_rpy,
        source_path: path.into(),
    };
    let back = urdf::import(text, path, &spec)?;
    let n = if keep_tip {
        model.frames.len() - 1
    } else {
        model.frames.len()
    };
    for i in 0..n {
        let d = (back.frames[i].to_matrix() - model.frames[i].to_matrix())
            .abs()
            .max();
        if !(d < 1e-12) {
            return Err(RobotError::Other {
                path: path.into(),
                message: format!(
                    "internal check failed: the exported frame {} differs from the model by {d:e}",
                    model.frame_names[i]
                ),
            });
        }
    }
    Ok(())
}

/// A new kinematic URDF of `model`: joint i with origin T_{i-1,i}(0) and axis 0 0 1, the tool
/// frame as a fixed joint to the tip link (and, when the model has a tool offset from its
/// import, a further fixed joint to link `poecal_tool`). `label` names the model in a comment.
pub fn fresh_urdf(model: &Model, label: &str) -> String {
    let src = model.source.as_ref();
    let n = model.n_joints();
    let base = src
        .and_then(|s| s.base_link.clone())
        .unwrap_or_else(|| "base_link".into());
    let mut links: Vec<String> = (0..n)
        .map(|i| {
            src.and_then(|s| s.frame.get(i))
                .map(|f| f.link.clone())
                .unwrap_or_else(|| format!("link_{}", i + 1))
        })
        .collect();
    links.insert(0, base);
    let tip_want = src
        .and_then(|s| s.tip_link.clone())
        .unwrap_or_else(|| "tool0".into());
    let tip = unused_name(&links, &tip_want);
    let tool = super::tool_of(src);
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        s,
        "<!-- Written by poecal model to-urdf from {}: the local POE frames T_(i-1,i)(0) as joint origins, every joint about / along its local z. Kinematics only. -->",
        xml_escape(label)
    );
    let _ = writeln!(s, "<robot name=\"{}\">", xml_escape(&model.name));
    let _ = writeln!(s, "  <link name=\"{}\"/>", xml_escape(&links[0]));
    for (i, j) in model.joints.iter().enumerate() {
        let kind = match j.kind {
            JointKind::Prismatic => "prismatic",
            JointKind::Revolute if j.is_continuous() => "continuous",
            JointKind::Revolute => "revolute",
        };
        let _ = writeln!(s, "  <joint name=\"{}\" type=\"{kind}\">", xml_escape(&j.name));
        let _ = writeln!(s, "    <parent link=\"{}\"/>", xml_escape(&links[i]));
        let _ = writeln!(s, "    <child link=\"{}\"/>", xml_escape(&links[i + 1]));
        let _ = writeln!(s, "    {}", origin_element(&model.frames[i]));
        let _ = writeln!(s, "    <axis xyz=\"0 0 1\"/>");
        if !j.is_continuous() {
            let _ = writeln!(
                s,
                "    <limit lower=\"{}\" upper=\"{}\" effort=\"0\" velocity=\"0\"/>",
                num(j.lower),
                num(j.upper)
            );
        }
        let _ = writeln!(s, "  </joint>");
        let _ = writeln!(s, "  <link name=\"{}\"/>", xml_escape(&links[i + 1]));
    }
    let fixed = |s: &mut String, name: &str, parent: &str, child: &str, t: &Se3| {
        let _ = writeln!(s, "  <joint name=\"{}\" type=\"fixed\">", xml_escape(name));
        let _ = writeln!(s, "    <parent link=\"{}\"/>", xml_escape(parent));
        let _ = writeln!(s, "    <child link=\"{}\"/>", xml_escape(child));
        let _ = writeln!(s, "    {}", origin_element(t));
        let _ = writeln!(s, "  </joint>");
        let _ = writeln!(s, "  <link name=\"{}\"/>", xml_escape(child));
    };
    let tip_frame = model.frames[n] * tool.inverse();
    fixed(&mut s, &format!("{tip}_joint"), &links[n], &tip, &tip_frame);
    if src.and_then(|x| x.tool_xyz_rpy).is_some() {
        fixed(&mut s, "poecal_tool_joint", &tip, "poecal_tool", &tool);
    }
    let _ = writeln!(s, "</robot>");
    s
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests;
