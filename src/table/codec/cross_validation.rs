//! Cross-validation ↔ the `cross_validation` table (one row per setting and fold).

use crate::measurement::cv::CvResult;
use crate::table::{TableError, frame_from};
use polars::prelude::*;

/// A `cross_validation` table: the rows of `cv` in their order (setting, then fold).
pub fn encode_cross_validation(cv: &CvResult) -> Result<DataFrame, TableError> {
    let rows = &cv.rows;
    let chosen = cv.chosen().setting;
    let f = |g: &dyn Fn(&crate::measurement::cv::FoldRow) -> f64| rows.iter().map(g).collect::<Vec<f64>>();
    let i = |g: &dyn Fn(&crate::measurement::cv::FoldRow) -> usize| {
        rows.iter().map(|r| g(r) as i64).collect::<Vec<i64>>()
    };
    frame_from(vec![
        Column::new(
            "candidate".into(),
            rows.iter().map(|r| r.setting.name()).collect::<Vec<_>>(),
        ),
        Column::new("lambda".into(), f(&|r| r.setting.lambda)),
        Column::new("repeat".into(), i(&|r| r.repeat + 1)),
        Column::new("fold".into(), i(&|r| r.fold + 1)),
        Column::new("n_params".into(), i(&|r| r.n_params)),
        Column::new("n_train".into(), i(&|r| r.train.n_poses)),
        Column::new("n_test".into(), i(&|r| r.test.n_poses)),
        Column::new("train_mean_pos_err_m".into(), f(&|r| r.train.mean_pos_m)),
        Column::new("train_mean_rot_err_rad".into(), f(&|r| r.train.mean_rot_rad)),
        Column::new("test_mean_pos_err_m".into(), f(&|r| r.test.mean_pos_m)),
        Column::new("test_mean_rot_err_rad".into(), f(&|r| r.test.mean_rot_rad)),
        Column::new(
            "chosen".into(),
            rows.iter().map(|r| r.setting == chosen).collect::<Vec<bool>>(),
        ),
        Column::new(
            "fit_status".into(),
            rows.iter()
                .map(|r| r.status.name().to_string())
                .collect::<Vec<_>>(),
        ),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identification::DeviationSummary;
    use crate::measurement::cv::{FoldRow, Score, Setting};
    use crate::measurement::prior::Candidate;
    use crate::schema;
    use crate::table::{f64_column, validate};
    use std::path::Path;

    #[test]
    fn cross_validation_table_matches_its_schema() {
        let sum = |x: f64| DeviationSummary {
            n_poses: 4,
            mean_pos_m: x,
            ..DeviationSummary::default()
        };
        let settings = [Candidate::BaseTool, Candidate::Full].map(|candidate| Setting::new(candidate, 1e-6));
        let cv = CvResult {
            folds: 2,
            repeats: 1,
            rows: (0..4)
                .map(|i| FoldRow {
                    setting: settings[i / 2],
                    repeat: 0,
                    fold: i % 2,
                    n_params: 12,
                    train: sum(1e-3),
                    test: sum(2e-3 + i as f64 * 1e-4),
                    status: crate::measurement::solve::lm::Status::IterationCap,
                })
                .collect(),
            scores: settings
                .iter()
                .map(|&setting| Score {
                    setting,
                    test_pos_m: 1e-3,
                    test_pos_se_m: 0.0,
                    failure: None,
                    fits: 2,
                    unconverged: 2,
                })
                .collect(),
            chosen: 1,
            lowest: 1,
            rule: crate::measurement::cv::Rule::Min,
        };
        let df = encode_cross_validation(&cv).unwrap();
        let s = schema::get("cross_validation").unwrap();
        let want: Vec<String> = s.columns(0).iter().map(|c| c.name.clone()).collect();
        let got: Vec<String> = df.get_column_names().iter().map(|c| c.to_string()).collect();
        assert_eq!(got, want);
        validate(&df, s, 0, Path::new("cv")).unwrap();
        let t = f64_column(&df, "test_mean_pos_err_m", Path::new("cv")).unwrap();
        assert_eq!(t[3], 2.3e-3);
        let chosen: Vec<Option<bool>> = df.column("chosen").unwrap().bool().unwrap().iter().collect();
        assert_eq!(chosen, [false, false, true, true].map(Some));
    }
}
