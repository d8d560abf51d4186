//! Stage `summarize`: one row per `verification_summary` table it uses — the calibrated
//! model's mean ΔP / ΔR on its calibration poses and on the verification poses. With the
//! paper's experiments as inputs this is the layout of Table 1 (`paper_table1`).

use super::params::{Check, ParamError};
use super::{Outputs, Port, StageCtx, StageError, StageKind};
use crate::table::codec::{self, Table1Row, VerificationSummary};

crate::stage_params! {
    /// Parameters of stage `summarize`.
    pub struct SummarizeParams {
        labels: Vec<String> = Vec::new() => "row labels, one per used table (empty: the table names)",
        means_by_size: bool = false => "append one row per calibration-set size with the means (Fig. 5)",
    }
}

impl Check for SummarizeParams {}

/// Stage kind `summarize`.
pub struct Summarize;

impl StageKind for Summarize {
    type Params = SummarizeParams;
    const NAME: &'static str = "summarize";
    const SUMMARY: &'static str =
        "one row per verification_summary table: calibrated ΔP, ΔR on calibration and verification poses";
    const INPUTS: &'static [Port] = &[Port::many("summaries", "verification_summary")];
    const OUTPUTS: &'static [Port] = &[Port::one("table", "paper_table1")];

    fn run(ctx: &StageCtx, p: &SummarizeParams) -> Result<Outputs, StageError> {
        let inputs = ctx.inputs("summaries");
        let table_name = |i: &super::Input| {
            i.path()
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| i.name.clone())
        };
        let labels: Vec<String> = if p.labels.is_empty() {
            inputs.iter().map(table_name).collect()
        } else {
            p.labels.clone()
        };
        if labels.len() != inputs.len() {
            return Err(ParamError::new(
                "labels",
                format!("{} labels for {} tables", labels.len(), inputs.len()),
            )
            .into());
        }
        let mut rows = Vec::new();
        for (input, label) in inputs.iter().zip(labels) {
            let s = VerificationSummary::decode(&input.df, input.path())?;
            let get = |set: &str| {
                s.get(set, "calibrated").copied().ok_or_else(|| StageError::Data {
                    table: input.name.clone(),
                    message: format!("no row set = {set}, model = calibrated"),
                })
            };
            let (cal, ver) = (get("calibration")?, get("verification")?);
            rows.push(Table1Row {
                label,
                source: table_name(input),
                n_calibration_poses: cal.n_poses as i64,
                calibration_pos_err_m: cal.mean_pos_m,
                calibration_rot_err_rad: cal.mean_rot_rad,
                verification_pos_err_m: ver.mean_pos_m,
                verification_rot_err_rad: ver.mean_rot_rad,
            });
        }
        if p.means_by_size {
            let sizes: std::collections::BTreeSet<i64> = rows.iter().map(|r| r.n_calibration_poses).collect();
            let mut means = Vec::new();
            for n in sizes.into_iter().rev() {
                let g: Vec<&Table1Row> = rows.iter().filter(|r| r.n_calibration_poses == n).collect();
                let mean = |f: fn(&Table1Row) -> f64| g.iter().map(|r| f(r)).sum::<f64>() / g.len() as f64;
                means.push(Table1Row {
                    label: format!("mean of {} sets of {n}", g.len()),
                    source: String::new(),
                    n_calibration_poses: n,
                    calibration_pos_err_m: mean(|r| r.calibration_pos_err_m),
                    calibration_rot_err_rad: mean(|r| r.calibration_rot_err_rad),
                    verification_pos_err_m: mean(|r| r.verification_pos_err_m),
                    verification_rot_err_rad: mean(|r| r.verification_rot_err_rad),
                });
            }
            rows.extend(means);
        }
        Ok(Outputs::new().table("table", codec::encode_table1(&rows)?))
    }
}
