//! Stage `summarize`: one row per `verification_summary` table it uses — the calibrated
//! model's mean ΔP / ΔR on its calibration poses and on the verification poses. With the
//! paper's experiments as inputs this is the layout of Table 1 (`paper_table1`).

use super::{Kind, Params, StageCtx, StageError, Tables};
use crate::table;
use polars::prelude::*;
use std::path::Path;

pub fn kind() -> Kind {
    Kind {
        name: "summarize",
        summary: "one row per verification_summary table: calibrated ΔP, ΔR on calibration and verification poses",
        params: &[
            ("labels", "table names", "row labels, one per used table"),
            (
                "means_by_size",
                "false",
                "append one row per calibration-set size with the means (Fig. 5)",
            ),
        ],
        uses: &["verification_summary…"],
        writes: &["paper_table1"],
        run,
    }
}

fn pick(df: &DataFrame, name: &str, set: &str, model: &str, col: &str) -> Result<f64, StageError> {
    let path = Path::new(name);
    let sets = df
        .column("set")
        .and_then(|c| c.str().cloned())
        .map_err(|e| StageError::Other(e.to_string()))?;
    let models = df
        .column("model")
        .and_then(|c| c.str().cloned())
        .map_err(|e| StageError::Other(e.to_string()))?;
    let vals = table::f64_column(df, col, path)?;
    for k in 0..df.height() {
        if sets.get(k) == Some(set) && models.get(k) == Some(model) {
            return Ok(vals[k]);
        }
    }
    Err(StageError::Other(format!(
        "{name}: no row set = {set}, model = {model}"
    )))
}

fn run(ctx: &StageCtx, inputs: &Tables, p: &Params) -> Result<Tables, StageError> {
    let labels: Vec<String> = match p.0.get("labels") {
        Some(toml::Value::Array(a)) => a.iter().map(|v| v.as_str().unwrap_or("").to_string()).collect(),
        Some(v) => {
            return Err(StageError::Param {
                name: "labels".into(),
                message: format!("expected a list of strings, found {v}"),
            });
        }
        None => ctx.uses.clone(),
    };
    if labels.len() != ctx.uses.len() {
        return Err(StageError::Param {
            name: "labels".into(),
            message: format!("{} labels for {} tables", labels.len(), ctx.uses.len()),
        });
    }
    let mut rows: Vec<[f64; 5]> = Vec::new();
    for (i, name) in ctx.uses.iter().enumerate() {
        let df = ctx.input(inputs, i)?;
        rows.push([
            pick(df, name, "calibration", "calibrated", "n_poses")?,
            pick(df, name, "calibration", "calibrated", "mean_pos_err_m")?,
            pick(df, name, "calibration", "calibrated", "mean_rot_err_rad")?,
            pick(df, name, "verification", "calibrated", "mean_pos_err_m")?,
            pick(df, name, "verification", "calibrated", "mean_rot_err_rad")?,
        ]);
    }
    let mut labels = labels;
    let mut sources = ctx.uses.clone();
    if p.bool("means_by_size", false)? {
        let sizes: std::collections::BTreeSet<i64> = rows.iter().map(|r| r[0] as i64).collect();
        for n in sizes.into_iter().rev() {
            let g: Vec<&[f64; 5]> = rows.iter().filter(|r| r[0] as i64 == n).collect();
            let mean = |k: usize| g.iter().map(|r| r[k]).sum::<f64>() / g.len() as f64;
            let row = [n as f64, mean(1), mean(2), mean(3), mean(4)];
            labels.push(format!("mean of {} sets of {n}", g.len()));
            sources.push(String::new());
            rows.push(row);
        }
    }
    let col = |k: usize| rows.iter().map(|r| r[k]).collect::<Vec<f64>>();
    let out = table::frame_from(vec![
        Column::new("type".into(), labels),
        Column::new("source".into(), sources),
        Column::new(
            "n_calibration_poses".into(),
            rows.iter().map(|r| r[0] as i64).collect::<Vec<_>>(),
        ),
        Column::new(
            "calibration_pos_err_mm".into(),
            col(1).iter().map(|x| x * 1e3).collect::<Vec<_>>(),
        ),
        Column::new("calibration_rot_err_rad".into(), col(2)),
        Column::new(
            "verification_pos_err_mm".into(),
            col(3).iter().map(|x| x * 1e3).collect::<Vec<_>>(),
        ),
        Column::new("verification_rot_err_rad".into(), col(4)),
    ])?;
    ctx.outputs(vec![out])
}
