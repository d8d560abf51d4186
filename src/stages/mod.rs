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
pub mod socket_calibrate;
pub mod socket_ingest;
pub mod socket_select;
pub mod socket_split;
pub mod socket_verify;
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
    #[error(transparent)]
    Socket(#[from] crate::measurement::sockets::fit::SocketError),
    #[error("input '{role}': {message}")]
    Input { role: String, message: String },
    #[error("stage kind '{kind}' needs a session (session.toml), and none was given")]
    NoSession { kind: &'static str },
    #[error("{table}: {message}")]
    Data { table: String, message: String },
    #[error(transparent)]
    Plan(#[from] crate::plan::PlanError),
    #[error(
        "{path}: port '{role}' needs {expected}, but the file records a '{actual}' table (its Parquet metadata, key poecal.table); bind {expected} (or one of a schema with its columns) to '{role}'"
    )]
    WrongSchema {
        path: String,
        role: String,
        /// What the port takes, as [`Port::wanted`] says it.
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

/// A family of table schemas that one port takes (or writes): the port accepts a table of
/// any member (or of a schema with a member's columns), and the kind tells the tables apart
/// by the schema each records ([`Input::schema`]), never by its columns. Poses and points
/// are one family ([`MEASUREMENTS`]), so a stage has one port per role, not a pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Family {
    pub name: &'static str,
    /// The member schemas, the default first (a table that records no schema is read as it).
    pub schemas: &'static [&'static str],
    /// What the family holds, for messages ("one port for poses or points").
    pub note: &'static str,
}

/// Measurements in the robot base frame: 6D poses or points.
pub const MEASUREMENTS: Family = Family {
    name: "measurements",
    schemas: &["measured_poses", "measured_points"],
    note: "one port for poses or points",
};

/// Measurements in the tracker frame, as the `poses` stage writes them: poses or points.
pub const TRACKED: Family = Family {
    name: "tracked",
    schemas: &["poses", "points"],
    note: "one port for poses or points",
};

/// The calibrated model as `calibrate` writes it: its frames (required by `verify`), and
/// optionally its parameter covariance, joint compliances and marker offsets.
pub const CALIBRATION: Family = Family {
    name: "calibration",
    schemas: &[
        "calibrated_frames",
        "parameter_covariance",
        "joint_compliance",
        "marker_offsets",
    ],
    note: "one port for calibrate's model tables (calibrated_frames, and parameter_covariance, compliance, calibrated_markers when bound), told apart by schema",
};

/// A named input or output of a stage kind, with the schema of its table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Port {
    pub role: &'static str,
    /// The table schema (`schemas/<schema>.toml`). An input port accepts any table whose
    /// schema has at least these columns (a `measured_poses` table serves as `joint_poses`).
    /// For a family port, the family's first (default) member.
    pub schema: &'static str,
    pub arity: Arity,
    /// The family of a port that takes (or writes) a table of any of several schemas.
    pub family: Option<&'static Family>,
}

impl Port {
    pub const fn one(role: &'static str, schema: &'static str) -> Port {
        Port {
            role,
            schema,
            arity: Arity::One,
            family: None,
        }
    }
    pub const fn optional(role: &'static str, schema: &'static str) -> Port {
        Port {
            role,
            schema,
            arity: Arity::Optional,
            family: None,
        }
    }
    pub const fn many(role: &'static str, schema: &'static str) -> Port {
        Port {
            role,
            schema,
            arity: Arity::Many,
            family: None,
        }
    }
    /// A port of `arity` taking a table of any schema of `family`. A `Many` family port
    /// takes at most one table per member (the kind tells them apart by schema).
    pub const fn of(role: &'static str, arity: Arity, family: &'static Family) -> Port {
        Port {
            role,
            schema: family.schemas[0],
            arity,
            family: Some(family),
        }
    }

    /// The schemas the port takes or writes: its family's members, or its one schema.
    pub fn schemas(&self) -> &[&'static str] {
        match self.family {
            Some(f) => f.schemas,
            None => std::slice::from_ref(&self.schema),
        }
    }

    /// The member of [`schemas`](Self::schemas) that a table of schema `have` provides
    /// (the first, in family order).
    pub fn member(&self, have: &crate::schema::Schema) -> Option<&'static str> {
        self.schemas()
            .iter()
            .copied()
            .find(|s| crate::schema::get(s).is_ok_and(|need| have.provides(need)))
    }

    /// "a 'x' table", or "a 'x' or 'y' table (family 'f')", for messages.
    pub fn wanted(&self) -> String {
        let names: Vec<String> = self.schemas().iter().map(|s| format!("'{s}'")).collect();
        match self.family {
            None => format!("a {} table", names.join("")),
            Some(f) => format!("a {} table (family '{}')", or_list(&names), f.name),
        }
    }
}

/// "a", "a or b", "a, b or c".
fn or_list(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

/// A role a kind no longer has: `old` is now port `new` (a family port that took over a
/// pair of poses/points ports, or several model tables). Pipelines and commands that bind
/// `old` get an error saying so.
pub type Renamed = (&'static str, &'static str);

/// The message for `old`, a role of `ports` renamed to another by `renamed`, if it is one.
pub fn renamed_role(old: &str, ports: &'static [Port], renamed: &[Renamed]) -> Option<String> {
    let (_, new) = renamed.iter().find(|(o, _)| *o == old)?;
    let port = ports.iter().find(|p| p.role == *new)?;
    let note = port.family.map(|f| format!(" ({})", f.note)).unwrap_or_default();
    Some(format!("'{old}' is now '{new}'{note}"))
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
    /// Input roles the kind no longer has, each with the port that took it over.
    const RENAMED_INPUTS: &'static [Renamed] = &[];
    /// Output roles the kind no longer has, each with the port that took it over.
    const RENAMED_OUTPUTS: &'static [Renamed] = &[];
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
    fn renamed_inputs(&self) -> &'static [Renamed];
    fn renamed_outputs(&self) -> &'static [Renamed];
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
    fn renamed_inputs(&self) -> &'static [Renamed] {
        K::RENAMED_INPUTS
    }
    fn renamed_outputs(&self) -> &'static [Renamed] {
        K::RENAMED_OUTPUTS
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
    &reg::<socket_calibrate::SocketCalibrate>(),
    &reg::<socket_ingest::SocketIngest>(),
    &reg::<socket_select::SocketSelect>(),
    &reg::<socket_split::SocketSplit>(),
    &reg::<socket_verify::SocketVerify>(),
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
        // A family output names the member it wrote (Outputs::table_as); a plain one is
        // its port's schema.
        if let (Some(f), true) = (port.family, out.tables.contains_key(port.role)) {
            match out.schemas.get(port.role) {
                Some(s) if f.schemas.contains(s) => {}
                other => {
                    return Err(StageError::Data {
                        table: port.role.into(),
                        message: format!(
                            "stage kind '{}' produced output '{}' as schema {:?}, not one of family '{}' ({})",
                            K::NAME,
                            port.role,
                            other,
                            f.name,
                            f.schemas.join(", ")
                        ),
                    });
                }
            }
        }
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

    /// Adds a table built in memory to the input `role`: its schema is the port's (a family
    /// port's default member; [`with_input_as`](Self::with_input_as) names another).
    pub fn with_input(self, role: &str, name: impl Into<String>, df: DataFrame) -> Self {
        let schema = self.port(role).map(|p| p.schema).unwrap_or_default();
        self.with_input_as(role, name, df, schema)
    }

    /// Adds a table built in memory, of schema `schema`, to the input `role`.
    pub fn with_input_as(mut self, role: &str, name: impl Into<String>, df: DataFrame, schema: &str) -> Self {
        let schema = schema.to_string();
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
    /// A recorded schema must have the columns of the port's schema, or of one member of its
    /// family ([`crate::schema::Schema::provides`]), else the error names the file, the port
    /// and the schemas; a file that records none takes the port's (default) schema.
    pub fn bind(
        self,
        role: &str,
        name: impl Into<String>,
        df: DataFrame,
        recorded: Option<String>,
    ) -> Result<Self, StageError> {
        self.bind_assumed(role, name, df, recorded, None)
    }

    /// [`bind`](Self::bind), with `assume` the member a file that records no schema is read
    /// as (a single-stage command that knows from its parameters whether it reads points).
    pub fn bind_assumed(
        mut self,
        role: &str,
        name: impl Into<String>,
        df: DataFrame,
        recorded: Option<String>,
        assume: Option<&'static str>,
    ) -> Result<Self, StageError> {
        let name = name.into();
        let Some(port) = self.port(role) else {
            let k = kind(self.kind);
            let ports = k.map(|k| k.inputs()).unwrap_or_default();
            let moved = k.and_then(|k| renamed_role(role, ports, k.renamed_inputs()));
            let roles: Vec<&str> = ports.iter().map(|p| p.role).collect();
            return Err(StageError::Input {
                role: role.into(),
                message: format!(
                    "not an input port of stage kind '{}'{} (its ports: {})",
                    self.kind,
                    moved.map(|m| format!(": {m}")).unwrap_or_default(),
                    roles.join(", ")
                ),
            });
        };
        let (schema, is_recorded) = match recorded {
            None => (assume.unwrap_or(port.schema).to_string(), false),
            Some(actual) => {
                let have = crate::schema::get(&actual).map_err(|_| StageError::UnknownSchema {
                    path: name.clone(),
                    schema: actual.clone(),
                })?;
                if port.member(have).is_none() {
                    return Err(StageError::WrongSchema {
                        path: name,
                        role: role.into(),
                        expected: port.wanted(),
                        actual,
                    });
                }
                (actual, true)
            }
        };
        let bound = self.inputs.entry(role.to_string()).or_default();
        if let (Some(f), Arity::Many) = (port.family, port.arity) {
            // A many port of a family: at most one table per member, told apart by schema.
            let member = |s: &str| crate::schema::get(s).ok().and_then(|h| port.member(h));
            let mine = member(&schema);
            if let Some(other) = bound.iter().find(|i| member(&i.schema) == mine) {
                return Err(StageError::Input {
                    role: role.into(),
                    message: format!(
                        "'{}' and '{name}' are both {} tables; port '{role}' (family '{}') takes one table of each schema ({}){}",
                        other.name,
                        mine.unwrap_or_default(),
                        f.name,
                        f.schemas.join(", "),
                        if is_recorded {
                            ""
                        } else {
                            " — a table that records no schema is read as the first; bind tables poecal wrote"
                        }
                    ),
                });
            }
        }
        bound.push(Input {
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

    /// The table of input `role` whose schema provides `member` (a member of the port's
    /// family), if one was given: how a kind tells the tables of a family port apart.
    pub fn input_of(&self, role: &str, member: &str) -> Result<Option<&Input>, StageError> {
        for i in self.inputs(role) {
            if i.provides(member)? {
                return Ok(Some(i));
            }
        }
        Ok(None)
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
    /// The member schema of each output of a family port ([`Outputs::table_as`]).
    schemas: BTreeMap<&'static str, &'static str>,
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
    /// Sets the table of family output `role`, of member schema `schema`.
    pub fn table_as(mut self, role: &'static str, schema: &'static str, df: DataFrame) -> Self {
        self.tables.insert(role, df);
        self.schemas.insert(role, schema);
        self
    }
    /// The schema named for output `role` ([`Outputs::table_as`]), if one was.
    pub fn schema_of(&self, role: &str) -> Option<&'static str> {
        self.schemas.get(role).copied()
    }
    /// Adds a summary line.
    pub fn note(mut self, line: String) -> Self {
        self.notes.push(line);
        self
    }
    /// Takes the table of output `role`.
    pub fn take(&mut self, role: &str) -> Option<DataFrame> {
        self.schemas.remove(role);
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
                for s in p.schemas() {
                    assert!(
                        crate::schema::get(s).is_ok(),
                        "{}: port {} names unknown schema {s}",
                        k.name(),
                        p.role
                    );
                }
                // A renamed role is no port any more, and names the port that took it over.
                for (old, new) in k.renamed_inputs() {
                    assert!(
                        k.inputs().iter().all(|p| p.role != *old)
                            && k.inputs().iter().any(|p| p.role == *new)
                    );
                }
                for (old, new) in k.renamed_outputs() {
                    assert!(
                        k.outputs().iter().all(|p| p.role != *old)
                            && k.outputs().iter().any(|p| p.role == *new)
                    );
                }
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
                && e.contains("needs a 'measured_poses' or 'measured_points' table (family 'measurements')")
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

    /// One port per role: a poses table and a points table bound to the same family port
    /// (`split`'s `measurements`, `calibrate`'s `pool`) both bind, each with its schema, and
    /// `split` writes both outputs as the input's member.
    #[test]
    fn a_poses_table_and_a_points_table_both_bind_to_one_family_port() {
        use crate::measurement::{PointPose, PointSet};
        let model = crate::testkit::pa10();
        let n = 10usize;
        let ids: Vec<i64> = (1..=n as i64).collect();
        let qs = vec![vec![0.1; 7]; n];
        let poses_df =
            crate::table::codec::encode_poses(&ids, &qs, &vec![crate::lie::Se3::identity(); n]).unwrap();
        let set = PointSet {
            markers: vec![1],
            poses: ids
                .iter()
                .map(|&pose_id| PointPose {
                    pose_id,
                    q: vec![0.1; 7],
                    points: vec![Some(nalgebra::Vector3::new(0.1, 0.2, 0.3))],
                    tau: None,
                })
                .collect(),
        };
        let points_df =
            crate::table::codec::encode_measured_points(&set, crate::table::codec::PointFrame::Base).unwrap();
        let split = kind("split").unwrap();
        let params = split.resolve(&"verify = 3".parse().unwrap()).unwrap();
        for (df, schema) in [(poses_df, "measured_poses"), (points_df, "measured_points")] {
            let ctx = StageCtx::new("split", &model, None)
                .bind("measurements", "m.parquet", df.clone(), Some(schema.into()))
                .unwrap();
            assert_eq!(ctx.input("measurements").unwrap().schema, schema);
            let mut out = split.run(&ctx, &params).unwrap();
            for role in ["pool", "verification"] {
                assert_eq!(out.schema_of(role), Some(schema), "{role}");
            }
            assert_eq!(out.take("verification").unwrap().height(), 3);
            assert_eq!(out.take("pool").unwrap().height(), n - 3);
            // The same table binds to calibrate's one pool port too.
            let ctx = StageCtx::new("calibrate", &model, None)
                .bind("pool", "m.parquet", df, Some(schema.into()))
                .unwrap();
            assert_eq!(ctx.input("pool").unwrap().schema, schema);
        }
        // A table of neither member is refused, naming the family.
        let e = StageCtx::new("split", &model, None)
            .bind(
                "measurements",
                "s.parquet",
                DataFrame::empty(),
                Some("selection".into()),
            )
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("needs a 'measured_poses' or 'measured_points' table (family 'measurements')"),
            "{e}"
        );
    }

    /// `verify`'s `calibration` port takes calibrate's model tables, one per schema, and
    /// tells them apart by schema; an old role says where it went.
    #[test]
    fn the_calibration_port_takes_one_table_per_schema() {
        let model = crate::testkit::pa10();
        let df = DataFrame::empty();
        let ctx = StageCtx::new("verify", &model, None)
            .bind(
                "calibration",
                "cf.parquet",
                df.clone(),
                Some("calibrated_frames".into()),
            )
            .unwrap()
            .bind(
                "calibration",
                "cov.parquet",
                df.clone(),
                Some("parameter_covariance".into()),
            )
            .unwrap();
        let cov = ctx
            .input_of("calibration", "parameter_covariance")
            .unwrap()
            .unwrap();
        assert_eq!(cov.name, "cov.parquet");
        assert!(ctx.input_of("calibration", "joint_compliance").unwrap().is_none());
        let e = ctx
            .bind(
                "calibration",
                "cf2.parquet",
                df.clone(),
                Some("calibrated_frames".into()),
            )
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("'cf.parquet' and 'cf2.parquet' are both calibrated_frames tables"),
            "{e}"
        );
        let e = StageCtx::new("verify", &model, None)
            .bind("compliance", "c.parquet", df, Some("joint_compliance".into()))
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("'compliance' is now 'calibration'"), "{e}");
        // verify has at most five input ports.
        assert!(kind("verify").unwrap().inputs().len() <= 5);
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
