//! `poecal bench ingest --format mcap`: the bench session (1 h at 1 kHz by default) ingested
//! from its CSV logs and from the same samples as a ROS 2 bag, in the same run, each in a
//! child process (wall time, rows per second, peak RSS); best of two runs of each, taken
//! alternately.

use super::timed_child;
use anyhow::{Context, Result, anyhow};
use poecal::catalog;
use poecal::ingest::SessionFile;
use poecal::model::Model;
use std::path::Path;
use std::time::Instant;

/// Data lines of a CSV file (lines after the header).
fn data_lines(p: &Path) -> Result<u64> {
    let b = std::fs::read(p).with_context(|| format!("reading {}", p.display()))?;
    Ok(memchr::memchr_iter(b'\n', &b).count().saturating_sub(1) as u64)
}

pub fn csv_vs_bag(dir: &Path, nominal: &Model, keep: bool, rounds: usize) -> Result<()> {
    let csv_session = dir.join("session.toml");
    let sf = SessionFile::load(&csv_session)?;
    let (Some(jc), Some(tc)) = (&sf.joints, &sf.tracker) else {
        return Err(anyhow!("the bench session has no [joints] / [tracker]"));
    };
    let limits: Vec<(f64, f64)> = nominal.joints.iter().map(|j| (j.lower, j.upper)).collect();
    let layout = super::sim::bag_layout(nominal, false, None, true);
    let t0 = Instant::now();
    let counts = super::sim::logs_to_bag(dir, jc, tc, &limits, &layout, &dir.join("session.mcap"))
        .map_err(|e| anyhow!(e))?;
    let text = poecal::ingest::bag::write::session_toml(
        &sf.robot,
        &sf.model,
        &sf.recorded_at,
        "session.mcap",
        &layout,
        false,
    );
    let bag_session = dir.join("session-bag.toml");
    catalog::atomic::write_text(&bag_session, &text)?;
    let csv_bytes =
        std::fs::metadata(dir.join(&jc.path))?.len() + std::fs::metadata(dir.join(&tc.path))?.len();
    println!(
        "  as a bag: {} JointState ({} names each) + {} PoseStamped messages, {:.1} MB (zstd chunks) vs {:.1} MB of CSV ({:.1} s to write)",
        counts.joint_messages,
        layout.joint_names.len() + layout.extra_joints.len(),
        counts.tracker_messages,
        counts.bytes as f64 / 1e6,
        csv_bytes as f64 / 1e6,
        t0.elapsed().as_secs_f64()
    );
    let csv_rows = data_lines(&dir.join(&jc.path))? + data_lines(&dir.join(&tc.path))?;
    let bag_rows = (counts.joint_messages + counts.tracker_messages) as u64;
    let (cs, bs) = (
        csv_session.display().to_string(),
        bag_session.display().to_string(),
    );
    let (co, bo) = (
        dir.join("tables-csv").display().to_string(),
        dir.join("tables-bag").display().to_string(),
    );
    let mut best: [(f64, Option<u64>, String); 2] = [
        (f64::INFINITY, None, String::new()),
        (f64::INFINITY, None, String::new()),
    ];
    let rounds = rounds.max(1);
    let mut ratios = Vec::with_capacity(rounds);
    for r in 0..rounds {
        let mut t_round = [0.0; 2];
        // CSV first in even rounds, the bag first in odd ones.
        for k in [r % 2, 1 - r % 2] {
            let (s, o) = [(&cs, &co), (&bs, &bo)][k];
            let (t, out, kb) = timed_child(&["ingest", "--session", s, "--out", o])?;
            t_round[k] = t;
            if t < best[k].0 {
                best[k] = (t, kb, out);
            }
        }
        ratios.push(t_round[1] / t_round[0]);
    }
    print!("{}{}", best[0].2, best[1].2);
    let mb = |kb: Option<u64>| kb.map_or("n/a".to_string(), |k| format!("{:.0} MB", k as f64 / 1024.0));
    println!("  path   rows        wall s   rows/s         peak RSS   (ingest, best of {rounds})");
    for (name, rows, (t, kb, _)) in [("csv", csv_rows, &best[0]), ("mcap", bag_rows, &best[1])] {
        println!(
            "  {name:<5}  {rows:>10}  {t:>6.2}   {:>12.0}   {}",
            rows as f64 / t,
            mb(*kb)
        );
    }
    println!(
        "  bag / CSV wall time, per round in order (CSV first in rounds 1, 3, …): {} (best of each: {:.2})",
        ratios
            .iter()
            .map(|r| format!("{r:.2}"))
            .collect::<Vec<_>>()
            .join(" "),
        best[1].0 / best[0].0
    );
    ratios.sort_by(f64::total_cmp);
    let ratio = ratios[ratios.len() / 2];
    println!(
        "  bag / CSV wall time, median of {rounds} rounds: {ratio:.2} (target ≤ 1.0: the bag path {} the CSV path)",
        if ratio <= 1.0 {
            "is no slower than"
        } else {
            "is SLOWER than"
        }
    );
    if !keep {
        let _ = std::fs::remove_dir_all(dir);
    }
    Ok(())
}
