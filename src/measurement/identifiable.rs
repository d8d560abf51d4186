//! Which quantities a measurement kind identifies on a robot: the kind's rule
//! ([`Unknowns::for_kind`], the sets of [`super::unknowns`]' docs) and the rank test that
//! cuts a candidate to the columns the kind can identify ([`identifiable_subset`]). Apart from
//! [`super::unknowns`] (the data type, which the kinds' Jacobians take) so that the kinds and
//! the unknowns do not import each other.

use super::{MeasurementKind, Shape, Unknowns};
use crate::identification::ParameterSet;
use crate::model::Model;
use nalgebra::Vector3;

impl Unknowns {
    /// The identifiable set of `kind` for `model` (the sets of [`super::unknowns`]' docs).
    pub fn for_kind(model: &Model, kind: MeasurementKind, n_markers: usize) -> Self {
        let mut frames = ParameterSet::identifiable(model);
        let tool = model.n_joints();
        let k = kind.get();
        frames
            .columns
            .retain(|&(f, c)| f != tool || k.identifies_tool_component(c));
        let n_markers = if kind.estimates_offsets() { n_markers } else { 0 };
        Unknowns {
            frames,
            compliance: Vec::new(),
            n_markers,
        }
    }
}

/// The largest subset of `columns` (frame components, kept in this order of preference)
/// that the kind can identify on this robot together with the `n_markers` offsets, proved
/// as the full set's rule is: by the rank of the kind's stacked Jacobian at 24 generic
/// poses (seeded, uniform within the joint limits, revolute ones within ±π), a column kept
/// when its part orthogonal to the columns kept before it is more than 1e-7 of its norm
/// (modified Gram–Schmidt, twice). Point kinds take the tool origin (`point`) or generic
/// marker offsets (`markers`). Returned in (frame, component) order.
///
/// A candidate built by a rule (base + joint offsets + tool) can be rank-deficient on a
/// particular robot — a prismatic joint along the next joint's axis makes the base's ωz and
/// that joint's offset one parameter — and this drops the later of such columns.
pub fn identifiable_subset(
    model: &Model,
    kind: MeasurementKind,
    n_markers: usize,
    columns: &[(usize, usize)],
) -> Vec<(usize, usize)> {
    use rand::{RngExt, SeedableRng};
    let n = model.n_joints();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x1d_5e7);
    let offsets: Vec<Vector3<f64>> = (0..n_markers)
        .map(|j| {
            let j = j as f64;
            Vector3::new(0.03 + 0.02 * j, 0.01 + 0.03 * j, 0.05 - 0.01 * j)
        })
        .collect();
    let points: Vec<Vector3<f64>> = match kind.shape() {
        Shape::Poses => Vec::new(),
        Shape::Points if kind.estimates_offsets() => offsets,
        Shape::Points => vec![Vector3::zeros()],
    };
    let params = ParameterSet {
        columns: columns.to_vec(),
        n_frames: n + 1,
    };
    let m = columns.len();
    let n_off = 3 * points.len() * usize::from(kind.estimates_offsets());
    // Columns of the stacked Jacobian: the offsets' first (always kept), then the frames'.
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); n_off + m];
    let mut k = vec![0.0; 6 * m];
    for _ in 0..24 {
        let q: Vec<f64> = model
            .joints
            .iter()
            .map(|j| {
                let bound = if j.kind == crate::model::JointKind::Revolute {
                    std::f64::consts::PI
                } else {
                    0.5
                };
                let (lo, hi) = (j.lower.max(-bound), j.upper.min(bound));
                if hi > lo { rng.random_range(lo..hi) } else { lo }
            })
            .collect();
        let fk = model.fk_unchecked(&q);
        crate::identification::jacobian_from_fk(&fk, &params, &mut k);
        if points.is_empty() {
            for r in 0..6 {
                for c in 0..m {
                    cols[n_off + c].push(k[r * m + c]);
                }
            }
            continue;
        }
        for (j, pt) in points.iter().enumerate() {
            // [I, −p̂] K at the point p = T p_tool; a marker's offset enters through R.
            let p = fk.end.transform_point(pt);
            for r in 0..3 {
                let (a, b) = ((r + 1) % 3, (r + 2) % 3);
                for c in 0..m {
                    // (−p̂ ω)_r = (ω × p)_r = ω_a p_b − ω_b p_a
                    let w = |i: usize| k[(3 + i) * m + c];
                    cols[n_off + c].push(k[r * m + c] + w(a) * p[b] - w(b) * p[a]);
                }
                for o in 0..n_off {
                    let own = o / 3 == j;
                    cols[o].push(if own { fk.end.rot[(r, o % 3)] } else { 0.0 });
                }
            }
        }
    }
    let mut basis: Vec<Vec<f64>> = Vec::new();
    let mut keep = Vec::new();
    for (i, col) in cols.into_iter().enumerate() {
        let norm = col.iter().map(|x| x * x).sum::<f64>().sqrt();
        let mut v = col;
        for _ in 0..2 {
            for b in &basis {
                let d: f64 = v.iter().zip(b).map(|(x, y)| x * y).sum();
                v.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
            }
        }
        let rest = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm > 0.0 && rest > 1e-7 * norm {
            v.iter_mut().for_each(|x| *x /= rest);
            basis.push(v);
            if i >= n_off {
                keep.push(columns[i - n_off]);
            }
        }
    }
    keep.sort();
    keep
}
