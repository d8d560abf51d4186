//! Checks of a session before and after its logs are read: values in the session file
//! that cannot be right, log files that are not there (named with the session file that
//! names them), and logs whose numbers say the declared units are wrong — joint angles in
//! radians in a session declared in degrees (the calibration would only report a
//! rank-deficient pose set), millimetres declared for metres, a time unit off by 10⁹, or a
//! log spanning years.

use super::{
    AngleUnit, IngestError, JointLogConfig, Joints, LengthUnit, Sensor, SessionFile, Tracker,
    TrackerLogConfig,
};
use std::path::Path;

/// The longest session poecal accepts (12 h): a calibration session lasts minutes to hours;
/// longer spans are timestamps in the wrong unit or a corrupt row (and would make the clock
/// search's grids huge).
pub const MAX_SPAN_NS: i64 = 12 * 3600 * 1_000_000_000;

fn bad(path: &Path, message: String) -> IngestError {
    IngestError::Unusable {
        path: path.display().to_string(),
        message,
    }
}

use crate::num::positive_finite as positive;

impl SessionFile {
    /// Values that parse but cannot be right (`path` is the session file, for messages).
    pub fn check(&self, path: &Path) -> Result<(), IngestError> {
        let fail = |m: String| Err(bad(path, m));
        for (key, v) in [("robot", &self.robot), ("model", &self.model)] {
            if v.trim().is_empty() {
                return fail(format!("{key} is empty"));
            }
        }
        if self.robot.contains(['/', '\\', '=']) || self.robot.starts_with('.') {
            return fail(format!(
                "robot = \"{}\": a robot name becomes a folder name (robot=…) in the fleet dataset; use letters, digits, '-' and '_'",
                self.robot
            ));
        }
        if !is_date(&self.recorded_at) {
            return fail(format!(
                "recorded_at = \"{}\": expected a date YYYY-MM-DD",
                self.recorded_at
            ));
        }
        if let (Some(j), Some(t)) = (&self.joints, &self.tracker) {
            check_log_sections(j, t).map_err(|m| bad(path, m))?;
        }
        self.check_poses(path)
    }

    fn check_poses(&self, path: &Path) -> Result<(), IngestError> {
        let p = &self.poses;
        // (key, value, lower bound, whether the bound is allowed, upper bound)
        let ranges = [
            ("speed_window_s", p.speed_window_s, 0.0, false, 60.0),
            ("max_speed_rad_s", p.max_speed_rad_s, 0.0, false, 10.0),
            ("min_dwell_s", p.min_dwell_s, 0.0, true, 3600.0),
            ("trim_start_s", p.trim_start_s, 0.0, true, 3600.0),
            ("trim_end_s", p.trim_end_s, 0.0, true, 3600.0),
            ("outlier_m", p.outlier_m, 0.0, false, 10.0),
            ("max_std_pos_m", p.max_std_pos_m, 0.0, false, 10.0),
            ("max_std_rot_rad", p.max_std_rot_rad, 0.0, false, 3.2),
            ("clock_search_s", p.clock_search_s, 0.0, false, 3600.0),
        ];
        for (key, v, lo, closed, hi) in ranges {
            let above = if closed { v >= lo } else { v > lo };
            if !(above && v <= hi) {
                let open = if closed { "[" } else { "(" };
                return Err(bad(
                    path,
                    format!("[poses] {key} = {v}: expected a number in {open}{lo}, {hi}]"),
                ));
            }
        }
        if p.min_tracker_samples == 0 {
            return Err(bad(path, "[poses] min_tracker_samples = 0: at least 1".into()));
        }
        Ok(())
    }
}

/// The `[joints]` and `[tracker]` sections of a raw-log session.
fn check_log_sections(j: &JointLogConfig, t: &TrackerLogConfig) -> Result<(), String> {
    // A bag section's time and value columns are the message's (see ingest::bag).
    super::bag_section::check_tracker_section(t)?;
    for (section, path, topic) in [("joints", &j.path, &j.topic), ("tracker", &t.path, &t.topic)] {
        if topic.is_none() && super::bag::files::is_bag_path(Path::new(path)) {
            return Err(format!(
                "[{section}] path = \"{path}\" is a ROS 2 bag, but the section names no topic: add topic = \"/…\" (`poecal bag info {path}` lists the bag's topics)"
            ));
        }
    }
    let j = &*super::bag_section::joint_view(j);
    let t = &*super::bag_section::tracker_view(t);
    for (key, v) in [
        ("[joints] path", &j.path),
        ("[tracker] path", &t.path),
        ("[joints] time_column", &j.time_column),
        ("[tracker] time_column", &t.time_column),
    ] {
        if v.trim().is_empty() {
            return Err(format!("{key} is empty"));
        }
    }
    if j.columns.is_empty() {
        return Err("[joints] columns is empty: list one column per joint, in chain order".into());
    }
    for (i, c) in j.columns.iter().enumerate() {
        if j.columns[..i].contains(c) {
            return Err(format!("[joints] columns lists '{c}' twice"));
        }
        if *c == j.time_column {
            return Err(format!("[joints] column '{c}' is also the time_column"));
        }
    }
    let wants = match t.format {
        Sensor::Tmac => (t.position.len() != 3 || t.quaternion.len() != 4)
            .then_some("format = \"tmac\" needs position = [x, y, z] and quaternion = [4 columns]"),
        Sensor::Smr1 => (t.position.len() != 3).then_some("format = \"smr1\" needs position = [x, y, z]"),
        Sensor::Smr3 => (t.points.len() != 3 || t.points.iter().any(|p| p.len() != 3))
            .then_some("format = \"smr3\" needs points = [[P1 x, y, z], [P2 …], [P3 …]]"),
        Sensor::Markers => (t.markers.is_empty() || t.markers.iter().any(|p| p.len() != 3))
            .then_some("format = \"markers\" needs markers = [[M1 x, y, z], [M2 …], …]"),
    };
    if let Some(w) = wants {
        return Err(format!("[tracker] {w}"));
    }
    if t.status_column.is_some() && t.ok_status.is_empty() {
        return Err(format!(
            "[tracker] status_column = \"{}\" but ok_status is empty: every sample would be rejected; list the values that mean valid, e.g. ok_status = [0]",
            t.status_column.clone().unwrap_or_default()
        ));
    }
    if t.format == Sensor::Smr3 && !positive(t.nest_tolerance_m) {
        return Err(format!(
            "[tracker] nest_tolerance_m = {}: must be a positive number (m)",
            t.nest_tolerance_m
        ));
    }
    Ok(())
}

/// `YYYY-MM-DD` with a plausible month and day (what the fleet's `date=` partition holds).
fn is_date(s: &str) -> bool {
    let b = s.as_bytes();
    let digits = |r: std::ops::Range<usize>| r.clone().all(|i| b[i].is_ascii_digit());
    if b.len() != 10 || b[4] != b'-' || b[7] != b'-' || !digits(0..4) || !digits(5..7) || !digits(8..10) {
        return false;
    }
    let month: u32 = s[5..7].parse().unwrap_or(0);
    let day: u32 = s[8..10].parse().unwrap_or(0);
    (1..=12).contains(&month) && (1..=31).contains(&day)
}

/// The session's model (`model = …`, relative to the session file's folder); a model file
/// that cannot be read is named together with the session file that names it.
pub fn load_model(
    session_path: &Path,
    s: &SessionFile,
) -> Result<(std::path::PathBuf, crate::model::Model), crate::model::ModelError> {
    let dir = session_path.parent().unwrap_or(Path::new("."));
    let path = dir.join(&s.model);
    match crate::model::Model::from_toml_file(&path) {
        Ok(m) => Ok((path, m)),
        Err(crate::model::ModelError::Io { path: p, source }) => Err(crate::model::ModelError::Io {
            path: p,
            source: std::io::Error::new(
                source.kind(),
                format!(
                    "{source}; it is the model named in {} (model = \"{}\", relative to the session file's folder)",
                    session_path.display(),
                    s.model
                ),
            ),
        }),
        Err(e) => Err(e),
    }
}

/// Both logs the session names exist (and are files); the error names the log, the session
/// file and the key to fix.
pub fn check_logs(session_path: &Path, s: &SessionFile) -> Result<(), IngestError> {
    let dir = session_path.parent().unwrap_or(Path::new("."));
    let (Some(j), Some(t)) = (&s.joints, &s.tracker) else {
        return Ok(());
    };
    for (section, what, file) in [
        ("joints", "joint log", &j.path),
        ("tracker", "tracker log", &t.path),
    ] {
        let p = dir.join(file);
        let bag = if section == "joints" {
            j.topic.is_some()
        } else {
            t.topic.is_some()
        };
        let problem = match std::fs::metadata(&p) {
            Ok(m) if m.is_dir() && bag => continue,
            Ok(m) if m.is_dir() => "is a folder, not a file",
            Ok(_) => continue,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => "no such file",
            Err(_) => "cannot be read",
        };
        return Err(bad(
            &p,
            format!(
                "{problem}: the {what} named in {} ([{section}] path = \"{file}\", relative to the session file's folder); fix the path or put the log there",
                session_path.display()
            ),
        ));
    }
    Ok(())
}

fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
        (lo.min(x), hi.max(x))
    })
}

/// After reading: a log spanning more than [`MAX_SPAN_NS`] is an error; numbers that say a
/// declared unit is wrong give warnings (returned, one line each, naming the file).
pub(super) fn after_ingest(
    dir: &Path,
    jc: &JointLogConfig,
    tc: &TrackerLogConfig,
    j: &Joints,
    t: &Tracker,
) -> Result<Vec<String>, IngestError> {
    let (jc, tc) = (
        &*super::bag_section::joint_view(jc),
        &*super::bag_section::tracker_view(tc),
    );
    let jp = dir.join(&jc.path);
    let tp = dir.join(&tc.path);
    check_span(&jp, &j.t_ns, &j.source_row, &jc.time_column)?;
    check_span(&tp, &t.t_ns, &t.source_row, &tc.time_column)?;
    let mut warnings = Vec::new();
    if jc.angle_unit == AngleUnit::Deg && !j.t_ns.is_empty() {
        // In the declared unit (degrees): the largest |value| and the widest joint range.
        let (mut max_abs, mut widest, mut at) = (0.0f64, 0.0f64, 0);
        for (k, col) in j.q.iter().enumerate() {
            let (lo, hi) = min_max(col);
            max_abs = max_abs.max(lo.abs().to_degrees()).max(hi.abs().to_degrees());
            if (hi - lo).to_degrees() > widest {
                (widest, at) = ((hi - lo).to_degrees(), k);
            }
        }
        if max_abs <= std::f64::consts::TAU + 1e-9 {
            warnings.push(format!(
                "{}: every joint angle is within ±{max_abs:.3}° and the widest joint range is {widest:.3}° ('{}'), though [joints] angle_unit = \"deg\": these look like radians. If they are, set angle_unit = \"rad\" in the session file (a calibration on them reports a rank-deficient pose set)",
                jp.display(),
                jc.columns.get(at).cloned().unwrap_or_default()
            ));
        }
    }
    if !t.pos_m.is_empty() && tc.format != Sensor::Smr3 {
        let far = t.pos_m.iter().map(|p| p.norm()).fold(0.0, f64::max);
        let declared = tc.length_unit;
        if declared == LengthUnit::Mm && far < 0.05 {
            warnings.push(format!(
                "{}: every tracker position is within {:.4} mm of the tracker, though [tracker] length_unit = \"mm\": these look like metres; if they are, set length_unit = \"m\"",
                tp.display(),
                far * 1e3
            ));
        } else if declared == LengthUnit::M && far > 200.0 {
            warnings.push(format!(
                "{}: tracker positions reach {far:.0} m, though [tracker] length_unit = \"m\" (a laser tracker measures to about 80 m): these look like millimetres; if they are, set length_unit = \"mm\"",
                tp.display()
            ));
        }
    }
    for (p, times, section) in [(&jp, &j.t_ns, "joints"), (&tp, &t.t_ns, "tracker")] {
        let mut d: Vec<i64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        if d.is_empty() {
            continue;
        }
        // The median (the element a sort would put at len/2), in linear time.
        let half = d.len() / 2;
        let med = *d.select_nth_unstable(half).1;
        if med < 1_000 {
            warnings.push(format!(
                "{}: the median sample spacing is {med} ns (faster than 1 MHz): is [{section}] time_unit right?",
                p.display()
            ));
        }
    }
    Ok(warnings)
}

fn check_span(path: &Path, t: &[i64], rows: &[i64], column: &str) -> Result<(), IngestError> {
    let (Some(&first), Some(&last)) = (t.first(), t.last()) else {
        return Ok(());
    };
    if last.saturating_sub(first) <= MAX_SPAN_NS {
        return Ok(());
    }
    let k = t
        .iter()
        .position(|&x| x.saturating_sub(first) > MAX_SPAN_NS)
        .unwrap_or(0);
    let hours = (t[k] as f64 - first as f64) / 3.6e12;
    Err(bad(
        path,
        format!(
            "row {}, column '{column}': this sample is {hours:.3e} h after the first one (row {}); a session may span at most {} h: is the time_unit right, or is that row corrupt?",
            rows.get(k).copied().unwrap_or(0),
            rows.first().copied().unwrap_or(0),
            MAX_SPAN_NS / 3_600_000_000_000
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates() {
        assert!(is_date("2026-12-14"));
        for d in ["2026-13-01", "14/12/2026", "2026-12-1", "", "2026-12-00"] {
            assert!(!is_date(d), "{d}");
        }
    }
}
