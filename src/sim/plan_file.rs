//! Reading a plan (`poecal plan`'s `plan.csv`: `order,pose_id,q1_deg … qn_deg|qn_m,dwell_s`)
//! back as the simulator's targets, so that `plan → simulate → run` closes the loop. The
//! header must name one column per joint of the model with its unit (deg for revolute,
//! m for prismatic joints); errors name the file, line and column.

use super::session::SimError;
use crate::model::{JointKind, Model};

/// The plan's poses in file order: joint values (rad, m) and dwell (s).
pub fn parse_plan_csv(text: &str, model: &Model, path: &str) -> Result<Vec<(Vec<f64>, f64)>, SimError> {
    let bad = |line: usize, m: String| SimError::Config(format!("{path}:{line}: {m}"));
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(bad(
            1,
            "the plan is empty (expected a header order,pose_id,q1_deg,…,dwell_s)".into(),
        ));
    };
    let want: Vec<String> = std::iter::once("order".to_string())
        .chain(std::iter::once("pose_id".to_string()))
        .chain(model.joints.iter().enumerate().map(|(i, j)| match j.kind {
            JointKind::Revolute => format!("q{}_deg", i + 1),
            JointKind::Prismatic => format!("q{}_m", i + 1),
        }))
        .chain(std::iter::once("dwell_s".to_string()))
        .collect();
    let got: Vec<&str> = header
        .trim_start_matches('\u{feff}')
        .split(',')
        .map(str::trim)
        .collect();
    if got != want {
        return Err(bad(
            1,
            format!(
                "header is {}; for the model {} ({} joints) it must be {}",
                got.join(","),
                model.name,
                model.n_joints(),
                want.join(",")
            ),
        ));
    }
    let mut out = Vec::new();
    for (i, l) in lines {
        let cells: Vec<&str> = l.split(',').map(str::trim).collect();
        if cells.len() != want.len() {
            return Err(bad(
                i + 1,
                format!("{} fields, the header has {}", cells.len(), want.len()),
            ));
        }
        let mut v = Vec::with_capacity(cells.len());
        for (c, name) in cells.iter().zip(&want) {
            match c.parse::<f64>() {
                Ok(x) if x.is_finite() => v.push(x),
                _ => {
                    return Err(bad(
                        i + 1,
                        format!("column '{name}': '{c}' is not a finite number"),
                    ));
                }
            }
        }
        let q: Vec<f64> = model
            .joints
            .iter()
            .zip(&v[2..2 + model.n_joints()])
            .map(|(j, x)| match j.kind {
                JointKind::Revolute => x.to_radians(),
                JointKind::Prismatic => *x,
            })
            .collect();
        let dwell = v[v.len() - 1];
        if dwell <= 0.0 {
            return Err(bad(i + 1, format!("column 'dwell_s': {dwell} must be positive")));
        }
        out.push((q, dwell));
    }
    if out.is_empty() {
        return Err(bad(2, "the plan has a header but no poses".into()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plan_reads_back_and_bad_plans_are_named() {
        let m = Model::from_toml_file(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/datasets/models/pa10.toml"
        )))
        .unwrap();
        let head = "order,pose_id,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,q7_deg,dwell_s\n";
        let ok = format!("{head}0,12,0,30,0,60,0,30,90,2.000\n1,4,10,20,0,50,0,30,0,1.5\n");
        let p = parse_plan_csv(&ok, &m, "plan.csv").unwrap();
        assert_eq!(p.len(), 2);
        assert!((p[0].0[1] - 30f64.to_radians()).abs() < 1e-15 && (p[1].1 - 1.5).abs() < 1e-15);
        for (text, want) in [
            ("", "plan.csv:1: the plan is empty"),
            ("order,pose_id,q1_deg,dwell_s\n0,1,0,2\n", "plan.csv:1: header is"),
            (
                &format!("{head}0,1,0,30,0,60,0,30\n") as &str,
                "plan.csv:2: 8 fields, the header has 10",
            ),
            (
                &format!("{head}0,1,0,30,0,NaN,0,30,0,2\n"),
                "column 'q4_deg': 'NaN'",
            ),
            (
                &format!("{head}0,1,0,30,0,60,0,30,0,0\n"),
                "column 'dwell_s': 0 must be positive",
            ),
            (head, "no poses"),
        ] {
            let e = parse_plan_csv(text, &m, "plan.csv").unwrap_err().to_string();
            assert!(e.contains(want), "{e}");
        }
    }
}
