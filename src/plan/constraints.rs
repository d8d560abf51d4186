//! Task-space constraints on a candidate joint vector: is the robot clear of the floor, the
//! keep-out boxes and itself, and can the tracker measure the target?
//!
//! The robot is a chain of capsules: one from each frame origin T_{0,i} to the next, with the
//! model's `capsule_radius_m` (or the cell's default); zero-length links (spherical joints)
//! are merged. Checks, in order — the first that fails is the reason a candidate is rejected:
//! 1. `floor`: every capsule but the base link above the floor plane, z − r ≥ floor_z;
//! 2. `keep_out`: no capsule within r of a keep-out box;
//! 3. `self_collision`: capsules two or more links apart do not overlap (distance between
//!    their axes, each shortened by its radius at both ends, ≥ r_a + r_b);
//! 4. `distance`: ‖p − p_tracker‖ within the tracker's range;
//! 5. `elevation`: asin(d_z / ‖d‖) within limits, d = the target seen in the tracker frame;
//! 6. `incidence`: the angle between the target axis (tool frame) and the line to the
//!    tracker within the target's cone (the SMR acceptance angle, or a T-Mac / marker body
//!    facing the sensor);
//! 7. `line_of_sight`: the beam from the tracker to the target clears every capsule but the
//!    tool's own and every keep-out box.

use super::capsule::{Capsule, capsules, segment_distance};
use super::cell::Cell;
use crate::model::Model;
use nalgebra::Vector3;

/// Why a candidate was rejected (or `Ok`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Reason {
    Ok,
    Floor,
    KeepOut,
    SelfCollision,
    Distance,
    Elevation,
    Incidence,
    LineOfSight,
}

impl Reason {
    pub const REJECTIONS: [Reason; 7] = [
        Reason::Floor,
        Reason::KeepOut,
        Reason::SelfCollision,
        Reason::Distance,
        Reason::Elevation,
        Reason::Incidence,
        Reason::LineOfSight,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Reason::Ok => "ok",
            Reason::Floor => "floor",
            Reason::KeepOut => "keep_out",
            Reason::SelfCollision => "self_collision",
            Reason::Distance => "distance",
            Reason::Elevation => "elevation",
            Reason::Incidence => "incidence",
            Reason::LineOfSight => "line_of_sight",
        }
    }
}

/// What a candidate looks like to the tracker.
#[derive(Clone, Debug, PartialEq)]
pub struct Sight {
    /// The target (tool origin) in the base frame.
    pub target_m: Vector3<f64>,
    pub distance_m: f64,
    pub elevation_rad: f64,
    pub incidence_rad: f64,
    pub reason: Reason,
}

/// Distance from segment ab to an axis-aligned box (0 when they meet): the distance from the
/// segment's points to the box is convex along the segment, so a golden-section search finds
/// its minimum.
pub fn segment_box_distance(a: &Vector3<f64>, b: &Vector3<f64>, min: &[f64; 3], max: &[f64; 3]) -> f64 {
    let dist = |t: f64| {
        let p = a + (b - a) * t;
        let d: Vector3<f64> = Vector3::from_fn(|i, _| (min[i] - p[i]).max(0.0).max(p[i] - max[i]));
        d.norm()
    };
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..60 {
        let (m1, m2) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if dist(m1) <= dist(m2) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    dist(0.5 * (lo + hi)).min(dist(0.0)).min(dist(1.0))
}

/// The segment shortened by `by` at both ends (a point if it is shorter than 2·by).
fn shortened(c: &Capsule, by: f64) -> (Vector3<f64>, Vector3<f64>) {
    let d = c.b - c.a;
    let len = d.norm();
    if len <= 2.0 * by {
        let m = c.a + d * 0.5;
        (m, m)
    } else {
        let u = d / len;
        (c.a + u * by, c.b - u * by)
    }
}

fn robot_reason(caps: &[Capsule], cell: &Cell) -> Reason {
    // The first capsule is the base link, standing on its mounting: it is not checked.
    if caps
        .iter()
        .skip(1)
        .any(|c| c.a.z.min(c.b.z) - c.r < cell.robot.floor_z_m)
    {
        return Reason::Floor;
    }
    if caps.iter().any(|c| {
        cell.keep_out
            .iter()
            .any(|k| segment_box_distance(&c.a, &c.b, &k.min_m, &k.max_m) < c.r)
    }) {
        return Reason::KeepOut;
    }
    for i in 0..caps.len() {
        for j in (i + 2)..caps.len() {
            let (a1, b1) = shortened(&caps[i], caps[i].r);
            let (a2, b2) = shortened(&caps[j], caps[j].r);
            if segment_distance(&a1, &b1, &a2, &b2) < caps[i].r + caps[j].r {
                return Reason::SelfCollision;
            }
        }
    }
    Reason::Ok
}

/// Checks a candidate joint vector against the cell (see the module docs).
pub fn check(model: &Model, cell: &Cell, q: &[f64]) -> Sight {
    let fk = model.fk_unchecked(q);
    let target = fk.end.trans;
    let t_bt = cell.t_base_tracker();
    let p_tr = t_bt.trans;
    let to_target = target - p_tr;
    let distance = to_target.norm();
    let d_tracker = t_bt.rot.transpose() * to_target;
    let elevation = (d_tracker.z / distance.max(1e-12)).clamp(-1.0, 1.0).asin();
    let axis = fk.end.rot * cell.target_axis();
    let incidence = axis
        .dot(&(-to_target / distance.max(1e-12)))
        .clamp(-1.0, 1.0)
        .acos();
    let mut sight = Sight {
        target_m: target,
        distance_m: distance,
        elevation_rad: elevation,
        incidence_rad: incidence,
        reason: Reason::Ok,
    };
    let caps = capsules(model, cell.robot.default_capsule_radius_m, q);
    sight.reason = robot_reason(&caps, cell);
    if sight.reason != Reason::Ok {
        return sight;
    }
    let tr = &cell.tracker;
    sight.reason = if !(distance >= tr.distance_m[0] && distance <= tr.distance_m[1]) {
        Reason::Distance
    } else if !(elevation >= tr.elevation_deg[0].to_radians()
        && elevation <= tr.elevation_deg[1].to_radians())
    {
        Reason::Elevation
    } else if incidence > cell.target.cone_deg.to_radians() {
        Reason::Incidence
    } else if blocked(&caps, cell, &p_tr, &target) {
        Reason::LineOfSight
    } else {
        Reason::Ok
    };
    sight
}

/// Whether the beam from the tracker to the target passes through a link (but the one that
/// holds the target) or a keep-out box.
fn blocked(caps: &[Capsule], cell: &Cell, from: &Vector3<f64>, to: &Vector3<f64>) -> bool {
    let last = caps.len().saturating_sub(1);
    caps[..last]
        .iter()
        .any(|c| segment_distance(from, to, &c.a, &c.b) < c.r)
        || cell
            .keep_out
            .iter()
            .any(|k| segment_box_distance(from, to, &k.min_m, &k.max_m) == 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::capsule::point_segment_distance;

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    #[test]
    fn segment_distances() {
        // Crossing at right angles 1 apart.
        let d = segment_distance(
            &v(-1.0, 0.0, 0.0),
            &v(1.0, 0.0, 0.0),
            &v(0.0, -1.0, 1.0),
            &v(0.0, 1.0, 1.0),
        );
        assert!((d - 1.0).abs() < 1e-12);
        // Parallel, offset, overlapping.
        let d = segment_distance(
            &v(0.0, 0.0, 0.0),
            &v(1.0, 0.0, 0.0),
            &v(0.5, 0.3, 0.0),
            &v(2.0, 0.3, 0.0),
        );
        assert!((d - 0.3).abs() < 1e-12);
        // End to end.
        let d = segment_distance(
            &v(0.0, 0.0, 0.0),
            &v(1.0, 0.0, 0.0),
            &v(2.0, 0.0, 0.0),
            &v(3.0, 0.0, 0.0),
        );
        assert!((d - 1.0).abs() < 1e-12);
        // Degenerate (points).
        let d = segment_distance(
            &v(0.0, 0.0, 0.0),
            &v(0.0, 0.0, 0.0),
            &v(0.0, 2.0, 0.0),
            &v(0.0, 2.0, 0.0),
        );
        assert!((d - 2.0).abs() < 1e-12);
        let b = ([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]);
        assert_eq!(
            segment_box_distance(&v(-1.0, 0.5, 0.5), &v(2.0, 0.5, 0.5), &b.0, &b.1),
            0.0
        );
        let d = segment_box_distance(&v(-1.0, 0.5, 2.0), &v(2.0, 0.5, 2.0), &b.0, &b.1);
        assert!((d - 1.0).abs() < 1e-9, "{d}");
        assert!(
            (point_segment_distance(&v(0.5, 1.0, 0.0), &v(0.0, 0.0, 0.0), &v(1.0, 0.0, 0.0)) - 1.0).abs()
                < 1e-12
        );
    }

    #[test]
    fn a_folded_chain_collides_and_a_straight_one_does_not() {
        let cell: Cell = toml::from_str(crate::plan::tests::cell_text()).unwrap();
        let cap = |a: Vector3<f64>, b: Vector3<f64>, frame| Capsule { a, b, r: 0.05, frame };
        let straight = vec![
            cap(v(0.0, 0.0, 0.0), v(0.0, 0.0, 0.3), 0),
            cap(v(0.0, 0.0, 0.3), v(0.0, 0.0, 0.8), 1),
            cap(v(0.0, 0.0, 0.8), v(0.0, 0.0, 1.3), 2),
        ];
        assert_eq!(robot_reason(&straight, &cell), Reason::Ok);
        // The forearm folded back down along the base column (0.08 m beside it).
        let folded = vec![
            straight[0].clone(),
            cap(v(0.0, 0.0, 0.3), v(0.0, 0.0, 0.8), 1),
            cap(v(0.0, 0.0, 0.8), v(0.08, 0.0, 0.05), 2),
        ];
        assert_eq!(robot_reason(&folded, &cell), Reason::SelfCollision);
        let low = vec![straight[0].clone(), cap(v(0.0, 0.0, 0.3), v(1.0, 0.0, -0.4), 1)];
        assert_eq!(robot_reason(&low, &cell), Reason::Floor);
    }
}
