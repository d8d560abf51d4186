//! Stage `poses`: dwell windows in the joint log, the tracker clock offset and drift
//! estimated from the data, and one averaged pose per dwell.
//!
//! 1. **Dwells**: every joint's speed (central difference over `speed_window_s`) below
//!    `max_speed_rad_s` for at least `min_dwell_s`; `trim_start_s` / `trim_end_s` cut the
//!    settling at both ends.
//! 2. **Clock**: the tool speed is frame-independent, so the speed of the nominal-FK tool
//!    path (controller clock t) is correlated with the speed of the tracked point (tracker
//!    clock τ). A coarse then fine search of the offset, and local fits over segments, give
//!    τ = a + (1 + b)·t (offset a, drift b), refined to sub-sample precision by a parabola
//!    through the correlation peak.
//! 3. **Per dwell** ([`super::dwell`]): tracker samples mapped into the window; a dwell with
//!    a beam break, too few samples or a dispersion above the thresholds is quarantined;
//!    single-sample outliers (far from the dwell median) are quarantined and left out; the
//!    pose is the mean position and the eigen-mean of the quaternions (largest eigenvector
//!    of Σ q qᵀ). For a point tracker, the same per marker gives one point per marker and
//!    dwell.

use super::{Joints, Tracker};
use crate::model::Model;
use nalgebra::Vector3;

/// Parameters of the `poses` stage.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PosesParams {
    pub speed_window_s: f64,
    pub max_speed_rad_s: f64,
    pub min_dwell_s: f64,
    pub trim_start_s: f64,
    pub trim_end_s: f64,
    /// Fewest tracker samples a dwell needs.
    pub min_tracker_samples: usize,
    /// A tracker sample farther than this from the dwell median is an outlier (m).
    pub outlier_m: f64,
    /// Largest RMS position / orientation dispersion of a dwell (m / rad).
    pub max_std_pos_m: f64,
    pub max_std_rot_rad: f64,
    /// Clock offset search range around the difference of the first timestamps (s).
    pub clock_search_s: f64,
}

impl Default for PosesParams {
    fn default() -> Self {
        PosesParams {
            speed_window_s: 0.2,
            max_speed_rad_s: 0.1f64.to_radians(),
            min_dwell_s: 0.5,
            trim_start_s: 0.2,
            trim_end_s: 0.1,
            min_tracker_samples: 5,
            outlier_m: 1e-3,
            max_std_pos_m: 2e-4,
            max_std_rot_rad: 3e-3,
            clock_search_s: 5.0,
        }
    }
}

/// Estimated tracker clock: τ = offset_ns + (1 + drift)·t.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClockFit {
    pub offset_ns: f64,
    pub drift: f64,
    /// Peak correlation of the speed profiles (1 = identical shape).
    pub correlation: f64,
}

impl ClockFit {
    /// Controller time of a tracker time.
    pub fn to_controller(&self, tau_ns: i64) -> f64 {
        (tau_ns as f64 - self.offset_ns) / (1.0 + self.drift)
    }
}

/// One averaged dwell pose (tracker frame).
#[derive(Clone, Debug, PartialEq)]
pub struct DwellPose {
    pub pose_id: i64,
    pub t_start_ns: i64,
    pub t_end_ns: i64,
    pub q: Vec<f64>,
    pub pos_m: Vector3<f64>,
    pub quat_wxyz: Option<[f64; 4]>,
    pub n_joint_samples: usize,
    pub n_tracker_samples: usize,
    pub std_pos_m: f64,
    pub std_rot_rad: f64,
    /// Joint torques measured at the pose (N·m / N), from a measurement table's `torques`.
    pub tau: Option<Vec<f64>>,
}

/// One averaged point of one marker in one dwell (tracker frame).
#[derive(Clone, Debug, PartialEq)]
pub struct DwellPoint {
    pub pose_id: i64,
    pub marker: i64,
    pub t_start_ns: i64,
    pub t_end_ns: i64,
    pub q: Vec<f64>,
    pub pos_m: Vector3<f64>,
    pub n_tracker_samples: usize,
    pub std_pos_m: f64,
    /// Joint torques measured at the pose, as [`DwellPose::tau`].
    pub tau: Option<Vec<f64>>,
}

/// Result of the stage.
#[derive(Clone, Debug)]
pub struct PosesResult {
    pub poses: Vec<DwellPose>,
    /// One averaged point per marker and dwell (point trackers; empty for a T-Mac).
    pub points: Vec<DwellPoint>,
    pub clock: ClockFit,
    /// Number of dwell windows found (poses + quarantined dwells).
    pub n_dwells: usize,
}

/// Errors of the stage.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PosesError {
    #[error(
        "no dwell windows found in the joint log: the robot never stood still for {min_dwell_s} s (speed threshold {max_speed_rad_s} rad/s); check the joint log or the thresholds"
    )]
    NoDwells { min_dwell_s: f64, max_speed_rad_s: f64 },
    #[error(
        "cannot align the tracker clock: the tool speed profiles do not match (best correlation {0:.3}); check that both logs are of the same session"
    )]
    NoClock(f64),
}

/// Dwell windows [t_start, t_end] (controller ns) of a joint log.
pub fn dwell_windows(j: &Joints, p: &PosesParams) -> Vec<(i64, i64)> {
    let n = j.t_ns.len();
    if n < 3 {
        return Vec::new();
    }
    let mut dts: Vec<i64> = j.t_ns.windows(2).map(|w| w[1] - w[0]).collect();
    let half = dts.len() / 2;
    let dt = (*dts.select_nth_unstable(half).1).max(1) as f64;
    let h = ((p.speed_window_s * 1e9 / dt / 2.0).round() as usize).max(1);
    let gap = 5.0 * dt;
    // (each sample on its own: in parallel, in blocks)
    let mut still = vec![false; n];
    {
        use rayon::prelude::*;
        still.par_chunks_mut(1 << 16).enumerate().for_each(|(c, block)| {
            for (o, s) in block.iter_mut().enumerate() {
                let k = (c << 16) + o;
                if k < h || k + h >= n {
                    continue;
                }
                let span = (j.t_ns[k + h] - j.t_ns[k - h]) as f64;
                if span > gap * (2 * h) as f64 {
                    continue; // samples missing here: do not call it still
                }
                *s =
                    j.q.iter()
                        .all(|q| ((q[k + h] - q[k - h]) / (span * 1e-9)).abs() < p.max_speed_rad_s);
            }
        });
    }
    let mut out = Vec::new();
    let mut k = 0;
    while k < n {
        if !still[k] {
            k += 1;
            continue;
        }
        let start = k;
        while k + 1 < n && still[k + 1] && ((j.t_ns[k + 1] - j.t_ns[k]) as f64) < gap {
            k += 1;
        }
        let (a, b) = (j.t_ns[start], j.t_ns[k]);
        if ((b - a) as f64) * 1e-9 >= p.min_dwell_s {
            let a2 = a + (p.trim_start_s * 1e9) as i64;
            let b2 = b - (p.trim_end_s * 1e9) as i64;
            if b2 > a2 {
                out.push((a2, b2));
            }
        }
        k += 1;
    }
    out
}

/// Indices of a decimated series: samples at least `min_step_ns` apart (high-rate logs
/// would otherwise turn position noise into speed noise).
fn decimate(t_ns: &[i64], min_step_ns: i64) -> Vec<usize> {
    let mut out = Vec::with_capacity(t_ns.len().min(
        1 + (t_ns.last().copied().unwrap_or(0) - t_ns.first().copied().unwrap_or(0)).max(0) as usize
            / min_step_ns.max(1) as usize,
    ));
    let mut last = i64::MIN;
    for (k, &t) in t_ns.iter().enumerate() {
        if last == i64::MIN || t - last >= min_step_ns {
            out.push(k);
            last = t;
        }
    }
    out
}

/// Speed (m/s) of a point path sampled at times `t_ns` (midpoint times); pairs across a
/// gap longer than `max_gap_ns` are skipped; a median of three removes single-sample spikes.
fn speed_profile(t_ns: &[i64], pos: &[Vector3<f64>], max_gap_ns: f64) -> (Vec<f64>, Vec<f64>) {
    let mut t = Vec::with_capacity(t_ns.len());
    let mut v = Vec::with_capacity(t_ns.len());
    for b in 1..t_ns.len() {
        let a = b - 1;
        let dt = (t_ns[b] - t_ns[a]) as f64;
        if dt <= 0.0 || dt > max_gap_ns {
            continue;
        }
        t.push(0.5 * (t_ns[b] + t_ns[a]) as f64);
        v.push((pos[b] - pos[a]).norm() / (dt * 1e-9));
    }
    let m = v.len();
    let mut f = v.clone();
    for k in 1..m.saturating_sub(1) {
        let mut w = [v[k - 1], v[k], v[k + 1]];
        w.sort_by(|a, b| a.total_cmp(b));
        f[k] = w[1];
    }
    (t, f)
}

/// Linear interpolation of (t, v) at x; None outside or across a gap.
struct Interp<'a> {
    t: &'a [f64],
    v: &'a [f64],
    max_gap: f64,
}

impl Interp<'_> {
    fn at(&self, x: f64, hint: &mut usize) -> Option<f64> {
        let t = self.t;
        if t.len() < 2 || x < t[0] || x > t[t.len() - 1] {
            return None;
        }
        let mut i = (*hint).min(t.len() - 2);
        while i > 0 && t[i] > x {
            i -= 1;
        }
        while i + 2 < t.len() && t[i + 1] < x {
            i += 1;
        }
        *hint = i;
        let (t0, t1) = (t[i], t[i + 1]);
        if t1 - t0 > self.max_gap {
            return None;
        }
        let w = if t1 > t0 { (x - t0) / (t1 - t0) } else { 0.0 };
        Some(self.v[i] * (1.0 - w) + self.v[i + 1] * w)
    }
}

/// Pearson correlation of s_fk(t_i) with s_tr(a + (1 + b)·t_i) over a grid (the reference
/// of [`correlations`]).
#[cfg(test)]
fn correlation(grid: &[f64], fk: &[Option<f64>], tr: &Interp, a: f64, b: f64) -> f64 {
    let (mut n, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let mut hint = 0;
    for (t, x) in grid.iter().zip(fk) {
        let Some(x) = *x else { continue };
        let Some(y) = tr.at(a + (1.0 + b) * t, &mut hint) else {
            continue;
        };
        n += 1.0;
        sx += x;
        sy += y;
        sxx += x * x;
        syy += y * y;
        sxy += x * y;
    }
    pearson([n, sx, sy, sxx, syy, sxy])
}

/// Offsets evaluated together by [`correlations`].
const LANES: usize = 8;

/// [`correlation`] at `LANES` offsets in one pass over the grid: each offset has its own
/// sums, added in the same order as alone, so each result is bit for bit the one offset's
/// correlation; interleaving them lets the CPU overlap the sums and the interpolations.
fn correlations(grid: &[f64], fk: &[Option<f64>], tr: &Interp, a: [f64; LANES], b: f64) -> [f64; LANES] {
    let mut acc = [[0.0f64; 6]; LANES];
    let mut hint = [0usize; LANES];
    for (t, x) in grid.iter().zip(fk) {
        let Some(x) = *x else { continue };
        for k in 0..LANES {
            let Some(y) = tr.at(a[k] + (1.0 + b) * t, &mut hint[k]) else {
                continue;
            };
            let s = &mut acc[k];
            s[0] += 1.0;
            s[1] += x;
            s[2] += y;
            s[3] += x * x;
            s[4] += y * y;
            s[5] += x * y;
        }
    }
    acc.map(pearson)
}

/// The correlation from its sums [n, Σx, Σy, Σx², Σy², Σxy]; −1 for fewer than 10 pairs
/// or a constant series.
fn pearson([n, sx, sy, sxx, syy, sxy]: [f64; 6]) -> f64 {
    if n < 10.0 {
        return -1.0;
    }
    let cov = sxy - sx * sy / n;
    let vx = sxx - sx * sx / n;
    let vy = syy - sy * sy / n;
    if vx <= 0.0 || vy <= 0.0 {
        -1.0
    } else {
        cov / (vx * vy).sqrt()
    }
}

/// A scan of the offsets a_i = lo + step·i, i = 0..=steps (step = (hi − lo)/steps), of
/// the tracker speed profile against the controller's, at drift `b`: each score is
/// [`correlations`]' Pearson correlation of that offset, computed once (memoised).
struct Scan<'a> {
    grid: &'a [f64],
    fk: &'a [Option<f64>],
    tr: &'a Interp<'a>,
    lo: f64,
    step: f64,
    steps: usize,
    b: f64,
    scores: Vec<Option<f64>>,
}

impl Scan<'_> {
    fn offset(&self, i: usize) -> f64 {
        self.lo + self.step * i.min(self.steps) as f64
    }

    /// Scores offsets `idx` not scored yet, `LANES` at a time on the rayon pool. Each
    /// offset's correlation is one sequential sum, so the scores do not depend on the
    /// thread count or on which offsets share a pass.
    fn score(&mut self, idx: impl IntoIterator<Item = usize>) {
        use rayon::prelude::*;
        let todo: Vec<usize> = idx.into_iter().filter(|&i| self.scores[i].is_none()).collect();
        let this = &*self;
        let got: Vec<f64> = todo
            .par_chunks(LANES)
            .flat_map_iter(|c| {
                // a short last chunk repeats its last offset in the spare lanes
                let a = std::array::from_fn(|k| this.offset(c[k.min(c.len() - 1)]));
                let s = correlations(this.grid, this.fk, this.tr, a, this.b);
                s.into_iter().take(c.len())
            })
            .collect();
        for (i, v) in todo.into_iter().zip(got) {
            self.scores[i] = Some(v);
        }
    }

    /// The best scored offset (the first of equal scores).
    fn best(&self, range: std::ops::RangeInclusive<usize>) -> Option<usize> {
        let mut best: Option<(usize, f64)> = None;
        for i in range {
            if let Some(v) = self.scores[i]
                && best.is_none_or(|(_, b)| v > b)
            {
                best = Some((i, v));
            }
        }
        best.map(|(i, _)| i)
    }
}

/// Best offset over [lo, hi] in `steps` steps, followed by a parabola through the peak.
///
/// Coarse to fine: every `stride`-th offset first, then every offset within `stride` of the
/// `keep` best local maxima of those, each window widened while its best offset is on its
/// edge. The correlation peak spans many strides (its width is that of a move's speed
/// profile), so this finds the best of all `steps + 1` offsets — the same offset, bit for
/// bit, as scoring every one (`stride` = 1) — at a fraction of the cost.
fn scan_offset(
    grid: &[f64],
    fk: &[Option<f64>],
    tr: &Interp,
    (lo, hi, steps): (f64, f64, usize),
    b: f64,
    stride: usize,
    keep: usize,
) -> (f64, f64) {
    let stride = stride.max(1);
    let step = (hi - lo) / steps as f64;
    let mut s = Scan {
        grid,
        fk,
        tr,
        lo,
        step,
        steps,
        b,
        scores: vec![None; steps + 1],
    };
    let mut level1: Vec<usize> = (0..=steps).step_by(stride).collect();
    if level1.last() != Some(&steps) {
        level1.push(steps);
    }
    s.score(level1.iter().copied());
    let score = |s: &Scan, i: usize| s.scores[i].unwrap_or(f64::NEG_INFINITY);
    // The level-1 local maxima, best first (ties: the earlier offset).
    let mut peaks: Vec<usize> = (0..level1.len())
        .filter(|&k| {
            let v = score(&s, level1[k]);
            (k == 0 || v >= score(&s, level1[k - 1]))
                && (k + 1 == level1.len() || v >= score(&s, level1[k + 1]))
        })
        .map(|k| level1[k])
        .collect();
    peaks.sort_by(|&x, &y| score(&s, y).total_cmp(&score(&s, x)).then(x.cmp(&y)));
    for &c in peaks.iter().take(keep.max(1)) {
        let (mut a, mut z) = (c.saturating_sub(stride), (c + stride).min(steps));
        loop {
            s.score(a..=z);
            match s.best(a..=z) {
                Some(i) if i == a && a > 0 => a = a.saturating_sub(stride),
                Some(i) if i == z && z < steps => z = (z + stride).min(steps),
                _ => break,
            }
        }
    }
    let best = s.best(0..=steps).unwrap_or(0);
    let mut a = lo + step * best as f64;
    if best > 0 && best < steps {
        s.score([best - 1, best + 1]);
        let (y0, y1, y2) = (score(&s, best - 1), score(&s, best), score(&s, best + 1));
        let denom = y0 - 2.0 * y1 + y2;
        if denom < 0.0 {
            a += 0.5 * step * (y0 - y2) / denom;
        }
    }
    (a, score(&s, best))
}

/// The median spacing of timestamps `t` (ns; 1 for fewer than two).
fn median_step_ns(t: &[i64]) -> f64 {
    let mut d: Vec<i64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if d.is_empty() {
        return 1.0;
    }
    let half = d.len() / 2;
    *d.select_nth_unstable(half).1 as f64
}

/// Least-squares line y = a + b·x through `pts` (x, y); None for fewer than two points.
fn fit_line(pts: &[(f64, f64)]) -> Option<(f64, f64)> {
    if pts.len() < 2 {
        return None;
    }
    let m = pts.len() as f64;
    let st: f64 = pts.iter().map(|p| p.0).sum();
    let sa: f64 = pts.iter().map(|p| p.1).sum();
    let stt: f64 = pts.iter().map(|p| p.0 * p.0).sum();
    let sta: f64 = pts.iter().map(|p| p.0 * p.1).sum();
    let b = (m * sta - st * sa) / (m * stt - st * st);
    Some(((sa - b * st) / m, b))
}

/// A speed profile (midpoint times, m/s) and the longest gap it interpolates across.
struct Profile {
    t: Vec<f64>,
    v: Vec<f64>,
    max_gap: f64,
}

impl Profile {
    fn interp(&self) -> Interp<'_> {
        Interp {
            t: &self.t,
            v: &self.v,
            max_gap: self.max_gap,
        }
    }
}

/// The tool speed profiles of the nominal FK over the joint log (controller clock) and of the
/// tracked point (tracker clock), over steps of at least 40 ms (or the sample spacing if
/// coarser); the two logs side by side.
fn speed_profiles(model: &Model, j: &Joints, tr: &Tracker) -> (Profile, Profile) {
    let n = model.n_joints();
    let ((step_j, idx_j), (step_t, idx_t)) = rayon::join(
        || {
            let step = (40e6f64).max(median_step_ns(&j.t_ns)) as i64;
            (step, decimate(&j.t_ns, step))
        },
        || {
            let step = (40e6f64).max(median_step_ns(&tr.t_ns)) as i64;
            (step, decimate(&tr.t_ns, step))
        },
    );
    // Nominal FK at the decimated joint samples only (in parallel, collected in order).
    let fk_pos: Vec<Vector3<f64>> = {
        use rayon::prelude::*;
        idx_j
            .par_iter()
            .map_init(
                || vec![0.0; n],
                |q, &k| {
                    for (i, qi) in q.iter_mut().enumerate() {
                        *qi = j.q[i][k];
                    }
                    model.fk_unchecked(q).end.trans
                },
            )
            .collect()
    };
    let t_j: Vec<i64> = idx_j.iter().map(|&k| j.t_ns[k]).collect();
    let (t_t, pos_t): (Vec<i64>, Vec<Vector3<f64>>) =
        idx_t.iter().map(|&k| (tr.t_ns[k], tr.pos_m[k])).unzip();
    // pairs over at most three times 1.5 steps
    let (gap_j, gap_t) = (3.0 * (step_j as f64 * 1.5), 3.0 * (step_t as f64 * 1.5));
    let (tf, vf) = speed_profile(&t_j, &fk_pos, gap_j);
    let (tt, vt) = speed_profile(&t_t, &pos_t, gap_t);
    (
        Profile {
            t: tf,
            v: vf,
            max_gap: gap_j,
        },
        Profile {
            t: tt,
            v: vt,
            max_gap: gap_t,
        },
    )
}

/// Estimates the tracker clock against the controller clock from the tool speed profiles.
pub fn estimate_clock(
    model: &Model,
    j: &Joints,
    tr: &Tracker,
    p: &PosesParams,
) -> Result<ClockFit, PosesError> {
    let (fk_p, tr_p) = speed_profiles(model, j, tr);
    let (fk_i, tr_i) = (fk_p.interp(), tr_p.interp());
    let (t0, t1) = (j.t_ns[0] as f64, j.t_ns[j.t_ns.len() - 1] as f64);
    let make_grid = |step: f64, lo: f64, hi: f64| -> (Vec<f64>, Vec<Option<f64>>) {
        let mut g = Vec::new();
        let mut x = lo;
        while x <= hi {
            g.push(x);
            x += step;
        }
        let mut hint = 0;
        let v = g.iter().map(|&x| fk_i.at(x, &mut hint)).collect();
        (g, v)
    };
    // Coarse: 20 ms over ±clock_search_s around the difference of first timestamps.
    let a0 = (tr.t_ns[0] - j.t_ns[0]) as f64;
    let range = p.clock_search_s * 1e9;
    let (g, gv) = make_grid(50e6, t0, t1);
    let steps = ((2.0 * range) / 20e6).ceil() as usize;
    // every 200 ms first, then 20 ms around the three best peaks of those
    let (a_coarse, c_coarse) = scan_offset(&g, &gv, &tr_i, (a0 - range, a0 + range, steps), 0.0, 10, 3);
    if c_coarse < 0.5 {
        return Err(PosesError::NoClock(c_coarse));
    }
    // Fine: local offsets on four segments give offset and drift.
    let (g, gv) = make_grid(5e6, t0, t1);
    // (every 4 ms first, then 0.5 ms around the best; the segments on the rayon pool, in order)
    let segs = 4;
    let pts: Vec<(f64, f64)> = {
        use rayon::prelude::*;
        (0..segs)
            .into_par_iter()
            .filter_map(|s| {
                let lo = g.len() * s / segs;
                let hi = g.len() * (s + 1) / segs;
                let (a, c) = scan_offset(
                    &g[lo..hi],
                    &gv[lo..hi],
                    &tr_i,
                    (a_coarse - 40e6, a_coarse + 40e6, 160),
                    0.0,
                    8,
                    1,
                );
                (c > 0.5).then(|| (0.5 * (g[lo] + g[hi - 1]), a))
            })
            .collect()
    };
    // local offset(t) = a + b·t (least squares); fall back to no drift with < 2 segments.
    let (a, b) = fit_line(&pts).unwrap_or((a_coarse, 0.0));
    // Final refinement of the offset with the drift fixed, over the whole session.
    // (every 0.5 ms first, then 0.1 ms around the best)
    let (a, c) = scan_offset(&g, &gv, &tr_i, (a - 2e6, a + 2e6, 40), b, 5, 1);
    Ok(ClockFit {
        offset_ns: a,
        drift: b,
        correlation: c,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigen_mean_of_quaternions() {
        let q = crate::lie::Se3::exp(&crate::lie::Twist::new(0.0, 0.0, 0.0, 0.3, -0.2, 0.1)).quat_wxyz();
        // the same rotation with both signs averages to itself
        let neg = q.map(|x| -x);
        let m = crate::geometry::mean_quaternion(&[q, neg, q]);
        assert!(crate::geometry::quat_angle(&m, &q) < 1e-7);
    }

    #[test]
    fn interleaved_correlations_equal_one_at_a_time() {
        // A speed profile with a gap, and a grid with holes: every lane bit for bit.
        let t: Vec<f64> = (0..400)
            .filter(|k| !(200..210).contains(k))
            .map(|k| k as f64 * 40.0)
            .collect();
        let v: Vec<f64> = t.iter().map(|x| (x * 1e-3).sin().abs() + 1e-3 * x).collect();
        let tr = Interp {
            t: &t,
            v: &v,
            max_gap: 120.0,
        };
        let grid: Vec<f64> = (0..3000).map(|k| k as f64 * 5.0).collect();
        let fk: Vec<Option<f64>> = grid
            .iter()
            .map(|x| (x % 700.0 > 30.0).then(|| (x * 1e-3 + 0.01).sin().abs()))
            .collect();
        let a: [f64; LANES] = std::array::from_fn(|k| -300.0 + 77.7 * k as f64);
        for b in [0.0, 2e-5] {
            let got = correlations(&grid, &fk, &tr, a, b);
            for k in 0..LANES {
                let want = correlation(&grid, &fk, &tr, a[k], b);
                assert_eq!(got[k].to_bits(), want.to_bits(), "lane {k}, b {b}");
            }
        }
    }

    #[test]
    fn strided_scan_finds_the_exhaustive_scans_offset() {
        // Bumps of speed at irregular times (a move every 3.3 s or so), the tracker's the
        // same 1.234 s later with some noise: every search equals scoring every offset.
        let bump = |x: f64| -> f64 {
            let starts = [1.0, 4.1, 7.7, 10.6, 14.2, 17.0, 20.9, 24.1, 27.3, 30.8];
            starts
                .iter()
                .enumerate()
                .map(|(k, &s)| {
                    let u = (x - s) / (0.8 + 0.1 * k as f64);
                    if (0.0..1.0).contains(&u) {
                        (1.0 + 0.2 * k as f64) * (std::f64::consts::PI * u).sin()
                    } else {
                        0.0
                    }
                })
                .sum()
        };
        let tf: Vec<f64> = (0..850).map(|k| k as f64 * 0.04).collect();
        let vf: Vec<f64> = tf.iter().map(|&x| bump(x)).collect();
        let tt: Vec<f64> = (0..850).map(|k| k as f64 * 0.04 + 0.013).collect();
        let vt: Vec<f64> = tt
            .iter()
            .enumerate()
            .map(|(k, &x)| bump(x - 1.234) + 1e-3 * ((k * 7919) % 13) as f64)
            .collect();
        let fk_i = Interp {
            t: &tf,
            v: &vf,
            max_gap: 0.2,
        };
        let tr = Interp {
            t: &tt,
            v: &vt,
            max_gap: 0.2,
        };
        let grid: Vec<f64> = (0..6000).map(|k| k as f64 * 0.005).collect();
        let mut hint = 0;
        let fk: Vec<Option<f64>> = grid.iter().map(|&x| fk_i.at(x, &mut hint)).collect();
        for (range, stride, keep) in [
            ((-5.0, 5.0, 500), 10, 3),
            ((1.0, 1.5, 160), 8, 1),
            ((1.2, 1.25, 40), 5, 1),
            ((-5.0, 5.0, 500), 7, 1),
        ] {
            let all = scan_offset(&grid, &fk, &tr, range, 0.0, 1, 1);
            let got = scan_offset(&grid, &fk, &tr, range, 0.0, stride, keep);
            assert_eq!(
                (got.0.to_bits(), got.1.to_bits()),
                (all.0.to_bits(), all.1.to_bits()),
                "{range:?} stride {stride}"
            );
            assert!((all.0 - 1.234).abs() < 0.005 && all.1 > 0.99, "{all:?}");
        }
    }

    #[test]
    fn dwell_windows_of_a_step_profile() {
        // 100 Hz: still 0–2 s, move 2–3 s, still 3–5 s.
        let mut j = Joints::default();
        let mut q = Vec::new();
        for k in 0..500 {
            let t = k as f64 * 0.01;
            j.t_ns.push((t * 1e9) as i64);
            j.source_row.push(k + 1);
            q.push(if t < 2.0 {
                0.0
            } else if t < 3.0 {
                (t - 2.0) * 0.5
            } else {
                0.5
            });
        }
        j.q = vec![q];
        let w = dwell_windows(&j, &PosesParams::default());
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].1 < 2_000_000_000 && w[1].0 > 3_000_000_000);
    }
}
