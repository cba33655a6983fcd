//! `LsoOptimizer` and `GfaOptimizer`: the swarm optimisers, standalone and as the swarm step
//! of a particle filter.

use lsoslam_core::fastslam::SwarmStep;
use lsoslam_core::swarm::gfa::{GfaConfig, GfaOptimizer};
use lsoslam_core::swarm::lso::{LsoConfig, LsoMode, LsoOptimizer, Minimum};
use lsoslam_core::swarm::{objectives, IterationState, Observer};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::array1;
use crate::errors::{value_error, IntoPyResult};

/// The lion swarm optimiser.
#[pyclass(name = "LsoOptimizer", module = "lsoslam._core", frozen)]
pub struct PyLsoOptimizer {
    pub inner: LsoOptimizer,
}

/// The GFA step.
#[pyclass(name = "GfaOptimizer", module = "lsoslam._core", frozen)]
pub struct PyGfaOptimizer {
    pub inner: GfaOptimizer,
}

/// The swarm step a Python optimiser object stands for.
pub fn swarm_step(obj: &Bound<'_, PyAny>) -> PyResult<SwarmStep> {
    if let Ok(lso) = obj.cast::<PyLsoOptimizer>() {
        return Ok(SwarmStep::Lso(lso.get().inner.clone()));
    }
    if let Ok(gfa) = obj.cast::<PyGfaOptimizer>() {
        return Ok(SwarmStep::Gfa(gfa.get().inner.clone()));
    }
    Err(value_error(
        "optimizer: expected an lsoslam.LsoOptimizer, an lsoslam.GfaOptimizer or None",
    ))
}

/// Calls a Python observer with each iteration's state; remembers the first exception.
struct PyObserver<'py> {
    callback: Option<Bound<'py, PyAny>>,
    error: Option<PyErr>,
}

impl Observer for PyObserver<'_> {
    fn observe(&mut self, s: &IterationState) {
        if self.error.is_some() {
            return;
        }
        if let Some(cb) = &self.callback {
            let py = cb.py();
            let state = PyDict::new(py);
            let filled = state
                .set_item("iteration", s.iteration)
                .and_then(|_| state.set_item("best_fitness", s.best_fitness))
                .and_then(|_| state.set_item("mean_fitness", s.mean_fitness))
                .and_then(|_| state.set_item("diversity", s.diversity))
                .and_then(|_| state.set_item("evaluations", s.evaluations));
            if let Err(e) = filled.and_then(|_| cb.call1((state,)).map(|_| ())) {
                self.error = Some(e);
            }
        }
    }
}

fn minimum_dict<'py>(py: Python<'py>, m: Minimum) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("x", array1(py, m.x))?;
    d.set_item("fun", m.fun)?;
    d.set_item("evaluations", m.evaluations)?;
    d.set_item(
        "best",
        array1(py, m.history.iter().map(|s| -s.best_fitness).collect()),
    )?;
    d.set_item(
        "mean",
        array1(py, m.history.iter().map(|s| -s.mean_fitness).collect()),
    )?;
    d.set_item(
        "diversity",
        array1(py, m.history.iter().map(|s| s.diversity).collect()),
    )?;
    Ok(d)
}

#[pymethods]
impl PyLsoOptimizer {
    #[new]
    #[allow(clippy::too_many_arguments)]
    fn new(
        n_lions: usize,
        iterations: usize,
        mode: &str,
        variant: &str,
        adult_fraction: f64,
        step_fraction: f64,
        crossover: f64,
        king_step_fraction: f64,
        king_step_max: f64,
        seed: u64,
    ) -> PyResult<Self> {
        let config = LsoConfig {
            n_lions,
            iterations,
            mode: mode.parse::<LsoMode>().py_err()?,
            variant: variant.parse().py_err()?,
            adult_fraction,
            step_fraction,
            crossover,
            king_step_fraction,
            king_step_max,
            seed,
        };
        Ok(Self {
            inner: LsoOptimizer::new(config).py_err()?,
        })
    }

    /// Minimises a built-in objective by name, entirely in Rust (without the GIL).
    fn minimize_builtin<'py>(
        &self,
        py: Python<'py>,
        name: &str,
        lower: PyReadonlyArray1<'py, f64>,
        upper: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let f = objectives::by_name(name).py_err()?;
        let (lower, upper) = (lower.as_array().to_vec(), upper.as_array().to_vec());
        let dims = lower.len();
        let inner = &self.inner;
        let m = py
            .detach(|| {
                let mut eval = |c: &[f64], out: &mut [f64]| {
                    for (k, v) in out.iter_mut().enumerate() {
                        *v = f(&c[k * dims..(k + 1) * dims]);
                    }
                };
                inner.minimize(&mut eval, &lower, &upper, None)
            })
            .py_err()?;
        minimum_dict(py, m)
    }

    /// Minimises a Python callable over `(n, D)` arrays returning `(n,)` values.
    #[pyo3(signature = (f, lower, upper, observer=None))]
    fn minimize_callable<'py>(
        &self,
        py: Python<'py>,
        f: Bound<'py, PyAny>,
        lower: PyReadonlyArray1<'py, f64>,
        upper: PyReadonlyArray1<'py, f64>,
        observer: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (lower, upper) = (lower.as_array().to_vec(), upper.as_array().to_vec());
        let dims = lower.len();
        let mut failure: Option<PyErr> = None;
        let mut eval = |c: &[f64], out: &mut [f64]| {
            if failure.is_some() {
                out.fill(f64::NAN);
                return;
            }
            let result = (|| -> PyResult<()> {
                let arr = Array2::from_shape_vec((out.len(), dims), c.to_vec())
                    .map_err(|e| value_error(format!("internal shape error: {e}")))?
                    .into_pyarray(py);
                let values = f.call1((arr,))?;
                let values = numpy::PyArrayLike1::<f64, numpy::AllowTypeChange>::extract(
                    values.as_borrowed(),
                )
                .map_err(|_| value_error("f: expected it to return a real array of shape (n,)"))?;
                if values.len() != out.len() {
                    return Err(value_error(format!(
                        "f: expected shape ({},), got {:?}",
                        out.len(),
                        values.shape()
                    )));
                }
                for (o, v) in out.iter_mut().zip(values.as_array().iter()) {
                    *o = *v;
                }
                Ok(())
            })();
            if let Err(e) = result {
                failure = Some(e);
                out.fill(f64::NAN);
            }
        };
        let mut obs = PyObserver {
            callback: observer,
            error: None,
        };
        let m = self
            .inner
            .minimize(&mut eval, &lower, &upper, Some(&mut obs))
            .py_err()?;
        if let Some(e) = failure.or(obs.error) {
            return Err(e);
        }
        minimum_dict(py, m)
    }
}

#[pymethods]
impl PyGfaOptimizer {
    #[new]
    fn new(
        iterations: usize,
        attraction: f64,
        rotation: f64,
        min_radius: f64,
        seed: u64,
    ) -> PyResult<Self> {
        let config = GfaConfig {
            iterations,
            attraction,
            rotation,
            min_radius,
            seed,
        };
        Ok(Self {
            inner: GfaOptimizer::new(config).py_err()?,
        })
    }
}
