//! Bindings of `basepose_core::plan`: the arm configurations that give the most precise
//! base pose (`plan_views`, `ViewPlan`).

use basepose_core::plan::{self, PlanOptions, ViewPlan};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;

use crate::camera::{distortion_arg, PySensor};
use crate::convert::{aliased_pose, finite, points3, pose as pose_arg, to_array, vector};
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
/// `hand_from_camera` has the older name `hand_to_camera` (the positional slot).
#[pyfunction]
#[pyo3(signature = (object_points, sensor, chain, hand_to_camera=None, ref_from_base=None, joints_now=None, *,
    focal_mm, scale, sigma_px, hand_from_camera=None, k=1, margin_px=10.0, yaw_length=None,
    estimate_intrinsics=false, samples=20000, seed=1, distortion=None))]
#[allow(clippy::too_many_arguments)]
fn plan_views(
    py: Python<'_>,
    object_points: &Bound<'_, PyAny>,
    sensor: &PySensor,
    chain: &PySerialChain,
    hand_to_camera: Option<&Bound<'_, PyAny>>,
    ref_from_base: Option<&Bound<'_, PyAny>>,
    joints_now: Option<&Bound<'_, PyAny>>,
    focal_mm: f64,
    scale: f64,
    sigma_px: f64,
    hand_from_camera: Option<&Bound<'_, PyAny>>,
    k: usize,
    margin_px: f64,
    yaw_length: Option<f64>,
    estimate_intrinsics: bool,
    samples: usize,
    seed: u64,
    distortion: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyViewPlan> {
    let pts = points3(object_points, "object_points")?;
    let hand_from_camera = aliased_pose(
        ("hand_from_camera", hand_from_camera),
        ("hand_to_camera", hand_to_camera),
    )?;
    let missing = |name: &str| pyo3::exceptions::PyTypeError::new_err(format!("missing the argument {name}"));
    let base = pose_arg(ref_from_base.ok_or_else(|| missing("ref_from_base"))?, "ref_from_base")?;
    let q = vector(joints_now.ok_or_else(|| missing("joints_now"))?, "joints_now", None)?;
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
#[pyclass(name = "ViewPlan", module = "basepose", frozen, eq)]
#[derive(Debug, PartialEq)]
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
        let p = &self.inner;
        let stds = |(x, y, yaw): (f64, f64, f64)| {
            format!("(x {x:.2e}, y {y:.2e} (chain units), yaw {:.2e}°)", yaw.to_degrees())
        };
        format!(
            "ViewPlan(k={}, predicted_std={}, current_std={})",
            p.joints.len(),
            stds(p.predicted_std),
            p.current_std.map_or("None".to_string(), stds)
        )
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        crate::state::reduce(py, "ViewPlan", &self.inner)
    }

    /// The plan as a JSON-ready dict: joints (k lists), predicted_std,
    /// predicted_covariance, current_std, objective, current_objective, yaw_length.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let p = &self.inner;
        let d = pyo3::types::PyDict::new(py);
        d.set_item("joints", p.joints.clone())?;
        d.set_item("predicted_std", crate::state::triple(p.predicted_std))?;
        d.set_item("predicted_covariance", crate::state::rows(py, &p.predicted_covariance)?)?;
        d.set_item("current_std", p.current_std.map(crate::state::triple))?;
        d.set_item("objective", p.objective)?;
        d.set_item("current_objective", p.current_objective)?;
        d.set_item("yaw_length", p.yaw_length)?;
        Ok(d)
    }
}

impl PyViewPlan {
    /// The object a pickle of `ViewPlan` holds.
    pub fn from_state(state: &[u8]) -> PyResult<Self> {
        let inner: ViewPlan = crate::state::decode("ViewPlan", state)?;
        // `joints` is one (k, dof) array: a state with rows of other lengths is refused.
        let dof = inner.joints.first().map_or(0, Vec::len);
        if inner.joints.iter().any(|row| row.len() != dof) {
            return Err(invalid("ViewPlan", "the pickled joint rows differ in length"));
        }
        Ok(Self { inner })
    }
}

/// Registers the function and class on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(plan_views, m)?)?;
    m.add_class::<PyViewPlan>()?;
    Ok(())
}
