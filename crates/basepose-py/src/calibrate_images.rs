//! `calibrate_intrinsics_from_images`: the calibration straight from images of a known
//! target (`bp.Target`): each image is detected in parallel without the GIL, images where
//! the target is not found (or of another size than the first) are left out and reported,
//! the rest calibrated together with `calibrate_intrinsics`.

use basepose_core::calibrate::{calibrate_intrinsics, CalibrateOptions, CalibrationView};
use basepose_core::{DetectContext, EstimateOptions, Sensor};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PySequence};

use crate::calibrate::{distortion_mode, PyIntrinsicsCalibration};
use crate::camera::PySensor;
use crate::errors::{invalid, IntoPy};
use crate::image::image_arg;
use crate::target::PyTarget;

/// The result: the calibration, the indices of the images it used (the order of its
/// per-view results), and {index: reason} for the images it left out.
type FromImages<'py> = (PyIntrinsicsCalibration, Vec<usize>, Bound<'py, PyDict>);

/// Calibrates f, S, the principal point (unless `fix_principal_point=True`) and the
/// distortion from `images` ((H, W) uint8 arrays or image file paths) of `target` (for
/// example `Target.chessboard(9, 6, 0.025)`). `sensor` defaults to the first image's size
/// with `pixel_pitch_mm` (1: focal_mm is then fy in px). Returns (calibration, used image
/// indices, {index: reason} of the images left out); NotFoundError naming every image when
/// none shows the target.
#[pyfunction]
#[pyo3(signature = (images, target, sensor=None, *, distortion=None, sigma_px=None, fix_principal_point=false, pixel_pitch_mm=1.0))]
#[allow(clippy::too_many_arguments)]
pub fn calibrate_intrinsics_from_images<'py>(
    py: Python<'py>,
    images: &Bound<'py, PyAny>,
    target: &PyTarget,
    sensor: Option<&PySensor>,
    distortion: Option<&Bound<'py, PyAny>>,
    sigma_px: Option<f64>,
    fix_principal_point: bool,
    pixel_pitch_mm: f64,
) -> PyResult<FromImages<'py>> {
    let seq = images
        .cast::<PySequence>()
        .map_err(|_| invalid("images", "expected a list of images (arrays or file paths)"))?;
    let mut decoded = Vec::with_capacity(seq.len()?);
    for (i, item) in seq.try_iter()?.enumerate() {
        decoded.push(image_arg(&item?, &format!("images[{i}]"))?);
    }
    let Some(first) = decoded.first() else {
        return Err(invalid("images", "is empty"));
    };
    let sensor: Sensor = match sensor {
        Some(s) => s.inner,
        None => Sensor::new(first.width, first.height, pixel_pitch_mm, pixel_pitch_mm).map_err(|e| {
            invalid(
                "pixel_pitch_mm",
                format!("{pixel_pitch_mm} does not make a sensor for the first image ({e})"),
            )
        })?,
    };
    let mode = distortion_mode(distortion)?;
    let t = target.target();
    let estimate = EstimateOptions::default();
    let found = py.detach(|| {
        crate::parallel::map(
            &decoded,
            |img| {
                if (img.width, img.height) != (sensor.width, sensor.height) {
                    return Err(format!(
                        "{}x{} px, not the sensor's {}x{}",
                        img.width, img.height, sensor.width, sensor.height
                    ));
                }
                t.detect(img, &DetectContext::new(&sensor, &estimate))
                    .map_err(|e| format!("target not found ({e})"))
            },
            || Err("the detector panicked".to_string()),
        )
    });
    let rejected = PyDict::new(py);
    let mut used = Vec::new();
    let mut views = Vec::new();
    for (i, r) in found.into_iter().enumerate() {
        match r {
            Ok(obs) => {
                used.push(i);
                views.push(CalibrationView::new(obs.object_points, obs.pixels));
            }
            Err(why) => rejected.set_item(i, why)?,
        }
    }
    if views.is_empty() {
        let why: Vec<String> = rejected.iter().map(|(k, v)| format!("images[{k}]: {v}")).collect();
        return Err(crate::errors::NotFoundError::new_err(format!(
            "no image shows the {} target: {}",
            t.kind(),
            why.join("; ")
        )));
    }
    let opts = CalibrateOptions::default()
        .with_distortion(mode)
        .with_sigma_px(sigma_px)
        .with_fix_principal_point(fix_principal_point);
    let inner = py.detach(|| calibrate_intrinsics(&views, &sensor, &opts)).py_err()?;
    Ok((PyIntrinsicsCalibration { inner }, used, rejected))
}
