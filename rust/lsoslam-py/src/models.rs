//! Vehicle models by name, as the Python `Log.motion_model` and `motion_params` give them.

use lsoslam_core::{Ackermann, Bicycle, Control, MotionModel, Pose, Unicycle, VehicleModel};
use numpy::{PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyList, PyTuple};

use crate::convert::{array1, matrix, vector};
use crate::errors::{value_error, IntoPyResult};

/// The `motion_params` keys each model reads; any other key is refused, so a misspelt one
/// is not silently ignored.
fn known_params(name: &str) -> &'static [&'static str] {
    match name {
        "ackermann" => &["encoder_offset", "sensor_offset"],
        _ => &[],
    }
}

/// `motion_params[key]` as a `T`, None when absent; a value of another type (a bool
/// included) is a `ValueError` naming the key and `expected`.
fn param<'py, T>(
    params: Option<&Bound<'py, PyDict>>,
    key: &str,
    expected: &str,
) -> PyResult<Option<T>>
where
    T: for<'a> FromPyObject<'a, 'py>,
{
    let Some(v) = params.map(|d| d.get_item(key)).transpose()?.flatten() else {
        return Ok(None);
    };
    let refuse = |v: &Bound<'py, PyAny>| {
        let shown = crate::errors::shown_repr(v);
        value_error(format!(
            "motion_params[{key:?}]: expected {expected}, got {shown}"
        ))
    };
    // Bool is an int subclass: `True` would otherwise read as 1.0.
    let items: Vec<Bound<'py, PyAny>> = match (v.cast::<PyTuple>(), v.cast::<PyList>()) {
        (Ok(t), _) => t.iter().collect(),
        (_, Ok(l)) => l.iter().collect(),
        _ => Vec::new(),
    };
    let has_bool =
        v.is_instance_of::<PyBool>() || items.iter().any(|e| e.is_instance_of::<PyBool>());
    if has_bool {
        return Err(refuse(&v));
    }
    v.extract::<T>().map(Some).map_err(|_| refuse(&v))
}

/// Refuses keys of `params` that `model` does not read.
fn check_keys(model: &str, params: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
    let known = known_params(model);
    for key in params.map(|d| d.keys()).into_iter().flatten() {
        let name: Option<String> = key.extract().ok();
        if !name.as_deref().is_some_and(|n| known.contains(&n)) {
            let expected = if known.is_empty() {
                "no parameters".to_owned()
            } else {
                format!("only {known:?}")
            };
            return Err(value_error(format!(
                "motion_params: the {model:?} model takes {expected}, got key {}",
                key.repr()?
            )));
        }
    }
    Ok(())
}

/// `"bicycle"` (wheelbase), `"unicycle"`, or `"ackermann"` (wheelbase = axle distance L,
/// params `encoder_offset` H and `sensor_offset` `(a, b)` with `a` ahead of the front axle).
pub fn vehicle_model(
    name: &str,
    wheelbase: f64,
    params: Option<&Bound<'_, PyDict>>,
) -> PyResult<VehicleModel> {
    if matches!(name, "bicycle" | "unicycle" | "ackermann") {
        check_keys(name, params)?;
    }
    match name {
        "bicycle" => Ok(VehicleModel::Bicycle(Bicycle::new(wheelbase).py_err()?)),
        "unicycle" => Ok(VehicleModel::Unicycle(Unicycle)),
        "ackermann" => {
            let h: f64 = param(params, "encoder_offset", "a number (m)")?.unwrap_or(0.0);
            let [a, b]: [f64; 2] = param(params, "sensor_offset", "a pair of numbers (a, b) (m)")?
                .unwrap_or([0.0, 0.0]);
            // The core measures the sensor from the rear axle.
            Ok(VehicleModel::Ackermann(
                Ackermann::new(wheelbase, h, wheelbase + a, b).py_err()?,
            ))
        }
        other => Err(value_error(format!(
            "motion_model: expected \"bicycle\", \"unicycle\" or \"ackermann\", got {other:?}"
        ))),
    }
}

/// The next pose under a named vehicle model.
#[pyfunction]
#[pyo3(signature = (model, wheelbase, params, pose, control, dt))]
pub fn motion_predict<'py>(
    py: Python<'py>,
    model: &str,
    wheelbase: f64,
    params: Option<&Bound<'py, PyDict>>,
    pose: PyReadonlyArray1<'py, f64>,
    control: PyReadonlyArray1<'py, f64>,
    dt: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let m = vehicle_model(model, wheelbase, params)?;
    let [x, y, h] = vector::<3>(&pose, "pose")?;
    let [u0, u1] = vector::<2>(&control, "control")?;
    let u = Control::new(u0, u1);
    m.validate_control(&u).py_err()?;
    Ok(array1(
        py,
        m.predict(&Pose::new(x, y, h), &u, dt).as_slice().to_vec(),
    ))
}

/// Jacobians `(d pose' / d pose (3, 3), d pose' / d control (3, 2))` under a named model.
#[pyfunction]
#[pyo3(signature = (model, wheelbase, params, pose, control, dt))]
#[allow(clippy::type_complexity)]
pub fn motion_jacobians<'py>(
    py: Python<'py>,
    model: &str,
    wheelbase: f64,
    params: Option<&Bound<'py, PyDict>>,
    pose: PyReadonlyArray1<'py, f64>,
    control: PyReadonlyArray1<'py, f64>,
    dt: f64,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
    let m = vehicle_model(model, wheelbase, params)?;
    let [x, y, h] = vector::<3>(&pose, "pose")?;
    let [u0, u1] = vector::<2>(&control, "control")?;
    let jac = m.jacobians(&Pose::new(x, y, h), &Control::new(u0, u1), dt);
    Ok((matrix(py, &jac.pose)?, matrix(py, &jac.control)?))
}
