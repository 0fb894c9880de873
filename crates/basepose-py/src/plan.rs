//! Bindings of `basepose_core::plan`: the arm configurations that give the most precise
//! base pose (`plan_views`, `ViewPlan`).

use basepose_core::plan::{self, PlanOptions, ViewPlan};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;

use crate::camera::{distortion_arg, PySensor};
use crate::convert::{finite, points3, pose as pose_arg, to_array, vector};
use crate::errors::{invalid, IntoPy};
use crate::kinematics::PySerialChain;

/// The k joint configurations (within the limits, the whole target at least `margin_px`
/// inside the image, in front of the camera, seen from the side the current view sees)
/// that minimise the predicted planar base uncertainty sx² + sy² + (L syaw)² of the
/// fused estimate, by the Cramér-Rao bound for pixel noise `sigma_px`. L = `yaw_length`
/// (default: horizontal distance from the base to the target). `estimate_intrinsics`:
/// predict for f and S estimated from the images (`focal_mm`, `scale` nominal) instead of
/// known. The search is deterministic (`samples` configurations from `seed`, then a
/// compass search). Returns a `ViewPlan`; raises NotFoundError when no view is feasible.
#[pyfunction]
#[pyo3(signature = (object_points, sensor, chain, hand_to_camera, ref_from_base, joints_now, *, focal_mm, scale,
    sigma_px, k=1, margin_px=10.0, yaw_length=None, estimate_intrinsics=false, samples=20000, seed=1,
    distortion=None))]
#[allow(clippy::too_many_arguments)]
fn plan_views(
    py: Python<'_>,
    object_points: &Bound<'_, PyAny>,
    sensor: &PySensor,
    chain: &PySerialChain,
    hand_to_camera: &Bound<'_, PyAny>,
    ref_from_base: &Bound<'_, PyAny>,
    joints_now: &Bound<'_, PyAny>,
    focal_mm: f64,
    scale: f64,
    sigma_px: f64,
    k: usize,
    margin_px: f64,
    yaw_length: Option<f64>,
    estimate_intrinsics: bool,
    samples: usize,
    seed: u64,
    distortion: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyViewPlan> {
    let pts = points3(object_points, "object_points")?;
    let hand_from_camera = pose_arg(hand_to_camera, "hand_to_camera")?;
    let base = pose_arg(ref_from_base, "ref_from_base")?;
    let q = vector(joints_now, "joints_now", None)?;
    finite(&[
        ("focal_mm", focal_mm),
        ("scale", scale),
        ("sigma_px", sigma_px),
        ("margin_px", margin_px),
    ])?;
    if k > 64 {
        return Err(invalid("k", format!("{k} views is more than the planner handles (64)")));
    }
    let options = PlanOptions::default()
        .with_focal_mm(focal_mm)
        .with_scale(scale)
        .with_distortion(distortion_arg(distortion)?)
        .with_sigma_px(sigma_px)
        .with_k(k)
        .with_margin_px(margin_px)
        .with_yaw_length(yaw_length)
        .with_samples(samples)
        .with_seed(seed)
        .with_estimate_intrinsics(estimate_intrinsics);
    let s = sensor.inner;
    let c = &chain.inner;
    let p = py
        .detach(|| plan::plan_views(&pts, &s, c, &hand_from_camera, &base, &q, &options))
        .py_err()?;
    Ok(PyViewPlan { inner: p })
}

/// The result of `plan_views`.
#[pyclass(name = "ViewPlan", module = "basepose", frozen)]
#[derive(Debug)]
pub struct PyViewPlan {
    inner: ViewPlan,
}

#[pymethods]
impl PyViewPlan {
    /// The planned joint configurations (k, dof).
    #[getter]
    fn joints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let j = &self.inner.joints;
        let dof = j.first().map_or(0, Vec::len);
        Array2::from_shape_fn((j.len(), dof), |(r, c)| j[r][c]).into_pyarray(py)
    }
    /// Predicted standard deviations of (x, y, yaw) from the planned views fused.
    #[getter]
    fn predicted_std(&self) -> (f64, f64, f64) {
        self.inner.predicted_std
    }
    /// Predicted covariance (3x3) of (x, y, yaw).
    #[getter]
    fn predicted_covariance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_array(py, &self.inner.predicted_covariance)
    }
    /// The same for the single current view `joints_now`; None when it does not see the
    /// whole target.
    #[getter]
    fn current_std(&self) -> Option<(f64, f64, f64)> {
        self.inner.current_std
    }
    /// The objective sx² + sy² + (L syaw)² of the plan.
    #[getter]
    fn objective(&self) -> f64 {
        self.inner.objective
    }
    /// The objective of the current view, or None.
    #[getter]
    fn current_objective(&self) -> Option<f64> {
        self.inner.current_objective
    }
    /// The length L weighting the yaw.
    #[getter]
    fn yaw_length(&self) -> f64 {
        self.inner.yaw_length
    }
    fn __repr__(&self) -> String {
        format!(
            "ViewPlan(k={}, predicted_std={:?}, current_std={:?})",
            self.inner.joints.len(),
            self.inner.predicted_std,
            self.inner.current_std
        )
    }
}

/// Registers the function and class on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(plan_views, m)?)?;
    m.add_class::<PyViewPlan>()?;
    Ok(())
}
