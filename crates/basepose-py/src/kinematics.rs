//! Bindings of `basepose_core::kinematics` (serial chains, forward kinematics) and
//! `basepose_core::base` (base pose, planar pose and correction).

use basepose_core::base;
use basepose_core::kinematics::{DhConvention, DhJoint, DhRow, FkOptions, SerialChain};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::choice::py_choice;
use crate::convert::{aliased_pose, matrix, path_arg, pose as pose_arg, to_array, vector};
use crate::errors::{invalid, IntoPy};

py_choice! {
    /// The Denavit-Hartenberg form of a table; `str(member)` is its name.
    PyDhConvention, "DhConvention" {
        /// Classic (standard): Rz(theta) Tz(d) Tx(a) Rx(alpha).
        Classic = "CLASSIC" / "classic",
        /// Modified (Craig): Rx(alpha) Tx(a) Rz(theta) Tz(d).
        Modified = "MODIFIED" / "modified",
    }
}

py_choice! {
    /// A moving joint of a Denavit-Hartenberg row; `str(member)` is its name.
    PyJointKind, "JointKind" {
        /// Rotates about z (theta is the joint variable).
        Revolute = "REVOLUTE" / "revolute",
        /// Slides along z (d is the joint variable).
        Prismatic = "PRISMATIC" / "prismatic",
    }
}

/// A serial kinematic chain from a base link to a tip link (URDF or Denavit-Hartenberg).
/// Lengths in metres, angles in radians. `fk(q)` returns base_from_tip (4x4).
#[pyclass(name = "SerialChain", module = "basepose", frozen, eq)]
#[derive(Debug, Clone, PartialEq)]
pub struct PySerialChain {
    pub inner: SerialChain,
}

fn fk_options(allow_outside_limits: bool) -> FkOptions {
    if allow_outside_limits {
        FkOptions::unchecked()
    } else {
        FkOptions::default()
    }
}

#[pymethods]
impl PySerialChain {
    /// The chain between `base_link` and `tip_link` of a URDF given as a file path (str
    /// or os.PathLike such as `pathlib.Path`) or as the XML text itself (a str starting
    /// with `<`). Links off the base-tip path are ignored.
    #[staticmethod]
    #[pyo3(signature = (path_or_xml, base_link, tip_link))]
    fn from_urdf(py: Python<'_>, path_or_xml: &Bound<'_, PyAny>, base_link: &str, tip_link: &str) -> PyResult<Self> {
        let (b, t) = (base_link.to_string(), tip_link.to_string());
        let inner = if path_or_xml.is_instance_of::<pyo3::types::PyString>() {
            let text: String = path_or_xml.extract()?;
            py.detach(|| SerialChain::from_urdf(&text, &b, &t)).py_err()?
        } else {
            let path = path_arg(path_or_xml, "path_or_xml")?;
            py.detach(|| SerialChain::from_urdf_file(&path, &b, &t)).py_err()?
        };
        Ok(Self { inner })
    }

    /// A chain from a Denavit-Hartenberg table: `rows` is a list of dicts with keys `a`,
    /// `alpha`, `d`, `theta` (metres, radians) and optional `kind` (a `JointKind` or its
    /// name, "revolute" or "prismatic"), `lower`, `upper`, `name`. `convention`: a
    /// `DhConvention` or its name, "classic" (default; Rz(theta) Tz(d) Tx(a) Rx(alpha)) or
    /// "modified" (Craig: Rx(alpha) Tx(a) Rz(theta) Tz(d)).
    #[staticmethod]
    #[pyo3(signature = (rows, convention=None))]
    fn from_dh(rows: &Bound<'_, PyList>, convention: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let conv = match PyDhConvention::from_opt(convention, "convention", PyDhConvention::Classic)? {
            PyDhConvention::Classic => DhConvention::Classic,
            PyDhConvention::Modified => DhConvention::Modified,
        };
        let mut table = Vec::with_capacity(rows.len());
        for (i, item) in rows.iter().enumerate() {
            let d = item
                .cast::<PyDict>()
                .map_err(|_| invalid(&format!("rows[{i}]"), "must be a dict"))?;
            for key in d.keys() {
                let k: String = key.extract()?;
                if !["a", "alpha", "d", "theta", "kind", "lower", "upper", "name"].contains(&k.as_str()) {
                    return Err(invalid(&format!("rows[{i}]"), format!("unknown key {k:?}")));
                }
            }
            let get = |key: &str| -> PyResult<f64> {
                match d.get_item(key)? {
                    Some(v) => v
                        .extract::<f64>()
                        .map_err(|_| invalid(&format!("rows[{i}].{key}"), "must be a number")),
                    None => Err(invalid(&format!("rows[{i}]"), format!("missing key {key:?}"))),
                }
            };
            let opt = |key: &str, default: f64| -> PyResult<f64> {
                match d.get_item(key)? {
                    Some(v) if !v.is_none() => v
                        .extract::<f64>()
                        .map_err(|_| invalid(&format!("rows[{i}].{key}"), "must be a number")),
                    _ => Ok(default),
                }
            };
            let kind = match PyJointKind::from_opt(
                d.get_item("kind")?.as_ref(),
                &format!("rows[{i}].kind"),
                PyJointKind::Revolute,
            )? {
                PyJointKind::Revolute => DhJoint::Revolute,
                PyJointKind::Prismatic => DhJoint::Prismatic,
            };
            let (a, alpha, dd, theta) = (get("a")?, get("alpha")?, get("d")?, get("theta")?);
            let mut row = if kind == DhJoint::Prismatic {
                DhRow::prismatic(a, alpha, dd, theta)
            } else {
                DhRow::revolute(a, alpha, dd, theta)
            }
            .with_limits(opt("lower", f64::NEG_INFINITY)?, opt("upper", f64::INFINITY)?);
            if let Some(n) = d.get_item("name")? {
                row = row.named(&n.extract::<String>()?);
            }
            table.push(row);
        }
        Ok(Self {
            inner: SerialChain::from_dh(&table, conv).py_err()?,
        })
    }

    /// The number of moving joints.
    #[getter]
    fn dof(&self) -> usize {
        self.inner.dof()
    }
    /// The moving joints' names, base to tip.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner.joint_names().to_vec()
    }
    /// Lower joint limits (dof,) (-inf where none).
    #[getter]
    fn lower<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        crate::convert::to_array1(py, self.inner.lower())
    }
    /// Upper joint limits (dof,) (+inf where none).
    #[getter]
    fn upper<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        crate::convert::to_array1(py, self.inner.upper())
    }
    /// The link names on the path, base to tip.
    #[getter]
    fn link_names(&self) -> Vec<String> {
        self.inner.link_names().to_vec()
    }

    /// Forward kinematics: base_from_tip (4x4) at joint values `q` (dof,). Values outside
    /// the limits raise InvalidInputError unless `allow_outside_limits=True`.
    #[pyo3(signature = (q, *, allow_outside_limits=false))]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        allow_outside_limits: bool,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = vector(q, "q", None)?;
        let p = self
            .inner
            .base_from_tip_with(&q, &fk_options(allow_outside_limits))
            .py_err()?;
        Ok(to_array(py, &p.to_matrix()))
    }

    /// Every link frame base_from_link (n_links, 4, 4) at `q`, base first.
    #[pyo3(signature = (q, *, allow_outside_limits=false))]
    fn link_frames<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        allow_outside_limits: bool,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let q = vector(q, "q", None)?;
        let frames = self
            .inner
            .link_frames_with(&q, &fk_options(allow_outside_limits))
            .py_err()?;
        Ok(poses_to_array(&frames).into_pyarray(py))
    }

    /// Forward kinematics of many configurations `Q` (M, dof) → (M, 4, 4), computed in
    /// parallel without the GIL.
    #[pyo3(signature = (Q, *, allow_outside_limits=false))]
    #[allow(non_snake_case)]
    fn fk_batch<'py>(
        &self,
        py: Python<'py>,
        Q: &Bound<'py, PyAny>,
        allow_outside_limits: bool,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let opts = fk_options(allow_outside_limits);
        let chain = &self.inner;
        // The matrices are written once into fresh memory (no zero-filled buffer first)
        // and the vector becomes the array's storage without a copy.
        let run = |rows: usize, flat: &[f64]| -> PyResult<Bound<'py, PyArray3<f64>>> {
            let values = py.detach(|| chain.fk_batch_matrices(flat, &opts)).py_err()?;
            let out = Array3::from_shape_vec((rows, 4, 4), values)
                .map_err(|e| invalid("Q", format!("internal: output shape ({e})")))?;
            Ok(out.into_pyarray(py))
        };
        // A C-contiguous float64 (M, dof) array is read in place: no copy, and the core
        // checks finiteness with the limits inside its parallel loop.
        if let Ok(a) = Q.cast::<PyArray2<f64>>() {
            if let Ok(ro) = a.try_readonly() {
                let shape = ro.shape();
                if ro.is_c_contiguous() && shape[1] == chain.dof() {
                    if let Ok(flat) = ro.as_slice() {
                        return run(shape[0], flat);
                    }
                }
            }
        }
        let (rows, flat) = matrix(Q, "Q", None, chain.dof())?;
        run(rows, &flat)
    }

    /// The geometric Jacobian (6, dof) at the tip, rows (angular; linear) in the base frame.
    #[pyo3(signature = (q, *, allow_outside_limits=false))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        allow_outside_limits: bool,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = vector(q, "q", None)?;
        let j = self
            .inner
            .jacobian_with(&q, &fk_options(allow_outside_limits))
            .py_err()?;
        Ok(Array2::from_shape_fn((6, j.ncols()), |(r, c)| j[(r, c)]).into_pyarray(py))
    }

    fn __repr__(&self) -> String {
        format!(
            "SerialChain(base={:?}, tip={:?}, dof={}, joints={:?})",
            self.inner.base_link(),
            self.inner.tip_link(),
            self.inner.dof(),
            self.inner.joint_names()
        )
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        crate::state::reduce(py, "SerialChain", &self.inner)
    }
}

impl PySerialChain {
    /// The object a pickle of `SerialChain` holds.
    pub fn from_state(state: &[u8]) -> PyResult<Self> {
        Ok(Self {
            inner: crate::state::decode("SerialChain", state)?,
        })
    }
}

fn poses_to_array(poses: &[basepose_core::Pose]) -> Array3<f64> {
    let mats: Vec<nalgebra::Matrix4<f64>> = poses.iter().map(|p| p.to_matrix()).collect();
    Array3::from_shape_fn((poses.len(), 4, 4), |(k, i, j)| mats[k][(i, j)])
}

/// The base pose ref_from_base = ref_from_camera (base_from_hand hand_from_camera)^-1
/// (SPEC 1; all 4x4). The arguments have frame names (`ref_from_camera`,
/// `base_from_hand`, `hand_from_camera`); their older names `camera_pose`,
/// `base_to_hand`, `hand_to_camera` (also the positional order) still work.
#[pyfunction]
#[pyo3(signature = (camera_pose=None, base_to_hand=None, hand_to_camera=None, *, ref_from_camera=None,
    base_from_hand=None, hand_from_camera=None))]
fn locate_base<'py>(
    py: Python<'py>,
    camera_pose: Option<&Bound<'py, PyAny>>,
    base_to_hand: Option<&Bound<'py, PyAny>>,
    hand_to_camera: Option<&Bound<'py, PyAny>>,
    ref_from_camera: Option<&Bound<'py, PyAny>>,
    base_from_hand: Option<&Bound<'py, PyAny>>,
    hand_from_camera: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let c = aliased_pose(("ref_from_camera", ref_from_camera), ("camera_pose", camera_pose))?;
    let bh = aliased_pose(("base_from_hand", base_from_hand), ("base_to_hand", base_to_hand))?;
    let hc = aliased_pose(
        ("hand_from_camera", hand_from_camera),
        ("hand_to_camera", hand_to_camera),
    )?;
    Ok(to_array(py, &base::locate_base(&c, &bh, &hc).to_matrix()))
}

/// The planar part (x, y, yaw) of a base pose (4x4).
#[pyfunction]
#[pyo3(signature = (H))]
#[allow(non_snake_case)]
fn planar_pose(H: &Bound<'_, PyAny>) -> PyResult<(f64, f64, f64)> {
    Ok(base::planar_pose(&pose_arg(H, "H")?))
}

/// The planar correction (dx, dy, dyaw) between two base poses (4x4 ref_from_base): the
/// body-frame motion (dx forward, dy left, then turn dyaw) that takes the measured base
/// onto the commanded one, measured * delta = commanded; dyaw in (-pi, pi].
#[pyfunction]
fn planar_correction(commanded: &Bound<'_, PyAny>, measured: &Bound<'_, PyAny>) -> PyResult<(f64, f64, f64)> {
    Ok(base::planar_correction(
        &pose_arg(commanded, "commanded")?,
        &pose_arg(measured, "measured")?,
    ))
}

/// A robot shipped with basepose: "youbot" (5-joint arm with gripper on a mobile platform)
/// or "ur5" (6-joint UR5-class arm from its published DH parameters). Returns a dict with
/// `urdf` (text), `base_link`, `hand_link`, `camera_link`, `chain` (base to hand) and
/// `hand_from_camera` (4x4, the wrist camera's hand-eye transform).
#[pyfunction]
fn example_robot<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
    use basepose_core::kinematics::examples as ex;
    let (urdf, base, hand, camera) = match name {
        "youbot" => (ex::YOUBOT_URDF, ex::YOUBOT_BASE, ex::YOUBOT_HAND, ex::YOUBOT_CAMERA),
        "ur5" => (ex::UR5_URDF, ex::UR5_BASE, ex::UR5_HAND, ex::UR5_CAMERA),
        other => return Err(invalid("name", format!("{other:?} is not one of \"youbot\", \"ur5\""))),
    };
    let chain = SerialChain::from_urdf_str(urdf, base, hand).py_err()?;
    let hand_from_camera = SerialChain::from_urdf_str(urdf, hand, camera)
        .py_err()?
        .base_from_tip(&[])
        .py_err()?;
    let d = PyDict::new(py);
    d.set_item("urdf", urdf)?;
    d.set_item("base_link", base)?;
    d.set_item("hand_link", hand)?;
    d.set_item("camera_link", camera)?;
    d.set_item("chain", Py::new(py, PySerialChain { inner: chain })?)?;
    d.set_item("hand_from_camera", to_array(py, &hand_from_camera.to_matrix()))?;
    Ok(d)
}

/// Registers the classes and functions on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySerialChain>()?;
    m.add_class::<PyDhConvention>()?;
    m.add_class::<PyJointKind>()?;
    m.add_function(wrap_pyfunction!(locate_base, m)?)?;
    m.add_function(wrap_pyfunction!(planar_pose, m)?)?;
    m.add_function(wrap_pyfunction!(planar_correction, m)?)?;
    m.add_function(wrap_pyfunction!(example_robot, m)?)?;
    Ok(())
}
