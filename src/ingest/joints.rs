//! Import of the controller joint log.

use super::source::{RowSource, check_time_order, join_values, parse_cells_into};
use super::*;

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
    let mut rows = RowSource::open_log(&path, &src, spec, feed)?;
    let ti = rows.column_index(&cfg.time_column, &path)?;
    let qi: Vec<usize> = cfg
        .columns
        .iter()
        .map(|c| rows.column_index(c, &path))
        .collect::<Result<_, _>>()?;
    let n = cfg.columns.len();
    let mut out = Joints {
        q: vec![Vec::new(); n],
        ..Joints::default()
    };
    let first_of_mine = quarantine.len();
    let names_t = [cfg.time_column.clone()];
    let (mut t, mut q) = (Vec::with_capacity(1), Vec::with_capacity(n));
    let mut repeats = 0usize;
    while let Some((row, cells)) = rows.next_row(quarantine)? {
        let row = &row;
        let cells = &cells;
        if !parse_cells_into(cells, &[ti], &names_t, &src, *row, quarantine, &mut t) {
            continue;
        }
        if !parse_cells_into(cells, &qi, &cfg.columns, &src, *row, quarantine, &mut q) {
            continue;
        }
        let t_ns = cells
            .time_ns()
            .unwrap_or_else(|| cfg.time_unit.to_ns(t[0]).round() as i64);
        let bad = to_radians_checked(cfg.angle_unit, limits, &mut q);
        if let Some((j, reason)) = bad {
            quarantine.push(QuarantineRow {
                source: src.clone(),
                row: *row,
                column: cfg.columns[j].clone(),
                reason,
                raw: cells.join(","),
            });
            continue;
        }
        if cfg.drop_repeats && repeats_last(&out, &q) {
            repeats += 1;
            continue;
        }
        out.t_ns.push(t_ns);
        out.source_row.push(*row);
        for (j, &v) in q.iter().enumerate() {
            out.q[j].push(v);
        }
    }
    let keep = check_time_order(
        &out.t_ns,
        &out.source_row,
        &src,
        &cfg.time_column,
        |k| join_values(out.t_ns[k], &out.q.iter().map(|c| c[k]).collect::<Vec<_>>()),
        quarantine,
        first_of_mine,
    );
    if keep.iter().any(|k| !k) {
        fn mask<T>(v: &mut Vec<T>, keep: &[bool]) {
            let mut it = keep.iter();
            v.retain(|_| *it.next().unwrap_or(&false));
        }
        mask(&mut out.t_ns, &keep);
        mask(&mut out.source_row, &keep);
        out.q.iter_mut().for_each(|c| mask(c, &keep));
    }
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
