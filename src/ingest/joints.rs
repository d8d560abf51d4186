//! Import of the controller joint log.

use super::cells::{Cells, first_non_finite, parse_cells_into};
use super::source::{RowSource, Rows, check_time_order, join_values, push};
use super::*;

/// The joint log's samples as its rows pass the checks after parsing.
struct Accept<'a> {
    cfg: &'a JointLogConfig,
    limits: &'a [(f64, f64)],
    src: &'a str,
    out: Joints,
    /// Rows that repeated the reading before them (`drop_repeats`).
    repeats: usize,
}

impl Accept<'_> {
    /// A parsed row (time `t_ns`, joint values `q` in the log's unit; `raw`: its text for the
    /// quarantine): converted to SI and checked against the limits; kept unless it repeats
    /// the last reading and repeats are dropped.
    fn row(
        &mut self,
        row: i64,
        t_ns: i64,
        q: &mut [f64],
        raw: impl FnOnce() -> String,
        quarantine: &mut Vec<QuarantineRow>,
    ) {
        if let Some((j, reason)) = to_radians_checked(self.cfg.angle_unit, self.limits, q) {
            quarantine.push(QuarantineRow {
                source: self.src.to_string(),
                row,
                column: self.cfg.columns[j].clone(),
                reason,
                raw: raw(),
            });
            return;
        }
        if self.cfg.drop_repeats && repeats_last(&self.out, q) {
            self.repeats += 1;
            return;
        }
        self.out.t_ns.push(t_ns);
        self.out.source_row.push(row);
        for (c, &v) in self.out.q.iter_mut().zip(q.iter()) {
            c.push(v);
        }
    }
}

/// Imports the joint log. Joint limits (rad / m) come from the model.
pub fn ingest_joints(
    dir: &Path,
    cfg: &JointLogConfig,
    limits: &[(f64, f64)],
    quarantine: &mut Vec<QuarantineRow>,
) -> Result<Joints, IngestError> {
    ingest_joints_fed(dir, cfg, limits, quarantine, None)
}

/// [`ingest_joints`], a bag topic's messages coming from a shared reader (`feed`).
pub(super) fn ingest_joints_fed(
    dir: &Path,
    cfg: &JointLogConfig,
    limits: &[(f64, f64)],
    quarantine: &mut Vec<QuarantineRow>,
    feed: Option<super::bag::rows::Feed>,
) -> Result<Joints, IngestError> {
    read_joints(dir, cfg, limits, quarantine, feed, false)
}

/// [`ingest_joints_fed`], a bag topic's rows read one by one (`row_by_row`) or a run at a
/// time.
pub(super) fn read_joints(
    dir: &Path,
    cfg: &JointLogConfig,
    limits: &[(f64, f64)],
    quarantine: &mut Vec<QuarantineRow>,
    feed: Option<super::bag::rows::Feed>,
    row_by_row: bool,
) -> Result<Joints, IngestError> {
    let spec = super::bag_section::joint_spec(cfg);
    let cfg = &*super::bag_section::joint_view(cfg);
    let path = dir.join(&cfg.path);
    let src = cfg.source_name();
    if cfg.columns.len() != limits.len() {
        return Err(IngestError::Config(format!(
            "[joints] columns lists {} joints but the model has {}",
            cfg.columns.len(),
            limits.len()
        )));
    }
    let mut rows = RowSource::open_log(&path, &src, spec, feed)?.row_by_row(row_by_row);
    let ti = rows.column_index(&cfg.time_column, &path)?;
    let qi: Vec<usize> = cfg
        .columns
        .iter()
        .map(|c| rows.column_index(c, &path))
        .collect::<Result<_, _>>()?;
    let n = cfg.columns.len();
    let mut acc = Accept {
        cfg,
        limits,
        src: &src,
        out: Joints {
            q: vec![Vec::new(); n],
            ..Joints::default()
        },
        repeats: 0,
    };
    let first_of_mine = quarantine.len();
    let names_t = [cfg.time_column.clone()];
    let (mut t, mut q) = (Vec::with_capacity(1), Vec::with_capacity(n));
    while let Some(rows) = rows.next_rows(quarantine)? {
        match rows {
            Rows::One(row, cells) => {
                let cells = &cells;
                if !parse_cells_into(cells, &[ti], &names_t, &src, row, quarantine, &mut t) {
                    continue;
                }
                if !parse_cells_into(cells, &qi, &cfg.columns, &src, row, quarantine, &mut q) {
                    continue;
                }
                let t_ns = cells
                    .time_ns()
                    .unwrap_or_else(|| cfg.time_unit.to_ns(t[0]).round() as i64);
                acc.row(row, t_ns, &mut q, || cells.join(","), quarantine);
            }
            // A bag's run: the values are numbers, the time exact; what parse_cells_into
            // checks of numbers (finite), checked here in one loop over the run.
            Rows::Run(run) => run.each(quarantine, |quarantine, row, t_ns, v| {
                let cells = || Cells::nums(v, t_ns);
                let cols =
                    std::iter::once((ti, &cfg.time_column)).chain(qi.iter().copied().zip(&cfg.columns));
                if let Some(name) = first_non_finite(v, cols) {
                    push(
                        quarantine,
                        &src,
                        row,
                        name.clone(),
                        "non_finite",
                        cells().join(","),
                    );
                    return;
                }
                q.clear();
                q.extend(qi.iter().map(|&i| v.get(i).copied().unwrap_or(f64::NAN)));
                acc.row(row, t_ns, &mut q, || cells().join(","), quarantine);
            }),
        }
    }
    let Accept { mut out, repeats, .. } = acc;
    keep_increasing(&mut out, &src, &cfg.time_column, quarantine, first_of_mine);
    if repeats > 0 {
        tracing::info!(
            "{src}: {repeats} rows repeat the reading before them ([joints] drop_repeats): {} readings kept",
            out.t_ns.len()
        );
    }
    if out.t_ns.len() < 2 {
        return Err(too_few_joint_samples(&path, &src, out.t_ns.len(), quarantine));
    }
    Ok(out)
}

/// Keeps the samples whose times increase strictly (the others quarantined, see
/// [`check_time_order`]).
fn keep_increasing(
    out: &mut Joints,
    src: &str,
    time_column: &str,
    quarantine: &mut Vec<QuarantineRow>,
    first_of_mine: usize,
) {
    let keep = check_time_order(
        &out.t_ns,
        &out.source_row,
        src,
        time_column,
        |k| join_values(out.t_ns[k], &out.q.iter().map(|c| c[k]).collect::<Vec<_>>()),
        quarantine,
        first_of_mine,
    );
    if keep.iter().all(|&k| k) {
        return;
    }
    fn mask<T>(v: &mut Vec<T>, keep: &[bool]) {
        let mut it = keep.iter();
        v.retain(|_| *it.next().unwrap_or(&false));
    }
    mask(&mut out.t_ns, &keep);
    mask(&mut out.source_row, &keep);
    out.q.iter_mut().for_each(|c| mask(c, &keep));
}

/// Whether `q` is the last kept reading again, every joint bit for bit.
fn repeats_last(out: &Joints, q: &[f64]) -> bool {
    !out.t_ns.is_empty()
        && out
            .q
            .iter()
            .zip(q)
            .all(|(c, v)| c.last().is_some_and(|l| l.to_bits() == v.to_bits()))
}

/// Converts a row's joint values to SI in place; the first value that is out of its limits
/// (or, declared rad, beyond ±2π: almost surely degrees) is returned with its reason.
fn to_radians_checked(
    unit: AngleUnit,
    limits: &[(f64, f64)],
    q: &mut [f64],
) -> Option<(usize, &'static str)> {
    let mut bad = None;
    for (j, v) in q.iter_mut().enumerate() {
        let r = match unit {
            AngleUnit::Deg => v.to_radians(),
            AngleUnit::Rad => *v,
        };
        if bad.is_none() {
            if unit == AngleUnit::Rad && v.abs() > std::f64::consts::TAU {
                bad = Some((j, "wrong_unit"));
            } else if r < limits[j].0 || r > limits[j].1 {
                bad = Some((j, "joint_limit"));
            }
        }
        *v = r;
    }
    bad
}

/// Too few joint samples kept: the error, with the degrees hint when rows were rejected as
/// radians beyond ±2π.
fn too_few_joint_samples(path: &Path, src: &str, kept: usize, quarantine: &[QuarantineRow]) -> IngestError {
    let wrong_unit = quarantine
        .iter()
        .filter(|r| r.reason == "wrong_unit" && r.source == src)
        .count();
    let hint = if wrong_unit > 0 {
        format!(
            " ({wrong_unit} rows have angles beyond ±2π though [joints] angle_unit = \"rad\": if the log is in degrees, set angle_unit = \"deg\")"
        )
    } else {
        String::new()
    };
    super::source::too_few(path, "joint", kept, quarantine, src, &hint)
}
