//! Kinematic chains of URDF-style joints (a fixed origin, then a motion about / along an
//! arbitrary axis) and their local POE form (eq. 1 of the paper, with every joint about or
//! along local z). Math only: no files.
//!
//! A URDF chain is T = Π_k O_k · M_k(q_k), with M_k = I (fixed), exp([a_k]× q) (revolute)
//! or Trans(a_k q) (prismatic). With R_k a rotation that takes e_z to the unit axis a_k
//! (`align_z_to`), exp([a]× q) = R_k Rz(q) R_kᵀ and Trans(a q) = R_k Tz(q) R_kᵀ, so the chain
//! becomes T_{0,1}(0) e^{ŝ1 q1} T_{1,2}(0) … T_{n,n+1}(0) with
//!   T_{i-1,i}(0) = R_{i-1}ᵀ · (fixed origins since the previous moving joint) · O_i · R_i
//!   T_{n,n+1}(0) = R_nᵀ · (fixed origins after the last moving joint) · T_tool,  R_0 = I.

use crate::lie::Se3;
use nalgebra::{Matrix3, Vector3};

/// Joint type of a chain element.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChainKind {
    Fixed,
    Revolute,
    Continuous,
    Prismatic,
}

impl ChainKind {
    pub fn is_moving(self) -> bool {
        self != ChainKind::Fixed
    }
}

/// One URDF joint of a chain: origin O (parent link → joint frame), unit axis in the joint
/// frame, limits (rad or m; ±inf for continuous).
#[derive(Clone, Debug, PartialEq)]
pub struct ChainJoint {
    pub name: String,
    pub kind: ChainKind,
    pub origin: Se3,
    pub axis: Vector3<f64>,
    pub lower: f64,
    pub upper: f64,
}

/// R = Rz(yaw) Ry(pitch) Rx(roll), the URDF `rpy` convention (fixed axes x, y, z).
pub fn rpy_to_rot(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    Matrix3::new(
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
        -sp,
        cp * sr,
        cp * cr,
    )
}

/// Inverse of [`rpy_to_rot`], stable at and near gimbal lock: yaw = atan2(r10, r00); with
/// M1 = Rz(−yaw) R = Ry(pitch) Rx(roll), pitch = atan2(−M1₂₀, M1₀₀); with
/// M = Ry(−pitch) M1 = Rx(roll), roll = atan2(M₂₁, M₂₂). Near pitch = ±π/2 the yaw is poorly
/// determined, but roll is then fitted to it, so R is reproduced to rounding.
pub fn rot_to_rpy(r: &Matrix3<f64>) -> [f64; 3] {
    let yaw = r[(1, 0)].atan2(r[(0, 0)]);
    let m1 = rpy_to_rot(0.0, 0.0, -yaw) * r;
    let pitch = (-m1[(2, 0)]).atan2(m1[(0, 0)]);
    let m = rpy_to_rot(0.0, -pitch, 0.0) * m1;
    [m[(2, 1)].atan2(m[(2, 2)]), pitch, yaw]
}

/// Transform from a URDF `<origin xyz rpy>`.
pub fn xyz_rpy(v: [f64; 6]) -> Se3 {
    Se3::new(rpy_to_rot(v[3], v[4], v[5]), Vector3::new(v[0], v[1], v[2]))
}

/// (xyz, rpy) of a transform, for a URDF `<origin>`.
pub fn to_xyz_rpy(t: &Se3) -> [f64; 6] {
    let r = rot_to_rpy(&t.rot);
    [t.trans.x, t.trans.y, t.trans.z, r[0], r[1], r[2]]
}

/// The rotation R with R e_z = a for a unit axis a. For a_z ≥ 0 the smallest rotation,
/// R = I + [v]× + [v]×² / (1 + c) with v = e_z × a, c = a_z (Rodrigues); for a_z < 0, where
/// 1/(1 + c) loses precision, R = Rx(π) R' with R' that formula for a' = Rx(π) a (a'_z > 0).
/// Exact (entries 0 / ±1) for the coordinate axes.
pub fn align_z_to(a: &Vector3<f64>) -> Matrix3<f64> {
    let rodrigues = |a: &Vector3<f64>| {
        let v = Vector3::new(-a.y, a.x, 0.0); // e_z × a
        let vx = crate::lie::hat3(&v);
        Matrix3::identity() + vx + vx * vx / (1.0 + a.z)
    };
    if a.z >= 0.0 {
        rodrigues(a)
    } else {
        let flip = Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
        flip * rodrigues(&Vector3::new(a.x, -a.y, -a.z))
    }
}

/// The local POE frames of a chain: n + 1 frames for n moving joints (formula in the module
/// doc), and for each frame the indices of the chain joints folded into it.
pub fn local_frames(chain: &[ChainJoint], tool: &Se3) -> (Vec<Se3>, Vec<Vec<usize>>) {
    let mut frames = Vec::new();
    let mut groups = Vec::new();
    let mut acc = Se3::identity();
    let mut group = Vec::new();
    for (k, j) in chain.iter().enumerate() {
        acc = acc * j.origin;
        group.push(k);
        if j.kind.is_moving() {
            let r = align_z_to(&j.axis);
            frames.push(acc * Se3::new(r, Vector3::zeros()));
            groups.push(std::mem::take(&mut group));
            acc = Se3::new(r.transpose(), Vector3::zeros());
        }
    }
    frames.push(acc * *tool);
    groups.push(group);
    (frames, groups)
}

/// Where a calibrated frame is written back into a URDF chain.
#[derive(Clone, Debug, PartialEq)]
pub struct OriginUpdate {
    /// Model frame index (0-based: T_{i-1,i} is i − 1).
    pub frame: usize,
    /// Chain joint whose origin changes; `None`: the tool frame has no fixed joint after the
    /// last moving joint, so a new fixed joint (from the tip link) must carry it.
    pub joint: Option<usize>,
    /// New origin of that joint (parent link → joint frame).
    pub origin: Se3,
}

/// New joint origins that make `chain` (axes unchanged) reproduce the local frames
/// `frames` (n + 1 of them, e.g. calibrated), inverting [`local_frames`]: for moving joint i,
/// O_i' = P_iᵀ… i.e. O_i' = P_i⁻¹ · R_{i-1} · T_{i-1,i}' · R_iᵀ, where P_i is the product of
/// the fixed origins folded into frame i before O_i; for the tool frame the last fixed joint
/// after the last moving joint gets O' = P⁻¹ · R_n · T_{n,n+1}' · T_tool⁻¹. With
/// `keep_tool`, the tool frame is not written.
pub fn origin_updates(
    chain: &[ChainJoint],
    frames: &[Se3],
    tool: &Se3,
    keep_tool: bool,
) -> Vec<OriginUpdate> {
    let (_, groups) = local_frames(chain, tool);
    let mut out = Vec::new();
    let mut r_prev = Matrix3::identity();
    let last = groups.len() - 1;
    for (i, g) in groups.iter().enumerate() {
        let lead = |n: usize| g[..n].iter().fold(Se3::identity(), |t, &k| t * chain[k].origin);
        let rp = Se3::new(r_prev, Vector3::zeros());
        if i < last {
            let Some((&m, _)) = g.split_last() else { continue };
            let r = align_z_to(&chain[m].axis);
            let target = rp * frames[i] * Se3::new(r.transpose(), Vector3::zeros());
            out.push(OriginUpdate {
                frame: i,
                joint: Some(m),
                origin: lead(g.len() - 1).inverse() * target,
            });
            r_prev = r;
        } else if !keep_tool {
            let target = rp * frames[i] * tool.inverse();
            match g.split_last() {
                Some((&k, _)) => out.push(OriginUpdate {
                    frame: i,
                    joint: Some(k),
                    origin: lead(g.len() - 1).inverse() * target,
                }),
                None => out.push(OriginUpdate {
                    frame: i,
                    joint: None,
                    origin: target,
                }),
            }
        }
    }
    out
}

/// FK of a URDF-style chain, T = Π O_k M_k(q_k) · T_tool (q: one value per moving joint).
pub fn chain_fk(chain: &[ChainJoint], q: &[f64], tool: &Se3) -> Se3 {
    let mut t = Se3::identity();
    let mut qi = q.iter();
    for j in chain {
        t = t * j.origin;
        if j.kind.is_moving() {
            let v = qi.next().copied().unwrap_or(0.0);
            let m = match j.kind {
                ChainKind::Prismatic => Se3::from_translation(j.axis * v),
                _ => Se3::new(crate::lie::so3_exp(&(j.axis * v)), Vector3::zeros()),
            };
            t = t * m;
        }
    }
    t * *tool
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Joint, JointKind, Model};
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn rand_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
        loop {
            let v = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if v.norm() > 0.1 && v.norm() < 1.0 {
                return v.normalize();
            }
        }
    }

    fn rand_pose(rng: &mut ChaCha8Rng) -> Se3 {
        let r: [f64; 6] = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
        xyz_rpy([r[0] * 0.1, r[1] * 0.1, r[2] * 0.1, r[3], r[4] * 0.5, r[5]])
    }

    #[test]
    fn rpy_round_trip_including_gimbal_lock() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut cases: Vec<[f64; 3]> = (0..200)
            .map(|_| {
                [
                    rng.random_range(-3.1..3.1),
                    rng.random_range(-1.5..1.5),
                    rng.random_range(-3.1..3.1),
                ]
            })
            .collect();
        let h = std::f64::consts::FRAC_PI_2;
        cases.extend([
            [0.3, h, 0.0],
            [0.3, -h, 0.2],
            [1.0, h - 1e-9, -0.5],
            [0.0, -h + 1e-7, 2.0],
        ]);
        for c in cases {
            let r = rpy_to_rot(c[0], c[1], c[2]);
            let back = rot_to_rpy(&r);
            let r2 = rpy_to_rot(back[0], back[1], back[2]);
            assert!((r - r2).abs().max() < 2e-15 * 8.0, "{c:?} -> {back:?}");
        }
        // The URDF convention: rpy = (0, 0, yaw) is a rotation about z.
        let r = rpy_to_rot(0.0, 0.0, 0.5);
        assert!((r[(0, 1)] + 0.5f64.sin()).abs() < 1e-16);
    }

    #[test]
    fn axis_alignment_maps_z_to_the_axis() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut axes: Vec<Vector3<f64>> = (0..100).map(|_| rand_unit(&mut rng)).collect();
        axes.extend([
            Vector3::x(),
            -Vector3::x(),
            Vector3::y(),
            -Vector3::y(),
            Vector3::z(),
            -Vector3::z(),
            Vector3::new(1e-14, 0.0, -1.0).normalize(),
        ]);
        for a in axes {
            let r = align_z_to(&a);
            assert!((r * Vector3::z() - a).norm() < 1e-15, "{a:?}");
            assert!((r.transpose() * r - Matrix3::identity()).abs().max() < 1e-15);
            assert!((r.determinant() - 1.0).abs() < 1e-15);
        }
        // Coordinate axes give exact matrices.
        let r = align_z_to(&Vector3::y());
        assert_eq!(r * Vector3::z(), Vector3::y());
        assert_eq!(align_z_to(&Vector3::z()), Matrix3::identity());
    }

    fn random_chain(rng: &mut ChaCha8Rng, kinds: &[ChainKind]) -> Vec<ChainJoint> {
        kinds
            .iter()
            .enumerate()
            .map(|(k, &kind)| ChainJoint {
                name: format!("j{k}"),
                kind,
                origin: rand_pose(rng),
                axis: rand_unit(rng),
                lower: -3.0,
                upper: 3.0,
            })
            .collect()
    }

    fn model_of(chain: &[ChainJoint], frames: Vec<Se3>) -> Model {
        let joints = chain
            .iter()
            .filter(|j| j.kind.is_moving())
            .map(|j| Joint {
                name: j.name.clone(),
                kind: if j.kind == ChainKind::Prismatic {
                    JointKind::Prismatic
                } else {
                    JointKind::Revolute
                },
                lower: j.lower,
                upper: j.upper,
            })
            .collect();
        let n = frames.len();
        Model {
            name: "t".into(),
            description: String::new(),
            joints,
            frames,
            frame_names: (0..n).map(|i| format!("T_{i}_{}", i + 1)).collect(),
            source: None,
            capsule_radius_m: vec![None; n],
            mass: None,
            compliance: None,
        }
    }

    /// Fixed joints before, between and after moving joints are folded into the next frame;
    /// FK of the local POE model equals FK of the URDF chain for any axes.
    #[test]
    fn local_frames_reproduce_chain_fk_with_fixed_joints_folded() {
        use ChainKind::*;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let kinds = [
            Fixed, Revolute, Fixed, Fixed, Prismatic, Continuous, Fixed, Revolute, Fixed,
        ];
        let chain = random_chain(&mut rng, &kinds);
        let tool = rand_pose(&mut rng);
        let (frames, groups) = local_frames(&chain, &tool);
        assert_eq!(frames.len(), 5);
        assert_eq!(
            groups,
            vec![vec![0, 1], vec![2, 3, 4], vec![5], vec![6, 7], vec![8]]
        );
        let m = model_of(&chain, frames);
        for _ in 0..20 {
            let q: Vec<f64> = (0..4).map(|_| rng.random_range(-2.0..2.0)).collect();
            let a = chain_fk(&chain, &q, &tool);
            let b = m.fk(&q).unwrap().end;
            assert!((a.to_matrix() - b.to_matrix()).abs().max() < 1e-13);
        }
    }

    /// Writing perturbed (calibrated) frames back as joint origins gives a chain whose FK is
    /// the perturbed model's FK; unchanged frames give back the original origins.
    #[test]
    fn origin_updates_invert_local_frames() {
        use ChainKind::*;
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for kinds in [
            vec![Fixed, Revolute, Revolute, Fixed, Prismatic, Fixed, Fixed],
            vec![Revolute, Fixed, Revolute, Continuous],
        ] {
            let mut chain = random_chain(&mut rng, &kinds);
            let tool = rand_pose(&mut rng);
            let (frames, _) = local_frames(&chain, &tool);
            let same = origin_updates(&chain, &frames, &tool, false);
            for u in &same {
                if let Some(k) = u.joint {
                    let d = (u.origin.to_matrix() - chain[k].origin.to_matrix()).abs().max();
                    assert!(d < 1e-13, "unchanged frame moved joint {k} by {d}");
                }
            }
            let mut cal = frames.clone();
            for f in &mut cal {
                *f = crate::sim::perturb_frame(f, &mut rng, 0.003, 0.01);
            }
            let m = model_of(&chain, cal.clone());
            let ups = origin_updates(&chain, &cal, &tool, false);
            let mut extra = None;
            for u in ups {
                match u.joint {
                    Some(k) => chain[k].origin = u.origin,
                    None => extra = Some(u.origin),
                }
            }
            for _ in 0..10 {
                let n = m.n_joints();
                let q: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
                let tip = extra.map(|e| e * tool).unwrap_or(tool);
                let a = chain_fk(&chain, &q, &tip);
                let b = m.fk(&q).unwrap().end;
                assert!((a.to_matrix() - b.to_matrix()).abs().max() < 1e-13);
            }
        }
    }
}
