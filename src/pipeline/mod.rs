//! The declarative pipeline runner: stages as data, the graph derived from the tables each
//! stage declares it `uses` and `writes`, every table a Parquet file in a run folder
//! ([`crate::catalog::RunFolder`]), and a lock file (like `dvc.lock`) that makes reruns
//! incremental.
//!
//! A pipeline file (`pipelines/*.toml`, see [`spec`]) names a session and lists
//! `[[stage]]`s; [`expand`] turns it into checked stage instances in dependency order
//! before anything runs. Then each instance is planned and executed in turn: it is skipped
//! when its definition (kind, resolved params, tables), its inputs (tables, the model file,
//! the external files its kind declares) and the poecal version match the lock entry and
//! its outputs are intact — every run or skip is explained — otherwise it runs, its outputs
//! are written atomically, and the lock is updated only after all of them are complete, so a
//! killed run leaves no half-written table and a rerun finishes the job.

pub mod expand;
pub mod folder_lock;
pub mod lock;
pub mod spec;

use crate::catalog::{self, IoError, RunFolder};
use crate::ingest::SessionFile;
use crate::model::Model;
use crate::schema;
use crate::stages::{self, External, SessionCtx, StageCtx, StageError};
use crate::table::{self, TableError};
pub use expand::{Binding, Instance};
use lock::{Lock, LockEntry, LockError};
use spec::{Pipeline, SpecError};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Errors of a pipeline run.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error(transparent)]
    Session(#[from] crate::ingest::IngestError),
    #[error(transparent)]
    OpenSession(#[from] crate::ingest::OpenError),
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    #[error("stage '{stage}': {source}")]
    Stage {
        stage: String,
        #[source]
        source: Box<stages::StageError>,
    },
    #[error("stage '{stage}': input table '{table}' is missing from {} (its writer did not run?)", dir.display())]
    MissingInput {
        stage: String,
        table: String,
        dir: PathBuf,
    },
    #[error("--from {name}: no such stage{hint}")]
    From { name: String, hint: String },
    #[error(transparent)]
    Io(#[from] IoError),
    #[error(transparent)]
    Table(#[from] TableError),
    #[error(transparent)]
    Lock(#[from] LockError),
    #[error(transparent)]
    FolderLock(#[from] folder_lock::FolderLockError),
}

/// Options of a run.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Output folder (default `out/<pipeline name>`).
    pub out: Option<PathBuf>,
    /// Run every stage.
    pub force: bool,
    /// Run this stage (name or instance name) and everything downstream of it.
    pub from: Option<String>,
    /// `stage.param=value` overrides.
    pub set: Vec<String>,
    /// Use this session.toml instead of the pipeline's `session`.
    pub session: Option<PathBuf>,
    /// Log each stage's run/skip at debug level instead of info (many sessions at once).
    pub quiet_stages: bool,
    /// What to do when another run holds the output folder.
    pub on_locked: folder_lock::OnLocked,
}

/// What happened to one stage instance.
#[derive(Clone, Debug, PartialEq)]
pub struct StageReport {
    pub instance: String,
    pub ran: bool,
    pub reason: String,
    pub seconds: f64,
}

/// Result of a run.
#[derive(Clone, Debug)]
pub struct RunReport {
    pub pipeline: String,
    /// Hash of the stage instances' definitions (the definition of the run).
    pub pipeline_hash: String,
    pub out: PathBuf,
    pub stages: Vec<StageReport>,
    /// Every table the pipeline writes, with its schema, in run order.
    pub tables: Vec<(String, &'static str)>,
    /// The output folder's lock, held while the report (or a clone of it) lives: drop it to
    /// let the next run on the folder in.
    pub folder_lock: Option<std::sync::Arc<folder_lock::FolderLock>>,
}

impl RunReport {
    /// The tables of schema `schema`, in run order.
    pub fn tables_of(&self, schema: &str) -> Vec<&str> {
        self.tables
            .iter()
            .filter(|t| t.1 == schema)
            .map(|t| t.0.as_str())
            .collect()
    }
}

/// Loads, validates and expands a pipeline file, with `--set` overrides applied.
pub fn load(path: &Path, set: &[String]) -> Result<(Pipeline, Vec<Instance>), PipelineError> {
    let origin = path.display().to_string();
    let text = crate::textfile::read_text(path, "pipeline file").map_err(|source| SpecError::Read {
        path: origin.clone(),
        source,
    })?;
    let mut p = spec::parse(&text, &origin)?;
    spec::apply_overrides(&mut p, set)?;
    let instances = expand::expand_and_check(&p, &origin)?;
    Ok((p, instances))
}

/// Observer of every table of a run: (its schema, the role of the port that wrote it, table
/// name, the matrix family of the instance that wrote it, table, nominal model). Called
/// after a stage's outputs are written, and for the outputs of skipped stages too (read
/// back), so that a recording always shows the whole run.
pub type TableObserver<'a> =
    &'a mut dyn FnMut(&str, &str, &str, Option<&str>, &polars::prelude::DataFrame, &Model);

/// Runs a pipeline file.
pub fn run(path: &Path, opts: &RunOptions) -> Result<RunReport, PipelineError> {
    run_observed(path, opts, &mut |_, _, _| {}, None)
}

/// The output folder of a run: `opts.out`, else `out/<pipeline name>`.
pub fn out_dir(p: &Pipeline, opts: &RunOptions) -> PathBuf {
    opts.out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&p.name))
}

/// [`run`], calling `progress(done, total, instance)` before each stage instance, and the
/// table observer (the Rerun hooks) for every table.
///
/// Once the session and model are read, the run locks its output folder
/// ([`folder_lock`]; another run holding it is waited for or refused, `opts.on_locked`);
/// the report holds the lock ([`RunReport::folder_lock`]) so that the caller can write more
/// files there (the recording) before the next run gets in.
pub fn run_observed(
    path: &Path,
    opts: &RunOptions,
    progress: &mut dyn FnMut(usize, usize, &str),
    mut observer: Option<TableObserver>,
) -> Result<RunReport, PipelineError> {
    let (p, instances) = load(path, &opts.set)?;
    let mut run = Run::prepare(path, &p, &instances, opts)?;
    let mut stages = Vec::with_capacity(instances.len());
    for (done, inst) in instances.iter().enumerate() {
        progress(done, instances.len(), &inst.name);
        stages.push(run.step(inst, &mut observer)?);
    }
    progress(instances.len(), instances.len(), "");
    run.drop_stale_entries(&instances)?;
    let mut defs: Vec<String> = instances
        .iter()
        .map(|i| format!("{}={}", i.name, i.definition_hash()))
        .collect();
    defs.sort();
    Ok(RunReport {
        pipeline_hash: catalog::hash_str(&defs.join(";")),
        pipeline: p.name.clone(),
        out: run.folder.root().to_path_buf(),
        folder_lock: Some(run.folder_lock.clone()),
        stages,
        tables: instances
            .iter()
            .flat_map(|i| {
                i.outputs.iter().flat_map(|b| {
                    b.tables.iter().map(|t| {
                        let s = run.family_schemas.get(t).copied().unwrap_or(b.schema);
                        (t.clone(), s)
                    })
                })
            })
            .collect(),
    })
}

/// The stage instances `--from NAME` forces: the named one and everything downstream.
fn downstream_of(instances: &[Instance], name: &str) -> Result<BTreeSet<String>, PipelineError> {
    let roots: Vec<&Instance> = instances
        .iter()
        .filter(|i| i.stage == name || i.name == name)
        .collect();
    if roots.is_empty() {
        let hint = crate::text::did_you_mean(name, instances.iter().map(|i| i.stage.as_str()))
            .map(|s| format!(" (did you mean '{s}'?)"))
            .unwrap_or_default();
        return Err(PipelineError::From {
            name: name.into(),
            hint,
        });
    }
    let mut set: BTreeSet<String> = roots.iter().map(|i| i.name.clone()).collect();
    let mut tables: BTreeSet<String> = roots.iter().flat_map(|i| i.writes().cloned()).collect();
    for inst in instances {
        if inst.uses().any(|t| tables.contains(t)) {
            set.insert(inst.name.clone());
            tables.extend(inst.writes().cloned());
        }
    }
    Ok(set)
}

/// The state of one run: where it reads and writes, what it depends on, its lock.
struct Run<'o> {
    opts: &'o RunOptions,
    folder_lock: std::sync::Arc<folder_lock::FolderLock>,
    folder: RunFolder,
    session: SessionFile,
    session_dir: PathBuf,
    model: Model,
    /// Hashes every instance depends on (the model file).
    common: BTreeMap<String, String>,
    /// Hashes of each external input kind.
    external: BTreeMap<&'static str, BTreeMap<String, String>>,
    lock: Lock,
    lock_path: PathBuf,
    forced: BTreeSet<String>,
    /// Content hashes of the tables this run wrote (hashed as they were written), so that a
    /// later stage's inputs are not read again just to hash them.
    written: BTreeMap<String, String>,
    /// The schema of each table a family port wrote (or, skipped, its file records): the
    /// member the kind named, for the run report and the table observer.
    family_schemas: BTreeMap<String, &'static str>,
}

/// The member schema `recorded` names, as `&'static str` (None when unknown).
fn static_schema(recorded: Option<&str>) -> Option<&'static str> {
    recorded
        .and_then(|s| schema::get(s).ok())
        .map(|s| s.table.as_str())
}

/// What [`Run::execute`] wrote: the output tables' hashes, and the member schema of each
/// table of a family port.
type Executed = (BTreeMap<String, String>, Vec<(String, &'static str)>);

fn hash(path: &Path) -> Result<String, IoError> {
    catalog::hash_file(path).map_err(|e| IoError::new(path, e))
}

impl<'o> Run<'o> {
    fn prepare(
        path: &Path,
        p: &Pipeline,
        instances: &[Instance],
        opts: &'o RunOptions,
    ) -> Result<Self, PipelineError> {
        let base = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let session_path = opts.session.clone().unwrap_or_else(|| base.join(&p.session));
        let crate::ingest::Session {
            dir: session_dir,
            file: session,
            model_path,
            model,
            ..
        } = crate::ingest::Session::open(&session_path, true)?;
        let forced = match &opts.from {
            Some(name) => downstream_of(instances, name)?,
            None => BTreeSet::new(),
        };
        let root = out_dir(p, opts);
        // Locked before the folder is touched (RunFolder::open sweeps temporaries).
        let folder_lock = std::sync::Arc::new(folder_lock::FolderLock::acquire(&root, opts.on_locked)?);
        let folder = RunFolder::open(&root)?;
        let lock_path = folder.file("poecal.lock");
        let lock = Lock::load(&lock_path)?;
        let common = BTreeMap::from([(format!("model:{}", session.model), hash(&model_path)?)]);
        let mut logs = BTreeMap::new();
        logs.insert("session.toml".to_string(), hash(&session_path)?);
        for f in session.input_files(&session_dir) {
            logs.insert(f.clone(), hash(&session_dir.join(&f))?);
        }
        let external = BTreeMap::from([(external_key(External::SessionLogs), logs)]);
        Ok(Run {
            opts,
            folder_lock,
            folder,
            session,
            session_dir,
            model,
            common,
            external,
            lock,
            lock_path,
            forced,
            written: BTreeMap::new(),
            family_schemas: BTreeMap::new(),
        })
    }

    /// The content hashes an instance depends on.
    fn input_hashes(
        &self,
        inst: &Instance,
        kind: &dyn stages::Kind,
    ) -> Result<BTreeMap<String, String>, PipelineError> {
        let mut inputs = self.common.clone();
        for e in kind.external() {
            inputs.extend(self.external[external_key(*e)].clone());
        }
        for t in inst.uses() {
            if let Some(h) = self.written.get(t) {
                inputs.insert(t.clone(), h.clone());
                continue;
            }
            let h = self.folder.hash(t).map_err(|_| PipelineError::MissingInput {
                stage: inst.name.clone(),
                table: t.clone(),
                dir: self.folder.root().to_path_buf(),
            })?;
            inputs.insert(t.clone(), h);
        }
        Ok(inputs)
    }

    /// Why `inst` must run, or None when it can be skipped.
    fn stale_reason(
        &self,
        inst: &Instance,
        def_hash: &str,
        inputs: &BTreeMap<String, String>,
    ) -> Option<String> {
        if self.opts.force {
            Some("--force".into())
        } else if self.forced.contains(&inst.name) {
            Some(format!("--from {}", self.opts.from.clone().unwrap_or_default()))
        } else {
            self.lock.stale_reason(&inst.name, def_hash, inputs, &self.folder)
        }
    }

    fn log(&self, line: &str) {
        if self.opts.quiet_stages {
            tracing::debug!("{line}");
        } else {
            tracing::info!("{line}");
        }
    }

    /// Plans and executes one instance: skip it, or run it and write its outputs.
    fn step(
        &mut self,
        inst: &Instance,
        observer: &mut Option<TableObserver>,
    ) -> Result<StageReport, PipelineError> {
        let kind = stages::kind(inst.kind).ok_or_else(|| SpecError::Graph {
            origin: inst.name.clone(),
            message: format!("unknown kind {}", inst.kind),
        })?;
        let def_hash = inst.definition_hash();
        let inputs = self.input_hashes(inst, kind)?;
        let Some(reason) = self.stale_reason(inst, &def_hash, &inputs) else {
            self.log(&format!(
                "skip {:<40} unchanged (definition, params, inputs and outputs match the lock)",
                inst.name
            ));
            for b in inst.outputs.iter().filter(|b| b.schemas.len() > 1) {
                for t in &b.tables {
                    let recorded = table::recorded_schema(&self.folder.table_path(t))?;
                    if let Some(s) = static_schema(recorded.as_deref()) {
                        self.family_schemas.insert(t.clone(), s);
                    }
                }
            }
            if let Some(obs) = observer.as_mut() {
                for b in &inst.outputs {
                    for t in &b.tables {
                        obs(
                            self.family_schemas.get(t).copied().unwrap_or(b.schema),
                            b.role,
                            t,
                            inst.family.as_deref(),
                            &self.folder.read(t)?,
                            &self.model,
                        );
                    }
                }
            }
            return Ok(StageReport {
                instance: inst.name.clone(),
                ran: false,
                reason: "unchanged".into(),
                seconds: 0.0,
            });
        };
        self.log(&format!("run  {:<40} {reason}", inst.name));
        let t0 = Instant::now();
        let (outputs, family) = self.execute(inst, kind, observer)?;
        self.family_schemas.extend(family);
        self.written.extend(outputs.clone());
        self.lock.entries.insert(
            inst.name.clone(),
            LockEntry {
                kind: inst.kind.to_string(),
                definition: def_hash,
                params: inst.params.clone(),
                inputs,
                outputs,
                poecal_version: env!("CARGO_PKG_VERSION").to_string(),
                family: inst.family.clone(),
            },
        );
        self.lock.save(&self.lock_path)?;
        Ok(StageReport {
            instance: inst.name.clone(),
            ran: true,
            reason,
            seconds: t0.elapsed().as_secs_f64(),
        })
    }

    /// Runs the kind on the instance's inputs and writes its outputs; returns their hashes.
    fn execute(
        &self,
        inst: &Instance,
        kind: &dyn stages::Kind,
        observer: &mut Option<TableObserver>,
    ) -> Result<Executed, PipelineError> {
        let session = SessionCtx {
            dir: &self.session_dir,
            file: &self.session,
        };
        let stage_err = |source| PipelineError::Stage {
            stage: inst.name.clone(),
            source: Box::new(source),
        };
        let mut ctx = StageCtx::new(kind.name(), &self.model, Some(session));
        for b in &inst.inputs {
            for t in &b.tables {
                // Each input carries the schema its file records (its producer's).
                let path = self.folder.table_path(t);
                let (df, schema) = self.folder.read_with_schema(t)?;
                ctx = ctx
                    .bind(b.role, path.display().to_string(), df, schema)
                    .map_err(stage_err)?;
            }
        }
        // The kind owns the context: it may free each input once decoded (run_owned).
        let mut produced = kind.run_owned(ctx, &inst.params).map_err(stage_err)?;
        for note in &produced.notes {
            self.log(note);
        }
        let mut hashes = BTreeMap::new();
        let mut family = Vec::new();
        for b in &inst.outputs {
            let Some(t) = b.tables.first() else {
                continue;
            };
            // A family output is written as the member the kind named.
            let out_schema = produced.schema_of(b.role).unwrap_or(b.schema);
            let Some(mut df) = produced.take(b.role) else {
                return Err(stage_err(StageError::Data {
                    table: t.clone(),
                    message: format!(
                        "the pipeline binds output '{}' of kind '{}', but with these parameters and inputs the kind does not produce it",
                        b.role,
                        kind.name()
                    ),
                }));
            };
            let sch = schema::get(out_schema).map_err(TableError::from)?;
            hashes.insert(
                t.clone(),
                self.folder.write(t, &mut df, sch, self.model.n_joints())?,
            );
            if b.schemas.len() > 1 {
                family.push((t.clone(), sch.table.as_str()));
            }
            if let Some(obs) = observer.as_mut() {
                obs(out_schema, b.role, t, inst.family.as_deref(), &df, &self.model);
            }
        }
        Ok((hashes, family))
    }

    /// Entries of stages no longer in the pipeline are dropped from the lock.
    fn drop_stale_entries(&mut self, instances: &[Instance]) -> Result<(), PipelineError> {
        let names: BTreeSet<&str> = instances.iter().map(|i| i.name.as_str()).collect();
        let before = self.lock.entries.len();
        self.lock.entries.retain(|k, _| names.contains(k.as_str()));
        if self.lock.entries.len() != before {
            self.lock.save(&self.lock_path)?;
        }
        Ok(())
    }
}

fn external_key(e: External) -> &'static str {
    match e {
        External::SessionLogs => "session_logs",
    }
}
