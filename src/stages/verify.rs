//! Stage `verify`: nominal vs calibrated model on the calibration and verification poses,
//! per pose and summarised (eqs. 9–11). Five ports: `calibration` (calibrate's model
//! tables, family [`CALIBRATION`], told apart by schema), `verification` and `pool` (each
//! poses or points, family [`MEASUREMENTS`]), `selection` and the nominal `marker_offsets`.
//! 6D poses (`measured_poses`) give position and
//! orientation deviations; points (`measured_points`) the mean distance of the points seen
//! and no orientation (NaN). For markers the calibrated offsets (calibrate's
//! `calibrated_markers`, a `marker_offsets` table bound to `calibration`) place
//! the markers on the calibrated model and the registered ones (`marker_offsets`) on the
//! nominal model; for a single point the registered offset moves the nominal tool point.
//! With calibrate's `parameter_covariance` bound to `calibration`, every calibrated row gets its predicted
//! 1σ position uncertainty σ_P ([`crate::measurement::uncertainty`]) and the summary the
//! fraction of poses within 2σ_P. With calibrate's `compliance` (a `joint_compliance` table) bound, the calibrated model
//! is loaded by its gravity torques ([`crate::model::compliance`]).

use super::measured::{Holds, decode_for, holds, selected};
use super::params::Check;
use super::{
    Arity, CALIBRATION, Input, MEASUREMENTS, Outputs, Port, Renamed, StageCtx, StageError, StageKind,
};
use crate::identification::DeviationSummary;
use crate::lie::Se3;
use crate::measurement::uncertainty::NamedCovariance;
use crate::measurement::{self, Data, Estimate, Shape, kinds};
use crate::model::Model;
use crate::table::codec::{self, ErrorBar, PointFrame, Table, VerificationRow, VerificationSummary};
use nalgebra::Vector3;

crate::stage_params! {
    /// Parameters of stage `verify` (none).
    pub struct VerifyParams {}
}

impl Check for VerifyParams {}

/// Stage kind `verify`.
pub struct Verify;

/// Offsets by marker id for the markers of `data`, from a `marker_offsets` table.
fn offsets_for(data: &Data, table: &Input) -> Result<Vec<Vector3<f64>>, StageError> {
    let (ids, offsets) = codec::decode_marker_offsets(&table.df, table.path())?;
    let markers = match data {
        Data::Points(s) => s.markers.clone(),
        Data::Poses(_) => Vec::new(),
    };
    markers
        .iter()
        .map(|m| {
            ids.iter()
                .position(|x| x == m)
                .map(|k| offsets[k])
                .ok_or_else(|| StageError::Data {
                    table: table.name.clone(),
                    message: format!(
                        "column 'marker': no offset for marker {m}, which the verification poses saw"
                    ),
                })
        })
        .collect()
}

/// The nominal and calibrated estimates for the kind of `data`.
fn estimates(ctx: &StageCtx, cal: Model, data: &Data) -> Result<(Estimate, Estimate), StageError> {
    let (mut nominal, mut calibrated) = (Estimate::of(ctx.model), Estimate::of(&cal));
    if let Data::Points(set) = data {
        let start = ctx
            .optional("marker_offsets")
            .map(|t| offsets_for(data, t))
            .transpose()?;
        match ctx.input_of("calibration", "marker_offsets")? {
            Some(t) => {
                calibrated.offsets = offsets_for(data, t)?;
                nominal.offsets = start.unwrap_or_else(|| calibrated.offsets.clone());
            }
            None if set.markers.len() == 1 => {
                if let Some(s) = start {
                    let n = ctx.model.n_joints();
                    nominal.model.frames[n] = nominal.model.frames[n] * Se3::from_translation(s[0]);
                }
            }
            None => {
                return Err(StageError::Input {
                    role: "calibration".into(),
                    message: format!(
                        "the points table has {} markers: bind the calibrated offsets (calibrate's calibrated_markers) to 'calibration'",
                        set.markers.len()
                    ),
                });
            }
        }
    }
    Ok((nominal, calibrated))
}

/// The nominal estimate with only its base and tool frames fitted to the calibration poses
/// (candidate `base_tool`; markers: base and offsets): the "frames only" level between
/// nominal and calibrated — what a correct set-up gives without calibrating the links.
/// None when that fit is not possible (too few poses, say).
fn frames_only(nominal: &Estimate, calset: &Data) -> Option<Estimate> {
    let shape = match calset {
        Data::Poses(_) => Shape::Poses,
        Data::Points(_) => Shape::Points,
    };
    let kind = kinds::for_data(shape, !nominal.offsets.is_empty());
    let opts = measurement::CalibOptions {
        candidate: crate::measurement::prior::Candidate::BaseTool,
        max_iterations: 100,
        ..Default::default()
    };
    let meas = measurement::Measure::new(kind, calset.n_markers());
    let cal = measurement::solve(nominal, calset, &meas, &opts).ok()?;
    Some(Estimate {
        model: cal.model,
        torques: None,
        offsets: cal.offsets,
    })
}

/// The frames-only fit with the marker offsets fitted for the calibration poses' markers,
/// matched by position to `like` (the nominal estimate for another pose set).
fn with_offsets(fit: &Estimate, like: &Estimate) -> Estimate {
    Estimate {
        model: fit.model.clone(),
        torques: None,
        offsets: if fit.offsets.len() == like.offsets.len() {
            fit.offsets.clone()
        } else {
            like.offsets.clone()
        },
    }
}

/// The verification or pool table (6D or points, by its schema), decoded; points must be
/// registered.
fn load(ctx: &StageCtx, role: &str) -> Result<Data, StageError> {
    let input = ctx.input(role)?;
    let kind = match holds(input)? {
        Holds::Points => kinds::for_data(Shape::Points, true),
        Holds::Poses | Holds::Joints => kinds::for_data(Shape::Poses, false),
    };
    let (data, frame) = decode_for(kind, input, ctx.model.n_joints())?;
    if frame == PointFrame::Tracker {
        return Err(StageError::Data {
            table: input.name.clone(),
            message: "column 'frame': the points are in the tracker frame, never registered to the robot base; verify takes registered points (stage register)".into(),
        });
    }
    Ok(data)
}

/// σ_P of the calibrated estimate at every pose of `data` (NaN without a covariance).
fn predicted_std(
    cov: Option<&(NamedCovariance, String)>,
    calibrated: &Estimate,
    data: &Data,
) -> Result<Vec<f64>, StageError> {
    let Some((cov, table)) = cov else {
        return Ok(vec![f64::NAN; data.len()]);
    };
    let ids = match data {
        Data::Points(s) => s.markers.clone(),
        Data::Poses(_) => Vec::new(),
    };
    let sigma_p = cov.predictor(calibrated, &ids).map_err(|m| StageError::Data {
        table: table.clone(),
        message: format!("column 'row': {m}; bind the covariance of this calibration"),
    })?;
    Ok((0..data.len()).map(|i| sigma_p(data.q(i))).collect())
}

impl StageKind for Verify {
    type Params = VerifyParams;
    const NAME: &'static str = "verify";
    const SUMMARY: &'static str = "nominal vs calibrated model on calibration and verification poses";
    const INPUTS: &'static [Port] = &[
        Port::of("calibration", Arity::Many, &CALIBRATION),
        Port::of("verification", Arity::One, &MEASUREMENTS),
        Port::of("pool", Arity::One, &MEASUREMENTS),
        Port::optional("selection", "selection"),
        Port::optional("marker_offsets", "marker_offsets"),
    ];
    const RENAMED_INPUTS: &'static [Renamed] = &[
        ("calibrated_frames", "calibration"),
        ("calibrated_markers", "calibration"),
        ("parameter_covariance", "calibration"),
        ("compliance", "calibration"),
        ("verification_poses", "verification"),
        ("verification_points", "verification"),
        ("points", "pool"),
    ];
    const OUTPUTS: &'static [Port] = &[
        Port::one("verification", "verification"),
        Port::one("verification_summary", "verification_summary"),
    ];

    fn run(ctx: &StageCtx, _p: &VerifyParams) -> Result<Outputs, StageError> {
        let f = ctx
            .input_of("calibration", "calibrated_frames")?
            .ok_or_else(|| StageError::Input {
                role: "calibration".into(),
                message: "no calibrated_frames table: bind calibrate's calibrated_frames (with its parameter_covariance, compliance and, for markers, calibrated_markers)".into(),
            })?;
        let mut cal = codec::decode_calibrated_frames(ctx.model, &f.df, f.path())?;
        if let Some(t) = ctx.input_of("calibration", "joint_compliance")? {
            let c = codec::columns::JointCompliance::decode(&t.df, ctx.model.n_joints(), t.path())?;
            cal = codec::compliance::with_joint_compliance(cal, &c, t.path())?;
        }
        let ver = load(ctx, "verification")?;
        let calset = selected(ctx, load(ctx, "pool")?, "selection")?;
        let cov = ctx
            .input_of("calibration", "parameter_covariance")?
            .map(|t| codec::decode_parameter_covariance(&t.df, t.path()).map(|c| (c, t.name.clone())))
            .transpose()?;
        let mut rows = Vec::new();
        let mut summary = VerificationSummary::default();
        let frames_only = frames_only(&estimates(ctx, cal.clone(), &calset)?.0, &calset);
        for (set, data) in [("calibration", &calset), ("verification", &ver)] {
            let (nominal, calibrated) = estimates(ctx, cal.clone(), data)?;
            let nom = measurement::evaluate(&nominal, data);
            let after = measurement::evaluate(&calibrated, data);
            let std = predicted_std(cov.as_ref(), &calibrated, data)?;
            for (i, (a, b)) in nom.iter().zip(&after).enumerate() {
                rows.push(VerificationRow {
                    pose_id: data.pose_id(i),
                    set: set.to_string(),
                    nominal: *a,
                    calibrated: *b,
                    calibrated_pos_std_m: std[i],
                });
            }
            let err: Vec<f64> = after.iter().map(|d| d.pos_m).collect();
            // The three levels in order: nominal, frames only (when it could be fitted),
            // calibrated.
            let frames = frames_only
                .as_ref()
                .map(|f| measurement::evaluate(&with_offsets(f, &nominal), data));
            let levels = [
                ("nominal", Some(&nom), ErrorBar::NONE),
                ("frames_only", frames.as_ref(), ErrorBar::NONE),
                ("calibrated", Some(&after), ErrorBar::of(&err, &std)),
            ];
            for (model, d, bar) in levels {
                let Some(d) = d else { continue };
                summary.rows.push((
                    set.to_string(),
                    model.to_string(),
                    DeviationSummary::from_deviations(d),
                    bar,
                ));
            }
        }
        Ok(Outputs::new()
            .table("verification", codec::encode_verification(&rows)?)
            .table("verification_summary", summary.encode()?))
    }
}
