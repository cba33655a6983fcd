//! `simulate`, the presets and the webmap.

use lsoslam_core::{ObservationTiming, Pose, Scenario, SimConfig, Simulator};
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array1, log_dict, point_array, points, vector};
use crate::errors::{value_error, IntoPyResult};

/// Applies keyword overrides to a preset; unknown keys are a `ValueError` naming the known
/// ones.
fn configure(preset: &str, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<SimConfig> {
    let mut cfg = SimConfig::preset(preset).py_err()?;
    let Some(overrides) = overrides else {
        return Ok(cfg);
    };
    for (key, value) in overrides.iter() {
        let key: String = key.extract()?;
        cfg = match key.as_str() {
            "speed" => cfg.with_speed(value.extract()?),
            "max_steer" => cfg.with_max_steer(value.extract()?),
            "max_steer_rate" => cfg.with_max_steer_rate(value.extract()?),
            "wheelbase" => cfg.with_wheelbase(value.extract()?),
            "dt" => cfg.with_dt(value.extract()?),
            "max_range" => cfg.with_max_range(value.extract()?),
            "waypoint_tolerance" => cfg.with_waypoint_tolerance(value.extract()?),
            "motion_noise" => {
                let [a, b]: [f64; 2] = value.extract()?;
                cfg.with_motion_noise(a, b)
            }
            "observation_noise" => {
                let [a, b]: [f64; 2] = value.extract()?;
                cfg.with_observation_noise(a, b)
            }
            "noise_dt" => cfg.with_noise_dt(value.extract()?),
            "observe_every" => cfg.with_observe_every(value.extract()?),
            "loops" => cfg.with_loops(value.extract()?),
            "max_steps_per_waypoint" => cfg.with_max_steps_per_waypoint(value.extract()?),
            "detection_probability" => cfg.with_detection_probability(value.extract()?),
            "clutter_rate" => cfg.with_clutter_rate(value.extract()?),
            "observation_timing" => {
                let name: String = value.extract()?;
                name.parse::<ObservationTiming>().map(|t| cfg.with_observation_timing(t))
            }
            other => {
                return Err(value_error(format!(
                    "unknown simulator parameter {other:?}; expected one of speed, max_steer, max_steer_rate, wheelbase, dt, \
                     motion_noise, noise_dt, observation_noise, max_range, observe_every, observation_timing, waypoint_tolerance, \
                     loops, max_steps_per_waypoint, detection_probability, clutter_rate"
                )))
            }
        }
        .py_err()?;
    }
    Ok(cfg)
}

/// The configuration of a preset with overrides, as a dict.
#[pyfunction]
#[pyo3(signature = (preset, overrides=None))]
pub fn sim_config<'py>(
    py: Python<'py>,
    preset: &str,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = configure(preset, overrides)?;
    let d = PyDict::new(py);
    d.set_item("speed", cfg.speed)?;
    d.set_item("max_steer", cfg.max_steer)?;
    d.set_item("max_steer_rate", cfg.max_steer_rate)?;
    d.set_item("wheelbase", cfg.wheelbase)?;
    d.set_item("dt", cfg.dt)?;
    d.set_item(
        "motion_noise",
        array1(py, cfg.motion_noise.sigma().as_slice().to_vec()),
    )?;
    d.set_item("noise_dt", cfg.noise_dt)?;
    d.set_item(
        "observation_noise",
        array1(py, cfg.observation_noise.sigma().as_slice().to_vec()),
    )?;
    d.set_item("max_range", cfg.max_range)?;
    d.set_item("observe_every", cfg.observe_every)?;
    d.set_item(
        "observation_timing",
        match cfg.observation_timing {
            ObservationTiming::Accumulated => "accumulated",
            ObservationTiming::Exact => "exact",
        },
    )?;
    d.set_item("waypoint_tolerance", cfg.waypoint_tolerance)?;
    d.set_item("loops", cfg.loops)?;
    d.set_item("max_steps_per_waypoint", cfg.max_steps_per_waypoint)?;
    d.set_item("detection_probability", cfg.detection_probability)?;
    d.set_item("clutter_rate", cfg.clutter_rate)?;
    Ok(d)
}

/// Simulates a run; returns the log as a dict of arrays. Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (preset, seed, landmarks, waypoints, start_pose, overrides=None))]
pub fn simulate<'py>(
    py: Python<'py>,
    preset: &str,
    seed: u64,
    landmarks: PyReadonlyArray2<'py, f64>,
    waypoints: PyReadonlyArray2<'py, f64>,
    start_pose: PyReadonlyArray1<'py, f64>,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = configure(preset, overrides)?;
    let [x, y, h] = vector::<3>(&start_pose, "start_pose")?;
    let scenario = Scenario::new(
        points(&landmarks, "landmarks")?,
        points(&waypoints, "waypoints")?,
        Pose::new(x, y, h),
    )
    .py_err()?;
    let sim = Simulator::new(cfg, scenario, seed).py_err()?;
    let log = py.detach(|| sim.run()).py_err()?;
    log_dict(py, &log)
}

type Points<'py> = Bound<'py, numpy::PyArray2<f64>>;

/// Bailey's example webmap as `(landmarks (35, 2), waypoints (17, 2))`.
#[pyfunction]
pub fn webmap<'py>(py: Python<'py>) -> PyResult<(Points<'py>, Points<'py>)> {
    let s = Scenario::webmap();
    Ok((
        point_array(py, s.landmarks())?,
        point_array(py, s.waypoints())?,
    ))
}
