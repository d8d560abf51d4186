//! URDF import: the chain from a base link to a tip link as a local POE model.
//!
//! Parsed with `roxmltree` (positions of every element, so errors carry line numbers and the
//! exporter can replace exact byte ranges of the original text). Only the direct `<link>`
//! and `<joint>` children of `<robot>` count (a `<joint>` inside `<transmission>` does not).
//! Joints of the chain: revolute, continuous and prismatic with any axis (normalised; the
//! local frame is rotated so that the axis is local z, see [`super::chain`]), fixed joints
//! folded into the next frame. Rejected with the line: two links or two joints of one name,
//! floating and planar joints, mimic joints, zero-length axes, missing or empty limits; xacro
//! files are recognised and the user is told to expand them first.

use super::RobotError;
use super::chain::{self, ChainJoint, ChainKind};
use crate::lie::Se3;
use crate::model::source::{FrameSource, ModelSource, SourceKind};
use crate::model::{Joint, JointKind, Model};
use nalgebra::Vector3;
use std::collections::HashMap;
use std::ops::Range;

/// One `<joint>` of a URDF, with the byte ranges the exporter needs.
#[derive(Clone, Debug)]
pub struct UrdfJoint {
    pub name: String,
    /// The `type` attribute as written.
    pub kind: String,
    pub parent: String,
    pub child: String,
    /// `<origin xyz rpy>` (identity when absent).
    pub origin: Se3,
    /// `<axis xyz>` as written (URDF default: 1 0 0).
    pub axis: Vector3<f64>,
    /// `<limit lower upper>` (rad or m), when present.
    pub limit: Option<(f64, f64)>,
    /// Name of the joint it mimics, when it has a `<mimic>`.
    pub mimic: Option<String>,
    /// Line of the `<joint>` start tag (1-based).
    pub line: u32,
    /// Byte range of the `<origin>` element, when present.
    pub origin_span: Option<Range<usize>>,
    /// Byte range of the whole `<joint>` element.
    pub span: Range<usize>,
    /// Where an `<origin>` is inserted when the joint has none: the start of its first child
    /// element, and the whitespace before it (the indentation to repeat).
    pub insert_at: usize,
    pub indent: String,
}

/// The links and joints of a URDF.
#[derive(Clone, Debug)]
pub struct UrdfRobot {
    pub name: String,
    pub links: Vec<String>,
    /// Each link's `<inertial>` in its own frame (same order as `links`), when it has one.
    pub inertials: Vec<Option<crate::model::inertia::Body>>,
    pub joints: Vec<UrdfJoint>,
    /// Byte offset of `</robot>` (where new elements are appended).
    pub end_of_robot: usize,
}

/// What Pinocchio and FIGAROH call the root of a URDF tree; as `--base` it means the URDF's
/// root link (see [`UrdfRobot::base_link`]).
pub const UNIVERSE: &str = "universe";

/// The note for a `--base` that [`UrdfRobot::base_link`] resolved to another link.
pub fn base_note(base: &str, link: &str) -> Option<String> {
    (base != link).then(|| format!("base '{base}' taken as the URDF's root link '{link}'"))
}

const XACRO_NS: [&str; 2] = ["http://www.ros.org/wiki/xacro", "http://wiki.ros.org/xacro"];

fn invalid(path: &str, line: u32, message: String) -> RobotError {
    RobotError::Invalid {
        path: path.to_string(),
        line,
        message,
    }
}

fn numbers<const N: usize>(path: &str, line: u32, what: &str, text: &str) -> Result<[f64; N], RobotError> {
    let v: Vec<&str> = text.split_whitespace().collect();
    let bad = || invalid(path, line, format!("{what}=\"{text}\": expected {N} numbers"));
    if v.len() != N {
        return Err(bad());
    }
    let mut out = [0.0; N];
    for (o, s) in out.iter_mut().zip(v) {
        *o = s.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(bad)?;
    }
    Ok(out)
}

/// Refuses a `.xacro` file name before reading anything.
fn check_not_xacro_name(path: &str) -> Result<(), RobotError> {
    if path.ends_with(".xacro") {
        return Err(RobotError::Xacro {
            path: path.into(),
            line: None,
            what: "the file name ends in .xacro".into(),
        });
    }
    Ok(())
}

/// Whether namespace `ns` of an element or attribute of `n` is xacro's: one of the xacro
/// URIs, or whatever URI the `xacro:` prefix is bound to there.
fn is_xacro_ns(n: roxmltree::Node, ns: Option<&str>) -> bool {
    ns.is_some_and(|ns| XACRO_NS.contains(&ns) || n.lookup_namespace_uri(Some("xacro")) == Some(ns))
}

/// Refuses unexpanded xacro, decided from the parsed document (so xacro text in comments and
/// a bare `xmlns:xacro` declaration, both common in xacro's own output, are fine): an element
/// or attribute in the xacro namespace, or a `${…}` / `$(…)` in an attribute value.
fn check_not_xacro(doc: &roxmltree::Document, path: &str) -> Result<(), RobotError> {
    for n in doc.descendants().filter(|n| n.is_element()) {
        let what = if is_xacro_ns(n, n.tag_name().namespace()) {
            Some(format!("<xacro:{}> is a xacro element", n.tag_name().name()))
        } else if let Some(a) = n.attributes().find(|a| is_xacro_ns(n, a.namespace())) {
            Some(format!("xacro:{} is a xacro attribute", a.name()))
        } else {
            n.attributes()
                .find(|a| a.value().contains("${") || a.value().contains("$("))
                .map(|a| format!("unexpanded expression {}=\"{}\"", a.name(), a.value()))
        };
        if let Some(what) = what {
            return Err(RobotError::Xacro {
                path: path.into(),
                line: Some(doc.text_pos_at(n.range().start).row),
                what,
            });
        }
    }
    Ok(())
}

/// Parses URDF text; `path` names the file in errors.
pub fn parse(text: &str, path: &str) -> Result<UrdfRobot, RobotError> {
    check_not_xacro_name(path)?;
    let opts = roxmltree::ParsingOptions {
        allow_dtd: true,
        ..Default::default()
    };
    let doc = roxmltree::Document::parse_with_options(text, opts).map_err(|e| match e {
        // `xacro:` used without declaring the namespace: still a xacro element or attribute.
        roxmltree::Error::UnknownNamespace(ref prefix, p) if prefix == "xacro" => RobotError::Xacro {
            path: path.into(),
            line: Some(p.row),
            what: "it has <xacro:…> elements or xacro:… attributes".into(),
        },
        _ => {
            let p = e.pos();
            RobotError::Xml {
                path: path.into(),
                line: p.row,
                col: p.col,
                message: e.to_string(),
            }
        }
    })?;
    check_not_xacro(&doc, path)?;
    let line_of = |n: roxmltree::Node| doc.text_pos_at(n.range().start).row;
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(invalid(
            path,
            line_of(root),
            format!(
                "the root element is <{}>, a URDF has <robot>",
                root.tag_name().name()
            ),
        ));
    }
    let mut links = Vec::new();
    let mut inertials = Vec::new();
    let mut joints = Vec::new();
    let (mut link_lines, mut joint_lines) = (HashMap::new(), HashMap::new());
    for n in root.children().filter(|n| n.is_element()) {
        match n.tag_name().name() {
            "link" => {
                let name = n
                    .attribute("name")
                    .ok_or_else(|| invalid(path, line_of(n), "<link> without a name".into()))?;
                check_unique(&mut link_lines, "link", name, line_of(n), path)?;
                links.push(name.to_string());
                inertials.push(inertial::parse_inertial(n, path)?);
            }
            "joint" => {
                let j = parse_joint(n, text, path, line_of(n))?;
                check_unique(&mut joint_lines, "joint", &j.name, j.line, path)?;
                joints.push(j);
            }
            _ => {}
        }
    }
    let end_of_robot = text[..root.range().end].rfind("</").unwrap_or(root.range().end);
    Ok(UrdfRobot {
        name: root.attribute("name").unwrap_or("robot").to_string(),
        links,
        inertials,
        joints,
        end_of_robot,
    })
}

/// Refuses a second `<link>` or `<joint>` (`what`) of the same name; `seen` maps the names so
/// far to their lines.
fn check_unique(
    seen: &mut HashMap<String, u32>,
    what: &str,
    name: &str,
    line: u32,
    path: &str,
) -> Result<(), RobotError> {
    match seen.insert(name.to_string(), line) {
        Some(first) => Err(invalid(
            path,
            line,
            format!(
                "a second {what} named '{name}' (the first is on line {first}): {what} names must be unique in a URDF; rename or remove one of them"
            ),
        )),
        None => Ok(()),
    }
}

fn parse_joint(n: roxmltree::Node, text: &str, path: &str, line: u32) -> Result<UrdfJoint, RobotError> {
    let doc = n.document();
    let ln = |c: roxmltree::Node| doc.text_pos_at(c.range().start).row;
    let name = n
        .attribute("name")
        .ok_or_else(|| invalid(path, line, "<joint> without a name".into()))?
        .to_string();
    let kind = n
        .attribute("type")
        .ok_or_else(|| invalid(path, line, format!("joint '{name}' has no type")))?
        .to_string();
    let child_el = |tag: &str| {
        n.children()
            .find(|c| c.is_element() && c.tag_name().name() == tag)
    };
    let link_of = |tag: &str| -> Result<String, RobotError> {
        child_el(tag)
            .and_then(|c| c.attribute("link"))
            .map(str::to_string)
            .ok_or_else(|| invalid(path, line, format!("joint '{name}' has no <{tag} link=\"…\"/>")))
    };
    let (parent, child) = (link_of("parent")?, link_of("child")?);
    let mut origin = Se3::identity();
    let mut origin_span = None;
    if let Some(o) = child_el("origin") {
        let xyz = o
            .attribute("xyz")
            .map(|t| numbers::<3>(path, ln(o), "xyz", t))
            .transpose()?;
        let rpy = o
            .attribute("rpy")
            .map(|t| numbers::<3>(path, ln(o), "rpy", t))
            .transpose()?;
        let (p, r) = (xyz.unwrap_or([0.0; 3]), rpy.unwrap_or([0.0; 3]));
        origin = chain::xyz_rpy([p[0], p[1], p[2], r[0], r[1], r[2]]);
        origin_span = Some(o.range());
    }
    let axis = match child_el("axis") {
        Some(a) => {
            let v = a
                .attribute("xyz")
                .map(|t| numbers::<3>(path, ln(a), "xyz", t))
                .transpose()?
                .unwrap_or([1.0, 0.0, 0.0]);
            Vector3::new(v[0], v[1], v[2])
        }
        None => Vector3::x(),
    };
    let limit = match child_el("limit") {
        Some(l) => {
            let get = |k: &str| -> Result<f64, RobotError> {
                match l.attribute(k) {
                    None => Ok(0.0), // URDF default
                    Some(t) => Ok(numbers::<1>(path, ln(l), k, t)?[0]),
                }
            };
            Some((get("lower")?, get("upper")?))
        }
        None => None,
    };
    let mimic = child_el("mimic").map(|m| m.attribute("joint").unwrap_or("?").to_string());
    let first = n.children().find(|c| c.is_element());
    let insert_at = first.map(|c| c.range().start).unwrap_or(n.range().end);
    let indent = text[..insert_at]
        .rsplit('\n')
        .next()
        .filter(|s| s.chars().all(char::is_whitespace))
        .map(|s| format!("\n{s}"))
        .unwrap_or_default();
    Ok(UrdfJoint {
        name,
        kind,
        parent,
        child,
        origin,
        axis,
        limit,
        mimic,
        line,
        origin_span,
        span: n.range(),
        insert_at,
        indent,
    })
}

impl UrdfRobot {
    fn check_link(&self, link: &str, role: &str, path: &str) -> Result<(), RobotError> {
        if self.links.iter().any(|l| l == link) {
            return Ok(());
        }
        let hint = crate::text::did_you_mean(link, self.links.iter().map(|s| s.as_str()))
            .map(|h| format!(" (did you mean '{h}'?)"))
            .unwrap_or_default();
        let mut list: Vec<&str> = self.links.iter().map(|s| s.as_str()).take(12).collect();
        if self.links.len() > 12 {
            list.push("…");
        }
        Err(RobotError::Chain {
            path: path.into(),
            message: format!(
                "no link '{link}' (--{role}){hint}; the links are: {}",
                list.join(", ")
            ),
        })
    }

    /// The link `--base` names: the link itself, or for [`UNIVERSE`] (when no link has that
    /// name) the URDF's root link, the one link that is no joint's child.
    pub fn base_link<'a>(&'a self, base: &'a str, path: &str) -> Result<&'a str, RobotError> {
        if base != UNIVERSE || self.links.iter().any(|l| l == base) {
            return Ok(base);
        }
        let roots: Vec<&str> = self
            .links
            .iter()
            .map(|l| l.as_str())
            .filter(|l| !self.joints.iter().any(|j| j.child == *l))
            .collect();
        match roots[..] {
            [root] => Ok(root),
            _ => Err(RobotError::Chain {
                path: path.into(),
                message: format!(
                    "--base {UNIVERSE} (Pinocchio's name for the root of the tree) needs one root link (a link that is no joint's child), this URDF has {}{}: give the base link by name",
                    roots.len(),
                    if roots.is_empty() {
                        String::new()
                    } else {
                        format!(" ({})", roots.join(", "))
                    }
                ),
            }),
        }
    }

    /// Links from `link` up to the root, with the joints between them.
    fn path_up<'a>(
        &'a self,
        link: &'a str,
        parent_joint: &HashMap<&str, usize>,
    ) -> Vec<(&'a str, Option<usize>)> {
        let mut out = Vec::new();
        let mut cur = link;
        while let Some(&j) = parent_joint.get(cur) {
            if out.len() > self.joints.len() {
                break; // a cycle; reported by the caller's walk
            }
            out.push((cur, Some(j)));
            cur = &self.joints[j].parent;
        }
        out.push((cur, None));
        out
    }

    /// Indices of the joints from `base` down to `tip`, base side first.
    pub fn chain(&self, base: &str, tip: &str, path: &str) -> Result<Vec<usize>, RobotError> {
        self.check_link(base, "base", path)?;
        self.check_link(tip, "tip", path)?;
        let err = |message: String| RobotError::Chain {
            path: path.into(),
            message,
        };
        if base == tip {
            return Err(err(format!("--base and --tip are the same link '{base}'")));
        }
        let mut parent_joint: HashMap<&str, usize> = HashMap::new();
        for (k, j) in self.joints.iter().enumerate() {
            if let Some(&other) = parent_joint.get(j.child.as_str()) {
                return Err(err(format!(
                    "link '{}' is the child of two joints, '{}' (line {}) and '{}' (line {}): a URDF is a tree",
                    j.child, self.joints[other].name, self.joints[other].line, j.name, j.line
                )));
            }
            parent_joint.insert(&j.child, k);
        }
        let up = self.path_up(tip, &parent_joint);
        if up.len() > self.joints.len() + 1 {
            return Err(err(format!("the joints above link '{tip}' form a cycle")));
        }
        match up.iter().position(|(l, _)| *l == base) {
            Some(pos) => {
                let mut idx: Vec<usize> = up[..pos].iter().filter_map(|(_, j)| *j).collect();
                idx.reverse();
                Ok(idx)
            }
            None => {
                let walk: Vec<&str> = up.iter().map(|(l, _)| *l).collect();
                let swapped = self.path_up(base, &parent_joint).iter().any(|(l, _)| *l == tip);
                Err(err(format!(
                    "tip link '{tip}' is not below base link '{base}': going up from the tip the links are {} (the root){}",
                    walk.join(" ← "),
                    if swapped {
                        "; the base is below the tip: swap --base and --tip"
                    } else {
                        ""
                    }
                )))
            }
        }
    }

    /// The chain's joints as [`ChainJoint`]s, validated (types, mimic, axes, limits).
    pub fn chain_joints(&self, idx: &[usize], path: &str) -> Result<Vec<ChainJoint>, RobotError> {
        idx.iter()
            .map(|&k| to_chain_joint(&self.joints[k], path))
            .collect()
    }
}

fn to_chain_joint(j: &UrdfJoint, path: &str) -> Result<ChainJoint, RobotError> {
    let e = |m: String| invalid(path, j.line, format!("joint '{}': {m}", j.name));
    let kind = match j.kind.as_str() {
        "fixed" => ChainKind::Fixed,
        "revolute" => ChainKind::Revolute,
        "continuous" => ChainKind::Continuous,
        "prismatic" => ChainKind::Prismatic,
        "floating" | "planar" => {
            return Err(e(format!(
                "a {} joint is in the chain; poecal calibrates serial chains of revolute, continuous, prismatic and fixed joints: choose a --base below it",
                j.kind
            )));
        }
        other => {
            return Err(e(format!(
                "unknown joint type '{other}' (URDF: revolute, continuous, prismatic, fixed, floating, planar)"
            )));
        }
    };
    if let Some(m) = &j.mimic {
        return Err(e(format!(
            "it mimics joint '{m}'; poecal treats every joint of the chain as independent, so mimic joints are not supported in the chain (choose a tip before it)"
        )));
    }
    let mut axis = Vector3::z();
    let (mut lower, mut upper) = (0.0, 0.0);
    if kind.is_moving() {
        let norm = j.axis.norm();
        if !(norm > 1e-9) {
            return Err(e(format!(
                "zero-length axis <axis xyz=\"{} {} {}\"/>",
                j.axis.x, j.axis.y, j.axis.z
            )));
        }
        axis = j.axis / norm;
        if kind == ChainKind::Continuous {
            (lower, upper) = (f64::NEG_INFINITY, f64::INFINITY);
        } else {
            let Some((lo, hi)) = j.limit else {
                return Err(e(format!(
                    "a {} joint needs <limit lower=\"…\" upper=\"…\"/> ({})",
                    j.kind,
                    if kind == ChainKind::Revolute { "rad" } else { "m" }
                )));
            };
            if !(lo < hi) {
                return Err(e(format!(
                    "<limit lower=\"{lo}\" upper=\"{hi}\"/>: lower must be below upper"
                )));
            }
            (lower, upper) = (lo, hi);
        }
    }
    Ok(ChainJoint {
        name: j.name.clone(),
        kind,
        origin: j.origin,
        axis,
        lower,
        upper,
    })
}

/// What to import: the chain ends and an optional tool offset after the tip.
#[derive(Clone, Debug)]
pub struct ImportSpec<'a> {
    pub base: &'a str,
    pub tip: &'a str,
    /// x y z roll pitch yaw (m, rad) after the tip link.
    pub tool: Option<[f64; 6]>,
    /// The source path to record in the model (e.g. relative to the model file).
    pub source_path: String,
}

/// Imports the chain `spec.base` → `spec.tip` of URDF `text` as a local POE model.
pub fn import(text: &str, path: &str, spec: &ImportSpec) -> Result<Model, RobotError> {
    let robot = parse(text, path)?;
    let base = robot.base_link(spec.base, path)?;
    let idx = robot.chain(base, spec.tip, path)?;
    let chain = robot.chain_joints(&idx, path)?;
    if !chain.iter().any(|j| j.kind.is_moving()) {
        return Err(RobotError::Chain {
            path: path.into(),
            message: format!(
                "no revolute, continuous or prismatic joint between '{base}' and '{}'",
                spec.tip
            ),
        });
    }
    let tool = spec.tool.map(chain::xyz_rpy).unwrap_or_else(Se3::identity);
    let (frames, groups) = chain::local_frames(&chain, &tool);
    let joints = chain
        .iter()
        .filter(|j| j.kind.is_moving())
        .map(|j| Joint {
            name: j.name.clone(),
            kind: if j.kind == ChainKind::Prismatic {
                JointKind::Prismatic
            } else {
                JointKind::Revolute
            },
            lower: j.lower,
            upper: j.upper,
        })
        .collect::<Vec<_>>();
    let frame_names = super::frame_names(frames.len());
    let frame = groups
        .iter()
        .zip(&frame_names)
        .map(|(g, name)| FrameSource {
            frame: name.clone(),
            urdf_joints: g.iter().map(|&k| chain[k].name.clone()).collect(),
            link: match g.last() {
                Some(&k) => robot.joints[idx[k]].child.clone(),
                None => spec.tip.to_string(),
            },
        })
        .collect();
    let fixed = chain.iter().filter(|j| !j.kind.is_moving()).count();
    let moving: Vec<usize> = idx
        .iter()
        .zip(&chain)
        .filter(|(_, j)| j.kind.is_moving())
        .map(|(&k, _)| k)
        .collect();
    let mass = robot.bodies(base, &moving, &frames);
    Ok(Model {
        name: robot.name.clone(),
        description: format!(
            "imported from {} ({base} → {}: {} moving joints, {fixed} fixed joints folded in){}{}",
            spec.source_path,
            spec.tip,
            joints.len(),
            if spec.tool.is_some() {
                ", with a tool offset"
            } else {
                ""
            },
            base_note(spec.base, base)
                .map(|n| format!("; {n}"))
                .unwrap_or_default()
        ),
        capsule_radius_m: vec![None; frames.len()],
        mass,
        compliance: None,
        joints,
        frames,
        frame_names,
        source: Some(ModelSource {
            kind: SourceKind::Urdf,
            path: spec.source_path.clone(),
            sha256: super::sha256_hex(text.as_bytes()),
            base_link: Some(base.to_string()),
            tip_link: Some(spec.tip.to_string()),
            convention: None,
            tool_xyz_rpy: spec.tool,
            frame,
        }),
    })
}

mod inertial;

#[cfg(test)]
pub(crate) mod tests;
