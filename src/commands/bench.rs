//! `poecal bench …`: benchmarks that print comparisons measured in the same run. They use
//! the repository's bundled model, session and pipelines (run them from the repository root,
//! or pass `--model`).

use super::{load_model, timed_child};
use crate::cli::{BenchFleetArgs, BenchIngestArgs, BenchPlanArgs};
use anyhow::{Context, Result};
use poecal::catalog;
use poecal::ingest::SessionFile;
use poecal::measurement::{Estimate, Measure, MeasurementKind, Shape};
use poecal::sim::session::{self, SessionConfig};
use std::path::Path;
use std::time::Instant;

pub(super) fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// The bundled session's file with its logs and model replaced: the template of the
/// benchmarks' generated sessions.
pub(super) fn session_file(model: &Path, robot: &str, date: &str) -> Result<String> {
    let tpl = Path::new("datasets/pa10-sim/session.toml");
    let mut sf = SessionFile::load(tpl).context("the benchmarks run from the repository root")?;
    sf.model = std::fs::canonicalize(model)
        .with_context(|| format!("locating {}", model.display()))?
        .display()
        .to_string();
    sf.robot = robot.to_string();
    sf.recorded_at = date.to_string();
    Ok(toml::to_string(&sf)?)
}

/// The estimate and measure of a kind for the benchmark: an SMR 80 mm off the flange axis
/// (`point`), three markers (`markers`), the nominal tool frame otherwise.
pub(super) fn kind_setup(model: &poecal::model::Model, kind: MeasurementKind) -> (Estimate, Measure) {
    let mut est = Estimate::of(model);
    let n = model.n_joints();
    let mm = |x: f64, y: f64, z: f64| nalgebra::Vector3::new(x, y, z) * 1e-3;
    let k = match (kind.shape(), kind.estimates_offsets()) {
        (Shape::Points, true) => {
            est.offsets = vec![mm(60.0, 0.0, 10.0), mm(-30.0, 52.0, 10.0), mm(-30.0, -52.0, 30.0)];
            3
        }
        (Shape::Points, false) => {
            est.model.frames[n] =
                est.model.frames[n] * poecal::lie::Se3::from_translation(mm(80.0, 0.0, 20.0));
            1
        }
        (Shape::Poses, _) => 0,
    };
    (est, Measure::new(kind, k))
}

/// Writes a simulated session's logs and session file into `dir`; returns the CSV bytes.
fn write_session(s: &session::Session, dir: &Path, session_toml: &str) -> Result<usize> {
    let mut csv_bytes = 0;
    for (name, body) in poecal::sim::files::render(s)? {
        if name == "joints.csv" || name == "tracker.csv" {
            csv_bytes += body.len();
            catalog::atomic::write_text(&dir.join(name), &body)?;
        }
    }
    catalog::atomic::write_text(&dir.join("session.toml"), session_toml)?;
    Ok(csv_bytes)
}

pub fn ingest(a: BenchIngestArgs) -> Result<()> {
    let model_path = Path::new("datasets/models/pa10.toml");
    let nominal = load_model(model_path)?;
    // About 3.3 s per pose (2 s dwell on average + the move).
    let n_poses = ((a.duration_s / 3.3).round() as usize).max(2);
    let cfg = SessionConfig {
        seed: 7,
        n_poses,
        joint_rate_hz: a.rate_hz,
        tracker_rate_hz: a.rate_hz,
        ..SessionConfig::default()
    };
    let dir = &a.dir;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let t0 = Instant::now();
    let s = session::simulate(&nominal, &cfg)?;
    let csv_bytes = write_session(&s, dir, &session_file(model_path, "pa10-sim-01", "2026-12-14")?)?;
    let t_sim = t0.elapsed().as_secs_f64();
    println!(
        "bench ingest: simulated {:.0} s session, {} dwells, joint log and tracker at {} Hz: {} + {} rows, {:.1} MB of CSV ({:.1} s to generate)",
        *s.joint_t_ns.last().unwrap_or(&0) as f64 * 1e-9,
        s.dwells.len(),
        a.rate_hz,
        s.joint_t_ns.len(),
        s.tracker.len(),
        csv_bytes as f64 / 1e6,
        t_sim
    );
    drop(s);
    if a.format == "mcap" {
        return super::bench_bag::csv_vs_bag(dir, &nominal, a.keep, a.rounds);
    }
    let session = dir.join("session.toml").display().to_string();
    let out = dir.join("tables").display().to_string();
    let (t_ing, o1, m1) = timed_child(&["ingest", "--session", &session, "--out", &out])?;
    let (t_pos, o2, m2) = timed_child(&["poses", "--session", &session, "--dir", &out])?;
    print!("{o1}{o2}");
    let mb = |kb: Option<u64>| kb.map_or("n/a".to_string(), |k| format!("{:.0} MB", k as f64 / 1024.0));
    println!("  stage    wall s   throughput       peak RSS");
    println!(
        "  ingest   {:>6.2}   {:>7.1} MB/s CSV   {}",
        t_ing,
        csv_bytes as f64 / 1e6 / t_ing,
        mb(m1)
    );
    println!("  poses    {:>6.2}   {:>15}   {}", t_pos, "", mb(m2));
    println!(
        "  total    {:>6.2}   {:>7.1} MB/s CSV",
        t_ing + t_pos,
        csv_bytes as f64 / 1e6 / (t_ing + t_pos)
    );
    let (t_copy, t_read) =
        super::bench_copy::bare_copy(dir, &["joints.csv", "tracker.csv"], &dir.join("copy"))?;
    println!(
        "  bare polars CSV → Parquet copy of the same two files (Snappy, in process): {t_copy:.2} s (reading {t_read:.2} s)"
    );
    println!(
        "  ratio ingest / copy: {:.2} (target ≤ 1.2); poses {} 1 s",
        t_ing / t_copy,
        if t_pos <= 1.0 { "≤" } else { ">" }
    );
    if !a.keep {
        let _ = std::fs::remove_dir_all(dir);
    }
    Ok(())
}

pub fn fleet(a: BenchFleetArgs) -> Result<()> {
    let model_path = Path::new("datasets/models/pa10.toml");
    let nominal = load_model(model_path)?;
    let (dir, n) = (&a.dir, a.robots * a.days);
    let _ = std::fs::remove_dir_all(dir);
    let root = dir.join("sessions");
    let t0 = Instant::now();
    for r in 0..a.robots {
        for d in 0..a.days {
            let (robot, date) = (format!("pa10-{:02}", r + 1), format!("2026-11-{:02}", d + 1));
            let sdir = root
                .join(format!("robot={robot}"))
                .join(format!("date={date}"))
                .join("session=a");
            let cfg = SessionConfig {
                seed: 10_000 + (r * 100 + d) as u64,
                robot_seed: Some(r as u64 + 1),
                n_poses: a.poses,
                joint_rate_hz: 20.0,
                tracker_rate_hz: 10.0,
                dwell_s: [1.0, 2.0],
                ..SessionConfig::default()
            };
            let s = session::simulate(&nominal, &cfg)?;
            std::fs::create_dir_all(&sdir)?;
            write_session(&s, &sdir, &session_file(model_path, &robot, &date)?)?;
        }
    }
    println!(
        "bench fleet: {} robots × {} days = {n} sessions of {} dwells ({:.1} s to simulate)",
        a.robots,
        a.days,
        a.poses,
        t0.elapsed().as_secs_f64()
    );
    let run = |out: &Path, jobs: usize| -> Result<f64> {
        let (root, out) = (root.display().to_string(), out.display().to_string());
        let args = [
            "run",
            "pipelines/nightly.toml",
            "--sessions",
            &root,
            "--out",
            &out,
            "--jobs",
            &jobs.to_string(),
            "-q",
        ];
        let (t, o, _) = timed_child(&args)?;
        print!(
            "  {}",
            o.lines().last().map(|l| format!("{l}\n")).unwrap_or_default()
        );
        Ok(t)
    };
    let t2 = run(&dir.join("out-jobs2"), 2)?;
    println!(
        "  first full run, --jobs 2: {t2:.2} s ({:.0} sessions/min)",
        n as f64 / t2 * 60.0
    );
    let tr = run(&dir.join("out-jobs2"), 2)?;
    println!(
        "  no-change rerun:          {tr:.3} s ({:.1} ms per session)",
        tr * 1e3 / n as f64
    );
    let t1 = run(&dir.join("out-jobs1"), 1)?;
    println!(
        "  first full run, --jobs 1: {t1:.2} s ({:.0} sessions/min); speed-up with 2 jobs: {:.2}x",
        n as f64 / t1 * 60.0,
        t1 / t2
    );
    if !a.keep {
        let _ = std::fs::remove_dir_all(dir);
    }
    Ok(())
}

/// Times one closure `repeats` times: (min s, median s, last result).
fn timed<T>(repeats: usize, mut f: impl FnMut() -> Result<T>) -> Result<(f64, f64, T)> {
    let mut times = Vec::with_capacity(repeats);
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        last = Some(f()?);
        times.push(t.elapsed().as_secs_f64());
    }
    let min = times.iter().cloned().fold(f64::INFINITY, f64::min);
    Ok((min, median(&mut times), last.context("no repetition ran")?))
}

pub fn plan(a: BenchPlanArgs) -> Result<()> {
    use poecal::stages::{
        SessionCtx, StageCtx, plan_order, plan_pool, plan_uncertainty, run_kind, select as sel,
    };
    let sf = SessionFile::load(&a.session)?;
    let dir = a.session.parent().unwrap_or(Path::new("."));
    let model = load_model(&dir.join(&sf.model))?;
    let session = Some(SessionCtx { dir, file: &sf });
    println!(
        "bench plan: {} in {}, {} accepted candidates, L = {}, the paper's GA on O2, {} threads, {} repeats",
        model.name,
        a.session.display(),
        a.candidates,
        a.poses_per_set,
        rayon::current_num_threads(),
        a.repeats
    );
    let pool_p = plan_pool::PlanPoolParams {
        candidates: a.candidates,
        ..Default::default()
    };
    let (t_pool, m_pool, mut out) = timed(a.repeats, || {
        Ok(run_kind::<plan_pool::PlanPool>(
            &StageCtx::new("plan_pool", &model, session),
            &pool_p,
        )?)
    })?;
    let pool = out.take("pool").context("no pool")?;
    let sel_p = sel::SelectParams {
        strategy: poecal::select::Strategy::Ga,
        poses_per_set: a.poses_per_set,
        ..Default::default()
    };
    let ctx = StageCtx::new("select", &model, session).with_input("pool", "pool", pool.clone());
    let (t_sel, m_sel, mut out) = timed(a.repeats, || Ok(run_kind::<sel::Select>(&ctx, &sel_p)?))?;
    let selection = out.take("selection").context("no selection")?;
    let ctx = StageCtx::new("plan_order", &model, session)
        .with_input("pool", "pool", pool.clone())
        .with_input("selection", "selection", selection.clone());
    let (t_ord, m_ord, _) = timed(a.repeats, || {
        Ok(run_kind::<plan_order::PlanOrder>(&ctx, &Default::default())?)
    })?;
    let (t_unc, m_unc, _) = timed(a.repeats, || {
        Ok(run_kind::<plan_uncertainty::PlanUncertainty>(
            &ctx,
            &Default::default(),
        )?)
    })?;
    println!("  stage              min ms   median ms");
    for (name, t, m) in [
        ("pool (sample + check)", t_pool, m_pool),
        ("select (GA)", t_sel, m_sel),
        ("order (NN + 2-opt)", t_ord, m_ord),
        ("uncertainty", t_unc, m_unc),
    ] {
        println!("  {name:<22} {:>8.1} {:>10.1}", t * 1e3, m * 1e3);
    }
    let (tmin, tmed) = (t_pool + t_sel + t_ord, m_pool + m_sel + m_ord);
    println!(
        "  plan (pool + select + order): {:.1} ms min, {:.1} ms median ({} 1 s); with the uncertainty {:.1} ms",
        tmin * 1e3,
        tmed * 1e3,
        if tmed < 1.0 { "under" } else { "NOT under" },
        (tmed + m_unc) * 1e3
    );
    Ok(())
}
