use super::*;

const PA10_CSV: &str = "\
# PA-10 7C, standard DH (mm, deg)
name,kind,a_mm,alpha_deg,d_mm,theta_deg,lower_deg,upper_deg
S1,revolute,0,-90,317,0,-177,177
S2,revolute,0,90,0,0,-91,91
S3,revolute,0,-90,450,0,-174,174
E1,revolute,0,90,0,0,-137,137
E2,revolute,0,-90,480,0,-255,255
W1,revolute,0,90,0,0,-165,165
W2,revolute,0,0,70,0,-255,255
";

fn err(text: &str, path: &str) -> String {
    import(text, path, Convention::Standard, None, "x", path)
        .unwrap_err()
        .to_string()
}

#[test]
fn standard_table_reproduces_the_bundled_pa10() {
    let m = import(
        PA10_CSV,
        "pa10_dh.csv",
        Convention::Standard,
        Some([0.0, 0.0, 0.1, 0.0, 0.0, 0.0]),
        "pa10",
        "pa10_dh.csv",
    )
    .unwrap();
    let pa10 = Model::from_toml_str(include_str!("../../../datasets/models/pa10.toml"), "pa10").unwrap();
    assert_eq!(m.n_joints(), 7);
    assert!((m.joints[1].upper - 91f64.to_radians()).abs() < 1e-15);
    for q in [[0.0; 7], [0.1, -0.2, 0.3, 0.4, -0.5, 0.6, -0.7]] {
        let d = (m.fk(&q).unwrap().end.to_matrix() - pa10.fk(&q).unwrap().end.to_matrix())
            .abs()
            .max();
        assert!(d < 1e-15, "{d}");
    }
    let src = m.source.as_ref().unwrap();
    assert_eq!(src.convention.as_deref(), Some("standard"));
    let back = Model::from_toml_str(&m.to_toml_string().unwrap(), "m.toml").unwrap();
    assert_eq!(back.source, m.source);
}

/// Modified DH: FK = Π Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ_i + q_i) Tz(d_i + q_i·[prismatic]), in TOML
/// with metres, radians and a prismatic joint.
#[test]
fn modified_table_in_toml_with_a_prismatic_joint() {
    let text = r#"
name = "craig"
convention = "modified"
[[joint]]
name = "q1"
a_m = 0.0
alpha_rad = 0.0
d_m = 0.4
theta_deg = 10
lower_deg = -170
upper_deg = 170
[[joint]]
name = "slide"
kind = "prismatic"
a_mm = 50
alpha_deg = -90
d_mm = 100
lower_mm = 0
upper_mm = 300
[[joint]]
name = "q3"
kind = "continuous"
a_m = 0.3
alpha_deg = 90
d_m = 0.05
"#;
    let m = import(text, "craig.toml", Convention::Modified, None, "x", "craig.toml").unwrap();
    assert_eq!(m.name, "craig");
    assert_eq!(m.joints[1].kind, JointKind::Prismatic);
    assert!((m.joints[1].upper - 0.3).abs() < 1e-15);
    assert!(m.joints[2].is_continuous());
    let rows = [
        (0.0, 0.0, 0.4, 10f64.to_radians(), false),
        (0.05, -std::f64::consts::FRAC_PI_2, 0.1, 0.0, true),
        (0.3, std::f64::consts::FRAC_PI_2, 0.05, 0.0, false),
    ];
    let q = [0.3, 0.12, -1.1];
    let mut t = Se3::identity();
    for ((a, al, d, th, pris), qi) in rows.iter().zip(q) {
        let (th, d) = if *pris { (*th, d + qi) } else { (th + qi, *d) };
        t = t * dh_modified(*a, *al, d, th);
    }
    let e = (m.fk(&q).unwrap().end.to_matrix() - t.to_matrix()).abs().max();
    assert!(e < 1e-15, "{e}");
    let e = import(text, "craig.toml", Convention::Standard, None, "x", "c")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("convention = \"modified\" but --convention standard"),
        "{e}"
    );
}

#[test]
fn bad_tables_name_the_row_and_column() {
    let e = err(&PA10_CSV.replace("alpha_deg", "alpha_dg"), "t.csv");
    assert!(
        e.contains("t.csv: row 1, column 'alpha_dg'") && e.contains("did you mean 'alpha_deg'"),
        "{e}"
    );
    let e = err(&PA10_CSV.replace("a_mm", "a"), "t.csv");
    assert!(
        e.contains("column 'a'") && e.contains("put the unit in the name"),
        "{e}"
    );
    let e = err(
        &PA10_CSV.replace("E1,revolute,0,90,0,0", "E1,revolute,0,ninety,0,0"),
        "t.csv",
    );
    assert!(
        e.contains("row 4, column 'alpha_deg': 'ninety' is not a number"),
        "{e}"
    );
    let e = err(
        &PA10_CSV.replace("W1,revolute,0,90,0,0,-165,165", "W1,revolute,0,90,0,0,-165"),
        "t.csv",
    );
    assert!(e.contains("row 6") && e.contains("line 8 has 7 fields"), "{e}");
    let e = err(&PA10_CSV.replace("S2,revolute", "S2,prismatic"), "t.csv");
    assert!(
        e.contains("row 2, column 'lower'") && e.contains("lower_m or lower_mm"),
        "{e}"
    );
    let e = err(&PA10_CSV.replace("S3,revolute", "S3,spherical"), "t.csv");
    assert!(e.contains("row 3, column 'kind'"), "{e}");
    let e = err(&PA10_CSV.replace("-137,137", "137,-137"), "t.csv");
    assert!(e.contains("row 4, column 'upper'"), "{e}");
    let e = err(
        "[[joint]]\nname = \"a\"\nalpha_deg = 0\nd_m = 0\nlower_deg = -1\nupper_deg = 1\n",
        "t.toml",
    );
    assert!(
        e.contains("t.toml: row 1, column 'a_m': missing (give a_m or a_mm)"),
        "{e}"
    );
    let e = err("jont = []\n", "t.toml");
    assert!(e.contains("unknown or mistyped key 'jont'"), "{e}");
}

#[test]
fn duplicate_joint_names_are_refused_with_the_rows() {
    let e = err(&PA10_CSV.replace("W1,", "E1,"), "t.csv");
    assert!(
        e.contains("t.csv: row 6, column 'name': joint 'E1' (line 8) has the name of row 4 (line 6)")
            && e.contains("joint names must be unique; rename one of them"),
        "{e}"
    );
    assert!(PA10_CSV.lines().nth(5).unwrap().starts_with("E1,"));
    let row = "[[joint]]\nname = \"q\"\na_m = 0\nalpha_deg = 0\nd_m = 0\nlower_deg = -1\nupper_deg = 1\n";
    let e = err(&format!("{row}{row}"), "t.toml");
    assert!(
        e.contains(
            "t.toml: row 2, column 'name': joint 'q' has the name of row 1: joint names must be unique"
        ),
        "{e}"
    );
    // A default name (j<row>) counts too.
    let e = err(
        &format!("{}{row}", row.replace("name = \"q\"\n", "")).replace("\"q\"", "\"j1\""),
        "t.toml",
    );
    assert!(
        e.contains("row 2, column 'name': joint 'j1' has the name of row 1"),
        "{e}"
    );
}

/// Link masses from a DH table: the gravity torques of the model are the gradient of the
/// potential energy of point masses placed by the DH link transforms themselves (standard:
/// A_i = Rz(θ_i + q_i) Tz(d_i) Tx(a_i) Rx(α_i); modified: Rx(α) Tx(a) Rz(θ + q) Tz(d)), for
/// either convention; a row without a mass while others have one is refused.
#[test]
fn link_masses_give_the_gravity_torques_of_the_dh_chain() {
    let text = "\
name,a_mm,alpha_deg,d_mm,theta_deg,lower_deg,upper_deg,mass_kg,com_x_mm,com_y_mm,com_z_mm
j1,0,-90,317,0,-177,177,4.0,10,-20,-50
j2,250,90,0,15,-91,91,3.0,-120,0,5
j3,0,-90,450,0,-174,174,2.5,0,30,-80
j4,40,0,0,-30,-137,137,1.5,-20,10,40
";
    for convention in [Convention::Standard, Convention::Modified] {
        let m = import(text, "t.csv", convention, None, "t", "t.csv").unwrap();
        let mass = m.mass.clone().unwrap();
        let rows: Vec<[f64; 4]> = vec![
            [0.0, -90.0, 317.0, 0.0],
            [250.0, 90.0, 0.0, 15.0],
            [0.0, -90.0, 450.0, 0.0],
            [40.0, 0.0, 0.0, -30.0],
        ];
        let coms = [
            [10.0, -20.0, -50.0],
            [-120.0, 0.0, 5.0],
            [0.0, 30.0, -80.0],
            [-20.0, 10.0, 40.0],
        ];
        let kg = [4.0, 3.0, 2.5, 1.5];
        let potential = |q: &[f64]| {
            let mut t = Se3::identity();
            let mut u = 0.0;
            for i in 0..4 {
                let [a, al, d, th] = rows[i];
                let (a, al, d, th) = (a * 1e-3, al.to_radians(), d * 1e-3, th.to_radians() + q[i]);
                t = t * match convention {
                    Convention::Standard => dh_standard(d, th, a, al),
                    Convention::Modified => dh_modified(a, al, d, th),
                };
                let c = Vector3::new(coms[i][0], coms[i][1], coms[i][2]) * 1e-3;
                u -= kg[i] * mass.gravity_m_s2.dot(&t.transform_point(&c));
            }
            u
        };
        let q = [0.3, -0.7, 1.1, 0.4];
        let tau = crate::model::inertia::gravity_torques(&m, &mass, &q);
        for i in 0..4 {
            let (mut a, mut b) = (q, q);
            a[i] += 1e-6;
            b[i] -= 1e-6;
            let fd = (potential(&a) - potential(&b)) / 2e-6;
            assert!(
                (fd - tau[i]).abs() < 1e-6,
                "{convention:?} joint {i}: τ {} vs ∂U/∂q {fd}",
                tau[i]
            );
        }
    }
    let partial = text.replace(",1.5,-20,10,40", ",,-20,10,40");
    let e = err(&partial, "t.csv");
    assert!(e.contains("t.csv") && e.contains("mass_kg"), "{e}");
}
