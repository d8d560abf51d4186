//! Planning through the CLI: `poecal plan` on the bundled cells writes a plan the controller
//! can read; bad cells and requests are clear errors.

use crate::common::{poecal, root, s, tmp};

use poecal::table;
use std::path::Path;

#[test]
fn plan_writes_an_ordered_timed_plan_for_each_bundled_cell() {
    for (pipeline, joints) in [("pipelines/plan.toml", 7), ("pipelines/plan-ur10e.toml", 6)] {
        let out = tmp(&format!("plan-{joints}"));
        let (ok, o, e) = poecal(&["plan", "--pipeline", pipeline, "--out", s(&out)]);
        assert!(ok, "{e}");
        assert!(o.contains("plan.csv (20 poses)"), "{o}");
        let csv = std::fs::read_to_string(out.join("plan.csv")).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 21);
        assert_eq!(lines[0].split(',').count(), 2 + joints + 1, "{}", lines[0]);
        assert!(lines[0].starts_with("order,pose_id,q1_deg"));
        let plan = table::read_table(&out.join("plan.parquet")).unwrap();
        let p = Path::new("plan");
        let arrive = table::f64_column(&plan, "arrive_s", p).unwrap();
        assert!(
            arrive.windows(2).all(|w| w[1] > w[0]),
            "arrivals increase: {arrive:?}"
        );
        // Every planned pose is an accepted candidate, and the log says why others were not.
        let cand = table::read_table(&out.join("candidates.parquet")).unwrap();
        let ok_ids: std::collections::BTreeSet<i64> = table::i64_column(&cand, "pose_id", p)
            .unwrap()
            .into_iter()
            .zip(table::bool_column(&cand, "accepted", p).unwrap())
            .filter(|x| x.1)
            .map(|x| x.0)
            .collect();
        assert_eq!(ok_ids.len(), 5000);
        assert!(
            table::i64_column(&plan, "pose_id", p)
                .unwrap()
                .iter()
                .all(|id| ok_ids.contains(id))
        );
        assert!(e.contains("plan_pool: 5000 of") && e.contains("rejected:"), "{e}");
    }
}

#[test]
fn bad_cells_and_requests_are_clear_errors() {
    let d = tmp("plan-bad");
    let good = std::fs::read_to_string(root().join("datasets/pa10-cell/cell.toml")).unwrap();
    let session = std::fs::read_to_string(root().join("datasets/pa10-cell/session.toml"))
        .unwrap()
        .replace(
            "../models/pa10.toml",
            s(&root().join("datasets/models/pa10.toml")),
        );
    std::fs::write(d.join("session.toml"), &session).unwrap();
    let cases = [
        (
            good.replace("cone_deg = 60", "cone_deg = 60\nconus = 1"),
            vec![],
            "unknown field `conus`",
        ),
        (
            good.replace("position_m = [2.6, 0.3, 0.4]", "position_m = [0.0, 0.0, 0.6]"),
            vec![],
            "inside the robot",
        ),
        (
            good.replace("distance_m = [1.0, 6.0]", "distance_m = [9.0, 12.0]"),
            vec!["--set", "pool.max_samples=3000", "--set", "pool.candidates=100"],
            "distance rejected the most",
        ),
        (good.clone(), vec!["--set", "pool.mode=box"], "parameter 'mode'"),
    ];
    for (i, (cell, extra, expect)) in cases.iter().enumerate() {
        std::fs::write(d.join("cell.toml"), cell).unwrap();
        let out = d.join(format!("out{i}"));
        let sp = d.join("session.toml");
        let mut args: Vec<&str> = vec!["plan", "--session", s(&sp), "--out", s(&out)];
        args.extend(extra.iter().copied());
        let (ok, _, e) = poecal(&args);
        assert!(!ok, "case {i} should fail");
        assert!(e.contains(expect), "case {i}: {e}");
    }
}
