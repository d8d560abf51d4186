//! Cross-validation inside stage `calibrate`: the settings its parameters name, the choice,
//! and the summary lines that say what was chosen and why.

use super::CalibrateParams;
use crate::measurement::cv::{CvResult, Rule, Setting};
use crate::measurement::prior::Candidate;
use crate::stages::params::ParamError;

/// λ for a summary line: 0, or 1e-6.
pub(super) fn lambda(l: f64) -> String {
    if l == 0.0 { "0".into() } else { format!("{l:e}") }
}

/// The candidates of `cv_candidates`.
pub(super) fn candidates(p: &CalibrateParams) -> Result<Vec<Candidate>, ParamError> {
    if p.cv_candidates.is_empty() {
        return Err(ParamError::new(
            "cv_candidates",
            "needs at least one candidate model",
        ));
    }
    p.cv_candidates
        .iter()
        .map(|s| {
            s.parse::<Candidate>()
                .map_err(|m| ParamError::new("cv_candidates", m))
        })
        .collect()
}

/// Every (candidate, λ) of `cv_candidates` × `cv_lambdas`, candidates outermost.
pub(super) fn settings(p: &CalibrateParams) -> Result<Vec<Setting>, ParamError> {
    if p.cv_lambdas.is_empty() {
        return Err(ParamError::new(
            "cv_lambdas",
            "needs at least one value (0 = plain least squares)",
        ));
    }
    if let Some(l) = p.cv_lambdas.iter().find(|l| !(**l >= 0.0 && l.is_finite())) {
        return Err(ParamError::new(
            "cv_lambdas",
            format!("values must be zero or positive, got {l}"),
        ));
    }
    let mut out = Vec::new();
    for candidate in candidates(p)? {
        for &lambda in &p.cv_lambdas {
            out.push(Setting { candidate, lambda });
        }
    }
    Ok(out)
}

/// What cross-validation chose and why: the chosen score, the full fit's, and every
/// setting that could not be fitted on some fold.
pub(super) fn notes(cv: &CvResult, n: usize, seed: u64, registered_per_fold: bool) -> Vec<String> {
    let c = cv.chosen();
    let mm = |x: f64| x * 1e3;
    let n_fitted = cv.scores.iter().filter(|s| s.test_pos_m.is_finite()).count();
    let why = match cv.rule {
        Rule::Min => format!("the lowest of {n_fitted} settings"),
        Rule::OneSe if cv.chosen == cv.lowest => {
            format!("the lowest of {n_fitted} settings, and none simpler within one standard error")
        }
        Rule::OneSe => {
            let l = &cv.scores[cv.lowest];
            format!(
                "the simplest within one standard error of the lowest, {} λ = {} at {:.4} ± {:.4} mm",
                l.setting.candidate,
                lambda(l.setting.lambda),
                mm(l.test_pos_m),
                mm(l.test_pos_se_m)
            )
        }
    };
    let mut lines = vec![format!(
        "calibrate: cross-validation ({} folds{} of {n} poses, seed {seed}{}): chose {} with λ = {}: held-out ΔP {:.4} ± {:.4} mm ({why})",
        cv.folds,
        if cv.repeats > 1 {
            format!(" × {} repeats", cv.repeats)
        } else {
            String::new()
        },
        if registered_per_fold {
            ", each fold registered on its own training poses"
        } else {
            ""
        },
        c.setting.candidate,
        lambda(c.setting.lambda),
        mm(c.test_pos_m),
        mm(c.test_pos_se_m),
    )];
    let others: Vec<String> = cv
        .scores
        .iter()
        .filter(|s| s.test_pos_m.is_finite())
        .map(|s| {
            format!(
                "{} λ {}: {:.4}",
                s.setting.candidate,
                lambda(s.setting.lambda),
                mm(s.test_pos_m)
            )
        })
        .collect();
    lines.push(format!(
        "calibrate: cross-validation held-out ΔP (mm): {}",
        others.join(", ")
    ));
    for s in cv.scores.iter().filter(|s| s.failure.is_some()) {
        lines.push(format!(
            "calibrate: cross-validation: {} λ {} not fitted ({})",
            s.setting.candidate,
            lambda(s.setting.lambda),
            s.failure.as_deref().unwrap_or("")
        ));
    }
    lines
}
