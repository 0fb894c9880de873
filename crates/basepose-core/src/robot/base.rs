//! The base pose of the mobile robot from the camera pose and the arm (SPEC §1, step 3),
//! its planar part, the correction a base controller applies, and an out-of-plane health
//! check.
//!
//! # Base pose
//! With `ref_from_camera` from the image, `base_from_hand` from forward kinematics and the
//! hand-eye transform `hand_from_camera`:
//!
//! `ref_from_base = ref_from_camera · (base_from_hand · hand_from_camera)⁻¹`
//!
//! (the paper's eqs. 2–3 print this with their frame labels swapped).
//!
//! # Planar pose and correction
//! A planar pose is `(x, y, yaw)`: the translation's x and y in {R} and the yaw of the
//! roll-pitch-yaw angles (`R = Rz(yaw) Ry(pitch) Rx(roll)`), so `yaw = atan2(r21, r11)`.
//!
//! The correction is the planar rigid motion `Δ = commanded_from_measured⁻¹ =
//! measured_from_commanded` (in SE(2), from the planar parts of the two poses). Read as a
//! motion of the base in its own body frame (dx forward, dy to the left, then turn by
//! dyaw), it takes the measured base onto the commanded one: `measured · Δ = commanded`.
//! It is also the inverse of the error `commanded_from_measured` (where the base really is,
//! seen from where it should be), i.e. the motion in the commanded frame that undoes it.
//! Example: commanded at (2, 1) heading +y (yaw 90°), measured 0.2 further along +y:
//! the base overshot forward, so Δ = (−0.2, 0, 0): back up 0.2.
//!
//! # Out-of-plane residual
//! A base on a flat floor keeps its height and stays level. The height above the expected
//! floor height and the roll and pitch of the measured base collect the errors of forward
//! kinematics, hand-eye calibration and the camera estimate in the three directions the
//! planar motion cannot explain: a health check, not a correction.

use crate::geometry::pose::Pose;
use crate::geometry::rotation::{rot_z, rpy};

/// `ref_from_base = ref_from_camera · (base_from_hand · hand_from_camera)⁻¹`.
///
/// # Examples
/// ```
/// use basepose_core::{examples, locate_base, planar_pose};
///
/// let chain = examples::youbot()?;
/// let hand_from_camera = examples::youbot_hand_from_camera()?;
/// let base_from_hand = chain.base_from_tip(&examples::YOUBOT_PAPER_JOINTS)?;
/// let truth = examples::youbot_paper_ref_from_base();
/// let ref_from_camera = truth * base_from_hand * hand_from_camera;
/// let ref_from_base = locate_base(&ref_from_camera, &base_from_hand, &hand_from_camera);
/// let (x, y, _yaw) = planar_pose(&ref_from_base);
/// assert!((x - examples::YOUBOT_PAPER_BASE_PLANAR.0).abs() < 1e-12);
/// assert!((y - examples::YOUBOT_PAPER_BASE_PLANAR.1).abs() < 1e-12);
/// # Ok::<(), basepose_core::Error>(())
/// ```
pub fn locate_base(ref_from_camera: &Pose, base_from_hand: &Pose, hand_from_camera: &Pose) -> Pose {
    let base_from_camera = base_from_hand * hand_from_camera;
    ref_from_camera * &base_from_camera.inverse()
}

/// The planar part `(x, y, yaw)` of a pose (yaw in (−π, π]; module doc).
pub fn planar_pose(pose: &Pose) -> (f64, f64, f64) {
    let r = &pose.rotation;
    (pose.translation.x, pose.translation.y, r[(1, 0)].atan2(r[(0, 0)]))
}

/// The pose of a planar `(x, y, yaw)` at height 0, level.
pub fn pose_from_planar(x: f64, y: f64, yaw: f64) -> Pose {
    Pose::new(rot_z(yaw), nalgebra::Vector3::new(x, y, 0.0))
}

/// The planar correction `(dx, dy, dyaw)`: `measured_from_commanded` of the planar parts,
/// the body-frame motion that takes the measured base onto the commanded one (module doc).
/// `dyaw` is in (−π, π].
///
/// # Examples
/// ```
/// use basepose_core::{planar_correction, pose_from_planar};
///
/// let commanded = pose_from_planar(1.0, 2.0, 0.0);
/// let measured = pose_from_planar(1.0, 1.9, 0.0); // 10 cm short in y
/// let (dx, dy, dyaw) = planar_correction(&commanded, &measured);
/// assert!(dx.abs() < 1e-12 && (dy - 0.1).abs() < 1e-12 && dyaw.abs() < 1e-12);
/// ```
pub fn planar_correction(commanded: &Pose, measured: &Pose) -> (f64, f64, f64) {
    let (cx, cy, cyaw) = planar_pose(commanded);
    let (mx, my, myaw) = planar_pose(measured);
    let (s, c) = myaw.sin_cos();
    let (ex, ey) = (cx - mx, cy - my);
    let dyaw = (cyaw - myaw).sin().atan2((cyaw - myaw).cos());
    // Rz(−yaw_measured) · (t_commanded − t_measured).
    (c * ex + s * ey, -s * ex + c * ey, dyaw)
}

/// The out-of-plane residual of a measured base against a level floor.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct OutOfPlane {
    /// Height of the base origin above the expected floor height (length unit of the pose).
    pub dz: f64,
    /// Roll of the base (radians, URDF roll-pitch-yaw).
    pub roll: f64,
    /// Pitch of the base (radians, URDF roll-pitch-yaw).
    pub pitch: f64,
    /// Angle between the base z axis and the reference z axis (radians, ≥ 0).
    pub tilt: f64,
}

impl OutOfPlane {
    /// True when `|dz| ≤ max_dz` and `tilt ≤ max_tilt`.
    pub fn is_within(&self, max_dz: f64, max_tilt: f64) -> bool {
        self.dz.abs() <= max_dz && self.tilt <= max_tilt
    }
}

/// The out-of-plane residual of `ref_from_base` for a floor whose plane is `z =
/// floor_height` in {R} with normal +z (the base frame is expected at that height, level).
pub fn out_of_plane(ref_from_base: &Pose, floor_height: f64) -> OutOfPlane {
    let [roll, pitch, _] = rpy(&ref_from_base.rotation);
    let r22 = ref_from_base.rotation[(2, 2)];
    let r02 = ref_from_base.rotation[(0, 2)];
    let r12 = ref_from_base.rotation[(1, 2)];
    OutOfPlane {
        dz: ref_from_base.translation.z - floor_height,
        roll,
        pitch,
        // atan2 keeps precision for small tilts, where acos(r22) does not.
        tilt: (r02 * r02 + r12 * r12).sqrt().atan2(r22),
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::FRAC_PI_2;

    use approx::assert_relative_eq;
    use nalgebra::Vector3;

    use super::*;
    use crate::geometry::rotation::{from_rpy, rot_x, rot_y};
    use crate::robot::kinematics::examples::*;
    use crate::robot::kinematics::SerialChain;
    use crate::synth::scene::SceneRng;

    fn random_pose(rng: &mut SceneRng) -> Pose {
        let rv = rng.rotation_vector(3.0);
        let t = Vector3::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0), rng.range(-1.0, 1.0));
        Pose::from_rotation_vector(rv, t)
    }

    fn random_q(rng: &mut SceneRng, chain: &SerialChain) -> Vec<f64> {
        chain
            .lower()
            .iter()
            .zip(chain.upper())
            .map(|(&lo, &hi)| rng.range(lo.max(-4.0), hi.min(4.0)))
            .collect()
    }

    #[test]
    fn round_trip_recovers_the_base_pose() {
        let mut rng = SceneRng::new(21);
        let arms = [
            (ur5().unwrap(), ur5_hand_from_camera().unwrap()),
            (youbot().unwrap(), youbot_hand_from_camera().unwrap()),
        ];
        for (chain, hand_from_camera) in &arms {
            for _ in 0..200 {
                let ref_from_base = random_pose(&mut rng);
                let q = random_q(&mut rng, chain);
                let base_from_hand = chain.base_from_tip(&q).unwrap();
                let ref_from_camera = ref_from_base * base_from_hand * *hand_from_camera;
                let found = locate_base(&ref_from_camera, &base_from_hand, hand_from_camera);
                assert_relative_eq!(found.to_matrix(), ref_from_base.to_matrix(), epsilon = 1e-12);
            }
        }
    }

    #[test]
    fn planar_pose_reads_x_y_yaw() {
        let pose = Pose::new(rot_z(2.5) * rot_y(0.01), Vector3::new(1.0, -2.0, 0.3));
        let (x, y, yaw) = planar_pose(&pose);
        assert_eq!((x, y), (1.0, -2.0));
        assert_relative_eq!(yaw, 2.5, epsilon = 1e-15);
        let (_, _, yaw) = planar_pose(&pose_from_planar(0.0, 0.0, -3.0));
        assert_relative_eq!(yaw, -3.0, epsilon = 1e-15);
    }

    #[test]
    fn planar_correction_signs_on_worked_examples() {
        // Commanded: at (2, 1) heading +y (yaw 90°).
        let commanded = pose_from_planar(2.0, 1.0, FRAC_PI_2);
        // Overshot 0.2 forward (along +y in {R}): back up 0.2.
        let (dx, dy, dyaw) = planar_correction(&commanded, &pose_from_planar(2.0, 1.2, FRAC_PI_2));
        assert_relative_eq!(dx, -0.2, epsilon = 1e-12);
        assert_relative_eq!(dy, 0.0, epsilon = 1e-12);
        assert_relative_eq!(dyaw, 0.0, epsilon = 1e-15);
        // 0.1 too far to its left (−x in {R} when heading +y): move right, dy = −0.1.
        let (dx, dy, _) = planar_correction(&commanded, &pose_from_planar(1.9, 1.0, FRAC_PI_2));
        assert_relative_eq!(dx, 0.0, epsilon = 1e-12);
        assert_relative_eq!(dy, -0.1, epsilon = 1e-12);
        // Turned 0.1 rad too far counter-clockwise, in place: turn back by −0.1.
        let (dx, dy, dyaw) = planar_correction(&commanded, &pose_from_planar(2.0, 1.0, FRAC_PI_2 + 0.1));
        assert_relative_eq!(dx, 0.0, epsilon = 1e-12);
        assert_relative_eq!(dy, 0.0, epsilon = 1e-12);
        assert_relative_eq!(dyaw, -0.1, epsilon = 1e-12);
        // Measured at the origin heading +x, commanded 1 m ahead and 0.5 m left, heading
        // +y: the body-frame motion is (1, 0.5, +90°).
        let (dx, dy, dyaw) = planar_correction(&pose_from_planar(1.0, 0.5, FRAC_PI_2), &Pose::identity());
        assert_relative_eq!(dx, 1.0, epsilon = 1e-12);
        assert_relative_eq!(dy, 0.5, epsilon = 1e-12);
        assert_relative_eq!(dyaw, FRAC_PI_2, epsilon = 1e-12);
        // Yaw wraps: from 179° to −179° is +2°.
        let (_, _, dyaw) = planar_correction(
            &pose_from_planar(0.0, 0.0, (-179f64).to_radians()),
            &pose_from_planar(0.0, 0.0, 179f64.to_radians()),
        );
        assert_relative_eq!(dyaw, 2f64.to_radians(), epsilon = 1e-12);
    }

    #[test]
    fn applying_the_correction_reaches_the_commanded_pose() {
        let mut rng = SceneRng::new(4);
        for _ in 0..100 {
            let (cx, cy, cyaw) = (rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
            let (mx, my, myaw) = (rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
            let commanded = pose_from_planar(cx, cy, cyaw);
            let measured = pose_from_planar(mx, my, myaw);
            let (dx, dy, dyaw) = planar_correction(&commanded, &measured);
            // measured · Δ = commanded (Δ a body-frame motion of the measured base).
            let reached = measured * pose_from_planar(dx, dy, dyaw);
            assert_relative_eq!(reached.to_matrix(), commanded.to_matrix(), epsilon = 1e-12);
            // Δ is the inverse of the error commanded_from_measured.
            let error = commanded.inverse() * measured;
            let undone = error * pose_from_planar(dx, dy, dyaw);
            assert_relative_eq!(undone.to_matrix(), Pose::identity().to_matrix(), epsilon = 1e-12);
        }
    }

    #[test]
    fn out_of_plane_residual() {
        let level = pose_from_planar(1.0, 2.0, 0.7);
        let r = out_of_plane(&level, 0.0);
        assert_eq!((r.dz, r.roll, r.pitch, r.tilt), (0.0, 0.0, 0.0, 0.0));
        assert!(r.is_within(1e-9, 1e-9));
        let tilted = Pose::new(from_rpy(0.01, -0.02, 0.7), Vector3::new(1.0, 2.0, 0.05));
        let r = out_of_plane(&tilted, 0.04);
        assert_relative_eq!(r.dz, 0.01, epsilon = 1e-15);
        assert_relative_eq!(r.roll, 0.01, epsilon = 1e-15);
        assert_relative_eq!(r.pitch, -0.02, epsilon = 1e-15);
        // The z axis is tilted by the combined angle, independent of yaw.
        let expected_tilt = (rot_y(-0.02) * rot_x(0.01))[(2, 2)].acos();
        assert_relative_eq!(r.tilt, expected_tilt, epsilon = 1e-12);
        assert!(!r.is_within(1e-3, 1.0));
        assert!(!r.is_within(1.0, 0.01));
        assert!(r.is_within(0.02, 0.03));
    }
}
