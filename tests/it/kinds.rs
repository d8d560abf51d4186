//! The measurement kinds through the CLI: point and marker tables (CSV) calibrated from a
//! measurement frame far from the base, the bad inputs of point tables, the bundled point
//! sessions through their pipelines against their unmodelled-error floors, an SMR nest used
//! as three points.

use crate::common::{poecal, root, s, summary_dp, tmp};

use nalgebra::Vector3;
use poecal::lie::{Se3, so3_exp};
use poecal::model::Model;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::fmt::Write;
use std::path::Path;

const PA10: &str = "datasets/models/pa10.toml";

fn nominal() -> Model {
    Model::from_toml_file(&root().join(PA10)).unwrap()
}

fn qs(n: usize, seed: u64) -> Vec<Vec<f64>> {
    let m = nominal();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let home = poecal::sim::paper_home_pose();
    (0..n)
        .map(|_| poecal::sim::random_joints_near(&mut rng, &m, &home, 15f64.to_radians()))
        .collect()
}

fn actual() -> Model {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    poecal::sim::perturb_model(&nominal(), &mut rng, &poecal::sim::ErrorProfile::default())
}

/// A measurement frame 0.5 m from the base, turned 150°.
fn far() -> Se3 {
    Se3::new(
        so3_exp(&(Vector3::new(0.3, -0.8, 0.5).normalize() * 150f64.to_radians())),
        Vector3::new(0.3, 0.3, -0.27),
    )
}

fn mm(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z) * 1e-3
}

/// A point table: one row per pose and marker seen; `with_marker` writes the marker column,
/// `frame` a frame column; `hide(pose, marker)` leaves points out.
fn write_points(
    path: &Path,
    q: &[Vec<f64>],
    offsets: &[Vector3<f64>],
    with_marker: bool,
    frame: Option<&str>,
    hide: impl Fn(usize, usize) -> bool,
) {
    let (a, t) = (actual(), far());
    let mut text = String::from("pose_id");
    if with_marker {
        text.push_str(",marker");
    }
    for i in 1..=7 {
        let _ = write!(text, ",q_{i}");
    }
    text.push_str(",x_m,y_m,z_m");
    if frame.is_some() {
        text.push_str(",frame");
    }
    text.push('\n');
    for (p, q) in q.iter().enumerate() {
        let end = t * a.fk_unchecked(q).end;
        for (j, m) in offsets.iter().enumerate() {
            if hide(p, j) {
                continue;
            }
            let x = end.transform_point(m);
            let _ = write!(text, "{p}");
            if with_marker {
                let _ = write!(text, ",{}", j + 1);
            }
            for v in q {
                let _ = write!(text, ",{v:.17e}");
            }
            let _ = write!(text, ",{:.17e},{:.17e},{:.17e}", x.x, x.y, x.z);
            if let Some(f) = frame {
                let _ = write!(text, ",{f}");
            }
            text.push('\n');
        }
    }
    std::fs::write(path, text).unwrap();
}

fn calibrate(args: &[&str]) -> (bool, String, String) {
    let mut all = vec!["calibrate", "--model", PA10];
    all.extend_from_slice(args);
    poecal(&all)
}

/// The largest distance between the calibrated model's points and the truth (in the far
/// frame) over held-out poses.
fn worst(model: &Path, offsets: &[Vector3<f64>], cal_offsets: Option<&[Vector3<f64>]>) -> f64 {
    let cal = Model::from_toml_file(model).unwrap();
    let (a, t) = (actual(), far());
    let mut w = 0.0f64;
    for q in qs(20, 77) {
        let (truth, end) = (t * a.fk_unchecked(&q).end, cal.fk_unchecked(&q).end);
        for (j, m) in offsets.iter().enumerate() {
            let p = match cal_offsets {
                Some(c) => end.transform_point(&c[j]),
                None => end.trans,
            };
            w = w.max((truth.transform_point(m) - p).norm());
        }
    }
    w
}

#[test]
fn a_point_table_calibrates_from_a_far_frame() {
    let d = tmp("kind-point");
    let p = d.join("pts.csv");
    let smr = [mm(80.0, 0.0, 20.0)];
    write_points(&p, &qs(40, 1), &smr, false, None, |_, _| false);
    let out = d.join("cal.toml");
    let (ok, o, e) = calibrate(&["--measurement", "point", "--poses", s(&p), "--out-model", s(&out)]);
    assert!(ok, "{e}");
    assert!(
        o.contains("registered the measurement frame") && o.contains("rank 31/31"),
        "{o}"
    );
    let w = worst(&out, &smr, None);
    assert!(w < 1e-7, "held-out points {w} m from the truth");
}

#[test]
fn a_marker_table_with_gaps_calibrates_and_writes_the_offsets() {
    let d = tmp("kind-markers");
    let p = d.join("m.csv");
    let layout = [mm(60.0, 0.0, 10.0), mm(-30.0, 52.0, 10.0), mm(-30.0, -52.0, 30.0)];
    write_points(&p, &qs(40, 2), &layout, true, Some("base"), |pose, m| {
        m == 1 && pose % 4 == 0
    });
    let (out, offs) = (d.join("cal.toml"), d.join("offsets.csv"));
    let (ok, o, e) = calibrate(&[
        "--measurement",
        "markers",
        "--poses",
        s(&p),
        "--out-model",
        s(&out),
        "--out-markers",
        s(&offs),
    ]);
    assert!(ok, "{e}");
    assert!(o.contains("rank 37/37"), "{o}");
    let df = poecal::table::read_table(&offs).unwrap();
    let (ids, cal_offsets) = poecal::table::codec::decode_marker_offsets(&df, &offs).unwrap();
    assert_eq!(ids, vec![1, 2, 3]);
    // The tool frame is tied to the markers: marker 1 at its origin, 2 on its x axis.
    assert!(
        cal_offsets[0].norm() < 1e-12 && cal_offsets[1].y.abs() < 1e-12,
        "{cal_offsets:?}"
    );
    let w = worst(&out, &layout, Some(&cal_offsets));
    assert!(w < 1e-7, "held-out markers {w} m from the truth");
}

#[test]
fn bad_point_tables_are_clear_errors() {
    let d = tmp("kind-bad");
    let layout = [mm(60.0, 0.0, 10.0), mm(-30.0, 52.0, 10.0), mm(-30.0, -52.0, 30.0)];
    let q = qs(30, 3);
    let run = |name: &str, kind: &str, extra: &[&str], write: &dyn Fn(&Path)| -> String {
        let p = d.join(name);
        write(&p);
        let out = d.join("x.toml");
        let mut args = vec!["--measurement", kind, "--poses", s(&p), "--out-model", s(&out)];
        args.extend_from_slice(extra);
        let (ok, _, e) = calibrate(&args);
        assert!(!ok, "{name}: expected an error");
        assert!(e.contains(name), "{name}: the error names the file: {e}");
        e
    };
    let e = run("two.csv", "markers", &[], &|p| {
        write_points(p, &q, &layout[..2], true, None, |_, _| false)
    });
    assert!(
        e.contains("column 'marker'")
            && e.contains("2 distinct marker")
            && e.contains("marker_frame = false"),
        "{e}"
    );
    let e = run("once.csv", "markers", &[], &|p| {
        write_points(p, &q, &layout, true, None, |pose, m| m == 2 && pose != 5)
    });
    assert!(e.contains("marker 3 is seen in 1 pose (pose_id 5)"), "{e}");
    let e = run("dup.csv", "markers", &[], &|p| {
        write_points(p, &q, &layout, true, None, |_, _| false);
        let text = std::fs::read_to_string(p).unwrap();
        let second = text.lines().nth(2).unwrap().to_string();
        std::fs::write(p, format!("{text}{second}\n")).unwrap();
    });
    assert!(
        e.contains("pose_id, marker") && e.contains("repeats row 2"),
        "{e}"
    );
    let e = run("kind.csv", "pose", &[], &|p| {
        write_points(p, &q, &layout, true, None, |_, _| false)
    });
    assert!(
        e.contains("missing column 'qw'") && e.contains("point table"),
        "{e}"
    );
    let e = run("three.csv", "point", &[], &|p| {
        write_points(p, &q, &layout, true, None, |_, _| false)
    });
    assert!(
        e.contains("3 distinct markers") && e.contains("use measurement = markers"),
        "{e}"
    );
    let e = run("frame.csv", "point", &["--register", "false"], &|p| {
        write_points(p, &q, &layout[..1], false, Some("tracker"), |_, _| false)
    });
    assert!(
        e.contains("column 'frame'") && e.contains("never registered"),
        "{e}"
    );
    // A point session through the 6D default pipeline named as a file: told to use a point
    // pipeline. (`poecal run --session` alone takes the bundled points pipeline: below.)
    let (ok, _, e) = poecal(&[
        "run",
        "pipelines/default.toml",
        "--session",
        "datasets/pa10-sim-smr1/session.toml",
        "--out",
        s(&d.join("run")),
        "--rerun",
        "off",
        "-q",
    ]);
    assert!(
        !ok && e.contains("column 'qw'") && e.contains("use measurement = point or markers"),
        "{e}"
    );
    let (ok, o, e) = poecal(&[
        "run",
        "--session",
        "datasets/pa10-sim-smr1/session.toml",
        "--out",
        s(&d.join("run-auto")),
        "--rerun",
        "off",
    ]);
    assert!(
        ok && e.contains("the session measures one SMR per pose: running the bundled pipeline 'points'")
            && o.contains("pipeline points:"),
        "{e}"
    );
}

/// The bundled 1-SMR and marker sessions, through `pipelines/points.toml` and
/// `pipelines/markers.toml`: the calibrated model on the held-out poses against the truth
/// is within 1.5× the session's floor (calibration on the true points of most dwells).
#[test]
fn bundled_point_sessions_calibrate_to_their_floor() {
    let d = tmp("kind-floor");
    let (ok, o, e) = poecal(&["bench", "kinds", "--splits", "0", "--dir", s(&d)]);
    assert!(ok, "{e}");
    let num = |line: &str, after: &str| -> f64 {
        let rest = &line[line.find(after).unwrap() + after.len()..];
        rest.split_whitespace().next().unwrap().parse().unwrap()
    };
    let lines: Vec<&str> = o.lines().collect();
    for name in ["pa10-sim-smr1", "pa10-sim-markers"] {
        let i = lines
            .iter()
            .position(|l| l.trim_start().starts_with(name))
            .unwrap();
        let (truth, floor) = (num(lines[i], "vs truth "), num(lines[i + 1], "-> "));
        assert!(
            truth < 1.5 * floor,
            "{name}: {truth} mm against the truth, floor {floor} mm\n{o}"
        );
    }
}

#[test]
fn an_smr_nest_session_calibrates_as_three_markers() {
    let out = tmp("kind-nest");
    let (ok, o, e) = poecal(&[
        "run",
        "pipelines/markers.toml",
        "--session",
        "datasets/pa10-sim-smr/session.toml",
        "--set",
        "split.verify=12",
        "--out",
        s(&out),
    ]);
    assert!(ok, "{e}");
    // With the recording and the report: a kind without orientation leaves ΔR out of both
    // (it once failed the recording on the NaN).
    assert!(out.join("recording.rrd").is_file(), "{o}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(!html.contains("NaN") && html.contains("ΔR is not shown"), "{o}");
    let (nominal, calibrated) = (
        summary_dp(&out, "verification", "nominal"),
        summary_dp(&out, "verification", "calibrated"),
    );
    assert!(calibrated < 1e-4 && nominal > 5.0 * calibrated, "{o}");
    let p = poecal::table::read_table(&out.join("parameters.parquet")).unwrap();
    assert_eq!(p.height(), 28 + 9, "4R·7 + 3 per marker");
}
