//! Table schemas, loaded from the TOML files in `schemas/` (compiled in), so that the
//! documentation (`poecal schema TABLE`), input validation and the Parquet key-value
//! metadata all come from the same file.

use serde::Deserialize;
use std::sync::OnceLock;

/// Errors of schema lookup.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum SchemaError {
    #[error("unknown table '{0}': known tables are {1}")]
    UnknownTable(String, String),
    #[error("schemas/{file}: {message}")]
    Invalid { file: String, message: String },
}

/// Column data type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColumnType {
    I64,
    F64,
    Str,
    Bool,
}

/// One column (or a family of columns `q_{i}` repeated per joint).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColumnSpec {
    pub name: String,
    #[serde(rename = "type")]
    pub dtype: ColumnType,
    #[serde(default)]
    pub unit: String,
    pub nullable: bool,
    pub description: String,
    /// `"joint"`: the column repeats for i = 1..n joints, `{i}` in the name.
    #[serde(default)]
    pub repeat: Option<String>,
    /// For a string column: the only values it may hold (an enumeration), if any.
    #[serde(default)]
    pub values: Vec<String>,
    /// The column (for a repeated one, the whole family) may be absent; when present, a
    /// repeated family has every member (e.g. the measured joint torques `tau_{i}`).
    #[serde(default)]
    pub optional: bool,
}

/// A table schema.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Schema {
    pub table: String,
    pub version: u32,
    pub description: String,
    pub column: Vec<ColumnSpec>,
}

/// A concrete column after expanding repeats.
#[derive(Clone, Debug, PartialEq)]
pub struct Column<'a> {
    pub name: String,
    pub spec: &'a ColumnSpec,
}

impl Schema {
    /// Columns for a model with `n_joints` joints, in order.
    pub fn columns(&self, n_joints: usize) -> Vec<Column<'_>> {
        let mut out = Vec::new();
        for c in &self.column {
            if c.repeat.is_some() {
                for i in 1..=n_joints {
                    out.push(Column {
                        name: c.name.replace("{i}", &i.to_string()),
                        spec: c,
                    });
                }
            } else {
                out.push(Column {
                    name: c.name.clone(),
                    spec: c,
                });
            }
        }
        out
    }

    /// Whether a table of this schema serves where `other` is needed: it has every required
    /// column of `other` with the same type (it may have more; an optional one may lack).
    pub fn provides(&self, other: &Schema) -> bool {
        other.column.iter().filter(|c| !c.optional).all(|c| {
            self.column
                .iter()
                .any(|d| d.name == c.name && d.dtype == c.dtype && d.repeat == c.repeat)
        })
    }

    /// Parquet key-value metadata: table, schema version, producing poecal version, and
    /// the unit of every column (`col=unit;…`) the table has (`present`: whether it has
    /// the named column; a required one is always listed).
    pub fn parquet_metadata(&self, n_joints: usize, present: &dyn Fn(&str) -> bool) -> Vec<(String, String)> {
        let units: Vec<String> = self
            .columns(n_joints)
            .iter()
            .filter(|c| !c.spec.optional || present(&c.name))
            .map(|c| {
                format!(
                    "{}={}",
                    c.name,
                    if c.spec.unit.is_empty() { "-" } else { &c.spec.unit }
                )
            })
            .collect();
        vec![
            ("poecal.table".into(), self.table.clone()),
            ("poecal.schema_version".into(), self.version.to_string()),
            ("poecal.version".into(), env!("CARGO_PKG_VERSION").into()),
            ("poecal.units".into(), units.join(";")),
            ("poecal.description".into(), self.description.clone()),
        ]
    }

    /// Readable form for `poecal schema TABLE`.
    pub fn describe(&self) -> String {
        let mut s = format!(
            "{} (schema version {})\n  {}\n\n",
            self.table, self.version, self.description
        );
        s.push_str(&format!(
            "  {:<20} {:<5} {:<16} {:<9} {}\n",
            "column", "type", "unit", "nullable", "description"
        ));
        for c in &self.column {
            let name = match (c.repeat.is_some(), c.optional) {
                (true, false) => format!("{} (i=1..n)", c.name),
                (true, true) => format!("{} (i=1..n, optional)", c.name),
                (false, true) => format!("{} (optional)", c.name),
                (false, false) => c.name.clone(),
            };
            let values = if c.values.is_empty() {
                String::new()
            } else {
                format!(" (one of {})", c.values.join(", "))
            };
            s.push_str(&format!(
                "  {:<20} {:<5} {:<16} {:<9} {}{values}\n",
                name,
                format!("{:?}", c.dtype).to_lowercase(),
                if c.unit.is_empty() { "-" } else { &c.unit },
                if c.nullable { "yes" } else { "no" },
                c.description
            ));
        }
        s
    }
}

const SOURCES: &[(&str, &str)] = &[
    (
        "calibrated_frames",
        include_str!("../schemas/calibrated_frames.toml"),
    ),
    (
        "calibration_iterations",
        include_str!("../schemas/calibration_iterations.toml"),
    ),
    (
        "cross_validation",
        include_str!("../schemas/cross_validation.toml"),
    ),
    ("fk_poses", include_str!("../schemas/fk_poses.toml")),
    ("frames", include_str!("../schemas/frames.toml")),
    ("gross_errors", include_str!("../schemas/gross_errors.toml")),
    (
        "joint_compliance",
        include_str!("../schemas/joint_compliance.toml"),
    ),
    ("joint_poses", include_str!("../schemas/joint_poses.toml")),
    ("joints", include_str!("../schemas/joints.toml")),
    ("marker_offsets", include_str!("../schemas/marker_offsets.toml")),
    ("measured_points", include_str!("../schemas/measured_points.toml")),
    ("measured_poses", include_str!("../schemas/measured_poses.toml")),
    ("paper_table1", include_str!("../schemas/paper_table1.toml")),
    (
        "parameter_covariance",
        include_str!("../schemas/parameter_covariance.toml"),
    ),
    ("parameters", include_str!("../schemas/parameters.toml")),
    ("plan", include_str!("../schemas/plan.toml")),
    ("plan_candidates", include_str!("../schemas/plan_candidates.toml")),
    ("plan_grid", include_str!("../schemas/plan_grid.toml")),
    ("plan_parameters", include_str!("../schemas/plan_parameters.toml")),
    ("points", include_str!("../schemas/points.toml")),
    ("pose_weights", include_str!("../schemas/pose_weights.toml")),
    ("poses", include_str!("../schemas/poses.toml")),
    ("quarantine", include_str!("../schemas/quarantine.toml")),
    ("raw_joint_log", include_str!("../schemas/raw_joint_log.toml")),
    (
        "raw_tracker_markers",
        include_str!("../schemas/raw_tracker_markers.toml"),
    ),
    (
        "raw_tracker_smr1",
        include_str!("../schemas/raw_tracker_smr1.toml"),
    ),
    (
        "raw_tracker_smr3",
        include_str!("../schemas/raw_tracker_smr3.toml"),
    ),
    (
        "raw_tracker_tmac",
        include_str!("../schemas/raw_tracker_tmac.toml"),
    ),
    ("registration", include_str!("../schemas/registration.toml")),
    ("run_summary", include_str!("../schemas/run_summary.toml")),
    ("selection", include_str!("../schemas/selection.toml")),
    (
        "selection_history",
        include_str!("../schemas/selection_history.toml"),
    ),
    ("sessions", include_str!("../schemas/sessions.toml")),
    (
        "sessions_history",
        include_str!("../schemas/sessions_history.toml"),
    ),
    ("socket_configs", include_str!("../schemas/socket_configs.toml")),
    (
        "socket_cross_validation",
        include_str!("../schemas/socket_cross_validation.toml"),
    ),
    (
        "socket_distances",
        include_str!("../schemas/socket_distances.toml"),
    ),
    ("socket_mounts", include_str!("../schemas/socket_mounts.toml")),
    (
        "socket_parameters",
        include_str!("../schemas/socket_parameters.toml"),
    ),
    (
        "socket_verification",
        include_str!("../schemas/socket_verification.toml"),
    ),
    ("tracker", include_str!("../schemas/tracker.toml")),
    ("tracker_points", include_str!("../schemas/tracker_points.toml")),
    ("urdf_changes", include_str!("../schemas/urdf_changes.toml")),
    ("verification", include_str!("../schemas/verification.toml")),
    (
        "verification_summary",
        include_str!("../schemas/verification_summary.toml"),
    ),
];

fn all_parsed() -> &'static Result<Vec<Schema>, SchemaError> {
    static CELL: OnceLock<Result<Vec<Schema>, SchemaError>> = OnceLock::new();
    CELL.get_or_init(|| {
        SOURCES
            .iter()
            .map(|(name, text)| {
                let s: Schema = toml::from_str(text).map_err(|e| SchemaError::Invalid {
                    file: format!("{name}.toml"),
                    message: e.to_string(),
                })?;
                if s.table != *name {
                    return Err(SchemaError::Invalid {
                        file: format!("{name}.toml"),
                        message: format!("declares table '{}'", s.table),
                    });
                }
                Ok(s)
            })
            .collect()
    })
}

/// Names of all known tables, sorted.
pub fn table_names() -> Vec<&'static str> {
    SOURCES.iter().map(|(n, _)| *n).collect()
}

/// The schema of `table`.
pub fn get(table: &str) -> Result<&'static Schema, SchemaError> {
    let all = all_parsed().as_ref().map_err(|e| e.clone())?;
    all.iter()
        .find(|s| s.table == table)
        .ok_or_else(|| SchemaError::UnknownTable(table.to_string(), table_names().join(", ")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_schema_parses_and_expands() {
        for name in table_names() {
            let s = get(name).unwrap();
            assert!(!s.column.is_empty());
            let cols = s.columns(7);
            let mut names: Vec<&str> = cols.iter().map(|c| c.name.as_str()).collect();
            names.sort();
            let n = names.len();
            names.dedup();
            assert_eq!(n, names.len(), "{name}: duplicate columns");
            assert!(s.describe().contains(&s.table));
        }
        let fk = get("fk_poses").unwrap();
        assert!(fk.columns(7).iter().any(|c| c.name == "q_7"));
        let md = fk.parquet_metadata(7, &|_| true);
        assert!(md.iter().any(|(k, v)| k == "poecal.units" && v.contains("x_m=m")));
        assert!(matches!(get("nope"), Err(SchemaError::UnknownTable(..))));
    }
}
