//! Accuracy on small, realistic sets through the CLI: the realistic bundled session's
//! pipeline with cross-validation inside calibrate, and the calibrate command's prior and
//! candidate flags.

mod common;
use common::{poecal, root, s, tmp};
use std::path::Path;

/// pipelines/real.toml: 5-fold cross-validation over 3 candidates × 4 λ on 20 poses writes
/// one row per fitted (setting, fold), flags the setting with the lowest pooled held-out
/// error, says so in the summary, and refits on all 20 with it.
#[test]
fn real_pipeline_cross_validates_inside_calibrate() {
    let out = tmp("acc-real");
    let (ok, o, e) = poecal(&[
        "run",
        s(&root().join("pipelines/real.toml")),
        "--out",
        s(&out),
        "--rerun",
        "off",
    ]);
    assert!(ok, "{e}");
    let all = format!("{o}{e}");
    assert!(
        all.contains("cross-validation (5 folds of 20 poses, seed 1): chose"),
        "{all}"
    );
    let t = poecal::table::read_table(&out.join("cross_validation.parquet")).unwrap();
    let p = Path::new("cv");
    let cand = poecal::table::str_column(&t, "candidate", p).unwrap();
    let fold = poecal::table::i64_column(&t, "fold", p).unwrap();
    let test = poecal::table::f64_column(&t, "test_mean_pos_err_m", p).unwrap();
    let train = poecal::table::f64_column(&t, "train_mean_pos_err_m", p).unwrap();
    let chosen: Vec<bool> = t
        .column("chosen")
        .unwrap()
        .bool()
        .unwrap()
        .iter()
        .map(|b| b == Some(true))
        .collect();
    assert!(t.height() >= 5 * 9 && t.height() <= 5 * 12, "{} rows", t.height());
    assert!(fold.iter().all(|f| (1..=5).contains(f)));
    assert_eq!(
        chosen.iter().filter(|c| **c).count(),
        5,
        "one setting, five folds"
    );
    // The full model fits its training folds better than it predicts the held-out one.
    let full: Vec<usize> = (0..t.height()).filter(|&i| cand[i] == "full").collect();
    let mean = |v: &[f64], ix: &[usize]| ix.iter().map(|&i| v[i]).sum::<f64>() / ix.len() as f64;
    assert!(mean(&train, &full) < mean(&test, &full));
    // The chosen setting has the lowest mean held-out error over its folds (every fold
    // holds 4 poses here, so the pooled mean is the mean of the folds).
    let lambda = poecal::table::f64_column(&t, "lambda", p).unwrap();
    let mut scores: Vec<(String, f64, f64, bool)> = Vec::new();
    for i in 0..t.height() {
        let key = (cand[i].clone(), lambda[i]);
        match scores.iter_mut().find(|x| (x.0.clone(), x.1) == key) {
            Some(x) => x.2 += test[i] / 5.0,
            None => scores.push((key.0, key.1, test[i] / 5.0, chosen[i])),
        }
    }
    let best = scores.iter().map(|x| x.2).fold(f64::INFINITY, f64::min);
    let pick = scores.iter().find(|x| x.3).unwrap();
    assert!((pick.2 - best).abs() < 1e-12, "{scores:?}");
}

/// The calibrate command takes the prior and candidate as flags; bad values name them.
#[test]
fn calibrate_rejects_bad_prior_and_candidate() {
    let out = tmp("acc-bad");
    let (ok, _, e) = poecal(&[
        "run",
        s(&root().join("pipelines/real.toml")),
        "--out",
        s(&out),
        "--rerun",
        "off",
        "--set",
        "calibrate.cv_candidates=[\"links\"]",
    ]);
    assert!(
        !ok && e.contains("cv_candidates") && e.contains("base_tool"),
        "{e}"
    );
    let (ok, _, e) = poecal(&[
        "run",
        s(&root().join("pipelines/real.toml")),
        "--out",
        s(&out),
        "--rerun",
        "off",
        "--set",
        "calibrate.prior_link_m=0",
    ]);
    assert!(!ok && e.contains("prior_link_m") && e.contains("positive"), "{e}");
}
