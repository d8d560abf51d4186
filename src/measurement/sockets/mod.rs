//! Ball-in-socket fixtures: calibration from the joint encoders alone (issue 38).
//!
//! A ball on the flange (the model's tool frame origin, `--tip ball_link`) is placed in a
//! spherical socket at many configurations; every configuration of socket s puts the ball
//! centre at the same unknown point c_s. Two or more sockets of a fixture a known distance
//! apart fix the scale. The unknowns are the geometry (the frame components the data can
//! identify, [`fit::identifiable_frames`]), optionally the joint compliances, the ball's
//! offset of every mount after the first (the ball or fixture re-attached) and the socket
//! centres c_s. The rows:
//!
//! | row | residual e | Jacobian ∂e/∂(o, Δ_m, c) |
//! |---|---|---|
//! | configuration i in socket s, mount m | (p_i − c_s) / σ_p, p_i = T_n(q_i) (0 + Δ_m) | [[I, −p̂_i] K, R_n, −I] / σ_p |
//! | known distance d between sockets a, b | (‖c_a − c_b‖ − d) / σ_d | ±uᵀ / σ_d on c_a, c_b, u = (c_a − c_b)/‖c_a − c_b‖ |
//!
//! K is the identification Jacobian of eqs. (6)/(12) (with the compliance columns of
//! [`super::kinematic_jacobian`]), so a point fixed to the tool moves by [I, −p̂] K δo
//! (as the `point` kind). The base frame is a gauge: any change of it moves every predicted
//! ball centre rigidly, and the socket centres follow; so are the tool frame's rotation
//! (the ball is a point) and whatever else the rank test finds. σ_p is the ball-in-socket
//! play (1σ per coordinate), σ_d the distance's uncertainty.
//!
//! Verification needs no fitted centres: the **consistency** of a socket is the RMS
//! distance of its predicted ball centres from their mean, the **distortion** of a pair the
//! error of the distance between the two means ([`consistency`], [`distortion`]). Math
//! only: no files, no tables.

pub mod cv;
pub mod experiment;
pub mod fit;
pub mod select;

use super::kinds::{kinematic_jacobian, point_rows};
use super::{Estimate, Unknowns};
use crate::model::Model;
use nalgebra::Vector3;

/// One configuration: the joints (encoder side, rad / m) with the ball in socket `socket`
/// ([`SocketSet::sockets`]) on mount `mount` ([`SocketSet::mounts`]), and the joint torques
/// measured with it, if any.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    pub config_id: i64,
    pub socket: usize,
    pub mount: usize,
    pub q: Vec<f64>,
    pub tau: Option<Vec<f64>>,
}

/// One socket: its fixture position (index into [`SocketSet::fixtures`]) and name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Socket {
    pub fixture: usize,
    pub name: String,
}

/// A known distance between two sockets (of one fixture position): d ± σ_d (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Distance {
    pub a: usize,
    pub b: usize,
    pub d_m: f64,
    pub sigma_m: f64,
}

/// A socket recording: fixtures, sockets, mounts, the known distances and the
/// configurations.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SocketSet {
    pub fixtures: Vec<String>,
    pub sockets: Vec<Socket>,
    pub mounts: Vec<String>,
    pub distances: Vec<Distance>,
    pub configs: Vec<Config>,
}

impl SocketSet {
    /// How many configurations each socket has.
    pub fn counts(&self) -> Vec<usize> {
        let mut n = vec![0; self.sockets.len()];
        for c in &self.configs {
            n[c.socket] += 1;
        }
        n
    }

    /// The configurations of the fixtures for which `keep` holds, with the same socket,
    /// mount and fixture indices (sockets of the other fixtures keep their index and get no
    /// configuration; their distances are dropped).
    pub fn with_fixtures(&self, keep: impl Fn(usize) -> bool) -> SocketSet {
        let socket_kept = |s: usize| keep(self.sockets[s].fixture);
        SocketSet {
            fixtures: self.fixtures.clone(),
            sockets: self.sockets.clone(),
            mounts: self.mounts.clone(),
            distances: self
                .distances
                .iter()
                .filter(|d| socket_kept(d.a) && socket_kept(d.b))
                .copied()
                .collect(),
            configs: self
                .configs
                .iter()
                .filter(|c| socket_kept(c.socket))
                .cloned()
                .collect(),
        }
    }

    /// The configurations for which `keep(index)` holds (every distance kept).
    pub fn with_configs(&self, keep: impl Fn(usize) -> bool) -> SocketSet {
        SocketSet {
            configs: self
                .configs
                .iter()
                .enumerate()
                .filter(|(i, _)| keep(*i))
                .map(|(_, c)| c.clone())
                .collect(),
            ..self.clone()
        }
    }

    /// The sockets with at least one configuration, in index order.
    pub fn used_sockets(&self) -> Vec<usize> {
        let n = self.counts();
        (0..self.sockets.len()).filter(|&s| n[s] > 0).collect()
    }

    /// The mounts with at least one configuration, in index order.
    pub fn used_mounts(&self) -> Vec<usize> {
        let mut used = vec![false; self.mounts.len()];
        for c in &self.configs {
            used[c.mount] = true;
        }
        (0..self.mounts.len()).filter(|&m| used[m]).collect()
    }

    /// Fixture positions with at least one configuration.
    pub fn used_fixtures(&self) -> Vec<usize> {
        let mut used = vec![false; self.fixtures.len()];
        for c in &self.configs {
            used[self.sockets[c.socket].fixture] = true;
        }
        (0..self.fixtures.len()).filter(|&f| used[f]).collect()
    }
}

/// The estimated state of a socket fit: the robot (geometry, compliances), the ball's
/// offset Δ_m in the tool frame of every mount (zero for the first: the tool frame is the
/// ball) and the socket centres c_s (base frame).
#[derive(Clone, Debug, PartialEq)]
pub struct SocketState {
    pub est: Estimate,
    pub mounts: Vec<Vector3<f64>>,
    pub centres: Vec<Vector3<f64>>,
}

impl SocketState {
    /// The model's start: zero mount offsets, each socket's centre at the mean of its
    /// predicted ball centres (the origin for a socket without configurations).
    pub fn start(model: &Model, data: &SocketSet) -> SocketState {
        let mut st = SocketState {
            est: Estimate::of(model),
            mounts: vec![Vector3::zeros(); data.mounts.len()],
            centres: vec![Vector3::zeros(); data.sockets.len()],
        };
        st.centres = socket_means(&st, data);
        st
    }

    /// The predicted ball centre of configuration `c`: T_n(q − c ⊙ τ) (0 + Δ_m).
    pub fn ball(&self, c: &Config) -> Vector3<f64> {
        let (fk, _) = self.est.fk_loaded(&c.q, c.tau.as_deref());
        fk.end.transform_point(&self.mounts[c.mount])
    }
}

/// The mean predicted ball centre of every socket (zero for a socket without
/// configurations).
pub fn socket_means(st: &SocketState, data: &SocketSet) -> Vec<Vector3<f64>> {
    let mut sum = vec![Vector3::zeros(); data.sockets.len()];
    let mut n = vec![0usize; data.sockets.len()];
    for c in &data.configs {
        sum[c.socket] += st.ball(c);
        n[c.socket] += 1;
    }
    sum.iter()
        .zip(&n)
        .map(|(s, &k)| if k > 0 { s / k as f64 } else { Vector3::zeros() })
        .collect()
}

/// The column layout of a socket fit: the geometric unknowns (frame components and
/// compliances: the columns of K), then 3 per estimated mount offset, then 3 per socket
/// centre.
#[derive(Clone, Debug, PartialEq)]
pub struct SocketUnknowns {
    pub geo: Unknowns,
    /// Mounts whose offset Δ_m is estimated (not the first used one: the tool frame's
    /// translation is that mount's ball).
    pub mounts: Vec<usize>,
    /// Sockets whose centre is estimated (those with configurations).
    pub sockets: Vec<usize>,
}

impl SocketUnknowns {
    pub fn len(&self) -> usize {
        self.geo.k_cols() + 3 * self.mounts.len() + 3 * self.sockets.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Column of axis `a` of mount `m`'s offset (None when not estimated).
    pub fn mount_column(&self, m: usize, a: usize) -> Option<usize> {
        let j = self.mounts.iter().position(|&x| x == m)?;
        Some(self.geo.k_cols() + 3 * j + a)
    }

    /// Column of axis `a` of socket `s`'s centre (None when not estimated).
    pub fn centre_column(&self, s: usize, a: usize) -> Option<usize> {
        let j = self.sockets.iter().position(|&x| x == s)?;
        Some(self.geo.k_cols() + 3 * self.mounts.len() + 3 * j + a)
    }

    /// Name of column k: a frame component or compliance ([`Unknowns::column_name`]),
    /// `mount_<name>.mx` or `socket_<fixture>/<socket>.x`.
    pub fn column_name(&self, model: &Model, data: &SocketSet, k: usize) -> String {
        let nk = self.geo.k_cols();
        if k < nk {
            return self.geo.column_name(model, &[], k);
        }
        let j = k - nk;
        if j < 3 * self.mounts.len() {
            let m = self.mounts[j / 3];
            return format!("mount_{}.{}", data.mounts[m], ["mx", "my", "mz"][j % 3]);
        }
        let j = j - 3 * self.mounts.len();
        let s = &data.sockets[self.sockets[j / 3]];
        format!(
            "socket_{}/{}.{}",
            data.fixtures[s.fixture],
            s.name,
            ["x", "y", "z"][j % 3]
        )
    }

    /// Applies a step: frames by eq. (8), compliances, offsets and centres additively.
    pub fn apply(&self, st: &mut SocketState, delta: &[f64]) {
        let nk = self.geo.k_cols();
        self.geo.apply(&mut st.est, &delta[..nk]);
        for (j, &m) in self.mounts.iter().enumerate() {
            for a in 0..3 {
                st.mounts[m][a] += delta[nk + 3 * j + a];
            }
        }
        let base = nk + 3 * self.mounts.len();
        for (j, &s) in self.sockets.iter().enumerate() {
            for a in 0..3 {
                st.centres[s][a] += delta[base + 3 * j + a];
            }
        }
    }
}

/// Weights of the rows: σ_p, the ball-in-socket play (m, 1σ per coordinate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    pub play_m: f64,
}

impl Default for Noise {
    /// 0.1 mm: the play of a ball in a printed or machined socket.
    fn default() -> Self {
        Noise { play_m: 1e-4 }
    }
}

/// Rows of the stacked system: 3 per configuration, 1 per known distance (both sockets
/// estimated).
pub fn n_rows(data: &SocketSet, unk: &SocketUnknowns) -> usize {
    3 * data.configs.len() + active_distances(data, unk).count()
}

fn active_distances<'a>(data: &'a SocketSet, unk: &'a SocketUnknowns) -> impl Iterator<Item = &'a Distance> {
    data.distances
        .iter()
        .filter(|d| unk.sockets.contains(&d.a) && unk.sockets.contains(&d.b))
}

/// The stacked residual e (see the module docs' table), row-major order: configurations,
/// then distances.
pub fn residual(st: &SocketState, data: &SocketSet, unk: &SocketUnknowns, noise: Noise) -> Vec<f64> {
    let w = 1.0 / noise.play_m;
    let mut e = Vec::with_capacity(n_rows(data, unk));
    for c in &data.configs {
        let d = st.ball(c) - st.centres[c.socket];
        e.extend(d.iter().map(|x| w * x));
    }
    for d in active_distances(data, unk) {
        e.push(((st.centres[d.a] - st.centres[d.b]).norm() - d.d_m) / d.sigma_m);
    }
    e
}

/// The stacked Jacobian ∂e/∂x (rows as [`residual`], `unk.len()` columns, row-major).
pub fn jacobian(st: &SocketState, data: &SocketSet, unk: &SocketUnknowns, noise: Noise) -> Vec<f64> {
    jacobian_levered(st, data, unk, noise, None)
}

/// [`jacobian`], with the point of the [I, −p̂] K rows of socket s taken at `lever[s]`
/// instead of each configuration's own prediction p_i: at `lever` = the sockets' mean
/// predictions this is the Jacobian of the same geometry at zero spread (every p_i of a socket
/// at its centre), where the gauges are exact null directions — what the rank test needs
/// (at the start, a few millimetres of spread make the base frame's rotation look identifiable
/// by ω × (p_i − p̄_s)).
pub fn jacobian_levered(
    st: &SocketState,
    data: &SocketSet,
    unk: &SocketUnknowns,
    noise: Noise,
    lever: Option<&[Vector3<f64>]>,
) -> Vec<f64> {
    let (m, nk) = (unk.len(), unk.geo.k_cols());
    let w = 1.0 / noise.play_m;
    let rows = n_rows(data, unk);
    let mut out = vec![0.0; rows * m];
    let mut k_buf = Vec::new();
    for (i, c) in data.configs.iter().enumerate() {
        let (fk, tau) = st.est.fk_loaded(&c.q, c.tau.as_deref());
        kinematic_jacobian(&fk, &st.est, tau.as_deref(), &unk.geo, &mut k_buf);
        let p = match lever {
            Some(l) => l[c.socket],
            None => fk.end.transform_point(&st.mounts[c.mount]),
        };
        let block = &mut out[3 * i * m..3 * (i + 1) * m];
        point_rows(&k_buf, nk, &p, w, block, m);
        for a in 0..3 {
            if let Some(col) = unk.centre_column(c.socket, a) {
                block[a * m + col] = -w;
            }
            for b in 0..3 {
                if let Some(col) = unk.mount_column(c.mount, b) {
                    block[a * m + col] = w * fk.end.rot[(a, b)];
                }
            }
        }
    }
    for (r, d) in active_distances(data, unk).enumerate() {
        let diff = st.centres[d.a] - st.centres[d.b];
        let u = diff / diff.norm().max(f64::MIN_POSITIVE);
        let row = &mut out[(3 * data.configs.len() + r) * m..][..m];
        for a in 0..3 {
            if let Some(col) = unk.centre_column(d.a, a) {
                row[col] += u[a] / d.sigma_m;
            }
            if let Some(col) = unk.centre_column(d.b, a) {
                row[col] -= u[a] / d.sigma_m;
            }
        }
    }
    out
}

/// The consistency of one socket: the RMS distance of its predicted ball centres from
/// their mean, and how many configurations it has.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SocketSpread {
    pub socket: usize,
    pub n: usize,
    pub rms_m: f64,
}

/// Consistency of every socket with configurations (see the module docs).
pub fn consistency(st: &SocketState, data: &SocketSet) -> Vec<SocketSpread> {
    let means = socket_means(st, data);
    let mut ss = vec![0.0; data.sockets.len()];
    let mut n = vec![0usize; data.sockets.len()];
    for c in &data.configs {
        ss[c.socket] += (st.ball(c) - means[c.socket]).norm_squared();
        n[c.socket] += 1;
    }
    (0..data.sockets.len())
        .filter(|&s| n[s] > 0)
        .map(|s| SocketSpread {
            socket: s,
            n: n[s],
            rms_m: (ss[s] / n[s] as f64).sqrt(),
        })
        .collect()
}

/// The RMS over every configuration of the distance from its socket's mean.
pub fn pooled_consistency(spreads: &[SocketSpread]) -> f64 {
    let (ss, n) = spreads.iter().fold((0.0, 0usize), |(ss, n), s| {
        (ss + s.rms_m * s.rms_m * s.n as f64, n + s.n)
    });
    if n == 0 { f64::NAN } else { (ss / n as f64).sqrt() }
}

/// Distortion of every known distance whose sockets both have configurations: ‖mean_a −
/// mean_b‖ − d (m).
pub fn distortion(st: &SocketState, data: &SocketSet) -> Vec<(Distance, f64)> {
    let means = socket_means(st, data);
    let n = data.counts();
    data.distances
        .iter()
        .filter(|d| n[d.a] > 0 && n[d.b] > 0)
        .map(|d| (*d, (means[d.a] - means[d.b]).norm() - d.d_m))
        .collect()
}

/// The RMS distance of configurations from a given centre each (held-out configurations of
/// a socket whose centre the fit estimated).
pub fn rms_to_centres(st: &SocketState, data: &SocketSet) -> f64 {
    if data.configs.is_empty() {
        return f64::NAN;
    }
    let ss: f64 = data
        .configs
        .iter()
        .map(|c| (st.ball(c) - st.centres[c.socket]).norm_squared())
        .sum();
    (ss / data.configs.len() as f64).sqrt()
}

#[cfg(test)]
pub(crate) mod tests;
