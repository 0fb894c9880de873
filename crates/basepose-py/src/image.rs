//! Bindings of `basepose_core::render`, `basepose_core::hexagon` and `basepose_core::gray`:
//! synthetic images of the target and sub-pixel hexagon detection. Images are (H, W)
//! uint8 numpy arrays (or paths of image files, str or os.PathLike); other integer or
//! float dtypes are rejected with the argument named (convert with
//! `np.clip(a, 0, 255).astype(np.uint8)`).

use basepose_core::gray::{decode_image, read_image, GrayImage};
use basepose_core::hexagon::{self, DetectOptions, Detection, Roi, Subpixel};
use basepose_core::refine::EstimateOptions;
use basepose_core::render::{self, Antialias, Polarity, RenderOptions};
use basepose_core::target::{DetectContext, HexagonTarget, ObservationDetail, Target};
use basepose_core::Intrinsics;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::camera::{distortion_arg, PySensor};
use crate::choice::py_choice;
use crate::convert::{finite, points2_to_array, points3, pose as pose_arg};
use crate::errors::{invalid, to_py, IntoPy};

/// Reads an (H, W) uint8 image (any strides), or an image file (PNG, JPEG, PNM, TIFF,
/// BMP; colour and 16-bit converted to 8-bit gray) named by a str or os.PathLike path.
pub fn image_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<GrayImage> {
    if obj.is_instance_of::<pyo3::types::PyString>() || obj.hasattr("__fspath__")? {
        let path = crate::convert::path_arg(obj, name)?;
        return read_image(&path).py_err();
    }
    let arr: PyReadonlyArray2<'_, u8> = obj.extract().map_err(|_| {
        let shape = obj
            .getattr("shape")
            .map(|s| s.to_string())
            .unwrap_or_else(|_| "?".into());
        let dtype = obj
            .getattr("dtype")
            .map(|s| s.to_string())
            .unwrap_or_else(|_| type_name(obj));
        invalid(
            name,
            format!("must be a 2-D uint8 array (H, W), got shape {shape} and dtype {dtype}"),
        )
    })?;
    let shape = arr.shape();
    let (h, w) = (shape[0], shape[1]);
    let (hu, wu) = (u32::try_from(h), u32::try_from(w));
    let (Ok(hu), Ok(wu)) = (hu, wu) else {
        return Err(invalid(name, format!("image of {h}x{w} pixels is too large")));
    };
    // One memcpy for a C-contiguous image; strided views are gathered in row order.
    let view = arr.as_array();
    let data: Vec<u8> = match view.as_slice() {
        Some(s) => s.to_vec(),
        None => view.iter().copied().collect(),
    };
    GrayImage::new(wu, hu, data).py_err()
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

pub fn image_to_array<'py>(py: Python<'py>, img: &GrayImage) -> PyResult<Bound<'py, PyArray2<u8>>> {
    let a = Array2::from_shape_vec((img.height as usize, img.width as usize), img.data.clone())
        .map_err(|e| invalid("image", e.to_string()))?;
    Ok(a.into_pyarray(py))
}

py_choice! {
    /// Which way the target's contrast goes; `str(member)` is its name.
    PyPolarity, "Polarity" {
        /// Detection decides from the image (not for rendering).
        Auto = "AUTO" / "auto",
        /// A bright target on a dark background.
        Bright = "BRIGHT" / "bright",
        /// A dark target on a bright background.
        Dark = "DARK" / "dark",
    }
}

impl PyPolarity {
    fn core(self) -> Polarity {
        match self {
            Self::Auto => Polarity::Auto,
            Self::Bright => Polarity::Bright,
            Self::Dark => Polarity::Dark,
        }
    }

    fn of(polarity: Polarity) -> Self {
        match polarity {
            Polarity::Bright => Self::Bright,
            Polarity::Dark => Self::Dark,
            // Auto, and any polarity added to the core later (the enum is non-exhaustive).
            _ => Self::Auto,
        }
    }
}

py_choice! {
    /// How the detector refines the six corners to sub-pixel accuracy; `str(member)` is its name.
    PySubpixel, "Subpixel" {
        /// A blurred-step edge model fitted to each side (the most accurate).
        EdgeModel = "EDGE_MODEL" / "edge-model",
        /// Lines fitted to gradient-weighted edge points.
        GradientLines = "GRADIENT_LINES" / "gradient-lines",
        /// The polygon-approximation corners, unrefined.
        None = "NONE" / "none",
    }
}

/// A synthetic 8-bit image (H, W) of the target polygon (the projected outline of
/// `object_points`, in cyclic order, filled) seen from `pose` (ref_from_camera), with
/// exact-area anti-aliasing (`supersample=0`) or k x k supersampling, optional blur,
/// Gaussian noise (grey levels), `polarity` (a `Polarity` or its name: "bright" target on a
/// dark background, the default, or "dark") and clutter.
#[pyfunction]
#[pyo3(signature = (object_points, sensor, focal_mm, scale, pose, *, supersample=8, noise_sigma=0.0,
    background=30.0, foreground=220.0, seed=0, blur_sigma=0.0, polarity=None, clutter=0, distortion=None))]
#[allow(clippy::too_many_arguments)]
fn render_target<'py>(
    py: Python<'py>,
    object_points: &Bound<'py, PyAny>,
    sensor: &PySensor,
    focal_mm: f64,
    scale: f64,
    pose: &Bound<'py, PyAny>,
    supersample: u32,
    noise_sigma: f64,
    background: f64,
    foreground: f64,
    seed: u64,
    blur_sigma: f64,
    polarity: Option<&Bound<'py, PyAny>>,
    clutter: usize,
    distortion: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray2<u8>>> {
    finite(&[
        ("noise_sigma", noise_sigma),
        ("background", background),
        ("foreground", foreground),
        ("blur_sigma", blur_sigma),
    ])?;
    let pts = points3(object_points, "object_points")?;
    let p = pose_arg(pose, "pose")?;
    let intr = Intrinsics::new(focal_mm, scale)
        .py_err()?
        .with_distortion(distortion_arg(distortion)?);
    let polarity = PyPolarity::from_opt(polarity, "polarity", PyPolarity::Bright)?.core();
    if polarity == Polarity::Auto {
        return Err(invalid("polarity", "rendering needs \"bright\" or \"dark\""));
    }
    let antialias = if supersample == 0 {
        Antialias::Exact
    } else {
        Antialias::Supersample(supersample)
    };
    let opts = RenderOptions::default()
        .with_antialias(antialias)
        .with_noise_sigma(noise_sigma)
        .with_blur_sigma(blur_sigma)
        .with_background(background)
        .with_foreground(foreground)
        .with_polarity(polarity)
        .with_clutter(clutter)
        .with_seed(seed);
    let s = sensor.inner;
    let img = py
        .detach(|| render::render_target(&pts, &s, &intr, &p, &opts))
        .py_err()?;
    image_to_array(py, &img)
}

fn detect_options(
    polarity: Option<&Bound<'_, PyAny>>,
    roi: Option<(u32, u32, u32, u32)>,
    subpixel: Option<&Bound<'_, PyAny>>,
) -> PyResult<DetectOptions> {
    let polarity = PyPolarity::from_opt(polarity, "polarity", PyPolarity::Auto)?.core();
    let subpixel = match PySubpixel::from_opt(subpixel, "subpixel", PySubpixel::EdgeModel)? {
        PySubpixel::EdgeModel => Subpixel::EdgeModel,
        PySubpixel::GradientLines => Subpixel::GradientLines,
        PySubpixel::None => Subpixel::None,
    };
    let roi = roi.map(|(x, y, width, height)| Roi { x, y, width, height });
    Ok(DetectOptions::default()
        .with_polarity(polarity)
        .with_roi(roi)
        .with_subpixel(subpixel))
}

fn report_dict<'py>(py: Python<'py>, d: &Detection) -> PyResult<Bound<'py, PyDict>> {
    let r = &d.report;
    let out = PyDict::new(py);
    out.set_item("score", r.score)?;
    out.set_item("contrast", r.contrast)?;
    out.set_item("threshold", r.threshold)?;
    out.set_item("polarity", PyPolarity::of(r.polarity))?;
    out.set_item("candidates", r.candidates)?;
    out.set_item("hexagons", r.hexagons)?;
    out.set_item("area_px", r.area_px)?;
    out.set_item(
        "side_residual_rms",
        r.sides.iter().map(|s| s.residual_rms).collect::<Vec<_>>(),
    )?;
    out.set_item(
        "side_blur_sigma",
        r.sides.iter().map(|s| s.blur_sigma).collect::<Vec<_>>(),
    )?;
    out.set_item("coarse_vertices", points2_to_array(py, &r.coarse_vertices))?;
    Ok(out)
}

/// Sub-pixel vertices (6, 2) of the hexagon in an (H, W) uint8 image, in cyclic order
/// (counter-clockwise on screen, starting at the topmost corner). With `object_points`
/// (the target's six vertices in {R}, cyclic order) and `sensor`, the vertices are matched
/// to the model and returned in the order of `object_points`, by the match `Locator` uses
/// (the cyclic labelling whose fitted camera reprojects best; `focal_mm` and `scale` hold
/// known intrinsics during that fit), ready for `estimate_camera`. `polarity`: a
/// `Polarity` or its name, "auto" (default), "bright" or "dark" target; `roi`: (x, y,
/// width, height); `subpixel`: a `Subpixel` or its name, "edge-model" (default),
/// "gradient-lines" or "none". With `return_report=True` returns (vertices, report dict).
/// Raises NotFoundError when there is no hexagon or it is clipped by the image border.
#[pyfunction]
#[pyo3(signature = (image, *, polarity=None, roi=None, subpixel=None, return_report=false,
                    object_points=None, sensor=None, focal_mm=None, scale=None))]
#[allow(clippy::too_many_arguments)]
fn detect_hexagon<'py>(
    py: Python<'py>,
    image: &Bound<'py, PyAny>,
    polarity: Option<&Bound<'py, PyAny>>,
    roi: Option<(u32, u32, u32, u32)>,
    subpixel: Option<&Bound<'py, PyAny>>,
    return_report: bool,
    object_points: Option<&Bound<'py, PyAny>>,
    sensor: Option<&PySensor>,
    focal_mm: Option<f64>,
    scale: Option<f64>,
) -> PyResult<Py<PyAny>> {
    let img = image_arg(image, "image")?;
    let opts = detect_options(polarity, roi, subpixel)?;
    let (det, vertices) = match (object_points, sensor) {
        (None, None) => {
            if focal_mm.is_some() || scale.is_some() {
                return Err(invalid("focal_mm", "only used with object_points and sensor"));
            }
            let det = py.detach(|| hexagon::detect_hexagon(&img, &opts)).py_err()?;
            let v = det.vertices.clone();
            (det, v)
        }
        (Some(points), Some(sensor)) => {
            let model = points3(points, "object_points")?;
            if model.len() != 6 {
                return Err(invalid(
                    "object_points",
                    format!("must be the hexagon's 6 vertices (6, 3), got {}", model.len()),
                ));
            }
            let target = HexagonTarget::new(model).py_err()?.with_detect_options(opts);
            let estimate = EstimateOptions::default().with_focal_mm(focal_mm).with_scale(scale);
            let sensor = sensor.inner;
            let observation = py
                .detach(|| target.detect(&img, &DetectContext::new(&sensor, &estimate)))
                .py_err()?;
            match observation.detail {
                ObservationDetail::Hexagon { detection, .. } => (detection, observation.pixels),
                _ => return Err(invalid("object_points", "the hexagon target gave no hexagon detection")),
            }
        }
        (Some(_), None) => return Err(invalid("sensor", "needed with object_points (the match fits a camera)")),
        (None, Some(_)) => return Err(invalid("object_points", "needed with sensor (the model to match)")),
    };
    let v = points2_to_array(py, &vertices);
    if return_report {
        Ok((v, report_dict(py, &det)?).into_pyobject(py)?.into_any().unbind())
    } else {
        Ok(v.into_any().unbind())
    }
}

/// `detect_hexagon` on a list of images in parallel without the GIL. Returns a list with,
/// per image, the (6, 2) vertices or the BaseposeError instance that image raised.
#[pyfunction]
#[pyo3(signature = (images, *, polarity=None, roi=None, subpixel=None))]
fn detect_hexagon_batch<'py>(
    py: Python<'py>,
    images: Vec<Bound<'py, PyAny>>,
    polarity: Option<&Bound<'py, PyAny>>,
    roi: Option<(u32, u32, u32, u32)>,
    subpixel: Option<&Bound<'py, PyAny>>,
) -> PyResult<Vec<Py<PyAny>>> {
    let opts = detect_options(polarity, roi, subpixel)?;
    let imgs: Vec<GrayImage> = images
        .iter()
        .enumerate()
        .map(|(i, im)| image_arg(im, &format!("images[{i}]")))
        .collect::<PyResult<_>>()?;
    let results = py.detach(|| {
        crate::parallel::map(
            &imgs,
            |im| hexagon::detect_hexagon(im, &opts),
            || {
                Err(basepose_core::Error::Degenerate {
                    what: "detect_hexagon_batch",
                    reason: "a worker thread failed".into(),
                })
            },
        )
    });
    results
        .into_iter()
        .map(|r| match r {
            Ok(d) => Ok(points2_to_array(py, &d.vertices).into_any().unbind()),
            Err(e) => Ok(to_py(e).into_value(py).into_any()),
        })
        .collect()
}

/// Decodes image file bytes (PNG, JPEG, PNM, TIFF, BMP) to an (H, W) uint8 gray image;
/// colour and 16-bit images are converted.
#[pyfunction]
fn decode_image_bytes<'py>(py: Python<'py>, data: &[u8]) -> PyResult<Bound<'py, PyArray2<u8>>> {
    let img = decode_image(data).py_err()?;
    image_to_array(py, &img)
}

/// Registers the functions on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPolarity>()?;
    m.add_class::<PySubpixel>()?;
    m.add_function(wrap_pyfunction!(render_target, m)?)?;
    m.add_function(wrap_pyfunction!(detect_hexagon, m)?)?;
    m.add_function(wrap_pyfunction!(detect_hexagon_batch, m)?)?;
    m.add_function(wrap_pyfunction!(decode_image_bytes, m)?)?;
    Ok(())
}
