//! Keyword parameters read from a Python dict with the core's defaults.
//!
//! One description of a configurable object (a filter, an optimiser) reads each parameter
//! through [`Params`]: with a dict it returns the value given (or the default when absent)
//! and records it; without one it records and returns the defaults. So the same code builds
//! the core object and answers "what are the defaults", and no default is written twice.

use lsoslam_core::names::{quoted, Named};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict};

use crate::errors::{value_error, IntoPyResult};

/// Reads parameters (see the module docs).
pub struct Params<'py> {
    given: Option<Bound<'py, PyDict>>,
    values: Bound<'py, PyDict>,
    read: Vec<String>,
}

impl<'py> Params<'py> {
    /// Reads from `given`.
    pub fn reading(given: Bound<'py, PyDict>) -> Self {
        let values = PyDict::new(given.py());
        Self {
            given: Some(given),
            values,
            read: Vec::new(),
        }
    }

    /// Reads nothing: every parameter takes its default.
    pub fn defaults(py: Python<'py>) -> Self {
        Self {
            given: None,
            values: PyDict::new(py),
            read: Vec::new(),
        }
    }

    /// The given object for `name`, if any. A Python bool is an int, so for a typed
    /// parameter (`typed`) it is refused rather than read as 0 or 1.
    fn raw(
        &mut self,
        name: &str,
        expected: &str,
        typed: bool,
    ) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.read.push(name.to_owned());
        let Some(given) = &self.given else {
            return Ok(None);
        };
        match given.get_item(name)? {
            Some(v) if typed && v.is_instance_of::<PyBool>() => Err(value_error(format!(
                "{name}: expected {expected}, got {}",
                v.repr()?
            ))),
            other => Ok(other),
        }
    }

    /// Parameter `name` of type `T`, `default` when absent; `expected` says what is allowed.
    pub fn get<T>(&mut self, name: &str, default: T, expected: &str) -> PyResult<T>
    where
        T: for<'a> FromPyObject<'a, 'py> + IntoPyObject<'py> + Clone,
    {
        let value = match self.raw(name, expected, true)? {
            None => default,
            Some(v) => v.extract::<T>().map_err(|_| {
                let shown = crate::errors::shown_repr(&v);
                value_error(format!("{name}: expected {expected}, got {shown}"))
            })?,
        };
        self.values.set_item(name, value.clone())?;
        Ok(value)
    }

    /// A count (`usize`).
    pub fn int(&mut self, name: &str, default: usize) -> PyResult<usize> {
        self.get(name, default, "an integer >= 0")
    }

    /// A seed (`u64`).
    pub fn seed(&mut self, default: u64) -> PyResult<u64> {
        self.get("seed", default, "an integer in [0, 2**64)")
    }

    /// A real number.
    pub fn number(&mut self, name: &str, default: f64) -> PyResult<f64> {
        self.get(name, default, "a real number")
    }

    /// `N` real numbers.
    pub fn numbers<const N: usize>(&mut self, name: &str, default: [f64; N]) -> PyResult<[f64; N]> {
        self.get(name, default, &format!("a sequence of {N} real numbers"))
    }

    /// A name parsed into a core enum; `default` when absent.
    pub fn choice<T: Named>(&mut self, name: &str, default: T) -> PyResult<T> {
        let expected = format!("one of {}", quoted::<T>());
        let text: String = self.get(name, default.name().to_owned(), &expected)?;
        text.parse::<T>().py_err()
    }

    /// Any object (for parameters the caller converts itself); recorded as given.
    pub fn object(&mut self, name: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        let value = self.raw(name, "an object", false)?;
        self.values.set_item(name, value.clone())?;
        Ok(value.filter(|v| !v.is_none()))
    }

    /// Records `value` as what `name` resolved to (for objects converted by the caller).
    pub fn record(&self, name: &str, value: impl IntoPyObject<'py>) -> PyResult<()> {
        self.values.set_item(name, value)
    }

    /// Refuses keys that no parameter read, naming what `owner` takes.
    pub fn finish(&self, owner: &str) -> PyResult<()> {
        if let Some(given) = &self.given {
            for key in given.keys() {
                let key: String = key.extract()?;
                if !self.read.contains(&key) {
                    return Err(value_error(format!(
                        "{key}: not a parameter of {owner} (expected one of {:?})",
                        self.read
                    )));
                }
            }
        }
        Ok(())
    }

    /// Every parameter as read (defaults filled in).
    pub fn values(&self) -> Bound<'py, PyDict> {
        self.values.clone()
    }
}

/// The parameters an object was built with, kept as [`Params::values`] returned them, as a
/// fresh dict the caller may change.
pub struct Recorded(Py<PyDict>);

impl Recorded {
    /// Keeps what `params` read.
    pub fn of(params: &Params<'_>) -> Self {
        Self(params.values().unbind())
    }

    /// A copy for Python.
    pub fn copy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.0.bind(py).copy()
    }
}
