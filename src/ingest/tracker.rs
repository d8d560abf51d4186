//! Import of the laser-tracker / motion-capture log, one function per step and format:
//! the value columns of the format, reading and checking rows, then building the samples
//! of a T-Mac (6D), a single SMR, a three-SMR nest (nest frame and its three points) or
//! motion-capture markers (k points, each possibly missing).

use super::cells::{Cells, first_non_finite, parse_cells, parse_cells_into};
use super::source::{RowSource, Rows, check_time_order, join_values, median, push};
use super::*;

/// The value columns of the format, in order (3 per point, +4 for a T-Mac quaternion).
fn value_columns(cfg: &TrackerLogConfig) -> Result<Vec<String>, IngestError> {
    let groups = |g: &[Vec<String>], what: &str, n: Option<usize>| -> Result<Vec<String>, IngestError> {
        if g.is_empty() || n.is_some_and(|n| g.len() != n) || g.iter().any(|p| p.len() != 3) {
            return Err(IngestError::Config(what.into()));
        }
        Ok(g.iter().flatten().cloned().collect())
    };
    match cfg.format {
        Sensor::Tmac => {
            if cfg.position.len() != 3 || cfg.quaternion.len() != 4 {
                return Err(IngestError::Config(
                    "[tracker] tmac needs position = [x, y, z] and quaternion = [4 columns]".into(),
                ));
            }
            Ok(cfg.position.iter().chain(&cfg.quaternion).cloned().collect())
        }
        Sensor::Smr1 => {
            if cfg.position.len() != 3 {
                return Err(IngestError::Config(
                    "[tracker] smr1 needs position = [x, y, z]".into(),
                ));
            }
            Ok(cfg.position.clone())
        }
        Sensor::Smr3 => groups(
            &cfg.points,
            "[tracker] smr3 needs points = [[P1 x, y, z], [P2 …], [P3 …]]",
            Some(3),
        ),
        Sensor::Markers => groups(
            &cfg.markers,
            "[tracker] markers needs markers = [[M1 x, y, z], [M2 …], …] (one x, y, z group per marker)",
            None,
        ),
    }
}

/// Rows that passed the checks: row numbers, times and `width` values each (NaN for a
/// marker not seen), and the times of samples the tracker flagged invalid.
#[derive(Default)]
struct Accepted {
    rows: Vec<i64>,
    t: Vec<i64>,
    v: Vec<f64>,
    width: usize,
    invalid_t_ns: Vec<i64>,
    invalid_source_row: Vec<i64>,
    /// A T-Mac's rows' poses, made as the rows are read (while a bag's other threads are
    /// still reading, not after): see [`tmac`].
    poses: Poses,
}

/// Each row's [`tmac_pose`]: the position and unit quaternion, or not (`norm_ok` false, zeros).
#[derive(Default)]
struct Poses {
    pos: Vec<Vector3<f64>>,
    quat: Vec<[f64; 4]>,
    norm_ok: Vec<bool>,
    /// Rows whose quaternion's norm is off.
    norm_bad: usize,
}

impl Accepted {
    /// A row that passed the checks (`v`: its `width` values in the log's units).
    fn push(&mut self, cfg: &TrackerLogConfig, row: i64, t: i64, v: &[f64]) {
        self.rows.push(row);
        self.t.push(t);
        self.v.extend_from_slice(v);
        if cfg.format == Sensor::Tmac {
            let p = &mut self.poses;
            let pose = tmac_pose(cfg, v);
            p.norm_ok.push(pose.is_some());
            p.norm_bad += usize::from(pose.is_none());
            let (pos, quat) = pose.unwrap_or((Vector3::zeros(), [0.0; 4]));
            p.pos.push(pos);
            p.quat.push(quat);
        }
    }

    /// Keeps the rows of `kept` (indices, increasing) only.
    fn keep(&mut self, kept: &[usize]) {
        let w = self.width;
        self.rows = kept.iter().map(|&k| self.rows[k]).collect();
        self.v = kept
            .iter()
            .flat_map(|&k| self.v[k * w..(k + 1) * w].to_vec())
            .collect();
        self.t = kept.iter().map(|&k| self.t[k]).collect();
        let p = &mut self.poses;
        if !p.pos.is_empty() {
            p.pos = kept.iter().map(|&k| p.pos[k]).collect();
            p.quat = kept.iter().map(|&k| p.quat[k]).collect();
            p.norm_ok = kept.iter().map(|&k| p.norm_ok[k]).collect();
            p.norm_bad = p.norm_ok.iter().filter(|ok| !**ok).count();
        }
    }

    fn iter(&self) -> impl Iterator<Item = (i64, i64, &[f64])> {
        (0..self.rows.len()).map(|k| {
            (
                self.rows[k],
                self.t[k],
                &self.v[k * self.width..(k + 1) * self.width],
            )
        })
    }
}

/// Parses the value cells of a marker row: a group of three empty cells is a marker not
/// seen (NaN); otherwise every cell must parse. None (row quarantined) on a bad cell.
fn parse_marker_cells(
    cells: &Cells,
    idx: &[usize],
    names: &[String],
    src: &str,
    row: i64,
    quarantine: &mut Vec<QuarantineRow>,
) -> Option<Vec<f64>> {
    let mut out = Vec::with_capacity(idx.len());
    for (gi, gn) in idx.chunks(3).zip(names.chunks(3)) {
        if gi.iter().all(|&i| cells[i].is_empty()) {
            out.extend([f64::NAN; 3]);
            continue;
        }
        out.extend(parse_cells(cells, gi, gn, src, row, quarantine)?);
    }
    Some(out)
}

/// Reads the log: times, status, values, time order; quarantines what fails.
fn read_rows(
    path: &Path,
    cfg: &TrackerLogConfig,
    value_cols: &[String],
    quarantine: &mut Vec<QuarantineRow>,
    feed: Option<super::bag::rows::Feed>,
    row_by_row: bool,
) -> Result<Accepted, IngestError> {
    let src = cfg.source_name();
    let spec = super::bag_section::tracker_spec(cfg);
    let mut rows = RowSource::open_log(path, &src, spec, feed)?.row_by_row(row_by_row);
    let ti = rows.column_index(&cfg.time_column, path)?;
    let vi: Vec<usize> = value_cols
        .iter()
        .map(|c| rows.column_index(c, path))
        .collect::<Result<_, _>>()?;
    let si = match &cfg.status_column {
        Some(c) => Some(rows.column_index(c, path)?),
        None => None,
    };
    let names_t = [cfg.time_column.clone()];
    let first_of_mine = quarantine.len();
    let mut acc = Accepted {
        width: value_cols.len(),
        ..Accepted::default()
    };
    let (mut t, mut buf) = (Vec::with_capacity(1), Vec::with_capacity(vi.len()));
    // A row's checks, from its cells on.
    let mut one = |row: i64, cells: &Cells, quarantine: &mut Vec<QuarantineRow>, acc: &mut Accepted| {
        if !parse_cells_into(cells, &[ti], &names_t, &src, row, quarantine, &mut t) {
            return;
        }
        let t_ns = cells
            .time_ns()
            .unwrap_or_else(|| cfg.time_unit.to_ns(t[0]).round() as i64);
        if let Some(si) = si {
            let ok = cells[si]
                .parse::<i64>()
                .map(|s| cfg.ok_status.contains(&s))
                .unwrap_or(false);
            if !ok {
                quarantine.push(QuarantineRow {
                    source: src.clone(),
                    row,
                    column: cfg.status_column.clone().unwrap_or_default(),
                    reason: "tracker_status",
                    raw: cells.join(","),
                });
                acc.invalid_t_ns.push(t_ns);
                acc.invalid_source_row.push(row);
                return;
            }
        }
        let parsed = match cfg.format {
            Sensor::Markers => parse_marker_cells(cells, &vi, value_cols, &src, row, quarantine)
                .map(|v| buf = v)
                .is_some(),
            _ => parse_cells_into(cells, &vi, value_cols, &src, row, quarantine, &mut buf),
        };
        if !parsed {
            acc.invalid_t_ns.push(t_ns);
            acc.invalid_source_row.push(row);
            return;
        }
        acc.push(cfg, row, t_ns, &buf);
    };
    // A bag's runs of plain 6D poses or points (no status column): what the checks do to
    // numbers (finite), checked in one loop over the run.
    let plain = si.is_none() && cfg.format != Sensor::Markers;
    let mut vals = Vec::with_capacity(vi.len());
    while let Some(next) = rows.next_rows(quarantine)? {
        match next {
            Rows::One(row, cells) => one(row, &cells, quarantine, &mut acc),
            Rows::Run(run) => run.each(quarantine, |quarantine, row, t_ns, v| {
                if !plain {
                    return one(row, &Cells::nums(v, t_ns), quarantine, &mut acc);
                }
                let raw = || Cells::nums(v, t_ns).join(",");
                if let Some(name) = first_non_finite(v, [(ti, &cfg.time_column)]) {
                    return push(quarantine, &src, row, name.clone(), "non_finite", raw());
                }
                if let Some(name) = first_non_finite(v, vi.iter().copied().zip(value_cols)) {
                    push(quarantine, &src, row, name.clone(), "non_finite", raw());
                    acc.invalid_t_ns.push(t_ns);
                    acc.invalid_source_row.push(row);
                    return;
                }
                vals.clear();
                vals.extend(vi.iter().map(|&i| v.get(i).copied().unwrap_or(f64::NAN)));
                acc.push(cfg, row, t_ns, &vals);
            }),
        }
    }
    // Times must increase strictly (rows out of order are quarantined, see check_time_order).
    let w = acc.width;
    let keep = check_time_order(
        &acc.t,
        &acc.rows,
        &src,
        &cfg.time_column,
        |k| join_values(acc.t[k], &acc.v[k * w..(k + 1) * w]),
        quarantine,
        first_of_mine,
    );
    if keep.iter().any(|k| !k) {
        let kept: Vec<usize> = (0..keep.len()).filter(|&k| keep[k]).collect();
        acc.keep(&kept);
    }
    Ok(acc)
}

fn point(cfg: &TrackerLogConfig, v: &[f64]) -> Vector3<f64> {
    let to_m = |x: f64| cfg.length_unit.to_m(x);
    Vector3::new(to_m(v[0]), to_m(v[1]), to_m(v[2]))
}

/// A T-Mac row's pose from its values (x, y, z, then the quaternion in the section's
/// `quaternion_order`): the position (m) and the unit quaternion q/|q| (w, x, y, z); None
/// when |q| is off 1 by more than 1e-3.
fn tmac_pose(cfg: &TrackerLogConfig, v: &[f64]) -> Option<(Vector3<f64>, [f64; 4])> {
    let q = match cfg.quaternion_order {
        QuatOrder::Wxyz => [v[3], v[4], v[5], v[6]],
        QuatOrder::Xyzw => [v[6], v[3], v[4], v[5]],
    };
    let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if (norm - 1.0).abs() > 1e-3 {
        return None;
    }
    Some((point(cfg, v), q.map(|x| x / norm)))
}

/// T-Mac: position and unit quaternion (a norm off by more than 1e-3 is quarantined), from the
/// poses made as the rows were read — moved, when every quaternion is fine.
fn tmac(cfg: &TrackerLogConfig, acc: &mut Accepted, out: &mut Tracker, quarantine: &mut Vec<QuarantineRow>) {
    let p = std::mem::take(&mut acc.poses);
    if p.norm_bad == 0 {
        out.t_ns = std::mem::take(&mut acc.t);
        out.source_row = std::mem::take(&mut acc.rows);
        out.pos_m = p.pos;
        out.quat_wxyz = Some(p.quat);
        return;
    }
    let mut quats = Vec::new();
    for (k, (row, t, v)) in acc.iter().enumerate() {
        if !p.norm_ok[k] {
            quarantine.push(QuarantineRow {
                source: cfg.source_name(),
                row,
                column: cfg.quaternion.join("/"),
                reason: "quaternion_norm",
                raw: join_values(t, v),
            });
            continue;
        }
        quats.push(p.quat[k]);
        out.t_ns.push(t);
        out.source_row.push(row);
        out.pos_m.push(p.pos[k]);
    }
    out.quat_wxyz = Some(quats);
}

/// One SMR: its position, also as point 1.
fn smr1(cfg: &TrackerLogConfig, acc: &Accepted, out: &mut Tracker) {
    let mut pts = TrackerPoints::default();
    for (row, t, v) in acc.iter() {
        out.t_ns.push(t);
        out.source_row.push(row);
        out.pos_m.push(point(cfg, v));
        pts.push(t, 1, point(cfg, v), row);
    }
    out.points = Some(pts);
}

/// Three SMRs on a nest: the nest frame (origin P1, x towards P2, P3 in the xy-plane) and
/// the three points; a sample whose inter-point distances are off their medians by more
/// than `nest_tolerance_m` is quarantined (`nest_shape`).
fn smr3(cfg: &TrackerLogConfig, acc: &Accepted, out: &mut Tracker, quarantine: &mut Vec<QuarantineRow>) {
    let pts: Vec<[Vector3<f64>; 3]> = acc
        .iter()
        .map(|(_, _, v)| [point(cfg, &v[0..3]), point(cfg, &v[3..6]), point(cfg, &v[6..9])])
        .collect();
    let dist = |p: &[Vector3<f64>; 3]| [(p[0] - p[1]).norm(), (p[0] - p[2]).norm(), (p[1] - p[2]).norm()];
    let mut med = [0.0; 3];
    for (k, m) in med.iter_mut().enumerate() {
        let mut v: Vec<f64> = pts.iter().map(|p| dist(p)[k]).collect();
        *m = median(&mut v);
    }
    let (mut quats, mut points) = (Vec::new(), TrackerPoints::default());
    for ((row, t, v), p) in acc.iter().zip(&pts) {
        let d = dist(p);
        let worst = (0..3).map(|k| (d[k] - med[k]).abs()).fold(0.0, f64::max);
        match crate::geometry::frame_of_three_points(&p[0], &p[1], &p[2]) {
            Some(f) if worst <= cfg.nest_tolerance_m => {
                out.t_ns.push(t);
                out.source_row.push(row);
                out.pos_m.push(f.trans);
                quats.push(f.quat_wxyz());
                for (j, x) in p.iter().enumerate() {
                    points.push(t, j as i64 + 1, *x, row);
                }
            }
            _ => quarantine.push(QuarantineRow {
                source: cfg.source_name(),
                row,
                column: "P1/P2/P3".into(),
                reason: "nest_shape",
                raw: join_values(t, v),
            }),
        }
    }
    out.quat_wxyz = Some(quats);
    out.points = Some(points);
}

/// Motion-capture markers: every marker seen is a point; the `tracker` position of a sample
/// is the centroid of the markers, for samples that saw all of them (a centroid of fewer
/// would jump). A sample that saw none is quarantined (`markers_missing`).
fn markers(cfg: &TrackerLogConfig, acc: &Accepted, out: &mut Tracker, quarantine: &mut Vec<QuarantineRow>) {
    let k = acc.width / 3;
    let mut points = TrackerPoints::default();
    for (row, t, v) in acc.iter() {
        let seen: Vec<Option<Vector3<f64>>> = (0..k)
            .map(|j| (!v[3 * j].is_nan()).then(|| point(cfg, &v[3 * j..3 * j + 3])))
            .collect();
        if seen.iter().all(|x| x.is_none()) {
            quarantine.push(QuarantineRow {
                source: cfg.source_name(),
                row,
                column: "markers".into(),
                reason: "markers_missing",
                raw: join_values(t, &[]),
            });
            continue;
        }
        for (j, x) in seen.iter().enumerate() {
            if let Some(x) = x {
                points.push(t, j as i64 + 1, *x, row);
            }
        }
        if seen.iter().all(|x| x.is_some()) {
            out.t_ns.push(t);
            out.source_row.push(row);
            out.pos_m
                .push(seen.iter().flatten().sum::<Vector3<f64>>() / k as f64);
        }
    }
    out.points = Some(points);
}

/// Too few valid samples, or a nest deformed in most samples: the log is unusable.
fn check_usable(
    path: &Path,
    cfg: &TrackerLogConfig,
    out: &Tracker,
    quarantine: &[QuarantineRow],
) -> Result<(), IngestError> {
    if out.t_ns.len() < 2 {
        return Err(super::source::too_few(
            path,
            "tracker",
            out.t_ns.len(),
            quarantine,
            &cfg.source_name(),
            "",
        ));
    }
    let rejected_nest = quarantine
        .iter()
        .filter(|q| q.reason == "nest_shape" && q.source == cfg.source_name())
        .count();
    if cfg.format == Sensor::Smr3 && rejected_nest * 2 > out.t_ns.len() + rejected_nest {
        return Err(IngestError::Unusable {
            path: path.display().to_string(),
            message: format!(
                "{rejected_nest} samples have a deformed SMR nest (inter-point distances off by more than {} m): a bent or swapped nest",
                cfg.nest_tolerance_m
            ),
        });
    }
    Ok(())
}

/// Imports the tracker log (tracker clock and frame).
pub fn ingest_tracker(
    dir: &Path,
    cfg: &TrackerLogConfig,
    quarantine: &mut Vec<QuarantineRow>,
) -> Result<Tracker, IngestError> {
    ingest_tracker_fed(dir, cfg, quarantine, None)
}

/// [`ingest_tracker`], a bag topic's messages coming from a shared reader (`feed`).
pub(super) fn ingest_tracker_fed(
    dir: &Path,
    cfg: &TrackerLogConfig,
    quarantine: &mut Vec<QuarantineRow>,
    feed: Option<super::bag::rows::Feed>,
) -> Result<Tracker, IngestError> {
    read_tracker(dir, cfg, quarantine, feed, false)
}

/// [`ingest_tracker_fed`], a bag topic's rows read one by one (`row_by_row`) or a run at a
/// time.
pub(super) fn read_tracker(
    dir: &Path,
    cfg: &TrackerLogConfig,
    quarantine: &mut Vec<QuarantineRow>,
    feed: Option<super::bag::rows::Feed>,
    row_by_row: bool,
) -> Result<Tracker, IngestError> {
    let cfg = &*super::bag_section::tracker_view(cfg);
    let path = dir.join(&cfg.path);
    let value_cols = value_columns(cfg)?;
    let mut acc = read_rows(&path, cfg, &value_cols, quarantine, feed, row_by_row)?;
    let mut out = Tracker {
        invalid_t_ns: std::mem::take(&mut acc.invalid_t_ns),
        invalid_source_row: std::mem::take(&mut acc.invalid_source_row),
        ..Tracker::default()
    };
    match cfg.format {
        Sensor::Tmac => tmac(cfg, &mut acc, &mut out, quarantine),
        Sensor::Smr1 => smr1(cfg, &acc, &mut out),
        Sensor::Smr3 => smr3(cfg, &acc, &mut out, quarantine),
        Sensor::Markers => markers(cfg, &acc, &mut out, quarantine),
    }
    check_usable(&path, cfg, &out, quarantine)?;
    Ok(out)
}
