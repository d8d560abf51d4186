//! The robot as a chain of capsules (one from each frame origin T_{0,i} to the next, with
//! the model's `capsule_radius_m` or a default), and the segment distances the checks on
//! them need: the geometry shared by the cell file's checks ([`super::cell`]) and the
//! task-space constraints ([`super::constraints`]).

use crate::model::Model;
use nalgebra::Vector3;

/// One link capsule: axis from `a` to `b`, radius `r`, starting at frame `frame`.
#[derive(Clone, Debug, PartialEq)]
pub struct Capsule {
    pub a: Vector3<f64>,
    pub b: Vector3<f64>,
    pub r: f64,
    pub frame: usize,
}

/// The robot's capsules at joint vector `q` (zero-length links merged into the next);
/// a link without a `capsule_radius_m` in the model gets `default_radius_m`.
pub fn capsules(model: &Model, default_radius_m: f64, q: &[f64]) -> Vec<Capsule> {
    let fk = model.fk_unchecked(q);
    let mut pts = vec![(Vector3::zeros(), 0usize)];
    for (k, f) in fk.frames.iter().enumerate() {
        pts.push((f.trans, k));
    }
    let radius = |k: usize| {
        model
            .capsule_radius_m
            .get(k)
            .copied()
            .flatten()
            .unwrap_or(default_radius_m)
    };
    let mut out = Vec::new();
    let mut start = pts[0];
    for &(p, k) in &pts[1..] {
        if (p - start.0).norm() > 1e-6 {
            out.push(Capsule {
                a: start.0,
                b: p,
                r: radius(start.1),
                frame: start.1,
            });
            start = (p, k);
        }
    }
    out
}

/// Distance from point `p` to segment ab.
pub fn point_segment_distance(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let t = if ab.norm_squared() > 0.0 {
        ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - p).norm()
}

/// Shortest distance between segments p1q1 and p2q2 (Ericson, Real-Time Collision Detection
/// 5.1.9).
pub fn segment_distance(p1: &Vector3<f64>, q1: &Vector3<f64>, p2: &Vector3<f64>, q2: &Vector3<f64>) -> f64 {
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.norm_squared(), d2.norm_squared(), d2.dot(&r));
    let eps = 1e-15;
    let (s, t) = if a <= eps && e <= eps {
        (0.0, 0.0)
    } else if a <= eps {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= eps {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut s = if denom > eps {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p1 + d1 * s) - (p2 + d2 * t)).norm()
}
