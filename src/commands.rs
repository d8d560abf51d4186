//! Subcommand implementations: validated arguments in, library calls, files and reports out.

use crate::cli::{
    BenchWhat, CalibrateArgs, Cli, Command, FkArgs, IngestArgs, PosesArgs, RoundtripArgs, RunArgs,
    SelectArgs, SimulateArgs,
};
use anyhow::{Context, Result, bail};
use poecal::identification::{self, CalibOptions, DeviationSummary, Measurement};
use poecal::model::Model;
use poecal::observability::{ColumnScaling, Index, InfoPool, Workspace};
use poecal::select::{self, Selector, ga::Ga};
use poecal::{schema, sim, table};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run(a) => run_pipeline(a, cli.quiet),
        Command::Stages => {
            for k in poecal::stages::kinds() {
                println!("{:<12} {}", k.name, k.summary);
                println!(
                    "  uses:   {}",
                    if k.uses.is_empty() {
                        "(session files)".to_string()
                    } else {
                        k.uses.join(", ")
                    }
                );
                println!("  writes: {}", k.writes.join(", "));
                for (name, default, meaning) in k.params {
                    println!("  param {name} = {default}: {meaning}");
                }
                println!();
            }
            Ok(())
        }
        Command::Tables { dir } => list_tables(&dir),
        Command::Roundtrip(a) => roundtrip(a),
        Command::Fk(a) => fk(a),
        Command::Simulate(a) => simulate(a),
        Command::Ingest(a) => ingest_cmd(a).map(|_| ()),
        Command::Poses(a) => poses_cmd(a).map(|_| ()),
        Command::Calibrate(a) => calibrate(a),
        Command::Select(a) => select_cmd(a),
        Command::Bench(b) => match b.what {
            BenchWhat::Fleet {
                robots,
                days,
                poses,
                dir,
                keep,
            } => bench_fleet(robots, days, poses, &dir, keep),
            BenchWhat::Ingest {
                duration_s,
                rate_hz,
                dir,
                keep,
            } => bench_ingest(duration_s, rate_hz, &dir, keep),
            BenchWhat::Select {
                pool,
                poses_per_set,
                repeats,
                random_sets,
                seed,
                model,
                only,
            } => bench_select(
                &model,
                pool,
                poses_per_set,
                repeats.max(1),
                random_sets,
                seed,
                &only,
            ),
        },
        Command::Schema { table } => {
            match table {
                Some(t) => print!("{}", schema::get(&t)?.describe()),
                None => {
                    for t in schema::table_names() {
                        println!("{}", schema::get(t)?.describe());
                    }
                }
            }
            Ok(())
        }
    }
}

fn load_model(path: &Path) -> Result<Model> {
    Ok(Model::from_toml_file(path)?)
}

fn fk(a: FkArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    let (ids, qs) = table::read_joint_poses(&a.joints, model.n_joints())?;
    let poses: Vec<_> = qs.iter().map(|q| model.fk_unchecked(q).end).collect();
    let mut df = table::poses_frame(&ids, &qs, &poses)?;
    table::write_table(&mut df, &a.out, schema::get("fk_poses")?, model.n_joints())?;
    tracing::info!("wrote {} poses to {}", ids.len(), a.out.display());
    Ok(())
}

fn print_iterations(its: &[identification::IterationRecord]) {
    println!("  iter   ΔP mean (mm)   ΔP max (mm)   ΔR mean (rad)   ΔR max (rad)   cond(K)");
    for r in its {
        println!(
            "  {:>4}   {:>12.6}   {:>11.6}   {:>13.3e}   {:>12.3e}   {:>7.1}",
            r.iteration,
            r.summary.mean_pos_m * 1e3,
            r.summary.max_pos_m * 1e3,
            r.summary.mean_rot_rad,
            r.summary.max_rot_rad,
            r.condition_number
        );
    }
}

fn calibrate(a: CalibrateArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    let poses = table::read_measured_poses(&a.poses, model.n_joints())?;
    let opts = CalibOptions {
        tolerance: a.tolerance,
        max_iterations: a.max_iterations,
        weight_position: a.weight_position,
        weight_orientation: a.weight_orientation,
        ..CalibOptions::default()
    };
    if !(opts.weight_position > 0.0 && opts.weight_orientation > 0.0) {
        bail!("--weight-position and --weight-orientation must be positive");
    }
    let cal = identification::calibrate(&model, &poses, &opts)
        .with_context(|| format!("calibrating {} from {}", a.model.display(), a.poses.display()))?;
    println!(
        "calibrated {} from {} poses: rank {}/{}, {} iterations{}",
        model.name,
        poses.len(),
        cal.rank,
        cal.n_params,
        cal.iterations.len() - 1,
        if cal.converged {
            ""
        } else {
            " (max iterations reached)"
        }
    );
    print_iterations(&cal.iterations);
    let mut out = cal.model.clone();
    out.name = format!("{}-calibrated", model.name);
    table::write_text_atomic(&a.out_model, &out.to_toml_string())?;
    if let Some(p) = &a.iterations {
        let mut df = table::iterations_frame(&cal.iterations)?;
        table::write_table(
            &mut df,
            p,
            schema::get("calibration_iterations")?,
            model.n_joints(),
        )?;
    }
    if let Some(p) = &a.parameters {
        let mut df = table::parameters_frame(&cal.parameters)?;
        table::write_table(&mut df, p, schema::get("parameters")?, model.n_joints())?;
    }
    Ok(())
}

fn roundtrip(a: RoundtripArgs) -> Result<()> {
    let nominal = load_model(&a.model)?;
    if a.poses == 0 || a.verify == 0 {
        bail!("--poses and --verify must be at least 1");
    }
    let mut rng = ChaCha8Rng::seed_from_u64(a.seed);
    let profile = sim::ErrorProfile {
        trans_std_m: a.frame_error_m,
        rot_std_rad: a.frame_error_rad,
    };
    let actual = sim::perturb_model(&nominal, &mut rng, &profile);
    let home = sim::paper_home_pose();
    if home.len() != nominal.n_joints() {
        bail!(
            "{}: the round trip's home pose is for a 7-joint arm, the model has {} joints",
            a.model.display(),
            nominal.n_joints()
        );
    }
    let noise = sim::MeasurementNoise {
        pos_std_m: a.noise_pos_m,
        rot_std_rad: a.noise_rot_deg.to_radians(),
    };
    let range = a.range_deg.to_radians();
    let mut draw = |n: usize, noisy: bool, first_id: i64| -> Vec<Measurement> {
        (0..n)
            .map(|i| {
                let q = sim::random_joints_near(&mut rng, &nominal, &home, range);
                let t = actual.fk_unchecked(&q).end;
                let t_meas = if noisy {
                    sim::add_noise(&mut rng, &t, &noise)
                } else {
                    t
                };
                Measurement {
                    pose_id: first_id + i as i64,
                    q,
                    t_meas,
                }
            })
            .collect()
    };
    let cal_poses = draw(a.poses, true, 0);
    // Verification against the actual robot's true poses (what a perfect tracker would see).
    let ver_poses = draw(a.verify, false, 100_000);
    let t0 = Instant::now();
    let cal = identification::calibrate(&nominal, &cal_poses, &CalibOptions::default())?;
    let dt = t0.elapsed();
    println!(
        "poecal round trip: {} with hidden frame errors ({} m, {} rad per component, seed {}),",
        nominal.name, a.frame_error_m, a.frame_error_rad, a.seed
    );
    println!(
        "{} calibration poses within ±{}° of home, tracker noise {} µm / {}°, {} verification poses",
        a.poses,
        a.range_deg,
        a.noise_pos_m * 1e6,
        a.noise_rot_deg,
        a.verify
    );
    println!(
        "\ncalibration: rank {}/{}, {} iterations in {:.1} ms",
        cal.rank,
        cal.n_params,
        cal.iterations.len() - 1,
        dt.as_secs_f64() * 1e3
    );
    print_iterations(&cal.iterations);
    let before = DeviationSummary::from_deviations(&identification::evaluate(&nominal, &ver_poses));
    let after = DeviationSummary::from_deviations(&identification::evaluate(&cal.model, &ver_poses));
    println!(
        "\nverification on {} unseen poses (true poses of the actual robot):",
        a.verify
    );
    println!("             ΔP mean (mm)  ΔP max (mm)  ΔR mean (rad)  ΔR max (rad)");
    for (name, s) in [("nominal", before), ("calibrated", after)] {
        println!(
            "  {:<10} {:>12.6}  {:>11.6}  {:>13.3e}  {:>12.3e}",
            name,
            s.mean_pos_m * 1e3,
            s.max_pos_m * 1e3,
            s.mean_rot_rad,
            s.max_rot_rad
        );
    }
    let mut out = cal.model.clone();
    out.name = format!("{}-calibrated", nominal.name);
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    table::write_text_atomic(&a.out.join("calibrated_model.toml"), &out.to_toml_string())?;
    table::write_text_atomic(&a.out.join("actual_model.toml"), &actual.to_toml_string())?;
    let n = nominal.n_joints();
    table::write_table(
        &mut table::iterations_frame(&cal.iterations)?,
        &a.out.join("calibration_iterations.parquet"),
        schema::get("calibration_iterations")?,
        n,
    )?;
    table::write_table(
        &mut table::parameters_frame(&cal.parameters)?,
        &a.out.join("parameters.parquet"),
        schema::get("parameters")?,
        n,
    )?;
    println!(
        "\nwrote {}/{{calibrated_model.toml, actual_model.toml, calibration_iterations.parquet, parameters.parquet}}",
        a.out.display()
    );
    Ok(())
}

fn selector_for(a: &SelectArgs) -> Result<Box<dyn Selector>> {
    if a.strategy.eq_ignore_ascii_case("ga") {
        return Ok(Box::new(Ga {
            population: a.population,
            generations: a.generations,
            offspring_fraction: a.offspring,
            mutation_rate: a.mutation,
            seeds: Vec::new(),
        }));
    }
    Ok(select::strategy_by_name(&a.strategy)?)
}

fn select_cmd(a: SelectArgs) -> Result<()> {
    let model = load_model(&a.model)?;
    let index: Index = a.index.parse()?;
    let scaling: ColumnScaling = a.scaling.parse()?;
    let selector = selector_for(&a)?;
    let (ids, qs) = table::read_joint_poses(&a.poses, model.n_joints())?;
    let pool = InfoPool::new(&model, &ids, &qs, scaling)
        .with_context(|| format!("reading {}", a.poses.display()))?;
    let t0 = Instant::now();
    let sel = selector.select(&pool, a.poses_per_set, index, a.seed)?;
    let dt = t0.elapsed().as_secs_f64();
    println!(
        "{} selected {} of {} poses: {} ({}) = {:.6} in {:.3} s ({} index evaluations)",
        sel.strategy,
        sel.set.len(),
        pool.len(),
        index,
        index.paper_label(),
        sel.value,
        dt,
        sel.evaluations
    );
    let contrib = select::contributions(&pool, &sel.set, index);
    let n = model.n_joints();
    table::write_table(
        &mut table::selection_frame(&sel, &ids, &contrib)?,
        &a.out_selection,
        schema::get("selection")?,
        n,
    )?;
    if let Some(p) = &a.out_history {
        table::write_table(
            &mut table::history_frame(&sel.history)?,
            p,
            schema::get("selection_history")?,
            n,
        )?;
    }
    Ok(())
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn bench_select(
    model_path: &Path,
    pool_size: usize,
    l: usize,
    repeats: usize,
    random_sets: usize,
    seed: u64,
    only: &[String],
) -> Result<()> {
    let model = load_model(model_path)?;
    let home = sim::paper_home_pose();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let qs: Vec<Vec<f64>> = (0..pool_size)
        .map(|_| sim::random_joints_near(&mut rng, &model, &home, 15f64.to_radians()))
        .collect();
    let ids: Vec<i64> = (0..pool_size as i64).collect();
    let t0 = Instant::now();
    let pool = InfoPool::new(&model, &ids, &qs, ColumnScaling::None)?;
    let t_pool = t0.elapsed().as_secs_f64();
    println!(
        "bench select: pool {} random {} poses within ±15° of home, L = {}, m = {} parameters, unscaled columns, {} threads",
        pool_size,
        model.name,
        l,
        pool.m,
        rayon::current_num_threads()
    );
    println!(
        "pool set-up (Jacobians + information matrices): {:.1} ms\n",
        t_pool * 1e3
    );
    let mut ws = Workspace::new(pool.m);
    println!("random baseline over {random_sets} sets (mean ± std):");
    for idx in Index::ALL {
        let (mean, std, _, max) = select::random::random_stats(&pool, l, idx, random_sets, seed + 1);
        println!("  {idx}: {mean:.5} ± {std:.5} (best {max:.5})");
    }
    println!();
    println!(
        "{:<7} {:<4} {:>10} {:>10} {:>12} {:>11} {:>9} {:>9} {:>8}",
        "strategy", "idx", "min ms", "median ms", "evals", "evals/s", "value", "its O1", "its O2"
    );
    let all: Vec<Box<dyn Selector>> = vec![
        Box::new(Ga::paper()),
        Box::new(select::detmax::Detmax::default()),
        Box::new(select::hybrid::Hybrid::default()),
        Box::new(select::greedy::Greedy),
    ];
    let strategies: Vec<Box<dyn Selector>> = all
        .into_iter()
        .filter(|s| only.is_empty() || only.iter().any(|o| o.eq_ignore_ascii_case(s.name())))
        .collect();
    for idx in Index::ALL {
        for s in &strategies {
            let mut times = Vec::with_capacity(repeats);
            let mut last = None;
            for _ in 0..repeats {
                let t = Instant::now();
                let sel = s.select(&pool, l, idx, seed)?;
                times.push(t.elapsed().as_secs_f64());
                last = Some(sel);
            }
            let sel = last.context("no repetition ran")?;
            let tmin = times.iter().cloned().fold(f64::INFINITY, f64::min);
            let tmed = median(&mut times);
            println!(
                "{:<8} {:<4} {:>9.1} {:>10.1} {:>12} {:>11.0} {:>9.5} {:>9.5} {:>8.5}",
                s.name(),
                idx.name(),
                tmin * 1e3,
                tmed * 1e3,
                sel.evaluations,
                sel.evaluations as f64 / tmed,
                sel.value,
                pool.index_of(&sel.set, Index::O1, &mut ws),
                pool.index_of(&sel.set, Index::O2, &mut ws),
            );
        }
    }
    Ok(())
}

fn simulate(a: SimulateArgs) -> Result<()> {
    use poecal::sim::session::{self, SessionConfig};
    let text =
        std::fs::read_to_string(&a.config).with_context(|| format!("reading {}", a.config.display()))?;
    let mut cfg: SessionConfig =
        toml::from_str(&text).with_context(|| format!("{}: invalid session config", a.config.display()))?;
    if let Some(seed) = a.seed {
        cfg.seed = seed;
    }
    if let Some(n) = a.poses {
        cfg.n_poses = n;
    }
    let dir = a.config.parent().unwrap_or(Path::new("."));
    let model_path = dir.join(&cfg.model);
    let nominal = load_model(&model_path)?;
    let t0 = Instant::now();
    let s = session::simulate(&nominal, &cfg)?;
    let out = a.out.clone().unwrap_or_else(|| dir.to_path_buf());
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let files = poecal::sim::files::render(&s);
    for (name, body) in &files {
        table::write_text_atomic(&out.join(name), body)?;
    }
    let dt = t0.elapsed().as_secs_f64();
    println!(
        "simulated {} dwell poses, {:.0} s of motion: {} joint samples, {} tracker samples ({} in {} beam breaks, {} outliers) in {:.2} s",
        s.dwells.len(),
        *s.joint_t_ns.last().unwrap_or(&0) as f64 * 1e-9,
        s.joint_t_ns.len(),
        s.tracker.len(),
        s.tracker.iter().filter(|x| x.status != 0).count(),
        s.dropouts.len(),
        s.outliers.len(),
        dt
    );
    for (name, body) in &files {
        println!("  {:<18} {:>9} bytes", name, body.len());
    }
    // A truth-only check of the error profile: calibrate on the true dwell poses.
    let meas = s.truth_measurements();
    let n_ver = (meas.len() / 5).min(60);
    if meas.len() >= n_ver + 10 && n_ver > 0 {
        let (cal, ver) = meas.split_at(meas.len() - n_ver);
        let before = DeviationSummary::from_deviations(&identification::evaluate(&nominal, ver));
        match identification::calibrate(&nominal, cal, &CalibOptions::default()) {
            Ok(c) => {
                let after = DeviationSummary::from_deviations(&identification::evaluate(&c.model, ver));
                println!(
                    "truth check (calibrate on {} true dwell poses, verify on the last {}): ΔP {:.3} -> {:.4} mm, ΔR {:.4} -> {:.6} rad",
                    cal.len(),
                    ver.len(),
                    before.mean_pos_m * 1e3,
                    after.mean_pos_m * 1e3,
                    before.mean_rot_rad,
                    after.mean_rot_rad
                );
            }
            Err(e) => println!("truth check skipped: {e}"),
        }
    }
    Ok(())
}

fn session_dir(session: &Path) -> &Path {
    session
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

fn count_reasons(q: &[poecal::ingest::QuarantineRow]) -> String {
    let mut m: std::collections::BTreeMap<&str, usize> = std::collections::BTreeMap::new();
    for r in q {
        *m.entry(r.reason).or_default() += 1;
    }
    if m.is_empty() {
        return "none".into();
    }
    m.iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Stage ingest; returns (joint rows, tracker rows, quarantined rows).
fn ingest_cmd(a: IngestArgs) -> Result<(usize, usize, usize)> {
    use poecal::ingest;
    let sf = ingest::SessionFile::load(&a.session)?;
    let dir = session_dir(&a.session);
    let model = load_model(&dir.join(&sf.model))?;
    let limits: Vec<(f64, f64)> = model.joints.iter().map(|j| (j.lower, j.upper)).collect();
    let (joints, tracker, q) = ingest::ingest_session(dir, &sf, &limits)?;
    let n = model.n_joints();
    let (n_joint_rows, n_tracker_rows, n_invalid) =
        (joints.t_ns.len(), tracker.t_ns.len(), tracker.invalid_t_ns.len());
    table::write_table(
        &mut table::joints_frame(joints)?,
        &a.out.join("joints.parquet"),
        schema::get("joints")?,
        n,
    )?;
    table::write_table(
        &mut table::tracker_frame(&tracker)?,
        &a.out.join("tracker.parquet"),
        schema::get("tracker")?,
        n,
    )?;
    table::write_table(
        &mut table::quarantine_frame(&q)?,
        &a.out.join("quarantine.parquet"),
        schema::get("quarantine")?,
        n,
    )?;
    println!(
        "ingest {}: {} joint samples, {} tracker samples ({} flagged invalid); quarantined {} rows: {}",
        sf.robot,
        n_joint_rows,
        n_tracker_rows,
        n_invalid,
        q.len(),
        count_reasons(&q)
    );
    Ok((n_joint_rows, n_tracker_rows, q.len()))
}

/// Stage poses; returns the number of poses.
fn poses_cmd(a: PosesArgs) -> Result<usize> {
    use poecal::ingest;
    let sf = ingest::SessionFile::load(&a.session)?;
    let dir = session_dir(&a.session);
    let model = load_model(&dir.join(&sf.model))?;
    let n = model.n_joints();
    let joints = table::read_joints(&a.dir.join("joints.parquet"), n)?;
    let tracker = table::read_tracker(&a.dir.join("tracker.parquet"))?;
    let mut q = Vec::new();
    let res = ingest::poses::extract_poses(&model, &joints, &tracker, &sf.poses, &sf.tracker.path, &mut q)?;
    table::write_table(
        &mut table::poses_table(&res.poses)?,
        &a.dir.join("poses.parquet"),
        schema::get("poses")?,
        n,
    )?;
    table::write_table(
        &mut table::quarantine_frame(&q)?,
        &a.dir.join("poses_quarantine.parquet"),
        schema::get("quarantine")?,
        n,
    )?;
    println!(
        "poses {}: {} dwells found, {} poses, quarantined: {}; tracker clock offset {:.3} ms, drift {:.2} ppm (speed correlation {:.4})",
        sf.robot,
        res.n_dwells,
        res.poses.len(),
        count_reasons(&q),
        res.clock.offset_ns * 1e-6,
        res.clock.drift * 1e6,
        res.clock.correlation
    );
    Ok(res.poses.len())
}

/// Peak resident set size of this process (kB), from /proc/self/status.
pub fn peak_rss_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
}

/// Runs this binary as a child; returns (wall s, stdout, peak RSS kB).
fn timed_child(args: &[&str]) -> Result<(f64, String, Option<u64>)> {
    let exe = std::env::current_exe().context("locating the poecal binary")?;
    let t0 = Instant::now();
    let out = std::process::Command::new(exe)
        .args(args)
        .arg("--report-peak-memory")
        .output()
        .context("running a child poecal")?;
    let dt = t0.elapsed().as_secs_f64();
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        bail!("child poecal {:?} failed: {stderr}", args);
    }
    let kb = stderr
        .lines()
        .find_map(|l| l.strip_prefix("peak_rss_kb="))
        .and_then(|v| v.parse().ok());
    Ok((dt, String::from_utf8_lossy(&out.stdout).into_owned(), kb))
}

fn bench_ingest(duration_s: f64, rate_hz: f64, dir: &Path, keep: bool) -> Result<()> {
    use poecal::sim::session::{self, SessionConfig};
    let model_path = Path::new("datasets/models/pa10.toml");
    let nominal = load_model(model_path)?;
    // About 3.3 s per pose (2 s dwell on average + the move).
    let n_poses = ((duration_s / 3.3).round() as usize).max(2);
    let cfg = SessionConfig {
        seed: 7,
        n_poses,
        joint_rate_hz: rate_hz,
        tracker_rate_hz: rate_hz,
        ..SessionConfig::default()
    };
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let t0 = Instant::now();
    let s = session::simulate(&nominal, &cfg)?;
    let files = poecal::sim::files::render(&s);
    let mut csv_bytes = 0usize;
    for (name, body) in &files {
        if name == "joints.csv" || name == "tracker.csv" {
            csv_bytes += body.len();
            table::write_text_atomic(&dir.join(name), body)?;
        }
    }
    drop(files);
    let t_sim = t0.elapsed().as_secs_f64();
    let model_abs = std::fs::canonicalize(model_path).context("locating datasets/models/pa10.toml")?;
    let session_text = std::fs::read_to_string("datasets/pa10-sim/session.toml")
        .context("reading datasets/pa10-sim/session.toml")?
        .replace("../models/pa10.toml", &model_abs.display().to_string());
    table::write_text_atomic(&dir.join("session.toml"), &session_text)?;
    println!(
        "bench ingest: simulated {:.0} s session, {} dwells, joint log and tracker at {} Hz: {} + {} rows, {:.1} MB of CSV ({:.1} s to generate)",
        *s.joint_t_ns.last().unwrap_or(&0) as f64 * 1e-9,
        s.dwells.len(),
        rate_hz,
        s.joint_t_ns.len(),
        s.tracker.len(),
        csv_bytes as f64 / 1e6,
        t_sim
    );
    drop(s);
    let session = dir.join("session.toml");
    let out = dir.join("tables");
    let (t_ing, o1, m1) = timed_child(&[
        "ingest",
        "--session",
        &session.display().to_string(),
        "--out",
        &out.display().to_string(),
    ])?;
    let (t_pos, o2, m2) = timed_child(&[
        "poses",
        "--session",
        &session.display().to_string(),
        "--dir",
        &out.display().to_string(),
    ])?;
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
    if !keep {
        let _ = std::fs::remove_dir_all(dir);
    }
    Ok(())
}

fn run_fleet_cmd(a: &RunArgs, root: &Path, quiet: bool) -> Result<()> {
    use poecal::fleet;
    let name = poecal::pipeline::load(&a.pipeline, &a.set)?.0.name;
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("out").join(&name));
    let opts = fleet::FleetOptions {
        out: out.clone(),
        jobs: a
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)),
        shard: a.shard.as_deref().map(fleet::parse_shard).transpose()?,
        force: a.force,
        set: a.set.clone(),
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
            o.status,
            o.session.key(),
            o.wall_s,
            o.reason
        );
        if quiet {
            if o.status == "failed" {
                eprintln!("{line}");
            }
        } else if tty {
            bar.println(line);
        } else {
            println!("{line}");
        }
    })?;
    bar.finish_and_clear();
    let count = |s: &str| outcomes.iter().filter(|o| o.status == s).count();
    println!(
        "nightly {}: {} sessions{}: {} ok, {} skipped, {} failed in {:.2} s; dataset in {}",
        name,
        outcomes.len(),
        a.shard
            .as_deref()
            .map(|s| format!(" (shard {s})"))
            .unwrap_or_default(),
        count("ok"),
        count("skipped"),
        count("failed"),
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    println!("report: {}", poecal::report::write_fleet(&out)?.display());
    if count("failed") > 0 {
        bail!(
            "{} of {} sessions failed (see the sessions table)",
            count("failed"),
            outcomes.len()
        );
    }
    Ok(())
}

fn run_pipeline(a: RunArgs, quiet: bool) -> Result<()> {
    if let Some(root) = a.sessions.clone() {
        return run_fleet_cmd(&a, &root, quiet);
    }
    let opts = poecal::pipeline::RunOptions {
        out: a.out.clone(),
        force: a.force,
        from: a.from.clone(),
        set: a.set.clone(),
        session: a.session.clone(),
        quiet_stages: false,
    };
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
    let mut progress = |done: usize, total: usize, name: &str| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(name.to_string());
    };
    let report = run_with_recording(&a, &opts, &mut progress)?;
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
    print_summary(&report.out)?;
    println!("  report: {}", poecal::report::write_run(&report.out)?.display());
    Ok(())
}

/// The short summary of a run folder: whatever of the standard tables it holds.
fn print_summary(out: &Path) -> Result<()> {
    let get = |name: &str| -> Option<polars::prelude::DataFrame> {
        let p = out.join(format!("{name}.parquet"));
        p.exists().then(|| table::read_table(&p).ok()).flatten()
    };
    let count_poses = |name: &str| {
        get(name).map(|q| {
            let r = q.column("source").and_then(|c| c.str().cloned()).ok();
            r.map(|r| r.iter().filter(|s| *s == Some("poses")).count())
                .unwrap_or(0)
        })
    };
    if let Some(p) = get("poses") {
        println!(
            "  poses: {} found, {} dwells quarantined, {} rows quarantined at ingest",
            p.height(),
            count_poses("poses_quarantine").unwrap_or(0),
            get("quarantine").map(|q| q.height()).unwrap_or(0)
        );
    }
    if let Some(r) = get("registration") {
        let v = table::f64_column(&r, "rms_residual_m", Path::new("registration"))?;
        println!(
            "  registration residual (nominal FK vs measured, RMS): {:.3} mm",
            v[0] * 1e3
        );
    }
    if let Some(s) = get("selection") {
        let v = table::f64_column(&s, "index_value", Path::new("selection"))?;
        let idx = s
            .column("index")
            .ok()
            .and_then(|c| c.str().ok().and_then(|x| x.get(0).map(|s| s.to_string())));
        println!(
            "  selection: {} poses, {} = {:.6}",
            s.height(),
            idx.unwrap_or_default(),
            v.first().copied().unwrap_or(f64::NAN)
        );
    }
    if let Some(v) = get("verification_summary") {
        let path = Path::new("verification_summary");
        let set = v
            .column("set")
            .and_then(|c| c.str().cloned())
            .map_err(|e| anyhow::anyhow!(e.to_string()))?;
        let model = v
            .column("model")
            .and_then(|c| c.str().cloned())
            .map_err(|e| anyhow::anyhow!(e.to_string()))?;
        let n = table::i64_column(&v, "n_poses", path)?;
        let dp = table::f64_column(&v, "mean_pos_err_m", path)?;
        let dr = table::f64_column(&v, "mean_rot_err_rad", path)?;
        println!(
            "  {:<13} {:<11} {:>5} {:>12} {:>13}",
            "set", "model", "poses", "ΔP mean (mm)", "ΔR mean (rad)"
        );
        for k in 0..v.height() {
            println!(
                "  {:<13} {:<11} {:>5} {:>12.4} {:>13.6}",
                set.get(k).unwrap_or(""),
                model.get(k).unwrap_or(""),
                n[k],
                dp[k] * 1e3,
                dr[k]
            );
        }
    }
    if let Some(t) = get("exp2_summary") {
        println!("\n  exp2_summary (Fig. 5: random sets of each size; means):");
        let ty = t
            .column("type")
            .and_then(|c| c.str().cloned())
            .map_err(|e| anyhow::anyhow!(e.to_string()))?;
        let keep: Vec<u32> = (0..t.height() as u32)
            .filter(|&k| ty.get(k as usize).is_some_and(|s| s.starts_with("mean")))
            .collect();
        let means = t
            .take(&polars::prelude::IdxCa::from_vec("k".into(), keep))
            .map_err(|e| anyhow::anyhow!(e.to_string()))?;
        print_table1(&means)?;
    }
    if let Some(t) = get("paper_table1") {
        println!("\n  paper_table1:");
        print_table1(&t)?;
    }
    Ok(())
}

fn print_table1(t: &polars::prelude::DataFrame) -> Result<()> {
    let path = Path::new("paper_table1");
    let ty = t
        .column("type")
        .and_then(|c| c.str().cloned())
        .map_err(|e| anyhow::anyhow!(e.to_string()))?;
    let n = table::i64_column(t, "n_calibration_poses", path)?;
    let f = |c: &str| table::f64_column(t, c, path);
    let (a, b, c, d) = (
        f("calibration_pos_err_mm")?,
        f("calibration_rot_err_rad")?,
        f("verification_pos_err_mm")?,
        f("verification_rot_err_rad")?,
    );
    println!(
        "  {:<20} {:>5} | {:>14} {:>15} | {:>14} {:>15}",
        "type", "poses", "cal ΔP (mm)", "cal ΔR (rad)", "ver ΔP (mm)", "ver ΔR (rad)"
    );
    for k in 0..t.height() {
        println!(
            "  {:<20} {:>5} | {:>14.4} {:>15.6} | {:>14.4} {:>15.6}",
            ty.get(k).unwrap_or(""),
            n[k],
            a[k],
            b[k],
            c[k],
            d[k]
        );
    }
    Ok(())
}

fn list_tables(dir: &Path) -> Result<()> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    files.sort();
    for p in files {
        let f = std::fs::File::open(&p)?;
        let mut reader = <polars::prelude::ParquetReader<_> as polars::prelude::SerReader<_>>::new(f);
        let md = reader
            .get_metadata()
            .ok()
            .and_then(|m| m.key_value_metadata().clone());
        let df = table::read_table(&p)?;
        let name = p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        println!("{name}: {} rows × {} columns", df.height(), df.width());
        let cols: Vec<String> = df
            .columns()
            .iter()
            .map(|c| format!("{} {}", c.name(), c.dtype()))
            .collect();
        println!("  columns: {}", cols.join(", "));
        if let Some(kv) = md {
            for e in kv
                .iter()
                .filter(|e| e.key.starts_with("poecal.") && e.key != "poecal.units")
            {
                println!("  {} = {}", e.key, e.value.clone().unwrap_or_default());
            }
        }
    }
    Ok(())
}

fn bench_fleet(robots: usize, days: usize, poses: usize, dir: &Path, keep: bool) -> Result<()> {
    use poecal::sim::session::{self, SessionConfig};
    let model_path = Path::new("datasets/models/pa10.toml");
    let nominal = load_model(model_path)?;
    let model_abs = std::fs::canonicalize(model_path)?;
    let session_tpl = std::fs::read_to_string("datasets/pa10-sim/session.toml")?;
    let _ = std::fs::remove_dir_all(dir);
    let root = dir.join("sessions");
    let t0 = Instant::now();
    for r in 0..robots {
        for d in 0..days {
            let date = format!("2026-11-{:02}", d + 1);
            let sdir = root
                .join(format!("robot=pa10-{:02}", r + 1))
                .join(format!("date={date}"))
                .join("session=a");
            let cfg = SessionConfig {
                seed: 10_000 + (r * 100 + d) as u64,
                robot_seed: Some(r as u64 + 1),
                n_poses: poses,
                joint_rate_hz: 20.0,
                tracker_rate_hz: 10.0,
                dwell_s: [1.0, 2.0],
                ..SessionConfig::default()
            };
            let s = session::simulate(&nominal, &cfg)?;
            std::fs::create_dir_all(&sdir)?;
            for (name, body) in poecal::sim::files::render(&s) {
                if name == "joints.csv" || name == "tracker.csv" {
                    table::write_text_atomic(&sdir.join(name), &body)?;
                }
            }
            let text = session_tpl
                .replace("../models/pa10.toml", &model_abs.display().to_string())
                .replace("pa10-sim-01", &format!("pa10-{:02}", r + 1))
                .replace("2026-12-14", &date);
            table::write_text_atomic(&sdir.join("session.toml"), &text)?;
        }
    }
    let n = robots * days;
    println!(
        "bench fleet: {robots} robots × {days} days = {n} sessions of {poses} dwells ({:.1} s to simulate)",
        t0.elapsed().as_secs_f64()
    );
    let run = |out: &Path, jobs: usize| -> Result<f64> {
        let (t, o, _) = timed_child(&[
            "run",
            "pipelines/nightly.toml",
            "--sessions",
            &root.display().to_string(),
            "--out",
            &out.display().to_string(),
            "--jobs",
            &jobs.to_string(),
            "-q",
        ])?;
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
    if !keep {
        let _ = std::fs::remove_dir_all(dir);
    }
    Ok(())
}

/// Runs the pipeline, streaming every table to Rerun when built with `viewer`.
#[cfg(feature = "viewer")]
fn run_with_recording(
    a: &RunArgs,
    opts: &poecal::pipeline::RunOptions,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<poecal::pipeline::RunReport> {
    use poecal::viewer::{Sink, Viewer};
    let name = poecal::pipeline::load(&a.pipeline, &a.set)?.0.name;
    let out = opts
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&name));
    let sink: Sink = match a.rerun.as_deref() {
        None => Sink::Save(out.join("recording.rrd")),
        Some(s) => s.parse()?,
    };
    // The recording is opened with the first table, so that a pipeline rejected before any
    // stage runs leaves no output folder behind.
    let mut viewer: Option<Viewer> = None;
    let t0 = Instant::now();
    let mut failure: Option<anyhow::Error> = None;
    let app = format!("poecal-{name}");
    let mut observer =
        |declared: &str, table: &str, df: &polars::prelude::DataFrame, model: &poecal::model::Model| {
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
                && let Err(e) = v.on_table(declared, table, df, model)
            {
                failure.get_or_insert_with(|| anyhow::anyhow!("recording table {table}: {e}"));
            }
        };
    let report = poecal::pipeline::run_observed(&a.pipeline, opts, progress, Some(&mut observer))?;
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
fn run_with_recording(
    a: &RunArgs,
    opts: &poecal::pipeline::RunOptions,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<poecal::pipeline::RunReport> {
    if let Some(s) = a.rerun.as_deref().filter(|s| *s != "off") {
        bail!(
            "--rerun {s}: this poecal was built without the `viewer` feature (cargo build --release --features viewer)"
        );
    }
    Ok(poecal::pipeline::run_with_progress(&a.pipeline, opts, progress)?)
}
