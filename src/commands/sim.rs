//! `poecal simulate` (a recorded session with hidden truth) and `poecal roundtrip` (a
//! calibration round trip on simulated measurements).

use super::load_model;
use crate::cli::{RoundtripArgs, SimulateArgs};
use anyhow::{Context, Result, bail};
use poecal::identification::{DeviationSummary, Measurement};
use poecal::measurement::{self, CalibOptions, Calibration};
use poecal::model::Model;
use poecal::table::codec;
use poecal::{catalog, schema, sim, table};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::time::Instant;

/// `n` random poses of the actual robot within the round trip's joint range, noisy or exact.
fn draw_poses(
    rng: &mut ChaCha8Rng,
    nominal: &Model,
    actual: &Model,
    a: &RoundtripArgs,
    n: usize,
    noisy: bool,
    first_id: i64,
) -> Vec<Measurement> {
    let home = sim::paper_home_pose();
    let noise = sim::MeasurementNoise {
        pos_std_m: a.noise_pos_m,
        rot_std_rad: a.noise_rot_deg.to_radians(),
    };
    (0..n)
        .map(|i| {
            let q = sim::random_joints_near(rng, nominal, &home, a.range_deg.to_radians());
            let t = actual.fk_unchecked(&q).end;
            let t_meas = if noisy { sim::add_noise(rng, &t, &noise) } else { t };
            Measurement {
                pose_id: first_id + i as i64,
                q,
                t_meas,
                tau: None,
            }
        })
        .collect()
}

fn write_roundtrip(a: &RoundtripArgs, nominal: &Model, actual: &Model, cal: &Calibration) -> Result<()> {
    let mut out = cal.model.clone();
    out.name = format!("{}-calibrated", nominal.name);
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    catalog::atomic::write_text(&a.out.join("calibrated_model.toml"), &out.to_toml_string()?)?;
    catalog::atomic::write_text(&a.out.join("actual_model.toml"), &actual.to_toml_string()?)?;
    let n = nominal.n_joints();
    table::write_table(
        &mut codec::encode_iterations(&cal.iterations)?,
        &a.out.join("calibration_iterations.parquet"),
        schema::get("calibration_iterations")?,
        n,
    )?;
    table::write_table(
        &mut codec::encode_parameters(&cal.parameters)?,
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

pub fn roundtrip(a: RoundtripArgs) -> Result<()> {
    let nominal = load_model(&a.model)?;
    if a.poses == 0 || a.verify == 0 {
        bail!("--poses and --verify must be at least 1");
    }
    if sim::paper_home_pose().len() != nominal.n_joints() {
        bail!(
            "{}: the round trip's home pose is for a 7-joint arm, the model has {} joints",
            a.model.display(),
            nominal.n_joints()
        );
    }
    let mut rng = ChaCha8Rng::seed_from_u64(a.seed);
    let profile = sim::ErrorProfile {
        trans_std_m: a.frame_error_m,
        rot_std_rad: a.frame_error_rad,
    };
    let actual = sim::perturb_model(&nominal, &mut rng, &profile);
    let cal_poses = draw_poses(&mut rng, &nominal, &actual, &a, a.poses, true, 0);
    // Verification against the actual robot's true poses (what a perfect tracker would see).
    let ver_poses = draw_poses(&mut rng, &nominal, &actual, &a, a.verify, false, 100_000);
    let t0 = Instant::now();
    let cal = measurement::calibrate(&nominal, &cal_poses, &CalibOptions::default())?;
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
    super::print_iterations(&cal.iterations);
    let before = DeviationSummary::from_deviations(&poecal::measurement::evaluate(
        &poecal::measurement::Estimate::of(&nominal),
        &poecal::measurement::Data::Poses(ver_poses.to_vec()),
    ));
    let after = DeviationSummary::from_deviations(&poecal::measurement::evaluate(
        &poecal::measurement::Estimate::of(&cal.model),
        &poecal::measurement::Data::Poses(ver_poses.to_vec()),
    ));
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
    write_roundtrip(&a, &nominal, &actual, &cal)
}

/// A truth-only check of the error profile: calibrate on the true dwell poses (6D
/// trackers, the paper's method) or the true points (smr1: `point`; markers: `markers`,
/// from the registered start), verify on the last ones. The result is the session's
/// unmodelled-error floor.
fn truth_check(nominal: &Model, s: &sim::session::Session) {
    use poecal::measurement::register::{Apply, register_start};
    use poecal::measurement::{Data, Measure, kinds};
    let meas = s.truth_measurements();
    let n_ver = (meas.len() / 5).min(60);
    if meas.len() < n_ver + 10 || n_ver == 0 {
        return;
    }
    let kind = Some(s.config.tracker_format.kind()).filter(|k| !k.is_6d());
    let Some(kind) = kind else {
        let (cal, ver) = meas.split_at(meas.len() - n_ver);
        let before = DeviationSummary::from_deviations(&poecal::measurement::evaluate(
            &poecal::measurement::Estimate::of(nominal),
            &poecal::measurement::Data::Poses(ver.to_vec()),
        ));
        match measurement::calibrate(nominal, cal, &CalibOptions::default()) {
            Ok(c) => {
                let after = DeviationSummary::from_deviations(&poecal::measurement::evaluate(
                    &poecal::measurement::Estimate::of(&c.model),
                    &poecal::measurement::Data::Poses(ver.to_vec()),
                ));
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
        // The same with the `pose` residual (the line above is the paper's eq. 5).
        let data = Data::Poses(cal.to_vec());
        let m = Measure::new(kinds::POSE, 0);
        if let Ok(c) = measurement::solve(
            &poecal::measurement::Estimate::of(nominal),
            &data,
            &m,
            &CalibOptions::default(),
        ) {
            let after = DeviationSummary::from_deviations(&poecal::measurement::evaluate(
                &poecal::measurement::Estimate::of(&c.model),
                &poecal::measurement::Data::Poses(ver.to_vec()),
            ));
            println!(
                "truth check (pose: the same with the position/orientation residual): ΔP {:.3} -> {:.4} mm, ΔR {:.4} -> {:.6} rad",
                before.mean_pos_m * 1e3,
                after.mean_pos_m * 1e3,
                before.mean_rot_rad,
                after.mean_rot_rad
            );
        }
        return;
    };
    let Some(points) = s.truth_points() else { return };
    let ids: Vec<i64> = points.poses.iter().map(|p| p.pose_id).collect();
    let (cal_ids, ver_ids) = ids.split_at(ids.len() - n_ver);
    let data = Data::Points(points);
    let cal = data.subset(&cal_ids.iter().copied().collect());
    let ver = data.subset(&ver_ids.iter().copied().collect());
    let m = Measure::new(kind, data.n_markers());
    let Some((start, cal, _)) = register_start(nominal, &cal, &m, Apply::ToModel) else {
        println!("truth check skipped: the true points do not register");
        return;
    };
    let before = DeviationSummary::from_deviations(&measurement::evaluate(&start, &ver));
    match measurement::solve(&start, &cal, &m, &CalibOptions::default()) {
        Ok(c) => {
            let est = poecal::measurement::Estimate {
                model: c.model,
                torques: None,
                offsets: c.offsets,
            };
            let after = DeviationSummary::from_deviations(&measurement::evaluate(&est, &ver));
            println!(
                "truth check ({kind}: calibrate on the true points of {} dwells from the registered start, verify on the last {}): ΔP {:.3} -> {:.4} mm",
                cal.len(),
                ver.len(),
                before.mean_pos_m * 1e3,
                after.mean_pos_m * 1e3
            );
        }
        Err(e) => println!("truth check skipped: {e}"),
    }
}

/// The layout of the bags `simulate --format mcap` writes (the bundled
/// datasets/pa10-sim-bag's): the model's joints and two gripper joints on /joint_states, the
/// tracker on /tmac/pose (6D) or /smr/point in frame `tracker`, zstd chunks; JointState
/// every `joint_period_ns` when set (each reading republished until the next).
pub(crate) fn bag_layout(
    nominal: &Model,
    point: bool,
    joint_period_ns: Option<i64>,
    message_indexes: bool,
) -> poecal::ingest::bag::write::BagLayout {
    poecal::ingest::bag::write::BagLayout {
        joint_topic: "/joint_states".into(),
        joint_names: nominal.joints.iter().map(|j| j.name.clone()).collect(),
        extra_joints: vec![
            ("gripper_left_finger_joint".into(), 0.04),
            ("gripper_right_finger_joint".into(), 0.04),
        ],
        tracker_topic: if point { "/smr/point" } else { "/tmac/pose" }.into(),
        tracker_frame: "tracker".into(),
        compression: "zstd".into(),
        joint_period_ns,
        message_indexes,
    }
}

/// The CSV session file of a simulated session's logs (the simulator's column names).
pub(crate) fn sim_csv_logs(
    s: &poecal::sim::session::SessionConfig,
    n: usize,
) -> Result<(poecal::ingest::JointLogConfig, poecal::ingest::TrackerLogConfig)> {
    let v = |x: &[&str]| x.iter().map(|c| c.to_string()).collect::<Vec<_>>();
    let (format, quaternion) = match s.tracker_format {
        poecal::measurement::Sensor::Tmac => ("tmac", v(&["Q0", "Q1", "Q2", "Q3"])),
        poecal::measurement::Sensor::Smr1 => ("smr1", vec![]),
        f => anyhow::bail!("tracker_format {f:?}: a bag carries a 6D pose (tmac) or one point (smr1)"),
    };
    let cols: Vec<String> = (1..=n).map(|i| format!("\"q{i}_deg\"")).collect();
    let quat: Vec<String> = quaternion.iter().map(|c| format!("\"{c}\"")).collect();
    let text = format!(
        "robot = \"sim\"\nmodel = \"m\"\nrecorded_at = \"2026-01-01\"\n[joints]\npath = \"joints.csv\"\ntime_column = \"t_ns\"\ntime_unit = \"ns\"\ncolumns = [{}]\nangle_unit = \"deg\"\n[tracker]\npath = \"tracker.csv\"\nformat = \"{format}\"\ntime_column = \"time_s\"\ntime_unit = \"s\"\nlength_unit = \"mm\"\nposition = [\"X_mm\", \"Y_mm\", \"Z_mm\"]\nquaternion = [{}]\nstatus_column = \"status\"\nok_status = [0]\n",
        cols.join(", "),
        quat.join(", ")
    );
    let sf: poecal::ingest::SessionFile = toml::from_str(&text)?;
    Ok((sf.joints.context("joints")?, sf.tracker.context("tracker")?))
}

/// `simulate --format mcap`: the rendered logs become session.mcap (through a scratch
/// folder: the bag holds exactly what ingest reads of the CSVs) and session.toml; the other
/// files (truth) are kept.
fn write_bag(
    out: &Path,
    files: &[(String, String)],
    nominal: &Model,
    cfg: &poecal::sim::session::SessionConfig,
) -> Result<Vec<(String, String)>> {
    let (jc, tc) = sim_csv_logs(cfg, nominal.n_joints())?;
    let scratch = out.join(format!(".bag-scratch-{}", std::process::id()));
    std::fs::create_dir_all(&scratch)?;
    let mut kept = Vec::new();
    for (name, body) in files {
        if name == "joints.csv" || name == "tracker.csv" {
            std::fs::write(scratch.join(name), body)?;
        } else {
            kept.push((name.clone(), body.clone()));
        }
    }
    let limits: Vec<(f64, f64)> = nominal.joints.iter().map(|j| (j.lower, j.upper)).collect();
    let point = tc.format == poecal::measurement::Sensor::Smr1;
    let period_ns = match cfg.bag_joint_publish_hz {
        Some(hz) if hz.is_finite() && hz > cfg.joint_rate_hz => Some((1e9 / hz).round() as i64),
        Some(hz) => anyhow::bail!(
            "bag_joint_publish_hz = {hz}: a republishing rate above joint_rate_hz ({} Hz), or leave it out",
            cfg.joint_rate_hz
        ),
        None => None,
    };
    let layout = bag_layout(nominal, point, period_ns, cfg.bag_message_indexes);
    let r = logs_to_bag(&scratch, &jc, &tc, &limits, &layout, &out.join("session.mcap"));
    let _ = std::fs::remove_dir_all(&scratch);
    let counts = r.map_err(|e| anyhow::anyhow!(e))?;
    println!(
        "bag: session.mcap, {} JointState + {} tracker messages, {} bytes",
        counts.joint_messages, counts.tracker_messages, counts.bytes
    );
    let model = cfg.model.clone();
    kept.push((
        "session.toml".into(),
        poecal::ingest::bag::write::session_toml(
            if nominal.name.contains("pa10") {
                "pa10-sim-01"
            } else {
                "sim-01"
            },
            &model,
            "2026-12-14",
            "session.mcap",
            &layout,
            point,
        ),
    ));
    Ok(kept)
}

pub fn simulate(a: SimulateArgs) -> Result<()> {
    use poecal::sim::session::{self, SessionConfig};
    let text = poecal::textfile::read_text(&a.config, "simulation config")
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.config.display()))?;
    let mut cfg: SessionConfig =
        toml::from_str(&text).with_context(|| format!("{}: invalid session config", a.config.display()))?;
    if let Some(seed) = a.seed {
        cfg.seed = seed;
    }
    if let Some(n) = a.poses {
        cfg.n_poses = n;
    }
    let dir = a.config.parent().unwrap_or(Path::new("."));
    let nominal = load_model(&dir.join(&cfg.model))?;
    for f in cfg.plan.clone() {
        let path = dir.join(&f);
        let text = poecal::textfile::read_text(&path, "plan")
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let poses = poecal::sim::plan_file::parse_plan_csv(&text, &nominal, &path.display().to_string())?;
        cfg.targets.extend(poses);
    }
    let t0 = Instant::now();
    let s = session::simulate(&nominal, &cfg)?;
    let out = a.out.clone().unwrap_or_else(|| dir.to_path_buf());
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut files = poecal::sim::files::render(&s)?;
    if a.format == "mcap" {
        files = write_bag(&out, &files, &nominal, &cfg)?;
    }
    for (name, body) in &files {
        catalog::atomic::write_text(&out.join(name), body)?;
    }
    println!(
        "simulated {} dwell poses, {:.0} s of motion: {} joint samples, {} tracker samples ({} in {} beam breaks, {} outliers) in {:.2} s",
        s.dwells.len(),
        *s.joint_t_ns.last().unwrap_or(&0) as f64 * 1e-9,
        s.joint_t_ns.len(),
        s.tracker.len(),
        s.tracker.iter().filter(|x| x.status != 0).count(),
        s.dropouts.len(),
        s.outliers.len(),
        t0.elapsed().as_secs_f64()
    );
    for (name, body) in &files {
        println!("  {:<18} {:>9} bytes", name, body.len());
    }
    truth_check(&nominal, &s);
    Ok(())
}

/// Converts a session's CSV / Parquet logs (`[joints]`, `[tracker]` of a session file, relative
/// to `dir`) into a bag: each log is ingested (so the bag holds exactly the SI samples ingest
/// keeps, bit for bit, and the tracker's invalid samples as NaN messages), then written.
pub(crate) fn logs_to_bag(
    dir: &std::path::Path,
    joints_cfg: &poecal::ingest::JointLogConfig,
    tracker_cfg: &poecal::ingest::TrackerLogConfig,
    limits: &[(f64, f64)],
    layout: &poecal::ingest::bag::write::BagLayout,
    out: &std::path::Path,
) -> Result<poecal::ingest::bag::write::BagCounts, String> {
    if !matches!(
        tracker_cfg.format,
        poecal::ingest::Sensor::Tmac | poecal::ingest::Sensor::Smr1
    ) {
        return Err(format!(
            "tracker format {:?}: a bag carries a 6D pose (tmac) or one point (smr1)",
            tracker_cfg.format
        ));
    }
    let mut q = Vec::new();
    let j = poecal::ingest::ingest_joints(dir, joints_cfg, limits, &mut q).map_err(|e| e.to_string())?;
    let t = poecal::ingest::ingest_tracker(dir, tracker_cfg, &mut q).map_err(|e| e.to_string())?;
    poecal::ingest::bag::write::write_session_bag(out, layout, &j, &t).map_err(|e| e.to_string())
}

/// `poecal simulate-sockets`: a ball-in-socket recording with its hidden truth.
pub fn simulate_sockets(a: crate::cli::SimulateSocketsArgs) -> Result<()> {
    use poecal::sim::sockets::{SocketSimFile, render_folders, render_truth};
    let text = poecal::textfile::read_text(&a.config, "simulation config")
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.config.display()))?;
    let cfg: SocketSimFile = toml::from_str(&text)
        .with_context(|| format!("{}: invalid socket simulation config", a.config.display()))?;
    let dir = a.config.parent().unwrap_or(Path::new("."));
    let urdf_path = dir.join(&cfg.urdf);
    let urdf = poecal::textfile::read_text(&urdf_path, "URDF")
        .map_err(|e| anyhow::anyhow!("{}: {e}", urdf_path.display()))?;
    let spec = poecal::robot::urdf::ImportSpec {
        base: &cfg.base,
        tip: &cfg.tip,
        tool: None,
        source_path: cfg.urdf.clone(),
    };
    let arm = poecal::robot::urdf::import(&urdf, &urdf_path.display().to_string(), &spec)?;
    let t0 = Instant::now();
    let s = cfg
        .simulate(&arm)
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.config.display()))?;
    let out = a.out.clone().unwrap_or_else(|| dir.to_path_buf());
    let mut files = render_folders(&s.data);
    files.push(("truth.toml".into(), render_truth(&s)));
    files.push(("truth_model.toml".into(), s.truth.to_toml_string()?));
    for (name, body) in &files {
        let path = out.join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
        }
        catalog::atomic::write_text(&path, body)?;
    }
    let nominal = poecal::measurement::sockets::SocketState::start(&arm, &s.data);
    let spread = poecal::measurement::sockets::pooled_consistency(
        &poecal::measurement::sockets::consistency(&nominal, &s.data),
    );
    println!(
        "simulated {} configurations in {} sockets of {} fixture positions in {:.2} s; nominal consistency {:.3} mm (RMS)",
        s.data.configs.len(),
        s.data.sockets.len(),
        s.data.fixtures.len(),
        t0.elapsed().as_secs_f64(),
        spread * 1e3
    );
    for (name, body) in &files {
        println!("  {:<18} {:>9} bytes", name, body.len());
    }
    Ok(())
}
