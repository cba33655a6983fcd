//! The numerical building blocks every estimator shares: angle wrapping, the hot loops'
//! trigonometry (same bits on every machine) and robust Gaussian densities.

pub mod angle;
pub(crate) mod gaussian;
pub(crate) mod lanes;
pub mod log;
pub(crate) mod normal;
pub mod trig;
