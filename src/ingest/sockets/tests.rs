use super::*;
use crate::measurement::sockets::tests::panda;
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("poecal-sockets-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, rel: &str, text: &str) {
    let p = dir.join(rel);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(p, text).unwrap();
}

/// A configuration row inside the Panda's limits, varied by `k`.
fn row(k: usize) -> String {
    let q = [0.1, -0.3, 0.05, -2.0, 0.1, 1.8, 0.7];
    q.iter()
        .enumerate()
        .map(|(j, x)| format!("{:.6}", x + 0.01 * ((k * (j + 1)) % 7) as f64))
        .collect::<Vec<_>>()
        .join(",")
}

fn rows(n: usize, from: usize) -> String {
    (from..from + n).map(|k| row(k) + "\n").collect()
}

fn folders_cfg() -> SocketsConfig {
    toml::from_str("files = \"{fixture}/{socket}.csv\"\ndistance_mm = 50.0\nmounts = { \"left/hole_1\" = \"2\", right = \"2\" }")
        .unwrap()
}

#[test]
fn the_folder_layout_names_fixtures_sockets_mounts_and_distances_by_pattern() {
    let d = scratch("folders");
    write(&d, "front/hole_0.csv", &rows(4, 0));
    write(&d, "front/hole_1.csv", &rows(5, 10));
    write(&d, "left/hole_0.csv", &rows(3, 20));
    write(&d, "left/hole_1.csv", &rows(3, 30));
    write(&d, "right/hole_0.csv", &rows(3, 40));
    write(&d, "notes.txt", "not a socket file");
    let mut q = Vec::new();
    let cfg = folders_cfg();
    assert_eq!(cfg.input_files(&d).len(), 5);
    let rec = read_sockets(&d, &cfg, &panda(false), &mut q).unwrap();
    assert!(q.is_empty(), "{q:?}");
    let s = &rec.set;
    assert_eq!(s.fixtures, ["front", "left", "right"]);
    assert_eq!(s.counts(), [4, 5, 3, 3, 3]);
    assert_eq!(s.mounts, ["1", "2"]);
    let mounts: Vec<usize> = s.configs.iter().map(|c| c.mount).collect();
    assert_eq!(
        mounts.iter().filter(|&&m| m == 1).count(),
        6,
        "left/hole_1 and right on mount 2"
    );
    // One distance per pair of neighbouring sockets: front and left; right has one socket.
    assert_eq!(s.distances.len(), 2);
    assert!((s.distances[0].d_m - 0.05).abs() < 1e-15 && (s.distances[0].sigma_m - 5e-5).abs() < 1e-15);
    assert_eq!(rec.origin[4], ("front/hole_1.csv".to_string(), 1));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn one_table_with_fixture_socket_and_mount_columns_reads_the_same_configurations() {
    let d = scratch("table");
    let mut text = String::from("fixture,socket,mount,j1,j2,j3,j4,j5,j6,j7\n");
    for (f, s, m, from) in [
        ("front", "a", "x", 0),
        ("front", "b", "x", 10),
        ("left", "a", "y", 20),
    ] {
        for k in from..from + 3 {
            text.push_str(&format!("{f},{s},{m},{}\n", row(k)));
        }
    }
    write(&d, "configs.csv", &text);
    let cfg: SocketsConfig = toml::from_str(
        "table = \"configs.csv\"\njoints = [\"j1\",\"j2\",\"j3\",\"j4\",\"j5\",\"j6\",\"j7\"]\nmount_column = \"mount\"\ndistance_mm = 50.0",
    )
    .unwrap();
    let mut q = Vec::new();
    let rec = read_sockets(&d, &cfg, &panda(false), &mut q).unwrap();
    assert!(q.is_empty(), "{q:?}");
    assert_eq!(rec.set.counts(), [3, 3, 3]);
    assert_eq!(rec.set.mounts, ["1", "x", "y"]);
    assert_eq!(rec.origin[3], ("configs.csv".to_string(), 4));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_rows_are_quarantined_with_file_row_and_reason() {
    let d = scratch("bad-rows");
    let mut f0 = rows(4, 0);
    f0.push_str("0.1,0.2,0.3\n"); // row 5: three joints
    f0.push_str(&row(0)); // row 6: the same configuration as row 1
    f0.push('\n');
    f0.push_str("0.1,-0.3,0.05,-2.0,0.1,1.8,nan\n"); // row 7
    f0.push_str("0.1,-0.3,0.05,-0.01,0.1,1.8,0.7\n"); // row 8: joint 4 past its limit (-0.0698)
    write(&d, "front/hole_0.csv", &f0);
    write(&d, "front/hole_1.csv", &rows(2, 10)); // two configurations: too few
    write(&d, "left/hole_0.csv", &rows(3, 20));
    write(&d, "left/hole_1.csv", &rows(3, 30));
    let mut q = Vec::new();
    let rec = read_sockets(&d, &folders_cfg(), &panda(false), &mut q).unwrap();
    let got: Vec<(&str, i64, &str)> = q.iter().map(|r| (r.source.as_str(), r.row, r.reason)).collect();
    assert_eq!(
        got,
        [
            ("front/hole_0.csv", 5, "joint_count"),
            ("front/hole_0.csv", 7, "unparsable"),
            ("front/hole_0.csv", 6, "configuration_repeated"),
            ("front/hole_0.csv", 8, "joint_limit"),
            ("front/hole_1.csv", 1, "socket_too_few"),
            ("front/hole_1.csv", 2, "socket_too_few"),
        ]
    );
    assert_eq!(q[3].column, "panda_joint4");
    assert_eq!(rec.set.counts(), [4, 3, 3]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_file_that_is_not_as_declared_is_an_error_naming_it_and_the_fix() {
    let n = panda(false);
    let d = scratch("declared");
    write(
        &d,
        "front/hole_0.csv",
        &format!("j1,j2,j3,j4,j5,j6,j7\n{}", rows(3, 0)),
    );
    let e = read_sockets(&d, &folders_cfg(), &n, &mut Vec::new())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("front/hole_0.csv") && e.contains("header = true"),
        "{e}"
    );
    let with_header: SocketsConfig =
        toml::from_str("files = \"{fixture}/{socket}.csv\"\nheader = true\njoints = [\"j1\",\"j2\",\"j3\",\"j4\",\"j5\",\"j6\",\"j7\"]\ndistance_mm = 50.0")
            .unwrap();
    write(&d, "front/hole_0.csv", &rows(3, 0));
    let e = read_sockets(&d, &with_header, &n, &mut Vec::new())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("front/hole_0.csv") && e.contains("header = false"),
        "{e}"
    );
    // Degrees in a radian file.
    write(&d, "front/hole_0.csv", "5.7,-17.2,2.9,-114.6,5.7,103.1,40.1\n");
    let e = read_sockets(&d, &folders_cfg(), &n, &mut Vec::new())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("front/hole_0.csv") && e.contains("row 1") && e.contains("angle_unit = \"deg\""),
        "{e}"
    );
    // ... read as degrees when declared so.
    let mut deg = folders_cfg();
    deg.angle_unit = AngleUnit::Deg;
    write(
        &d,
        "front/hole_0.csv",
        "5.7,-17.2,2.9,-114.6,5.7,103.1,40.1\n5.8,-17.2,2.9,-114.6,5.7,103.1,40.1\n5.9,-17.2,2.9,-114.6,5.7,103.1,40.1\n",
    );
    let rec = read_sockets(&d, &deg, &n, &mut Vec::new()).unwrap();
    assert!((rec.set.configs[0].q[3] - (-114.6f64).to_radians()).abs() < 1e-12);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_section_refuses_what_it_cannot_use() {
    let no_scale: SocketsConfig = toml::from_str("files = \"{fixture}/{socket}.csv\"").unwrap();
    assert!(no_scale.check().unwrap_err().contains("distance_mm"));
    let no_socket: SocketsConfig = toml::from_str("files = \"{fixture}/x.csv\"\ndistance_mm = 50").unwrap();
    assert!(no_socket.check().unwrap_err().contains("{socket}"));
    let both: SocketsConfig =
        toml::from_str("files = \"{fixture}/{socket}.csv\"\ntable = \"t.csv\"\ndistance_mm = 50").unwrap();
    assert!(both.check().unwrap_err().contains("not two of them"));
    let d = scratch("holdout");
    for f in ["front", "left"] {
        write(&d, &format!("{f}/hole_0.csv"), &rows(3, 0));
    }
    let mut cfg = folders_cfg();
    cfg.holdout = Some(vec!["back".into()]);
    let e = read_sockets(&d, &cfg, &panda(false), &mut Vec::new())
        .unwrap_err()
        .to_string();
    assert!(e.contains("'back'") && e.contains("front, left"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_joint_log_with_an_event_table_gives_one_configuration_per_dwell() {
    // The configurations of the folder layout, recorded as a 50 Hz joint log: 1 s still at
    // each, 0.6 s of motion between; one event span per socket.
    let d = scratch("log");
    // (Consecutive configurations must differ: row(k) and row(k + 7) are the same.)
    let sockets = [
        ("front", "hole_0", 0),
        ("front", "hole_1", 4),
        ("left", "hole_0", 8),
    ];
    let mut log = String::from("t_s,j1,j2,j3,j4,j5,j6,j7\n");
    let mut events = String::from("t_start_s,t_end_s,fixture,socket\n");
    let mut t = 0.0f64;
    let mut prev: Option<Vec<f64>> = None;
    for (f, s, from) in sockets {
        write(&d, &format!("{f}/{s}.csv"), &rows(4, from));
        let start = t;
        for k in from..from + 4 {
            let q: Vec<f64> = row(k).split(',').map(|x| x.parse().unwrap()).collect();
            if let Some(p) = &prev {
                for i in 1..30 {
                    let a = i as f64 / 30.0;
                    let m: Vec<String> = p
                        .iter()
                        .zip(&q)
                        .map(|(x, y)| format!("{:.9}", x + a * (y - x)))
                        .collect();
                    log.push_str(&format!("{t:.3},{}\n", m.join(",")));
                    t += 0.02;
                }
            }
            for _ in 0..50 {
                let c: Vec<String> = q.iter().map(|x| format!("{x:.9}")).collect();
                log.push_str(&format!("{t:.3},{}\n", c.join(",")));
                t += 0.02;
            }
            prev = Some(q);
        }
        events.push_str(&format!("{:.3},{:.3},{f},{s}\n", start - 0.01, t - 0.01));
    }
    // A span in which the arm never stood still.
    events.push_str(&format!("{:.3},{:.3},left,hole_1\n", t + 5.0, t + 6.0));
    write(&d, "joints.csv", &log);
    write(&d, "events.csv", &events);
    let cfg: SocketsConfig = toml::from_str(
        "log = { path = \"joints.csv\", time_column = \"t_s\", time_unit = \"s\", columns = [\"j1\",\"j2\",\"j3\",\"j4\",\"j5\",\"j6\",\"j7\"], angle_unit = \"rad\" }\nevents = \"events.csv\"\ndistance_mm = 50.0",
    )
    .unwrap();
    assert_eq!(cfg.input_files(&d), ["joints.csv", "events.csv"]);
    let mut q = Vec::new();
    let from_log = read_sockets(&d, &cfg, &panda(false), &mut q).unwrap();
    let got: Vec<(&str, i64, &str)> = q.iter().map(|r| (r.source.as_str(), r.row, r.reason)).collect();
    assert_eq!(got, [("events.csv", 4, "event_without_dwell")]);
    let from_files = read_sockets(&d, &folders_cfg(), &panda(false), &mut Vec::new()).unwrap();
    assert_eq!(from_log.set.counts(), from_files.set.counts());
    for (a, b) in from_log.set.configs.iter().zip(&from_files.set.configs) {
        assert_eq!(a.socket, b.socket);
        for (x, y) in a.q.iter().zip(&b.q) {
            assert!((x - y).abs() < 1e-9, "{x} vs {y}");
        }
    }
    assert!(from_log.origin[0].0 == "joints.csv" && from_log.origin[0].1 > 1);
    let _ = std::fs::remove_dir_all(&d);
}
