//! Bindings of `basepose_core::rotation`: Euler angles, roll-pitch-yaw, quaternions.

use basepose_core::rotation as rot;
use pyo3::prelude::*;

use crate::convert::{finite, mat3, to_array, vector};
use crate::errors::IntoPy;

fn rotation_arg(r: &Bound<'_, PyAny>, name: &'static str) -> PyResult<nalgebra::Matrix3<f64>> {
    let m = mat3(r, name)?;
    rot::check_rotation(name, &m, basepose_core::pose::RIGID_TOLERANCE).py_err()?;
    Ok(m)
}

/// Z-Y-Z Euler angles (alpha, beta, gamma) in radians of a rotation, by the paper's eq. 1
/// (Craig): R = Rz(alpha) Ry(beta) Rz(gamma), beta in [0, pi].
#[pyfunction]
#[pyo3(signature = (rotation))]
fn euler_zyz(rotation: &Bound<'_, PyAny>) -> PyResult<(f64, f64, f64)> {
    let [a, b, g] = rot::euler_zyz(&rotation_arg(rotation, "rotation")?);
    Ok((a, b, g))
}

/// The rotation Rz(alpha) Ry(beta) Rz(gamma) (3x3).
#[pyfunction]
fn from_euler_zyz<'py>(
    py: Python<'py>,
    alpha: f64,
    beta: f64,
    gamma: f64,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    finite(&[("alpha", alpha), ("beta", beta), ("gamma", gamma)])?;
    Ok(to_array(py, &rot::from_euler_zyz(alpha, beta, gamma)))
}

/// Roll-pitch-yaw (radians) as URDF and ROS define them: R = Rz(yaw) Ry(pitch) Rx(roll).
#[pyfunction]
#[pyo3(signature = (rotation))]
fn rpy(rotation: &Bound<'_, PyAny>) -> PyResult<(f64, f64, f64)> {
    let [r, p, y] = rot::rpy(&rotation_arg(rotation, "rotation")?);
    Ok((r, p, y))
}

/// The rotation Rz(yaw) Ry(pitch) Rx(roll) (3x3), URDF's `rpy`.
#[pyfunction]
fn from_rpy<'py>(py: Python<'py>, roll: f64, pitch: f64, yaw: f64) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    finite(&[("roll", roll), ("pitch", pitch), ("yaw", yaw)])?;
    Ok(to_array(py, &rot::from_rpy(roll, pitch, yaw)))
}

/// The unit quaternion of a rotation as (x, y, z, w), w >= 0.
#[pyfunction]
#[pyo3(signature = (rotation))]
fn quat_xyzw(rotation: &Bound<'_, PyAny>) -> PyResult<(f64, f64, f64, f64)> {
    let [x, y, z, w] = rot::quat_xyzw(&rotation_arg(rotation, "rotation")?);
    Ok((x, y, z, w))
}

/// The rotation (3x3) of a quaternion given as (x, y, z, w); normalised first.
#[pyfunction]
#[pyo3(signature = (quat_xyzw))]
fn from_quat_xyzw<'py>(py: Python<'py>, quat_xyzw: &Bound<'py, PyAny>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let q = vector(quat_xyzw, "quat_xyzw", Some(4))?;
    Ok(to_array(py, &rot::from_quat_xyzw([q[0], q[1], q[2], q[3]]).py_err()?))
}

/// The rotation vector (axis times angle, radians) of a rotation.
#[pyfunction]
#[pyo3(signature = (rotation))]
fn rotation_vector(rotation: &Bound<'_, PyAny>) -> PyResult<(f64, f64, f64)> {
    let v = rot::log_so3(&rotation_arg(rotation, "rotation")?);
    Ok((v.x, v.y, v.z))
}

/// The rotation (3x3) of a rotation vector (axis times angle, radians).
#[pyfunction]
#[pyo3(signature = (rotvec))]
fn from_rotation_vector<'py>(
    py: Python<'py>,
    rotvec: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let v = vector(rotvec, "rotvec", Some(3))?;
    Ok(to_array(py, &rot::exp_so3(&nalgebra::Vector3::new(v[0], v[1], v[2]))))
}

/// The nearest rotation (Frobenius norm, det +1) to a 3x3 matrix.
#[pyfunction]
#[pyo3(signature = (matrix))]
fn nearest_rotation<'py>(py: Python<'py>, matrix: &Bound<'py, PyAny>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let m = mat3(matrix, "matrix")?;
    Ok(to_array(py, &rot::nearest_rotation(&m).py_err()?))
}

/// Registers the functions on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(euler_zyz, m)?)?;
    m.add_function(wrap_pyfunction!(from_euler_zyz, m)?)?;
    m.add_function(wrap_pyfunction!(rpy, m)?)?;
    m.add_function(wrap_pyfunction!(from_rpy, m)?)?;
    m.add_function(wrap_pyfunction!(quat_xyzw, m)?)?;
    m.add_function(wrap_pyfunction!(from_quat_xyzw, m)?)?;
    m.add_function(wrap_pyfunction!(rotation_vector, m)?)?;
    m.add_function(wrap_pyfunction!(from_rotation_vector, m)?)?;
    m.add_function(wrap_pyfunction!(nearest_rotation, m)?)?;
    Ok(())
}
