//! Stage `poses`: `joints` + `tracker` → `poses` (tracker frame) and `poses_quarantine`,
//! and with `tracker_points` one point per marker and dwell → `points` (see
//! [`crate::ingest::poses`]). Unset parameters come from the session's `[poses]`
//! section, then from [`PosesParams::default`](crate::ingest::poses::PosesParams).

use super::params::Check;
use super::{External, Input, Outputs, Port, StageCtx, StageError, StageKind};
use crate::ingest::{self, IngestError, SessionSource, poses, table_session};
use crate::table::codec;
use std::path::Path;

crate::stage_params! {
    /// Parameters of stage `poses` (unset: the session's `[poses]` value).
    pub struct PosesStageParams {
        max_speed_rad_s: Option<f64> = None => "joint speed below which the robot stands still (rad/s)",
        min_dwell_s: Option<f64> = None => "shortest dwell (s)",
        max_std_pos_m: Option<f64> = None => "largest position dispersion of a dwell (m)",
        max_std_rot_rad: Option<f64> = None => "largest orientation dispersion of a dwell (rad)",
    }
}

impl Check for PosesStageParams {
    fn check(&self) -> Result<(), super::params::ParamError> {
        let set: Vec<(&str, f64)> = [
            ("max_speed_rad_s", self.max_speed_rad_s),
            ("min_dwell_s", self.min_dwell_s),
            ("max_std_pos_m", self.max_std_pos_m),
            ("max_std_rot_rad", self.max_std_rot_rad),
        ]
        .into_iter()
        .filter_map(|(name, v)| Some((name, v?)))
        .collect();
        super::params::positive(&set)
    }

    /// Unset: the session's `[poses]` value, whose default is [`poses::PosesParams::default`]
    /// (declared there once).
    fn fallback(name: &str) -> Option<String> {
        let defaults = toml::Table::try_from(poses::PosesParams::default()).ok()?;
        let v = defaults.get(name)?;
        Some(format!("the session's [poses] {name}, else {v}"))
    }
}

impl PosesStageParams {
    /// The session's parameters with these overrides.
    pub fn resolve(&self, session: &poses::PosesParams) -> poses::PosesParams {
        poses::PosesParams {
            max_speed_rad_s: self.max_speed_rad_s.unwrap_or(session.max_speed_rad_s),
            min_dwell_s: self.min_dwell_s.unwrap_or(session.min_dwell_s),
            max_std_pos_m: self.max_std_pos_m.unwrap_or(session.max_std_pos_m),
            max_std_rot_rad: self.max_std_rot_rad.unwrap_or(session.max_std_rot_rad),
            ..session.clone()
        }
    }
}

/// Stage kind `poses`.
pub struct Poses;

impl StageKind for Poses {
    type Params = PosesStageParams;
    const NAME: &'static str = "poses";
    const SUMMARY: &'static str = "dwell windows, tracker clock offset/drift, one averaged pose per dwell";
    const INPUTS: &'static [Port] = &[
        Port::one("joints", "joints"),
        Port::one("tracker", "tracker"),
        Port::optional("tracker_points", "tracker_points"),
    ];
    const OUTPUTS: &'static [Port] = &[
        Port::one("poses", "poses"),
        Port::one("poses_quarantine", "quarantine"),
        Port::optional("points", "points"),
    ];
    const EXTERNAL: &'static [External] = &[External::SessionLogs];

    fn run(ctx: &StageCtx, p: &PosesStageParams) -> Result<Outputs, StageError> {
        if let Some(out) = from_measurement_table(ctx)? {
            return Ok(out);
        }
        // The tables are shared (polars columns are reference counted): cheap clones.
        let (j, t) = (ctx.input("joints")?.clone(), ctx.input("tracker")?.clone());
        extract(ctx, p, j, t, ctx.optional("tracker_points").cloned())
    }

    /// Each input is moved out of the context and dropped once decoded (the 1-hour bench
    /// session: 3.5 M rows each), so the peak holds one table beside the decoded logs.
    fn run_owned(mut ctx: StageCtx, p: &PosesStageParams) -> Result<Outputs, StageError> {
        if let Some(out) = from_measurement_table(&ctx)? {
            return Ok(out);
        }
        let (j, t) = (ctx.take_input("joints")?, ctx.take_input("tracker")?);
        let tp = ctx.take_optional("tracker_points");
        extract(&ctx, p, j, t, tp)
    }
}

/// One pose per accepted row of a measurement-table session (the rejected ones are in
/// ingest's quarantine), and for kind `point` one point per row; None for a session of logs.
fn from_measurement_table(ctx: &StageCtx) -> Result<Option<Outputs>, StageError> {
    let s = ctx.session()?;
    let SessionSource::Table(table) = s.file.source().map_err(IngestError::Config)? else {
        return Ok(None);
    };
    let poses = table_session::read_measurement_table(s.dir, table, ctx.model, &mut Vec::new())?;
    let note = format!(
        "poses {}: {} poses from the measurement table {}",
        s.file.robot,
        poses.len(),
        table.path
    );
    let mut out = Outputs::new()
        .table("poses", codec::encode_dwell_poses(&poses, ctx.model.n_joints())?)
        .table("poses_quarantine", codec::encode_quarantine(&[])?)
        .note(note);
    if table.kind == table_session::TableKind::Point {
        // One point per row: marker 1, in the tracker frame, as the raw-log path writes them.
        let points = table_session::points_of_rows(&poses);
        out = out
            .note(format!(
                "poses: {} points (one per row of the measurement table)",
                points.len()
            ))
            .table("points", codec::encode_dwell_points(&points)?);
    }
    Ok(Some(out))
}

/// Dwells, clock and poses from the joint and tracker tables (consumed: each is dropped
/// once decoded).
fn extract(
    ctx: &StageCtx,
    p: &PosesStageParams,
    j: Input,
    t: Input,
    tp: Option<Input>,
) -> Result<Outputs, StageError> {
    let s = ctx.session()?;
    // The two tables decoded on two threads (each freed column by column as it goes).
    let n = ctx.model.n_joints();
    let (joints, tracker) = rayon::join(
        || codec::decode_joints(j.df, n, Path::new(&j.name)),
        || codec::decode_tracker(t.df, Path::new(&t.name)),
    );
    let (joints, mut tracker) = (joints?, tracker?);
    if let Some(tp) = tp {
        tracker.points = Some(codec::decode_tracker_points(&tp.df, tp.path())?);
    }
    let params = p.resolve(&s.file.poses);
    let mut q = Vec::new();
    let res = ingest::dwell::extract_poses(
        ctx.model,
        &joints,
        &tracker,
        &params,
        s.file.measurement_file(),
        &mut q,
    )?;
    let note = format!(
        "poses {}: {} dwells found, {} poses, quarantined: {}; tracker clock offset {:.3} ms, drift {:.2} ppm (speed correlation {:.4})",
        s.file.robot,
        res.n_dwells,
        res.poses.len(),
        ingest::count_reasons(&q),
        res.clock.offset_ns * 1e-6,
        res.clock.drift * 1e6,
        res.clock.correlation
    );
    let mut out = Outputs::new()
        .table("poses", codec::encode_dwell_poses(&res.poses, n)?)
        .table("poses_quarantine", codec::encode_quarantine(&q)?)
        .note(note);
    if res.poses.is_empty() && res.n_dwells > 0 {
        out = out.note(format!(
            "poses: none of the {} dwells gave a pose — every one is in poses_quarantine (reasons: {}); the [poses] thresholds of {} may be too tight for this tracker (e.g. max_std_pos_m for motion capture)",
            res.n_dwells,
            ingest::count_reasons(&q),
            s.file.robot
        ));
    }
    if tracker.points.is_some() {
        out = out
            .note(format!(
                "poses: {} points (marker means per dwell)",
                res.points.len()
            ))
            .table("points", codec::encode_dwell_points(&res.points)?);
    }
    Ok(out)
}
