//! # basepose-core
//!
//! The maths of basepose: where the base of a mobile manipulator really is, from one image
//! of a known target seen by a camera on the arm's hand (Lee, "Control of a Mobile Robot
//! Supporting a Task Robot on the Top"; see `SPEC.md` of the project).
//!
//! Conventions: poses are `parent_from_child` ([`Pose`]); `ref_from_camera` is the paper's
//! ^R H_C (rotation = camera axes in {R}, translation = camera centre in {R}). Pixels
//! follow OpenCV: the centre of pixel (column c, row r) is at (c, r).
//!
//! Modules: [`camera`] (sensor, intrinsics, projection), [`lines`] (the linear
//! line-plane solver), [`kinematics`] (serial chains from URDF or DH, forward kinematics,
//! Jacobian; example robots in [`kinematics::examples`], whose URDF files live in
//! `crates/basepose-core/data/robots/`), [`base`] (the base pose from the camera pose and
//! the arm, planar correction), [`scene`] (synthetic scenes for tests and demos).
#![deny(missing_docs)]
// `!(x > t)` is deliberate across the crate: it rejects NaN together with small values.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::nonminimal_bool)]
// Tests may unwrap and panic (house rule); library code may not.
#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod base;
pub mod camera;
pub mod error;
pub mod kinematics;
pub mod lines;
pub mod pose;
pub mod rotation;
pub mod scene;

pub use base::{
    locate_base, out_of_plane, planar_correction, planar_pose, pose_from_planar, OutOfPlane,
};
pub use camera::{Distortion, Intrinsics, Sensor};
pub use error::{Error, ErrorKind, Result};
pub use kinematics::{DhConvention, DhJoint, DhRow, FkOptions, JointKind, SerialChain};
pub use lines::{solve_lines, CameraEstimate, LineMethod, LineOptions};
pub use pose::Pose;
