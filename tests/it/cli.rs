//! Integration tests: run the `poecal` binary on small data and read back what it wrote.

use crate::common::{poecal, s, tmp};

use poecal::model::Model;
use poecal::table::codec;
use poecal::{sim, table};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;

const PA10: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/models/pa10.toml");

fn read_measured(p: &Path) -> Vec<poecal::identification::Measurement> {
    codec::decode_measurements(&table::read_table(p).unwrap(), 7, p).unwrap()
}

/// Writes `n` random joint vectors near the paper's home pose as a joint_poses CSV.
fn write_joints(path: &Path, n: usize, seed: u64, first_id: i64) {
    let model = Model::from_toml_file(Path::new(PA10)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let home = sim::paper_home_pose();
    let qs: Vec<Vec<f64>> = (0..n)
        .map(|_| sim::random_joints_near(&mut rng, &model, &home, 15f64.to_radians()))
        .collect();
    let ids: Vec<i64> = (0..n as i64).map(|i| first_id + i).collect();
    let mut df = codec::JointPoses { ids, qs }.encode().unwrap();
    table::write_table(&mut df, path, poecal::schema::get("joint_poses").unwrap(), 7).unwrap();
}

#[test]
fn fk_then_calibrate_recovers_the_actual_robot_through_the_cli() {
    let d = tmp("roundtrip");
    // An "actual" robot with hidden errors: the roundtrip command writes one.
    let (ok, _, err) = poecal(&["roundtrip", "--seed", "5", "--out", s(&d.join("rt"))]);
    assert!(ok, "{err}");
    let actual = d.join("rt/actual_model.toml");
    write_joints(&d.join("cal_joints.csv"), 40, 1, 0);
    write_joints(&d.join("ver_joints.csv"), 30, 2, 1000);
    let (ok, _, err) = poecal(&[
        "fk",
        "--model",
        s(&actual),
        "--joints",
        s(&d.join("cal_joints.csv")),
        "--out",
        s(&d.join("measured.parquet")),
    ]);
    assert!(ok, "{err}");
    let (ok, out, err) = poecal(&[
        "calibrate",
        "--model",
        PA10,
        "--poses",
        s(&d.join("measured.parquet")),
        "--out-model",
        s(&d.join("calibrated.toml")),
        "--iterations",
        s(&d.join("iterations.parquet")),
        "--parameters",
        s(&d.join("parameters.csv")),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("rank 34/34"), "{out}");
    let its = table::read_table(&d.join("iterations.parquet")).unwrap();
    let mean = its.column("mean_pos_err_m").unwrap().f64().unwrap().clone();
    // Iteration 0 is the start after the closed-form registration of the measurement frame
    // (base and tool side): the hidden link errors leave it still a fraction of a mm off.
    assert!(out.contains("registered the measurement frame"), "{out}");
    assert!(
        mean.get(0).unwrap() > 1e-4,
        "the registered start should still be off"
    );
    assert!(
        mean.get(its.height() - 1).unwrap() < 1e-10,
        "exact data: the error must vanish"
    );
    let params = table::read_table(&d.join("parameters.csv")).unwrap();
    assert_eq!(params.height(), 34);
    // Verification through the CLI: FK of the calibrated and of the actual model agree.
    for (m, out) in [
        (d.join("calibrated.toml"), "cal.parquet"),
        (actual.clone(), "act.parquet"),
    ] {
        let (ok, _, err) = poecal(&[
            "fk",
            "--model",
            s(&m),
            "--joints",
            s(&d.join("ver_joints.csv")),
            "--out",
            s(&d.join(out)),
        ]);
        assert!(ok, "{err}");
    }
    let a = read_measured(&d.join("act.parquet"));
    let c = read_measured(&d.join("cal.parquet"));
    for (x, y) in a.iter().zip(&c) {
        assert_eq!(x.pose_id, y.pose_id);
        assert!((x.t_meas.trans - y.t_meas.trans).norm() < 1e-9);
    }
}

#[test]
fn bad_input_gives_clear_errors() {
    let d = tmp("bad");
    let csv = d.join("joints.csv");
    std::fs::write(&csv, "pose_id,q_1,q_2,q_3,q_4,q_5,q_6\n1,0,0,0,0,0,0\n").unwrap();
    let (ok, _, err) = poecal(&[
        "fk",
        "--model",
        PA10,
        "--joints",
        s(&csv),
        "--out",
        s(&d.join("o.parquet")),
    ]);
    assert!(!ok);
    assert!(
        err.contains("joints.csv") && err.contains("missing column 'q_7'"),
        "{err}"
    );
    assert!(!d.join("o.parquet").exists(), "no output on failure");

    // Too few poses for calibration.
    write_joints(&d.join("few.csv"), 4, 3, 0);
    let (ok, _, err) = poecal(&[
        "fk",
        "--model",
        PA10,
        "--joints",
        s(&d.join("few.csv")),
        "--out",
        s(&d.join("few.parquet")),
    ]);
    assert!(ok, "{err}");
    let (ok, _, err) = poecal(&[
        "calibrate",
        "--model",
        PA10,
        "--poses",
        s(&d.join("few.parquet")),
        "--out-model",
        s(&d.join("c.toml")),
    ]);
    assert!(!ok);
    assert!(
        err.contains("too few poses") && err.contains("34 identifiable parameters"),
        "{err}"
    );
    assert!(!d.join("c.toml").exists());

    // Unknown index and strategy names.
    write_joints(&d.join("pool.csv"), 30, 4, 0);
    let (pool, sel) = (d.join("pool.csv"), d.join("sel.parquet"));
    let base = [
        "select",
        "--model",
        PA10,
        "--poses",
        s(&pool),
        "--out-selection",
        s(&sel),
    ];
    let (ok, _, err) = poecal(&[&base[..], &["--index", "O9"]].concat());
    assert!(!ok && err.contains("unknown observability index 'O9'"), "{err}");
    let (ok, _, err) = poecal(&[&base[..], &["--strategy", "annealing"]].concat());
    assert!(!ok && err.contains("unknown selection strategy"), "{err}");
    // A pool no larger than the set asked for: every pose is taken, and the summary says so.
    let (ok, out, err) = poecal(&[&base[..], &["--poses-per-set", "40"]].concat());
    assert!(
        ok && format!("{out}{err}").contains("no more than the 40 poses per set asked: all of them are used"),
        "{err}"
    );
    let (ok, _, err) = poecal(&[&base[..], &["--poses-per-set", "5"]].concat());
    assert!(!ok && err.contains("at least 6 poses"), "{err}");
    let nan = d.join("nan.csv");
    std::fs::write(
        &nan,
        "pose_id,q_1,q_2,q_3,q_4,q_5,q_6,q_7\n1,0,0,0,0,0,0,0\n2,0,NaN,0,0,0,0,0\n",
    )
    .unwrap();
    let (ok, _, err) = poecal(&[
        "select",
        "--model",
        PA10,
        "--poses",
        s(&nan),
        "--out-selection",
        s(&d.join("sel.parquet")),
    ]);
    assert!(!ok && err.contains("row 2") && err.contains("q_2"), "{err}");
}

#[test]
fn select_writes_selection_and_history() {
    let d = tmp("select");
    write_joints(&d.join("pool.parquet"), 120, 6, 500);
    for strategy in ["ga", "detmax", "greedy", "random", "hybrid", "exchange"] {
        let sel = d.join(format!("{strategy}_selection.parquet"));
        let hist = d.join(format!("{strategy}_history.parquet"));
        let (ok, out, err) = poecal(&[
            "select",
            "--model",
            PA10,
            "--poses",
            s(&d.join("pool.parquet")),
            "--index",
            "O2",
            "--strategy",
            strategy,
            "--population",
            "40",
            "--generations",
            "20",
            "--seed",
            "3",
            "--out-selection",
            s(&sel),
            "--out-history",
            s(&hist),
        ]);
        assert!(ok, "{strategy}: {err}");
        assert!(out.contains("selected 20 of 120"), "{out}");
        let df = table::read_table(&sel).unwrap();
        assert_eq!(df.height(), 20);
        let mut ids: Vec<i64> = df
            .column("pose_id")
            .unwrap()
            .i64()
            .unwrap()
            .into_no_null_iter()
            .collect();
        assert!(ids.windows(2).all(|w| w[0] < w[1]), "sorted, distinct pose ids");
        assert!(ids.iter().all(|i| (500..620).contains(i)));
        ids.dedup();
        assert_eq!(ids.len(), 20);
        let h = table::read_table(&hist).unwrap();
        let best: Vec<f64> = h
            .column("best")
            .unwrap()
            .f64()
            .unwrap()
            .into_no_null_iter()
            .collect();
        // Greedy's history rows are growing sets (an index need not grow with the set);
        // every other strategy improves one fixed-size set and never loses its best.
        assert!(
            strategy == "greedy" || best.windows(2).all(|w| w[1] >= w[0] * (1.0 - 1e-12)),
            "{strategy}: best decreased"
        );
        let value = df.column("index_value").unwrap().f64().unwrap().get(0).unwrap();
        assert!(
            (value - best[best.len() - 1]).abs() <= 1e-12 * value,
            "{strategy}: {value} vs {best:?}"
        );
    }
    // Same seed, same selection.
    let again = d.join("again.parquet");
    let (ok, _, err) = poecal(&[
        "select",
        "--model",
        PA10,
        "--poses",
        s(&d.join("pool.parquet")),
        "--index",
        "O2",
        "--strategy",
        "ga",
        "--population",
        "40",
        "--generations",
        "20",
        "--seed",
        "3",
        "--out-selection",
        s(&again),
    ]);
    assert!(ok, "{err}");
    let a = table::read_table(&again).unwrap();
    let b = table::read_table(&d.join("ga_selection.parquet")).unwrap();
    assert!(a.equals(&b));
}

/// A table records its schema in its Parquet metadata; bound where another schema is needed
/// it is an error naming the file and both schemas, and `--schema` names the schema of a
/// file that records none.
#[test]
fn an_input_of_another_schema_is_an_error_naming_the_file_and_both_schemas() {
    let d = tmp("wrong-schema");
    write_joints(&d.join("pool.parquet"), 30, 8, 0);
    let (pool, sel) = (d.join("pool.parquet"), d.join("sel.parquet"));
    let (ok, _, err) = poecal(&[
        "select",
        "--model",
        PA10,
        "--poses",
        s(&pool),
        "--poses-per-set",
        "10",
        "--out-selection",
        s(&sel),
    ]);
    assert!(ok, "{err}");
    // A selection table handed to select as its pool.
    let (ok, _, err) = poecal(&[
        "select",
        "--model",
        PA10,
        "--poses",
        s(&sel),
        "--out-selection",
        s(&d.join("x.parquet")),
    ]);
    assert!(
        !ok && err.contains(s(&sel))
            && err.contains("port 'pool' needs a 'joint_poses' table")
            && err.contains("records a 'selection' table"),
        "{err}"
    );
    // Joint values only, handed to calibrate (which needs measurements).
    let (ok, _, err) = poecal(&[
        "calibrate",
        "--model",
        PA10,
        "--poses",
        s(&pool),
        "--out-model",
        s(&d.join("c.toml")),
    ]);
    assert!(
        !ok && err.contains(s(&pool))
            && err.contains("needs a 'measured_poses' or 'measured_points' table (family 'measurements')")
            && err.contains("records a 'joint_poses' table"),
        "{err}"
    );
    // --schema contradicting the file's own, and an unknown --schema for a CSV.
    let (ok, _, err) = poecal(&[
        "calibrate",
        "--model",
        PA10,
        "--poses",
        s(&pool),
        "--schema",
        "measured_poses",
        "--out-model",
        s(&d.join("c.toml")),
    ]);
    assert!(!ok && err.contains("records table schema 'joint_poses'"), "{err}");
    write_joints(&d.join("pool.csv"), 30, 8, 0);
    let (ok, _, err) = poecal(&[
        "select",
        "--model",
        PA10,
        "--poses",
        s(&d.join("pool.csv")),
        "--schema",
        "measured_pose",
        "--out-selection",
        s(&d.join("x.parquet")),
    ]);
    assert!(!ok && err.contains("--schema measured_pose"), "{err}");
}

#[test]
fn schema_command_describes_tables() {
    let (ok, out, _) = poecal(&["schema", "selection_history"]);
    assert!(
        ok && out.contains("elapsed_s") && out.contains("schema version 1"),
        "{out}"
    );
    let (ok, _, err) = poecal(&["schema", "nope"]);
    assert!(!ok && err.contains("unknown table 'nope'"), "{err}");
}

/// The bundled sessions are exactly what their committed configs generate.
#[test]
fn bundled_sessions_regenerate_byte_identical() {
    for name in [
        "pa10-sim",
        "pa10-sim-smr",
        "pa10-sim-smr1",
        "pa10-sim-markers",
        "pa10-sim-real",
    ] {
        let d = tmp(&format!("sim-{name}"));
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets").join(name);
        let (ok, out, err) = poecal(&[
            "simulate",
            "--config",
            s(&dir.join("simulate.toml")),
            "--out",
            s(&d),
        ]);
        assert!(ok, "{err}");
        assert!(out.contains("truth check"), "{out}");
        for f in [
            "joints.csv",
            "tracker.csv",
            "truth.toml",
            "truth_model.toml",
            "truth_poses.csv",
        ] {
            let a = std::fs::read(d.join(f)).unwrap();
            let b = std::fs::read(dir.join(f)).unwrap_or_else(|_| panic!("datasets/{name}/{f} is missing"));
            assert!(
                a == b,
                "datasets/{name}/{f} differs from what simulate.toml generates"
            );
        }
    }
}

#[test]
fn simulate_rejects_bad_configs() {
    let d = tmp("simbad");
    let cfg = d.join("bad.toml");
    std::fs::write(&cfg, format!("model = \"{PA10}\"\nn_poses = 0\n")).unwrap();
    let (ok, _, err) = poecal(&["simulate", "--config", s(&cfg), "--out", s(&d)]);
    assert!(!ok && err.contains("n_poses must be at least 1"), "{err}");
    std::fs::write(&cfg, "n_posez = 3\n").unwrap();
    let (ok, _, err) = poecal(&["simulate", "--config", s(&cfg), "--out", s(&d)]);
    assert!(
        !ok && err.contains("bad.toml") && err.contains("n_posez"),
        "{err}"
    );
}
