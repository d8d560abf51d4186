//! `poecal plan`: plan the next calibration session — the planning pipeline (default
//! `pipelines/plan.toml`) on a planning session, then `OUT/plan.csv` for the controller:
//! the poses in visiting order, joint targets in degrees (m for prismatic joints), dwell.

use super::run::SingleRun;
use crate::cli::PlanArgs;
use anyhow::{Context, Result};
use poecal::catalog::{RunFolder, atomic};
use poecal::ingest::Session;
use poecal::model::{JointKind, Model};
use poecal::pipeline::RunOptions;
use poecal::table::codec;
use std::fmt::Write;
use std::path::Path;

/// The plan as the controller reads it.
pub fn plan_csv(model: &Model, rows: &[codec::PlanRow]) -> String {
    let mut s = String::from("order,pose_id");
    for (i, j) in model.joints.iter().enumerate() {
        let unit = match j.kind {
            JointKind::Revolute => "deg",
            JointKind::Prismatic => "m",
        };
        let _ = write!(s, ",q{}_{unit}", i + 1);
    }
    s.push_str(",dwell_s\n");
    for r in rows {
        let _ = write!(s, "{},{}", r.order, r.pose_id);
        for (q, j) in r.q.iter().zip(&model.joints) {
            match j.kind {
                JointKind::Revolute => write!(s, ",{:.6}", q.to_degrees()),
                JointKind::Prismatic => write!(s, ",{q:.6}"),
            }
            .ok();
        }
        let _ = writeln!(s, ",{:.3}", r.dwell_s);
    }
    s
}

pub fn run(a: PlanArgs, quiet: bool) -> Result<()> {
    let run = SingleRun {
        pipeline: a.pipeline.clone(),
        opts: RunOptions {
            out: a.out.clone(),
            set: a.set.clone(),
            session: a.session.clone(),
            ..RunOptions::default()
        },
        rerun: Some("off".into()),
    };
    let report = super::run::run_single(run, quiet)?;
    let folder = RunFolder::at(&report.out);
    let name = report
        .tables_of("plan")
        .first()
        .map(|s| s.to_string())
        .context("the pipeline writes no plan table (a stage of kind plan_order)")?;
    let (pipeline, _) = poecal::pipeline::load(&a.pipeline, &a.set)?;
    let session = a.session.clone().unwrap_or_else(|| {
        a.pipeline
            .parent()
            .unwrap_or(Path::new("."))
            .join(&pipeline.session)
    });
    let model = Session::open(&session, false)?.model;
    let rows = codec::decode_plan(&folder.read(&name)?, model.n_joints(), &folder.table_path(&name))?;
    let csv = folder.file("plan.csv");
    atomic::write_text(&csv, &plan_csv(&model, &rows))?;
    println!("  plan: {} ({} poses)", csv.display(), rows.len());
    Ok(())
}
