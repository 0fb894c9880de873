//! The one numpy conversion module. Inputs are accepted as anything `numpy.asarray` takes
//! (lists, C- or Fortran-ordered or strided arrays, float32, ints) and converted to float64;
//! a wrong shape or a NaN/inf raises `InvalidInputError` naming the argument.

use nalgebra::{Matrix3, Matrix4, Vector2, Vector3};
use numpy::ndarray::{Array2, ArrayView2};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn, PyArrayMethods, PyUntypedArrayMethods, ToPyArray,
};
use pyo3::prelude::*;

use crate::errors::invalid;

/// A float64 array view of `obj` with its shape, or a `TypeError`/`InvalidInputError`.
fn as_f64<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<PyArrayLikeDyn<'py, f64, AllowTypeChange>> {
    obj.extract::<PyArrayLikeDyn<'py, f64, AllowTypeChange>>()
        .map_err(|e| pyo3::exceptions::PyTypeError::new_err(format!("{name}: expected an array of numbers ({e})")))
}

/// The shape and the row-major values of `obj` as float64. A float64 ndarray is read in
/// place (one memcpy when C-contiguous); anything else goes through `numpy.asarray`.
fn read_f64(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<usize>, Vec<f64>)> {
    if let Ok(a) = obj.cast::<numpy::PyArrayDyn<f64>>() {
        // A C-contiguous array is copied out at once: no dynamic borrow to take and
        // release, which costs more than the copy for the small arrays of a per-frame
        // call. (`to_vec` alone would also take Fortran order, whose memory is not
        // row-major.)
        if a.is_c_contiguous() {
            if let Ok(data) = a.to_vec() {
                return Ok((a.shape().to_vec(), data));
            }
        }
        // Fortran-ordered or strided: element by element, in row-major order.
        let ro = a.try_readonly().map_err(|e| invalid(name, e.to_string()))?;
        let data = ro.as_array().iter().copied().collect();
        return Ok((ro.shape().to_vec(), data));
    }
    let arr = as_f64(obj, name)?;
    let shape = arr.shape().to_vec();
    let data = arr.as_array().iter().copied().collect();
    Ok((shape, data))
}

fn shape_str(shape: &[usize]) -> String {
    let inner: Vec<String> = shape.iter().map(|s| s.to_string()).collect();
    if inner.len() == 1 {
        format!("({},)", inner[0])
    } else {
        format!("({})", inner.join(", "))
    }
}

/// Reads a (rows, cols) float64 array (rows free when `rows` is None), checking finiteness.
pub fn matrix(obj: &Bound<'_, PyAny>, name: &str, rows: Option<usize>, cols: usize) -> PyResult<(usize, Vec<f64>)> {
    let (shape, data) = read_f64(obj, name)?;
    let want = match rows {
        Some(r) => format!("({r}, {cols})"),
        None => format!("(N, {cols})"),
    };
    if shape.len() != 2 || shape[1] != cols || rows.is_some_and(|r| r != shape[0]) {
        return Err(invalid(
            name,
            format!("has shape {}, expected {want}", shape_str(&shape)),
        ));
    }
    if let Some((i, v)) = data.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(invalid(name, format!("has a non-finite value ({v}) at flat index {i}")));
    }
    Ok((shape[0], data))
}

/// Reads a 1-D float64 array of length `len` (any length when None).
pub fn vector(obj: &Bound<'_, PyAny>, name: &str, len: Option<usize>) -> PyResult<Vec<f64>> {
    let (shape, out) = read_f64(obj, name)?;
    if shape.len() != 1 || len.is_some_and(|l| l != shape[0]) {
        let want = len.map_or("(N,)".to_string(), |l| format!("({l},)"));
        return Err(invalid(
            name,
            format!("has shape {}, expected {want}", shape_str(&shape)),
        ));
    }
    if let Some((i, v)) = out.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(invalid(name, format!("has a non-finite value ({v}) at index {i}")));
    }
    Ok(out)
}

/// An (N, 3) array as points.
pub fn points3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<Vector3<f64>>> {
    let (n, v) = matrix(obj, name, None, 3)?;
    Ok((0..n)
        .map(|i| Vector3::new(v[3 * i], v[3 * i + 1], v[3 * i + 2]))
        .collect())
}

/// An (N, 2) array as pixels.
pub fn points2(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<Vector2<f64>>> {
    let (n, v) = matrix(obj, name, None, 2)?;
    Ok((0..n).map(|i| Vector2::new(v[2 * i], v[2 * i + 1])).collect())
}

/// A 3×3 array.
pub fn mat3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Matrix3<f64>> {
    let (_, v) = matrix(obj, name, Some(3), 3)?;
    Ok(Matrix3::from_row_slice(&v))
}

/// A 4×4 array.
pub fn mat4(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Matrix4<f64>> {
    let (_, v) = matrix(obj, name, Some(4), 4)?;
    Ok(Matrix4::from_row_slice(&v))
}

/// A 4×4 array validated as a rigid pose.
pub fn pose(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<basepose_core::Pose> {
    let m = mat4(obj, name)?;
    basepose_core::Pose::from_matrix(name, &m).map_err(crate::errors::to_py)
}

/// A nalgebra matrix as a new numpy array.
pub fn to_array<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &nalgebra::SMatrix<f64, R, C>,
) -> Bound<'py, PyArray2<f64>> {
    // nalgebra stores columns; the transpose's storage is the row-major (C-order) data,
    // which numpy copies into an array it owns (no Rust-owned buffer to wrap).
    let t = m.transpose();
    match ArrayView2::from_shape((R, C), t.as_slice()) {
        Ok(view) => view.to_pyarray(py),
        Err(_) => Array2::from_shape_fn((R, C), |(i, j)| m[(i, j)]).into_pyarray(py),
    }
}

/// A list of 2-vectors as an (N, 2) array.
pub fn points2_to_array<'py>(py: Python<'py>, pts: &[Vector2<f64>]) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((pts.len(), 2), |(i, j)| pts[i][j]).into_pyarray(py)
}

/// A slice as a 1-D array.
pub fn to_array1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// Checks named scalars for NaN/inf.
pub fn finite(values: &[(&str, f64)]) -> PyResult<()> {
    for (name, v) in values {
        if !v.is_finite() {
            return Err(invalid(name, format!("must be finite, got {v}")));
        }
    }
    Ok(())
}

/// A file path given as str, bytes or `os.PathLike` (`pathlib.Path`); a `TypeError`
/// naming the argument otherwise.
pub fn path_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<std::path::PathBuf> {
    obj.extract::<std::path::PathBuf>().map_err(|_| {
        let ty = obj.get_type().name().map(|n| n.to_string()).unwrap_or_default();
        pyo3::exceptions::PyTypeError::new_err(format!("{name}: expected a path (str or os.PathLike), got {ty}"))
    })
}

/// The argument given under its frame name `new` (`hand_from_camera`) or its older name
/// `old` (`hand_to_camera`), with the name it came under; a `TypeError` naming both when
/// it is missing or given twice. `None` counts as not given.
pub fn alias<'a, 'py>(
    new: (&'static str, Option<&'a Bound<'py, PyAny>>),
    old: (&'static str, Option<&'a Bound<'py, PyAny>>),
) -> PyResult<(&'static str, &'a Bound<'py, PyAny>)> {
    let given = |o: Option<&'a Bound<'py, PyAny>>| o.filter(|o| !o.is_none());
    match (given(new.1), given(old.1)) {
        (Some(p), None) => Ok((new.0, p)),
        (None, Some(p)) => Ok((old.0, p)),
        (Some(_), Some(_)) => Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "{} and {} are the same argument (the second is its older name): give one",
            new.0, old.0
        ))),
        (None, None) => Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "missing the argument {} (older name {})",
            new.0, old.0
        ))),
    }
}

/// A 4x4 pose argument under its frame name or its older name ([`alias`]).
pub fn aliased_pose(
    new: (&'static str, Option<&Bound<'_, PyAny>>),
    old: (&'static str, Option<&Bound<'_, PyAny>>),
) -> PyResult<basepose_core::Pose> {
    let (name, obj) = alias(new, old)?;
    pose(obj, name)
}
