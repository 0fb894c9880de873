//! Serial kinematic chains: loading from URDF or a Denavit-Hartenberg table, forward
//! kinematics, every link frame, batches, and the geometric Jacobian (SPEC §4).
//!
//! # Model
//! A chain is a product of fixed transforms and joint motions from the base link to the
//! tip link:
//!
//! `base_from_tip(q) = F_0 · M_1(q_1) · F_1 · M_2(q_2) · … · M_n(q_n) · F_n`
//!
//! where each `F_i` is the composition of every fixed transform between two moving joints
//! (URDF joint origins, fixed joints, DH constants), multiplied out once when the chain is
//! built, and `M_i` is a rotation about (revolute, continuous) or a translation along
//! (prismatic) the joint axis, given in the joint frame. So the hot loop costs one rigid
//! multiply per moving joint (9 multiplies when `F_i` is a pure translation) plus the
//! joint motion itself; for an axis along ±x, ±y or ±z the motion is one `sincos` (a
//! polynomial with one argument reduction for both, below one ulp; `lanes.rs`) and a mix
//! of two rotation columns (12 multiplies). The sincos of all joints are computed before
//! the product: they do not depend on it, so the processor overlaps them. A rotation of
//! `F_i` about the axis of the revolute joint after it (a URDF origin whose rpy carries the
//! joint's zero offset, as on the youBot) is folded into that joint's angle instead of
//! multiplied. Batches run the same code over four configurations at once, in SIMD
//! registers (AVX2 where the CPU has it, chosen at run time), and give each row the bits
//! of the single call.
//!
//! Example robots: [`examples`] (UR5-class and youBot-class arms, URDF files in
//! `crates/basepose-core/data/robots/`).
//!
//! # URDF
//! A URDF joint moves its child link by `parent_from_child = T(xyz) · R(rpy) · M(q)`, with
//! `R(rpy) = Rz(yaw) · Ry(pitch) · Rx(roll)` (fixed-axis X-Y-Z, as the URDF specification
//! defines it; [`rotation::from_rpy`]) and `M(q)` the motion about or along the unit axis
//! `<axis xyz>` (default x). Revolute and prismatic joints take their `<limit lower upper>`
//! as urdf-rs reports it (URDF ≥ 1.2 with no limit: unbounded); continuous joints are
//! unbounded. Floating, planar and spherical joints, and mimic joints, are refused on the
//! path; links off the base-tip path are ignored.
//!
//! # Denavit-Hartenberg
//! A row `(a, α, d, θ)` with joint variable `q` gives the transform from frame i−1 to
//! frame i:
//! - classic (standard, Denavit & Hartenberg 1955 as in Spong):
//!   `ᶦ⁻¹T_i = Rz(θ) · Tz(d) · Tx(a) · Rx(α)`;
//! - modified (Craig, *Introduction to Robotics*, the row holds `a_{i−1}, α_{i−1}`):
//!   `ᶦ⁻¹T_i = Rx(α) · Tx(a) · Rz(θ) · Tz(d)`.
//!
//! For a revolute row the joint angle is `θ = q + theta` (`theta` is the offset); for a
//! prismatic row `d = q + d` (`d` is the offset) and `θ = theta` is constant.
//!
//! # Jacobian
//! [`SerialChain::jacobian`] is the geometric Jacobian of the tip frame, 6 × dof, rows
//! `[ω; v]`: angular velocity first, then the linear velocity of the tip origin, both in
//! the base frame. Column i is `[z_i; z_i × (p_tip − p_i)]` for a revolute joint and
//! `[0; z_i]` for a prismatic one (`z_i` the joint axis and `p_i` a point on it, in the base
//! frame).

mod batch;
mod dh;
pub mod examples;
mod frames;
mod lanes;
#[cfg(feature = "serde")]
mod serde_form;
#[cfg(feature = "urdf")]
mod urdf;

pub use dh::{DhConvention, DhJoint, DhRow};
use frames::*;

use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::{ArrayStorage, Matrix3, Matrix6xX, Unit, Vector3};
#[cfg(feature = "parallel")]
use rayon::prelude::*;

use crate::error::{check_limit, Error, Result};
use crate::geometry::pose::Pose;
use crate::geometry::rotation::{self, rot_x, rot_z};
use lanes::Frames;

/// Batches with at least this many configurations are computed in parallel.
#[cfg(feature = "parallel")]
const PARALLEL_MIN_ROWS: usize = 4096;
/// Configurations computed together by the batch kernel (four f64 lanes: two SSE2 or one
/// AVX register each).
const BLOCK_ROWS: usize = 4;
/// Rows per parallel work item of a batch (a multiple of [`BLOCK_ROWS`]).
#[cfg(feature = "parallel")]
const CHUNK_ROWS: usize = 1024;

/// The most moving joints a chain may have (URDF or DH); the arms this serves have 5–7.
/// A longer chain is refused with [`Error::TooLarge`] rather than built.
pub const MAX_JOINTS: usize = 64;

/// The most joints (fixed ones included) on the path from base to tip of a URDF chain.
pub const MAX_PATH_JOINTS: usize = 1024;

/// The kind of a moving joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum JointKind {
    /// Rotation about the axis, within limits (radians).
    Revolute,
    /// Rotation about the axis without limits.
    Continuous,
    /// Translation along the axis, within limits (metres).
    Prismatic,
}

/// Options of the forward-kinematics calls.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub struct FkOptions {
    /// Reject joint values outside `[lower, upper]` with [`Error::JointLimit`] (default
    /// true). When false, values outside the limits are used as given, never clamped.
    pub check_limits: bool,
}

crate::builder::with_methods!(FkOptions {
    with_check_limits => check_limits: bool,
});

impl Default for FkOptions {
    fn default() -> Self {
        Self { check_limits: true }
    }
}

impl FkOptions {
    /// Options that accept joint values outside the limits (still finite, still counted).
    pub fn unchecked() -> Self {
        Self { check_limits: false }
    }
}

/// A serial chain from a base link to a tip link.
///
/// Built by [`SerialChain::from_urdf_str`], [`SerialChain::from_urdf_file`],
/// [`SerialChain::from_urdf`] or [`SerialChain::from_dh`]. Joint values are in radians
/// (revolute, continuous) and metres (prismatic), in the order of
/// [`SerialChain::joint_names`] (from the base towards the tip).
///
/// # Examples
/// ```
/// use basepose_core::examples;
///
/// let chain = examples::youbot()?;
/// assert_eq!(chain.dof(), 5);
/// let base_from_tip = chain.base_from_tip(&examples::YOUBOT_PAPER_JOINTS)?;
/// assert!(base_from_tip.translation.norm() > 0.1);
/// # Ok::<(), basepose_core::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(try_from = "serde_form::ChainForm", into = "serde_form::ChainForm")
)]
pub struct SerialChain {
    names: Vec<String>,
    kinds: Vec<JointKind>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    link_names: Vec<String>,
    steps: Vec<Step>,
    hot: Vec<HotJoint>,
    tip: Fixed,
}

impl SerialChain {
    /// The same chain with a fixed transform before its old base: the new base link is
    /// `name` and `base_from_old_base` places the old base in it.
    pub fn with_base(mut self, name: &str, base_from_old_base: Pose) -> Self {
        self.link_names.insert(0, name.to_string());
        for step in &mut self.steps {
            if let Step::Link(k) = step {
                *k += 1;
            }
        }
        // The old base stays a link frame, right after the offset.
        self.steps
            .splice(0..0, [Step::Link(0), Step::Fixed(base_from_old_base)]);
        self.finish();
        self
    }

    /// The same chain with a fixed transform after its old tip: the new tip link is
    /// `name` and `old_tip_from_tip` places it in the old tip frame.
    pub fn with_tip(mut self, name: &str, old_tip_from_tip: Pose) -> Self {
        self.push_fixed(old_tip_from_tip);
        self.push_link(name);
        self.finish();
        self
    }

    fn empty(base_link: &str) -> Self {
        Self {
            names: Vec::new(),
            kinds: Vec::new(),
            lower: Vec::new(),
            upper: Vec::new(),
            link_names: vec![base_link.to_string()],
            steps: vec![Step::Link(0)],
            hot: Vec::new(),
            tip: Fixed::IDENTITY,
        }
    }

    fn push_fixed(&mut self, pose: Pose) {
        self.steps.push(Step::Fixed(pose));
    }

    fn push_link(&mut self, name: &str) {
        self.link_names.push(name.to_string());
        self.steps.push(Step::Link(self.link_names.len() - 1));
    }

    fn push_joint(&mut self, name: &str, kind: JointKind, axis: Unit<Vector3<f64>>, lower: f64, upper: f64) {
        self.names.push(name.to_string());
        self.kinds.push(kind);
        self.lower.push(lower);
        self.upper.push(upper);
        self.steps.push(Step::Joint(self.names.len() - 1));
        self.hot.push(HotJoint {
            before: Fixed::IDENTITY,
            motion: Motion::new(kind, axis),
            offset: 0.0,
        });
    }

    /// Pre-composes the fixed transforms between moving joints into the hot path, folding
    /// rotations about a joint's own axis into its angle ([`fold_about_axis`]).
    fn finish(&mut self) {
        let mut pending = Pose::identity();
        for step in &self.steps {
            match step {
                Step::Fixed(p) => pending = pending * *p,
                Step::Joint(i) => {
                    let hot = &mut self.hot[*i];
                    let (before, offset) = fold_about_axis(&pending, &hot.motion);
                    hot.before = Fixed::from_pose(&before);
                    hot.offset = offset;
                    pending = Pose::identity();
                }
                Step::Link(_) => {}
            }
        }
        self.tip = Fixed::from_pose(&pending);
    }

    /// Number of moving joints.
    pub fn dof(&self) -> usize {
        self.names.len()
    }

    /// Names of the moving joints, base to tip.
    pub fn joint_names(&self) -> &[String] {
        &self.names
    }

    /// Kinds of the moving joints, base to tip.
    pub fn joint_kinds(&self) -> &[JointKind] {
        &self.kinds
    }

    /// Lower joint limits (−∞ where there is none).
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper joint limits (+∞ where there is none).
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// The links whose frames [`SerialChain::link_frames`] returns, base first, tip last.
    pub fn link_names(&self) -> &[String] {
        &self.link_names
    }

    /// The base link's name.
    pub fn base_link(&self) -> &str {
        self.link_names.first().map_or("", String::as_str)
    }

    /// The tip link's name.
    pub fn tip_link(&self) -> &str {
        self.link_names.last().map_or("", String::as_str)
    }

    /// The unit joint axes in their joint frames (the sign of a −x axis kept).
    pub fn joint_axes(&self) -> Vec<Vector3<f64>> {
        self.hot.iter().map(|h| Vector3::from(h.motion.axis())).collect()
    }

    /// Checks a joint vector: length, finiteness, and (if asked) limits.
    pub fn check_joints(&self, q: &[f64], options: &FkOptions) -> Result<()> {
        if q.len() != self.dof() {
            return Err(Error::JointCount {
                expected: self.dof(),
                got: q.len(),
            });
        }
        for (index, &value) in q.iter().enumerate() {
            if !value.is_finite() {
                return Err(Error::NonFinite {
                    argument: "joints",
                    index,
                    value,
                });
            }
            if options.check_limits && !(self.lower[index] <= value && value <= self.upper[index]) {
                return Err(Error::JointLimit {
                    joint: self.names[index].clone(),
                    value,
                    lower: self.lower[index],
                    upper: self.upper[index],
                });
            }
        }
        Ok(())
    }

    /// Forward kinematics without any check (`q.len() == dof` is assumed).
    #[inline]
    fn fk_raw(&self, q: &[f64]) -> Pose {
        self.fk_frame(q).to_pose()
    }

    /// [`SerialChain::fk_raw`] as the hot loop's own [`Frame`]: the lane kernel with one
    /// lane, so that a batch row and the single call agree to the bit.
    #[inline]
    fn fk_frame(&self, q: &[f64]) -> Frame {
        let (r, t) = self.fk_lanes::<1>(|i| [q[i]]).lane(0);
        Frame { r, t }
    }

    /// `base_from_tip` at joint values `q`, with limits checked.
    ///
    /// Fails with [`Error::JointCount`], [`Error::NonFinite`] or [`Error::JointLimit`].
    pub fn base_from_tip(&self, q: &[f64]) -> Result<Pose> {
        self.base_from_tip_with(q, &FkOptions::default())
    }

    /// `base_from_tip` at joint values `q` with the given options.
    pub fn base_from_tip_with(&self, q: &[f64], options: &FkOptions) -> Result<Pose> {
        self.check_joints(q, options)?;
        Ok(self.fk_raw(q))
    }

    /// `base_from_link` of every link in [`SerialChain::link_names`] (base first, the
    /// identity; tip last, equal to [`SerialChain::base_from_tip`]).
    pub fn link_frames(&self, q: &[f64]) -> Result<Vec<Pose>> {
        self.link_frames_with(q, &FkOptions::default())
    }

    /// [`SerialChain::link_frames`] with the given options.
    pub fn link_frames_with(&self, q: &[f64], options: &FkOptions) -> Result<Vec<Pose>> {
        self.check_joints(q, options)?;
        let mut acc = Frame::IDENTITY;
        let mut out = Vec::with_capacity(self.link_names.len());
        for step in &self.steps {
            match step {
                Step::Fixed(p) => acc = acc.mul(&Frame::from_pose(p)),
                Step::Joint(i) => self.hot[*i].motion.apply(&mut acc, q[*i], 0.0),
                Step::Link(_) => out.push(acc.to_pose()),
            }
        }
        Ok(out)
    }

    /// The geometric Jacobian of the tip, 6 × dof: rows 0–2 the angular velocity, rows 3–5
    /// the linear velocity of the tip origin, both in the base frame (module doc).
    pub fn jacobian(&self, q: &[f64]) -> Result<Matrix6xX<f64>> {
        self.jacobian_with(q, &FkOptions::default())
    }

    /// [`SerialChain::jacobian`] with the given options.
    pub fn jacobian_with(&self, q: &[f64], options: &FkOptions) -> Result<Matrix6xX<f64>> {
        self.check_joints(q, options)?;
        let mut axes = Vec::with_capacity(self.dof());
        let mut acc = Frame::IDENTITY;
        for (h, &qi) in self.hot.iter().zip(q) {
            acc = h.before.after(&acc);
            // The motion leaves its axis (through the joint-frame origin) fixed.
            let z = Vector3::from(acc.rotate(&h.motion.axis()));
            axes.push((z, Vector3::from(acc.t)));
            h.motion.apply(&mut acc, qi, h.offset);
        }
        let p_tip = Vector3::from(self.tip.after(&acc).t);
        let mut j = Matrix6xX::zeros(self.dof());
        for (col, ((z, p), h)) in axes.iter().zip(&self.hot).enumerate() {
            if h.motion.is_prismatic() {
                j.fixed_view_mut::<3, 1>(3, col).copy_from(z);
            } else {
                j.fixed_view_mut::<3, 1>(0, col).copy_from(z);
                j.fixed_view_mut::<3, 1>(3, col).copy_from(&z.cross(&(p_tip - p)));
            }
        }
        Ok(j)
    }
}

#[cfg(test)]
mod tests;
