//! Standard test functions for the optimisers (to be minimised; minimum 0 at the origin,
//! Rosenbrock's at `(1, ..., 1)`).

use std::f64::consts::{E, PI, TAU};

use crate::error::{Error, Result};

/// `sum x_i^2`.
pub fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

/// `sum 100 (x_{i+1} - x_i^2)^2 + (1 - x_i)^2`.
pub fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2)
        .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
        .sum()
}

/// `10 n + sum x_i^2 - 10 cos(2 pi x_i)`.
pub fn rastrigin(x: &[f64]) -> f64 {
    10.0 * x.len() as f64
        + x.iter()
            .map(|v| v * v - 10.0 * (TAU * v).cos())
            .sum::<f64>()
}

/// Ackley's function with a = 20, b = 0.2, c = 2 pi.
pub fn ackley(x: &[f64]) -> f64 {
    let n = x.len().max(1) as f64;
    let sq = x.iter().map(|v| v * v).sum::<f64>() / n;
    let cs = x.iter().map(|v| (2.0 * PI * v).cos()).sum::<f64>() / n;
    -20.0 * (-0.2 * sq.sqrt()).exp() - cs.exp() + 20.0 + E
}

/// A test function by name: `"sphere"`, `"rosenbrock"`, `"rastrigin"` or `"ackley"`.
pub fn by_name(name: &str) -> Result<fn(&[f64]) -> f64> {
    match name {
        "sphere" => Ok(sphere),
        "rosenbrock" => Ok(rosenbrock),
        "rastrigin" => Ok(rastrigin),
        "ackley" => Ok(ackley),
        other => Err(Error::param(
            "f",
            "\"sphere\", \"rosenbrock\", \"rastrigin\" or \"ackley\"",
            format!("{other:?}"),
        )),
    }
}
