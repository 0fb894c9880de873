//! Bindings of `basepose_config::camera`: a whole camera read from and written to the
//! calibration files of ROS (camera_info YAML) and OpenCV (FileStorage YAML/XML).

use std::path::PathBuf;

use basepose_config::camera::Camera;
use basepose_config::camera_file::CameraFileFormat;
use pyo3::prelude::*;

use crate::camera::PySensor;
use crate::convert::{to_array, to_array1};
use crate::errors::{invalid, IntoPy};

/// One camera: the pixel grid with its principal point (`sensor`), f, S and the lens
/// distortion; read by `load_camera`, written by `save`.
#[pyclass(name = "Camera", module = "basepose", frozen)]
#[derive(Debug, Clone)]
pub struct PyCamera {
    inner: Camera,
}

#[pymethods]
impl PyCamera {
    /// The pixel grid: size, pitch, and the principal point as its centre (cx, cy).
    #[getter]
    fn sensor(&self) -> PySensor {
        PySensor {
            inner: self.inner.sensor,
        }
    }
    /// The pinhole matrix K (3x3) in pixels.
    #[getter(K)]
    fn k<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<f64>> {
        to_array(py, &self.inner.intrinsics.k_matrix(&self.inner.sensor))
    }
    /// The distortion (k1, k2, p1, p2, k3), OpenCV order.
    #[getter]
    fn distortion<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        to_array1(py, &self.inner.intrinsics.distortion.to_opencv())
    }
    /// The focal length f in mm (fy times the vertical pitch dy).
    #[getter]
    fn focal_mm(&self) -> f64 {
        self.inner.intrinsics.focal_mm
    }
    /// The scale factor S = fx dx / f.
    #[getter]
    fn scale(&self) -> f64 {
        self.inner.intrinsics.scale
    }
    /// The camera's name from the file (ROS camera_name), or None.
    #[getter]
    fn name(&self) -> Option<String> {
        self.inner.name.clone()
    }

    /// Writes the camera as a calibration file: `format="ros"` (camera_info YAML, the
    /// default) or `"opencv"` (FileStorage: XML when the name ends in .xml, else YAML).
    #[pyo3(signature = (path, format="ros"))]
    fn save(&self, py: Python<'_>, path: PathBuf, format: &str) -> PyResult<()> {
        let xml = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("xml"));
        let f = match format {
            "ros" => CameraFileFormat::Ros,
            "opencv" if xml => CameraFileFormat::OpenCvXml,
            "opencv" => CameraFileFormat::OpenCvYaml,
            other => {
                return Err(invalid(
                    "format",
                    format!("{other:?} is not one of \"ros\", \"opencv\""),
                ))
            }
        };
        py.detach(|| self.inner.save(&path, f)).py_err()
    }

    /// Pickles the sensor, the intrinsics and the name (no file is read on unpickling).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        let c = &self.inner;
        crate::state::reduce(py, "Camera", &(c.sensor, c.intrinsics, &c.name))
    }

    /// The camera as a JSON-ready dict: name, sensor, K, distortion, focal_mm, scale.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let c = &self.inner;
        let d = pyo3::types::PyDict::new(py);
        d.set_item("name", c.name.clone())?;
        d.set_item("sensor", crate::camera::sensor_dict(py, &c.sensor)?)?;
        d.set_item("K", crate::state::rows(py, &c.intrinsics.k_matrix(&c.sensor))?)?;
        d.set_item("distortion", c.intrinsics.distortion.to_opencv().to_vec())?;
        d.set_item("focal_mm", c.intrinsics.focal_mm)?;
        d.set_item("scale", c.intrinsics.scale)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let s = &self.inner.sensor;
        let i = &self.inner.intrinsics;
        let d = i.distortion.to_opencv();
        format!(
            "Camera({}x{}, fx={:.4}, fy={:.4}, cx={:.4}, cy={:.4} px, focal_mm={:.6}, scale={:.6}, distortion=[{:.6}, {:.6}, {:.6}, {:.6}, {:.6}])",
            s.width,
            s.height,
            i.fx(s),
            i.fy(s),
            s.cx,
            s.cy,
            i.focal_mm,
            i.scale,
            d[0],
            d[1],
            d[2],
            d[3],
            d[4]
        )
    }
}

impl PyCamera {
    /// The object a pickle of `Camera` holds.
    pub fn from_state(state: &[u8]) -> PyResult<Self> {
        let (sensor, intrinsics, name) = crate::state::decode("Camera", state)?;
        Ok(Self {
            inner: Camera {
                sensor,
                intrinsics,
                name,
            },
        })
    }
}

/// Reads a camera calibration file: ROS camera_info YAML (plumb_bob; rational_polynomial
/// with k4 = k5 = k6 = 0) or OpenCV FileStorage YAML/XML (`camera_matrix`,
/// `distortion_coefficients`), detected from the text.
///
/// The files carry no pixel pitch: `pixel_pitch_mm` (one number, or `(dx, dy)`) sets it,
/// default 1 mm, so that `focal_mm` is then fy in pixels; pixel quantities (K, the
/// principal point) do not depend on it. `image_size=(width, height)` supplies a size the
/// file lacks (it must agree with the file's when both are given). Errors name the file
/// and the field.
#[pyfunction]
#[pyo3(signature = (path, *, pixel_pitch_mm=None, image_size=None))]
fn load_camera(
    py: Python<'_>,
    path: PathBuf,
    pixel_pitch_mm: Option<&Bound<'_, PyAny>>,
    image_size: Option<(u32, u32)>,
) -> PyResult<PyCamera> {
    let (dx, dy) = match pixel_pitch_mm.filter(|p| !p.is_none()) {
        None => (1.0, 1.0),
        Some(p) => match p.extract::<f64>() {
            Ok(v) => (v, v),
            Err(_) => p
                .extract::<(f64, f64)>()
                .map_err(|_| invalid("pixel_pitch_mm", "expected a number or a (dx, dy) pair in mm"))?,
        },
    };
    let inner = py.detach(|| Camera::load(&path, dx, dy, image_size)).py_err()?;
    Ok(PyCamera { inner })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyCamera>()?;
    m.add_function(wrap_pyfunction!(load_camera, m)?)?;
    Ok(())
}
