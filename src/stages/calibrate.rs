//! Stage `calibrate`: iterative least squares (eqs. 7–8) on the selected poses of a pool
//! (all of them without a selection), through a measurement kind ([`crate::measurement`]):
//! the measurement frame is registered in closed form first (unless `register = false`),
//! then Gauss–Newton with Levenberg–Marquardt steps where a step does not reduce the cost.

use super::measured::{self, decode_for, measurement_input, registration_note};
use super::params::{Check, ParamError};
use super::{Outputs, Port, StageCtx, StageError, StageKind};
use crate::measurement::markers::tie_tool_to_markers;
use crate::measurement::{self, CalibOptions, Calibration, Data, Estimate, Measure, MeasurementKind};
use crate::table::codec;

crate::stage_params! {
    /// Parameters of stage `calibrate`.
    pub struct CalibrateParams, cli = CalibrateFlags {
        measurement: MeasurementKind = MeasurementKind::Pose => "pose (6D, position and orientation error), pose_twist (6D, the paper's eq. 5), point (one point) or markers (k markers)",
        register: bool = true => "register the measurement frame in closed form before iterating (base side, and the tool side: offset, point or marker offsets)",
        max_iterations: usize = 10 => "least-squares iterations at most",
        tolerance: f64 = 1e-9 => "stop when the mean pose errors change less than this (m and rad)",
        weight_position: f64 = 1.0 => "row weight of the position rows (1/m; 1 = unweighted, as in the paper)",
        weight_orientation: f64 = 1.0 => "row weight of the orientation rows (1/rad; 1 = unweighted, as in the paper)",
        damping: bool = true => "Levenberg-Marquardt steps where a Gauss-Newton step does not reduce the cost",
        marker_frame: bool = true => "markers: tie the tool frame to markers 1-3 (origin at 1, x towards 2, 3 in the xy-plane); needs 3 non-collinear markers",
    }
}

impl Check for CalibrateParams {
    fn check(&self) -> Result<(), ParamError> {
        for (name, w) in [
            ("weight_position", self.weight_position),
            ("weight_orientation", self.weight_orientation),
        ] {
            if !(w > 0.0 && w.is_finite()) {
                return Err(ParamError::new(
                    name,
                    format!("must be a positive number, got {w}"),
                ));
            }
        }
        if !(self.tolerance >= 0.0) {
            return Err(ParamError::new(
                "tolerance",
                format!("must be zero or positive, got {}", self.tolerance),
            ));
        }
        Ok(())
    }
}

impl CalibrateParams {
    pub fn options(&self) -> CalibOptions {
        CalibOptions {
            max_iterations: self.max_iterations,
            tolerance: self.tolerance,
            damping: self.damping,
            ..CalibOptions::default()
        }
    }

    /// The measurement kind with its weights, for `n_markers` points per pose.
    pub fn measure(&self, n_markers: usize) -> Measure {
        Measure::new(self.measurement, n_markers).weighted(self.weight_position, self.weight_orientation)
    }
}

/// Stage kind `calibrate`.
pub struct Calibrate;

/// The measurements of the pool (`pool` for 6D, `points` for point kinds) restricted to the
/// `selection`, checked for the kind.
pub(crate) fn pool_data(
    ctx: &StageCtx,
    kind: MeasurementKind,
    pool: &str,
    points: &str,
    tie_frame: bool,
) -> Result<(Data, codec::PointFrame, super::Input), StageError> {
    let input = measurement_input(ctx, kind, pool, points)?;
    let (data, frame) = decode_for(kind, input, ctx.model.n_joints())?;
    let data = measured::selected(ctx, data, "selection")?;
    if let (MeasurementKind::Markers, Data::Points(set)) = (kind, &data) {
        measured::check_markers(set, input, tie_frame)?;
    }
    Ok((data, frame, input.clone()))
}

fn notes(ctx: &StageCtx, p: &CalibrateParams, n: usize, cal: &Calibration, meas: &Measure) -> Vec<String> {
    let last = cal.iterations.last().map(|r| r.summary).unwrap_or_default();
    let n_it = cal.iterations.len() - 1;
    let damped = if cal.damped_steps > 0 {
        format!(" ({} damped)", cal.damped_steps)
    } else {
        String::new()
    };
    let dropped = meas.unknowns(ctx.model).dropped(ctx.model);
    let orientation = if p.measurement.is_6d() {
        format!(", ΔR {:.6} rad", last.mean_rot_rad)
    } else {
        String::new()
    };
    vec![
        format!(
            "calibrated {} from {} poses: rank {}/{}, {n_it} iterations{damped}{}",
            ctx.model.name,
            n,
            cal.rank,
            cal.n_params,
            if cal.converged {
                ""
            } else {
                " (max iterations reached)"
            }
        ),
        format!(
            "calibrate: {} poses, {n_it} iterations, ΔP {:.4} mm{orientation} on the calibration poses ({})",
            n,
            last.mean_pos_m * 1e3,
            p.measurement
        ),
        format!(
            "calibrate: measurement {}: {} identifiable parameters; frame components not estimated: {}",
            p.measurement,
            cal.n_params,
            if dropped.is_empty() {
                "none".to_string()
            } else {
                dropped.join(", ")
            }
        ),
    ]
}

impl StageKind for Calibrate {
    type Params = CalibrateParams;
    const NAME: &'static str = "calibrate";
    const SUMMARY: &'static str = "register in closed form, then iterative local POE calibration on the selected poses, per measurement kind";
    const INPUTS: &'static [Port] = &[
        Port::optional("pool", "measured_poses"),
        Port::optional("selection", "selection"),
        Port::optional("points", "measured_points"),
    ];
    const OUTPUTS: &'static [Port] = &[
        Port::one("calibration_iterations", "calibration_iterations"),
        Port::one("calibrated_frames", "calibrated_frames"),
        Port::one("parameters", "parameters"),
        Port::optional("calibrated_markers", "marker_offsets"),
    ];

    fn run(ctx: &StageCtx, p: &CalibrateParams) -> Result<Outputs, StageError> {
        let (data, frame, input) = pool_data(ctx, p.measurement, "pool", "points", p.marker_frame)?;
        let meas = p.measure(data.n_markers());
        measurement::solve::check_rows(ctx.model, &data, &meas)?;
        let (start, data, reg) = measured::start(ctx, &input, data, frame, &meas, p.register)?;
        let qs: Vec<&[f64]> = (0..data.len()).map(|i| data.q(i)).collect();
        super::hints::check_motion(&qs, ctx.model, &input.name)?;
        let mut cal = measurement::solve(&start, &data, &meas, &p.options())
            .map_err(|e| super::hints::calibration_error(e, &qs, ctx.model, &input.name))?;
        let mut out = Outputs::new();
        if let Some(r) = &reg {
            out = out.note(registration_note("calibrate", r));
        }
        if p.measurement == MeasurementKind::Markers && p.marker_frame {
            let mut est = Estimate {
                model: cal.model.clone(),
                offsets: cal.offsets.clone(),
            };
            tie_tool_to_markers(&mut est)?;
            (cal.model, cal.offsets) = (est.model, est.offsets);
        }
        for line in notes(ctx, p, data.len(), &cal, &meas) {
            out = out.note(line);
        }
        out = out
            .table(
                "calibration_iterations",
                codec::encode_iterations(&cal.iterations)?,
            )
            .table("calibrated_frames", codec::encode_calibrated_frames(&cal.model)?)
            .table("parameters", codec::encode_parameters(&cal.parameters)?);
        if let Data::Points(set) = &data
            && p.measurement == MeasurementKind::Markers
        {
            let df = codec::encode_marker_offsets(&set.markers, &cal.offsets, &set.sightings())?;
            out = out.table("calibrated_markers", df);
        }
        Ok(out)
    }
}
