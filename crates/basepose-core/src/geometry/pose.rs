//! Rigid transforms. A [`Pose`] is named by its frames, `parent_from_child`: it maps
//! coordinates in the child frame to the parent frame, `p_parent = parent_from_child * p_child`.
//! `ref_from_camera` is the paper's ^R H_C: its rotation holds the camera axes in {R}
//! (columns) and its translation is the camera centre in {R}.

use nalgebra::{Matrix3, Matrix4, Point3, Vector3};

use crate::error::{check_finite, Error, Result};
use crate::geometry::rotation::{check_rotation, exp_so3, log_so3};

/// Tolerance on `RᵀR − I` and the last row when a matrix is accepted as a pose.
pub const RIGID_TOLERANCE: f64 = 1e-6;

/// A rigid transform `parent_from_child` (rotation and translation; no scale).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Pose {
    /// Rotation: the child axes written in the parent frame (columns).
    pub rotation: Matrix3<f64>,
    /// Translation: the child origin written in the parent frame.
    pub translation: Vector3<f64>,
}

impl Default for Pose {
    fn default() -> Self {
        Self::identity()
    }
}

impl Pose {
    /// The identity transform.
    pub fn identity() -> Self {
        Self {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// A pose from a rotation and a translation, trusted to be a rotation.
    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        Self { rotation, translation }
    }

    /// A pose from a rotation and a translation, checked: finite, orthonormal, det +1.
    pub fn try_new(argument: &'static str, rotation: Matrix3<f64>, translation: Vector3<f64>) -> Result<Self> {
        check_rotation(argument, &rotation, RIGID_TOLERANCE)?;
        check_finite(argument, translation.iter())?;
        Ok(Self::new(rotation, translation))
    }

    /// A pose from a pure translation.
    pub fn from_translation(translation: Vector3<f64>) -> Self {
        Self::new(Matrix3::identity(), translation)
    }

    /// A pose from a rotation vector (axis × angle, radians) and a translation.
    pub fn from_rotation_vector(rotvec: Vector3<f64>, translation: Vector3<f64>) -> Self {
        Self::new(exp_so3(&rotvec), translation)
    }

    /// A pose from a 4×4 homogeneous matrix; rejects NaN, a non-orthonormal rotation, a
    /// reflection and a last row other than (0, 0, 0, 1), naming `argument`.
    pub fn from_matrix(argument: &'static str, m: &Matrix4<f64>) -> Result<Self> {
        check_finite(argument, m.iter())?;
        let last = [m[(3, 0)], m[(3, 1)], m[(3, 2)], m[(3, 3)] - 1.0];
        let worst = last.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if worst > RIGID_TOLERANCE {
            return Err(Error::NotRigid {
                argument,
                reason: format!(
                    "last row is ({}, {}, {}, {}), expected (0, 0, 0, 1)",
                    m[(3, 0)],
                    m[(3, 1)],
                    m[(3, 2)],
                    m[(3, 3)]
                ),
            });
        }
        let rotation: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
        let translation: Vector3<f64> = m.fixed_view::<3, 1>(0, 3).into_owned();
        Self::try_new(argument, rotation, translation)
    }

    /// The 4×4 homogeneous matrix `[R t; 0 1]`.
    pub fn to_matrix(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rotation);
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.translation);
        m
    }

    /// The inverse transform `child_from_parent`.
    pub fn inverse(&self) -> Self {
        let rt = self.rotation.transpose();
        Self::new(rt, -(rt * self.translation))
    }

    /// Composition `self * other`: `a_from_b.compose(&b_from_c)` is `a_from_c`.
    pub fn compose(&self, other: &Pose) -> Self {
        Self::new(
            self.rotation * other.rotation,
            self.rotation * other.translation + self.translation,
        )
    }

    /// Maps a point from the child frame to the parent frame.
    pub fn transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p + self.translation
    }

    /// Maps a point from the parent frame to the child frame (the inverse map).
    pub fn inverse_transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.transpose() * (p - self.translation)
    }

    /// Maps a [`Point3`] from the child frame to the parent frame.
    pub fn transform(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.transform_point(&p.coords))
    }

    /// The rotation vector (axis × angle, radians) of the rotation.
    pub fn rotation_vector(&self) -> Vector3<f64> {
        log_so3(&self.rotation)
    }

    /// The rotation with a left increment: `exp([δθ]×) · R`, translation unchanged.
    pub fn perturb_rotation_left(&self, delta: &Vector3<f64>) -> Self {
        Self::new(exp_so3(delta) * self.rotation, self.translation)
    }
}

impl std::ops::Mul for Pose {
    type Output = Pose;
    fn mul(self, rhs: Pose) -> Pose {
        self.compose(&rhs)
    }
}

impl std::ops::Mul<&Pose> for &Pose {
    type Output = Pose;
    fn mul(self, rhs: &Pose) -> Pose {
        self.compose(rhs)
    }
}

/// A pose argument: finite, its rotation rigid, its translation within ±MAX_COORDINATE.
pub(crate) fn check_pose(argument: &'static str, pose: &Pose) -> Result<()> {
    check_finite(argument, pose.rotation.iter().chain(pose.translation.iter()))?;
    crate::geometry::rotation::check_rotation(argument, &pose.rotation, 1e-6)?;
    crate::error::check_magnitude(argument, pose.translation.iter(), crate::error::MAX_COORDINATE)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn compose_and_inverse() {
        let a_from_b = Pose::from_rotation_vector(Vector3::new(0.1, -0.4, 0.9), Vector3::new(1.0, 2.0, 3.0));
        let b_from_c = Pose::from_rotation_vector(Vector3::new(-0.3, 0.2, 0.1), Vector3::new(-1.0, 0.5, 0.0));
        let a_from_c = a_from_b * b_from_c;
        let p_c = Vector3::new(0.3, -0.7, 2.0);
        assert_relative_eq!(
            a_from_c.transform_point(&p_c),
            a_from_b.transform_point(&b_from_c.transform_point(&p_c)),
            epsilon = 1e-12
        );
        let id = a_from_c * a_from_c.inverse();
        assert_relative_eq!(id.to_matrix(), Matrix4::identity(), epsilon = 1e-12);
        assert_relative_eq!(
            a_from_c.to_matrix(),
            a_from_b.to_matrix() * b_from_c.to_matrix(),
            epsilon = 1e-12
        );
        assert_relative_eq!(
            a_from_c.inverse_transform_point(&a_from_c.transform_point(&p_c)),
            p_c,
            epsilon = 1e-12
        );
    }

    #[test]
    fn from_matrix_validates() {
        let p = Pose::from_rotation_vector(Vector3::new(0.1, 0.2, 0.3), Vector3::new(1.0, 2.0, 3.0));
        let m = p.to_matrix();
        assert_relative_eq!(Pose::from_matrix("pose", &m).unwrap().to_matrix(), m, epsilon = 0.0);
        let mut bad = m;
        bad[(3, 0)] = 0.5;
        assert!(matches!(
            Pose::from_matrix("pose", &bad),
            Err(Error::NotRigid { argument: "pose", .. })
        ));
        let mut scaled = m;
        scaled[(0, 0)] *= 2.0;
        assert!(matches!(
            Pose::from_matrix("pose", &scaled),
            Err(Error::NotRigid { .. })
        ));
        let mut nan = m;
        nan[(1, 3)] = f64::NAN;
        assert!(matches!(Pose::from_matrix("pose", &nan), Err(Error::NonFinite { .. })));
    }
}
