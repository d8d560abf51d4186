use super::*;
use crate::robot::chain::chain_fk;

/// A small arm: a fixed mount, a revolute joint about -y, two fixed joints, a prismatic joint
/// along a skew axis, a continuous joint about x, a fixed flange; a gripper finger that
/// mimics another joint and a transmission with a nested <joint> outside the chain.
pub(crate) const ARM: &str = r#"<?xml version="1.0"?>
<robot name="toy">
  <link name="world"/>
  <link name="base"/>
  <link name="l1"/>
  <link name="l1b"/>
  <link name="l1c"/>
  <link name="l2"/>
  <link name="l3"/>
  <link name="flange"/>
  <link name="finger"/>
  <link name="camera"/>
  <joint name="mount" type="fixed">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0.1 0 0.2" rpy="0 0 1.0"/>
  </joint>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="l1"/>
    <origin xyz="0 0 0.3" rpy="0.1 0.2 0.3"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="1"/>
  </joint>
  <joint name="f1" type="fixed">
    <parent link="l1"/>
    <child link="l1b"/>
    <origin xyz="0.05 0.01 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <joint name="f2" type="fixed">
    <parent link="l1b"/>
    <child link="l1c"/>
  </joint>
  <joint name="j2" type="prismatic">
    <parent link="l1c"/>
    <child link="l2"/>
    <origin xyz="0.4 0 0" rpy="-0.3 0 0"/>
    <axis xyz="1 1 0"/>
    <limit lower="0" upper="0.5" effort="10" velocity="1"/>
  </joint>
  <joint name="j3" type="continuous">
    <parent link="l2"/>
    <child link="l3"/>
    <origin xyz="0 0.2 0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="to_flange" type="fixed">
    <parent link="l3"/>
    <child link="flange"/>
    <origin xyz="0 0 0.1" rpy="3.141592653589793 0 0"/>
  </joint>
  <joint name="finger_joint" type="prismatic">
    <parent link="flange"/>
    <child link="finger"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="1"/>
    <mimic joint="j3"/>
  </joint>
  <joint name="cam" type="fixed">
    <parent link="base"/>
    <child link="camera"/>
  </joint>
  <transmission name="t1">
    <joint name="j1"><hardwareInterface>x</hardwareInterface></joint>
  </transmission>
  <gazebo reference="l1"><material>Gazebo/Grey</material></gazebo>
</robot>
"#;

fn spec<'a>(base: &'a str, tip: &'a str) -> ImportSpec<'a> {
    ImportSpec {
        base,
        tip,
        tool: None,
        source_path: "toy.urdf".into(),
    }
}

fn err(text: &str, path: &str, base: &str, tip: &str) -> String {
    import(text, path, &spec(base, tip)).unwrap_err().to_string()
}

#[test]
fn imports_the_chain_with_axes_and_fixed_joints_folded() {
    let tool = [0.01, 0.02, 0.15, 0.1, -0.2, 0.3];
    let m = import(
        ARM,
        "toy.urdf",
        &ImportSpec {
            tool: Some(tool),
            ..spec("world", "flange")
        },
    )
    .unwrap();
    assert_eq!(m.n_joints(), 3);
    assert_eq!(m.joints[1].kind, JointKind::Prismatic);
    assert!(m.joints[2].is_continuous());
    assert_eq!((m.joints[0].lower, m.joints[0].upper), (-2.0, 2.0));
    let src = m.source.as_ref().unwrap();
    let groups: Vec<Vec<&str>> = src
        .frame
        .iter()
        .map(|f| f.urdf_joints.iter().map(|s| s.as_str()).collect())
        .collect();
    assert_eq!(
        groups,
        vec![
            vec!["mount", "j1"],
            vec!["f1", "f2", "j2"],
            vec!["j3"],
            vec!["to_flange"]
        ]
    );
    assert_eq!(src.frame[3].link, "flange");
    assert_eq!(src.sha256, crate::robot::sha256_hex(ARM.as_bytes()));
    // FK against the URDF chain product T = Π O_k M_k(q_k) · T_tool.
    let robot = parse(ARM, "toy.urdf").unwrap();
    let idx = robot.chain("world", "flange", "toy.urdf").unwrap();
    let chain = robot.chain_joints(&idx, "toy.urdf").unwrap();
    assert!((chain[1].axis - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-16);
    assert!((chain[4].axis.norm() - 1.0).abs() < 1e-15, "axes are normalised");
    for q in [[0.0, 0.0, 0.0], [0.5, 0.2, -1.0], [-1.9, 0.45, 7.0]] {
        let a = chain_fk(&chain, &q, &chain::xyz_rpy(tool));
        let b = m.fk(&q).unwrap().end;
        assert!((a.to_matrix() - b.to_matrix()).abs().max() < 1e-14);
    }
    // The model file keeps it all and loads back unchanged.
    let back = Model::from_toml_str(&m.to_toml_string().unwrap(), "m.toml").unwrap();
    assert_eq!(back.source, m.source);
    assert!(back.joints[2].is_continuous());
    for (a, b) in m.frames.iter().zip(&back.frames) {
        assert!((a.to_matrix() - b.to_matrix()).abs().max() < 1e-15);
    }
}

#[test]
fn chain_from_an_inner_base_and_nested_joints_ignored() {
    let m = import(ARM, "toy.urdf", &spec("l1", "l3")).unwrap();
    assert_eq!(
        m.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>(),
        ["j2", "j3"]
    );
    let robot = parse(ARM, "toy.urdf").unwrap();
    assert_eq!(
        robot.joints.len(),
        9,
        "the <joint> inside <transmission> is not a joint"
    );
}

#[test]
fn malformed_xml_names_the_line() {
    let bad = ARM.replace("<link name=\"l2\"/>", "<link name=\"l2\">");
    let e = err(&bad, "toy.urdf", "world", "flange");
    assert!(e.starts_with("toy.urdf:") && e.contains("malformed XML"), "{e}");
    let line: u32 = e.split(':').nth(1).unwrap().parse().unwrap();
    assert!(line > 6, "{e}");
}

#[test]
fn unknown_link_suggests_the_closest() {
    let e = err(ARM, "toy.urdf", "world", "flang");
    assert!(
        e.contains("no link 'flang' (--tip)") && e.contains("did you mean 'flange'"),
        "{e}"
    );
    let e = err(ARM, "toy.urdf", "wrld", "flange");
    assert!(e.contains("(--base)") && e.contains("'world'"), "{e}");
}

#[test]
fn tip_not_below_base() {
    let e = err(ARM, "toy.urdf", "l3", "l1");
    assert!(e.contains("tip link 'l1' is not below base link 'l3'"), "{e}");
    assert!(
        e.contains("l1 ← base ← world") && e.contains("swap --base and --tip"),
        "{e}"
    );
    let e = err(ARM, "toy.urdf", "camera", "l2");
    assert!(e.contains("not below") && !e.contains("swap"), "{e}");
}

#[test]
fn mimic_floating_planar_and_zero_axes_are_refused_with_the_line() {
    let e = err(ARM, "toy.urdf", "world", "finger");
    assert!(
        e.contains("joint 'finger_joint'") && e.contains("mimics joint 'j3'"),
        "{e}"
    );
    let line: u32 = e.split(':').nth(1).unwrap().parse().unwrap();
    assert_eq!(
        ARM.lines().nth(line as usize - 1).unwrap().trim(),
        "<joint name=\"finger_joint\" type=\"prismatic\">"
    );
    for kind in ["floating", "planar"] {
        let t = ARM.replace(
            "name=\"j3\" type=\"continuous\"",
            &format!("name=\"j3\" type=\"{kind}\""),
        );
        let e = err(&t, "toy.urdf", "world", "flange");
        assert!(e.contains(&format!("a {kind} joint is in the chain")), "{e}");
        // Outside the chain it does not matter.
        assert!(import(&t, "toy.urdf", &spec("world", "l2")).is_ok());
    }
    let t = ARM.replace("<axis xyz=\"1 1 0\"/>", "<axis xyz=\"0 0 0\"/>");
    let e = err(&t, "toy.urdf", "world", "flange");
    assert!(e.contains("joint 'j2'") && e.contains("zero-length axis"), "{e}");
    let t = ARM.replace(
        "<limit lower=\"-2\" upper=\"2\" effort=\"10\" velocity=\"1\"/>",
        "",
    );
    let e = err(&t, "toy.urdf", "world", "flange");
    assert!(e.contains("joint 'j1'") && e.contains("needs <limit"), "{e}");
    let t = ARM.replace("rpy=\"-0.3 0 0\"", "rpy=\"-0.3 0\"");
    let e = err(&t, "toy.urdf", "world", "flange");
    assert!(e.contains("rpy=\"-0.3 0\": expected 3 numbers"), "{e}");
}

#[test]
fn xacro_files_are_recognised() {
    let e = err(ARM, "arm.urdf.xacro", "world", "flange");
    assert!(
        e.contains("xacro file") && e.contains("xacro arm.urdf.xacro > robot.urdf"),
        "{e}"
    );
    let t = ARM.replace(
        "<link name=\"l3\"/>",
        "<xacro:include filename=\"x.xacro\"/>\n  <link name=\"l3\"/>",
    );
    let e = err(&t, "arm.urdf", "world", "flange");
    assert!(e.starts_with("arm.urdf:9:") && e.contains("<xacro:"), "{e}");
    let t = ARM.replace("xyz=\"0 0.2 0\"", "xyz=\"0 ${d} 0\"");
    let e = err(&t, "arm.urdf", "world", "flange");
    assert!(
        e.contains("unexpanded expression xyz=\"0 ${d} 0\"") && e.contains("expand it first"),
        "{e}"
    );
    // An expanded file that still declares the xacro namespace (as xacro output does) is fine.
    let t = ARM.replace(
        "<robot name=\"toy\">",
        "<robot name=\"toy\" xmlns:xacro=\"http://wiki.ros.org/xacro\">",
    );
    assert!(import(&t, "arm.urdf", &spec("world", "flange")).is_ok());
}

#[test]
fn xacro_is_decided_from_the_parsed_document() {
    // xacro's own output: the namespace declared, xacro text in comments. Not a xacro file.
    let expanded = ARM
        .replace(
            "<robot name=\"toy\">",
            "<robot name=\"toy\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">\n  <!-- <xacro:include filename=\"$(find toy)/urdf/arm.xacro\"/> -->",
        )
        .replace(
            "<link name=\"l3\"/>",
            "<!-- xacro:macro name=\"toy_arm\" params=\"prefix ${d}\" -->\n  <link name=\"l3\"/>",
        );
    assert!(import(&expanded, "arm.urdf", &spec("world", "flange")).is_ok());
    // A real xacro element, with the namespace declared (any URI bound to the prefix).
    for ns in ["http://www.ros.org/wiki/xacro", "http://ros.org/wiki/xacro"] {
        let t = ARM
            .replace(
                "<robot name=\"toy\">",
                &format!("<robot name=\"toy\" xmlns:xacro=\"{ns}\">"),
            )
            .replace(
                "<link name=\"l3\"/>",
                "<xacro:macro name=\"m\" params=\"p\"/>\n  <link name=\"l3\"/>",
            );
        let e = err(&t, "arm.urdf", "world", "flange");
        assert!(
            e.starts_with("arm.urdf:9: this is a xacro file (<xacro:macro> is a xacro element)")
                && e.contains("xacro arm.urdf > robot.urdf"),
            "{e}"
        );
    }
    // A xacro attribute, and a $(…) substitution.
    let t = ARM
        .replace(
            "<robot name=\"toy\">",
            "<robot name=\"toy\" xmlns:xacro=\"http://wiki.ros.org/xacro\">",
        )
        .replace("<link name=\"l3\"/>", "<link name=\"l3\" xacro:if=\"1\"/>");
    let e = err(&t, "arm.urdf", "world", "flange");
    assert!(
        e.starts_with("arm.urdf:9:") && e.contains("xacro:if is a xacro attribute"),
        "{e}"
    );
    let t = ARM.replace(
        "<link name=\"l3\"/>",
        "<link name=\"l3\"><visual><geometry><mesh filename=\"$(find toy)/l3.stl\"/></geometry></visual></link>",
    );
    let e = err(&t, "arm.urdf", "world", "flange");
    assert!(
        e.starts_with("arm.urdf:9:") && e.contains("unexpanded expression filename=\"$(find toy)/l3.stl\""),
        "{e}"
    );
}

#[test]
fn duplicate_joint_and_link_names_are_refused_with_both_lines() {
    let t = ARM.replace("<joint name=\"j3\"", "<joint name=\"j1\"");
    let e = err(&t, "toy.urdf", "world", "flange");
    assert!(
        e.starts_with("toy.urdf:41: a second joint named 'j1' (the first is on line 18)")
            && e.contains("rename or remove one of them"),
        "{e}"
    );
    assert_eq!(
        ARM.lines().nth(17).unwrap().trim(),
        "<joint name=\"j1\" type=\"revolute\">"
    );
    let t = ARM.replace("<link name=\"l3\"/>", "<link name=\"l1\"/>");
    let e = err(&t, "toy.urdf", "world", "flange");
    assert!(
        e.starts_with("toy.urdf:9: a second link named 'l1' (the first is on line 5)")
            && e.contains("link names must be unique"),
        "{e}"
    );
    // The <joint name="j1"> inside <transmission> is not a second joint j1.
    assert!(parse(ARM, "toy.urdf").is_ok());
}

#[test]
fn universe_is_the_root_link() {
    let m = import(ARM, "toy.urdf", &spec("universe", "flange")).unwrap();
    let w = import(ARM, "toy.urdf", &spec("world", "flange")).unwrap();
    assert_eq!(m.frames.len(), w.frames.len());
    for (a, b) in m.frames.iter().zip(&w.frames) {
        assert_eq!(a.to_matrix(), b.to_matrix());
    }
    let src = m.source.as_ref().unwrap();
    assert_eq!(src.base_link.as_deref(), Some("world"));
    assert!(
        m.description.contains("(world → flange:")
            && m.description
                .ends_with("; base 'universe' taken as the URDF's root link 'world'"),
        "{}",
        m.description
    );
    assert_eq!(w.description, m.description.split("; base").next().unwrap());
    // Two roots: which one is meant is not clear.
    let t = ARM.replace(
        "<link name=\"camera\"/>",
        "<link name=\"camera\"/>\n  <link name=\"table\"/>",
    );
    let e = err(&t, "toy.urdf", "universe", "flange");
    assert!(
        e.contains("toy.urdf: --base universe")
            && e.contains("this URDF has 2 (world, table)")
            && e.contains("give the base link by name"),
        "{e}"
    );
    // A link really named universe is that link.
    let t = ARM.replace("\"world\"", "\"universe\"");
    let m = import(&t, "toy.urdf", &spec("universe", "flange")).unwrap();
    assert!(!m.description.contains("taken as"), "{}", m.description);
    assert_eq!(base_note("world", "world"), None);
}
