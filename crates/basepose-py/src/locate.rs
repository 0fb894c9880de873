//! Bindings of `basepose_core::locate` and `basepose_core::config`: the whole job from an
//! image and the joint values to the base pose (`Locator`, `Location`).

use std::path::Path;

use basepose_config::Config;
use basepose_core::locate::{Location, Locator};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::camera::PyCameraEstimate;
use crate::convert::{points2_to_array, to_array, vector};
use crate::errors::IntoPy;
use crate::image::image_arg;

/// The base locator of a config: `config` is a path to a TOML/JSON file or a dict of the
/// same schema (docs/config.md: [camera], [target], [arm], [hand_eye], [base], [noise],
/// [checks]). `.locate(image, joints)` detects the target, estimates the camera and returns
/// the base pose (ref_from_base, metres) as a `Location`, with `status` "suspect" and its
/// `warnings` when a health check fails; with `strict=True` a suspect pose raises
/// `SuspectError` instead.
#[pyclass(name = "Locator", module = "basepose", frozen)]
#[derive(Debug)]
pub struct PyLocator {
    inner: Locator,
    strict: bool,
    joints: Option<Vec<f64>>,
}

impl PyLocator {
    /// The joints given, or the config's `arm.joints`.
    fn joints(&self, joints: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<f64>> {
        match joints {
            Some(j) if !j.is_none() => vector(j, "joints", None),
            _ => self
                .joints
                .clone()
                .ok_or_else(|| crate::errors::invalid("joints", "not given and the config has no arm.joints")),
        }
    }

    /// The Python result, or `SuspectError` for a suspect pose of a strict locator.
    fn result(&self, l: Location) -> PyResult<PyLocation> {
        if self.strict && !l.warnings.is_empty() {
            let text: Vec<String> = l.warnings.iter().map(|w| w.to_string()).collect();
            return Err(crate::errors::SuspectError::new_err(format!(
                "suspect base pose: {}",
                text.join("; ")
            )));
        }
        Ok(PyLocation {
            inner: l,
            sensor: *self.inner.sensor(),
        })
    }
}

#[pymethods]
impl PyLocator {
    #[new]
    #[pyo3(signature = (config, strict = false))]
    fn new(py: Python<'_>, config: &Bound<'_, PyAny>, strict: bool) -> PyResult<Self> {
        let (cfg, source) = if let Ok(d) = config.cast::<PyDict>() {
            let json: String = py.import("json")?.call_method1("dumps", (d,))?.extract()?;
            (
                Config::parse(&json, true, Path::new("<dict>")).py_err()?,
                std::path::PathBuf::from("<dict>"),
            )
        } else {
            let path: std::path::PathBuf = config.extract().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err("config: expected a path (str or os.PathLike) or a dict")
            })?;
            (Config::load(&path).py_err()?, path)
        };
        Ok(Self {
            inner: cfg.locator(&source).py_err()?,
            strict,
            joints: cfg.arm.as_ref().and_then(|a| a.joints.clone()),
        })
    }

    /// The arm's degrees of freedom.
    #[getter]
    fn dof(&self) -> usize {
        self.inner.chain().dof()
    }

    /// True when a suspect pose raises `SuspectError`.
    #[getter]
    fn strict(&self) -> bool {
        self.strict
    }

    /// Locates the base from an (H, W) uint8 image and the joint values (dof,); `joints`
    /// defaults to the config's `arm.joints`.
    #[pyo3(signature = (image, joints = None))]
    fn locate(
        &self,
        py: Python<'_>,
        image: &Bound<'_, PyAny>,
        joints: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyLocation> {
        let img = image_arg(image, "image")?;
        let q = self.joints(joints)?;
        let loc = &self.inner;
        let l = py.detach(|| loc.locate(&img, &q)).py_err()?;
        self.result(l)
    }

    /// Locates the base from pixels (N, 2) already in the order of the target points;
    /// `joints` defaults to the config's `arm.joints`.
    #[pyo3(signature = (pixels, joints = None))]
    fn locate_pixels(
        &self,
        py: Python<'_>,
        pixels: &Bound<'_, PyAny>,
        joints: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyLocation> {
        let px = crate::convert::points2(pixels, "pixels")?;
        let q = self.joints(joints)?;
        let loc = &self.inner;
        let l = py.detach(|| loc.locate_pixels(&px, &q)).py_err()?;
        self.result(l)
    }
}

/// The result of `Locator.locate`.
#[pyclass(name = "Location", module = "basepose", frozen)]
#[derive(Debug)]
pub struct PyLocation {
    inner: Location,
    sensor: basepose_core::Sensor,
}

#[pymethods]
impl PyLocation {
    /// ref_from_base (4x4, metres).
    #[getter]
    fn base_pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_array(py, &self.inner.ref_from_base.to_matrix())
    }
    /// Covariance (6x6) of (dtheta, t) of the base pose (left rotation increment, radians;
    /// then translation, metres).
    #[getter]
    fn base_covariance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let c = &self.inner.base_covariance;
        Array2::from_shape_fn((6, 6), |(i, j)| c[(i, j)]).into_pyarray(py)
    }
    /// The camera estimate behind it.
    #[getter]
    fn camera(&self) -> PyCameraEstimate {
        PyCameraEstimate {
            inner: self.inner.camera.clone(),
            sensor: self.sensor,
        }
    }
    /// The detected vertices (N, 2) in the order of the target points.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        points2_to_array(py, &self.inner.vertices)
    }
    /// The planar base pose (x, y, yaw).
    #[getter]
    fn planar(&self) -> (f64, f64, f64) {
        self.inner.planar
    }
    /// Standard deviations of (x, y, yaw).
    #[getter]
    fn planar_std(&self) -> (f64, f64, f64) {
        self.inner.planar_std
    }
    /// The planar correction (dx, dy, dyaw) against the config's commanded base pose, or
    /// None without one: measured * delta = commanded.
    #[getter]
    fn correction(&self) -> Option<(f64, f64, f64)> {
        self.inner.correction
    }
    /// "ok", or "suspect" when a health check failed (see `warnings`).
    #[getter]
    fn status(&self) -> &'static str {
        self.inner.status.name()
    }
    /// The failed health checks, one sentence each naming the figure and its limit (empty
    /// when `status` is "ok").
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings.iter().map(|w| w.to_string()).collect()
    }
    /// The keys of the failed checks ("residual", "residual_over_sigma", "offset", "tilt",
    /// "position_std", "yaw_std", "unobservable"), in the order of `warnings`.
    #[getter]
    fn failed_checks(&self) -> Vec<&'static str> {
        self.inner.warnings.iter().map(|w| w.check()).collect()
    }
    /// The out-of-plane health check: dict with dz (m), roll, pitch, tilt (rad).
    #[getter]
    fn out_of_plane<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let o = &self.inner.out_of_plane;
        let d = PyDict::new(py);
        d.set_item("dz", o.dz)?;
        d.set_item("roll", o.roll)?;
        d.set_item("pitch", o.pitch)?;
        d.set_item("tilt", o.tilt)?;
        Ok(d)
    }
}

/// Registers the classes on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyLocator>()?;
    m.add_class::<PyLocation>()?;
    Ok(())
}
