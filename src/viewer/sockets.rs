//! The hooks of a socket run: the predicted ball centres of every socket as point clouds —
//! nominal (a few millimetres wide, one colour per socket) and calibrated (collapsed onto
//! the socket) — and the robot at every configuration (timeline `pose` = config_id).

use super::sdk as rerun;
use super::{MAGNIFY, Viewer, ViewerError, f32s, rr};
use crate::measurement::Estimate;
use crate::model::Model;
use crate::table::codec::columns as t;
use nalgebra::Vector3;

/// Pitch of the spread view's grid (m): fixture positions along x, sockets along −y.
const SPREAD_PITCH_M: f64 = 1.0;

/// One colour per socket (cycled).
const PALETTE: [(u8, u8, u8); 6] = [
    (230, 85, 60),
    (60, 160, 90),
    (70, 120, 230),
    (220, 170, 40),
    (160, 80, 200),
    (40, 180, 190),
];

/// The configurations of a socket run, remembered for the calibrated cloud.
#[derive(Default)]
pub(super) struct SocketRun {
    /// (config_id, "fixture/socket", mount, q).
    configs: Vec<(i64, String, String, Vec<f64>)>,
    calibrated: Option<Model>,
    compliance: Option<Vec<f64>>,
    mounts: Vec<(String, Vector3<f64>)>,
}

impl SocketRun {
    pub(super) fn is_socket_run(&self) -> bool {
        !self.configs.is_empty()
    }
}

/// `rgb` lightened towards white by `f` (0: as is, 1: white).
fn light((r, g, b): (u8, u8, u8), f: f64) -> rerun::Color {
    let l = |c: u8| (c as f64 + (255.0 - c as f64) * f) as u8;
    rerun::Color::from_rgb(l(r), l(g), l(b))
}

fn colour_of(keys: &mut Vec<String>, key: &str) -> rerun::Color {
    let k = match keys.iter().position(|x| x == key) {
        Some(k) => k,
        None => {
            keys.push(key.to_string());
            keys.len() - 1
        }
    };
    let (r, g, b) = PALETTE[k % PALETTE.len()];
    rerun::Color::from_rgb(r, g, b)
}

impl Viewer {
    /// A socket recording: remembered, its nominal ball centres drawn, the robot at every
    /// configuration.
    pub(super) fn socket_configs(&self, c: &t::SocketConfigs, model: &Model) -> Result<(), ViewerError> {
        let mut st = self.state.lock().map_err(rr)?;
        let sr = &mut st.sockets;
        sr.configs = (0..c.config_id.len())
            .map(|k| {
                (
                    c.config_id[k],
                    format!("{}/{}", c.fixture[k], c.socket[k]),
                    c.mount[k].clone(),
                    c.q.row(k),
                )
            })
            .collect();
        let est = Estimate::of(model);
        let pts: Vec<(i64, [f32; 3])> = sr
            .configs
            .iter()
            .map(|(id, _, _, q)| {
                let p = est.fk(q).end.trans;
                (*id, f32s([p.x, p.y, p.z]))
            })
            .collect();
        let keys: Vec<String> = sr.configs.iter().map(|x| x.1.clone()).collect();
        for (id, p) in &pts {
            st.measured_tool.insert(*id, *p);
        }
        for (id, _, _, q) in &st.sockets.configs.clone() {
            st.pose_q.insert(*id, q.clone());
        }
        let poses = st.pose_q.clone();
        drop(st);
        self.cloud("nominal", &keys, pts.iter().map(|x| x.1).collect(), 3.0, 0.55)?;
        self.robot_poses("cell/robot/nominal", model, &poses, super::hooks::NOMINAL)
    }

    /// The ball centres `pts` (one per configuration, socket `keys`) at `path`, and their
    /// spread about each socket's mean, magnified, at `spread/<which>` (socket k at its own
    /// place of a grid), lightened by `lighten`; radii in UI points.
    fn cloud(
        &self,
        which: &str,
        keys: &[String],
        pts: Vec<[f32; 3]>,
        radius_ui: f32,
        lighten: f64,
    ) -> Result<(), ViewerError> {
        let mut seen = Vec::new();
        let colours: Vec<rerun::Color> = keys
            .iter()
            .map(|k| {
                colour_of(&mut seen, k);
                let i = seen.iter().position(|x| x == k).unwrap_or(0);
                light(PALETTE[i % PALETTE.len()], lighten)
            })
            .collect();
        let n = pts.len();
        let radii = vec![rerun::Radius::new_ui_points(radius_ui); n];
        self.rec
            .log_static(
                format!("cell/sockets/{which}"),
                &rerun::Points3D::new(pts.clone())
                    .with_colors(colours.clone())
                    .with_radii(radii.clone()),
            )
            .map_err(rr)?;
        // The spread view: (p − mean_s) × MAGNIFY + the socket's place.
        let mut mean = vec![[0.0f64; 3]; seen.len()];
        let mut count = vec![0usize; seen.len()];
        let idx: Vec<usize> = keys
            .iter()
            .map(|k| seen.iter().position(|x| x == k).unwrap_or(0))
            .collect();
        for (p, &i) in pts.iter().zip(&idx) {
            for a in 0..3 {
                mean[i][a] += p[a] as f64;
            }
            count[i] += 1;
        }
        for (m, &c) in mean.iter_mut().zip(&count) {
            for x in m.iter_mut() {
                *x /= c.max(1) as f64;
            }
        }
        // A grid: fixture positions along x, their sockets along y.
        let mut fixtures: Vec<&str> = Vec::new();
        let places: Vec<(f64, f64)> = seen
            .iter()
            .map(|k| {
                let f = k.split('/').next().unwrap_or("");
                if !fixtures.contains(&f) {
                    fixtures.push(f);
                }
                let fi = fixtures.iter().position(|x| *x == f).unwrap_or(0);
                let si = seen
                    .iter()
                    .take_while(|x| *x != k)
                    .filter(|x| x.split('/').next() == Some(f))
                    .count();
                (SPREAD_PITCH_M * fi as f64, -SPREAD_PITCH_M * si as f64)
            })
            .collect();
        let spread: Vec<[f32; 3]> = pts
            .iter()
            .zip(&idx)
            .map(|(p, &i)| {
                let d = |a: usize| (p[a] as f64 - mean[i][a]) * MAGNIFY;
                {
                    let (x, y) = places[i];
                    f32s([d(0) + x, d(1) + y, d(2)])
                }
            })
            .collect();
        self.rec
            .log_static(
                format!("spread/{which}"),
                &rerun::Points3D::new(spread)
                    .with_colors(colours)
                    .with_radii(radii),
            )
            .map_err(rr)?;
        // Each place labelled with its socket, below the cloud.
        let labels: Vec<[f32; 3]> = places.iter().map(|(x, y)| f32s([*x, *y - 0.45, 0.0])).collect();
        self.rec
            .log_static(
                "spread/labels",
                &rerun::Points3D::new(labels)
                    .with_radii(vec![rerun::Radius::new_ui_points(1.0); seen.len()])
                    .with_labels(seen.iter().map(|s| s.as_str()).collect::<Vec<_>>()),
            )
            .map_err(rr)
    }

    /// The calibrated model of a socket run (its frames), for the calibrated cloud.
    pub(super) fn socket_model(&self, c: &t::CalibratedFrames, model: &Model) -> Result<(), ViewerError> {
        let mut cal = model.clone();
        if c.tx_m.len() != cal.frames.len() {
            return Ok(());
        }
        for k in 0..c.tx_m.len() {
            cal.frames[k] = crate::lie::Se3::from_quat_wxyz(
                [c.qw[k], c.qx[k], c.qy[k], c.qz[k]],
                Vector3::new(c.tx_m[k], c.ty_m[k], c.tz_m[k]),
            );
        }
        self.state.lock().map_err(rr)?.sockets.calibrated = Some(cal);
        Ok(())
    }

    pub(super) fn socket_mounts(&self, m: &t::SocketMounts) -> Result<(), ViewerError> {
        self.state.lock().map_err(rr)?.sockets.mounts = (0..m.mount.len())
            .map(|k| (m.mount[k].clone(), Vector3::new(m.dx_m[k], m.dy_m[k], m.dz_m[k])))
            .collect();
        Ok(())
    }

    pub(super) fn socket_compliance(&self, c: &t::JointCompliance) -> Result<(), ViewerError> {
        if !c.joint.is_empty() {
            self.state.lock().map_err(rr)?.sockets.compliance = Some(c.compliance.clone());
        }
        Ok(())
    }

    /// The end of a socket run: the calibrated ball centres (every configuration of a socket
    /// at one point when the calibration is right) and the verification as text.
    pub(super) fn socket_verification(&self, v: &t::SocketVerification) -> Result<(), ViewerError> {
        let st = self.state.lock().map_err(rr)?;
        let sr = &st.sockets;
        let Some(cal) = sr.calibrated.clone() else {
            return Ok(());
        };
        let mut cal = cal;
        if let Some(c) = &sr.compliance {
            cal.compliance = Some(c.clone());
        }
        let est = Estimate::of(&cal);
        let keys: Vec<String> = sr.configs.iter().map(|x| x.1.clone()).collect();
        let pts: Vec<[f32; 3]> = sr
            .configs
            .iter()
            .map(|(_, _, mount, q)| {
                let off = sr
                    .mounts
                    .iter()
                    .find(|m| &m.0 == mount)
                    .map(|m| m.1)
                    .unwrap_or_else(Vector3::zeros);
                let p = est.fk(q).end.transform_point(&off);
                f32s([p.x, p.y, p.z])
            })
            .collect();
        drop(st);
        self.cloud("calibrated", &keys, pts, 2.0, 0.0)?;
        let mut text = String::from("socket verification (consistency RMS / distortion, mm):\n");
        for k in 0..v.model.len() {
            if v.item[k] == "all" || v.metric[k] == "distortion" {
                text.push_str(&format!(
                    "{:<11} {:<10} {:<8} {:<14} {:>8.4}\n",
                    v.set[k],
                    v.model[k],
                    v.fixture[k],
                    if v.metric[k] == "distortion" {
                        format!("dist {}", v.item[k])
                    } else {
                        "consistency".into()
                    },
                    v.value_m[k] * 1e3
                ));
            }
        }
        self.note("log/sockets", &text)
    }
}
