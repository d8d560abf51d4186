//! Simulated ball-in-socket sessions (issue 38): fixture positions on a table, each with
//! sockets a known distance apart; at every configuration the true robot (geometry and,
//! if compliant, its deflection under gravity) puts the ball in the socket, within the
//! play of the ball in it. Configurations are drawn as a person hand-guiding the arm would:
//! the stick holding the ball within a cone about the downward vertical, any roll about it,
//! the elbow wherever a random start of the inverse kinematics settles (null-space
//! variety). All seeded by the caller's RNG.

use super::std_normal;
use crate::lie::{Se3, Twist, so3_exp};
use crate::measurement::sockets::{Config, Distance, Socket, SocketSet};
use crate::model::Model;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// One fixture position: where its first socket is, the direction to the next sockets
/// (horizontal), the sockets' spacing, and how many configurations each socket gets.
#[derive(Clone, Debug, PartialEq)]
pub struct FixtureSpec {
    pub name: String,
    pub first_socket_m: Vector3<f64>,
    pub yaw_rad: f64,
    pub spacing_m: f64,
    pub configs_per_socket: Vec<usize>,
}

/// How the configurations are drawn and measured.
#[derive(Clone, Debug, PartialEq)]
pub struct SocketSimConfig {
    pub fixtures: Vec<FixtureSpec>,
    /// Half-angle of the cone of stick directions about the downward vertical (rad).
    pub cone_rad: f64,
    /// 1σ of the ball centre's play in its socket, per coordinate (m).
    pub play_m: f64,
    /// 1σ of the encoder reading (rad).
    pub encoder_rad: f64,
    /// Mount of every socket (fixture index, socket index) → mount index; empty: all 0.
    pub mount_of: Vec<((usize, usize), usize)>,
    /// The ball's offset in the tool frame of every mount (first: zero).
    pub mount_offsets_m: Vec<Vector3<f64>>,
}

/// The configuration reaching the tool pose `target` on `model` (rigid), from `q0`, by
/// damped least squares on the spatial twist log(T* T⁻¹); None when it does not converge
/// within the joint limits.
pub fn inverse_kinematics(model: &Model, target: &Se3, q0: &[f64]) -> Option<Vec<f64>> {
    let n = model.n_joints();
    let mut q = q0.to_vec();
    for _ in 0..200 {
        let fk = model.fk_unchecked(&q);
        let e: Twist = (*target * fk.end.inverse()).log();
        if e.norm() < 1e-12 {
            let inside = model
                .joints
                .iter()
                .zip(&q)
                .all(|(j, x)| *x >= j.lower && *x <= j.upper);
            return inside.then_some(q);
        }
        let mut j = DMatrix::zeros(6, n);
        for i in 0..n {
            let col = fk.frames[i].adjoint() * model.joints[i].kind.twist();
            for r in 0..6 {
                j[(r, i)] = col[r];
            }
        }
        let jjt = &j * j.transpose() + DMatrix::identity(6, 6) * 1e-6;
        let y = jjt.lu().solve(&DVector::from_column_slice(e.as_slice()))?;
        let dq = j.transpose() * y;
        let scale = (0.3 / dq.norm()).min(1.0);
        for i in 0..n {
            q[i] += scale * dq[i];
        }
    }
    None
}

/// The encoder reading q of a compliant `truth` whose link side must be at `q_eff`:
/// q − c ⊙ τ_g(q) = q_eff, by fixed-point iteration (q itself for a rigid model).
pub fn encoder_side(truth: &Model, q_eff: &[f64]) -> Vec<f64> {
    let Some(c) = &truth.compliance else {
        return q_eff.to_vec();
    };
    let mut q = q_eff.to_vec();
    for _ in 0..50 {
        let Some(tau) = truth.gravity_torques(&q) else {
            return q;
        };
        q = q_eff
            .iter()
            .zip(c)
            .zip(&tau)
            .map(|((e, c), t)| e + c * t)
            .collect();
    }
    q
}

/// A rotation whose z axis is within `cone` of the downward vertical, any roll about it.
fn stick_rotation(rng: &mut ChaCha8Rng, cone: f64) -> Matrix3<f64> {
    // Uniform on the spherical cap: cos θ uniform in [cos cone, 1].
    let ct = rng.random_range(cone.cos()..=1.0);
    let tilt = ct.acos();
    let az = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    let roll = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    let down = so3_exp(&Vector3::new(std::f64::consts::PI, 0.0, 0.0)); // z → −z
    let tilt_r = so3_exp(&(Vector3::new(az.cos(), az.sin(), 0.0) * tilt));
    tilt_r * down * so3_exp(&Vector3::new(0.0, 0.0, roll))
}

/// The socket centres of a fixture (base frame): the first, then `spacing` apart along yaw.
pub fn socket_centres(f: &FixtureSpec) -> Vec<Vector3<f64>> {
    let dir = Vector3::new(f.yaw_rad.cos(), f.yaw_rad.sin(), 0.0);
    (0..f.configs_per_socket.len())
        .map(|k| f.first_socket_m + dir * (f.spacing_m * k as f64))
        .collect()
}

/// Simulates a socket session of `truth` (see the module docs). Returns the recording
/// (configuration ids 0, 1, … in recording order, each socket's distance to the next of its
/// fixture known to `distance_sigma_m`) and the true socket centres. Errors when a socket
/// cannot be reached in 2000 tries.
pub fn simulate(
    truth: &Model,
    cfg: &SocketSimConfig,
    distance_sigma_m: f64,
    rng: &mut ChaCha8Rng,
) -> Result<(SocketSet, Vec<Vector3<f64>>), String> {
    let mut data = SocketSet {
        fixtures: cfg.fixtures.iter().map(|f| f.name.clone()).collect(),
        mounts: (0..cfg.mount_offsets_m.len().max(1))
            .map(|m| m.to_string())
            .collect(),
        ..SocketSet::default()
    };
    let mut centres = Vec::new();
    let rigid = Model {
        compliance: None,
        ..truth.clone()
    };
    for (fi, f) in cfg.fixtures.iter().enumerate() {
        for (si, (c, &count)) in socket_centres(f).iter().zip(&f.configs_per_socket).enumerate() {
            let s = data.sockets.len();
            data.sockets.push(Socket {
                fixture: fi,
                name: format!("hole_{si}"),
            });
            if si > 0 {
                data.distances.push(Distance {
                    a: s - 1,
                    b: s,
                    d_m: f.spacing_m,
                    sigma_m: distance_sigma_m,
                });
            }
            centres.push(*c);
            let mount = cfg
                .mount_of
                .iter()
                .find(|(k, _)| *k == (fi, si))
                .map(|(_, m)| *m)
                .unwrap_or(0);
            let offset = cfg
                .mount_offsets_m
                .get(mount)
                .copied()
                .unwrap_or_else(Vector3::zeros);
            let mut made = 0;
            let mut tries = 0;
            while made < count {
                tries += 1;
                if tries > 2000 {
                    return Err(format!(
                        "socket {}/hole_{si} at {c:?} m: cannot be reached",
                        f.name
                    ));
                }
                let rot = stick_rotation(rng, cfg.cone_rad);
                let play = Vector3::new(std_normal(rng), std_normal(rng), std_normal(rng)) * cfg.play_m;
                let target = Se3::new(rot, c + play - rot * offset);
                let q0: Vec<f64> = truth
                    .joints
                    .iter()
                    .map(|j| {
                        let (lo, hi) = (j.lower.max(-3.0), j.upper.min(3.0));
                        rng.random_range(lo + 0.1 * (hi - lo)..=hi - 0.1 * (hi - lo))
                    })
                    .collect();
                let Some(q_eff) = inverse_kinematics(&rigid, &target, &q0) else {
                    continue;
                };
                let mut q = encoder_side(truth, &q_eff);
                for x in &mut q {
                    *x += cfg.encoder_rad * std_normal(rng);
                }
                if !truth
                    .joints
                    .iter()
                    .zip(&q)
                    .all(|(j, x)| *x >= j.lower && *x <= j.upper)
                {
                    continue;
                }
                data.configs.push(Config {
                    config_id: data.configs.len() as i64,
                    socket: s,
                    mount,
                    q,
                    tau: None,
                });
                made += 1;
            }
        }
    }
    Ok((data, centres))
}

/// A socket session to simulate (`poecal simulate-sockets --config simulate.toml`): the
/// arm's URDF with its inertias (the truth's gravity torques), its hidden errors and
/// compliances, the fixtures and how a person records them. Units in the key names.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SocketSimFile {
    pub seed: u64,
    /// The arm (relative to the config): a URDF whose `<inertial>`s load the joints.
    pub urdf: String,
    pub base: String,
    pub tip: String,
    /// 1σ of every frame component's hidden error (m, rad).
    pub frame_trans_std_m: f64,
    pub frame_rot_std_rad: f64,
    /// The true compliance of every joint (rad/(N·m)); empty: rigid.
    #[serde(default)]
    pub joint_compliance_rad_per_nm: Vec<f64>,
    pub play_mm: f64,
    #[serde(default)]
    pub encoder_noise_deg: f64,
    pub cone_deg: f64,
    /// Spacing of neighbouring sockets (mm) and the 1σ the session file gives it.
    pub distance_mm: f64,
    pub distance_sigma_mm: f64,
    pub fixture: Vec<FixtureFile>,
    /// Mount of a fixture or fixture/socket ("1" otherwise), and each later mount's ball
    /// offset in the tool frame (mm).
    #[serde(default)]
    pub mounts: std::collections::BTreeMap<String, String>,
    #[serde(default)]
    pub mount_offset_mm: std::collections::BTreeMap<String, [f64; 3]>,
}

/// One fixture position of a [`SocketSimFile`].
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixtureFile {
    pub name: String,
    pub first_socket_mm: [f64; 3],
    pub yaw_deg: f64,
    pub configs: Vec<usize>,
}

/// The true robot, recording and socket centres of a simulated socket session.
pub struct SocketSession {
    pub truth: Model,
    pub data: SocketSet,
    pub centres: Vec<Vector3<f64>>,
    pub mount_offsets_m: Vec<Vector3<f64>>,
}

impl SocketSimFile {
    /// Simulates the session from `arm` (the URDF imported, with its inertias).
    pub fn simulate(&self, arm: &Model) -> Result<SocketSession, String> {
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(self.seed);
        let mut truth = super::perturb_model(
            arm,
            &mut rng,
            &super::ErrorProfile {
                trans_std_m: self.frame_trans_std_m,
                rot_std_rad: self.frame_rot_std_rad,
            },
        );
        truth.name = format!("{}-truth", arm.name);
        if !self.joint_compliance_rad_per_nm.is_empty() {
            if self.joint_compliance_rad_per_nm.len() != arm.n_joints() {
                return Err(format!(
                    "joint_compliance_rad_per_nm has {} values, the arm {} joints",
                    self.joint_compliance_rad_per_nm.len(),
                    arm.n_joints()
                ));
            }
            if arm.mass.is_none() {
                return Err(format!(
                    "{}: no <inertial>s, so no gravity torques to deflect the joints",
                    self.urdf
                ));
            }
            truth.compliance = Some(self.joint_compliance_rad_per_nm.clone());
        }
        let mut mount_names = vec!["1".to_string()];
        for m in self.mounts.values() {
            if !mount_names.contains(m) {
                mount_names.push(m.clone());
            }
        }
        let mount_offsets_m: Vec<Vector3<f64>> = mount_names
            .iter()
            .map(|m| {
                self.mount_offset_mm
                    .get(m)
                    .map(|v| Vector3::from(*v) * 1e-3)
                    .unwrap_or_else(Vector3::zeros)
            })
            .collect();
        let mut mount_of = Vec::new();
        for (fi, f) in self.fixture.iter().enumerate() {
            for si in 0..f.configs.len() {
                let key = format!("{}/hole_{si}", f.name);
                if let Some(m) = self.mounts.get(&key).or_else(|| self.mounts.get(&f.name)) {
                    let idx = mount_names.iter().position(|x| x == m).unwrap_or(0);
                    mount_of.push(((fi, si), idx));
                }
            }
        }
        let cfg = SocketSimConfig {
            fixtures: self
                .fixture
                .iter()
                .map(|f| FixtureSpec {
                    name: f.name.clone(),
                    first_socket_m: Vector3::from(f.first_socket_mm) * 1e-3,
                    yaw_rad: f.yaw_deg.to_radians(),
                    spacing_m: self.distance_mm * 1e-3,
                    configs_per_socket: f.configs.clone(),
                })
                .collect(),
            cone_rad: self.cone_deg.to_radians(),
            play_m: self.play_mm * 1e-3,
            encoder_rad: self.encoder_noise_deg.to_radians(),
            mount_of,
            mount_offsets_m: mount_offsets_m.clone(),
        };
        let (mut data, centres) = simulate(&truth, &cfg, self.distance_sigma_mm * 1e-3, &mut rng)?;
        data.mounts = mount_names;
        Ok(SocketSession {
            truth,
            data,
            centres,
            mount_offsets_m,
        })
    }
}

/// The recording in the MUKCa layout: `{fixture}/{socket}.csv`, header-less, one row per
/// configuration, the joints in chain order in radians (9 decimals: nrad), in recording
/// order. Returns (relative path, text) pairs.
pub fn render_folders(data: &SocketSet) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    for (s, sock) in data.sockets.iter().enumerate() {
        let mut body = String::new();
        for c in data.configs.iter().filter(|c| c.socket == s) {
            let row: Vec<String> = c.q.iter().map(|x| format!("{x:.9}")).collect();
            body.push_str(&row.join(","));
            body.push('\n');
        }
        out.push((format!("{}/{}.csv", data.fixtures[sock.fixture], sock.name), body));
    }
    out
}

/// The hidden truth as TOML: socket centres (base frame, mm), the mounts' ball offsets (mm)
/// and the joints' compliances; the true geometry is `truth_model.toml` beside it.
pub fn render_truth(s: &SocketSession) -> String {
    let mut t = String::from(
        "# The hidden truth of this simulated socket session (poecal simulate-sockets).\n# The true geometry, with its compliances, is truth_model.toml.\n",
    );
    for (k, sock) in s.data.sockets.iter().enumerate() {
        let c = s.centres[k] * 1e3;
        t.push_str(&format!(
            "\n[[socket]]\nfixture = \"{}\"\nsocket = \"{}\"\ncentre_mm = [{:.4}, {:.4}, {:.4}]\nconfigurations = {}\n",
            s.data.fixtures[sock.fixture],
            sock.name,
            c.x,
            c.y,
            c.z,
            s.data.configs.iter().filter(|x| x.socket == k).count()
        ));
    }
    for (name, off) in s.data.mounts.iter().zip(&s.mount_offsets_m) {
        let o = off * 1e3;
        t.push_str(&format!(
            "\n[[mount]]\nname = \"{name}\"\nball_offset_mm = [{:.4}, {:.4}, {:.4}]\n",
            o.x, o.y, o.z
        ));
    }
    if let Some(c) = &s.truth.compliance {
        let v: Vec<String> = c.iter().map(|x| format!("{x:e}")).collect();
        t.push_str(&format!("\njoint_compliance_rad_per_nm = [{}]\n", v.join(", ")));
    }
    t
}
