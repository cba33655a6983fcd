//! The swarm optimisers, standalone and as the swarm step of a particle filter: one Python
//! class, `SwarmOptimizer`, for every core optimiser behind `PopulationOptimizer`, built by
//! name from a dict of parameters. Each optimiser is described once, in [`build`]: the
//! same description reads the parameters and reports the core's defaults.

use std::cell::RefCell;

use lsoslam_core::fastslam::SwarmStep;
use lsoslam_core::swarm::firefly::{FireflyConfig, FireflyOptimizer};
use lsoslam_core::swarm::gfa::{GfaConfig, GfaOptimizer};
use lsoslam_core::swarm::lso::{LsoConfig, LsoOptimizer};
use lsoslam_core::swarm::pso::{PsoConfig, PsoOptimizer};
use lsoslam_core::swarm::{minimize_interruptible, objectives, IterationState, Minimum, Observer};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::array1;
use crate::errors::{value_error, IntoPyResult};
use crate::interrupt::detach_interruptible;
use crate::params::{Params, Recorded};

/// The optimisers by name: the core's, in the order the docs list them.
const OPTIMIZERS: [&str; 4] = ["lso", "gfa", "pso", "firefly"];

/// A swarm optimiser (LSO, GFA, PSO, ...) as Python sees it.
#[pyclass(name = "SwarmOptimizer", module = "lsoslam._core", frozen)]
pub struct PySwarmOptimizer {
    pub step: SwarmStep,
    parameters: Recorded,
}

/// The swarm step a Python optimiser object stands for.
pub fn swarm_step(obj: &Bound<'_, PyAny>) -> PyResult<SwarmStep> {
    match obj.cast::<PySwarmOptimizer>() {
        Ok(o) => Ok(o.get().step.clone()),
        Err(_) => Err(value_error(
            "optimizer: expected an lsoslam.SwarmOptimizer (LsoOptimizer, PsoOptimizer, ...) or None",
        )),
    }
}

/// Every optimiser's parameters, read through `p` with the core's defaults.
fn build(name: &str, p: &mut Params<'_>) -> PyResult<SwarmStep> {
    let step = match name {
        "lso" => {
            let d = LsoConfig::default();
            let config = LsoConfig {
                n_lions: p.int("n_lions", d.n_lions)?,
                iterations: p.int("iterations", d.iterations)?,
                mode: p.choice("mode", d.mode)?,
                variant: p.choice("variant", d.variant)?,
                roles: p.choice("roles", d.roles)?,
                lionesses: p.choice("lionesses", d.lionesses)?,
                king_set: p.choice("king_set", d.king_set)?,
                crossover_rule: p.choice("crossover_rule", d.crossover_rule)?,
                cub_schedule: p.choice("cub_schedule", d.cub_schedule)?,
                adult_fraction: p.number("adult_fraction", d.adult_fraction)?,
                step_fraction: p.number("step_fraction", d.step_fraction)?,
                crossover: p.number("crossover", d.crossover)?,
                king_step_fraction: p.number("king_step_fraction", d.king_step_fraction)?,
                king_step_max: p.number("king_step_max", d.king_step_max)?,
                seed: p.seed(d.seed)?,
            };
            SwarmStep::new(LsoOptimizer::new(config).py_err()?)
        }
        "gfa" => {
            let d = GfaConfig::default();
            let config = GfaConfig {
                iterations: p.int("iterations", d.iterations)?,
                attraction: p.number("attraction", d.attraction)?,
                rotation: p.number("rotation", d.rotation)?,
                min_radius: p.number("min_radius", d.min_radius)?,
                population: p.int("population", d.population)?,
                seed: p.seed(d.seed)?,
            };
            SwarmStep::new(GfaOptimizer::new(config).py_err()?)
        }
        "pso" => {
            let d = PsoConfig::default();
            let config = PsoConfig {
                swarm_size: p.int("swarm_size", d.swarm_size)?,
                iterations: p.int("iterations", d.iterations)?,
                inertia: p.number("inertia", d.inertia)?,
                cognitive: p.number("cognitive", d.cognitive)?,
                social: p.number("social", d.social)?,
                velocity_fraction: p.number("velocity_fraction", d.velocity_fraction)?,
                seed: p.seed(d.seed)?,
            };
            SwarmStep::new(PsoOptimizer::new(config).py_err()?)
        }
        "firefly" => {
            let d = FireflyConfig::default();
            let config = FireflyConfig {
                swarm_size: p.int("swarm_size", d.swarm_size)?,
                iterations: p.int("iterations", d.iterations)?,
                attractiveness: p.number("attractiveness", d.attractiveness)?,
                absorption: p.number("absorption", d.absorption)?,
                randomness: p.number("randomness", d.randomness)?,
                randomness_decay: p.number("randomness_decay", d.randomness_decay)?,
                seed: p.seed(d.seed)?,
            };
            SwarmStep::new(FireflyOptimizer::new(config).py_err()?)
        }
        other => {
            return Err(value_error(format!(
                "optimizer: expected one of {OPTIMIZERS:?}, got {other:?}"
            )))
        }
    };
    p.finish(&format!("the {name} optimizer"))?;
    Ok(step)
}

/// The core's default parameters of optimiser `name`, in the order they are read.
#[pyfunction]
pub fn optimizer_defaults<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
    let mut params = Params::defaults(py);
    build(name, &mut params)?;
    Ok(params.values())
}

/// The names of the core's optimisers.
#[pyfunction]
pub fn optimizer_names() -> Vec<&'static str> {
    OPTIMIZERS.to_vec()
}

/// Calls a Python observer with each iteration's state; remembers the first exception
/// (its own, the objective's in `failure`, or a signal handler's) and then asks the
/// optimiser to stop.
struct PyObserver<'py, 'a> {
    py: Python<'py>,
    callback: Option<Bound<'py, PyAny>>,
    error: Option<PyErr>,
    failure: &'a RefCell<Option<PyErr>>,
}

impl Observer for PyObserver<'_, '_> {
    fn should_stop(&mut self) -> bool {
        if self.error.is_none() {
            // Cheap when no signal is pending (one flag read in CPython).
            self.error = self.py.check_signals().err();
        }
        self.error.is_some() || self.failure.borrow().is_some()
    }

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
impl PySwarmOptimizer {
    /// Optimiser `name` with `params` (missing ones take the core's defaults).
    #[new]
    fn new(name: &str, params: Bound<'_, PyDict>) -> PyResult<Self> {
        let mut p = Params::reading(params);
        let step = build(name, &mut p)?;
        Ok(Self {
            step,
            parameters: Recorded::of(&p),
        })
    }

    /// Every parameter as the core read it (defaults filled in).
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.parameters.copy(py)
    }

    /// The optimiser's short name.
    #[getter]
    fn name(&self) -> &'static str {
        self.step.optimizer().name()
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
        let inner = self.step.optimizer();
        let m = detach_interruptible(py, |cancel| {
            let mut eval = |c: &[f64], out: &mut [f64]| {
                for (k, v) in out.iter_mut().enumerate() {
                    *v = f(&c[k * dims..(k + 1) * dims]);
                }
            };
            minimize_interruptible(inner, &mut eval, &lower, &upper, None, cancel)
        })?;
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
        let failure: RefCell<Option<PyErr>> = RefCell::new(None);
        let mut eval = |c: &[f64], out: &mut [f64]| {
            if failure.borrow().is_some() {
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
                *failure.borrow_mut() = Some(e);
                out.fill(f64::NAN);
            }
        };
        let mut obs = PyObserver {
            py,
            callback: observer,
            error: None,
            failure: &failure,
        };
        let m = self
            .step
            .optimizer()
            .minimize(&mut eval, &lower, &upper, Some(&mut obs));
        // The first exception wins over the `Interrupted` it caused.
        if let Some(e) = failure.take().or(obs.error) {
            return Err(e);
        }
        minimum_dict(py, m.py_err()?)
    }
}
