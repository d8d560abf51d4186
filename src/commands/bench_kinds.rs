//! `poecal bench kinds`: the measurement kinds against the hidden truth.
//!
//! 1. The bundled 1-SMR and 3-marker sessions through their pipelines (`pipelines/points.toml`,
//!    `pipelines/markers.toml`): the held-out ΔP against the measurements and against the
//!    truth, beside the session's unmodelled-error floor (the truth check of `poecal
//!    simulate`: calibration on the true points).
//! 2. A simulated 6D session with an orientation error per pose (default 0.3°) and about
//!    2 mm of unmodelled error (joint compliance): the default pipeline with `pose` and with
//!    `pose_twist` (register, select and calibrate alike), held-out ΔP and ΔR, over several
//!    hold-out splits.

use super::load_model;
use crate::cli::BenchKindsArgs;
use anyhow::{Context, Result};
use poecal::identification::{DeviationSummary, PoseDeviation};
use poecal::measurement::Estimate;
use poecal::sim::session::{self, Session, SessionConfig};
use poecal::table::{self, codec};
use poecal::{catalog, sim};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn read(dir: &Path, t: &str) -> Result<polars::prelude::DataFrame> {
    Ok(table::read_table(&dir.join(format!("{t}.parquet")))?)
}

/// Held-out figures of one run: (measured, against the truth) summaries.
struct HeldOut {
    measured: DeviationSummary,
    truth: DeviationSummary,
}

/// The verification poses of a run folder against the truth of `s`.
fn held_out(dir: &Path, s: &Session, n_joints: usize, nominal: &poecal::model::Model) -> Result<HeldOut> {
    let vs = codec::VerificationSummary::decode(
        &read(dir, "verification_summary")?,
        Path::new("verification_summary"),
    )?;
    let measured = *vs
        .get("verification", "calibrated")
        .context("no verification row")?;
    let reg = codec::Registration::decode(&read(dir, "registration")?, Path::new("registration"))?;
    let cal = codec::decode_calibrated_frames(
        nominal,
        &read(dir, "calibrated_frames")?,
        Path::new("calibrated_frames"),
    )?;
    let offsets = s.point_offsets();
    let mut est = Estimate::of(&cal);
    if offsets.len() > 1 {
        est.offsets =
            codec::decode_marker_offsets(&read(dir, "calibrated_markers")?, Path::new("calibrated_markers"))?
                .1;
    }
    // Windows (t_start, t_end) and joints of every pose, from the dwell table.
    let points = offsets.is_empty().then_some("poses").unwrap_or("points");
    let df = read(dir, points)?;
    let p = Path::new(points);
    use codec::{Table, columns};
    let (ids, t0, t1, q_cols) = if offsets.is_empty() {
        let t = columns::Poses::decode(&df, n_joints, p)?;
        (t.pose_id, t.t_start_ns, t.t_end_ns, t.q)
    } else {
        let t = columns::Points::decode(&df, n_joints, p)?;
        (t.pose_id, t.t_start_ns, t.t_end_ns, t.q)
    };
    let mut window: BTreeMap<i64, (i64, i64, Vec<f64>)> = BTreeMap::new();
    for k in 0..ids.len() {
        window.insert(ids[k], (t0[k], t1[k], q_cols.row(k)));
    }
    let v = read(dir, "verification")?;
    let columns::Verification {
        pose_id: vid, set, ..
    } = columns::Verification::decode(&v, n_joints, Path::new("verification"))?;
    let mut devs: Vec<PoseDeviation> = Vec::new();
    for (id, set) in vid.iter().zip(&set) {
        let Some((a, b, q)) = window.get(id).filter(|_| set == "verification") else {
            continue;
        };
        let dwell = sim::truth::dwell_at(s, *a, *b).with_context(|| format!("pose {id}: no true dwell"))?;
        devs.push(sim::truth::deviation_from_truth(
            s,
            &reg.t_base_tracker,
            dwell,
            &est,
            q,
            &offsets,
        ));
    }
    Ok(HeldOut {
        measured,
        truth: DeviationSummary::from_deviations(&devs),
    })
}

/// The session of a `simulate.toml`, in memory.
fn simulated(config: &Path) -> Result<(Session, poecal::model::Model)> {
    let text = std::fs::read_to_string(config).with_context(|| format!("reading {}", config.display()))?;
    let cfg: SessionConfig =
        toml::from_str(&text).with_context(|| format!("{}: invalid config", config.display()))?;
    let dir = config.parent().unwrap_or(Path::new("."));
    let nominal = load_model(&dir.join(&cfg.model))?;
    Ok((session::simulate(&nominal, &cfg)?, nominal))
}

/// The truth check's floor lines, from `poecal simulate`.
fn floor_line(config: &Path, scratch: &Path) -> Result<String> {
    let out = super::child(&[
        "simulate",
        "--config",
        &config.display().to_string(),
        "--out",
        &scratch.display().to_string(),
    ])?;
    Ok(out
        .lines()
        .filter(|l| l.starts_with("truth check"))
        .collect::<Vec<_>>()
        .join("\n         "))
}

fn bundled(a: &BenchKindsArgs) -> Result<()> {
    println!("bundled point sessions through their pipelines (held-out poses; ΔP mean):");
    for (name, pipeline) in [
        ("pa10-sim-smr1", "pipelines/points.toml"),
        ("pa10-sim-markers", "pipelines/markers.toml"),
    ] {
        let config = PathBuf::from("datasets").join(name).join("simulate.toml");
        let (s, nominal) = simulated(&config)?;
        let out = a.dir.join(name);
        super::child(&[
            "run",
            pipeline,
            "--out",
            &out.display().to_string(),
            "--rerun",
            "off",
            "-q",
            "--force",
        ])?;
        let h = held_out(&out, &s, nominal.n_joints(), &nominal)?;
        println!(
            "  {name:<17} {pipeline:<23} {} poses: vs measured {:.4} mm, vs truth {:.4} mm",
            h.truth.n_poses,
            h.measured.mean_pos_m * 1e3,
            h.truth.mean_pos_m * 1e3
        );
        println!(
            "    floor: {}",
            floor_line(&config, &a.dir.join(format!("{name}-sim")))?
        );
    }
    Ok(())
}

/// The 6D session of part 2: written to `dir` with its session file.
fn six_d_session(a: &BenchKindsArgs, dir: &Path) -> Result<(Session, poecal::model::Model)> {
    let model_path =
        std::fs::canonicalize("datasets/models/pa10.toml").context("run from the repository root")?;
    let text = format!(
        "seed = {}\nmodel = \"{}\"\nn_poses = {}\njoint_rate_hz = 20.0\ntracker_rate_hz = 10.0\ntracker_rot_dwell_noise_deg = {}\ncompliance_rad_per_nm = {}\n",
        a.seed,
        model_path.display(),
        a.poses,
        a.rot_noise_deg,
        a.compliance_rad_per_nm
    );
    std::fs::create_dir_all(dir)?;
    let config = dir.join("simulate.toml");
    catalog::atomic::write_text(&config, &text)?;
    let floor = floor_line(&config, dir)?;
    let sf = std::fs::read_to_string("datasets/pa10-sim/session.toml")?
        .replace("../models/pa10.toml", &model_path.display().to_string());
    catalog::atomic::write_text(&dir.join("session.toml"), &sf)?;
    println!(
        "\n6D session: {} dwells, orientation error {}° per pose (1σ per axis), compliance {} rad/(N·m)\n  floor: {floor}",
        a.poses, a.rot_noise_deg, a.compliance_rad_per_nm
    );
    simulated(&config)
}

pub fn kinds(a: BenchKindsArgs) -> Result<()> {
    let _ = std::fs::remove_dir_all(&a.dir);
    bundled(&a)?;
    let sdir = a.dir.join("six-d");
    let (s, nominal) = six_d_session(&a, &sdir)?;
    let session = sdir.join("session.toml").display().to_string();
    println!("  split  kind        held-out  vs measured ΔP (mm)  ΔR (rad) | vs truth ΔP (mm)  ΔR (rad)");
    let mut means: BTreeMap<&str, (f64, f64)> = BTreeMap::new();
    for split in 1..=a.splits {
        for kind in ["pose", "pose_twist"] {
            let out = a.dir.join(format!("six-d-{kind}-{split}"));
            let mut args: Vec<String> = [
                "run",
                "pipelines/default.toml",
                "--session",
                &session,
                "--rerun",
                "off",
                "-q",
            ]
            .iter()
            .map(|x| x.to_string())
            .collect();
            args.extend(["--out".into(), out.display().to_string()]);
            for set in [
                format!("register.measurement={kind}"),
                format!("select.measurement={kind}"),
                format!("calibrate.measurement={kind}"),
                format!("split.seed={split}"),
                format!("split.verify={}", a.verify),
            ] {
                args.extend(["--set".into(), set]);
            }
            super::child(&args.iter().map(|x| x.as_str()).collect::<Vec<_>>())?;
            let h = held_out(&out, &s, nominal.n_joints(), &nominal)?;
            println!(
                "  {split:>5}  {kind:<10}  {:>8}  {:>19.4}  {:>8.6} | {:>16.4}  {:>8.6}",
                h.truth.n_poses,
                h.measured.mean_pos_m * 1e3,
                h.measured.mean_rot_rad,
                h.truth.mean_pos_m * 1e3,
                h.truth.mean_rot_rad
            );
            let e = means.entry(kind).or_default();
            e.0 += h.measured.mean_pos_m / a.splits as f64;
            e.1 += h.truth.mean_pos_m / a.splits as f64;
        }
    }
    for (kind, (m, t)) in &means {
        println!(
            "  mean   {kind:<10}  held-out ΔP vs measured {:.4} mm, vs truth {:.4} mm",
            m * 1e3,
            t * 1e3
        );
    }
    if !a.keep {
        let _ = std::fs::remove_dir_all(&a.dir);
    }
    Ok(())
}
