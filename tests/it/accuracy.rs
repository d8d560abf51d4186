//! Accuracy on small, realistic sets through the CLI: the realistic bundled session's
//! pipeline with cross-validation inside calibrate, and the calibrate command's prior and
//! candidate flags.

use crate::common::{poecal, root, s, tmp};
use std::path::Path;

/// pipelines/real.toml: 10-fold cross-validation over 3 candidates × 4 λ on 20 poses writes
/// one row per fitted (setting, fold), flags the setting with the lowest pooled held-out
/// error, says so in the summary, and refits on all 20 with it; the covariance gives every
/// verification pose a predicted σ_P and the summary its 2σ coverage.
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
        all.contains("cross-validation (10 folds of 20 poses, seed 1, each fold registered on its own training poses): chose"),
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
    // The default settings: the three candidates at λ = 2σ̂² (one λ from the data), every
    // fold fitted and converged.
    assert_eq!(t.height(), 10 * 3, "{} rows", t.height());
    let status = poecal::table::str_column(&t, "fit_status", p).unwrap();
    assert!(status.iter().all(|s| s == "converged"), "{status:?}");
    assert!(fold.iter().all(|f| (1..=10).contains(f)));
    assert_eq!(
        chosen.iter().filter(|c| **c).count(),
        10,
        "one setting, ten folds"
    );
    // The full model fits its training folds better than it predicts the held-out one.
    let full: Vec<usize> = (0..t.height()).filter(|&i| cand[i] == "full").collect();
    let mean = |v: &[f64], ix: &[usize]| ix.iter().map(|&i| v[i]).sum::<f64>() / ix.len() as f64;
    assert!(mean(&train, &full) < mean(&test, &full));
    // The chosen setting has the lowest mean held-out error over its folds (every fold
    // holds 2 poses here, so the pooled mean is the mean of the folds).
    let lambda = poecal::table::f64_column(&t, "lambda", p).unwrap();
    let mut scores: Vec<(String, f64, f64, bool)> = Vec::new();
    for i in 0..t.height() {
        let key = (cand[i].clone(), lambda[i]);
        match scores.iter_mut().find(|x| (x.0.clone(), x.1) == key) {
            Some(x) => x.2 += test[i] / 10.0,
            None => scores.push((key.0, key.1, test[i] / 10.0, chosen[i])),
        }
    }
    let best = scores.iter().map(|x| x.2).fold(f64::INFINITY, f64::min);
    let pick = scores.iter().find(|x| x.3).unwrap();
    assert!((pick.2 - best).abs() < 1e-12, "{scores:?}");
    // Error bars: one covariance row per pair of the 34 parameters; σ_P on every
    // verification pose, of the size of the errors; the summary's coverage is what the
    // verification table says.
    let c = poecal::table::read_table(&out.join("parameter_covariance.parquet")).unwrap();
    assert_eq!(c.height(), 34 * 34);
    let v = poecal::table::read_table(&out.join("verification.parquet")).unwrap();
    let std = poecal::table::f64_column(&v, "calibrated_pos_std_m", p).unwrap();
    let err = poecal::table::f64_column(&v, "calibrated_err_pos_m", p).unwrap();
    let set = poecal::table::str_column(&v, "set", p).unwrap();
    assert!(std.iter().all(|x| *x > 1e-4 && *x < 0.02), "{std:?}");
    let ver: Vec<usize> = (0..v.height()).filter(|&i| set[i] == "verification").collect();
    let inside = ver.iter().filter(|&&i| err[i] <= 2.0 * std[i]).count();
    let r = poecal::table::read_table(&out.join("run_summary.parquet")).unwrap();
    let cover = poecal::table::f64_column(&r, "verification_within_2sigma", p).unwrap()[0];
    assert_eq!(cover, inside as f64 / ver.len() as f64);
    assert!(
        o.contains(&format!(
            "{:.1} % of the verification errors within 2σ_P",
            cover * 100.0
        )),
        "{o}"
    );
}

/// `poecal calibrate` with a robust loss writes every pose's final weight: on the realistic
/// session's registered poses with one pushed 30 mm off, that pose is weighted down and has
/// the lowest weight; the covariance and cross-validation tables come out of the same
/// command, and asking for pose weights without a robust loss names the flag.
#[test]
fn calibrate_command_writes_pose_weights_covariance_and_cross_validation() {
    let out = tmp("acc-robust");
    let (ok, _o, e) = poecal(&[
        "run",
        s(&root().join("pipelines/real.toml")),
        "--out",
        s(&out),
        "--rerun",
        "off",
    ]);
    assert!(ok, "{e}");
    // Push pose 0 of the measured poses 30 mm off in x.
    let mut df = poecal::table::read_table(&out.join("measured_poses.parquet")).unwrap();
    let ids = poecal::table::i64_column(&df, "pose_id", Path::new("m")).unwrap();
    let mut x = poecal::table::f64_column(&df, "x_m", Path::new("m")).unwrap();
    x[0] += 0.03;
    df.with_column(polars::prelude::Column::new("x_m".into(), x))
        .unwrap();
    let poses = out.join("pushed.csv");
    let mut f = std::fs::File::create(&poses).unwrap();
    use polars::prelude::SerWriter;
    polars::prelude::CsvWriter::new(&mut f).finish(&mut df).unwrap();
    let model = root().join("datasets/models/pa10.toml");
    let (w, c, cv) = (
        out.join("w.parquet"),
        out.join("c.parquet"),
        out.join("cv.parquet"),
    );
    let (ok, o, e) = poecal(&[
        "calibrate",
        "--model",
        s(&model),
        "--poses",
        s(&poses),
        "--out-model",
        s(&out.join("cal.toml")),
        "--loss",
        "huber",
        "--cv-folds",
        "5",
        "--pose-weights",
        s(&w),
        "--covariance",
        s(&c),
        "--cross-validation",
        s(&cv),
    ]);
    assert!(ok, "{e}");
    assert!(o.contains("(table pose_weights)"), "{o}");
    let t = poecal::table::read_table(&w).unwrap();
    let wid = poecal::table::i64_column(&t, "pose_id", Path::new("w")).unwrap();
    let wt = poecal::table::f64_column(&t, "weight", Path::new("w")).unwrap();
    assert_eq!(t.height(), ids.len());
    let lowest = (0..wt.len()).min_by(|&a, &b| wt[a].total_cmp(&wt[b])).unwrap();
    assert_eq!(wid[lowest], ids[0], "{wt:?}");
    assert!(wt[lowest] < 0.5);
    let n = poecal::table::read_table(&c).unwrap().height();
    assert_eq!(n, 34 * 34);
    assert_eq!(poecal::table::read_table(&cv).unwrap().height(), 5 * 3);
    let (ok, _o, e) = poecal(&[
        "calibrate",
        "--model",
        s(&model),
        "--poses",
        s(&poses),
        "--out-model",
        s(&out.join("cal2.toml")),
        "--pose-weights",
        s(&w),
    ]);
    assert!(
        !ok && e.contains("--pose-weights (needs --loss huber or cauchy)"),
        "{e}"
    );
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
