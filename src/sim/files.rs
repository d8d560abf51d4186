//! Renders a simulated [`Session`] as the files a cell would export: a controller joint log
//! (`joints.csv`, degrees), a laser-tracker log (`tracker.csv`, mm, tracker clock, status
//! column), and the hidden truth apart (`truth.toml`, `truth_model.toml`,
//! `truth_poses.csv`, SI units). Formatting is fixed-precision, so the same session gives
//! the same bytes.

use super::session::{Sensor, Session};
use crate::lie::Se3;
use serde::Serialize;
use std::fmt::Write;

/// (file name, contents), sorted by name.
pub fn render(s: &Session) -> Result<Vec<(String, String)>, super::session::SimError> {
    let mut files = vec![
        ("joints.csv".to_string(), joints_csv(s)),
        ("tracker.csv".to_string(), tracker_csv(s)),
        ("truth.toml".to_string(), truth_toml(s)?),
        ("truth_model.toml".to_string(), s.actual.to_toml_string()?),
        ("truth_poses.csv".to_string(), truth_poses_csv(s)),
    ];
    files.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(files)
}

fn joints_csv(s: &Session) -> String {
    let n = s.joint_q.first().map(|q| q.len()).unwrap_or(0);
    let mut out = String::with_capacity(s.joint_q.len() * (20 + 12 * n));
    out.push_str("t_ns");
    for i in 1..=n {
        let _ = write!(out, ",q{i}_deg");
    }
    out.push('\n');
    for (t, q) in s.joint_t_ns.iter().zip(&s.joint_q) {
        let _ = write!(out, "{t}");
        for x in q {
            let _ = write!(out, ",{:.6}", x.to_degrees());
        }
        out.push('\n');
    }
    out
}

/// The header of the tracker log and the number of value fields.
fn tracker_header(s: &Session) -> (String, usize) {
    match s.config.tracker_format {
        Sensor::Tmac => ("time_s,X_mm,Y_mm,Z_mm,Q0,Q1,Q2,Q3,status\n".into(), 7),
        Sensor::Smr3 => (
            "time_s,P1_X_mm,P1_Y_mm,P1_Z_mm,P2_X_mm,P2_Y_mm,P2_Z_mm,P3_X_mm,P3_Y_mm,P3_Z_mm,status\n".into(),
            9,
        ),
        Sensor::Smr1 => ("time_s,X_mm,Y_mm,Z_mm,status\n".into(), 3),
        Sensor::Markers => {
            let mut h = String::from("time_s");
            for j in 1..=s.config.markers_mm.len() {
                let _ = write!(h, ",M{j}_X_mm,M{j}_Y_mm,M{j}_Z_mm");
            }
            h.push_str(",status\n");
            (h, 3 * s.config.markers_mm.len())
        }
    }
}

fn tracker_csv(s: &Session) -> String {
    let mut out = String::with_capacity(s.tracker.len() * 110);
    let (header, width) = tracker_header(s);
    out.push_str(&header);
    for smp in &s.tracker {
        let _ = write!(out, "{:.6}", smp.time_s);
        match (&smp.pose, &smp.points) {
            (Some(p), _) => {
                let q = p.quat_wxyz();
                let _ = write!(
                    out,
                    ",{:.4},{:.4},{:.4},{:.9},{:.9},{:.9},{:.9}",
                    p.trans.x * 1e3,
                    p.trans.y * 1e3,
                    p.trans.z * 1e3,
                    q[0],
                    q[1],
                    q[2],
                    q[3]
                );
            }
            (None, Some(pts)) => {
                for p in pts {
                    match p {
                        Some(p) => {
                            let _ = write!(out, ",{:.4},{:.4},{:.4}", p.x * 1e3, p.y * 1e3, p.z * 1e3);
                        }
                        None => out.push_str(",,,"),
                    }
                }
            }
            (None, None) => out.push_str(&",".repeat(width)),
        }
        let _ = writeln!(out, ",{}", smp.status);
    }
    out
}

fn pose_fields(out: &mut String, t: &Se3) {
    let q = t.quat_wxyz();
    let _ = write!(
        out,
        ",{:.9},{:.9},{:.9},{:.12},{:.12},{:.12},{:.12}",
        t.trans.x, t.trans.y, t.trans.z, q[0], q[1], q[2], q[3]
    );
}

fn truth_poses_csv(s: &Session) -> String {
    let n = s.dwells.first().map(|d| d.q_cmd.len()).unwrap_or(0);
    let mut out = String::from("pose_id,t_start_ns,t_end_ns");
    for i in 1..=n {
        let _ = write!(out, ",q_{i}");
    }
    for i in 1..=n {
        let _ = write!(out, ",q_link_{i}");
    }
    out.push_str(",x_m,y_m,z_m,qw,qx,qy,qz");
    out.push_str(",tracker_x_m,tracker_y_m,tracker_z_m,tracker_qw,tracker_qx,tracker_qy,tracker_qz\n");
    for d in &s.dwells {
        let _ = write!(out, "{},{},{}", d.pose_id, d.t_start_ns, d.t_end_ns);
        for x in d.q_cmd.iter().chain(&d.q_link) {
            let _ = write!(out, ",{x:.12}");
        }
        pose_fields(&mut out, &d.t_base_tool);
        pose_fields(&mut out, &d.t_tracker_tool);
        out.push('\n');
    }
    out
}

#[derive(Serialize)]
struct Truth {
    note: &'static str,
    seed: u64,
    n_dwells: usize,
    tracker_format: Sensor,
    /// T_tracker_base: maps robot-base coordinates to tracker coordinates.
    t_tracker_base_translation_m: [f64; 3],
    t_tracker_base_quaternion_wxyz: [f64; 4],
    /// Tracker clock τ = clock_offset_s + (1 + clock_drift)·t_controller.
    clock_offset_s: f64,
    clock_drift: f64,
    compliance_rad_per_nm: f64,
    encoder_noise_rad: f64,
    smr_nest_m: [[f64; 3]; 3],
    /// smr1: the reflector in the tool frame (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    smr1_offset_m: Option<[f64; 3]>,
    /// markers: the markers in the tool frame (m), and when each was hidden (tracker clock, s).
    #[serde(skip_serializing_if = "Option::is_none")]
    markers_m: Option<Vec<[f64; 3]>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    marker_occlusions_s: Option<Vec<Vec<[f64; 2]>>>,
    /// Beam breaks, tracker clock [start, end) in s.
    dropouts_s: Vec<[f64; 2]>,
    /// Tracker-clock times (s) of injected gross outliers.
    outliers_s: Vec<f64>,
    config: super::session::SessionConfig,
}

fn truth_toml(s: &Session) -> Result<String, super::session::SimError> {
    let t = Truth {
        note: "Hidden ground truth of a simulated session: tests and reports compare against it; the pipeline never reads it. The actual robot is truth_model.toml; per-dwell truth is truth_poses.csv.",
        seed: s.config.seed,
        n_dwells: s.dwells.len(),
        tracker_format: s.config.tracker_format,
        t_tracker_base_translation_m: [
            s.t_tracker_base.trans.x,
            s.t_tracker_base.trans.y,
            s.t_tracker_base.trans.z,
        ],
        t_tracker_base_quaternion_wxyz: s.t_tracker_base.quat_wxyz(),
        clock_offset_s: s.config.clock_offset_ms * 1e-3,
        clock_drift: s.config.clock_drift_ppm * 1e-6,
        compliance_rad_per_nm: s.config.compliance_rad_per_nm,
        encoder_noise_rad: s.config.encoder_noise_deg.to_radians(),
        smr_nest_m: s.config.smr_nest_mm.map(|p| p.map(|x| x * 1e-3)),
        smr1_offset_m: (s.config.tracker_format == Sensor::Smr1)
            .then(|| s.config.smr1_offset_mm.map(|x| x * 1e-3)),
        markers_m: (s.config.tracker_format == Sensor::Markers)
            .then(|| s.config.markers_mm.iter().map(|p| p.map(|x| x * 1e-3)).collect()),
        marker_occlusions_s: (s.config.tracker_format == Sensor::Markers).then(|| {
            s.occlusions
                .iter()
                .map(|v| v.iter().map(|d| [d.0, d.1]).collect())
                .collect()
        }),
        dropouts_s: s.dropouts.iter().map(|d| [d.0, d.1]).collect(),
        outliers_s: s.outliers.clone(),
        config: s.config.clone(),
    };
    let body = toml::to_string(&t).map_err(|source| super::session::SimError::Render {
        file: "truth.toml",
        source,
    })?;
    Ok(format!(
        "# poecal simulated session truth (written by `poecal simulate`; do not edit)\n{body}"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;
    use crate::sim::session::{SessionConfig, simulate};

    #[test]
    fn rendering_is_deterministic_and_parseable() {
        let m = Model::from_toml_str(include_str!("../../datasets/models/pa10.toml"), "pa10").unwrap();
        for format in [Sensor::Tmac, Sensor::Smr3, Sensor::Smr1, Sensor::Markers] {
            let cfg = SessionConfig {
                n_poses: 15,
                tracker_format: format,
                markers_mm: vec![[50.0, 0.0, 0.0], [0.0, 50.0, 0.0], [0.0, 0.0, 50.0]],
                marker_occlusions_per_min: 30.0,
                ..SessionConfig::default()
            };
            let a = render(&simulate(&m, &cfg).unwrap()).unwrap();
            let b = render(&simulate(&m, &cfg).unwrap()).unwrap();
            assert_eq!(a, b);
            let tracker = &a.iter().find(|f| f.0 == "tracker.csv").unwrap().1;
            let cols = tracker.lines().next().unwrap().split(',').count();
            assert!(tracker.lines().all(|l| l.split(',').count() == cols));
            let truth: toml::Table = a.iter().find(|f| f.0 == "truth.toml").unwrap().1.parse().unwrap();
            assert_eq!(truth["n_dwells"].as_integer(), Some(15));
            let back =
                Model::from_toml_str(&a.iter().find(|f| f.0 == "truth_model.toml").unwrap().1, "t").unwrap();
            assert_eq!(back.n_joints(), 7);
        }
    }
}
