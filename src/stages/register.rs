//! Stage `register`: the tracker-to-robot-base transform T_base_tracker, per measurement
//! kind, in closed form ([`crate::measurement::register`]):
//! - `pose_twist` (the paper pipeline): Kabsch/Umeyama of the measured tool positions onto
//!   nominal FK; with `tool_offset = true` (an SMR nest, whose frame is not the model's
//!   tool frame) a constant tool-side transform T_tool_meas too, alternating.
//! - `pose`: positions (with the measured frame's origin offset) plus orientations: the
//!   tool-side rotation as a proper (Karcher) rotation average and T_base_tracker from
//!   positions and orientations together, so the tracker frame is fully known before
//!   calibration. The tool-side transform is reported; it is removed from the poses only
//!   with `tool_offset = true` (calibration otherwise absorbs it into the tool frame).
//! - `point`, `markers`: linear least squares for any rotation and distance, then Umeyama
//!   on positions alternated with the offsets; the first estimates of the marker offsets
//!   go to `marker_offsets`.
//!
//! The residual left is what calibration removes. Reads the poses stage's `poses` or
//! `points` table on one port (`tracked`, family [`TRACKED`](super::TRACKED)); writes
//! `registration` (one row) and the measurements in the base frame on one port (`measured`,
//! family [`MEASUREMENTS`](super::MEASUREMENTS)): `measured_poses` (6D) or `measured_points`.

use super::measured::decode_for;
use super::params::{Check, ParamError};
use super::{Arity, Input, MEASUREMENTS, Outputs, Port, Renamed, StageCtx, StageError, StageKind, TRACKED};
use crate::lie::Se3;
use crate::measurement::kinds::{self, Registration as Fit};
use crate::measurement::register::{Registered, register_points, register_pose, register_pose_twist};
use crate::measurement::{Data, MeasurementKind};
use crate::table::codec::{self, PointFrame, Registration};

crate::stage_params! {
    /// Parameters of stage `register`.
    pub struct RegisterParams {
        measurement: MeasurementKind = kinds::POSE => "pose (positions + rotation average), pose_twist (the paper pipeline's Umeyama on positions), point or markers (points; needs the poses stage's points table)",
        tool_offset: bool = false => "6D: also remove the tool-side transform from the poses (SMR nests)",
        iterations: usize = 5 => "alternations of the tool-side estimate",
    }
}

impl Check for RegisterParams {
    fn check(&self) -> Result<(), ParamError> {
        if self.iterations == 0
            && (self.tool_offset || self.measurement.registration() != Fit::PositionsUmeyama)
        {
            return Err(ParamError::new("iterations", "must be at least 1"));
        }
        Ok(())
    }
}

/// The registration row of a result.
fn row(n: usize, r: &Registered) -> Registration {
    Registration {
        n_poses: n,
        t_base_tracker: r.t_base_meas,
        rms_residual_m: r.rms_m,
        max_residual_m: r.max_m,
        tool_offset: r.tool,
    }
}

fn too_few(input: &Input, n: usize) -> StageError {
    StageError::Data {
        table: input.name.clone(),
        message: format!("register needs at least 3 poses, found {n}"),
    }
}

/// 6D poses: the `poses` table (tracker frame) into `measured_poses` (base frame).
fn register_6d(ctx: &StageCtx, p: &RegisterParams) -> Result<Outputs, StageError> {
    let input = ctx.input("tracked")?;
    if super::measured::holds(input)? == super::measured::Holds::Points {
        return Err(StageError::Data {
            table: input.name.clone(),
            message: format!(
                "this is a point table (schema {}), and measurement = {} registers 6D poses: bind the poses stage's poses table, or use measurement = point or markers",
                input.schema, p.measurement
            ),
        });
    }
    let poses = codec::decode_dwell_poses(&input.df, ctx.model.n_joints(), input.path())?;
    if poses.len() < 3 {
        return Err(too_few(input, poses.len()));
    }
    let mut meas = Vec::with_capacity(poses.len());
    for (row, d) in poses.iter().enumerate() {
        let q = d.quat_wxyz.ok_or_else(|| StageError::Data {
            table: input.name.clone(),
            message: format!(
                "row {}, column 'qw': pose {} has no orientation; measurement = {} needs 6D poses (a T-Mac or an SMR nest): use measurement = point or markers for a point tracker",
                row + 1,
                d.pose_id,
                p.measurement
            ),
        })?;
        meas.push(Se3::from_quat_wxyz(q, d.pos_m));
    }
    let ids: Vec<i64> = poses.iter().map(|d| d.pose_id).collect();
    let taus: Option<Vec<Vec<f64>>> = poses.iter().map(|d| d.tau.clone()).collect();
    let qs: Vec<Vec<f64>> = poses.into_iter().map(|d| d.q).collect();
    let reg = match p.measurement.registration() {
        Fit::PositionsUmeyama => register_pose_twist(ctx.model, &qs, &meas, p.tool_offset, p.iterations),
        _ => register_pose(ctx.model, &qs, &meas, 1.0, p.iterations).ok_or_else(|| StageError::Data {
            table: input.name.clone(),
            message: format!(
                "the {} poses do not determine the tracker frame (too few, or all at one orientation)",
                ids.len()
            ),
        })?,
    };
    let off_inv = if p.tool_offset {
        reg.tool.inverse()
    } else {
        Se3::identity()
    };
    let base: Vec<Se3> = meas.iter().map(|m| reg.t_base_meas * *m * off_inv).collect();
    Ok(Outputs::new()
        .table("registration", row(ids.len(), &reg).encode()?)
        .table_as(
            "measured",
            "measured_poses",
            codec::encode_poses_with_torques(&ids, &qs, &base, taus.as_deref())?,
        )
        .note(note(ids.len(), &reg)))
}

fn note(n: usize, reg: &Registered) -> String {
    format!(
        "register: {n} poses, residual RMS {:.3} mm, max {:.3} mm",
        reg.rms_m * 1e3,
        reg.max_m * 1e3
    )
}

/// Points: the `points` table (tracker frame) into `measured_points` (base frame) and the
/// first estimates of the offsets.
fn register_pts(ctx: &StageCtx, p: &RegisterParams) -> Result<Outputs, StageError> {
    let input = ctx.input("tracked").map_err(|_| StageError::Input {
        role: "tracked".into(),
        message: format!(
            "measurement = {} registers points: bind the poses stage's points table (from a point tracker: smr1, smr3 or markers)",
            p.measurement
        ),
    })?;
    let (data, frame) = decode_for(p.measurement, input, ctx.model.n_joints())?;
    let Data::Points(set) = data else {
        return Err(StageError::Data {
            table: input.name.clone(),
            message: "expected points".into(),
        });
    };
    if set.poses.len() < 3 {
        return Err(too_few(input, set.poses.len()));
    }
    let reg = register_points(ctx.model, &set, p.iterations).ok_or_else(|| StageError::Data {
        table: input.name.clone(),
        message: format!(
            "the {} poses do not determine the tracker frame (too few, or all at one orientation)",
            set.poses.len()
        ),
    })?;
    let _ = frame; // a base-frame table registers to (nearly) the identity
    let base = set.transformed(&reg.t_base_meas);
    let mut r = row(set.poses.len(), &reg);
    if p.measurement.estimates_offsets() {
        r.tool_offset = Se3::identity();
    }
    Ok(Outputs::new()
        .table("registration", r.encode()?)
        .table_as(
            "measured",
            "measured_points",
            codec::encode_measured_points(&base, PointFrame::Base)?,
        )
        .table(
            "marker_offsets",
            codec::encode_marker_offsets(&set.markers, &reg.offsets, &set.sightings())?,
        )
        .note(note(set.poses.len(), &reg)))
}

/// Stage kind `register`.
pub struct Register;

impl StageKind for Register {
    type Params = RegisterParams;
    const NAME: &'static str = "register";
    const SUMMARY: &'static str =
        "tracker-to-base transform in closed form per measurement kind; measurements into the base frame";
    const INPUTS: &'static [Port] = &[Port::of("tracked", Arity::One, &TRACKED)];
    const OUTPUTS: &'static [Port] = &[
        Port::one("registration", "registration"),
        Port::of("measured", Arity::One, &MEASUREMENTS),
        Port::optional("marker_offsets", "marker_offsets"),
    ];
    const RENAMED_INPUTS: &'static [Renamed] = &[("poses", "tracked"), ("points", "tracked")];
    const RENAMED_OUTPUTS: &'static [Renamed] =
        &[("measured_poses", "measured"), ("measured_points", "measured")];

    fn run(ctx: &StageCtx, p: &RegisterParams) -> Result<Outputs, StageError> {
        if p.measurement.is_6d() {
            register_6d(ctx, p)
        } else {
            register_pts(ctx, p)
        }
    }
}
