//! A calibrated model's joint compliances ↔ the `joint_compliance` table: one row per joint
//! when the model is compliant, none for a rigid one.

use super::columns::JointCompliance;
use crate::measurement::ParameterEstimate;
use crate::measurement::unknowns::COMPLIANCE_COMPONENT;
use crate::model::Model;
use crate::table::TableError;
use std::path::Path;

/// The table of `model`'s compliances with their standard deviations from `parameters`
/// (the fit's; a joint not among them was not estimated: std NaN).
pub fn joint_compliance(model: &Model, parameters: &[ParameterEstimate]) -> JointCompliance {
    let mut t = JointCompliance {
        joint: Vec::new(),
        name: Vec::new(),
        compliance: Vec::new(),
        std: Vec::new(),
        estimated: Vec::new(),
    };
    let Some(c) = &model.compliance else {
        return t;
    };
    for (i, j) in model.joints.iter().enumerate() {
        let p = parameters
            .iter()
            .find(|p| p.component == COMPLIANCE_COMPONENT && p.frame == i);
        t.joint.push(i as i64 + 1);
        t.name.push(j.name.clone());
        t.compliance.push(c[i]);
        t.std.push(p.map_or(f64::NAN, |p| p.std));
        t.estimated.push(p.is_some());
    }
    t
}

/// `model` with the compliances of table `t` (read from `path`); unchanged for a table
/// without rows. The rows must be the model's joints, in order. Without inertias the
/// compliances act only where the poses carry measured torques.
pub fn with_joint_compliance(
    mut model: Model,
    t: &JointCompliance,
    path: &Path,
) -> Result<Model, TableError> {
    if t.joint.is_empty() {
        return Ok(model);
    }
    let bad = |message: String| TableError::Io {
        path: path.display().to_string(),
        message,
    };
    let names: Vec<&str> = model.joints.iter().map(|j| j.name.as_str()).collect();
    let got: Vec<&str> = t.name.iter().map(|s| s.as_str()).collect();
    if got != names {
        return Err(bad(format!(
            "column 'name': the joints {got:?} are not the model {}'s {names:?}: the table belongs to another model",
            model.name
        )));
    }
    model.compliance = Some(t.compliance.clone());
    Ok(model)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::table::codec::Table;

    #[test]
    fn compliances_round_trip_and_a_rigid_model_has_no_rows() {
        let mut m = crate::testkit::pa10();
        assert!(joint_compliance(&m, &[]).joint.is_empty());
        m.mass = Some(crate::model::inertia::MassProperties::new(vec![
            crate::model::inertia::Body::massless();
            7
        ]));
        m.compliance = Some((0..7).map(|i| 1e-4 * i as f64).collect());
        let p = ParameterEstimate {
            name: "j2.c".into(),
            frame: 1,
            component: COMPLIANCE_COMPONENT,
            value: 1e-4,
            std: 2e-5,
        };
        let t = joint_compliance(&m, &[p]);
        let df = t.encode().unwrap();
        let back = JointCompliance::decode(&df, 7, Path::new("c.parquet")).unwrap();
        assert_eq!(back.estimated.iter().filter(|e| **e).count(), 1);
        assert_eq!(back.std[1], 2e-5);
        let mut rigid = m.clone();
        rigid.compliance = None;
        let again = with_joint_compliance(rigid.clone(), &back, Path::new("c.parquet")).unwrap();
        assert_eq!(again.compliance, m.compliance);
        rigid.joints[3].name = "other".into();
        let e = with_joint_compliance(rigid, &back, Path::new("c.parquet")).unwrap_err();
        assert!(
            e.to_string().contains("c.parquet") && e.to_string().contains("another model"),
            "{e}"
        );
    }
}
