//! Pipeline stage kinds: one module each, one interface ([`StageKind`]).
//!
//! A kind declares
//! - its typed parameters ([`params`], one struct per kind, declared with
//!   [`stage_params!`](crate::stage_params)),
//! - its named ports: the input and output tables by role, each with the schema it needs or
//!   writes ([`Port`]; an optional output is written when the parameters call for it, e.g.
//!   `measured_points` for a point measurement), and the files outside the pipeline it
//!   reads ([`External`]),
//! - a `run` from its inputs ([`StageCtx`]) and parameters to its outputs ([`Outputs`]).
//!
//! Kinds never touch files: the pipeline runner ([`crate::pipeline`]) and the single-stage
//! commands read the inputs and write the outputs, through the same kinds. To add a kind:
//! write its module (params, ports, run) and add it to [`KINDS`].

pub mod calibrate;
pub mod fk_nominal;
pub mod gross_error;
pub mod head;
pub mod hints;
pub mod ingest;
pub mod measured;
pub mod params;
pub mod plan_order;
pub mod plan_pool;
pub mod plan_uncertainty;
pub mod poses;
pub mod register;
pub mod select;
pub mod split;
pub mod summarize;
pub mod summary;
pub mod verify;

use crate::ingest::SessionFile;
use crate::model::Model;
use params::{ParamDoc, ParamError, StageParams};
use polars::prelude::DataFrame;
use std::collections::BTreeMap;
use std::path::Path;

/// Errors of a stage run (the runner adds the stage instance's name).
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    #[error(transparent)]
    Table(#[from] crate::table::TableError),
    #[error(transparent)]
    Ingest(#[from] crate::ingest::IngestError),
    #[error(transparent)]
    Poses(#[from] crate::ingest::poses::PosesError),
    #[error(transparent)]
    Calib(#[from] crate::identification::CalibError),
    #[error(transparent)]
    Select(#[from] crate::select::SelectError),
    #[error(transparent)]
    Observability(#[from] crate::observability::ObservabilityError),
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error(transparent)]
    Layout(#[from] crate::measurement::markers::LayoutError),
    #[error("input '{role}': {message}")]
    Input { role: String, message: String },
    #[error("stage kind '{kind}' needs a session (session.toml), and none was given")]
    NoSession { kind: &'static str },
    #[error("{table}: {message}")]
    Data { table: String, message: String },
    #[error(transparent)]
    Plan(#[from] crate::plan::PlanError),
    #[error(
        "{path}: port '{role}' needs a '{expected}' table, but the file records a '{actual}' table (its Parquet metadata, key poecal.table); bind a '{expected}' table (or one of a schema with its columns) to '{role}'"
    )]
    WrongSchema {
        path: String,
        role: String,
        expected: String,
        actual: String,
    },
    #[error(
        "{path}: the file records table schema '{schema}' (its Parquet metadata, key poecal.table), which this poecal does not know (`poecal schema` lists them); write the table with this poecal, or as CSV"
    )]
    UnknownSchema { path: String, schema: String },
    /// A table error of a file that records no schema, read as its port's, with a hint on
    /// what the file may be instead.
    #[error("{error}; {hint}")]
    Unrecorded {
        error: crate::table::TableError,
        hint: String,
    },
}

/// How many tables a port takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arity {
    /// Exactly one table.
    One,
    /// One table or none.
    Optional,
    /// One or more tables (`uses = ["prefix*"]` patterns fill it).
    Many,
}

/// A named input or output of a stage kind, with the schema of its table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Port {
    pub role: &'static str,
    /// The table schema (`schemas/<schema>.toml`). An input port accepts any table whose
    /// schema has at least these columns (a `measured_poses` table serves as `joint_poses`).
    pub schema: &'static str,
    pub arity: Arity,
}

impl Port {
    pub const fn one(role: &'static str, schema: &'static str) -> Port {
        Port {
            role,
            schema,
            arity: Arity::One,
        }
    }
    pub const fn optional(role: &'static str, schema: &'static str) -> Port {
        Port {
            role,
            schema,
            arity: Arity::Optional,
        }
    }
    pub const fn many(role: &'static str, schema: &'static str) -> Port {
        Port {
            role,
            schema,
            arity: Arity::Many,
        }
    }
}

/// Files outside the pipeline that a kind reads; the runner hashes them for the lock (the
/// nominal model file is an input of every kind).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum External {
    /// The session file and the files it names (raw logs, measurement table, cell).
    SessionLogs,
}

/// A stage kind (see the module docs).
pub trait StageKind: 'static {
    type Params: StageParams;
    const NAME: &'static str;
    const SUMMARY: &'static str;
    const INPUTS: &'static [Port];
    const OUTPUTS: &'static [Port];
    const EXTERNAL: &'static [External] = &[];
    fn run(ctx: &StageCtx, p: &Self::Params) -> Result<Outputs, StageError>;
    /// [`run`](Self::run) on a context the kind owns: a kind that decodes large inputs may
    /// move each out ([`StageCtx::take_input`]) and free it once decoded, instead of keeping
    /// every input table alive beside its decoded copy. The pipeline runner and the
    /// single-stage commands call this; the default is `run`.
    fn run_owned(ctx: StageCtx, p: &Self::Params) -> Result<Outputs, StageError> {
        Self::run(&ctx, p)
    }
}

/// A stage kind behind a trait object, for the registry.
pub trait Kind: Sync {
    fn name(&self) -> &'static str;
    fn summary(&self) -> &'static str;
    fn inputs(&self) -> &'static [Port];
    fn outputs(&self) -> &'static [Port];
    fn external(&self) -> &'static [External];
    fn param_docs(&self) -> Vec<ParamDoc>;
    /// Parses and checks `params`; returns them resolved (every parameter with its value).
    fn resolve(&self, params: &toml::Table) -> Result<toml::Table, ParamError>;
    fn run(&self, ctx: &StageCtx, params: &toml::Table) -> Result<Outputs, StageError>;
    /// [`run`](Kind::run) through [`StageKind::run_owned`] (the context is consumed).
    fn run_owned(&self, ctx: StageCtx, params: &toml::Table) -> Result<Outputs, StageError>;
}

struct Registered<K>(std::marker::PhantomData<fn() -> K>);

impl<K: StageKind> Kind for Registered<K> {
    fn name(&self) -> &'static str {
        K::NAME
    }
    fn summary(&self) -> &'static str {
        K::SUMMARY
    }
    fn inputs(&self) -> &'static [Port] {
        K::INPUTS
    }
    fn outputs(&self) -> &'static [Port] {
        K::OUTPUTS
    }
    fn external(&self) -> &'static [External] {
        K::EXTERNAL
    }
    fn param_docs(&self) -> Vec<ParamDoc> {
        K::Params::docs()
    }
    fn resolve(&self, params: &toml::Table) -> Result<toml::Table, ParamError> {
        K::Params::from_table(params).map(|p| p.to_table())
    }
    fn run(&self, ctx: &StageCtx, params: &toml::Table) -> Result<Outputs, StageError> {
        let p = K::Params::from_table(params)?;
        run_kind::<K>(ctx, &p)
    }
    fn run_owned(&self, ctx: StageCtx, params: &toml::Table) -> Result<Outputs, StageError> {
        let p = K::Params::from_table(params)?;
        run_kind_owned::<K>(ctx, &p)
    }
}

const fn reg<K: StageKind>() -> Registered<K> {
    Registered(std::marker::PhantomData)
}

/// Every stage kind, sorted by name.
pub static KINDS: &[&dyn Kind] = &[
    &reg::<calibrate::Calibrate>(),
    &reg::<fk_nominal::FkNominal>(),
    &reg::<gross_error::GrossError>(),
    &reg::<head::Head>(),
    &reg::<ingest::Ingest>(),
    &reg::<plan_order::PlanOrder>(),
    &reg::<plan_pool::PlanPool>(),
    &reg::<plan_uncertainty::PlanUncertainty>(),
    &reg::<poses::Poses>(),
    &reg::<register::Register>(),
    &reg::<select::Select>(),
    &reg::<split::Split>(),
    &reg::<summarize::Summarize>(),
    &reg::<summary::Summary>(),
    &reg::<verify::Verify>(),
];

/// The kind named `name`.
pub fn kind(name: &str) -> Option<&'static dyn Kind> {
    KINDS.iter().copied().find(|k| k.name() == name)
}

/// Runs kind `K` and checks that it produced its declared outputs (every `One` port; an
/// `Optional` output port is produced when the kind's parameters and inputs call for it,
/// e.g. `measured_points` for a point measurement).
pub fn run_kind<K: StageKind>(ctx: &StageCtx, p: &K::Params) -> Result<Outputs, StageError> {
    check_outputs::<K>(K::run(ctx, p)?)
}

/// [`run_kind`] through [`StageKind::run_owned`]: the kind may free its inputs as it goes.
pub fn run_kind_owned<K: StageKind>(ctx: StageCtx, p: &K::Params) -> Result<Outputs, StageError> {
    check_outputs::<K>(K::run_owned(ctx, p)?)
}

fn check_outputs<K: StageKind>(out: Outputs) -> Result<Outputs, StageError> {
    // An output under a role that is not one of the kind's ports would be dropped unseen.
    if let Some(role) = out
        .tables
        .keys()
        .find(|r| !K::OUTPUTS.iter().any(|p| p.role == **r))
    {
        let ports: Vec<&str> = K::OUTPUTS.iter().map(|p| p.role).collect();
        return Err(StageError::Data {
            table: role.to_string(),
            message: format!(
                "stage kind '{}' produced output '{role}', which is not one of its ports ({})",
                K::NAME,
                ports.join(", ")
            ),
        });
    }
    for port in K::OUTPUTS {
        if port.arity == Arity::One && !out.tables.contains_key(port.role) {
            return Err(StageError::Data {
                table: port.role.into(),
                message: format!("stage kind '{}' did not produce its output", K::NAME),
            });
        }
    }
    Ok(out)
}

/// One input table: its name for messages (the file it came from), its content and its
/// schema.
#[derive(Clone, Debug)]
pub struct Input {
    pub name: String,
    pub df: DataFrame,
    /// The table's schema (`schemas/<schema>.toml`): the producer's, as the file records it
    /// in its Parquet metadata, or — for a file that records none (a CSV, another tool's
    /// Parquet, a table built in memory) — the schema of the port it is bound to. Stages
    /// decide what a table holds from it, never from its column names.
    pub schema: String,
    /// Whether [`schema`](Self::schema) is known — the one the file records, or one the user
    /// named (`--schema`) — rather than the port's, assumed.
    pub recorded: bool,
}

impl Input {
    /// The table's name as a path, for errors that name the file.
    pub fn path(&self) -> &Path {
        Path::new(&self.name)
    }

    /// The schema of the table ([`Input::schema`]).
    pub fn schema(&self) -> Result<&'static crate::schema::Schema, StageError> {
        Ok(crate::schema::get(&self.schema).map_err(crate::table::TableError::from)?)
    }

    /// Whether the table's schema has every column of schema `other` (e.g. a `points`
    /// table provides `measured_points`, a `poses` table `measured_poses`).
    pub fn provides(&self, other: &str) -> Result<bool, StageError> {
        let need = crate::schema::get(other).map_err(crate::table::TableError::from)?;
        Ok(self.schema()?.provides(need))
    }
}

/// The session a stage runs on: its folder and file.
#[derive(Clone, Copy, Debug)]
pub struct SessionCtx<'a> {
    pub dir: &'a Path,
    pub file: &'a SessionFile,
}

/// What a stage sees: the nominal model, the session (when there is one) and its input
/// tables by role.
pub struct StageCtx<'a> {
    pub model: &'a Model,
    session: Option<SessionCtx<'a>>,
    kind: &'static str,
    inputs: BTreeMap<String, Vec<Input>>,
}

impl<'a> StageCtx<'a> {
    pub fn new(kind: &'static str, model: &'a Model, session: Option<SessionCtx<'a>>) -> Self {
        StageCtx {
            model,
            session,
            kind,
            inputs: BTreeMap::new(),
        }
    }

    /// The input port `role` of this context's kind.
    fn port(&self, role: &str) -> Option<&'static Port> {
        kind(self.kind)?.inputs().iter().find(|p| p.role == role)
    }

    /// Adds a table built in memory to the input `role`: its schema is the port's.
    pub fn with_input(mut self, role: &str, name: impl Into<String>, df: DataFrame) -> Self {
        let schema = self.port(role).map(|p| p.schema).unwrap_or_default().to_string();
        self.inputs.entry(role.to_string()).or_default().push(Input {
            name: name.into(),
            df,
            schema,
            recorded: false,
        });
        self
    }

    /// Binds a table read from file `name` to the input port `role`, with the schema the
    /// file records (`recorded`, from its Parquet metadata: [`crate::table::read_table_with_schema`]).
    /// A recorded schema must have the port's columns ([`crate::schema::Schema::provides`]),
    /// else the error names the file, the port and both schemas; a file that records none
    /// takes the port's schema.
    pub fn bind(
        mut self,
        role: &str,
        name: impl Into<String>,
        df: DataFrame,
        recorded: Option<String>,
    ) -> Result<Self, StageError> {
        let name = name.into();
        let Some(port) = self.port(role) else {
            let ports: Vec<&str> = kind(self.kind)
                .map(|k| k.inputs().iter().map(|p| p.role).collect())
                .unwrap_or_default();
            return Err(StageError::Input {
                role: role.into(),
                message: format!(
                    "not an input port of stage kind '{}' (its ports: {})",
                    self.kind,
                    ports.join(", ")
                ),
            });
        };
        let (schema, is_recorded) = match recorded {
            None => (port.schema.to_string(), false),
            Some(actual) => {
                let have = crate::schema::get(&actual).map_err(|_| StageError::UnknownSchema {
                    path: name.clone(),
                    schema: actual.clone(),
                })?;
                let need = crate::schema::get(port.schema).map_err(crate::table::TableError::from)?;
                if !have.provides(need) {
                    return Err(StageError::WrongSchema {
                        path: name,
                        role: role.into(),
                        expected: port.schema.into(),
                        actual,
                    });
                }
                (actual, true)
            }
        };
        self.inputs.entry(role.to_string()).or_default().push(Input {
            name,
            df,
            schema,
            recorded: is_recorded,
        });
        Ok(self)
    }

    /// The session, or an error for kinds that cannot run without one.
    pub fn session(&self) -> Result<SessionCtx<'a>, StageError> {
        self.session.ok_or(StageError::NoSession { kind: self.kind })
    }

    /// The one table of input `role`.
    pub fn input(&self, role: &str) -> Result<&Input, StageError> {
        match self.inputs.get(role).map(|v| v.as_slice()) {
            Some([one]) => Ok(one),
            Some(many) if many.len() > 1 => Err(StageError::Input {
                role: role.into(),
                message: format!("{} tables given, the port takes one", many.len()),
            }),
            _ => Err(StageError::Input {
                role: role.into(),
                message: "no table given".into(),
            }),
        }
    }

    /// Moves the one table of input `role` out of the context (see
    /// [`StageKind::run_owned`]); a second take of the role is an error like a missing input.
    pub fn take_input(&mut self, role: &str) -> Result<Input, StageError> {
        self.input(role)?;
        let mut v = self.inputs.remove(role).unwrap_or_default();
        v.pop().ok_or_else(|| StageError::Input {
            role: role.into(),
            message: "no table given".into(),
        })
    }

    /// Moves the table of optional input `role` out of the context, if one was given.
    pub fn take_optional(&mut self, role: &str) -> Option<Input> {
        self.inputs
            .remove(role)
            .and_then(|mut v| (!v.is_empty()).then(|| v.swap_remove(0)))
    }

    /// The table of optional input `role`, if one was given.
    pub fn optional(&self, role: &str) -> Option<&Input> {
        self.inputs.get(role).and_then(|v| v.first())
    }

    /// Every table of input `role`, in binding order.
    pub fn inputs(&self, role: &str) -> &[Input] {
        self.inputs.get(role).map(|v| v.as_slice()).unwrap_or(&[])
    }
}

/// The output tables of a stage run by role, and lines of summary for the log.
#[derive(Debug, Default)]
pub struct Outputs {
    tables: BTreeMap<&'static str, DataFrame>,
    /// One-line summaries of what the stage did (logged by the runner, printed by commands).
    pub notes: Vec<String>,
}

impl Outputs {
    pub fn new() -> Self {
        Outputs::default()
    }
    /// Sets the table of output `role`.
    pub fn table(mut self, role: &'static str, df: DataFrame) -> Self {
        self.tables.insert(role, df);
        self
    }
    /// Adds a summary line.
    pub fn note(mut self, line: String) -> Self {
        self.notes.push(line);
        self
    }
    /// Takes the table of output `role`.
    pub fn take(&mut self, role: &str) -> Option<DataFrame> {
        self.tables.remove(role)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registry_is_sorted_and_ports_name_known_schemas() {
        let names: Vec<&str> = KINDS.iter().map(|k| k.name()).collect();
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(names, sorted);
        for k in KINDS {
            for p in k.inputs().iter().chain(k.outputs()) {
                assert!(
                    crate::schema::get(p.schema).is_ok(),
                    "{}: port {} names unknown schema {}",
                    k.name(),
                    p.role,
                    p.schema
                );
            }
            assert!(k.outputs().iter().all(|p| p.arity != Arity::Many));
            // Every kind's defaults are valid parameters.
            k.resolve(&toml::Table::new()).unwrap();
        }
    }

    #[test]
    fn an_input_carries_the_schema_its_file_records() {
        let d = std::env::temp_dir().join(format!("poecal-stage-schema-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let model = crate::testkit::pa10();
        let jp = crate::table::codec::JointPoses {
            ids: vec![1, 2],
            qs: vec![vec![0.0; 7]; 2],
        };
        // A joint_poses table, as poecal writes it (the schema in the Parquet metadata).
        let path = d.join("pool.parquet");
        let sch = crate::schema::get("joint_poses").unwrap();
        crate::table::write_table(&mut jp.encode().unwrap(), &path, sch, 7).unwrap();
        let (df, recorded) = crate::table::read_table_with_schema(&path).unwrap();
        assert_eq!(recorded.as_deref(), Some("joint_poses"));
        let name = path.display().to_string();
        // Bound where a joint_poses table serves, the input knows its schema …
        let ctx = StageCtx::new("select", &model, None)
            .bind("pool", &name, df.clone(), recorded.clone())
            .unwrap();
        let input = ctx.input("pool").unwrap();
        assert_eq!((input.schema.as_str(), input.recorded), ("joint_poses", true));
        // … and bound to a port of another schema it is an error naming the file and both.
        let Err(e) = StageCtx::new("calibrate", &model, None).bind("pool", &name, df.clone(), recorded)
        else {
            panic!("a joint_poses table bound to calibrate's pool must fail");
        };
        assert!(matches!(e, StageError::WrongSchema { .. }), "{e:?}");
        let e = e.to_string();
        assert!(
            e.contains(&name)
                && e.contains("needs a 'measured_poses' table")
                && e.contains("records a 'joint_poses' table"),
            "{e}"
        );
        // A schema this poecal does not know, and a file that records none (the port's).
        let e = StageCtx::new("select", &model, None)
            .bind("pool", &name, df.clone(), Some("no_such_table".into()))
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains(&name) && e.contains("'no_such_table'"), "{e}");
        let ctx = StageCtx::new("calibrate", &model, None)
            .bind("pool", "x.csv", df, None)
            .unwrap();
        let input = ctx.input("pool").unwrap();
        assert_eq!((input.schema.as_str(), input.recorded), ("measured_poses", false));
        std::fs::remove_dir_all(&d).ok();
    }

    #[test]
    fn a_kind_runs_through_its_declaration_alone() {
        // `head` is the smallest kind: its module and one line in KINDS are all it took.
        let model = crate::testkit::pa10();
        let ids = vec![1i64, 2, 3];
        let qs = vec![vec![0.0; 7]; 3];
        let poses = vec![crate::lie::Se3::identity(); 3];
        let df = crate::table::codec::encode_poses(&ids, &qs, &poses).unwrap();
        let ctx = StageCtx::new("head", &model, None).with_input("poses", "p", df);
        let k = kind("head").unwrap();
        let params = k.resolve(&"rows = 2".parse().unwrap()).unwrap();
        let mut out = k.run(&ctx, &params).unwrap();
        assert_eq!(out.take("head").unwrap().height(), 2);
        let e = k.resolve(&"rowz = 2".parse().unwrap()).unwrap_err();
        assert!(e.to_string().contains("did you mean 'rows'"), "{e}");
        assert!(matches!(
            StageCtx::new("head", &model, None).session(),
            Err(StageError::NoSession { .. })
        ));
    }
}
