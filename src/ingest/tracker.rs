//! Import of the laser-tracker log: T-Mac poses, three-SMR nests, single SMRs.

use super::source::{RowSource, check_time_order, join_values, median, parse_cells};
use super::*;

/// Imports the tracker log (tracker clock and frame).
pub fn ingest_tracker(
    dir: &Path,
    cfg: &TrackerLogConfig,
    quarantine: &mut Vec<QuarantineRow>,
) -> Result<Tracker, IngestError> {
    let path = dir.join(&cfg.path);
    let src = cfg.path.clone();
    let mut rows = RowSource::open(&path, &src)?;
    let ti = rows.column_index(&cfg.time_column, &path)?;
    let value_cols: Vec<String> = match cfg.format {
        TrackerKind::Tmac => {
            if cfg.position.len() != 3 || cfg.quaternion.len() != 4 {
                return Err(IngestError::Config(
                    "[tracker] tmac needs position = [x, y, z] and quaternion = [4 columns]".into(),
                ));
            }
            cfg.position.iter().chain(&cfg.quaternion).cloned().collect()
        }
        TrackerKind::Smr1 => {
            if cfg.position.len() != 3 {
                return Err(IngestError::Config(
                    "[tracker] smr1 needs position = [x, y, z]".into(),
                ));
            }
            cfg.position.clone()
        }
        TrackerKind::Smr3 => {
            if cfg.points.len() != 3 || cfg.points.iter().any(|p| p.len() != 3) {
                return Err(IngestError::Config(
                    "[tracker] smr3 needs points = [[P1 x, y, z], [P2 …], [P3 …]]".into(),
                ));
            }
            cfg.points.iter().flatten().cloned().collect()
        }
    };
    let vi: Vec<usize> = value_cols
        .iter()
        .map(|c| rows.column_index(c, &path))
        .collect::<Result<_, _>>()?;
    let si = match &cfg.status_column {
        Some(c) => Some(rows.column_index(c, &path)?),
        None => None,
    };
    let names_t = [cfg.time_column.clone()];
    let first_of_mine = quarantine.len();
    // Accepted rows, flat: row numbers, times and `width` values per row.
    let width = value_cols.len();
    let (mut acc_rows, mut acc_t, mut acc_v) = (Vec::new(), Vec::new(), Vec::<f64>::new());
    let mut invalid_t_ns = Vec::new();
    let mut invalid_source_row = Vec::new();
    while let Some((row, cells)) = rows.next_row(quarantine)? {
        let row = &row;
        let cells = &cells[..];
        let Some(t) = parse_cells(cells, &[ti], &names_t, &src, *row, quarantine) else {
            continue;
        };
        let t_ns = cfg.time_unit.to_ns(t[0]).round() as i64;
        if let Some(si) = si {
            let ok = cells[si]
                .parse::<i64>()
                .map(|s| cfg.ok_status.contains(&s))
                .unwrap_or(false);
            if !ok {
                quarantine.push(QuarantineRow {
                    source: src.clone(),
                    row: *row,
                    column: cfg.status_column.clone().unwrap_or_default(),
                    reason: "tracker_status",
                    raw: cells.join(","),
                });
                invalid_t_ns.push(t_ns);
                invalid_source_row.push(*row);
                continue;
            }
        }
        let Some(v) = parse_cells(cells, &vi, &value_cols, &src, *row, quarantine) else {
            invalid_t_ns.push(t_ns);
            invalid_source_row.push(*row);
            continue;
        };
        acc_rows.push(*row);
        acc_t.push(t_ns);
        acc_v.extend_from_slice(&v);
    }
    // Times must increase strictly (rows out of order are quarantined, see check_time_order).
    let keep = check_time_order(
        &acc_t,
        &acc_rows,
        &src,
        &cfg.time_column,
        |k| join_values(acc_t[k], &acc_v[k * width..(k + 1) * width]),
        quarantine,
        first_of_mine,
    );
    if keep.iter().any(|k| !k) {
        let kept: Vec<usize> = (0..keep.len()).filter(|&k| keep[k]).collect();
        acc_rows = kept.iter().map(|&k| acc_rows[k]).collect();
        acc_v = kept
            .iter()
            .flat_map(|&k| acc_v[k * width..(k + 1) * width].to_vec())
            .collect();
        acc_t = kept.iter().map(|&k| acc_t[k]).collect();
    }
    let mut out = Tracker {
        invalid_t_ns,
        invalid_source_row,
        ..Tracker::default()
    };
    let to_m = |x: f64| cfg.length_unit.to_m(x);
    let accepted =
        || (0..acc_rows.len()).map(|k| (acc_rows[k], acc_t[k], &acc_v[k * width..(k + 1) * width]));
    match cfg.format {
        TrackerKind::Tmac | TrackerKind::Smr1 => {
            let mut quats = Vec::new();
            for (row, t, v) in accepted() {
                if cfg.format == TrackerKind::Tmac {
                    let q = match cfg.quaternion_order {
                        QuatOrder::Wxyz => [v[3], v[4], v[5], v[6]],
                        QuatOrder::Xyzw => [v[6], v[3], v[4], v[5]],
                    };
                    let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
                    if (norm - 1.0).abs() > 1e-3 {
                        quarantine.push(QuarantineRow {
                            source: src.clone(),
                            row,
                            column: cfg.quaternion.join("/"),
                            reason: "quaternion_norm",
                            raw: join_values(t, v),
                        });
                        continue;
                    }
                    quats.push(q.map(|x| x / norm));
                }
                out.t_ns.push(t);
                out.source_row.push(row);
                out.pos_m.push(Vector3::new(to_m(v[0]), to_m(v[1]), to_m(v[2])));
            }
            if cfg.format == TrackerKind::Tmac {
                out.quat_wxyz = Some(quats);
            }
        }
        TrackerKind::Smr3 => {
            let pts: Vec<[Vector3<f64>; 3]> = accepted()
                .map(|(_, _, v)| {
                    [
                        Vector3::new(to_m(v[0]), to_m(v[1]), to_m(v[2])),
                        Vector3::new(to_m(v[3]), to_m(v[4]), to_m(v[5])),
                        Vector3::new(to_m(v[6]), to_m(v[7]), to_m(v[8])),
                    ]
                })
                .collect();
            let dist =
                |p: &[Vector3<f64>; 3]| [(p[0] - p[1]).norm(), (p[0] - p[2]).norm(), (p[1] - p[2]).norm()];
            let mut med = [0.0; 3];
            for (k, m) in med.iter_mut().enumerate() {
                let mut v: Vec<f64> = pts.iter().map(|p| dist(p)[k]).collect();
                *m = median(&mut v);
            }
            let mut quats = Vec::new();
            for ((row, t, v), p) in accepted().zip(&pts) {
                let d = dist(p);
                let worst = (0..3).map(|k| (d[k] - med[k]).abs()).fold(0.0, f64::max);
                let frame = crate::geometry::frame_of_three_points(&p[0], &p[1], &p[2]);
                match frame {
                    Some(f) if worst <= cfg.nest_tolerance_m => {
                        out.t_ns.push(t);
                        out.source_row.push(row);
                        out.pos_m.push(f.trans);
                        quats.push(f.quat_wxyz());
                    }
                    _ => quarantine.push(QuarantineRow {
                        source: src.clone(),
                        row,
                        column: "P1/P2/P3".into(),
                        reason: "nest_shape",
                        raw: join_values(t, v),
                    }),
                }
            }
            out.quat_wxyz = Some(quats);
        }
    }
    if out.t_ns.len() < 2 {
        return Err(super::source::too_few(
            &path,
            "tracker",
            out.t_ns.len(),
            quarantine,
            &src,
            "",
        ));
    }
    let rejected_nest = quarantine
        .iter()
        .filter(|q| q.reason == "nest_shape" && q.source == src)
        .count();
    if cfg.format == TrackerKind::Smr3 && rejected_nest * 2 > out.t_ns.len() + rejected_nest {
        return Err(IngestError::Unusable {
            path: path.display().to_string(),
            message: format!(
                "{rejected_nest} samples have a deformed SMR nest (inter-point distances off by more than {} m): a bent or swapped nest",
                cfg.nest_tolerance_m
            ),
        });
    }
    Ok(out)
}
