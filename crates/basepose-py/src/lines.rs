//! Bindings of `basepose_core::lines`: the linear line-plane solver.

use basepose_core::lines::{self, LineMethod, LineOptions};
use pyo3::prelude::*;

use crate::camera::{PyCameraEstimate, PySensor};
use crate::convert::{points2, points3};
use crate::errors::IntoPy;

/// The linear line-plane solver (SPEC 3.1) for f, S and the pose ref_from_camera from
/// N >= 6 correspondences. `object_points` (N, 3) in {R} (any length unit; the translation
/// comes out in it), `pixels` (N, 2). `method`: "homogeneous" (default; an exactly planar
/// target uses the planar variant), "paper" (the r5-normalised form, eq. 23) or "planar".
#[pyfunction]
#[pyo3(signature = (object_points, pixels, sensor, method="homogeneous"))]
fn solve_lines(
    py: Python<'_>,
    object_points: &Bound<'_, PyAny>,
    pixels: &Bound<'_, PyAny>,
    sensor: &PySensor,
    method: &str,
) -> PyResult<PyCameraEstimate> {
    let pts = points3(object_points, "object_points")?;
    let px = points2(pixels, "pixels")?;
    let method: LineMethod = method.parse().py_err()?;
    let opts = LineOptions {
        method,
        ..Default::default()
    };
    let s = sensor.inner;
    let est = py.detach(|| lines::solve_lines(&pts, &px, &s, &opts)).py_err()?;
    Ok(PyCameraEstimate { inner: est, sensor: s })
}

/// Registers the functions on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(solve_lines, m)?)?;
    Ok(())
}
