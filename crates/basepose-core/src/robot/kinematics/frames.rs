//! The chain's internal model: rigid frames as plain arrays, fixed transforms classified
//! for cheap products, joint motions, and the folding of a fixed rotation about a joint's axis
//! into its angle.

use super::*;

/// A rigid transform as plain column arrays: the hot loop's own type, so that every index
/// is a constant and the compiler unrolls it (converted to [`Pose`] at the boundary).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Frame {
    /// Rotation columns.
    pub(crate) r: [[f64; 3]; 3],
    pub(crate) t: [f64; 3],
}

impl Frame {
    pub(crate) const IDENTITY: Frame = Frame {
        r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        t: [0.0; 3],
    };

    pub(crate) fn from_pose(p: &Pose) -> Self {
        Frame {
            r: p.rotation.data.0,
            t: [p.translation.x, p.translation.y, p.translation.z],
        }
    }

    pub(crate) fn to_pose(self) -> Pose {
        Pose::new(
            Matrix3::from_data(ArrayStorage(self.r)),
            Vector3::new(self.t[0], self.t[1], self.t[2]),
        )
    }

    #[inline(always)]
    pub(crate) fn rotate(&self, v: &[f64; 3]) -> [f64; 3] {
        let r = &self.r;
        [
            r[0][0] * v[0] + r[1][0] * v[1] + r[2][0] * v[2],
            r[0][1] * v[0] + r[1][1] * v[1] + r[2][1] * v[2],
            r[0][2] * v[0] + r[1][2] * v[1] + r[2][2] * v[2],
        ]
    }

    #[inline(always)]
    pub(crate) fn mul(&self, b: &Frame) -> Frame {
        let t = self.rotate(&b.t);
        Frame {
            r: [self.rotate(&b.r[0]), self.rotate(&b.r[1]), self.rotate(&b.r[2])],
            t: [t[0] + self.t[0], t[1] + self.t[1], t[2] + self.t[2]],
        }
    }
}

/// A fixed transform of the hot path. One with an identity rotation (DH link lengths,
/// URDF offsets without rpy) costs 9 multiplies instead of 36. An axis-aligned rotation
/// (rpy in quarter turns, the `Rx(±π/2)` of a DH twist) is snapped to its exact signed
/// permutation, so that `acc · F` is exact (products with 0 and ±1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Fixed {
    pub(crate) frame: Frame,
    /// Column j of the rotation is `sign_j · e_{index_j}` (a signed permutation).
    pub(crate) permutation: Option<[(usize, f64); 3]>,
    /// The rotation is the identity (decided once here, not per call).
    pub(crate) identity: bool,
}

/// Entries within this of 0 or ±1 are taken as exact: `cos(π/2)` is 6.1e-17 in floating
/// point, below the rounding of the product itself.
pub(crate) const AXIS_ALIGNED_TOL: f64 = 1e-15;

impl Fixed {
    pub(crate) const IDENTITY: Fixed = Fixed {
        frame: Frame::IDENTITY,
        permutation: Some([(0, 1.0), (1, 1.0), (2, 1.0)]),
        identity: true,
    };

    pub(crate) fn from_pose(p: &Pose) -> Self {
        let frame = Frame::from_pose(p);
        let column = |c: &[f64; 3]| -> Option<(usize, f64)> {
            let k = (0..3).find(|&k| (c[k].abs() - 1.0).abs() <= AXIS_ALIGNED_TOL)?;
            let others_zero = (0..3).filter(|&j| j != k).all(|j| c[j].abs() <= AXIS_ALIGNED_TOL);
            others_zero.then(|| (k, c[k].signum()))
        };
        let permutation = match (column(&frame.r[0]), column(&frame.r[1]), column(&frame.r[2])) {
            (Some(a), Some(b), Some(c)) if a.0 != b.0 && b.0 != c.0 && a.0 != c.0 => Some([a, b, c]),
            _ => None,
        };
        let mut frame = frame;
        if let Some(perm) = permutation {
            // Snap to the exact signed permutation that the hot path applies.
            for (col, (k, sign)) in frame.r.iter_mut().zip(perm) {
                *col = [0.0; 3];
                col[k] = sign;
            }
        }
        Fixed {
            frame,
            permutation,
            identity: permutation == Fixed::IDENTITY.permutation,
        }
    }

    /// `acc · self` for one frame (the lane code with one lane, as [`Motion::apply`]).
    #[inline(always)]
    pub(crate) fn after(&self, acc: &Frame) -> Frame {
        let (r, t) = self.after_lanes(&Frames::<1>::splat(&acc.r, &acc.t)).lane(0);
        Frame { r, t }
    }

    /// `acc · self` in every lane. A snapped permutation multiplies by exact 0 and ±1:
    /// the same result as reordering columns, without indexing the accumulator by a
    /// runtime value (which forces it out of registers).
    #[inline(always)]
    pub(crate) fn after_lanes<const N: usize>(&self, acc: &Frames<N>) -> Frames<N> {
        let mut t = acc.rotate(&self.frame.t);
        for (tk, ak) in t.iter_mut().zip(&acc.t) {
            for (v, a) in tk.iter_mut().zip(ak) {
                *v += a;
            }
        }
        let r = if self.identity {
            acc.r
        } else {
            [
                acc.rotate(&self.frame.r[0]),
                acc.rotate(&self.frame.r[1]),
                acc.rotate(&self.frame.r[2]),
            ]
        };
        Frames { r, t }
    }
}

/// How a joint moves its frame. The `f64` of an axis-aligned joint is the sign of its
/// axis (±1), folded into the joint variable; a general axis is a unit vector.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) enum Motion {
    RotX(f64),
    RotY(f64),
    RotZ(f64),
    RotGeneral([f64; 3]),
    SlideX(f64),
    SlideY(f64),
    SlideZ(f64),
    SlideGeneral([f64; 3]),
}

impl Motion {
    pub(crate) fn new(kind: JointKind, axis: Unit<Vector3<f64>>) -> Self {
        let a = [axis.x, axis.y, axis.z];
        let slide = kind == JointKind::Prismatic;
        match (a, slide) {
            ([x, 0.0, 0.0], false) => Motion::RotX(x.signum()),
            ([0.0, y, 0.0], false) => Motion::RotY(y.signum()),
            ([0.0, 0.0, z], false) => Motion::RotZ(z.signum()),
            (_, false) => Motion::RotGeneral(a),
            ([x, 0.0, 0.0], true) => Motion::SlideX(x.signum()),
            ([0.0, y, 0.0], true) => Motion::SlideY(y.signum()),
            ([0.0, 0.0, z], true) => Motion::SlideZ(z.signum()),
            (_, true) => Motion::SlideGeneral(a),
        }
    }

    /// The unit axis in the joint frame.
    pub(crate) fn axis(&self) -> [f64; 3] {
        match *self {
            Motion::RotX(s) | Motion::SlideX(s) => [s, 0.0, 0.0],
            Motion::RotY(s) | Motion::SlideY(s) => [0.0, s, 0.0],
            Motion::RotZ(s) | Motion::SlideZ(s) => [0.0, 0.0, s],
            Motion::RotGeneral(a) | Motion::SlideGeneral(a) => a,
        }
    }

    pub(crate) fn is_prismatic(&self) -> bool {
        matches!(
            self,
            Motion::SlideX(_) | Motion::SlideY(_) | Motion::SlideZ(_) | Motion::SlideGeneral(_)
        )
    }

    /// `(sin, cos)` of the angle `sign · q + offset` of an axis-aligned revolute joint in
    /// each lane (`offset` is the angle of a folded fixed rotation, [`fold_about_axis`],
    /// or 0); unused by the other motions.
    #[inline(always)]
    pub(crate) fn sincos<const N: usize>(&self, q: &[f64; N], offset: f64) -> ([f64; N], [f64; N]) {
        match *self {
            // No addition for an unfolded joint: it lengthens the single call's critical
            // path, and the branch goes the same way in every call on a chain.
            Motion::RotX(sign) | Motion::RotY(sign) | Motion::RotZ(sign) if offset == 0.0 => {
                lanes::sincos(q.map(|v| sign * v))
            }
            Motion::RotX(sign) | Motion::RotY(sign) | Motion::RotZ(sign) => lanes::sincos(q.map(|v| sign * v + offset)),
            _ => ([0.0; N], [1.0; N]),
        }
    }

    /// `frame ← frame · M(q)` in every lane, touching only what the motion changes: with
    /// `(sin, cos)` from [`Motion::sincos`], 12 multiplies for an axis-aligned revolute
    /// joint (right-multiplying by an elementary rotation mixes two rotation columns: x:
    /// columns 1, 2; y: 2, 0; z: 0, 1), 3 for a prismatic one.
    #[inline(always)]
    pub(crate) fn apply_lanes<const N: usize>(&self, f: &mut Frames<N>, q: &[f64; N], (s, c): &([f64; N], [f64; N])) {
        match *self {
            Motion::RotX(_) => {
                let [_, c1, c2] = &mut f.r;
                lanes::mix(c1, c2, c, s);
            }
            Motion::RotY(_) => {
                let [c0, _, c2] = &mut f.r;
                lanes::mix(c2, c0, c, s);
            }
            Motion::RotZ(_) => {
                let [c0, c1, _] = &mut f.r;
                lanes::mix(c0, c1, c, s);
            }
            Motion::RotGeneral(a) => {
                for (l, &ql) in q.iter().enumerate() {
                    let m = rotation::exp_so3(&(Vector3::from(a) * ql)).data.0;
                    let (r, _) = f.lane(l);
                    let rot = Frame { r, t: [0.0; 3] };
                    for (col, mj) in f.r.iter_mut().zip(&m) {
                        for (entry, v) in col.iter_mut().zip(rot.rotate(mj)) {
                            entry[l] = v;
                        }
                    }
                }
            }
            Motion::SlideX(sign) => lanes::slide(&mut f.t, &f.r[0], &q.map(|v| sign * v)),
            Motion::SlideY(sign) => lanes::slide(&mut f.t, &f.r[1], &q.map(|v| sign * v)),
            Motion::SlideZ(sign) => lanes::slide(&mut f.t, &f.r[2], &q.map(|v| sign * v)),
            Motion::SlideGeneral(a) => {
                let d = f.rotate(&a);
                lanes::slide(&mut f.t, &d, q);
            }
        }
    }

    /// `frame ← frame · M(q)` for one frame, `offset` as in [`Motion::sincos`] (the lane
    /// code with one lane, so that link frames and the Jacobian see the bits of
    /// `base_from_tip`).
    pub(crate) fn apply(&self, f: &mut Frame, q: f64, offset: f64) {
        let mut one = Frames::<1>::splat(&f.r, &f.t);
        let q = [q];
        self.apply_lanes(&mut one, &q, &self.sincos(&q, offset));
        (f.r, f.t) = one.lane(0);
    }
}

/// One step of the full chain description (used for link frames).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) enum Step {
    Fixed(Pose),
    Joint(usize),
    Link(usize),
}

/// A moving joint of the hot path: the fixed transform before it, then its motion, whose
/// angle starts at `offset` (a fixed rotation about the joint's own axis folded in,
/// [`fold_about_axis`]; 0 otherwise).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct HotJoint {
    pub(crate) before: Fixed,
    pub(crate) motion: Motion,
    pub(crate) offset: f64,
}

/// Splits a fixed transform that comes right before an axis-aligned revolute joint into
/// its translation and an angle, when its rotation is about that joint's axis:
/// `T · R_a(θ₀) · R_a(s·q) = T · R_a(s·q + θ₀)`. URDFs of youBot-style arms put each
/// joint's zero offset in the rpy of its origin; folded, the hot path skips a 3×3 product
/// per joint and adds θ₀ to the angle instead. Anything else is returned whole, angle 0.
pub(crate) fn fold_about_axis(p: &Pose, motion: &Motion) -> (Pose, f64) {
    let k = match motion {
        Motion::RotX(_) => 0,
        Motion::RotY(_) => 1,
        Motion::RotZ(_) => 2,
        _ => return (*p, 0.0),
    };
    // (k, i, j) in cyclic order: R_k(θ) has cos θ at (i, i) and sin θ at (j, i).
    let (i, j) = ((k + 1) % 3, (k + 2) % 3);
    let m = &p.rotation;
    let off_axis = [m[(k, i)], m[(k, j)], m[(i, k)], m[(j, k)]];
    let about_axis =
        (m[(k, k)] - 1.0).abs() <= AXIS_ALIGNED_TOL && off_axis.iter().all(|v| v.abs() <= AXIS_ALIGNED_TOL);
    if !about_axis {
        return (*p, 0.0);
    }
    (Pose::from_translation(p.translation), m[(j, i)].atan2(m[(i, i)]))
}
