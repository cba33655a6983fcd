//! Minimisation of a function over a box by any [`PopulationOptimizer`]: the standalone use
//! of the swarms (test functions, user objectives), shared so that every optimiser has it.

use rand::RngExt;

use super::{argmax, IterationState, Objective, Observer, Population, PopulationOptimizer, Space};
use crate::cancel::{check, Cancel, Never};
use crate::error::{Error, Result};
use crate::rng::{stream, Domain};

/// The most coordinates a population of [`minimize`] may hold (800 MB of positions): beyond
/// it the allocation alone would exhaust a machine's memory.
pub const MAX_VALUES: usize = 100_000_000;

/// The result of [`minimize`].
#[derive(Debug, Clone, PartialEq)]
pub struct Minimum {
    /// The best position found.
    pub x: Vec<f64>,
    /// The objective there.
    pub fun: f64,
    /// One entry per iteration (fitness is minus the objective).
    pub history: Vec<IterationState>,
    /// Objective evaluations, the initial population's included.
    pub evaluations: usize,
}

/// Minimises `f` over the box `[lower, upper]` with `optimizer`.
///
/// `f` receives `(candidates, values)`: `values.len()` positions of `lower.len()`
/// coordinates each, row after row, and writes one objective value per position (NaN counts
/// as the worst). The initial population is uniform in the box, drawn from the optimiser's
/// seed; the same stream then drives the optimiser, so a seed fixes the result.
pub fn minimize<O: PopulationOptimizer + ?Sized>(
    optimizer: &O,
    f: &mut dyn FnMut(&[f64], &mut [f64]),
    lower: &[f64],
    upper: &[f64],
    observer: Option<&mut dyn Observer>,
) -> Result<Minimum> {
    minimize_interruptible(optimizer, f, lower, upper, observer, &Never)
}

/// [`minimize`], polling `cancel` (and the observer's [`Observer::should_stop`]) after
/// every iteration; a request to stop returns [`Error::Interrupted`]. The optimiser holds
/// no state between calls, so nothing is left behind.
pub fn minimize_interruptible<O: PopulationOptimizer + ?Sized>(
    optimizer: &O,
    f: &mut dyn FnMut(&[f64], &mut [f64]),
    lower: &[f64],
    upper: &[f64],
    observer: Option<&mut dyn Observer>,
    cancel: &dyn Cancel,
) -> Result<Minimum> {
    let dims = lower.len();
    if dims == 0 || upper.len() != dims {
        return Err(Error::input(
            "bounds",
            format!(
                "expected lower and upper of the same length >= 1, got {} and {}",
                dims,
                upper.len()
            ),
        ));
    }
    if lower
        .iter()
        .zip(upper)
        .any(|(l, u)| !(l.is_finite() && u.is_finite() && l < u && (u - l).is_finite()))
    {
        return Err(Error::input(
            "bounds",
            "expected finite lower < upper with a finite width in every dimension",
        ));
    }
    optimizer.check_problem(dims)?;
    let n = optimizer.population_size();
    if n.checked_mul(dims).is_none_or(|values| values > MAX_VALUES) {
        return Err(Error::input(
            "bounds",
            format!("expected population size x dimensions <= {MAX_VALUES}, got {n} x {dims}"),
        ));
    }
    let mut rng = stream(optimizer.seed(), Domain::Optimizer);
    let mut positions: Vec<f64> = (0..n * dims)
        .map(|k| lower[k % dims] + rng.random::<f64>() * (upper[k % dims] - lower[k % dims]))
        .collect();
    let mut objective = Minimising { f };
    let mut fitness = vec![f64::NEG_INFINITY; n];
    let owners: Vec<usize> = (0..n).collect();
    objective.evaluate(&positions, &owners, &mut fitness);
    let space = Space::euclidean(dims);
    let mut history = Vec::with_capacity(optimizer.iterations());
    check(cancel, "minimize")?;
    let mut recorder = Recorder {
        inner: observer,
        history: &mut history,
        cancel,
        stopped: false,
    };
    let population = Population {
        space: &space,
        positions: &mut positions,
        fitness: &mut fitness,
        bounds: Some((lower, upper)),
        weights: None,
    };
    let evaluations =
        n + optimizer.optimize(population, &mut objective, &mut rng, Some(&mut recorder));
    if recorder.stopped {
        return Err(Error::Interrupted { call: "minimize" });
    }
    let best = argmax(&fitness);
    Ok(Minimum {
        x: positions[best * dims..(best + 1) * dims].to_vec(),
        fun: -fitness[best],
        history,
        evaluations,
    })
}

/// Turns an objective to minimise into a fitness to maximise.
struct Minimising<'a> {
    f: &'a mut dyn FnMut(&[f64], &mut [f64]),
}

impl Objective for Minimising<'_> {
    fn evaluate(&mut self, candidates: &[f64], _owners: &[usize], fitness: &mut [f64]) {
        (self.f)(candidates, fitness);
        for v in fitness.iter_mut() {
            *v = if v.is_nan() { f64::NEG_INFINITY } else { -*v };
        }
    }
}

/// Keeps the history, forwards to the caller's observer and asks to stop when the cancel
/// request or the caller's observer does (remembering that it did).
struct Recorder<'a, 'b> {
    inner: Option<&'b mut dyn Observer>,
    history: &'a mut Vec<IterationState>,
    cancel: &'a dyn Cancel,
    stopped: bool,
}

impl Observer for Recorder<'_, '_> {
    fn observe(&mut self, state: &IterationState) {
        self.history.push(*state);
        if let Some(inner) = self.inner.as_deref_mut() {
            inner.observe(state);
        }
    }

    fn should_stop(&mut self) -> bool {
        let inner = self.inner.as_deref_mut().is_some_and(|o| o.should_stop());
        self.stopped = self.stopped || inner || self.cancel.requested();
        self.stopped
    }
}
