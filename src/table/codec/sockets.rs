//! Socket sessions' tables ↔ [`SocketRecording`]: `socket_configs` (one row per
//! configuration) and `socket_distances` (the known distances) carry a recording between
//! stages; the sockets, fixtures and mounts are numbered again on the way back, in the order
//! they first appear (sockets in name order within a fixture), as the reader numbers them.

use super::columns::{SocketConfigs, SocketDistances};
use super::table::JointColumns;
use crate::ingest::sockets::{FIRST_MOUNT, SocketRecording};
use crate::measurement::sockets::{Config, Distance, Socket, SocketSet};
use crate::table::TableError;
use std::path::Path;

/// The two tables of a recording.
pub fn socket_tables(rec: &SocketRecording) -> (SocketConfigs, SocketDistances) {
    let s = &rec.set;
    let n = s.configs.first().map(|c| c.q.len()).unwrap_or(0);
    let socket = |k: usize| &s.sockets[k];
    let configs = SocketConfigs {
        config_id: s.configs.iter().map(|c| c.config_id).collect(),
        fixture: s
            .configs
            .iter()
            .map(|c| s.fixtures[socket(c.socket).fixture].clone())
            .collect(),
        socket: s.configs.iter().map(|c| socket(c.socket).name.clone()).collect(),
        mount: s.configs.iter().map(|c| s.mounts[c.mount].clone()).collect(),
        q: JointColumns(
            (0..n)
                .map(|j| s.configs.iter().map(|c| c.q[j]).collect())
                .collect(),
        ),
        source: rec.origin.iter().map(|o| o.0.clone()).collect(),
        row: rec.origin.iter().map(|o| o.1).collect(),
    };
    let distances = SocketDistances {
        fixture: s
            .distances
            .iter()
            .map(|d| s.fixtures[socket(d.a).fixture].clone())
            .collect(),
        socket_a: s.distances.iter().map(|d| socket(d.a).name.clone()).collect(),
        socket_b: s.distances.iter().map(|d| socket(d.b).name.clone()).collect(),
        distance_m: s.distances.iter().map(|d| d.d_m).collect(),
        sigma_m: s.distances.iter().map(|d| d.sigma_m).collect(),
    };
    (configs, distances)
}

/// The rows `idx` of a `socket_configs` table, in that order.
pub fn config_rows(t: &SocketConfigs, idx: &[usize]) -> SocketConfigs {
    let pick = |v: &[String]| idx.iter().map(|&k| v[k].clone()).collect::<Vec<_>>();
    SocketConfigs {
        config_id: idx.iter().map(|&k| t.config_id[k]).collect(),
        fixture: pick(&t.fixture),
        socket: pick(&t.socket),
        mount: pick(&t.mount),
        q: JointColumns(
            t.q.0
                .iter()
                .map(|c| idx.iter().map(|&k| c[k]).collect())
                .collect(),
        ),
        source: pick(&t.source),
        row: idx.iter().map(|&k| t.row[k]).collect(),
    }
}

/// The recording of the two tables (`path`: the configurations' file, for errors). A
/// distance naming a socket without configurations is kept with that socket (it has no
/// configuration, so no fit uses it).
pub fn socket_recording(
    configs: &SocketConfigs,
    distances: &SocketDistances,
    path: &Path,
) -> Result<SocketRecording, TableError> {
    let mut set = SocketSet {
        mounts: vec![FIRST_MOUNT.to_string()],
        ..SocketSet::default()
    };
    let mut names: Vec<(String, String)> = Vec::new();
    let fixture_index = |set: &mut SocketSet, f: &str| match set.fixtures.iter().position(|x| x == f) {
        Some(i) => i,
        None => {
            set.fixtures.push(f.to_string());
            set.fixtures.len() - 1
        }
    };
    for (f, s) in configs.fixture.iter().zip(&configs.socket) {
        fixture_index(&mut set, f);
        if !names.contains(&(f.clone(), s.clone())) {
            names.push((f.clone(), s.clone()));
        }
    }
    for (f, a, b) in distances
        .fixture
        .iter()
        .zip(&distances.socket_a)
        .zip(&distances.socket_b)
        .map(|((f, a), b)| (f, a, b))
    {
        fixture_index(&mut set, f);
        for s in [a, b] {
            if !names.contains(&(f.clone(), s.clone())) {
                names.push((f.clone(), s.clone()));
            }
        }
    }
    for (fi, f) in set.fixtures.clone().iter().enumerate() {
        let mut mine: Vec<&String> = names.iter().filter(|(x, _)| x == f).map(|(_, s)| s).collect();
        mine.sort();
        for s in mine {
            set.sockets.push(Socket {
                fixture: fi,
                name: s.clone(),
            });
        }
    }
    let socket_of = |set: &SocketSet, f: &str, s: &str| {
        set.sockets
            .iter()
            .position(|x| set.fixtures[x.fixture] == f && x.name == s)
    };
    for k in 0..distances.fixture.len() {
        let (f, a, b) = (
            &distances.fixture[k],
            &distances.socket_a[k],
            &distances.socket_b[k],
        );
        if let (Some(a), Some(b)) = (socket_of(&set, f, a), socket_of(&set, f, b)) {
            set.distances.push(Distance {
                a,
                b,
                d_m: distances.distance_m[k],
                sigma_m: distances.sigma_m[k],
            });
        }
    }
    let mut origin = Vec::new();
    for k in 0..configs.config_id.len() {
        let socket = socket_of(&set, &configs.fixture[k], &configs.socket[k])
            .ok_or_else(|| crate::table::bad(path, k, "socket", "socket not numbered".into()))?;
        let mount = match set.mounts.iter().position(|m| *m == configs.mount[k]) {
            Some(m) => m,
            None => {
                set.mounts.push(configs.mount[k].clone());
                set.mounts.len() - 1
            }
        };
        set.configs.push(Config {
            config_id: configs.config_id[k],
            socket,
            mount,
            q: configs.q.row(k),
            tau: None,
        });
        origin.push((configs.source[k].clone(), configs.row[k]));
    }
    Ok(SocketRecording { set, origin })
}
