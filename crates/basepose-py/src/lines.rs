//! Bindings of `basepose_core::lines`: the linear line-plane solver.

use basepose_core::lines::{self, LineMethod, LineOptions};
use pyo3::prelude::*;

use crate::camera::{PyCameraEstimate, PySensor};
use crate::choice::py_choice;
use crate::convert::{points2, points3};
use crate::errors::IntoPy;

py_choice! {
    /// The form of the linear line-plane solver (SPEC 3.1); `str(member)` is its name.
    PyLineMethod, "LineMethod" {
        /// The homogeneous 9-unknown form (an exactly planar target uses the planar variant).
        Homogeneous = "HOMOGENEOUS" / "homogeneous",
        /// The paper's r5-normalised form (eq. 23).
        Paper = "PAPER" / "paper",
        /// The planar-target variant.
        Planar = "PLANAR" / "planar",
    }
}

impl PyLineMethod {
    /// The core method.
    pub fn core(self) -> LineMethod {
        match self {
            Self::Homogeneous => LineMethod::Homogeneous,
            Self::Paper => LineMethod::Paper,
            Self::Planar => LineMethod::Planar,
        }
    }

    /// The member of a core method.
    pub fn of(method: LineMethod) -> Self {
        match method {
            LineMethod::Paper => Self::Paper,
            LineMethod::Planar => Self::Planar,
            // Homogeneous, and any form added to the core later (the enum is non-exhaustive).
            _ => Self::Homogeneous,
        }
    }
}

/// The linear line-plane solver (SPEC 3.1) for f, S and the pose ref_from_camera from
/// N >= 6 correspondences. `object_points` (N, 3) in {R} (any length unit; the translation
/// comes out in it), `pixels` (N, 2). `method`: a `LineMethod` or its name: "homogeneous"
/// (default; an exactly planar target uses the planar variant), "paper" (the r5-normalised
/// form, eq. 23) or "planar".
#[pyfunction]
#[pyo3(signature = (object_points, pixels, sensor, method=None))]
fn solve_lines(
    py: Python<'_>,
    object_points: &Bound<'_, PyAny>,
    pixels: &Bound<'_, PyAny>,
    sensor: &PySensor,
    method: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyCameraEstimate> {
    let pts = points3(object_points, "object_points")?;
    let px = points2(pixels, "pixels")?;
    let method = PyLineMethod::from_opt(method, "method", PyLineMethod::Homogeneous)?.core();
    let opts = LineOptions::default().with_method(method);
    let s = sensor.inner;
    let est = py.detach(|| lines::solve_lines(&pts, &px, &s, &opts)).py_err()?;
    Ok(PyCameraEstimate { inner: est, sensor: s })
}

/// Registers the functions on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyLineMethod>()?;
    m.add_function(wrap_pyfunction!(solve_lines, m)?)?;
    Ok(())
}
