//! DH tables (datasheets) as local POE models.
//!
//! A table is TOML (`[[joint]]` entries) or CSV (one row per joint), with the columns
//! `name`, `kind` (revolute | continuous | prismatic; default revolute), `a`, `alpha`, `d`,
//! `theta` (the offset) and `lower`, `upper`, each with its unit in the name: lengths `_m` or
//! `_mm`, angles `_deg` or `_rad` (e.g. `a_mm`, `alpha_deg`, `lower_deg`, `lower_mm` for a
//! prismatic joint). Converted to SI on reading.
//!
//! - Standard DH: T_{i-1,i} = Rz(θ_i + q_i) Tz(d_i) Tx(a_i) Rx(α_i) (prismatic: d_i + q_i).
//!   Since Rz and Tz commute, the local POE frames are T_{0,1}(0) = I and
//!   T_{i,i+1}(0) = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i), the tool after the last.
//! - Modified (Craig) DH, row i = (a_{i-1}, α_{i-1}, d_i, θ_i):
//!   T_{i-1,i} = Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ_i + q_i) Tz(d_i), so
//!   T_{i-1,i}(0) = Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ_i) Tz(d_i) and T_{n,n+1}(0) = T_tool.
//!
//! Optional columns `mass_kg` and `com_x`, `com_y`, `com_z` (`_m` or `_mm`; default 0) give
//! link i's mass and centre of mass in DH link frame i (every row or none; no inertia: a
//! datasheet seldom has one, and static gravity torques do not need it). In the model they
//! are body i of [`crate::model::inertia`], whose frame is DH frame i turned by Rz(q_i) before
//! Tz(d_i) Tx(a_i) Rx(α_i) (standard: c = T_{i,i+1}(0) c_DH) or DH frame i itself (modified).

use super::RobotError;
use crate::lie::Se3;
use crate::model::source::{ModelSource, SourceKind};
use crate::model::{Joint, JointKind, Model, dh_standard};
use nalgebra::{Matrix3, Vector3};
use std::collections::BTreeMap;

/// DH convention.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Convention {
    Standard,
    Modified,
}

impl Convention {
    pub fn parse(s: &str) -> Result<Convention, String> {
        match s {
            "standard" => Ok(Convention::Standard),
            "modified" | "craig" => Ok(Convention::Modified),
            _ => Err(format!("--convention {s}: use standard or modified")),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Convention::Standard => "standard",
            Convention::Modified => "modified",
        }
    }
}

/// One DH row in SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct DhRow {
    pub name: String,
    /// Revolute (continuous: limits ±inf) or prismatic.
    pub kind: JointKind,
    pub a_m: f64,
    pub alpha_rad: f64,
    pub d_m: f64,
    pub theta_rad: f64,
    pub lower: f64,
    pub upper: f64,
}

/// Rx(α) Tx(a) Rz(θ) Tz(d), the modified-DH link transform at q = 0.
pub fn dh_modified(a_m: f64, alpha_rad: f64, d_m: f64, theta_rad: f64) -> Se3 {
    let (sa, ca) = alpha_rad.sin_cos();
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, ca, -sa, 0.0, sa, ca);
    let (st, ct) = theta_rad.sin_cos();
    let rz = Matrix3::new(ct, -st, 0.0, st, ct, 0.0, 0.0, 0.0, 1.0);
    Se3::new(rx, Vector3::zeros())
        * Se3::from_translation(Vector3::new(a_m, 0.0, 0.0))
        * Se3::new(rz, Vector3::zeros())
        * Se3::from_translation(Vector3::new(0.0, 0.0, d_m))
}

/// The local POE frames of a DH chain (formulas in the module doc).
pub fn dh_frames(rows: &[DhRow], convention: Convention, tool: &Se3) -> Vec<Se3> {
    let mut frames = Vec::with_capacity(rows.len() + 1);
    match convention {
        Convention::Standard => {
            frames.push(Se3::identity());
            for r in rows {
                frames.push(dh_standard(r.d_m, r.theta_rad, r.a_m, r.alpha_rad));
            }
            let last = frames.len() - 1;
            frames[last] = frames[last] * *tool;
        }
        Convention::Modified => {
            for r in rows {
                frames.push(dh_modified(r.a_m, r.alpha_rad, r.d_m, r.theta_rad));
            }
            frames.push(*tool);
        }
    }
    frames
}

/// A cell of a table row.
#[derive(Clone, Debug, PartialEq)]
enum Cell {
    Num(f64),
    Text(String),
}

struct Row {
    /// 1-based data row.
    row: usize,
    /// 1-based line of a CSV row (TOML tables have none).
    line: Option<usize>,
    cells: BTreeMap<String, Cell>,
}

const KNOWN: &[&str] = &[
    "name",
    "kind",
    "a_m",
    "a_mm",
    "alpha_deg",
    "alpha_rad",
    "d_m",
    "d_mm",
    "theta_deg",
    "theta_rad",
    "lower_deg",
    "lower_rad",
    "lower_m",
    "lower_mm",
    "upper_deg",
    "upper_rad",
    "upper_m",
    "upper_mm",
    "mass_kg",
    "com_x_m",
    "com_x_mm",
    "com_y_m",
    "com_y_mm",
    "com_z_m",
    "com_z_mm",
];

fn table_err(path: &str, row: usize, column: &str, message: String) -> RobotError {
    RobotError::Table {
        path: path.into(),
        row,
        column: column.into(),
        message,
    }
}

fn csv_rows(text: &str, path: &str) -> Result<Vec<Row>, RobotError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((_, header)) = lines.next() else {
        return Err(RobotError::Other {
            path: path.into(),
            message: "empty table".into(),
        });
    };
    let cols: Vec<String> = header
        .split(',')
        .map(|c| c.trim().trim_matches('"').to_string())
        .collect();
    let mut rows = Vec::new();
    for (k, (line_no, line)) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').map(|c| c.trim().trim_matches('"')).collect();
        if cells.len() != cols.len() {
            return Err(table_err(
                path,
                k + 1,
                "",
                format!(
                    "line {} has {} fields, the header has {}",
                    line_no + 1,
                    cells.len(),
                    cols.len()
                ),
            ));
        }
        let mut map = BTreeMap::new();
        for (c, v) in cols.iter().zip(cells) {
            if v.is_empty() {
                continue;
            }
            let cell = match v.parse::<f64>() {
                Ok(x) => Cell::Num(x),
                Err(_) => Cell::Text(v.to_string()),
            };
            map.insert(c.clone(), cell);
        }
        rows.push(Row {
            row: k + 1,
            line: Some(line_no + 1),
            cells: map,
        });
    }
    Ok(rows)
}

/// TOML table: optional `name`, `description`, `convention`; `[[joint]]` rows.
fn toml_rows(text: &str, path: &str) -> Result<(BTreeMap<String, String>, Vec<Row>), RobotError> {
    let t: toml::Table = text.parse().map_err(|e: toml::de::Error| RobotError::Other {
        path: path.into(),
        message: format!("invalid TOML: {e}"),
    })?;
    let mut meta = BTreeMap::new();
    let mut rows = Vec::new();
    for (k, v) in t {
        match (k.as_str(), v) {
            ("name" | "description" | "convention", toml::Value::String(s)) => {
                meta.insert(k.clone(), s);
            }
            ("joint", toml::Value::Array(a)) => {
                for (i, e) in a.into_iter().enumerate() {
                    let toml::Value::Table(e) = e else {
                        return Err(table_err(
                            path,
                            i + 1,
                            "",
                            "a [[joint]] entry must be a table".into(),
                        ));
                    };
                    let mut cells = BTreeMap::new();
                    for (c, v) in e {
                        let cell = match v {
                            toml::Value::Integer(x) => Cell::Num(x as f64),
                            toml::Value::Float(x) => Cell::Num(x),
                            toml::Value::String(s) => Cell::Text(s),
                            other => {
                                return Err(table_err(
                                    path,
                                    i + 1,
                                    &c,
                                    format!("expected a number or a string, found {}", other.type_str()),
                                ));
                            }
                        };
                        cells.insert(c, cell);
                    }
                    rows.push(Row {
                        row: i + 1,
                        line: None,
                        cells,
                    });
                }
            }
            (other, _) => {
                return Err(RobotError::Other {
                    path: path.into(),
                    message: format!(
                        "unknown or mistyped key '{other}' (a DH table has name, description, convention = strings and [[joint]] entries)"
                    ),
                });
            }
        }
    }
    Ok((meta, rows))
}

impl Row {
    /// " (line N)" for a CSV row, else nothing.
    fn at_line(&self) -> String {
        self.line.map(|l| format!(" (line {l})")).unwrap_or_default()
    }

    fn num(&self, path: &str, key: &str) -> Result<Option<f64>, RobotError> {
        match self.cells.get(key) {
            None => Ok(None),
            Some(Cell::Num(x)) if x.is_finite() => Ok(Some(*x)),
            Some(Cell::Num(_)) => Err(table_err(path, self.row, key, "not a finite number".into())),
            Some(Cell::Text(s)) => Err(table_err(path, self.row, key, format!("'{s}' is not a number"))),
        }
    }

    /// A quantity given in one of two units: `base_u1` (× f1) or `base_u2` (× f2).
    fn quantity(
        &self,
        path: &str,
        base: &str,
        units: [(&str, f64); 2],
        required: bool,
    ) -> Result<Option<f64>, RobotError> {
        let k1 = format!("{base}_{}", units[0].0);
        let k2 = format!("{base}_{}", units[1].0);
        match (self.num(path, &k1)?, self.num(path, &k2)?) {
            (Some(_), Some(_)) => Err(table_err(
                path,
                self.row,
                &k1,
                format!("give {k1} or {k2}, not both"),
            )),
            (Some(x), None) => Ok(Some(x * units[0].1)),
            (None, Some(x)) => Ok(Some(x * units[1].1)),
            (None, None) if required => Err(table_err(
                path,
                self.row,
                &k1,
                format!("missing (give {k1} or {k2})"),
            )),
            (None, None) => Ok(None),
        }
    }
}

const LEN: [(&str, f64); 2] = [("m", 1.0), ("mm", 1e-3)];
const ANG: [(&str, f64); 2] = [("deg", std::f64::consts::PI / 180.0), ("rad", 1.0)];

fn dh_row(r: &Row, path: &str) -> Result<DhRow, RobotError> {
    for k in r.cells.keys() {
        if !KNOWN.contains(&k.as_str()) {
            let hint = crate::text::did_you_mean(k, KNOWN.iter().copied())
                .map(|h| format!(" (did you mean '{h}'?)"))
                .unwrap_or_default();
            let unit = if ["a", "d", "alpha", "theta", "lower", "upper"].contains(&k.as_str()) {
                " — put the unit in the name: a_m / a_mm, alpha_deg / alpha_rad, lower_deg / lower_mm, …"
            } else {
                ""
            };
            return Err(table_err(path, r.row, k, format!("unknown column{hint}{unit}")));
        }
    }
    let name = match r.cells.get("name") {
        Some(Cell::Text(s)) => s.clone(),
        Some(Cell::Num(x)) => format!("{x}"),
        None => format!("j{}", r.row),
    };
    let kind_text = match r.cells.get("kind") {
        Some(Cell::Text(s)) => s.as_str(),
        None => "revolute",
        Some(Cell::Num(_)) => "?",
    };
    let (kind, continuous) = match kind_text {
        "revolute" => (JointKind::Revolute, false),
        "continuous" => (JointKind::Revolute, true),
        "prismatic" => (JointKind::Prismatic, false),
        other => {
            return Err(table_err(
                path,
                r.row,
                "kind",
                format!("'{other}': use revolute, continuous or prismatic"),
            ));
        }
    };
    let req = |b: &str, u| r.quantity(path, b, u, true).map(|x| x.unwrap_or(0.0));
    let (a_m, alpha_rad, d_m) = (req("a", LEN)?, req("alpha", ANG)?, req("d", LEN)?);
    let theta_rad = r.quantity(path, "theta", ANG, false)?.unwrap_or(0.0);
    let unit = if kind == JointKind::Prismatic { LEN } else { ANG };
    let (wrong, right) = if kind == JointKind::Prismatic {
        ("lower_deg / lower_rad", "lower_m or lower_mm")
    } else {
        ("lower_m / lower_mm", "lower_deg or lower_rad")
    };
    let other = if kind == JointKind::Prismatic { ANG } else { LEN };
    for b in ["lower", "upper"] {
        if r.quantity(path, b, other, false)?.is_some() {
            return Err(table_err(
                path,
                r.row,
                b,
                format!("a {kind_text} joint takes {right}, not {wrong}"),
            ));
        }
    }
    let (lower, upper) = if continuous {
        for b in ["lower", "upper"] {
            if r.quantity(path, b, unit, false)?.is_some() {
                return Err(table_err(
                    path,
                    r.row,
                    b,
                    "a continuous joint has no limits".into(),
                ));
            }
        }
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        let lo = r.quantity(path, "lower", unit, true)?.unwrap_or(0.0);
        let hi = r.quantity(path, "upper", unit, true)?.unwrap_or(0.0);
        if !(lo < hi) {
            return Err(table_err(
                path,
                r.row,
                "upper",
                "the upper limit must be above the lower".into(),
            ));
        }
        (lo, hi)
    };
    Ok(DhRow {
        name,
        kind,
        a_m,
        alpha_rad,
        d_m,
        theta_rad,
        lower,
        upper,
    })
}

/// Refuses a joint name given to two rows (`table[k]` read as `rows[k]`).
fn check_unique_names(table: &[Row], rows: &[DhRow], path: &str) -> Result<(), RobotError> {
    let mut seen: BTreeMap<&str, &Row> = BTreeMap::new();
    for (t, r) in table.iter().zip(rows) {
        if let Some(first) = seen.insert(&r.name, t) {
            return Err(table_err(
                path,
                t.row,
                "name",
                format!(
                    "joint '{}'{} has the name of row {}{}: joint names must be unique; rename one of them",
                    r.name,
                    t.at_line(),
                    first.row,
                    first.at_line()
                ),
            ));
        }
    }
    Ok(())
}

/// Reads a DH table (TOML when `path` ends in .toml, else CSV) and builds the model.
/// `default_name` names the model when the table does not; `tool` is x y z roll pitch yaw
/// (m, rad) after the last frame; `source_path` is recorded in the model.
pub fn import(
    text: &str,
    path: &str,
    convention: Convention,
    tool: Option<[f64; 6]>,
    default_name: &str,
    source_path: &str,
) -> Result<Model, RobotError> {
    let (meta, table) = if path.ends_with(".toml") {
        toml_rows(text, path)?
    } else {
        (BTreeMap::new(), csv_rows(text, path)?)
    };
    if let Some(c) = meta.get("convention")
        && c != convention.name()
    {
        return Err(RobotError::Other {
            path: path.into(),
            message: format!(
                "the table says convention = \"{c}\" but --convention {} was given",
                convention.name()
            ),
        });
    }
    let rows = table
        .iter()
        .map(|r| dh_row(r, path))
        .collect::<Result<Vec<_>, _>>()?;
    check_unique_names(&table, &rows, path)?;
    let masses = table
        .iter()
        .map(|r| link_mass(r, path))
        .collect::<Result<Vec<_>, _>>()?;
    if rows.is_empty() {
        return Err(RobotError::Other {
            path: path.into(),
            message: "the table has no joints".into(),
        });
    }
    let t_tool = tool.map(super::chain::xyz_rpy).unwrap_or_else(Se3::identity);
    let name = meta
        .get("name")
        .cloned()
        .unwrap_or_else(|| default_name.to_string());
    let description = meta.get("description").cloned().unwrap_or_else(|| {
        format!(
            "from the {} DH table {source_path} ({} joints)",
            convention.name(),
            rows.len()
        )
    });
    let mut model = model_of(name, description, &rows, convention, &t_tool);
    model.mass = mass_properties(&table, &masses, &rows, convention, path)?;
    Ok(Model {
        source: Some(ModelSource {
            kind: SourceKind::Dh,
            path: source_path.into(),
            sha256: super::sha256_hex(text.as_bytes()),
            base_link: None,
            tip_link: None,
            convention: Some(convention.name().into()),
            tool_xyz_rpy: tool,
            frame: Vec::new(),
        }),
        ..model
    })
}

/// A row's `mass_kg` and centre of mass (DH link frame, m), if it gives a mass.
fn link_mass(r: &Row, path: &str) -> Result<Option<(f64, Vector3<f64>)>, RobotError> {
    let com = [
        r.quantity(path, "com_x", LEN, false)?,
        r.quantity(path, "com_y", LEN, false)?,
        r.quantity(path, "com_z", LEN, false)?,
    ];
    let Some(m) = r.num(path, "mass_kg")? else {
        if com.iter().any(Option::is_some) {
            return Err(table_err(
                path,
                r.row,
                "mass_kg",
                "a centre of mass without a mass: give mass_kg too".into(),
            ));
        }
        return Ok(None);
    };
    if !(m >= 0.0) {
        return Err(table_err(
            path,
            r.row,
            "mass_kg",
            format!("{m} kg: a mass is zero or positive"),
        ));
    }
    Ok(Some((
        m,
        Vector3::new(
            com[0].unwrap_or(0.0),
            com[1].unwrap_or(0.0),
            com[2].unwrap_or(0.0),
        ),
    )))
}

/// The model's bodies from the rows' masses (module docs): every row or none.
fn mass_properties(
    table: &[Row],
    masses: &[Option<(f64, Vector3<f64>)>],
    rows: &[DhRow],
    convention: Convention,
    path: &str,
) -> Result<Option<crate::model::inertia::MassProperties>, RobotError> {
    use crate::model::inertia::{Body, MassProperties};
    if masses.iter().all(Option::is_none) {
        return Ok(None);
    }
    let mut bodies = Vec::with_capacity(masses.len());
    for ((r, m), dh) in table.iter().zip(masses).zip(rows) {
        let Some((mass_kg, c)) = m else {
            return Err(table_err(
                path,
                r.row,
                "mass_kg",
                "missing, but other rows have one: give every link's mass (0 for none) or none".into(),
            ));
        };
        let com_m = match convention {
            Convention::Standard => {
                dh_standard(dh.d_m, dh.theta_rad, dh.a_m, dh.alpha_rad).transform_point(c)
            }
            Convention::Modified => *c,
        };
        bodies.push(Body {
            mass_kg: *mass_kg,
            com_m,
            inertia_kgm2: Matrix3::zeros(),
        });
    }
    Ok(Some(MassProperties::new(bodies)))
}

/// The local POE model of DH rows (no `[source]`): frames by [`dh_frames`], the rows'
/// joints, default frame names and capsules.
pub fn model_of(
    name: String,
    description: String,
    rows: &[DhRow],
    convention: Convention,
    tool: &Se3,
) -> Model {
    let frames = dh_frames(rows, convention, tool);
    Model {
        name,
        description,
        joints: rows
            .iter()
            .map(|r| Joint {
                name: r.name.clone(),
                kind: r.kind,
                lower: r.lower,
                upper: r.upper,
            })
            .collect(),
        frame_names: super::frame_names(frames.len()),
        capsule_radius_m: vec![None; frames.len()],
        mass: None,
        compliance: None,
        frames,
        source: None,
    }
}

#[cfg(test)]
mod tests;
