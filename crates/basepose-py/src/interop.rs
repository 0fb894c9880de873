//! Bindings of `basepose_core::interop`: OpenCV rvec/tvec and ROS-style poses.

use basepose_core::interop;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::convert::{pose as pose_arg, to_array, to_array1, vector};
use crate::errors::IntoPy;

/// Two 1-D arrays.
type Pair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

fn three(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; 3]> {
    let v = vector(obj, name, Some(3))?;
    Ok([v[0], v[1], v[2]])
}

/// ref_from_camera (4x4) from OpenCV's rvec, tvec, which map reference to camera
/// coordinates (camera_from_ref): X_cam = Rodrigues(rvec) X_ref + tvec.
#[pyfunction]
fn ref_from_camera_from_rvec_tvec<'py>(
    py: Python<'py>,
    rvec: &Bound<'py, PyAny>,
    tvec: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let p = interop::ref_from_camera_from_rvec_tvec(three(rvec, "rvec")?, three(tvec, "tvec")?).py_err()?;
    Ok(to_array(py, &p.to_matrix()))
}

/// OpenCV's (rvec, tvec), i.e. camera_from_ref, of a ref_from_camera pose (4x4).
#[pyfunction]
fn rvec_tvec_from_ref_from_camera<'py>(py: Python<'py>, ref_from_camera: &Bound<'py, PyAny>) -> PyResult<Pair<'py>> {
    let p = pose_arg(ref_from_camera, "ref_from_camera")?;
    let (r, t) = interop::rvec_tvec_from_ref_from_camera(&p);
    Ok((to_array1(py, &r), to_array1(py, &t)))
}

/// A 4x4 pose from a ROS-style position (3,) and quaternion (x, y, z, w).
#[pyfunction]
fn pose_from_position_quat_xyzw<'py>(
    py: Python<'py>,
    position: &Bound<'py, PyAny>,
    quat_xyzw: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let q = vector(quat_xyzw, "quat_xyzw", Some(4))?;
    let p = interop::pose_from_position_quat_xyzw(three(position, "position")?, [q[0], q[1], q[2], q[3]]).py_err()?;
    Ok(to_array(py, &p.to_matrix()))
}

/// The ROS-style (position (3,), quaternion (x, y, z, w) with w >= 0) of a 4x4 pose.
#[pyfunction]
fn position_quat_xyzw_from_pose<'py>(py: Python<'py>, pose: &Bound<'py, PyAny>) -> PyResult<Pair<'py>> {
    let p = pose_arg(pose, "pose")?;
    let (t, q) = interop::position_quat_xyzw_from_pose(&p);
    Ok((to_array1(py, &t), to_array1(py, &q)))
}

/// Registers the functions on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(ref_from_camera_from_rvec_tvec, m)?)?;
    m.add_function(wrap_pyfunction!(rvec_tvec_from_ref_from_camera, m)?)?;
    m.add_function(wrap_pyfunction!(pose_from_position_quat_xyzw, m)?)?;
    m.add_function(wrap_pyfunction!(position_quat_xyzw_from_pose, m)?)?;
    Ok(())
}
