//! The one place where core errors become Python exceptions.

use lsoslam_core::Error;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::{create_exception, PyErr};

create_exception!(
    _core,
    WaypointUnreachableError,
    PyRuntimeError,
    "The simulated vehicle could not reach a waypoint within the step budget."
);

create_exception!(
    _core,
    DegenerateWeightsError,
    PyRuntimeError,
    "Every particle weight underflowed and the filter was set to raise; the update was undone."
);

/// Maps a core error to its Python exception: bad parameters and inputs are `ValueError`,
/// an undrivable scenario is `WaypointUnreachableError` and degenerate weights (when set to
/// raise) `DegenerateWeightsError`, both `RuntimeError`s.
pub fn to_py(err: Error) -> PyErr {
    match err {
        Error::WaypointUnreachable { .. } => WaypointUnreachableError::new_err(err.to_string()),
        Error::DegenerateWeights { .. } => DegenerateWeightsError::new_err(err.to_string()),
        Error::InvalidParameter { .. } | Error::InvalidInput { .. } => {
            PyValueError::new_err(err.to_string())
        }
        other => PyValueError::new_err(other.to_string()),
    }
}

/// Shorthand for a `ValueError` raised by the binding's own conversions.
pub fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// Adds `.py_err()` to core results.
pub trait IntoPyResult<T> {
    /// Converts the error with [`to_py`].
    fn py_err(self) -> pyo3::PyResult<T>;
}

impl<T> IntoPyResult<T> for Result<T, Error> {
    fn py_err(self) -> pyo3::PyResult<T> {
        self.map_err(to_py)
    }
}

/// A Python value's repr for a one-line message: whitespace runs (a numpy array's line
/// breaks) become one space, and a long repr is cut at 80 characters.
pub fn shown_repr(value: &pyo3::Bound<'_, pyo3::PyAny>) -> String {
    use pyo3::types::PyAnyMethods;
    let repr = value.repr().map(|r| r.to_string()).unwrap_or_default();
    let line = repr.split_whitespace().collect::<Vec<_>>().join(" ");
    if line.chars().count() > 80 {
        format!("{}...", line.chars().take(80).collect::<String>())
    } else {
        line
    }
}
