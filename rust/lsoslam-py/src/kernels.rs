//! The single steps of the filters and models, exposed for checking and for users who
//! assemble their own filters. Each mirrors one core function.

use lsoslam_core::fastslam::{landmark_ekf, Landmark};
use lsoslam_core::names::Named;
use lsoslam_core::{
    wrap_angle, Control, Measurement, MotionModel, ObservationModel, Point, Pose, RangeBearing,
    ResamplingScheme, VehicleModel,
};
use nalgebra::{Matrix2, SMatrix};
use numpy::ndarray::{Array2, Array3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayDyn, PyReadonlyArray1, PyReadonlyArray2,
    PyReadonlyArray3, PyReadonlyArrayDyn, ToPyArray,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array1, controls, matrix, points, rows, vector};
use crate::errors::{value_error, IntoPyResult};
use crate::models::vehicle_model;

type Arr1<'py> = Bound<'py, PyArray1<f64>>;
type Arr2<'py> = Bound<'py, PyArray2<f64>>;
type Arr3<'py> = Bound<'py, PyArray3<f64>>;

fn pose(a: &PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<Pose> {
    let [x, y, h] = vector::<3>(a, name)?;
    Ok(Pose::new(x, y, h))
}

fn vec2(a: &PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<nalgebra::Vector2<f64>> {
    let [a0, a1] = vector::<2>(a, name)?;
    Ok(nalgebra::Vector2::new(a0, a1))
}

/// A `(N, N)` array as a fixed-size matrix.
fn square<const N: usize>(
    a: &PyReadonlyArray2<'_, f64>,
    name: &str,
) -> PyResult<nalgebra::SMatrix<f64, N, N>> {
    let r = rows::<N>(a, name)?;
    if r.len() != N {
        return Err(value_error(format!(
            "{name}: expected shape ({N}, {N}), got ({}, {N})",
            r.len()
        )));
    }
    Ok(nalgebra::SMatrix::from_fn(|i, j| r[i][j]))
}

fn noise_cov(a: &PyReadonlyArray1<'_, f64>, name: &'static str) -> PyResult<Matrix2<f64>> {
    let [s0, s1] = vector::<2>(a, name)?;
    Ok(lsoslam_core::Noise2::new(name, s0, s1)
        .py_err()?
        .covariance())
}

/// Wraps angles (any shape) into [-pi, pi).
#[pyfunction]
pub fn wrap_angles<'py>(
    py: Python<'py>,
    angles: PyReadonlyArrayDyn<'py, f64>,
) -> Bound<'py, PyArrayDyn<f64>> {
    angles.as_array().mapv(wrap_angle).to_pyarray(py)
}

/// Range-bearing prediction and Jacobians `(z (2,), d z / d pose (2, 3), d z / d landmark (2, 2))`.
#[pyfunction]
pub fn range_bearing_jacobians<'py>(
    py: Python<'py>,
    pose_: PyReadonlyArray1<'py, f64>,
    landmark: PyReadonlyArray1<'py, f64>,
) -> PyResult<(Arr1<'py>, Arr2<'py>, Arr2<'py>)> {
    let jac = RangeBearing.jacobians(&pose(&pose_, "pose")?, &vec2(&landmark, "landmark")?);
    Ok((
        array1(py, jac.predicted.as_slice().to_vec()),
        matrix(py, &jac.pose)?,
        matrix(py, &jac.landmark)?,
    ))
}

/// The landmark EKF update: returns `(mean (2,), cov (2, 2), residual (2,), innovation_cov (2, 2))`.
#[pyfunction]
pub fn landmark_update<'py>(
    py: Python<'py>,
    mean: PyReadonlyArray1<'py, f64>,
    cov: PyReadonlyArray2<'py, f64>,
    pose_: PyReadonlyArray1<'py, f64>,
    z: PyReadonlyArray1<'py, f64>,
    observation_noise: PyReadonlyArray1<'py, f64>,
) -> PyResult<(Arr1<'py>, Arr2<'py>, Arr1<'py>, Arr2<'py>)> {
    let mut lm = Landmark::new(vec2(&mean, "mean")?, square::<2>(&cov, "cov")?);
    let r = noise_cov(&observation_noise, "observation_noise")?;
    let innovation = landmark_ekf::update_landmark(
        &RangeBearing,
        &mut lm,
        &pose(&pose_, "pose")?,
        &vec2(&z, "z")?,
        &r,
    )
    .ok_or_else(|| value_error("the innovation covariance is not invertible"))?;
    Ok((
        array1(py, lm.mean.as_slice().to_vec()),
        matrix(py, &lm.cov)?,
        array1(py, innovation.residual.as_slice().to_vec()),
        matrix(py, &innovation.cov)?,
    ))
}

/// One FastSLAM 2.0 proposal step: returns `(pose (3,), pose_cov (3, 3))`.
#[pyfunction]
pub fn pose_proposal_update<'py>(
    py: Python<'py>,
    pose_: PyReadonlyArray1<'py, f64>,
    pose_cov: PyReadonlyArray2<'py, f64>,
    landmark_mean: PyReadonlyArray1<'py, f64>,
    landmark_cov: PyReadonlyArray2<'py, f64>,
    z: PyReadonlyArray1<'py, f64>,
    observation_noise: PyReadonlyArray1<'py, f64>,
) -> PyResult<(Arr1<'py>, Arr2<'py>)> {
    let mut x = pose(&pose_, "pose")?;
    let mut p = square::<3>(&pose_cov, "pose_cov")?;
    let lm = Landmark::new(
        vec2(&landmark_mean, "landmark_mean")?,
        square::<2>(&landmark_cov, "landmark_cov")?,
    );
    let r = noise_cov(&observation_noise, "observation_noise")?;
    landmark_ekf::update_pose_proposal(&RangeBearing, &mut x, &mut p, &lm, &vec2(&z, "z")?, &r)
        .ok_or_else(|| value_error("the innovation covariance is not invertible"))?;
    Ok((array1(py, x.as_slice().to_vec()), matrix(py, &p)?))
}

/// A new landmark from a measurement: returns `(mean (2,), cov (2, 2))`.
#[pyfunction]
pub fn new_landmark<'py>(
    py: Python<'py>,
    pose_: PyReadonlyArray1<'py, f64>,
    z: PyReadonlyArray1<'py, f64>,
    observation_noise: PyReadonlyArray1<'py, f64>,
) -> PyResult<(Arr1<'py>, Arr2<'py>)> {
    let r = noise_cov(&observation_noise, "observation_noise")?;
    let z: Measurement = vec2(&z, "z")?;
    let lm = landmark_ekf::init_landmark(&RangeBearing, &pose(&pose_, "pose")?, &z, &r);
    Ok((
        array1(py, lm.mean.as_slice().to_vec()),
        matrix(py, &lm.cov)?,
    ))
}

/// Resampled indices for normalised `weights`, consuming `uniforms` in order.
#[pyfunction]
pub fn resample<'py>(
    py: Python<'py>,
    weights: PyReadonlyArray1<'py, f64>,
    scheme: &str,
    uniforms: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let scheme: ResamplingScheme = scheme.parse().py_err()?;
    let w: Vec<f64> = weights.as_array().to_vec();
    if w.iter().any(|x| !x.is_finite() || *x < 0.0) {
        return Err(value_error("weights: expected finite values >= 0"));
    }
    let u: Vec<f64> = uniforms.as_array().to_vec();
    let mut k = 0;
    let mut short = false;
    let idx = scheme.resample(&w, || {
        let v = u.get(k).copied().unwrap_or_else(|| {
            short = true;
            0.0
        });
        k += 1;
        v
    });
    if short {
        return Err(value_error(format!(
            "uniforms: the {} scheme needs {k} uniforms, got {}",
            scheme.name(),
            u.len()
        )));
    }
    Ok(PyArray1::from_vec(
        py,
        idx.into_iter().map(|i| i as i64).collect(),
    ))
}

/// The range-bearing measurement of `landmark` from `pose`.
#[pyfunction]
pub fn range_bearing<'py>(
    py: Python<'py>,
    pose_: PyReadonlyArray1<'py, f64>,
    landmark: PyReadonlyArray1<'py, f64>,
) -> PyResult<Arr1<'py>> {
    let l: Point = vec2(&landmark, "landmark")?;
    Ok(array1(
        py,
        RangeBearing
            .predict(&pose(&pose_, "pose")?, &l)
            .as_slice()
            .to_vec(),
    ))
}

/// The pose NEES of each step (`lsoslam_core::nees::pose_nees`): errors `(T, 3)` and
/// covariances `(T, 3, 3)` in, `(T,)` out, NaN where the covariance is not finite or is
/// numerically singular.
#[pyfunction]
pub fn pose_nees<'py>(
    py: Python<'py>,
    errors: PyReadonlyArray2<'py, f64>,
    covariances: PyReadonlyArray3<'py, f64>,
) -> PyResult<Arr1<'py>> {
    let e = rows::<3>(&errors, "errors")?;
    let shape = covariances.as_array().shape().to_vec();
    if shape[1..] != [3, 3] || shape[0] != e.len() {
        return Err(value_error(format!(
            "covariances: expected shape ({}, 3, 3), got {shape:?}",
            e.len()
        )));
    }
    let errors: Vec<nalgebra::Vector3<f64>> = e.iter().map(|r| (*r).into()).collect();
    let covs: Vec<nalgebra::Matrix3<f64>> = covariances
        .as_array()
        .outer_iter()
        .map(|m| nalgebra::Matrix3::from_fn(|i, j| m[[i, j]]))
        .collect();
    let out = py.detach(|| lsoslam_core::nees::pose_nees_all(&errors, &covs));
    Ok(array1(py, out))
}

// -- batched models: one row a step (or a pose-landmark pair), evaluated without the GIL ----

/// `(N, 3)` poses as core poses.
fn pose_rows(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<Pose>> {
    Ok(rows::<3>(a, name)?
        .into_iter()
        .map(|[x, y, h]| Pose::new(x, y, h))
        .collect())
}

/// An error unless every batch has `n` rows.
fn same_length(n: usize, others: &[(&str, usize)]) -> PyResult<()> {
    match others.iter().find(|(_, m)| *m != n) {
        Some((name, m)) => Err(value_error(format!(
            "{name}: expected {n} rows, one per pose, got {m}"
        ))),
        None => Ok(()),
    }
}

/// `T` motion steps `(poses (T, 3), controls (T, 2), dts (T,))`, each control checked
/// against the model's domain as `motion_predict` does.
fn motion_steps(
    model: &VehicleModel,
    poses: &PyReadonlyArray2<'_, f64>,
    controls_: &PyReadonlyArray2<'_, f64>,
    dts: &PyReadonlyArray1<'_, f64>,
) -> PyResult<(Vec<Pose>, Vec<Control>, Vec<f64>)> {
    let p = pose_rows(poses, "poses")?;
    let u = controls(controls_, "controls")?;
    let dt = dts.as_array().to_vec();
    same_length(p.len(), &[("controls", u.len()), ("dts", dt.len())])?;
    for (k, c) in u.iter().enumerate() {
        model
            .validate_control(c)
            .map_err(|e| value_error(format!("controls: row {k}: {e}")))?;
    }
    Ok((p, u, dt))
}

/// Row vectors stacked into an `(N, D)` array.
fn stack_rows<'py, const D: usize>(py: Python<'py>, v: &[SMatrix<f64, D, 1>]) -> Arr2<'py> {
    Array2::from_shape_fn((v.len(), D), |(k, i)| v[k][i]).into_pyarray(py)
}

/// Matrices stacked into an `(N, R, C)` array.
fn stack_blocks<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &[SMatrix<f64, R, C>],
) -> Arr3<'py> {
    Array3::from_shape_fn((m.len(), R, C), |(k, i, j)| m[k][(i, j)]).into_pyarray(py)
}

/// The next pose of each of `T` steps under a named vehicle model: `(T, 3)`, headings wrapped.
#[pyfunction]
#[pyo3(signature = (model, wheelbase, params, poses, controls, dts))]
pub fn motion_predict_batch<'py>(
    py: Python<'py>,
    model: &str,
    wheelbase: f64,
    params: Option<&Bound<'py, PyDict>>,
    poses: PyReadonlyArray2<'py, f64>,
    controls: PyReadonlyArray2<'py, f64>,
    dts: PyReadonlyArray1<'py, f64>,
) -> PyResult<Arr2<'py>> {
    let m = vehicle_model(model, wheelbase, params)?;
    let (p, u, dt) = motion_steps(&m, &poses, &controls, &dts)?;
    let next: Vec<Pose> = py.detach(|| {
        p.iter()
            .zip(&u)
            .zip(&dt)
            .map(|((p, u), dt)| m.predict(p, u, *dt))
            .collect()
    });
    Ok(stack_rows(py, &next))
}

/// The Jacobians of each of `T` steps under a named vehicle model:
/// `(d pose' / d pose (T, 3, 3), d pose' / d control (T, 3, 2))`.
#[pyfunction]
#[pyo3(signature = (model, wheelbase, params, poses, controls, dts))]
pub fn motion_jacobians_batch<'py>(
    py: Python<'py>,
    model: &str,
    wheelbase: f64,
    params: Option<&Bound<'py, PyDict>>,
    poses: PyReadonlyArray2<'py, f64>,
    controls: PyReadonlyArray2<'py, f64>,
    dts: PyReadonlyArray1<'py, f64>,
) -> PyResult<(Arr3<'py>, Arr3<'py>)> {
    let m = vehicle_model(model, wheelbase, params)?;
    let (p, u, dt) = motion_steps(&m, &poses, &controls, &dts)?;
    let (fx, fu): (Vec<_>, Vec<_>) = py.detach(|| {
        p.iter()
            .zip(&u)
            .zip(&dt)
            .map(|((p, u), dt)| {
                let jac = m.jacobians(p, u, *dt);
                (jac.pose, jac.control)
            })
            .unzip()
    });
    Ok((stack_blocks(py, &fx), stack_blocks(py, &fu)))
}

/// `N` pose-landmark pairs `(poses (N, 3), landmarks (N, 2))`.
fn sightings(
    poses: &PyReadonlyArray2<'_, f64>,
    landmarks: &PyReadonlyArray2<'_, f64>,
) -> PyResult<(Vec<Pose>, Vec<Point>)> {
    let p = pose_rows(poses, "poses")?;
    let l = points(landmarks, "landmarks")?;
    same_length(p.len(), &[("landmarks", l.len())])?;
    Ok((p, l))
}

/// The range-bearing measurement of each of `N` landmarks from its pose: `(N, 2)`.
#[pyfunction]
pub fn range_bearing_batch<'py>(
    py: Python<'py>,
    poses: PyReadonlyArray2<'py, f64>,
    landmarks: PyReadonlyArray2<'py, f64>,
) -> PyResult<Arr2<'py>> {
    let (p, l) = sightings(&poses, &landmarks)?;
    let z: Vec<Measurement> = py.detach(|| {
        p.iter()
            .zip(&l)
            .map(|(p, l)| RangeBearing.predict(p, l))
            .collect()
    });
    Ok(stack_rows(py, &z))
}

/// Range-bearing predictions and Jacobians of `N` pairs:
/// `(z (N, 2), d z / d pose (N, 2, 3), d z / d landmark (N, 2, 2))`.
#[pyfunction]
pub fn range_bearing_jacobians_batch<'py>(
    py: Python<'py>,
    poses: PyReadonlyArray2<'py, f64>,
    landmarks: PyReadonlyArray2<'py, f64>,
) -> PyResult<(Arr2<'py>, Arr3<'py>, Arr3<'py>)> {
    let (p, l) = sightings(&poses, &landmarks)?;
    let jac: Vec<_> = py.detach(|| {
        p.iter()
            .zip(&l)
            .map(|(p, l)| RangeBearing.jacobians(p, l))
            .collect()
    });
    let z: Vec<Measurement> = jac.iter().map(|j| j.predicted).collect();
    let hv: Vec<_> = jac.iter().map(|j| j.pose).collect();
    let hf: Vec<_> = jac.iter().map(|j| j.landmark).collect();
    Ok((
        stack_rows(py, &z),
        stack_blocks(py, &hv),
        stack_blocks(py, &hf),
    ))
}
