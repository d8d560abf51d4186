//! `poecal run`: one pipeline on one session (with the Rerun recording and the end-of-run
//! summary), or a nightly fleet over a sessions root.

use crate::cli::RunArgs;
use anyhow::{Result, bail};
use poecal::catalog::RunFolder;
use poecal::fleet;
use poecal::pipeline::{self, RunOptions, RunReport};
use poecal::table::codec::{self, RunSummary, SessionStatus};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The bundled pipeline for what a session measured, when the default pipeline was asked
/// for: one point per pose (an SMR, one marker: `smr1` logs or a `[measurements]` table of
/// kind `point`) → `points`, motion-capture markers → `markers`, a `[sockets]` recording →
/// `sockets`; 6D sessions keep
/// `default`. A session that cannot be read is left to the run to report.
fn pipeline_for_session(pipeline: &Path, session: Option<&Path>) -> Option<(&'static str, &'static str)> {
    use poecal::ingest::table_session::TableKind;
    use poecal::ingest::{Sensor, SessionFile, SessionSource};
    if pipeline != Path::new("default") {
        return None;
    }
    let file = SessionFile::load(session?).ok()?;
    match file.source().ok()? {
        SessionSource::Table(t) if t.kind == TableKind::Point => Some(("points", "one point per pose")),
        SessionSource::Sockets(_) => Some(("sockets", "a ball in the sockets of a fixture (no tracker)")),
        SessionSource::Logs { tracker, .. } => match tracker.format {
            Sensor::Smr1 => Some(("points", "one SMR per pose")),
            Sensor::Markers => Some(("markers", "motion-capture markers")),
            Sensor::Tmac | Sensor::Smr3 => None,
        },
        _ => None,
    }
}

pub fn run_pipeline(mut a: RunArgs, quiet: bool) -> Result<()> {
    if let Some((name, what)) = pipeline_for_session(&a.pipeline, a.session.as_deref()) {
        tracing::info!(
            "the session measures {what}: running the bundled pipeline '{name}' (pipelines/{name}.toml), the default pipeline's stages for that measurement"
        );
        a.pipeline = PathBuf::from(name);
    }
    let (file, note) = crate::bundled::resolve_pipeline(&a.pipeline)?;
    if let Some(note) = note {
        tracing::info!("{note}");
    }
    a.pipeline = file;
    if let Some(root) = a.sessions.clone() {
        return run_fleet(&a, &root, quiet);
    }
    run_single(SingleRun::of(a), quiet).map(|_| ())
}

/// One pipeline run on one session: what `poecal run` (one session) and `poecal plan` run.
pub struct SingleRun {
    pub pipeline: PathBuf,
    pub opts: RunOptions,
    /// The Rerun sink (`--rerun`; None: OUT/recording.rrd with the `viewer` feature).
    pub rerun: Option<String>,
}

impl SingleRun {
    /// `poecal run`'s arguments for one session.
    fn of(a: RunArgs) -> SingleRun {
        let opts = RunOptions {
            out: a.out,
            force: a.force,
            from: a.from,
            set: a.set,
            session: a.session,
            quiet_stages: false,
            on_locked: match a.if_locked {
                fleet::IfLocked::Wait => pipeline::folder_lock::OnLocked::Wait,
                fleet::IfLocked::Skip => pipeline::folder_lock::OnLocked::Refuse,
            },
        };
        SingleRun {
            pipeline: a.pipeline,
            opts,
            rerun: a.rerun,
        }
    }
}

/// One pipeline on one session: the run, its summary, its report.
pub fn run_single(run: SingleRun, quiet: bool) -> Result<RunReport> {
    let t0 = Instant::now();
    // A progress bar across stage instances on a terminal (hidden for --quiet and pipes).
    let bar = if quiet || !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(0);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    };
    if !bar.is_hidden() {
        let _ = STAGE_BAR.set(bar.clone());
        poecal::progress::set_listener(inner_progress);
    }
    let mut progress = |done: usize, total: usize, name: &str| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(name.to_string());
        if let Ok(mut n) = STAGE_NAME.lock() {
            *n = name.to_string();
        }
    };
    let report = run_with_recording(&run, &mut progress)?;
    bar.finish_and_clear();
    let ran = report.stages.iter().filter(|s| s.ran).count();
    println!(
        "pipeline {}: {} stage instances, {} ran, {} skipped (unchanged) in {:.2} s; tables in {}",
        report.pipeline,
        report.stages.len(),
        ran,
        report.stages.len() - ran,
        t0.elapsed().as_secs_f64(),
        report.out.display()
    );
    print_summary(&report)?;
    println!("  report: {}", poecal::report::write_run(&report.out)?.display());
    Ok(report)
}

static STAGE_BAR: std::sync::OnceLock<indicatif::ProgressBar> = std::sync::OnceLock::new();
static STAGE_NAME: std::sync::Mutex<String> = std::sync::Mutex::new(String::new());

/// Progress inside a stage (GA generation, calibration iteration) as the bar's message:
/// `select — generation 120/200`.
fn inner_progress(what: &'static str, done: u64, total: u64) {
    if let (Some(bar), Ok(name)) = (STAGE_BAR.get(), STAGE_NAME.lock()) {
        bar.set_message(format!("{name} — {what} {done}/{total}"));
    }
}

/// The end-of-run summary, from the tables the pipeline declares: its `run_summary` and
/// `paper_table1` tables.
fn print_summary(report: &RunReport) -> Result<()> {
    let folder = RunFolder::at(&report.out);
    for name in report.tables_of("run_summary") {
        if let Some(df) = folder.read_opt(name) {
            print_run_summary(&RunSummary::decode(&df, &folder.table_path(name))?);
        }
    }
    for name in report.tables_of("cross_validation") {
        if let Some(df) = folder.read_opt(name) {
            print_cv_choice(&df, &folder.table_path(name))?;
        }
    }
    for name in report.tables_of("socket_verification") {
        if let Some(df) = folder.read_opt(name) {
            print_socket_verification(&df, &folder.table_path(name))?;
        }
    }
    for name in report.tables_of("socket_cross_validation") {
        if let Some(df) = folder.read_opt(name) {
            print_socket_cv(&df, &folder.table_path(name))?;
        }
    }
    for name in report.tables_of("paper_table1") {
        if let Some(df) = folder.read_opt(name) {
            let mut rows = codec::decode_table1(&df, &folder.table_path(name))?;
            if rows.iter().any(|r| r.label.starts_with("mean of")) {
                rows.retain(|r| r.label.starts_with("mean of"));
                println!("\n  {name} (means by calibration-set size):");
            } else {
                println!("\n  {name}:");
            }
            print_table1(&rows);
        }
    }
    Ok(())
}

/// A socket run's verification: per set and fixture position, the pooled consistency of
/// both models and the largest |distortion|.
fn print_socket_verification(df: &polars::prelude::DataFrame, path: &std::path::Path) -> Result<()> {
    use poecal::table::codec::{Table, columns::SocketVerification};
    let t = SocketVerification::decode(df, 0, path)?;
    let mut keys: Vec<(String, String)> = Vec::new();
    for k in 0..t.model.len() {
        let key = (t.set[k].clone(), t.fixture[k].clone());
        if !keys.contains(&key) {
            keys.push(key);
        }
    }
    println!(
        "  {:<12} {:<9} {:<10} {:>7} {:>18} {:>17}",
        "set", "fixture", "model", "configs", "consistency (mm)", "|distortion| (mm)"
    );
    for (set, fixture) in &keys {
        for model in ["nominal", "calibrated"] {
            let rows: Vec<usize> = (0..t.model.len())
                .filter(|&k| &t.set[k] == set && &t.fixture[k] == fixture && t.model[k] == model)
                .collect();
            let Some(&all) = rows.iter().find(|&&k| t.item[k] == "all") else {
                continue;
            };
            let dist = rows
                .iter()
                .filter(|&&k| t.metric[k] == "distortion")
                .map(|&k| t.value_m[k].abs())
                .fold(f64::NAN, f64::max);
            let dist = if dist.is_finite() {
                format!("{:.4}", dist * 1e3)
            } else {
                "-".into()
            };
            println!(
                "  {:<12} {:<9} {:<10} {:>7} {:>18.4} {:>17}",
                set,
                fixture,
                model,
                t.n[all],
                t.value_m[all] * 1e3,
                dist
            );
        }
    }
    Ok(())
}

/// The setting a socket calibration's cross-validation chose.
fn print_socket_cv(df: &polars::prelude::DataFrame, path: &std::path::Path) -> Result<()> {
    use poecal::table::codec::{Table, columns::SocketCrossValidation};
    let cv = SocketCrossValidation::decode(df, 0, path)?;
    let Some(k) = cv.chosen.iter().position(|c| *c) else {
        return Ok(());
    };
    let folds = cv.chosen.iter().filter(|c| **c).count();
    let settings = cv.fold.iter().filter(|f| **f == 1).count();
    println!(
        "  cross-validation: chose {} with λ = {:.3e}{} among {settings} settings ({folds} folds, held-out consistency {:.4} mm)",
        cv.candidate[k],
        cv.lambda[k],
        if cv.compliance[k] {
            " and joint compliance"
        } else {
            ""
        },
        cv.heldout_rms_m[k] * 1e3
    );
    Ok(())
}

fn print_run_summary(s: &RunSummary) {
    if let Some(n) = s.n_poses {
        println!(
            "  poses: {n} found, {} dwells quarantined, {} rows quarantined at ingest",
            s.n_dwells_quarantined.unwrap_or(0),
            s.n_rows_quarantined_ingest.unwrap_or(0)
        );
    }
    if let Some(rms) = s.registration_rms_m {
        println!(
            "  registration residual (nominal FK vs measured, RMS): {:.3} mm",
            rms * 1e3
        );
    }
    if let (Some(n), Some(v)) = (s.n_selected, s.index_value) {
        // Six decimals, or three significant digits below 1e-3 (an index of many columns).
        let v = if v.abs() >= 1e-3 || v == 0.0 {
            format!("{v:.6}")
        } else {
            format!("{v:.3e}")
        };
        println!(
            "  selection: {n} poses, {} = {v}",
            s.index.as_deref().unwrap_or("")
        );
    }
    let sets = [("calibration", s.calibration), ("verification", s.verification)];
    if sets.iter().any(|x| x.1.is_some()) {
        println!(
            "  {:<13} {:<11} {:>5} {:>12} {:>13}",
            "set", "model", "poses", "ΔP mean (mm)", "ΔR mean (rad)"
        );
    }
    for (set, ba) in sets {
        let Some(ba) = ba else { continue };
        let levels = [
            ("nominal", Some(ba.before)),
            ("frames only", ba.frames_only),
            ("calibrated", Some(ba.after)),
        ];
        for (model, d) in levels.into_iter().filter_map(|(m, d)| d.map(|d| (m, d))) {
            // A point or marker kind measures no orientation: "-" rather than NaN.
            let dr = if d.mean_rot_rad.is_finite() {
                format!("{:.6}", d.mean_rot_rad)
            } else {
                "-".into()
            };
            println!(
                "  {:<13} {:<11} {:>5} {:>12.4} {:>13}",
                set,
                model,
                ba.n_poses,
                d.mean_pos_m * 1e3,
                dr
            );
        }
    }
    if let Some(b) = s.verification_error_bar {
        println!(
            "  error bar: predicted σ_P {:.4} mm on average; {:.1} % of the verification errors within 2σ_P",
            b.mean_pos_std_m * 1e3,
            b.within_2sigma * 100.0
        );
    }
}

/// The setting cross-validation chose: its candidate, λ and mean held-out ΔP over every
/// held-out pose of its folds.
fn print_cv_choice(df: &polars::prelude::DataFrame, path: &std::path::Path) -> Result<()> {
    use poecal::table::codec::{Table, columns::CrossValidation};
    let cv = CrossValidation::decode(df, 0, path)?;
    let (cand, lambda, test) = (&cv.candidate, &cv.lambda, &cv.test_mean_pos_err_m);
    let (n_test, repeat) = (&cv.n_test, &cv.repeat);
    let rows: Vec<usize> = (0..cv.chosen.len()).filter(|&i| cv.chosen[i]).collect();
    if let Some(&i) = rows.first() {
        // Pooled over every held-out pose, as calibrate's own summary line says it.
        let poses: i64 = rows.iter().map(|&k| n_test[k]).sum();
        let mean = rows.iter().map(|&k| test[k] * n_test[k] as f64).sum::<f64>() / poses.max(1) as f64;
        let repeats = rows.iter().map(|&k| repeat[k]).max().unwrap_or(1).max(1) as usize;
        let folds = if repeats > 1 {
            format!("{} folds × {repeats} repeats", rows.len() / repeats)
        } else {
            format!("{} folds", rows.len())
        };
        let l = if lambda[i] == 0.0 {
            "0".to_string()
        } else {
            format!("{:.2e}", lambda[i])
        };
        println!(
            "  cross-validation: chose {} with λ = {l} ({folds}, held-out ΔP {:.4} mm)",
            cand[i],
            mean * 1e3
        );
        print_compliance_choice(&cv, cand[i].ends_with("+compliance"));
    }
    Ok(())
}

/// Whether cross-validation kept joint compliance, with the lowest pooled held-out ΔP of
/// the settings with and without it (nothing when no setting had compliance).
fn print_compliance_choice(cv: &poecal::table::codec::columns::CrossValidation, kept: bool) {
    let mut pooled: std::collections::BTreeMap<(String, u64), (f64, i64)> = Default::default();
    for k in 0..cv.candidate.len() {
        let e = pooled
            .entry((cv.candidate[k].clone(), cv.lambda[k].to_bits()))
            .or_default();
        e.0 += cv.test_mean_pos_err_m[k] * cv.n_test[k] as f64;
        e.1 += cv.n_test[k];
    }
    let best = |with: bool| {
        pooled
            .iter()
            .filter(|((c, _), _)| c.ends_with("+compliance") == with)
            .map(|(_, (sum, n))| sum / (*n).max(1) as f64)
            .filter(|x| x.is_finite())
            .fold(f64::INFINITY, f64::min)
    };
    let with = best(true);
    if with.is_infinite() {
        return;
    }
    println!(
        "  joint compliance: {} (held-out ΔP {:.4} mm with it, {:.4} mm without)",
        if kept { "kept" } else { "not kept" },
        with * 1e3,
        best(false) * 1e3
    );
}

fn print_table1(rows: &[codec::Table1Row]) {
    println!(
        "  {:<20} {:>5} | {:>14} {:>15} | {:>14} {:>15}",
        "type", "poses", "cal ΔP (mm)", "cal ΔR (rad)", "ver ΔP (mm)", "ver ΔR (rad)"
    );
    for r in rows {
        println!(
            "  {:<20} {:>5} | {:>14.4} {:>15.6} | {:>14.4} {:>15.6}",
            r.label,
            r.n_calibration_poses,
            r.calibration_pos_err_m * 1e3,
            r.calibration_rot_err_rad,
            r.verification_pos_err_m * 1e3,
            r.verification_rot_err_rad
        );
    }
}

fn run_fleet(a: &RunArgs, root: &Path, quiet: bool) -> Result<()> {
    if !root.is_dir() {
        bail!(
            "{}: no such folder (--sessions names the folder whose subfolders hold session.toml files)",
            root.display()
        );
    }
    let name = pipeline::load(&a.pipeline, &a.set)?.0.name;
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("out").join(&name));
    let opts = fleet::FleetOptions {
        out: out.clone(),
        jobs: a
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)),
        shard: a.shard.as_deref().map(fleet::parse_shard).transpose()?,
        force: a.force,
        set: a.set.clone(),
        if_locked: a.if_locked,
    };
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let bar = if quiet || !tty {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(0)
    };
    let t0 = Instant::now();
    let outcomes = fleet::run_fleet(&a.pipeline, root, &opts, &|done, total, o| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        let line = format!(
            "{:<8} {:<40} {:.2} s  {}",
            o.row.status,
            o.session.key(),
            o.row.wall_s,
            o.row.reason
        );
        if quiet {
            if o.row.status == SessionStatus::Failed {
                eprintln!("{line}");
            }
        } else if tty {
            bar.println(line);
        } else {
            println!("{line}");
        }
    })?;
    bar.finish_and_clear();
    let count = |s: SessionStatus| outcomes.iter().filter(|o| o.row.status == s).count();
    println!(
        "nightly {}: {} sessions{}: {} ok, {} skipped, {} failed{} in {:.2} s; dataset in {}",
        name,
        outcomes.len(),
        a.shard
            .as_deref()
            .map(|s| format!(" (shard {s})"))
            .unwrap_or_default(),
        count(SessionStatus::Ok),
        count(SessionStatus::Skipped),
        count(SessionStatus::Failed),
        // Sessions another run held (--if-locked skip).
        match count(SessionStatus::Busy) {
            0 => String::new(),
            b => format!(", {b} busy (left to the run holding them)"),
        },
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    println!("report: {}", poecal::report::write_fleet(&out)?.display());
    let failed = count(SessionStatus::Failed);
    if failed > 0 {
        bail!(
            "{failed} of {} sessions failed (see the sessions table)",
            outcomes.len()
        );
    }
    Ok(())
}

/// Runs the pipeline, streaming every table to Rerun when built with `viewer`.
#[cfg(feature = "viewer")]
fn run_with_recording(run: &SingleRun, progress: &mut dyn FnMut(usize, usize, &str)) -> Result<RunReport> {
    let opts = &run.opts;
    use poecal::viewer::{Sink, Viewer};
    let name = pipeline::load(&run.pipeline, &opts.set)?.0.name;
    let out = opts
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&name));
    let sink: Sink = match run.rerun.as_deref() {
        None => Sink::Save(RunFolder::at(&out).file("recording.rrd")),
        Some(s) => s.parse()?,
    };
    // The recording is opened with the first table, so that a pipeline rejected before any
    // stage runs leaves no output folder behind.
    let mut viewer: Option<Viewer> = None;
    let t0 = Instant::now();
    let mut failure: Option<anyhow::Error> = None;
    let app = format!("poecal-{name}");
    let mut observer = |schema: &str,
                        role: &str,
                        table: &str,
                        family: Option<&str>,
                        df: &polars::prelude::DataFrame,
                        model: &poecal::model::Model| {
        if failure.is_some() || sink == Sink::Off {
            return;
        }
        if viewer.is_none() {
            match Viewer::new(&sink, &app) {
                Ok(v) => viewer = v,
                Err(e) => {
                    failure = Some(anyhow::anyhow!("opening the recording: {e}"));
                    return;
                }
            }
        }
        if let Some(v) = &viewer
            && let Err(e) = v.on_table(schema, role, table, family, df, model)
        {
            failure.get_or_insert_with(|| anyhow::anyhow!("recording table {table}: {e}"));
        }
    };
    let report = pipeline::run_observed(&run.pipeline, opts, progress, Some(&mut observer))?;
    if let Some(e) = failure {
        return Err(e);
    }
    if let Some(v) = viewer {
        let ran = report.stages.iter().filter(|s| s.ran).count();
        v.log_text(&format!(
            "pipeline {}: {} stage instances, {ran} ran",
            report.pipeline,
            report.stages.len()
        ))?;
        v.finish()?;
        tracing::info!(
            "recording ({:?}) took {:.3} s of the run",
            sink,
            t0.elapsed().as_secs_f64()
        );
    }
    Ok(report)
}

/// Runs the pipeline (this build has no `viewer` feature: `--rerun` other than off is an error).
#[cfg(not(feature = "viewer"))]
fn run_with_recording(run: &SingleRun, progress: &mut dyn FnMut(usize, usize, &str)) -> Result<RunReport> {
    let opts = &run.opts;
    if let Some(s) = run.rerun.as_deref().filter(|s| *s != "off") {
        bail!(
            "--rerun {s}: this poecal was built without the `viewer` feature (cargo build --release --features viewer)"
        );
    }
    Ok(pipeline::run_observed(&run.pipeline, opts, progress, None)?)
}
