//! Python bindings of `lsoslam-core`, compiled as the private module `lsoslam._core`.
//! This crate only converts arrays and maps errors; every algorithm lives in the core.

mod busy;
mod convert;
mod ekf_slam;
mod errors;
mod filter;
mod interrupt;
mod kernels;
mod models;
mod optimizer;
mod params;
mod simulator;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "WaypointUnreachableError",
        m.py().get_type::<errors::WaypointUnreachableError>(),
    )?;
    m.add(
        "DegenerateWeightsError",
        m.py().get_type::<errors::DegenerateWeightsError>(),
    )?;
    m.add_class::<filter::PyParticleFilter>()?;
    m.add_function(wrap_pyfunction!(filter::filter_defaults, m)?)?;
    m.add_class::<ekf_slam::PyEkfSlam>()?;
    m.add_function(wrap_pyfunction!(ekf_slam::ekf_slam_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(ekf_slam::pcrb, m)?)?;
    m.add_class::<optimizer::PySwarmOptimizer>()?;
    m.add_function(wrap_pyfunction!(optimizer::optimizer_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(optimizer::optimizer_names, m)?)?;
    m.add_function(wrap_pyfunction!(simulator::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulator::sim_config, m)?)?;
    m.add_function(wrap_pyfunction!(simulator::webmap, m)?)?;
    m.add_function(wrap_pyfunction!(kernels::wrap_angles, m)?)?;
    m.add_function(wrap_pyfunction!(kernels::range_bearing, m)?)?;
    m.add_function(wrap_pyfunction!(kernels::range_bearing_jacobians, m)?)?;
    m.add_function(wrap_pyfunction!(kernels::landmark_update, m)?)?;
    m.add_function(wrap_pyfunction!(kernels::pose_proposal_update, m)?)?;
    m.add_function(wrap_pyfunction!(kernels::new_landmark, m)?)?;
    m.add_function(wrap_pyfunction!(kernels::resample, m)?)?;
    m.add_function(wrap_pyfunction!(kernels::pose_nees, m)?)?;
    m.add_function(wrap_pyfunction!(kernels::motion_predict_batch, m)?)?;
    m.add_function(wrap_pyfunction!(kernels::motion_jacobians_batch, m)?)?;
    m.add_function(wrap_pyfunction!(kernels::range_bearing_batch, m)?)?;
    m.add_function(wrap_pyfunction!(kernels::range_bearing_jacobians_batch, m)?)?;
    m.add_function(wrap_pyfunction!(models::motion_predict, m)?)?;
    m.add_function(wrap_pyfunction!(models::motion_jacobians, m)?)?;
    Ok(())
}
