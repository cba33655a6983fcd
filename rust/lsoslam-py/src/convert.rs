//! numpy <-> core conversions. Shapes are checked here and reported as `ValueError`s that
//! name the argument and the expected shape; values are checked by the core.

use lsoslam_core::{Control, Log, Measurement, Observation, Point, Pose};
use nalgebra::{Matrix2, Matrix3};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::value_error;

/// Largest landmark id accepted from a float column (every integer up to it is exact).
const MAX_ID: f64 = 9_007_199_254_740_992.0;

pub fn vector<const N: usize>(a: &PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<[f64; N]> {
    let v = a.as_array();
    if v.len() != N {
        return Err(value_error(format!(
            "{name}: expected shape ({N},), got ({},)",
            v.len()
        )));
    }
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(v.iter()) {
        *o = *x;
    }
    Ok(out)
}

pub fn rows<const N: usize>(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<[f64; N]>> {
    let shape = a.shape();
    if shape[1] != N {
        return Err(value_error(format!(
            "{name}: expected shape (n, {N}), got ({}, {})",
            shape[0], shape[1]
        )));
    }
    Ok(a.as_array()
        .outer_iter()
        .map(|r| std::array::from_fn(|j| r[j]))
        .collect())
}

pub fn points(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<Point>> {
    Ok(rows::<2>(a, name)?
        .into_iter()
        .map(|[x, y]| Point::new(x, y))
        .collect())
}

pub fn controls(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<Control>> {
    Ok(rows::<2>(a, name)?
        .into_iter()
        .map(|[v, g]| Control::new(v, g))
        .collect())
}

/// A landmark id from a float column: finite, integral, in `[0, 2^53]`.
pub fn landmark_id(value: f64, row: usize, name: &str) -> PyResult<u64> {
    if value.is_finite() && value >= 0.0 && value.fract() == 0.0 && value <= MAX_ID {
        Ok(value as u64)
    } else {
        Err(value_error(format!(
            "{name}: row {row}: expected a landmark id that is an integer >= 0, got {value}"
        )))
    }
}

/// `(K, 3)` rows `[range, bearing, id]`.
pub fn observation_set(
    a: &PyReadonlyArray2<'_, f64>,
    name: &str,
) -> PyResult<Vec<(Measurement, u64)>> {
    rows::<3>(a, name)?
        .into_iter()
        .enumerate()
        .map(|(k, [r, b, id])| Ok((Measurement::new(r, b), landmark_id(id, k, name)?)))
        .collect()
}

/// `(K, 4)` rows `[step, range, bearing, id]`.
pub fn observation_log(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<Observation>> {
    rows::<4>(a, name)?
        .into_iter()
        .enumerate()
        .map(|(k, [step, r, b, id])| {
            if !(step.is_finite() && step >= 0.0 && step.fract() == 0.0 && step <= MAX_ID) {
                return Err(value_error(format!(
                    "{name}: row {k}: expected a step index that is an integer >= 0, got {step}"
                )));
            }
            Ok(Observation::at_step_end(
                step as usize,
                Measurement::new(r, b),
                landmark_id(id, k, name)?,
            ))
        })
        .collect()
}

/// `observations` with their lags (time to the end of their step, s) from an optional `(K,)`
/// array; without it every detection is at its step's end. The run checks the values.
pub fn observations_with_lags(
    a: &PyReadonlyArray2<'_, f64>,
    lags: Option<&PyReadonlyArray1<'_, f64>>,
) -> PyResult<Vec<Observation>> {
    let mut observations = observation_log(a, "observations")?;
    if let Some(lags) = lags {
        let lags = lags.as_array();
        if lags.len() != observations.len() {
            return Err(value_error(format!(
                "observation_lags: expected shape ({},), got ({},)",
                observations.len(),
                lags.len()
            )));
        }
        for (o, &lag) in observations.iter_mut().zip(lags.iter()) {
            o.lag = lag;
        }
    }
    Ok(observations)
}

pub fn pose_array<'py>(py: Python<'py>, poses: &[Pose]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    matrix_rows(py, poses.iter().map(|p| [p[0], p[1], p[2]]), poses.len())
}

pub fn point_array<'py>(py: Python<'py>, points: &[Point]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    matrix_rows(py, points.iter().map(|p| [p[0], p[1]]), points.len())
}

pub fn matrix_rows<'py, const N: usize>(
    py: Python<'py>,
    rows: impl Iterator<Item = [f64; N]>,
    n: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = rows.flatten().collect();
    Ok(Array2::from_shape_vec((n, N), flat)
        .map_err(shape_bug)?
        .into_pyarray(py))
}

/// A shape mismatch while building an output array is a bug of this crate, never of the
/// caller's input; it is still an exception, not a panic.
fn shape_bug(e: numpy::ndarray::ShapeError) -> PyErr {
    pyo3::exceptions::PyRuntimeError::new_err(format!(
        "lsoslam internal error building an array: {e}"
    ))
}

pub fn cov3_array<'py>(
    py: Python<'py>,
    covs: &[Matrix3<f64>],
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    stack(
        py,
        covs.iter().map(|m| m.transpose().as_slice().to_vec()),
        covs.len(),
        3,
    )
}

pub fn cov2_array<'py>(
    py: Python<'py>,
    covs: &[Matrix2<f64>],
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    stack(
        py,
        covs.iter().map(|m| m.transpose().as_slice().to_vec()),
        covs.len(),
        2,
    )
}

/// Stacks row-major `d x d` blocks into an `(n, d, d)` array.
fn stack<'py>(
    py: Python<'py>,
    blocks: impl Iterator<Item = Vec<f64>>,
    n: usize,
    d: usize,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let flat: Vec<f64> = blocks.flatten().collect();
    Ok(Array3::from_shape_vec((n, d, d), flat)
        .map_err(shape_bug)?
        .into_pyarray(py))
}

pub fn matrix<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &nalgebra::SMatrix<f64, R, C>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    matrix_rows::<C>(py, (0..R).map(|i| std::array::from_fn(|j| m[(i, j)])), R)
}

pub fn array1<'py>(py: Python<'py>, values: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from_vec(values).into_pyarray(py)
}

/// A log as a dict of numpy arrays and scalars (the Python `Log` is built from it).
pub fn log_dict<'py>(py: Python<'py>, log: &Log) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("times", array1(py, log.times.clone()))?;
    d.set_item("dts", array1(py, log.dts.clone()))?;
    d.set_item("true_poses", pose_array(py, &log.true_poses)?)?;
    d.set_item(
        "controls",
        matrix_rows(
            py,
            log.controls.iter().map(|c| [c[0], c[1]]),
            log.controls.len(),
        )?,
    )?;
    d.set_item(
        "true_controls",
        matrix_rows(
            py,
            log.true_controls.iter().map(|c| [c[0], c[1]]),
            log.true_controls.len(),
        )?,
    )?;
    d.set_item(
        "observations",
        matrix_rows(
            py,
            log.observations.iter().map(|o| {
                [
                    o.step as f64,
                    o.measurement[0],
                    o.measurement[1],
                    o.id as f64,
                ]
            }),
            log.observations.len(),
        )?,
    )?;
    d.set_item("landmarks", point_array(py, &log.landmarks)?)?;
    d.set_item("waypoints", point_array(py, &log.waypoints)?)?;
    d.set_item("start_pose", array1(py, log.start_pose.as_slice().to_vec()))?;
    d.set_item("wheelbase", log.wheelbase)?;
    d.set_item(
        "motion_noise",
        array1(py, log.motion_noise.sigma().as_slice().to_vec()),
    )?;
    d.set_item("noise_dt", log.noise_dt)?;
    d.set_item(
        "observation_noise",
        array1(py, log.observation_noise.sigma().as_slice().to_vec()),
    )?;
    d.set_item("max_range", log.max_range)?;
    Ok(d)
}
