//! Pipeline files: the TOML format, parsing (with line numbers for errors) and `--set`
//! overrides. Expansion and checks are in [`super::expand`].

use crate::stages::params::ParamError;
use crate::text::did_you_mean;
use serde::Deserialize;
use std::collections::BTreeMap;

/// Errors of a pipeline file, each naming the file (and the line where there is one).
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    #[error("{path}: {source}")]
    Read {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Parse { path: String, message: String },
    #[error("{origin}:{line}: stage '{stage}': {message}")]
    Stage {
        origin: String,
        line: usize,
        stage: String,
        message: String,
    },
    #[error("{origin}:{line}: stage '{stage}': {source}")]
    Param {
        origin: String,
        line: usize,
        stage: String,
        #[source]
        source: ParamError,
    },
    #[error("--set {arg}: {message}")]
    Override { arg: String, message: String },
    #[error("{origin}: {message}")]
    Graph { origin: String, message: String },
}

/// A parsed pipeline file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pipeline {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// The session's session.toml, relative to the pipeline file.
    pub session: String,
    pub stage: Vec<toml::Spanned<StageDef>>,
    #[serde(skip)]
    pub source: String,
}

/// One table name, or several (for a port that takes many).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum OneOrMany {
    One(String),
    Many(Vec<String>),
}

impl OneOrMany {
    pub fn names(&self) -> Vec<String> {
        match self {
            OneOrMany::One(s) => vec![s.clone()],
            OneOrMany::Many(v) => v.clone(),
        }
    }
}

/// The tables of a stage's ports: a list in the kind's port order (`uses = ["pool",
/// "selection"]`), or a table by role (`uses = { pool = "pool", selection = "sel_O1" }`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Tables {
    List(Vec<String>),
    Roles(BTreeMap<String, OneOrMany>),
}

impl Default for Tables {
    fn default() -> Self {
        Tables::List(Vec::new())
    }
}

impl Tables {
    pub fn is_empty(&self) -> bool {
        match self {
            Tables::List(v) => v.is_empty(),
            Tables::Roles(m) => m.is_empty(),
        }
    }
}

/// One `[[stage]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageDef {
    pub name: String,
    pub kind: String,
    #[serde(default)]
    pub params: toml::Table,
    #[serde(default)]
    pub uses: Tables,
    #[serde(default)]
    pub writes: Tables,
    /// Lists to expand over: one instance per combination. Keys fill `{key}` in table names
    /// and set the parameter of the same name when the kind has one.
    #[serde(default)]
    pub matrix: BTreeMap<String, Vec<toml::Value>>,
}

/// The line of byte `offset` in `source` (1-based).
pub fn line_of(source: &str, offset: usize) -> usize {
    source[..offset.min(source.len())].matches('\n').count() + 1
}

/// Parses a pipeline file.
pub fn parse(text: &str, origin: &str) -> Result<Pipeline, SpecError> {
    let mut p: Pipeline = toml::from_str(text).map_err(|e| SpecError::Parse {
        path: origin.to_string(),
        message: e.to_string(),
    })?;
    // The name is the default output folder (out/<name>): one plain folder name.
    if p.name.is_empty() || p.name.contains(['/', '\\']) || p.name.starts_with('.') {
        return Err(SpecError::Parse {
            path: origin.to_string(),
            message: format!(
                "name = \"{}\": the name is the default output folder (out/<name>); use letters, digits, '-' and '_'",
                p.name
            ),
        });
    }
    p.source = text.to_string();
    Ok(p)
}

/// Applies `stage.param=value` overrides (value parsed as TOML, else taken as a string).
pub fn apply_overrides(p: &mut Pipeline, set: &[String]) -> Result<(), SpecError> {
    for s in set {
        let bad = |message: String| SpecError::Override {
            arg: s.clone(),
            message,
        };
        let (lhs, value) = s
            .split_once('=')
            .ok_or_else(|| bad("expected stage.param=value".into()))?;
        let (stage, param) = lhs
            .split_once('.')
            .ok_or_else(|| bad("expected stage.param=value".into()))?;
        let v: toml::Value = format!("v = {value}")
            .parse::<toml::Table>()
            .ok()
            .and_then(|t| t.get("v").cloned())
            .unwrap_or_else(|| toml::Value::String(value.to_string()));
        let names: Vec<String> = p.stage.iter().map(|d| d.get_ref().name.clone()).collect();
        let def = p
            .stage
            .iter_mut()
            .find(|d| d.get_ref().name == stage)
            .ok_or_else(|| {
                let hint = did_you_mean(stage, names.iter().map(|s| s.as_str()))
                    .map(|s| format!(" (did you mean '{s}'?)"))
                    .unwrap_or_default();
                bad(format!("no stage named '{stage}'{hint}"))
            })?;
        def.get_mut().params.insert(param.to_string(), v);
    }
    Ok(())
}
