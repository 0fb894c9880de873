//! The Python exception hierarchy: `BaseposeError(ValueError)` and one subclass per
//! [`basepose_core::ErrorKind`]. Messages are the core's, which name the argument and carry
//! the numbers.

use basepose_core::{Error, ErrorKind};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

create_exception!(
    basepose,
    BaseposeError,
    PyValueError,
    "Base class of every basepose error (a ValueError)."
);
create_exception!(
    basepose,
    InvalidInputError,
    BaseposeError,
    "Malformed input: wrong shape, NaN/inf, out-of-range value."
);
create_exception!(
    basepose,
    TooFewPointsError,
    BaseposeError,
    "Fewer points (or views) than the model needs."
);
create_exception!(
    basepose,
    DegenerateError,
    BaseposeError,
    "Geometrically degenerate data: collinear, rank-deficient, behind the camera."
);
create_exception!(
    basepose,
    NotFoundError,
    BaseposeError,
    "Something searched for was not found (a link, a hexagon)."
);
create_exception!(
    basepose,
    ConvergenceError,
    BaseposeError,
    "An iterative method did not converge."
);
create_exception!(
    basepose,
    ConfigError,
    BaseposeError,
    "A configuration or robot description could not be used."
);
create_exception!(
    basepose,
    SuspectError,
    BaseposeError,
    "A located base failed a health check (raised by Locator(strict=True))."
);

/// Converts a core error into the matching Python exception.
pub fn to_py(err: Error) -> PyErr {
    let msg = err.to_string();
    match err.kind() {
        ErrorKind::InvalidInput | ErrorKind::Io => InvalidInputError::new_err(msg),
        ErrorKind::TooFewPoints => TooFewPointsError::new_err(msg),
        ErrorKind::Degenerate => DegenerateError::new_err(msg),
        ErrorKind::NotFound => NotFoundError::new_err(msg),
        ErrorKind::Convergence => ConvergenceError::new_err(msg),
        ErrorKind::Config => ConfigError::new_err(msg),
        _ => BaseposeError::new_err(msg),
    }
}

/// `Result` → `PyResult` with the error converted.
pub trait IntoPy<T> {
    /// Converts the error, if any.
    fn py_err(self) -> PyResult<T>;
}

impl<T> IntoPy<T> for Result<T, Error> {
    fn py_err(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}

/// An `InvalidInputError` naming an argument.
pub fn invalid(argument: &str, reason: impl std::fmt::Display) -> PyErr {
    InvalidInputError::new_err(format!("{argument}: {reason}"))
}

/// Registers the exception classes on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("BaseposeError", py.get_type::<BaseposeError>())?;
    m.add("InvalidInputError", py.get_type::<InvalidInputError>())?;
    m.add("TooFewPointsError", py.get_type::<TooFewPointsError>())?;
    m.add("DegenerateError", py.get_type::<DegenerateError>())?;
    m.add("NotFoundError", py.get_type::<NotFoundError>())?;
    m.add("ConvergenceError", py.get_type::<ConvergenceError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("SuspectError", py.get_type::<SuspectError>())?;
    Ok(())
}
