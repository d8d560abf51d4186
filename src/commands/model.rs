//! `poecal model …`: robots in (URDF, DH table) and calibrated robots out (URDF, with the
//! per-joint changes as a table). Arguments and the file handling; the work is in
//! `poecal::robot`.

use crate::cli::{ModelArgs, ModelWhat};
use anyhow::{Context, Result, bail};
use poecal::model::Model;
use poecal::robot::{self, dh, export, urdf};
use poecal::{schema, table};
use std::path::{Component, Path, PathBuf};

pub fn run(a: ModelArgs) -> Result<()> {
    match a.what {
        ModelWhat::FromUrdf {
            urdf,
            base,
            tip,
            tool,
            name,
            inertias,
            out,
        } => from_urdf(
            &urdf,
            &base,
            &tip,
            tool.as_deref(),
            name,
            inertias.as_deref(),
            &out,
        ),
        ModelWhat::FromDh {
            table,
            convention,
            tool,
            name,
            out,
        } => from_dh(&table, &convention, tool.as_deref(), name, &out),
        ModelWhat::ToUrdf {
            calibrated,
            model,
            template,
            keep_tip,
            changes,
            compliance,
            out,
        } => to_urdf(
            &calibrated,
            model.as_deref(),
            template.as_deref(),
            keep_tip,
            changes,
            compliance.as_deref(),
            &out,
        ),
    }
}

fn read_text(path: &Path) -> Result<String> {
    let what = match path.extension().and_then(|e| e.to_str()) {
        Some("csv") => "DH table",
        Some("toml") => "TOML file",
        _ => "URDF file",
    };
    poecal::textfile::read_text(path, what).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// `target` relative to the folder of `out` (both as given on the command line, made
/// absolute); falls back to `target` as given.
fn relative_to_out(target: &Path, out: &Path) -> String {
    let abs = |p: &Path| std::path::absolute(p).ok();
    let (Some(t), Some(o)) = (abs(target), abs(out)) else {
        return target.display().to_string();
    };
    let t = normalise(&t);
    let dir = normalise(o.parent().unwrap_or(Path::new("/")));
    let (tc, dc): (Vec<_>, Vec<_>) = (t.components().collect(), dir.components().collect());
    let common = tc.iter().zip(&dc).take_while(|(a, b)| a == b).count();
    let mut rel = PathBuf::new();
    for _ in common..dc.len() {
        rel.push("..");
    }
    for c in &tc[common..] {
        rel.push(c.as_os_str());
    }
    rel.display().to_string()
}

fn normalise(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other.as_os_str()),
        }
    }
    out
}

fn print_model(m: &Model) {
    println!("  joint                      kind         lower        upper");
    for j in &m.joints {
        let (lo, hi, unit) = match j.kind {
            poecal::model::JointKind::Prismatic => (j.lower * 1e3, j.upper * 1e3, "mm"),
            _ => (j.lower.to_degrees(), j.upper.to_degrees(), "deg"),
        };
        let kind = if j.is_continuous() {
            "continuous"
        } else if j.kind == poecal::model::JointKind::Prismatic {
            "prismatic"
        } else {
            "revolute"
        };
        if j.is_continuous() {
            println!("  {:<26} {:<10} {:>12} {:>12}", j.name, kind, "-", "-");
        } else {
            println!(
                "  {:<26} {:<10} {:>9.3} {unit} {:>9.3} {unit}",
                j.name, kind, lo, hi
            );
        }
    }
    let home = m.fk_unchecked(&vec![0.0; m.n_joints()]).end.trans;
    println!("  tool at q = 0: ({:.4}, {:.4}, {:.4}) m", home.x, home.y, home.z);
}

fn write_model(m: &Model, out: &Path) -> Result<()> {
    poecal::catalog::atomic::write_text(out, &m.to_toml_string()?)?;
    // What is written must load back.
    Model::from_toml_file(out).with_context(|| format!("re-reading {}", out.display()))?;
    Ok(())
}

fn tool_arg(tool: Option<&str>) -> Result<Option<[f64; 6]>> {
    tool.map(robot::parse_tool)
        .transpose()
        .map_err(anyhow::Error::msg)
}

fn from_urdf(
    path: &Path,
    base: &str,
    tip: &str,
    tool: Option<&str>,
    name: Option<String>,
    inertias: Option<&Path>,
    out: &Path,
) -> Result<()> {
    let tool = tool_arg(tool)?;
    let p = path.display().to_string();
    let text = if p.ends_with(".xacro") {
        String::new()
    } else {
        read_text(path)?
    };
    let spec = urdf::ImportSpec {
        base,
        tip,
        tool,
        source_path: relative_to_out(path, out),
    };
    let mut m = urdf::import(&text, &p, &spec)?;
    if let Some(n) = name {
        m.name = n;
    }
    if let Some(v) = inertias {
        let vp = v.display().to_string();
        let vendor = urdf::import(&read_text(v)?, &vp, &spec)?;
        let names = |m: &poecal::model::Model| m.joints.iter().map(|j| j.name.clone()).collect::<Vec<_>>();
        if names(&vendor) != names(&m) {
            bail!(
                "{vp}: its chain from {base} to {tip} has the joints {:?}, {p} has {:?}: --inertias takes a description of the same arm",
                names(&vendor),
                names(&m)
            );
        }
        if vendor.mass.is_none() {
            bail!(
                "{vp}: no <inertial> on the chain from {base} to {tip}: nothing to take the mass properties from"
            );
        }
        m.mass = vendor.mass;
        println!("  mass properties from {vp} (matched by joint name)");
    }
    write_model(&m, out)?;
    let src = m.source.as_ref();
    let link = src.and_then(|s| s.base_link.as_deref()).unwrap_or(base);
    println!(
        "{}: {} moving joints from {link} to {tip} ({} URDF joints in the chain) -> {}",
        p,
        m.n_joints(),
        src.map_or(0, |s| s.frame.iter().map(|f| f.urdf_joints.len()).sum::<usize>()),
        out.display()
    );
    if let Some(note) = urdf::base_note(base, link) {
        println!("  note: {note}");
    }
    match &m.mass {
        Some(mass) => {
            let g = mass.gravity_m_s2;
            println!(
                "  mass properties: {} bodies, {:.3} kg in all (links' <inertial>s folded in), gravity [{} {} {}] m/s² in the base frame",
                mass.bodies.len(),
                mass.bodies.iter().map(|b| b.mass_kg).sum::<f64>(),
                g.x,
                g.y,
                g.z
            );
        }
        None => println!("  no mass properties: no link below {link} has an <inertial>"),
    }
    print_model(&m);
    Ok(())
}

fn from_dh(
    path: &Path,
    convention: &str,
    tool: Option<&str>,
    name: Option<String>,
    out: &Path,
) -> Result<()> {
    let conv = dh::Convention::parse(convention).map_err(anyhow::Error::msg)?;
    let tool = tool_arg(tool)?;
    let text = read_text(path)?;
    let p = path.display().to_string();
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut m = dh::import(&text, &p, conv, tool, &stem, &relative_to_out(path, out))?;
    if let Some(n) = name {
        m.name = n;
    }
    write_model(&m, out)?;
    println!(
        "{p}: {} joints, {} DH -> {}",
        m.n_joints(),
        conv.name(),
        out.display()
    );
    print_model(&m);
    Ok(())
}

/// A calibrated model: a model file, or the nominal with a calibrated_frames table's frames
/// and the compliances of a joint_compliance table (`compliance`, or compliance.parquet
/// beside the frames when it exists).
fn load_calibrated(path: &Path, nominal: Option<&Path>, compliance: Option<&Path>) -> Result<Model> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    if ext == "toml" {
        return Ok(Model::from_toml_file(path)?);
    }
    let Some(nominal) = nominal else {
        bail!(
            "{}: a calibrated_frames table needs the nominal model: add --model MODEL.toml",
            path.display()
        );
    };
    let m = Model::from_toml_file(nominal)?;
    let m = poecal::table::codec::decode_calibrated_frames(&m, &table::read_user_table(path)?, path)?;
    let beside = path.with_file_name("compliance.parquet");
    let compliance = match compliance {
        Some(c) => Some(c.to_path_buf()),
        None => beside.exists().then_some(beside),
    };
    let Some(c) = compliance else {
        return Ok(m);
    };
    use poecal::table::codec::{Table, columns::JointCompliance, compliance::with_joint_compliance};
    let n = m.n_joints();
    let t = JointCompliance::decode(&table::read_user_table(&c)?, n, &c)?;
    Ok(with_joint_compliance(m, &t, &c)?)
}

/// The side file of a URDF for what URDF cannot hold: the joints' compliances (TOML, next to
/// `out` as OUT_STEM_compliance.toml); None for a rigid model.
fn write_compliance_side_file(model: &Model, out: &Path) -> Result<Option<PathBuf>> {
    let Some(c) = &model.compliance else {
        return Ok(None);
    };
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let side = out.with_file_name(format!("{stem}_compliance.toml"));
    let mut s = format!(
        "# Joint compliances of {} (poecal): a URDF cannot hold them. The joints deflect under the\n\
         # torques they hold, q_link = q - c * tau, tau the gravity torques of the URDF's inertias\n\
         # (or measured joint torques). Units: rad/(N*m) for a revolute joint, m/N for a prismatic one.\n\
         urdf = \"{}\"\n",
        model.name,
        out.file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    );
    for (j, c) in model.joints.iter().zip(c) {
        s.push_str(&format!(
            "\n[[joint]]\nname = \"{}\"\ncompliance = {c:e}   # {}\n",
            j.name,
            poecal::model::compliance::unit(j.kind)
        ));
    }
    poecal::catalog::atomic::write_text(&side, &s)?;
    Ok(Some(side))
}

fn to_urdf(
    cal: &Path,
    nominal: Option<&Path>,
    template: Option<&Path>,
    keep_tip: bool,
    changes: Option<PathBuf>,
    compliance: Option<&Path>,
    out: &Path,
) -> Result<()> {
    let model = load_calibrated(cal, nominal, compliance)?;
    if let Some(side) = write_compliance_side_file(&model, out)? {
        println!(
            "{}: joint compliances (a URDF cannot hold them) -> {}",
            cal.display(),
            side.display()
        );
    }
    let Some(template) = template else {
        if changes.is_some() || keep_tip {
            bail!("--changes and --keep-tip need --template ORIGINAL.urdf (the changes are relative to it)");
        }
        poecal::catalog::atomic::write_text(out, &export::fresh_urdf(&model, &cal.display().to_string()))?;
        println!(
            "{}: {} joints as a kinematic URDF (joint origins = local frames, axes along z) -> {}",
            cal.display(),
            model.n_joints(),
            out.display()
        );
        return Ok(());
    };
    let text = read_text(template)?;
    let p = export::patch_template(&text, &template.display().to_string(), &model, keep_tip)?;
    poecal::catalog::atomic::write_text(out, &p.text)?;
    for n in &p.notes {
        tracing::warn!("{n}");
    }
    let changes = changes.unwrap_or_else(|| {
        let stem = out
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        out.with_file_name(format!("{stem}_changes.parquet"))
    });
    let mut df = changes_frame(&p.changes)?;
    table::write_table(&mut df, &changes, schema::get("urdf_changes")?, model.n_joints())?;
    println!(
        "{}: {} joint origins of {} rewritten -> {} (changes: {})",
        cal.display(),
        p.changes.iter().filter(|c| c.written).count(),
        template.display(),
        out.display(),
        changes.display()
    );
    println!(
        "  {:<6} {:<28} {:>9} {:>9} {:>9} {:>9} {:>10}",
        "frame", "URDF joint", "dx (mm)", "dy (mm)", "dz (mm)", "|dp| (mm)", "|dR| (deg)"
    );
    for c in &p.changes {
        let n = (c.dp_m[0].powi(2) + c.dp_m[1].powi(2) + c.dp_m[2].powi(2)).sqrt();
        let r = (c.dr_rad[0].powi(2) + c.dr_rad[1].powi(2) + c.dr_rad[2].powi(2)).sqrt();
        println!(
            "  {:<6} {:<28} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>10.5}{}",
            c.frame_name,
            c.urdf_joint,
            c.dp_m[0] * 1e3,
            c.dp_m[1] * 1e3,
            c.dp_m[2] * 1e3,
            n * 1e3,
            r.to_degrees(),
            if c.written { "" } else { "  (kept: --keep-tip)" }
        );
    }
    Ok(())
}

/// The `urdf_changes` table (schemas/urdf_changes.toml), through its table type.
fn changes_frame(ch: &[export::JointChange]) -> Result<polars::prelude::DataFrame> {
    use poecal::table::codec::{Table, columns::UrdfChanges};
    let s = |f: fn(&export::JointChange) -> String| ch.iter().map(f).collect::<Vec<_>>();
    let v = |f: &dyn Fn(&export::JointChange) -> f64| ch.iter().map(f).collect::<Vec<f64>>();
    let norm = |a: &[f64; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    Ok(UrdfChanges {
        frame: ch.iter().map(|c| c.frame as i64).collect(),
        frame_name: s(|c| c.frame_name.clone()),
        urdf_joint: s(|c| c.urdf_joint.clone()),
        parent_link: s(|c| c.parent_link.clone()),
        child_link: s(|c| c.child_link.clone()),
        written: ch.iter().map(|c| c.written).collect(),
        dx_mm: v(&|c| c.dp_m[0] * 1e3),
        dy_mm: v(&|c| c.dp_m[1] * 1e3),
        dz_mm: v(&|c| c.dp_m[2] * 1e3),
        dpos_mm: v(&|c| norm(&c.dp_m) * 1e3),
        drx_deg: v(&|c| c.dr_rad[0].to_degrees()),
        dry_deg: v(&|c| c.dr_rad[1].to_degrees()),
        drz_deg: v(&|c| c.dr_rad[2].to_degrees()),
        drot_deg: v(&|c| norm(&c.dr_rad).to_degrees()),
    }
    .encode()?)
}
