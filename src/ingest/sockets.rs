//! Socket-fixture sessions (issue 38): a `[sockets]` section in `session.toml` names the
//! recording in one of two shapes —
//!
//! 1. `files = "{fixture}/{socket}.csv"`: one CSV per socket, the fixture position from the
//!    folder and the socket from the file name (the layout the MUKCa recorder writes:
//!    `front/hole_0.csv`, `left/hole_1.csv`, …), one row per configuration, the joint angles
//!    in chain order, header-less unless `header = true`;
//! 2. `table = "configs.csv"` (CSV or Parquet with a header): the `joints` columns plus
//!    `fixture` and `socket` columns and optionally `mount`;
//! 3. `log = { … }` (a raw joint log — CSV, Parquet or a ROS 2 bag, as `[joints]` of a
//!    tracker session declares it) and `events = "events.csv"`: time spans
//!    (`t_start_s`, `t_end_s`, on the log's clock) with the `fixture` and `socket` (and
//!    optionally the mount) the ball was in; every dwell of the arm (the poses stage's
//!    windows: joints still for 0.5 s) inside a span is one configuration, its joints the
//!    mean over the dwell.
//!
//! — with the fixture's known distance between neighbouring sockets (`distance_mm`, one
//! for every fixture, or `distances_mm` per fixture; ± `distance_sigma_mm`), the mounts
//! (`mounts = { "left/hole_1" = "second", "right" = "second" }`: the ball or fixture
//! re-attached; a key is a fixture or fixture/socket) and the fixtures held out for
//! verification (`holdout`). Rows are converted to SI and checked (joint count, finite
//! numbers, joint limits, the same configuration twice, sockets with fewer than three
//! configurations); rejected rows go to the quarantine with a reason. A file that cannot be
//! read as declared (a header where none is declared or none where one is, degrees in a
//! radian file) is an error naming the file, the row and what to set.

use super::cells::parse_cells;
pub use super::config::SocketsConfig;
use super::pattern::{Matched, matching_files};
use super::source::RowSource;
use super::{AngleUnit, IngestError, QuarantineRow};
use crate::measurement::sockets::{Config, Distance, Socket, SocketSet};
use crate::model::{JointKind, Model};
use std::collections::BTreeMap;
use std::path::Path;

/// The first mount's name.
pub const FIRST_MOUNT: &str = "1";

/// A socket recording read from a session: the configurations and where each came from.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SocketRecording {
    pub set: SocketSet,
    /// (file, 1-based data row) of every configuration.
    pub origin: Vec<(String, i64)>,
}

/// One configuration as read, before the sockets are numbered.
struct Row {
    fixture: String,
    socket: String,
    mount: Option<String>,
    q: Vec<f64>,
    file: String,
    row: i64,
    raw: String,
    /// Already in SI (a joint log converts its own units).
    si: bool,
}

fn quarantine(file: &str, row: i64, column: &str, reason: &'static str, raw: &str) -> QuarantineRow {
    QuarantineRow {
        source: file.to_string(),
        row,
        column: column.to_string(),
        reason,
        raw: raw.to_string(),
    }
}

/// Reads one per-socket file (shape 1): every row one configuration.
fn read_socket_file(
    dir: &Path,
    m: &Matched,
    cfg: &SocketsConfig,
    n: usize,
    q: &mut Vec<QuarantineRow>,
) -> Result<Vec<Row>, IngestError> {
    let path = dir.join(&m.rel);
    let text = crate::textfile::read_text(&path, "socket recording").map_err(|e| IngestError::Io {
        path: m.rel.clone(),
        message: e.to_string(),
    })?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .peekable();
    let split = |l: &str| -> Vec<String> {
        l.split(|c: char| c == ',' || c == ';' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .map(str::to_string)
            .collect()
    };
    let numeric = |cells: &[String]| cells.iter().all(|c| c.parse::<f64>().is_ok());
    let mut columns: Option<Vec<usize>> = None;
    if let Some((_, first)) = lines.peek() {
        let cells = split(first);
        match (cfg.header, numeric(&cells)) {
            (false, false) => {
                return Err(IngestError::Unusable {
                    path: m.rel.clone(),
                    message: format!(
                        "row 1 is not numbers ({first}): it looks like a header, and [sockets] declares the files header-less; set header = true (and joints = [...] to name the joint columns)"
                    ),
                });
            }
            (true, true) => {
                return Err(IngestError::Unusable {
                    path: m.rel.clone(),
                    message: format!(
                        "row 1 is numbers ({first}) but [sockets] declares a header row; set header = false"
                    ),
                });
            }
            (true, false) => {
                if cfg.joints.len() != n {
                    return Err(IngestError::Config(format!(
                        "[sockets] header = true needs joints = [...] with the model's {n} joint columns in chain order"
                    )));
                }
                let idx = cfg
                    .joints
                    .iter()
                    .map(|j| {
                        cells
                            .iter()
                            .position(|c| c == j)
                            .ok_or_else(|| IngestError::MissingColumn {
                                path: m.rel.clone(),
                                column: j.clone(),
                                found: cells.join(", "),
                            })
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                columns = Some(idx);
                lines.next();
            }
            (false, true) => {}
        }
    }
    let header_rows = usize::from(columns.is_some());
    let mut out = Vec::new();
    for (line_no, line) in lines {
        let row = (line_no + 1 - header_rows) as i64;
        let cells = split(line);
        let values: Vec<&String> = match &columns {
            Some(idx) => idx.iter().filter_map(|&i| cells.get(i)).collect(),
            None => cells.iter().collect(),
        };
        if values.len() != n || (columns.is_none() && cells.len() != n) {
            q.push(quarantine(
                &m.rel,
                row,
                "",
                "joint_count",
                &format!("{line} ({} values, the model has {n} joints)", cells.len()),
            ));
            continue;
        }
        let Some(v) = values
            .iter()
            .map(|c| c.parse::<f64>().ok().filter(|x| x.is_finite()))
            .collect::<Option<Vec<f64>>>()
        else {
            q.push(quarantine(&m.rel, row, "", "unparsable", line));
            continue;
        };
        out.push(Row {
            fixture: m.fixture.clone(),
            socket: m.socket.clone(),
            mount: cfg.mount_of(&m.fixture, &m.socket),
            q: v,
            file: m.rel.clone(),
            row,
            raw: line.to_string(),
            si: false,
        });
    }
    Ok(out)
}

/// The fixture, socket and (optional) mount columns of a table with a header.
fn place_columns(
    rows: &RowSource,
    cfg: &SocketsConfig,
    path: &Path,
) -> Result<(usize, usize, Option<usize>), IngestError> {
    let mount = match &cfg.mount_column {
        Some(c) => Some(rows.column_index(c, path)?),
        None => None,
    };
    Ok((
        rows.column_index(&cfg.fixture_column, path)?,
        rows.column_index(&cfg.socket_column, path)?,
        mount,
    ))
}

/// Reads the one table (shape 2).
fn read_socket_table(
    dir: &Path,
    table: &str,
    cfg: &SocketsConfig,
    n: usize,
    q: &mut Vec<QuarantineRow>,
) -> Result<Vec<Row>, IngestError> {
    if cfg.joints.len() != n {
        return Err(IngestError::Config(format!(
            "[sockets] joints lists {} columns but the model has {n} joints; list one column per joint, in chain order",
            cfg.joints.len()
        )));
    }
    let path = dir.join(table);
    let mut rows = RowSource::open(&path, table)?;
    let idx: Vec<usize> = cfg
        .joints
        .iter()
        .map(|c| rows.column_index(c, &path))
        .collect::<Result<_, _>>()?;
    let (fi, si, mi) = place_columns(&rows, cfg, &path)?;
    let mut out = Vec::new();
    while let Some((row, cells)) = rows.next_row(q)? {
        let Some(v) = parse_cells(&cells, &idx, &cfg.joints, table, row, q) else {
            continue;
        };
        let (fixture, socket) = (cells[fi].trim().to_string(), cells[si].trim().to_string());
        let (fixture, socket) = (fixture.as_str(), socket.as_str());
        if fixture.is_empty() || socket.is_empty() {
            let col = if fixture.is_empty() {
                &cfg.fixture_column
            } else {
                &cfg.socket_column
            };
            q.push(quarantine(table, row, col, "missing", &cells.join(",")));
            continue;
        }
        out.push(Row {
            fixture: fixture.to_string(),
            socket: socket.to_string(),
            mount: mi
                .map(|i| cells[i].trim().to_string())
                .filter(|m| !m.is_empty())
                .or_else(|| cfg.mount_of(fixture, socket)),
            q: v,
            file: table.to_string(),
            row,
            raw: cells.join(","),
            si: false,
        });
    }
    Ok(out)
}

/// One span of the event table: controller ns, where the ball was, and its row.
struct Event {
    a_ns: i64,
    b_ns: i64,
    fixture: String,
    socket: String,
    mount: Option<String>,
    row: i64,
    raw: String,
}

/// Reads the event table of shape 3.
fn read_events(
    dir: &Path,
    events: &str,
    cfg: &SocketsConfig,
    q: &mut Vec<QuarantineRow>,
) -> Result<Vec<Event>, IngestError> {
    let path = dir.join(events);
    let mut rows = RowSource::open(&path, events)?;
    let names = ["t_start_s".to_string(), "t_end_s".to_string()];
    let idx: Vec<usize> = names
        .iter()
        .map(|c| rows.column_index(c, &path))
        .collect::<Result<_, _>>()?;
    let (fi, si, mi) = place_columns(&rows, cfg, &path)?;
    let mut out = Vec::new();
    while let Some((row, cells)) = rows.next_row(q)? {
        let Some(t) = parse_cells(&cells, &idx, &names, events, row, q) else {
            continue;
        };
        if t[1] <= t[0] {
            q.push(quarantine(events, row, "t_end_s", "span_empty", &cells.join(",")));
            continue;
        }
        let (fixture, socket) = (cells[fi].trim().to_string(), cells[si].trim().to_string());
        out.push(Event {
            a_ns: (t[0] * 1e9).round() as i64,
            b_ns: (t[1] * 1e9).round() as i64,
            mount: mi
                .map(|i| cells[i].trim().to_string())
                .filter(|m| !m.is_empty())
                .or_else(|| cfg.mount_of(&fixture, &socket)),
            fixture,
            socket,
            row,
            raw: cells.join(","),
        });
    }
    Ok(out)
}

/// Reads shape 3: the joint log's dwells inside the event spans, one configuration each
/// (the mean joints over the dwell); a span without a dwell is quarantined
/// (`event_without_dwell`).
fn read_socket_log(
    dir: &Path,
    log: &super::JointLogConfig,
    events: &str,
    cfg: &SocketsConfig,
    model: &Model,
    q: &mut Vec<QuarantineRow>,
) -> Result<Vec<Row>, IngestError> {
    let limits: Vec<(f64, f64)> = model.joints.iter().map(|j| (j.lower, j.upper)).collect();
    let j = super::ingest_joints(dir, log, &limits, q)?;
    let spans = read_events(dir, events, cfg, q)?;
    let windows = super::poses::dwell_windows(&j, &super::poses::PosesParams::default());
    let n = model.n_joints();
    let mut used = vec![false; spans.len()];
    let mut out = Vec::new();
    for (a, b) in windows {
        let mid = a + (b - a) / 2;
        let Some(e) = spans.iter().position(|e| e.a_ns <= mid && mid <= e.b_ns) else {
            continue;
        };
        used[e] = true;
        let lo = j.t_ns.partition_point(|&t| t < a);
        let hi = j.t_ns.partition_point(|&t| t <= b);
        if hi <= lo {
            continue;
        }
        let qm: Vec<f64> = (0..n)
            .map(|i| j.q[i][lo..hi].iter().sum::<f64>() / (hi - lo) as f64)
            .collect();
        let ev = &spans[e];
        out.push(Row {
            fixture: ev.fixture.clone(),
            socket: ev.socket.clone(),
            mount: ev.mount.clone(),
            q: qm,
            file: log.source_name(),
            row: j.source_row.get(lo).copied().unwrap_or(0),
            raw: format!(
                "dwell {:.3}–{:.3} s ({} samples) in event row {}",
                a as f64 * 1e-9,
                b as f64 * 1e-9,
                hi - lo,
                ev.row
            ),
            si: true,
        });
    }
    for (e, ev) in spans.iter().enumerate().filter(|(e, _)| !used[*e]) {
        let _ = e;
        q.push(quarantine(events, ev.row, "", "event_without_dwell", &ev.raw));
    }
    Ok(out)
}

/// Reads a socket session's recording (see the module docs): the configurations in file
/// and row order, numbered 0, 1, …; rejected rows added to `q`.
pub fn read_sockets(
    dir: &Path,
    cfg: &SocketsConfig,
    model: &Model,
    q: &mut Vec<QuarantineRow>,
) -> Result<SocketRecording, IngestError> {
    cfg.check().map_err(IngestError::Config)?;
    let n = model.n_joints();
    let mut rows = Vec::new();
    match (&cfg.files, &cfg.table) {
        (Some(pattern), _) => {
            let found = matching_files(dir, pattern);
            if found.is_empty() {
                return Err(IngestError::Io {
                    path: dir.join(pattern).display().to_string(),
                    message: "no file matches [sockets] files; check the pattern ({fixture} is a folder or part of a name, {socket} part of a file name)".into(),
                });
            }
            for m in &found {
                rows.extend(read_socket_file(dir, m, cfg, n, q)?);
            }
        }
        (None, Some(table)) => rows = read_socket_table(dir, table, cfg, n, q)?,
        (None, None) => {
            if let (Some(log), Some(events)) = (&cfg.log, &cfg.events) {
                rows = read_socket_log(dir, log, events, cfg, model, q)?;
            }
        }
    }
    // Units: degrees converted; a radian file with degree-sized values refused.
    let revolute: Vec<bool> = model
        .joints
        .iter()
        .map(|j| j.kind == JointKind::Revolute)
        .collect();
    if cfg.angle_unit == AngleUnit::Rad
        && let Some(r) = rows.iter().find(|r| {
            r.q.iter()
                .zip(&revolute)
                .any(|(x, rev)| *rev && x.abs() > 2.0 * std::f64::consts::TAU)
        })
    {
        let (k, x) =
            r.q.iter()
                .enumerate()
                .find(|(k, x)| revolute[*k] && x.abs() > 2.0 * std::f64::consts::TAU)
                .map(|(k, x)| (k, *x))
                .unwrap_or((0, 0.0));
        return Err(IngestError::Unusable {
            path: r.file.clone(),
            message: format!(
                "row {}, joint {} ({}): {x} is beyond two turns in radians, which looks like degrees; set angle_unit = \"deg\" in [sockets]",
                r.row,
                k + 1,
                model.joints[k].name
            ),
        });
    }
    if cfg.angle_unit == AngleUnit::Deg {
        for r in rows.iter_mut().filter(|r| !r.si) {
            for (x, rev) in r.q.iter_mut().zip(&revolute) {
                if *rev {
                    *x = x.to_radians();
                }
            }
        }
    }
    // Joint limits and repeated configurations.
    let mut kept: Vec<Row> = Vec::new();
    for r in rows {
        if let Some(k) = (0..n).find(|&k| r.q[k] < model.joints[k].lower || r.q[k] > model.joints[k].upper) {
            q.push(quarantine(
                &r.file,
                r.row,
                &model.joints[k].name,
                "joint_limit",
                &r.raw,
            ));
            continue;
        }
        if kept.iter().any(|o| {
            o.fixture == r.fixture
                && o.socket == r.socket
                && o.q.iter().zip(&r.q).all(|(a, b)| (a - b).abs() < 1e-9)
        }) {
            q.push(quarantine(&r.file, r.row, "", "configuration_repeated", &r.raw));
            continue;
        }
        kept.push(r);
    }
    // Sockets with fewer than three configurations say nothing a fit can check.
    let mut count: BTreeMap<(String, String), usize> = BTreeMap::new();
    for r in &kept {
        *count.entry((r.fixture.clone(), r.socket.clone())).or_default() += 1;
    }
    kept.retain(|r| {
        let few = count[&(r.fixture.clone(), r.socket.clone())] < 3;
        if few {
            q.push(quarantine(&r.file, r.row, "", "socket_too_few", &r.raw));
        }
        !few
    });
    number(kept, cfg, dir)
}

/// Numbers fixtures (first appearance), sockets (name order within a fixture) and mounts
/// (first appearance; [`FIRST_MOUNT`] first), and adds the known distances.
fn number(rows: Vec<Row>, cfg: &SocketsConfig, dir: &Path) -> Result<SocketRecording, IngestError> {
    let mut set = SocketSet {
        mounts: vec![FIRST_MOUNT.to_string()],
        ..SocketSet::default()
    };
    for r in &rows {
        if !set.fixtures.contains(&r.fixture) {
            set.fixtures.push(r.fixture.clone());
        }
    }
    for (fi, f) in set.fixtures.iter().enumerate() {
        let mut names: Vec<&str> = rows
            .iter()
            .filter(|r| &r.fixture == f)
            .map(|r| r.socket.as_str())
            .collect();
        names.sort();
        names.dedup();
        let first = set.sockets.len();
        for s in &names {
            set.sockets.push(Socket {
                fixture: fi,
                name: s.to_string(),
            });
        }
        let d = cfg.distances_mm.get(f).copied().or(cfg.distance_mm);
        if let Some(d) = d {
            for k in first + 1..set.sockets.len() {
                set.distances.push(Distance {
                    a: k - 1,
                    b: k,
                    d_m: d * 1e-3,
                    sigma_m: cfg.distance_sigma_mm * 1e-3,
                });
            }
        }
    }
    let mut origin = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        let fixture = set.fixtures.iter().position(|f| f == &r.fixture).unwrap_or(0);
        let socket = set
            .sockets
            .iter()
            .position(|s| s.fixture == fixture && s.name == r.socket)
            .unwrap_or(0);
        let name = r.mount.clone().unwrap_or_else(|| FIRST_MOUNT.to_string());
        let mount = match set.mounts.iter().position(|m| *m == name) {
            Some(m) => m,
            None => {
                set.mounts.push(name);
                set.mounts.len() - 1
            }
        };
        set.configs.push(Config {
            config_id: i as i64,
            socket,
            mount,
            q: r.q.clone(),
            tau: None,
        });
        origin.push((r.file.clone(), r.row));
    }
    if set.configs.is_empty() {
        return Err(IngestError::Unusable {
            path: dir.display().to_string(),
            message: "no usable configuration in the socket recording; see the quarantine table".into(),
        });
    }
    if let Some(h) = &cfg.holdout
        && let Some(bad) = h.iter().find(|f| !set.fixtures.contains(f))
    {
        return Err(IngestError::Config(format!(
            "[sockets] holdout names fixture '{bad}', which the recording does not have ({})",
            set.fixtures.join(", ")
        )));
    }
    Ok(SocketRecording { set, origin })
}

#[cfg(test)]
mod tests;
