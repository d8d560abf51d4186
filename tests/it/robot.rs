//! Robots in and out: the Pinocchio oracle fixtures (URDF import FK; export round trip), the
//! bundled UR10e against its published DH table, and `poecal model` through the CLI.

use crate::common::{poecal, root, s, tmp};

use nalgebra::Matrix4;
use poecal::model::Model;
use poecal::robot::urdf::{self, ImportSpec};
use std::path::Path;

fn floats(v: &toml::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_float().unwrap())
        .collect()
}

fn fixtures(name: &str) -> toml::Table {
    std::fs::read_to_string(root().join("tests/fixtures").join(name))
        .unwrap()
        .parse()
        .unwrap()
}

/// The robots folder of an installed PyPI example-robot-data (POECAL_EXAMPLE_ROBOT_DATA, or
/// found through python3's site-packages), if any.
fn example_robot_data() -> Option<std::path::PathBuf> {
    if let Ok(d) = std::env::var("POECAL_EXAMPLE_ROBOT_DATA") {
        return Some(d.into());
    }
    let out = std::process::Command::new("python3")
        .args(["-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
        .output()
        .ok()?;
    let site = String::from_utf8(out.stdout).ok()?;
    let d = Path::new(site.trim()).join("cmeel.prefix/share/example-robot-data/robots");
    d.is_dir().then_some(d)
}

/// The URDF of a fixture entry: committed (`urdf`), or inside example-robot-data
/// (`example_robot_data`, with its SHA-256) for files whose licence forbids copying them here.
fn fixture_urdf(r: &toml::Value) -> Option<std::path::PathBuf> {
    if let Some(u) = r.get("urdf") {
        return Some(root().join("tests/fixtures").join(u.as_str().unwrap()));
    }
    let rel = r["example_robot_data"].as_str().unwrap();
    let path = example_robot_data()?.join(rel);
    let bytes = std::fs::read(&path).ok()?;
    (poecal::robot::sha256_hex(&bytes) == r["sha256"].as_str().unwrap()).then_some(path)
}

fn import_fixture(r: &toml::Value) -> Model {
    import_at(r, &fixture_urdf(r).unwrap())
}

fn import_at(r: &toml::Value, path: &Path) -> Model {
    let text = std::fs::read_to_string(path).unwrap();
    let tool = r.get("tool").map(|t| {
        let v = floats(t);
        [v[0], v[1], v[2], v[3], v[4], v[5]]
    });
    urdf::import(
        &text,
        s(path),
        &ImportSpec {
            base: r["base"].as_str().unwrap(),
            tip: r["tip"].as_str().unwrap(),
            tool,
            source_path: s(path).into(),
        },
    )
    .unwrap()
}

/// Max |poecal FK − fixture| over a robot's cases.
fn worst(m: &Model, r: &toml::Value) -> f64 {
    let cases = r["case"].as_array().unwrap();
    assert!(cases.len() >= 8);
    cases
        .iter()
        .map(|c| {
            let expected = Matrix4::from_row_slice(&floats(&c["matrix"]));
            (m.fk(&floats(&c["q"])).unwrap().end.to_matrix() - expected)
                .abs()
                .max()
        })
        .fold(0.0, f64::max)
}

/// External oracle: Pinocchio's FK on example-robot-data URDFs (UR5, UR10 with a tool,
/// Franka Panda, Kinova Jaco with continuous joints; TIAGo torso lift + 7-joint arm where
/// example-robot-data is installed, since its licence keeps it out of the repository).
#[test]
fn urdf_import_agrees_with_pinocchio() {
    let t = fixtures("pinocchio_fk.toml");
    let robots = t["robot"].as_array().unwrap();
    let names: Vec<&str> = robots.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["ur5", "ur10", "panda", "kinova", "tiago"]);
    for r in robots {
        let Some(path) = fixture_urdf(r) else {
            println!(
                "{:<7} not checked: its URDF is not in the repository and example-robot-data 6.0.0 is not installed (pip install example-robot-data==6.0.0)",
                r["name"].as_str().unwrap()
            );
            continue;
        };
        let m = import_at(r, &path);
        if r["name"].as_str() == Some("tiago") {
            assert_eq!(m.joints[0].kind, poecal::model::JointKind::Prismatic);
            assert_eq!(m.n_joints(), 8);
        }
        let joints: Vec<&str> = r["joints"]
            .as_array()
            .unwrap()
            .iter()
            .map(|j| j.as_str().unwrap())
            .collect();
        assert_eq!(
            m.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>(),
            joints
        );
        let d = worst(&m, r);
        println!(
            "{:<7} FK vs Pinocchio: max |ΔT| = {d:.2e}",
            r["name"].as_str().unwrap()
        );
        assert!(d < 1e-12, "{}: FK differs from Pinocchio by {d:e}", r["name"]);
    }
    assert!(import_fixture(&robots[3]).joints[0].is_continuous());
}

/// External oracle: Pinocchio's `computeGeneralizedGravity` (joints outside the chain locked
/// at zero) against poecal's static gravity torques of the imported model, whose bodies fold
/// every link's `<inertial>` (fixed links, side branches, links past the tip) into the
/// chain's bodies: the example-robot-data URDFs and the bundled ones, ≤ 1e-9 relative.
#[test]
fn gravity_torques_agree_with_pinocchio() {
    let t = fixtures("pinocchio_gravity.toml");
    let robots = t["robot"].as_array().unwrap();
    assert!(robots.len() >= 9);
    for r in robots {
        let name = r["name"].as_str().unwrap();
        let path = root().join(r["urdf"].as_str().unwrap());
        let mut m = import_at(r, &path);
        let mass = m
            .mass
            .as_mut()
            .unwrap_or_else(|| panic!("{name}: no mass properties imported"));
        let g = floats(&r["gravity_base"]);
        mass.gravity_m_s2 = nalgebra::Vector3::new(g[0], g[1], g[2]);
        let mut worst = 0.0f64;
        for c in r["case"].as_array().unwrap() {
            let expected = floats(&c["tau"]);
            let tau = poecal::model::inertia::gravity_torques(&m, m.mass.as_ref().unwrap(), &floats(&c["q"]));
            let scale = expected.iter().fold(1e-12f64, |a, x| a.max(x.abs()));
            for (a, b) in tau.iter().zip(&expected) {
                worst = worst.max((a - b).abs() / scale);
            }
        }
        println!("{name:<12} gravity torques vs Pinocchio: max relative error {worst:.1e}");
        assert!(
            worst <= 1e-9,
            "{name}: gravity torques differ from Pinocchio by {worst:e} (relative)"
        );
    }
}

/// Real files: the Panda's second finger mimics the first.
#[test]
fn panda_finger_chain_is_refused_for_its_mimic_joint() {
    let (ok, _, err) = poecal(&[
        "model",
        "from-urdf",
        "tests/fixtures/urdf/panda.urdf",
        "--base",
        "panda_link0",
        "--tip",
        "panda_rightfinger",
        "--out",
        s(&tmp("panda").join("m.toml")),
    ]);
    assert!(
        !ok && err.contains("panda_finger_joint2") && err.contains("mimics"),
        "{err}"
    );
    assert!(err.contains("tests/fixtures/urdf/panda.urdf:"), "{err}");
}

/// URDF → model → calibrate → URDF → Pinocchio. The committed calibrated models reproduce
/// Pinocchio's FK of the committed exported URDFs to 1e-12; exporting them again gives the
/// same bytes; and importing + calibrating on the committed measurements again gives the
/// same FK (to the calibration's numerical reproducibility).
#[test]
fn export_round_trip_agrees_with_pinocchio() {
    let t = fixtures("pinocchio_roundtrip.toml");
    let fx = root().join("tests/fixtures");
    let robots = t["robot"].as_array().unwrap();
    let names: Vec<&str> = robots.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["ur5", "panda", "ur10e_rail"]);
    for r in robots {
        let name = r["name"].as_str().unwrap();
        let cal = Model::from_toml_file(&fx.join(r["model"].as_str().unwrap())).unwrap();
        let d = worst(&cal, r);
        println!("{name:<6} Pinocchio FK of the exported URDF vs the calibrated model: {d:.2e}");
        assert!(d < 1e-12, "{name}: {d:e}");
        // The export is deterministic: the same model and template give the same bytes.
        let dir = tmp(&format!("rt-{name}"));
        let out = dir.join("x.urdf");
        let (ok, _, err) = poecal(&[
            "model",
            "to-urdf",
            s(&fx.join(r["model"].as_str().unwrap())),
            "--template",
            s(&fx.join(r["template"].as_str().unwrap())),
            "--out",
            s(&out),
        ]);
        assert!(ok, "{err}");
        let committed = std::fs::read(fx.join(r["urdf"].as_str().unwrap())).unwrap();
        assert!(
            std::fs::read(&out).unwrap() == committed,
            "{name}: export differs from the committed URDF"
        );
        // Import and calibrate again from the committed measurements.
        let nominal = dir.join("nominal.toml");
        let template = fx.join(r["template"].as_str().unwrap());
        let mut args = vec![
            "model",
            "from-urdf",
            s(&template),
            "--base",
            r["base"].as_str().unwrap(),
            "--tip",
            r["tip"].as_str().unwrap(),
            "--out",
            s(&nominal),
        ];
        let tool = r.get("tool").map(|v| {
            floats(v)
                .iter()
                .map(|x| format!("{x:?}"))
                .collect::<Vec<_>>()
                .join(" ")
        });
        if let Some(tool) = &tool {
            args.extend(["--tool", tool.as_str()]);
        }
        let (ok, _, err) = poecal(&args);
        assert!(ok, "{err}");
        let recal = dir.join("cal.toml");
        let (ok, _, err) = poecal(&[
            "calibrate",
            "--model",
            s(&nominal),
            "--poses",
            s(&fx.join(r["measured"].as_str().unwrap())),
            "--out-model",
            s(&recal),
        ]);
        assert!(ok, "{err}");
        let d = worst(&Model::from_toml_file(&recal).unwrap(), r);
        assert!(
            d < 1e-9,
            "{name}: recalibration differs from the fixture by {d:e}"
        );
    }
}

/// The bundled UR10e: its hand-written URDF, imported, is Rz(π) times the published
/// standard DH product, and the DH table file gives the same FK through `from-dh`.
#[test]
fn bundled_ur10e_matches_its_published_dh_table() {
    let m = Model::from_toml_file(&root().join("datasets/models/ur10e.toml")).unwrap();
    let a = [0.0, -0.6127, -0.57155, 0.0, 0.0, 0.0];
    let d = [0.1807, 0.0, 0.0, 0.17415, 0.11985, 0.11655];
    let h = std::f64::consts::FRAC_PI_2;
    let alpha = [h, 0.0, 0.0, h, -h, 0.0];
    let tool = m.source.as_ref().and_then(|s| s.tool_xyz_rpy).unwrap();
    let dir = tmp("ur10e-dh");
    let (ok, _, err) = poecal(&[
        "model",
        "from-dh",
        "datasets/models/ur10e_dh.csv",
        "--convention",
        "standard",
        "--tool",
        &tool
            .iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(" "),
        "--out",
        s(&dir.join("dh.toml")),
    ]);
    assert!(ok, "{err}");
    let dh = Model::from_toml_file(&dir.join("dh.toml")).unwrap();
    let rz_pi = poecal::lie::Se3::new(
        nalgebra::Matrix3::new(-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0),
        nalgebra::Vector3::zeros(),
    );
    for q in [
        [0.0; 6],
        [0.3, -1.2, 1.5, -0.9, -1.6, 0.4],
        [-2.0, -0.5, -2.5, 1.0, 0.7, -3.0],
    ] {
        let mut t = poecal::lie::Se3::identity();
        for i in 0..6 {
            t = t * poecal::model::dh_standard(d[i], q[i], a[i], alpha[i]);
        }
        t = rz_pi * t * poecal::robot::chain::xyz_rpy(tool);
        let e = (m.fk(&q).unwrap().end.to_matrix() - t.to_matrix()).abs().max();
        assert!(e < 1e-14, "URDF import vs DH product: {e}");
        let e = (rz_pi * dh.fk(&q).unwrap().end).to_matrix() - t.to_matrix();
        assert!(e.abs().max() < 1e-14, "from-dh vs DH product: {}", e.abs().max());
    }
}

fn run_ok(args: &[&str]) -> String {
    let (ok, out, err) = poecal(args);
    assert!(ok, "poecal {args:?}: {err}");
    out
}

/// from-urdf → calibrate → to-urdf with the template through the CLI: only the chain's
/// origins change, everything else of the file is kept byte for byte; the change table is
/// written; old model files still load.
#[test]
fn cli_from_urdf_calibrate_to_urdf_keeps_the_template() {
    let d = tmp("cli-urdf");
    let urdf_path = "datasets/models/ur10e.urdf";
    let nominal = d.join("ur10e.toml");
    let out = run_ok(&[
        "model",
        "from-urdf",
        urdf_path,
        "--base",
        "base_link",
        "--tip",
        "tool0",
        "--tool",
        "0 0 0.08 0 0 0",
        "--out",
        s(&nominal),
    ]);
    assert!(out.contains("6 moving joints"), "{out}");
    let m = Model::from_toml_file(&nominal).unwrap();
    let src = m.source.as_ref().unwrap();
    assert!(
        Path::new(&d).join(&src.path).exists(),
        "source path {} is relative to the model",
        src.path
    );
    // An actual robot, exact measurements, calibration.
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(4);
    let actual = poecal::sim::perturb_model(&m, &mut rng, &poecal::sim::ErrorProfile::default());
    let home = [0.0, -1.2, 1.7, -2.0, -1.57, 0.0];
    let meas: Vec<_> = (0..40)
        .map(|k| {
            let q = poecal::sim::random_joints_near(&mut rng, &m, &home, 0.6);
            let t = actual.fk(&q).unwrap().end;
            (k as i64, q, t)
        })
        .collect();
    let ids: Vec<i64> = meas.iter().map(|x| x.0).collect();
    let qs: Vec<Vec<f64>> = meas.iter().map(|x| x.1.clone()).collect();
    let ts: Vec<_> = meas.iter().map(|x| x.2).collect();
    let mut df = poecal::table::codec::encode_poses(&ids, &qs, &ts).unwrap();
    let poses = d.join("measured.csv");
    poecal::table::write_table(&mut df, &poses, poecal::schema::get("measured_poses").unwrap(), 6).unwrap();
    let cal = d.join("cal.toml");
    run_ok(&[
        "calibrate",
        "--model",
        s(&nominal),
        "--poses",
        s(&poses),
        "--out-model",
        s(&cal),
    ]);
    let exported = d.join("ur10e_cal.urdf");
    let out = run_ok(&[
        "model",
        "to-urdf",
        s(&cal),
        "--template",
        urdf_path,
        "--out",
        s(&exported),
    ]);
    assert!(out.contains("7 joint origins"), "{out}");
    let text = std::fs::read_to_string(&exported).unwrap();
    let orig = std::fs::read_to_string(root().join(urdf_path)).unwrap();
    // Outside the 7 rewritten <origin> elements the bytes are the original's.
    let changed = [
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
        "flange-tool0",
    ];
    let cut = |t: &str| {
        let r = urdf::parse(t, "x").unwrap();
        let mut spans: Vec<_> = r
            .joints
            .iter()
            .filter(|j| changed.contains(&j.name.as_str()))
            .map(|j| j.origin_span.clone().unwrap())
            .collect();
        spans.sort_by_key(|x| x.start);
        let mut o = String::new();
        let mut at = 0;
        for sp in spans {
            o.push_str(&t[at..sp.start]);
            at = sp.end;
        }
        o + &t[at..]
    };
    assert_eq!(cut(&text), cut(&orig));
    assert!(
        text.contains("<gazebo reference=\"shoulder_link\">") && text.contains("<mass value=\"13.051\"/>")
    );
    // The exported URDF, imported again, is the calibrated model; the calibrated model is
    // the actual robot.
    let back = urdf::import(
        &text,
        "x",
        &ImportSpec {
            base: "base_link",
            tip: "tool0",
            tool: Some([0.0, 0.0, 0.08, 0.0, 0.0, 0.0]),
            source_path: "x".into(),
        },
    )
    .unwrap();
    let calm = Model::from_toml_file(&cal).unwrap();
    for q in [home, [0.5, -1.0, 1.2, -1.5, -1.2, 0.8]] {
        let e = (back.fk(&q).unwrap().end.to_matrix() - calm.fk(&q).unwrap().end.to_matrix())
            .abs()
            .max();
        assert!(e < 1e-12, "{e}");
        let e = (calm.fk(&q).unwrap().end.to_matrix() - actual.fk(&q).unwrap().end.to_matrix())
            .abs()
            .max();
        assert!(e < 1e-8, "{e}");
    }
    // The change table.
    let ch = poecal::table::read_table(&d.join("ur10e_cal_changes.parquet")).unwrap();
    assert_eq!(ch.height(), 7);
    let dpos = poecal::table::f64_column(&ch, "dpos_mm", Path::new("c")).unwrap();
    assert!(dpos.iter().all(|x| *x > 0.01 && *x < 30.0), "{dpos:?}");
    // A fresh kinematic URDF, and errors.
    run_ok(&["model", "to-urdf", s(&cal), "--out", s(&d.join("fresh.urdf"))]);
    let (ok, _, err) = poecal(&[
        "model",
        "to-urdf",
        PA10,
        "--template",
        urdf_path,
        "--out",
        s(&d.join("y.urdf")),
    ]);
    assert!(!ok && err.contains("not imported from a URDF"), "{err}");
    let (ok, _, err) = poecal(&[
        "model",
        "from-urdf",
        "robot.urdf.xacro",
        "--base",
        "a",
        "--tip",
        "b",
        "--out",
        s(&d.join("z.toml")),
    ]);
    assert!(!ok && err.contains("expand it first"), "{err}");
    // Old model files load unchanged.
    assert_eq!(Model::from_toml_file(Path::new(PA10)).unwrap().source, None);
}

const PA10: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/models/pa10.toml");

/// A two-joint arm as xacro writes it: the namespace declared, xacro text left in comments.
const XACRO_OUTPUT: &str = r#"<?xml version="1.0"?>
<!-- This document was autogenerated by xacro from two.urdf.xacro -->
<robot name="two" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <!-- <xacro:include filename="$(find two)/urdf/two.xacro"/> -->
  <link name="world"/>
  <link name="base_link"/>
  <link name="upper"/>
  <link name="fore"/>
  <link name="tool0"/>
  <!-- xacro:macro name="two_arm" params="prefix ${reach}" -->
  <joint name="mount" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
  </joint>
  <joint name="shoulder_joint" type="revolute">
    <parent link="base_link"/>
    <child link="upper"/>
    <origin xyz="0 0 0.2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper"/>
    <child link="fore"/>
    <origin xyz="0.4 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="flange" type="fixed">
    <parent link="fore"/>
    <child link="tool0"/>
    <origin xyz="0.3 0 0"/>
  </joint>
</robot>
"#;

/// Issue 25 (1, 7, 8) through the CLI: xacro output with xacro text in comments imports, a
/// real xacro file is refused with its line; duplicate joint names in a URDF and a DH table
/// are refused with the file, the lines and the fix; `--base universe` is the root link.
#[test]
fn cli_urdf_input_xacro_duplicates_and_universe() {
    let d = tmp("cli-urdf-input");
    let write = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let from_urdf = |urdf: &str, base: &str| {
        poecal(&[
            "model",
            "from-urdf",
            urdf,
            "--base",
            base,
            "--tip",
            "tool0",
            "--out",
            s(&d.join("m.toml")),
        ])
    };
    let two = write("two.urdf", XACRO_OUTPUT);
    let (ok, out, err) = from_urdf(&two, "base_link");
    assert!(
        ok && out.contains("2 moving joints from base_link to tool0") && !out.contains("note"),
        "{err}"
    );
    // A real xacro file (same namespace declaration, one xacro element).
    let x = write(
        "x.urdf",
        &XACRO_OUTPUT.replace(
            "  <link name=\"fore\"/>",
            "  <xacro:property name=\"reach\" value=\"0.4\"/>",
        ),
    );
    let (ok, _, err) = from_urdf(&x, "base_link");
    assert!(
        !ok && err.contains(&format!(
            "{x}:8: this is a xacro file (<xacro:property> is a xacro element)"
        )) && err.contains(&format!("expand it first: `xacro {x} > robot.urdf`")),
        "{err}"
    );
    // Duplicate joint names.
    let dup = write(
        "dup.urdf",
        &XACRO_OUTPUT.replace("\"elbow_joint\"", "\"shoulder_joint\""),
    );
    let (ok, _, err) = from_urdf(&dup, "base_link");
    assert!(
        !ok && err.contains(&format!(
            "{dup}:22: a second joint named 'shoulder_joint' (the first is on line 15): joint names must be unique in a URDF; rename or remove one of them"
        )),
        "{err}"
    );
    let csv = write(
        "dh.csv",
        "name,a_m,alpha_deg,d_m,lower_deg,upper_deg\nj1,0,90,0.2,-170,170\nelbow,0.4,0,0,-170,170\nelbow,0.3,0,0,-170,170\n",
    );
    let (ok, _, err) = poecal(&[
        "model",
        "from-dh",
        &csv,
        "--convention",
        "standard",
        "--out",
        s(&d.join("dh.toml")),
    ]);
    assert!(
        !ok && err.contains(&format!(
            "{csv}: row 3, column 'name': joint 'elbow' (line 4) has the name of row 2 (line 3): joint names must be unique; rename one of them"
        )),
        "{err}"
    );
    // --base universe: the root link, said so; the model records the real link and exports.
    let (ok, out, err) = from_urdf(&two, "universe");
    assert!(
        ok && out.contains("2 moving joints from world to tool0")
            && out.contains("note: base 'universe' taken as the URDF's root link 'world'"),
        "{err}"
    );
    let m = Model::from_toml_file(&d.join("m.toml")).unwrap();
    assert_eq!(m.source.as_ref().unwrap().base_link.as_deref(), Some("world"));
    run_ok(&[
        "model",
        "to-urdf",
        s(&d.join("m.toml")),
        "--template",
        &two,
        "--out",
        s(&d.join("back.urdf")),
    ]);
    let two_roots = write(
        "roots.urdf",
        &XACRO_OUTPUT.replace(
            "<link name=\"world\"/>",
            "<link name=\"world\"/><link name=\"table\"/>",
        ),
    );
    let (ok, _, err) = from_urdf(&two_roots, "universe");
    assert!(
        !ok && err.contains(&format!("{two_roots}: --base universe"))
            && err.contains("this URDF has 2 (world, table): give the base link by name"),
        "{err}"
    );
}

/// The bundled UR10e session regenerates byte for byte from its simulate.toml.
#[test]
fn ur10e_session_regenerates_byte_identical() {
    let d = tmp("sim-ur10e");
    let dir = root().join("datasets/ur10e-sim");
    let out = run_ok(&[
        "simulate",
        "--config",
        s(&dir.join("simulate.toml")),
        "--out",
        s(&d),
    ]);
    assert!(out.contains("truth check"), "{out}");
    for f in [
        "joints.csv",
        "tracker.csv",
        "truth.toml",
        "truth_model.toml",
        "truth_poses.csv",
    ] {
        let a = std::fs::read(d.join(f)).unwrap();
        let b = std::fs::read(dir.join(f)).unwrap();
        assert!(
            a == b,
            "datasets/ur10e-sim/{f} differs from what simulate.toml generates"
        );
    }
}

/// pipelines/ur10.toml calibrates the UR10e session, and its calibrated_frames table goes
/// back into the UR10e URDF with `to-urdf --model`.
#[test]
fn ur10_pipeline_calibrates_and_exports() {
    let d = tmp("ur10-pipeline");
    run_ok(&[
        "run",
        "pipelines/ur10.toml",
        "--out",
        s(&d),
        "--rerun",
        "off",
        "-q",
    ]);
    let v = poecal::table::read_table(&d.join("verification_summary.parquet")).unwrap();
    let p = Path::new("verification_summary");
    let strs = |c: &str| -> Vec<String> {
        v.column(c)
            .unwrap()
            .str()
            .unwrap()
            .iter()
            .map(|x| x.unwrap().to_string())
            .collect()
    };
    let (set, model) = (strs("set"), strs("model"));
    let err = poecal::table::f64_column(&v, "mean_pos_err_m", p).unwrap();
    let at = |s_: &str, m_: &str| {
        (0..set.len())
            .find(|&i| set[i] == s_ && model[i] == m_)
            .map(|i| err[i])
            .unwrap()
    };
    let (before, after) = (at("verification", "nominal"), at("verification", "calibrated"));
    assert!(
        before > 5e-4 && after < 1e-4 && after < before / 10.0,
        "{before} -> {after}"
    );
    let urdf_out = d.join("ur10e_calibrated.urdf");
    let out = run_ok(&[
        "model",
        "to-urdf",
        s(&d.join("calibrated_frames.parquet")),
        "--model",
        "datasets/models/ur10e.toml",
        "--template",
        "datasets/models/ur10e.urdf",
        "--out",
        s(&urdf_out),
        "--changes",
        s(&d.join("changes.csv")),
    ]);
    assert!(out.contains("7 joint origins"), "{out}");
    let ch = std::fs::read_to_string(d.join("changes.csv")).unwrap();
    assert_eq!(ch.lines().count(), 8, "{ch}");
    let (ok, _, err) = poecal(&[
        "model",
        "to-urdf",
        s(&d.join("calibrated_frames.parquet")),
        "--out",
        s(&d.join("x.urdf")),
    ]);
    assert!(!ok && err.contains("add --model"), "{err}");
}
