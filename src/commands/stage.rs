//! The single-stage commands: `fk`, `calibrate`, `select`, `ingest`, `poses`. Each reads its
//! input files, runs the stage kind through [`poecal::stages::run_kind`] — the same code the
//! pipeline runs — and writes the outputs asked for.

use super::load_model;
use crate::cli::{CalibrateArgs, FkArgs, IngestArgs, PosesArgs, SelectArgs};
use anyhow::{Context, Result};
use poecal::ingest::Session;
use poecal::stages::calibrate::Calibrate;
use poecal::stages::fk_nominal::{FkNominal, FkNominalParams};
use poecal::stages::ingest::{Ingest, IngestParams};
use poecal::stages::poses::Poses;
use poecal::stages::select::Select;
use poecal::stages::{Outputs, SessionCtx, StageCtx, StageKind, run_kind, run_kind_owned};
use poecal::table::{self, codec};
use poecal::{catalog, schema};
use std::path::Path;

/// Writes output `role` of kind `K` to `path` (validated against the port's schema).
fn write_output<K: StageKind>(out: &mut Outputs, role: &str, path: &Path, n_joints: usize) -> Result<()> {
    let port = K::OUTPUTS
        .iter()
        .find(|p| p.role == role)
        .with_context(|| format!("stage kind {} has no output {role}", K::NAME))?;
    // A family output is written as the member the kind named.
    let name = out.schema_of(role).unwrap_or(port.schema);
    let mut df = out
        .take(role)
        .with_context(|| format!("stage kind {} did not produce {role}", K::NAME))?;
    let sch = schema::get(name)?;
    table::validate(&df, sch, n_joints, path)?;
    table::write_table(&mut df, path, sch, n_joints)?;
    Ok(())
}

/// Writes the outputs `roles` of kind `K` to `DIR/<role>.parquet`, one thread per table
/// (a large table's Parquet encoding is partly serial); errors in role order.
fn write_outputs<K: StageKind>(out: &mut Outputs, roles: &[&str], dir: &Path, n_joints: usize) -> Result<()> {
    let mut jobs = Vec::new();
    for role in roles {
        let mut one = Outputs::new();
        let named = out.schema_of(role);
        if let Some(df) = out.take(role) {
            let role = port_role::<K>(role)?;
            one = match named {
                Some(s) => one.table_as(role, s, df),
                None => one.table(role, df),
            };
        }
        jobs.push((role, one));
    }
    let results: Vec<Result<()>> = std::thread::scope(|s| {
        let handles: Vec<_> = jobs
            .iter_mut()
            .map(|(role, one)| {
                let path = dir.join(format!("{role}.parquet"));
                s.spawn(move || write_output::<K>(one, role, &path, n_joints))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("writing a table panicked")))
            })
            .collect()
    });
    results.into_iter().collect()
}

/// The `&'static` role name of output `role` of kind `K`.
fn port_role<K: StageKind>(role: &str) -> Result<&'static str> {
    K::OUTPUTS
        .iter()
        .find(|p| p.role == role)
        .map(|p| p.role)
        .with_context(|| format!("stage kind {} has no output {role}", K::NAME))
}

/// An input table read from a file, for the stage context, with its schema: the one the file
/// records (its Parquet metadata), else `named` (a `--schema` flag), else None (the port's is
/// taken when it is bound).
fn read(path: &Path, named: Option<&str>) -> Result<(polars::prelude::DataFrame, Option<String>)> {
    let (df, recorded) = table::read_user_table_with_schema(path)?;
    match (recorded, named) {
        (Some(r), Some(n)) if r != n => anyhow::bail!(
            "{}: --schema {n}, but the file records table schema '{r}' (its Parquet metadata); drop --schema",
            path.display()
        ),
        (Some(r), _) => Ok((df, Some(r))),
        (None, Some(n)) => {
            schema::get(n).with_context(|| format!("--schema {n}"))?;
            Ok((df, Some(n.to_string())))
        }
        (None, None) => Ok((df, None)),
    }
}

fn session_dir(session: &Path) -> &Path {
    session
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

pub fn fk(a: FkArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    let (df, schema) = read(&a.joints, None)?;
    let ctx = StageCtx::new(FkNominal::NAME, &model, None).bind(
        "poses",
        a.joints.display().to_string(),
        df,
        schema,
    )?;
    let mut out = run_kind::<FkNominal>(&ctx, &FkNominalParams::default())?;
    write_output::<FkNominal>(&mut out, "fk", &a.out, model.n_joints())?;
    tracing::info!(
        "wrote the nominal FK of {} to {}",
        a.joints.display(),
        a.out.display()
    );
    Ok(())
}

pub fn calibrate(a: CalibrateArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    let params = a.params.into_params()?;
    let (df, schema) = read(&a.poses, a.schema.as_deref())?;
    // One port for poses or points: the table's recorded schema tells which; a file that
    // records none is read as the table the kind reads (6D kinds: measured_poses; point
    // kinds: measured_points).
    let assume = if params.measurement.is_6d() {
        "measured_poses"
    } else {
        "measured_points"
    };
    let ctx = StageCtx::new(Calibrate::NAME, &model, None).bind_assumed(
        "pool",
        a.poses.display().to_string(),
        df,
        schema,
        Some(assume),
    )?;
    let mut out = run_kind::<Calibrate>(&ctx, &params)
        .with_context(|| format!("calibrating {} from {}", a.model.display(), a.poses.display()))?;
    for line in &out.notes {
        println!("{line}");
    }
    let n = model.n_joints();
    let its = out
        .take("calibration_iterations")
        .context("no calibration_iterations")?;
    super::print_iterations(&codec::decode_iterations(
        &its,
        Path::new("calibration_iterations"),
    )?);
    let frames = out.take("calibrated_frames").context("no calibrated_frames")?;
    let mut calibrated = codec::decode_calibrated_frames(&model, &frames, Path::new("calibrated_frames"))?;
    if let Some(c) = out.take("compliance") {
        use codec::Table;
        let t = codec::columns::JointCompliance::decode(&c, n, Path::new("compliance"))?;
        calibrated = codec::compliance::with_joint_compliance(calibrated, &t, Path::new("compliance"))?;
    }
    catalog::atomic::write_text(&a.out_model, &calibrated.to_toml_string()?)?;
    let mut out = out.table("calibration_iterations", its);
    if let Some(p) = &a.iterations {
        write_output::<Calibrate>(&mut out, "calibration_iterations", p, n)?;
    }
    if let Some(p) = &a.parameters {
        write_output::<Calibrate>(&mut out, "parameters", p, n)?;
    }
    if let Some(p) = &a.out_markers {
        if !params.measurement.estimates_offsets() {
            anyhow::bail!(
                "--out-markers: measurement = {} estimates no marker offsets (markers does)",
                params.measurement
            );
        }
        write_output::<Calibrate>(&mut out, "calibrated_markers", p, n)?;
    }
    for (path, role, flag) in [
        (&a.covariance, "parameter_covariance", "--covariance"),
        (
            &a.cross_validation,
            "cross_validation",
            "--cross-validation (needs --cv-folds)",
        ),
        (
            &a.pose_weights,
            "pose_weights",
            "--pose-weights (needs --loss huber or cauchy)",
        ),
    ] {
        if let Some(p) = path {
            write_output::<Calibrate>(&mut out, role, p, n).with_context(|| flag.to_string())?;
        }
    }
    Ok(())
}

pub fn select(a: SelectArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    let mut params = a.params.into_params()?;
    // The command reports wall times (pipeline tables leave them null: they are not
    // deterministic).
    params.elapsed = true;
    let (df, schema) = read(&a.poses, a.schema.as_deref())?;
    let ctx =
        StageCtx::new(Select::NAME, &model, None).bind("pool", a.poses.display().to_string(), df, schema)?;
    let mut out =
        run_kind::<Select>(&ctx, &params).with_context(|| format!("selecting from {}", a.poses.display()))?;
    for line in &out.notes {
        println!("{line}");
    }
    let n = model.n_joints();
    write_output::<Select>(&mut out, "selection", &a.out_selection, n)?;
    if let Some(p) = &a.out_history {
        write_output::<Select>(&mut out, "selection_history", p, n)?;
    }
    Ok(())
}

pub fn ingest(a: IngestArgs) -> Result<()> {
    let Session { file: sf, model, .. } = Session::open(&a.session, true)?;
    let dir = session_dir(&a.session);
    let ctx = StageCtx::new(Ingest::NAME, &model, Some(SessionCtx { dir, file: &sf }));
    let mut out = run_kind::<Ingest>(&ctx, &IngestParams::default())?;
    let roles = ["joints", "tracker", "quarantine"];
    write_outputs::<Ingest>(&mut out, &roles, &a.out, model.n_joints())?;
    for line in &out.notes {
        println!("{line}");
    }
    Ok(())
}

pub fn poses(a: PosesArgs) -> Result<()> {
    let Session { file: sf, model, .. } = Session::open(&a.session, false)?;
    let dir = session_dir(&a.session);
    let params = a.params.into_params()?;
    let mut ctx = StageCtx::new(Poses::NAME, &model, Some(SessionCtx { dir, file: &sf }));
    let paths = ["joints", "tracker"].map(|role| a.dir.join(format!("{role}.parquet")));
    // Both files are checked by their guard children at once (each reads its file in a child
    // process), then read here one after the other.
    let checks: Vec<Result<()>> = std::thread::scope(|s| {
        let hs: Vec<_> = paths
            .iter()
            .map(|p| s.spawn(move || Ok(table::guard::check_user_table(p)?)))
            .collect();
        hs.into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("checking a table panicked")))
            })
            .collect()
    });
    for (role, (p, checked)) in ["joints", "tracker"].into_iter().zip(paths.iter().zip(checks)) {
        checked?;
        let (df, schema) = table::read_table_with_schema(p)?;
        ctx = ctx.bind(role, p.display().to_string(), df, schema)?;
    }
    let mut out = run_kind_owned::<Poses>(ctx, &params)?;
    for role in ["poses", "poses_quarantine"] {
        write_output::<Poses>(
            &mut out,
            role,
            &a.dir.join(format!("{role}.parquet")),
            model.n_joints(),
        )?;
    }
    for line in &out.notes {
        println!("{line}");
    }
    Ok(())
}
