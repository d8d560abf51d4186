use super::*;
use crate::robot::urdf::tests::ARM;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn pa10() -> Model {
    Model::from_toml_str(include_str!("../../../datasets/models/pa10.toml"), "pa10.toml").unwrap()
}

fn imported(text: &str, base: &str, tip: &str, tool: Option<[f64; 6]>) -> Model {
    urdf::import(
        text,
        "toy.urdf",
        &ImportSpec {
            base,
            tip,
            tool,
            source_path: "toy.urdf".into(),
        },
    )
    .unwrap()
}

fn perturbed(m: &Model, seed: u64) -> Model {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut c = m.clone();
    for f in &mut c.frames {
        *f = crate::sim::perturb_frame(f, &mut rng, 0.002, 0.004);
    }
    c
}

/// The text with the `<origin>` elements of `joints` cut out (to compare everything else).
fn without_origins(text: &str, joints: &[&str]) -> String {
    let robot = urdf::parse(text, "x").unwrap();
    let mut spans: Vec<_> = robot
        .joints
        .iter()
        .filter(|j| joints.contains(&j.name.as_str()))
        .filter_map(|j| j.origin_span.clone())
        .collect();
    spans.sort_by_key(|r| r.start);
    let mut out = String::new();
    let mut at = 0;
    for r in spans {
        out.push_str(&text[at..r.start]);
        out.push('@');
        at = r.end;
    }
    out.push_str(&text[at..]);
    out
}

fn fk_close(a: &Model, b: &Model, tol: f64) {
    for q in [[0.0, 0.0, 0.0], [0.4, 0.3, -1.2], [-1.5, 0.1, 2.5]] {
        let d = (a.fk(&q).unwrap().end.to_matrix() - b.fk(&q).unwrap().end.to_matrix())
            .abs()
            .max();
        assert!(d < tol, "FK differs by {d}");
    }
}

#[test]
fn template_keeps_every_other_byte_and_reproduces_the_calibrated_fk() {
    let tool = Some([0.0, 0.0, 0.12, 0.0, 0.0, 0.0]);
    let nominal = imported(ARM, "world", "flange", tool);
    let cal = perturbed(&nominal, 5);
    let p = patch_template(ARM, "toy.urdf", &cal, false).unwrap();
    assert!(p.notes.is_empty(), "{:?}", p.notes);
    let changed = ["j1", "j2", "j3", "to_flange"];
    assert_eq!(without_origins(&p.text, &changed), without_origins(ARM, &changed));
    assert_ne!(p.text, ARM);
    let back = imported(&p.text, "world", "flange", tool);
    fk_close(&back, &cal, 1e-12);
    // The change table: one row per written origin, relative to the original URDF.
    assert_eq!(
        p.changes
            .iter()
            .map(|c| c.urdf_joint.as_str())
            .collect::<Vec<_>>(),
        changed
    );
    assert!(p.changes.iter().all(|c| c.written));
    let big = p
        .changes
        .iter()
        .map(|c| c.dp_m.iter().map(|x| x.abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    assert!(big > 1e-4 && big < 0.02, "{big}");
    // Unchanged frames leave the file as it was, up to number formatting of the origins.
    let same = patch_template(ARM, "toy.urdf", &nominal, false).unwrap();
    assert!(
        same.changes
            .iter()
            .all(|c| c.dp_m.iter().chain(&c.dr_rad).all(|x| x.abs() < 1e-14))
    );
}

#[test]
fn missing_origin_is_inserted_with_the_indentation_of_its_siblings() {
    let text = ARM.replace("    <origin xyz=\"0 0.2 0\"/>\n", "");
    let cal = perturbed(&imported(&text, "world", "flange", None), 2);
    let p = patch_template(&text, "toy.urdf", &cal, false).unwrap();
    let at = p.text.find("<joint name=\"j3\"").unwrap();
    let block = &p.text[at..at + p.text[at..].find("</joint>").unwrap()];
    let lines: Vec<&str> = block.lines().collect();
    assert!(lines[1].starts_with("    <origin xyz="), "{block}");
    assert!(lines[2] == "    <parent link=\"l2\"/>", "{block}");
    fk_close(&imported(&p.text, "world", "flange", None), &cal, 1e-12);
}

#[test]
fn tip_under_a_moving_joint_gets_an_appended_tool_joint() {
    let nominal = imported(ARM, "world", "l3", None);
    let cal = perturbed(&nominal, 3);
    let p = patch_template(ARM, "toy.urdf", &cal, false).unwrap();
    assert!(
        p.notes.iter().any(|n| n.contains("'l3_calibrated'")),
        "{:?}",
        p.notes
    );
    let end = p.text.rfind("</robot>").unwrap();
    assert_eq!(&p.text[end..], &ARM[ARM.rfind("</robot>").unwrap()..]);
    assert!(p.text[..end].ends_with("  </joint>\n"));
    let back = imported(&p.text, "world", "l3_calibrated", None);
    fk_close(&back, &cal, 1e-12);
    // --keep-tip: no appended joint, the tool frame's change is reported but not written.
    let k = patch_template(ARM, "toy.urdf", &cal, true).unwrap();
    assert!(!k.text.contains("l3_calibrated"));
    let last = k.changes.last().unwrap();
    assert!(!last.written && last.frame == 4);
}

#[test]
fn template_of_another_robot_is_refused() {
    let cal = imported(ARM, "world", "flange", None);
    let other = ARM.replace("name=\"j2\"", "name=\"j2b\"");
    let e = patch_template(&other, "other.urdf", &cal, false)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("other.urdf") && e.contains("use the URDF the model came from"),
        "{e}"
    );
    // A changed file with the same chain works, with a note.
    let edited = ARM.replace("Gazebo/Grey", "Gazebo/Blue");
    let p = patch_template(&edited, "edited.urdf", &cal, false).unwrap();
    assert!(
        p.notes[0].contains("is not the file the model was imported from"),
        "{:?}",
        p.notes
    );
    let mut pa10 = pa10();
    pa10.source = None;
    let e = patch_template(ARM, "toy.urdf", &pa10, false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("was not imported from a URDF"), "{e}");
}

#[test]
fn fresh_urdf_reproduces_the_model() {
    let tool = Some([0.01, 0.0, 0.1, 0.0, 0.2, 0.0]);
    let cal = perturbed(&imported(ARM, "world", "flange", tool), 9);
    let text = fresh_urdf(&cal, "cal.toml");
    let back = imported(&text, "world", "flange", tool);
    fk_close(&back, &cal, 1e-12);
    let robot = urdf::parse(&text, "fresh").unwrap();
    assert!(
        robot
            .joints
            .iter()
            .filter(|j| j.kind != "fixed")
            .all(|j| j.axis == nalgebra::Vector3::z())
    );
    assert!(text.contains("type=\"continuous\"") && text.contains("poecal_tool"));
    // A model without a source (the PA-10) gets generic link names.
    let pa10 = pa10();
    let text = fresh_urdf(&pa10, "pa10.toml");
    let back = urdf::import(
        &text,
        "pa10.urdf",
        &ImportSpec {
            base: "base_link",
            tip: "tool0",
            tool: None,
            source_path: "pa10.urdf".into(),
        },
    )
    .unwrap();
    let q = [0.1, -0.2, 0.3, 0.4, -0.5, 0.6, -0.7];
    let d = (back.fk(&q).unwrap().end.to_matrix() - pa10.fk(&q).unwrap().end.to_matrix())
        .abs()
        .max();
    assert!(d < 1e-12, "{d}");
}

#[test]
fn numbers_are_written_to_round_trip() {
    for x in [
        0.0,
        1.0,
        -0.1273,
        6.123233995736766e-17,
        1e7,
        -std::f64::consts::PI,
        1e-5,
    ] {
        let s = num(x);
        assert_eq!(s.parse::<f64>().unwrap(), x, "{s}");
    }
    assert_eq!(num(0.5), "0.5");
    assert_eq!(num(1.5e-17), "1.5e-17");
}
