//! Vehicle models by name, as the Python `Log.motion_model` and `motion_params` give them.

use lsoslam_core::{Ackermann, Bicycle, Control, MotionModel, Pose, Unicycle, VehicleModel};
use numpy::{PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array1, matrix, vector};
use crate::errors::{value_error, IntoPyResult};

fn param<'py>(
    params: Option<&Bound<'py, PyDict>>,
    key: &str,
) -> PyResult<Option<Bound<'py, PyAny>>> {
    match params {
        Some(d) => d.get_item(key),
        None => Ok(None),
    }
}

/// `"bicycle"` (wheelbase), `"unicycle"`, or `"ackermann"` (wheelbase = axle distance L,
/// params `encoder_offset` H and `sensor_offset` `(a, b)` with `a` ahead of the front axle).
pub fn vehicle_model(
    name: &str,
    wheelbase: f64,
    params: Option<&Bound<'_, PyDict>>,
) -> PyResult<VehicleModel> {
    match name {
        "bicycle" => Ok(VehicleModel::Bicycle(Bicycle::new(wheelbase).py_err()?)),
        "unicycle" => Ok(VehicleModel::Unicycle(Unicycle)),
        "ackermann" => {
            let h: f64 = param(params, "encoder_offset")?
                .map(|v| v.extract())
                .transpose()?
                .unwrap_or(0.0);
            let (a, b): (f64, f64) = param(params, "sensor_offset")?
                .map(|v| v.extract())
                .transpose()?
                .unwrap_or((0.0, 0.0));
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
