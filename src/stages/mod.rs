//! Pipeline stage kinds: one module each, one interface. A stage is a function from its
//! input tables and parameters to its output tables; only the runner ([`crate::pipeline`])
//! reads and writes files.

pub mod calibrate;
pub mod fk_nominal;
pub mod gross_error;
pub mod ingest;
pub mod poses;
pub mod register;
pub mod select;
pub mod split;
pub mod summarize;
pub mod verify;

use crate::model::Model;
use polars::prelude::DataFrame;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Tables by name.
pub type Tables = BTreeMap<String, DataFrame>;

/// Errors of a stage run (each names the stage instance in the runner's message).
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    #[error("{0}")]
    Table(#[from] crate::table::TableError),
    #[error("{0}")]
    Ingest(#[from] crate::ingest::IngestError),
    #[error("{0}")]
    Poses(#[from] crate::ingest::poses::PosesError),
    #[error("{0}")]
    Calib(#[from] crate::identification::CalibError),
    #[error("{0}")]
    Select(#[from] crate::select::SelectError),
    #[error("{0}")]
    Observability(#[from] crate::observability::ObservabilityError),
    #[error("parameter '{name}': {message}")]
    Param { name: String, message: String },
    #[error("{0}")]
    Other(String),
}

/// What every stage can see besides its tables: the session folder and file, the nominal
/// model and the declared names of its input and output tables (in `uses` / `writes` order).
pub struct StageCtx<'a> {
    pub session_dir: PathBuf,
    pub session: &'a crate::ingest::SessionFile,
    pub model: &'a Model,
    pub uses: Vec<String>,
    pub writes: Vec<String>,
}

impl StageCtx<'_> {
    /// The input table declared at position `i` of `uses`.
    pub fn input<'t>(&self, tables: &'t Tables, i: usize) -> Result<&'t DataFrame, StageError> {
        let name = self.uses.get(i).ok_or_else(|| {
            StageError::Other(format!(
                "the stage needs at least {} input tables in `uses`",
                i + 1
            ))
        })?;
        tables
            .get(name)
            .ok_or_else(|| StageError::Other(format!("input table '{name}' was not loaded")))
    }

    /// Output map with the declared output names, from tables in declaration order.
    pub fn outputs(&self, tables: Vec<DataFrame>) -> Result<Tables, StageError> {
        if tables.len() != self.writes.len() {
            return Err(StageError::Other(format!(
                "the stage writes {} tables but `writes` declares {}",
                tables.len(),
                self.writes.len()
            )));
        }
        Ok(self.writes.iter().cloned().zip(tables).collect())
    }
}

/// Typed access to stage parameters (a TOML table), with defaults and clear errors.
pub struct Params<'a>(pub &'a toml::Table);

impl Params<'_> {
    pub fn f64(&self, name: &str, default: f64) -> Result<f64, StageError> {
        match self.0.get(name) {
            None => Ok(default),
            Some(toml::Value::Float(x)) => Ok(*x),
            Some(toml::Value::Integer(x)) => Ok(*x as f64),
            Some(v) => Err(StageError::Param {
                name: name.into(),
                message: format!("expected a number, found {v}"),
            }),
        }
    }
    pub fn usize(&self, name: &str, default: usize) -> Result<usize, StageError> {
        match self.0.get(name) {
            None => Ok(default),
            Some(toml::Value::Integer(x)) if *x >= 0 => Ok(*x as usize),
            Some(v) => Err(StageError::Param {
                name: name.into(),
                message: format!("expected a non-negative integer, found {v}"),
            }),
        }
    }
    pub fn u64(&self, name: &str, default: u64) -> Result<u64, StageError> {
        Ok(self.usize(name, default as usize)? as u64)
    }
    pub fn str(&self, name: &str, default: &str) -> Result<String, StageError> {
        match self.0.get(name) {
            None => Ok(default.to_string()),
            Some(toml::Value::String(s)) => Ok(s.clone()),
            Some(v) => Err(StageError::Param {
                name: name.into(),
                message: format!("expected a string, found {v}"),
            }),
        }
    }
    pub fn bool(&self, name: &str, default: bool) -> Result<bool, StageError> {
        match self.0.get(name) {
            None => Ok(default),
            Some(toml::Value::Boolean(b)) => Ok(*b),
            Some(v) => Err(StageError::Param {
                name: name.into(),
                message: format!("expected true or false, found {v}"),
            }),
        }
    }
}

/// A stage kind: its name, parameters (name, default, meaning) and tables.
pub struct Kind {
    pub name: &'static str,
    pub summary: &'static str,
    pub params: &'static [(&'static str, &'static str, &'static str)],
    pub uses: &'static [&'static str],
    pub writes: &'static [&'static str],
    pub run: fn(&StageCtx, &Tables, &Params) -> Result<Tables, StageError>,
}

/// All stage kinds, sorted by name.
pub fn kinds() -> Vec<Kind> {
    vec![
        calibrate::kind(),
        fk_nominal::kind(),
        gross_error::kind(),
        ingest::kind(),
        poses::kind(),
        register::kind(),
        select::kind(),
        split::kind(),
        summarize::kind(),
        verify::kind(),
    ]
}

/// Edit distance, for "did you mean" suggestions.
pub fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The closest of `options` to `word`, if reasonably close.
pub fn did_you_mean<'a>(word: &str, options: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    options
        .into_iter()
        .map(|o| (levenshtein(word, o), o))
        .filter(|(d, o)| *d <= 2.max(o.len() / 3))
        .min()
        .map(|(_, o)| o)
}

/// Measurements (base frame) of a `measured_poses` table.
pub(crate) fn measurements(
    ctx: &StageCtx,
    df: &DataFrame,
    name: &str,
) -> Result<Vec<crate::identification::Measurement>, StageError> {
    Ok(crate::table::measurements_from_df(
        df,
        ctx.model.n_joints(),
        std::path::Path::new(name),
    )?)
}
