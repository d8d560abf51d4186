//! The blueprint: which views, where, and what each shows — fitted to the recorded runs.
//!
//! Left: the 3D cell over the run log. Right: the search history (Fig. 6, one
//! view per run that has one), ΔP and ΔR per iteration (Fig. 4, the runs side by side) and the
//! primary run's parameter corrections, then the errors per pose and the joints. The
//! primary run is the one with the smallest calibrated verification error; the 3D view and
//! the errors view show it. The viewer opens on `time`, paused at its start; every
//! time-series view shows the whole timeline.

use super::sdk as rerun;
use super::{Run, ViewerError, rr};
use rerun::blueprint::components::{PanelState, PlayState};
use rerun::blueprint::{
    BarChartView, Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel,
    Spatial3DView, TextLogView, TimePanel, TimeSeriesView, Vertical,
};
use std::collections::BTreeMap;

/// Distinct colours for runs drawn side by side.
pub(super) fn palette(k: usize) -> rerun::Color {
    const P: [(u8, u8, u8); 6] = [
        (60, 140, 255),
        (240, 160, 40),
        (90, 200, 90),
        (220, 80, 200),
        (230, 70, 70),
        (0, 200, 200),
    ];
    let (r, g, b) = P[k % P.len()];
    rerun::Color::from_rgb(r, g, b)
}

/// Sends the layout for `runs` (all of the recording's runs; none for the generic layout of
/// a live viewer before any table arrived).
///
/// The SDK's blueprint builder cannot set a view's properties; the time-series views need
/// `TimeAxis.view_range` = the whole timeline (the viewer's default is a minute around the
/// time cursor). So the blueprint's messages are captured in memory, every view gets that
/// property in the same blueprint store (views that have no time axis ignore it), and the
/// whole is sent with the SDK's activation command. `eye` (position, target) is the 3D
/// view's camera; the same injection sets it.
pub(super) fn send(
    rec: &rerun::RecordingStream,
    app: &rerun::ApplicationId,
    runs: &BTreeMap<String, Run>,
    eye: Option<([f32; 3], [f32; 3])>,
    sockets: bool,
) -> Result<(), ViewerError> {
    use rerun::external::re_log_types::{LogMsg, StoreKind};
    let (mem, storage) = rerun::RecordingStreamBuilder::new(app.clone())
        .memory()
        .map_err(rr)?;
    let activation = BlueprintActivation {
        make_active: true,
        make_default: true,
    };
    let bp = if sockets {
        socket_blueprint()
    } else {
        blueprint(runs)
    };
    bp.send(&mem, activation).map_err(rr)?;
    mem.flush_blocking().map_err(rr)?;
    let (mut body, mut command) = (Vec::new(), None);
    for m in storage.take() {
        match m {
            LogMsg::BlueprintActivationCommand(c) => command = Some(c),
            m if m.store_id().kind() == StoreKind::Blueprint => body.push(m),
            _ => {}
        }
    }
    let command =
        command.ok_or_else(|| ViewerError::Rerun("the blueprint has no activation command".into()))?;
    let views: std::collections::BTreeSet<String> = body
        .iter()
        .filter_map(|m| match m {
            LogMsg::ArrowMsg(_, a) => rerun::log::Chunk::from_arrow_msg(a).ok(),
            _ => None,
        })
        .map(|c| c.entity_path().to_string())
        .filter(|p| p.starts_with("/view/") && p.matches('/').count() == 2)
        .collect();
    let (props, extra) = rerun::RecordingStreamBuilder::new(app.clone())
        .recording_id(command.blueprint_id.recording_id().clone())
        .blueprint()
        .memory()
        .map_err(rr)?;
    props.set_time_sequence("blueprint", 0);
    use rerun::external::re_sdk_types::blueprint::{archetypes::TimeAxis, components::TimeRange};
    use rerun::external::re_sdk_types::datatypes::{TimeRange as Range, TimeRangeBoundary};
    let whole = TimeRange(Range {
        start: TimeRangeBoundary::Infinite,
        end: TimeRangeBoundary::Infinite,
    });
    use rerun::external::re_sdk_types::blueprint::{archetypes::EyeControls3D, components::Eye3DKind};
    for v in views {
        props
            .log(format!("{v}/TimeAxis"), &TimeAxis::new().with_view_range(whole))
            .map_err(rr)?;
        if let Some((position, target)) = eye {
            props
                .log(
                    format!("{v}/EyeControls3D"),
                    &EyeControls3D::new()
                        .with_kind(Eye3DKind::Orbital)
                        .with_position(position)
                        .with_look_target(target)
                        .with_eye_up([0.0, 0.0, 1.0]),
                )
                .map_err(rr)?;
        }
    }
    props.flush_blocking().map_err(rr)?;
    body.extend(
        extra
            .take()
            .into_iter()
            .filter(|m| matches!(m, LogMsg::ArrowMsg(..))),
    );
    rec.send_blueprint(body, command);
    Ok(())
}

/// The run the single-run views show: the smallest calibrated error on the verification
/// poses, else the first run, else `main`.
fn primary_run(head: &[(&String, &Run)]) -> String {
    head.iter()
        .filter_map(|(k, r)| r.verification_mean_m.map(|m| (*k, m)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k.clone())
        .or_else(|| head.first().map(|(k, _)| (*k).clone()))
        .unwrap_or_else(|| "main".into())
}

/// Fig. 6: one bar chart per run with a search history (one placeholder without runs).
fn fig6_views(runs: &BTreeMap<String, Run>, head: &[(&String, &Run)]) -> Vec<ContainerLike> {
    if runs.is_empty() {
        return vec![
            BarChartView::new("Fig. 6: best and mean per generation (GA) or step")
                .with_origin("selection")
                .into(),
        ];
    }
    head.iter()
        .filter(|(_, r)| r.history_rows > 1)
        .map(|(k, r)| {
            let label = r.index_label.clone().unwrap_or_default();
            BarChartView::new(format!(
                "Fig. 6 {k}: {label}, best and mean per generation (GA) or step"
            ))
            .with_origin(format!("selection/{k}"))
            .into()
        })
        .collect()
}

/// A socket run (no tracker, no iterations shown): the cell with the predicted ball centres
/// and the robot at every configuration over the run log; beside it every socket's spread
/// about its mean, magnified, nominal against calibrated. Both 3D views frame themselves.
fn socket_blueprint() -> Blueprint {
    let cell = Spatial3DView::new("cell: predicted ball centres per socket, nominal (large) and calibrated (small); robot at each configuration (timeline pose)")
        .with_origin("cell")
        .with_contents(["+ cell/base", "+ cell/sockets/**", "+ cell/robot/**"]);
    let spread = Spatial3DView::new(format!(
        "ball centres about their socket's mean, ×{}: nominal (light) vs calibrated (dark), one socket per place",
        super::MAGNIFY
    ))
    .with_origin("spread");
    let left = Vertical::new([cell.into(), TextLogView::new("run log").with_origin("log").into()])
        .with_row_shares([3.0, 1.0]);
    Blueprint::new(Horizontal::new([left.into(), spread.into()]).with_column_shares([1.0, 1.0]))
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new()
                .with_timeline("pose")
                .with_play_state(PlayState::Paused)
                .with_state(PanelState::Collapsed),
        )
}

fn blueprint(runs: &BTreeMap<String, Run>) -> Blueprint {
    let head: Vec<(&String, &Run)> = runs.iter().filter(|(_, r)| !r.family).collect();
    let primary = primary_run(&head);
    let fig6 = fig6_views(runs, &head);
    let with_iterations: Vec<&String> = head
        .iter()
        .filter(|(_, r)| !r.iterations.is_empty())
        .map(|(k, _)| *k)
        .collect();
    let names = with_iterations
        .iter()
        .map(|s| s.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    let fig4 = |what: &str, col: &str| -> ContainerLike {
        let v = BarChartView::new(format!("Fig. 4 {what} per iteration: {names}"));
        if runs.is_empty() {
            v.with_origin("calibration").into()
        } else {
            v.with_origin("calibration")
                .with_contents(with_iterations.iter().map(|k| format!("+ calibration/{k}/{col}")))
                .into()
        }
    };
    let corrections = BarChartView::new(format!("δp {primary} (mm | mrad), 2σ grey"))
        .with_origin(format!("calibration/{primary}"))
        .with_contents([
            format!("+ calibration/{primary}/correction"),
            format!("+ calibration/{primary}/two_sigma"),
        ]);
    let cell = Spatial3DView::new(format!(
        "cell: robot nominal (grey), calibrated {primary} (blue); pool, selected (yellow), residuals"
    ))
    .with_origin("cell")
    .with_contents([
        "+ cell/base".to_string(),
        "+ cell/tracker/**".to_string(),
        "+ cell/robot/nominal".to_string(),
        "+ cell/robot/gross_error".to_string(),
        format!("+ cell/robot/calibrated/{primary}"),
        "+ cell/pool".to_string(),
        format!("+ cell/selected/{primary}"),
        format!("+ cell/verification/{primary}"),
        "+ cell/plan/**".to_string(),
    ]);
    let errors = TimeSeriesView::new(format!(
        "errors per pose (mm): gross error; {primary} nominal vs calibrated"
    ))
    .with_origin("errors")
    .with_contents([
        "+ errors/gross_err_pos_mm".to_string(),
        format!("+ errors/{primary}/**"),
    ]);
    let mut right: Vec<ContainerLike> = Vec::new();
    if !fig6.is_empty() {
        right.push(Horizontal::new(fig6).into());
    }
    right.push(
        Horizontal::new([
            fig4("ΔP (mm)", "dP_mm"),
            fig4("ΔR (rad)", "dR_rad"),
            corrections.into(),
        ])
        .into(),
    );
    right.push(errors.into());
    right.push(TimeSeriesView::new("joints (rad)").with_origin("joints").into());
    let left = Vertical::new([cell.into(), TextLogView::new("run log").with_origin("log").into()])
        .with_row_shares([3.0, 1.0]);
    Blueprint::new(Horizontal::new([left.into(), Vertical::new(right).into()]).with_column_shares([1.0, 1.2]))
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new()
                .with_timeline("time")
                .with_play_state(PlayState::Paused)
                .with_state(PanelState::Collapsed),
        )
}
