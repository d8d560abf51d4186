//! Cross-validation inside stage `calibrate`: the settings its parameters name, the choice,
//! and the summary lines that say what was chosen and why.

use super::CalibrateParams;
use crate::measurement::cv::{CvResult, Rule, Setting};
use crate::measurement::prior::Candidate;
use crate::stages::params::ParamError;

/// λ for a summary line: 0, or 1e-6.
pub(super) fn lambda(l: f64) -> String {
    if l == 0.0 {
        return "0".into();
    }
    // Three significant digits, trailing zeros trimmed: 1e-6, 3.2e-7, 1.23e-7.
    let s = format!("{l:.2e}");
    match s.split_once('e') {
        Some((m, e)) => format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.')),
        None => s,
    }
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

/// Every (candidate, λ) of `cv_candidates` × `lambdas` (`cv_lambdas`; 0 alone when that is
/// empty: the grid from the data is taken at run time), candidates outermost; checks them.
pub(super) fn settings(p: &CalibrateParams, lambdas: &[f64]) -> Result<Vec<Setting>, ParamError> {
    if let Some(l) = lambdas.iter().find(|l| !(**l >= 0.0 && l.is_finite())) {
        return Err(ParamError::new(
            "cv_lambdas",
            format!("values must be zero or positive, got {l}"),
        ));
    }
    let lambdas = if lambdas.is_empty() { &[0.0][..] } else { lambdas };
    let mut out = Vec::new();
    for candidate in candidates(p)? {
        for &lambda in lambdas {
            out.push(Setting::new(candidate, lambda));
        }
    }
    Ok(out)
}

/// The λ grid taken from the data (σ̂², grid), for the summary.
pub(super) fn grid_note(s2: f64, grid: &[f64]) -> String {
    let list: Vec<String> = grid.iter().map(|l| lambda(*l)).collect();
    format!(
        "calibrate: cross-validation λ grid from the data: {} (σ̂ = {:.4} mm per coordinate, the plain fit's residual)",
        list.join(", "),
        s2.sqrt() * 1e3
    )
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
                l.setting.name(),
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
        c.setting.name(),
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
                s.setting.name(),
                lambda(s.setting.lambda),
                mm(s.test_pos_m)
            )
        })
        .collect();
    lines.push(format!(
        "calibrate: cross-validation held-out ΔP (mm): {}",
        others.join(", ")
    ));
    if let Some(line) = compliance_note(cv) {
        lines.push(line);
    }
    let unconverged: Vec<String> = cv
        .scores
        .iter()
        .filter(|s| s.unconverged > 0)
        .map(|s| {
            format!(
                "{} λ {} ({} of {})",
                s.setting.name(),
                lambda(s.setting.lambda),
                s.unconverged,
                s.fits
            )
        })
        .collect();
    if !unconverged.is_empty() {
        lines.push(format!(
            "calibrate: cross-validation: fold fits that did not converge (the scores compare them with converged ones): {}",
            unconverged.join(", ")
        ));
    }
    for s in cv.scores.iter().filter(|s| s.failure.is_some()) {
        lines.push(format!(
            "calibrate: cross-validation: {} λ {} not fitted ({})",
            s.setting.name(),
            lambda(s.setting.lambda),
            s.failure.as_deref().unwrap_or("")
        ));
    }
    lines
}

/// Whether cross-validation kept joint compliance, with the best held-out ΔP with and
/// without it (None when no `+compliance` setting was scored).
fn compliance_note(cv: &CvResult) -> Option<String> {
    let best = |with: bool| {
        cv.scores
            .iter()
            .filter(|s| s.setting.compliance == with && s.test_pos_m.is_finite())
            .min_by(|a, b| a.test_pos_m.total_cmp(&b.test_pos_m))
    };
    let (rigid, compliant) = (best(false), best(true));
    if !cv.scores.iter().any(|s| s.setting.compliance) {
        return None;
    }
    let kept = cv.chosen().setting.compliance;
    let score = |s: Option<&crate::measurement::cv::Score>| {
        s.map_or("not fitted".to_string(), |s| {
            format!("{} {:.4} mm", s.setting.name(), s.test_pos_m * 1e3)
        })
    };
    Some(format!(
        "calibrate: joint compliance {}: held-out ΔP with it {}, without {}",
        if kept { "kept" } else { "not kept" },
        score(compliant),
        score(rigid)
    ))
}
