//! The cell file (`cell.toml`): where the measuring device stands in the robot's base frame
//! and what it can measure, the floor and keep-out boxes, the target on the tool, and the
//! motion limits a plan is timed with.
//!
//! ```toml
//! [tracker]
//! position_m = [2.6, 0.4, 0.2]     # tracker origin, robot base frame
//! rpy_deg = [0, 0, 180]            # its orientation, R = Rz Ry Rx; z is up for elevation
//! distance_m = [1.0, 6.0]          # measurable range
//! elevation_deg = [-40, 60]        # angles above / below the tracker's horizontal plane
//! noise_pos_m = 15e-6              # 1σ per axis, for predicted uncertainties
//! noise_rot_deg = 0.01
//!
//! [target]
//! kind = "tmac"                    # tmac | smr | marker (or smr1, smr3, markers)
//! axis = [0, 0, 1]                 # the target's facing axis in the tool frame
//! cone_deg = 30                    # it must face the tracker within this half-angle
//!
//! [robot]
//! floor_z_m = -0.30                # floor plane (base frame z)
//! default_capsule_radius_m = 0.06  # link capsules without `capsule_radius_m` in the model
//! joint_speed_deg_s = 40           # one value, or one per joint
//! dwell_s = 2.0                    # standstill per planned pose
//! home_deg = [0, 30, 0, 60, 0, 30, 0]  # optional: the home pose plans start from and the
//!                                  # joint_box pool is drawn around (default: zero)
//!
//! [[keep_out]]
//! name = "fixture table"
//! min_m = [0.4, -0.6, -0.3]
//! max_m = [1.0, 0.6, 0.1]
//! ```

use crate::lie::Se3;
use crate::model::Model;
use nalgebra::{Rotation3, Vector3};
use serde::Deserialize;
use std::path::Path;

/// Errors of a cell file.
#[derive(Debug, thiserror::Error)]
pub enum CellError {
    #[error("{path}: {message}")]
    Read { path: String, message: String },
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
}

/// The measuring device.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackerCell {
    pub position_m: [f64; 3],
    #[serde(default)]
    pub rpy_deg: [f64; 3],
    pub distance_m: [f64; 2],
    pub elevation_deg: [f64; 2],
    #[serde(default = "default_noise_pos")]
    pub noise_pos_m: f64,
    #[serde(default = "default_noise_rot")]
    pub noise_rot_deg: f64,
}

fn default_noise_pos() -> f64 {
    15e-6
}

fn default_noise_rot() -> f64 {
    0.01
}

/// What is measured on the tool: the one sensor enum (`tmac`, `smr` = `smr1`, `marker` =
/// `markers`, or `smr3`).
pub use crate::measurement::Sensor;

/// The target on the tool.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetCell {
    pub kind: Sensor,
    #[serde(default = "default_axis")]
    pub axis: [f64; 3],
    #[serde(default = "default_cone")]
    pub cone_deg: f64,
}

fn default_axis() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

fn default_cone() -> f64 {
    30.0
}

/// One value for every joint, or one per joint.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum PerJoint {
    All(f64),
    Each(Vec<f64>),
}

impl PerJoint {
    pub fn get(&self, i: usize) -> f64 {
        match self {
            PerJoint::All(x) => *x,
            PerJoint::Each(v) => v.get(i).copied().unwrap_or(f64::NAN),
        }
    }
}

/// The robot's surroundings and motion.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotCell {
    pub floor_z_m: f64,
    #[serde(default = "default_radius")]
    pub default_capsule_radius_m: f64,
    /// Optional joint boxes (deg or m), within the model's limits.
    #[serde(default)]
    pub joint_box: Option<Vec<[f64; 2]>>,
    #[serde(default = "default_speed")]
    pub joint_speed_deg_s: PerJoint,
    #[serde(default = "default_dwell")]
    pub dwell_s: f64,
    /// The home pose (deg or m, one per joint): where a plan starts and what a `joint_box`
    /// pool is drawn around. None: the zero pose.
    #[serde(default)]
    pub home_deg: Option<Vec<f64>>,
}

fn default_radius() -> f64 {
    0.06
}

fn default_speed() -> PerJoint {
    PerJoint::All(40.0)
}

fn default_dwell() -> f64 {
    2.0
}

/// A box the robot and the beam must stay out of (base frame).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeepOut {
    #[serde(default)]
    pub name: String,
    pub min_m: [f64; 3],
    pub max_m: [f64; 3],
}

/// A cell file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cell {
    pub tracker: TrackerCell,
    pub target: TargetCell,
    pub robot: RobotCell,
    #[serde(default)]
    pub keep_out: Vec<KeepOut>,
}

impl Cell {
    /// Reads and checks a cell file against the model it is for.
    pub fn load(path: &Path, model: &Model) -> Result<Cell, CellError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| CellError::Read {
            path: p.clone(),
            message: e.to_string(),
        })?;
        let cell: Cell = toml::from_str(&text).map_err(|e| CellError::Read {
            path: p.clone(),
            message: format!("invalid cell file: {e}"),
        })?;
        cell.check(model)
            .map_err(|message| CellError::Invalid { path: p, message })?;
        Ok(cell)
    }

    /// T_base_tracker.
    pub fn t_base_tracker(&self) -> Se3 {
        let [r, p, y] = self.tracker.rpy_deg.map(f64::to_radians);
        let rot = Rotation3::from_euler_angles(r, p, y).into_inner();
        Se3::new(rot, Vector3::from(self.tracker.position_m))
    }

    /// The target axis in the tool frame (unit).
    pub fn target_axis(&self) -> Vector3<f64> {
        Vector3::from(self.target.axis).normalize()
    }

    fn check(&self, model: &Model) -> Result<(), String> {
        let t = &self.tracker;
        if !(t.distance_m[0] >= 0.0 && t.distance_m[1] > t.distance_m[0]) {
            return Err(format!(
                "[tracker] distance_m = {:?}: expected [min, max] with 0 <= min < max",
                t.distance_m
            ));
        }
        if !(t.elevation_deg[0] < t.elevation_deg[1] && t.elevation_deg.iter().all(|e| e.abs() <= 90.0)) {
            return Err(format!(
                "[tracker] elevation_deg = {:?}: expected [min, max] within ±90°",
                t.elevation_deg
            ));
        }
        if !(t.noise_pos_m > 0.0 && t.noise_rot_deg > 0.0) {
            return Err("[tracker] noise_pos_m and noise_rot_deg must be positive".into());
        }
        if !(self.target.cone_deg > 0.0 && self.target.cone_deg <= 180.0) {
            return Err(format!(
                "[target] cone_deg = {}: expected (0, 180]",
                self.target.cone_deg
            ));
        }
        if Vector3::from(self.target.axis).norm() < 1e-9 {
            return Err("[target] axis must not be zero".into());
        }
        let r = &self.robot;
        if !(r.default_capsule_radius_m >= 0.0 && r.dwell_s >= 0.0) {
            return Err("[robot] default_capsule_radius_m and dwell_s must be zero or positive".into());
        }
        for i in 0..model.n_joints() {
            let v = r.joint_speed_deg_s.get(i);
            if !crate::num::positive_finite(v) {
                return Err(format!(
                    "[robot] joint_speed_deg_s: joint {} needs a positive speed (give one value or {} values)",
                    i + 1,
                    model.n_joints()
                ));
            }
        }
        if let Some(b) = &r.joint_box
            && b.len() != model.n_joints()
        {
            return Err(format!(
                "[robot] joint_box has {} entries, the model {} has {} joints",
                b.len(),
                model.name,
                model.n_joints()
            ));
        }
        if let Some(h) = &r.home_deg
            && (h.len() != model.n_joints() || !h.iter().all(|v| v.is_finite()))
        {
            return Err(format!(
                "[robot] home_deg = {h:?}: expected {} finite values, one per joint of {}",
                model.n_joints(),
                model.name
            ));
        }
        for k in &self.keep_out {
            if (0..3).any(|i| k.min_m[i] >= k.max_m[i]) {
                return Err(format!(
                    "[[keep_out]] '{}': min_m must be below max_m on every axis",
                    k.name
                ));
            }
        }
        // A tracker inside the robot: within a link capsule at the zero pose, or in a box.
        let p = Vector3::from(t.position_m);
        let capsules = super::capsule::capsules(
            model,
            self.robot.default_capsule_radius_m,
            &vec![0.0; model.n_joints()],
        );
        if let Some(c) = capsules
            .iter()
            .find(|c| super::capsule::point_segment_distance(&p, &c.a, &c.b) < c.r)
        {
            return Err(format!(
                "[tracker] position_m {:?} is inside the robot (link capsule of frame {} at the zero pose): place the tracker outside the robot",
                t.position_m,
                c.frame + 1
            ));
        }
        if let Some(k) = self
            .keep_out
            .iter()
            .find(|k| (0..3).all(|i| p[i] >= k.min_m[i] && p[i] <= k.max_m[i]))
        {
            return Err(format!(
                "[tracker] position_m is inside keep-out box '{}'",
                k.name
            ));
        }
        if p.z < r.floor_z_m {
            return Err(format!(
                "[tracker] position_m is below the floor (z = {} m)",
                r.floor_z_m
            ));
        }
        Ok(())
    }
}
