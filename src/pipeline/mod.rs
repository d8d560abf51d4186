//! The declarative pipeline runner: stages as data, the graph derived from the tables each
//! stage declares it `uses` and `writes`, every table a Parquet file under the output
//! folder, and a lock file (like `dvc.lock`) that makes reruns incremental.
//!
//! A pipeline file (`pipelines/*.toml`) names a session and lists `[[stage]]`s with `name`,
//! `kind`, `params`, `uses`, `writes` and an optional `matrix` (each combination of its
//! values is one stage instance; `{key}` in table names is replaced by the value). The runner
//! rejects unknown kinds and parameters ("did you mean"), duplicate writers, tables used but
//! never written and cycles — naming the line — before any stage runs; then runs the
//! instances in dependency order. A stage instance is skipped when its definition, params,
//! inputs and the poecal version match the lock entry and its outputs are intact; every run
//! or skip is explained. Outputs are written atomically and the lock is updated only after
//! all of a stage's outputs are complete, so a killed run leaves no half-written table and
//! a rerun finishes the job. This module is the only one besides the commands that does I/O.

pub mod lock;
pub mod spec;

use crate::ingest::SessionFile;
use crate::model::Model;
use crate::stages::{self, Params, StageCtx, Tables};
use crate::{schema, table};
use lock::{Lock, LockEntry, hash_file};
use spec::{Instance, Pipeline};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Errors of a pipeline run.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error("{0}")]
    Spec(String),
    #[error("stage '{stage}': {source}")]
    Stage {
        stage: String,
        source: Box<stages::StageError>,
    },
    #[error("{0}")]
    Io(String),
    #[error(transparent)]
    Table(#[from] table::TableError),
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
    /// Hash of the pipeline file's text after overrides (the definition of the run).
    pub pipeline_hash: String,
    pub out: PathBuf,
    pub stages: Vec<StageReport>,
}

fn io(e: impl std::fmt::Display) -> PipelineError {
    PipelineError::Io(e.to_string())
}

/// Loads, validates and expands a pipeline file, with `--set` overrides applied.
pub fn load(path: &Path, set: &[String]) -> Result<(Pipeline, Vec<Instance>), PipelineError> {
    let text =
        std::fs::read_to_string(path).map_err(|e| PipelineError::Spec(format!("{}: {e}", path.display())))?;
    let mut p = spec::parse(&text, &path.display().to_string()).map_err(PipelineError::Spec)?;
    spec::apply_overrides(&mut p, set).map_err(PipelineError::Spec)?;
    let instances = spec::expand_and_check(&p, &path.display().to_string()).map_err(PipelineError::Spec)?;
    Ok((p, instances))
}

/// Removes temporary files a killed run may have left.
fn clean_temporaries(dir: &Path) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && name.contains(".tmp-") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// Runs a pipeline file.
pub fn run(path: &Path, opts: &RunOptions) -> Result<RunReport, PipelineError> {
    run_with_progress(path, opts, &mut |_, _, _| {})
}

/// [`run`], calling `progress(done, total, instance)` before each stage instance.
pub fn run_with_progress(
    path: &Path,
    opts: &RunOptions,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<RunReport, PipelineError> {
    run_observed(path, opts, progress, None)
}

/// Observer of every table of a run: (table kind as declared by the stage kind, table name,
/// table, nominal model). Called after a stage's outputs are written, and for the outputs of
/// skipped stages too (read back), so that a recording always shows the whole run.
pub type TableObserver<'a> = &'a mut dyn FnMut(&str, &str, &polars::prelude::DataFrame, &Model);

/// [`run_with_progress`] with an optional table observer (the Rerun hooks).
pub fn run_observed(
    path: &Path,
    opts: &RunOptions,
    progress: &mut dyn FnMut(usize, usize, &str),
    mut observer: Option<TableObserver>,
) -> Result<RunReport, PipelineError> {
    let (p, instances) = load(path, &opts.set)?;
    let base = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let session_path = match &opts.session {
        Some(sp) => sp.clone(),
        None => base.join(&p.session),
    };
    let session = SessionFile::load(&session_path).map_err(|e| PipelineError::Spec(e.to_string()))?;
    let session_dir = session_path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let model_path = session_dir.join(&session.model);
    let model = Model::from_toml_file(&model_path).map_err(|e| PipelineError::Spec(e.to_string()))?;
    let out = opts
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&p.name));
    std::fs::create_dir_all(&out).map_err(|e| io(format!("creating {}: {e}", out.display())))?;
    clean_temporaries(&out);
    let lock_path = out.join("poecal.lock");
    let mut lk = Lock::load(&lock_path).map_err(io)?;
    // Files every stage depends on (the model), and the raw inputs of `ingest`.
    let model_hash = hash_file(&model_path).map_err(io)?;
    let mut raw_inputs = BTreeMap::new();
    raw_inputs.insert("session.toml".to_string(), hash_file(&session_path).map_err(io)?);
    raw_inputs.insert(
        session.joints.path.clone(),
        hash_file(&session_dir.join(&session.joints.path)).map_err(io)?,
    );
    raw_inputs.insert(
        session.tracker.path.clone(),
        hash_file(&session_dir.join(&session.tracker.path)).map_err(io)?,
    );
    // --from: the named stage and everything downstream of it.
    let forced: BTreeSet<String> = match &opts.from {
        None => BTreeSet::new(),
        Some(name) => {
            let roots: Vec<&Instance> = instances
                .iter()
                .filter(|i| &i.stage == name || &i.name == name)
                .collect();
            if roots.is_empty() {
                let names: Vec<&str> = instances.iter().map(|i| i.stage.as_str()).collect();
                let hint = stages::did_you_mean(name, names)
                    .map(|s| format!(" (did you mean '{s}'?)"))
                    .unwrap_or_default();
                return Err(PipelineError::Spec(format!("--from {name}: no such stage{hint}")));
            }
            let mut set: BTreeSet<String> = roots.iter().map(|i| i.name.clone()).collect();
            let mut tables: BTreeSet<String> = roots.iter().flat_map(|i| i.writes.iter().cloned()).collect();
            for inst in &instances {
                if inst.uses.iter().any(|t| tables.contains(t)) {
                    set.insert(inst.name.clone());
                    tables.extend(inst.writes.iter().cloned());
                }
            }
            set
        }
    };
    let kinds = stages::kinds();
    let mut reports = Vec::new();
    let total = instances.len();
    for (done, inst) in instances.iter().enumerate() {
        progress(done, total, &inst.name);
        let kind = kinds
            .iter()
            .find(|k| k.name == inst.kind)
            .ok_or_else(|| PipelineError::Spec(format!("unknown kind {}", inst.kind)))?;
        let def_hash = inst.definition_hash();
        let mut inputs = BTreeMap::new();
        inputs.insert(format!("model:{}", session.model), model_hash.clone());
        if inst.kind == "ingest" {
            inputs.extend(raw_inputs.clone());
        }
        let mut missing_input = None;
        for t in &inst.uses {
            match hash_file(&out.join(format!("{t}.parquet"))) {
                Ok(h) => {
                    inputs.insert(t.clone(), h);
                }
                Err(_) => missing_input = Some(t.clone()),
            }
        }
        if let Some(t) = missing_input {
            return Err(PipelineError::Spec(format!(
                "stage '{}': input table '{t}' is missing from {} (its writer did not run?)",
                inst.name,
                out.display()
            )));
        }
        let reason = if opts.force {
            Some("--force".to_string())
        } else if forced.contains(&inst.name) {
            Some(format!("--from {}", opts.from.clone().unwrap_or_default()))
        } else {
            lk.stale_reason(&inst.name, &def_hash, &inputs, &out)
        };
        let Some(reason) = reason else {
            if opts.quiet_stages {
                tracing::debug!("skip {} unchanged", inst.name);
            } else {
                tracing::info!(
                    "skip {:<40} unchanged (definition, params, inputs and outputs match the lock)",
                    inst.name
                );
            }
            if let Some(obs) = observer.as_mut() {
                for (i, name) in inst.writes.iter().enumerate() {
                    let declared = kind
                        .writes
                        .get(i)
                        .copied()
                        .unwrap_or(name.as_str())
                        .trim_end_matches('…');
                    let df = table::read_table(&out.join(format!("{name}.parquet")))?;
                    obs(declared, name, &df, &model);
                }
            }
            reports.push(StageReport {
                instance: inst.name.clone(),
                ran: false,
                reason: "unchanged".into(),
                seconds: 0.0,
            });
            continue;
        };
        if opts.quiet_stages {
            tracing::debug!("run  {} {reason}", inst.name);
        } else {
            tracing::info!("run  {:<40} {reason}", inst.name);
        }
        let t0 = Instant::now();
        let mut tables: Tables = BTreeMap::new();
        for t in &inst.uses {
            tables.insert(t.clone(), table::read_table(&out.join(format!("{t}.parquet")))?);
        }
        let ctx = StageCtx {
            session_dir: session_dir.clone(),
            session: &session,
            model: &model,
            uses: inst.uses.clone(),
            writes: inst.writes.clone(),
        };
        let produced =
            (kind.run)(&ctx, &tables, &Params(&inst.params)).map_err(|source| PipelineError::Stage {
                stage: inst.name.clone(),
                source: Box::new(source),
            })?;
        drop(tables);
        let mut outputs = BTreeMap::new();
        for (i, name) in inst.writes.iter().enumerate() {
            let mut df = produced.get(name).cloned().ok_or_else(|| PipelineError::Stage {
                stage: inst.name.clone(),
                source: Box::new(stages::StageError::Other(format!("did not produce '{name}'"))),
            })?;
            let declared = kind.writes.get(i).copied().unwrap_or(name.as_str());
            let declared = declared.trim_end_matches('…');
            let sch = schema::get(schema::schema_of_output(declared)).map_err(|e| io(e.to_string()))?;
            let file = out.join(format!("{name}.parquet"));
            table::validate(&df, sch, model.n_joints(), &file)?;
            table::write_table(&mut df, &file, sch, model.n_joints())?;
            outputs.insert(name.clone(), hash_file(&file).map_err(io)?);
            if let Some(obs) = observer.as_mut() {
                obs(declared, name, &df, &model);
            }
        }
        let secs = t0.elapsed().as_secs_f64();
        lk.entries.insert(
            inst.name.clone(),
            LockEntry {
                kind: inst.kind.clone(),
                definition: def_hash,
                params: inst.params.clone(),
                inputs,
                outputs,
                poecal_version: env!("CARGO_PKG_VERSION").to_string(),
            },
        );
        lk.save(&lock_path).map_err(io)?;
        reports.push(StageReport {
            instance: inst.name.clone(),
            ran: true,
            reason,
            seconds: secs,
        });
    }
    progress(total, total, "");
    // Entries of stages no longer in the pipeline are dropped from the lock.
    let names: BTreeSet<&str> = instances.iter().map(|i| i.name.as_str()).collect();
    let before = lk.entries.len();
    lk.entries.retain(|k, _| names.contains(k.as_str()));
    if lk.entries.len() != before {
        lk.save(&lock_path).map_err(io)?;
    }
    let mut defs: Vec<String> = instances
        .iter()
        .map(|i| format!("{}={}", i.name, i.definition_hash()))
        .collect();
    defs.sort();
    Ok(RunReport {
        pipeline_hash: format!(
            "{:016x}",
            lock::fnv1a(defs.join(";").as_bytes(), lock::FNV_OFFSET)
        ),
        pipeline: p.name.clone(),
        out,
        stages: reports,
    })
}
