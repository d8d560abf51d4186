//! The order a robot visits the planned poses in: a short joint-space path.
//!
//! The time to move between two joint vectors is max_i |Δq_i| / v_i (the slowest joint,
//! joints moving together at their speed limits v_i). The tour starts at the pose nearest the
//! start vector, grows by nearest neighbour, then 2-opt reverses segments while that shortens
//! it (an open path: the robot does not return).

/// Time (s) from `a` to `b` with joint speeds `v` (rad/s or m/s).
pub fn move_time(a: &[f64], b: &[f64], v: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .zip(v)
        .map(|((x, y), s)| (x - y).abs() / s)
        .fold(0.0, f64::max)
}

/// Total time of visiting `qs` in `order` from `start`.
pub fn path_time(start: &[f64], qs: &[Vec<f64>], order: &[usize], v: &[f64]) -> f64 {
    let mut t = 0.0;
    let mut at = start;
    for &k in order {
        t += move_time(at, &qs[k], v);
        at = &qs[k];
    }
    t
}

/// A short visiting order of `qs` from `start` (nearest neighbour, then 2-opt; ties by index,
/// so the result is deterministic).
pub fn order(start: &[f64], qs: &[Vec<f64>], v: &[f64]) -> Vec<usize> {
    let n = qs.len();
    let mut left: Vec<usize> = (0..n).collect();
    let mut tour = Vec::with_capacity(n);
    let mut at = start.to_vec();
    while !left.is_empty() {
        let (pos, _) = left
            .iter()
            .enumerate()
            .map(|(p, &k)| (p, move_time(&at, &qs[k], v)))
            .fold((0, f64::INFINITY), |b, x| if x.1 < b.1 { x } else { b });
        let k = left.remove(pos);
        at = qs[k].clone();
        tour.push(k);
    }
    // 2-opt on the open path: reverse tour[i..=j] when that is shorter.
    let mut best = path_time(start, qs, &tour, v);
    let mut improved = true;
    while improved {
        improved = false;
        for i in 0..n {
            for j in (i + 1)..n {
                tour[i..=j].reverse();
                let t = path_time(start, qs, &tour, v);
                if t < best - 1e-12 {
                    best = t;
                    improved = true;
                } else {
                    tour[i..=j].reverse();
                }
            }
        }
    }
    tour
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orders_points_on_a_line_and_never_lengthens_the_tour() {
        let qs: Vec<Vec<f64>> = [5.0, 1.0, 4.0, 2.0, 3.0].iter().map(|x| vec![*x, 0.0]).collect();
        let v = [1.0, 1.0];
        let o = order(&[0.0, 0.0], &qs, &v);
        let visited: Vec<f64> = o.iter().map(|&k| qs[k][0]).collect();
        assert_eq!(visited, [1.0, 2.0, 3.0, 4.0, 5.0]);
        assert!((path_time(&[0.0, 0.0], &qs, &o, &v) - 5.0).abs() < 1e-12);
        // Joint speeds weigh the axes: the slow joint dominates.
        assert_eq!(move_time(&[0.0, 0.0], &[1.0, 1.0], &[1.0, 0.5]), 2.0);
        let mut rng = 7u64;
        let mut r = || {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (rng >> 33) as f64 / (1u64 << 31) as f64
        };
        let qs: Vec<Vec<f64>> = (0..25).map(|_| vec![r(), r(), r()]).collect();
        let v = [1.0, 2.0, 0.5];
        let identity: Vec<usize> = (0..25).collect();
        let o = order(&[0.0; 3], &qs, &v);
        assert!(path_time(&[0.0; 3], &qs, &o, &v) <= path_time(&[0.0; 3], &qs, &identity, &v));
        let mut sorted = o.clone();
        sorted.sort();
        assert_eq!(sorted, identity);
    }
}
