//! Motion and observation models, shared by the simulator and every filter: three vehicle
//! models behind one trait ([`MotionModel`]: the paper's [`Bicycle`], [`Ackermann`] and
//! [`Unicycle`], chosen at run time through [`VehicleModel`]) and one sensor model
//! ([`RangeBearing`]). Each is written once, here.

mod ackermann;
mod motion;
mod noise;
mod observation;
mod unicycle;
mod vehicle;

pub use ackermann::Ackermann;
pub use motion::{Bicycle, BodyMotion, MotionJacobians, MotionModel};
pub use noise::{noise_period, Noise2, DEFAULT_NOISE_DT};
pub use observation::{ObservationJacobians, ObservationModel, RangeBearing};
pub use unicycle::Unicycle;
pub use vehicle::VehicleModel;

use crate::error::{Error, Result};
use crate::validate::MAX_MAGNITUDE;

/// Largest accepted standard deviation of a noise model (m, m/s or rad) and largest length of
/// a vehicle model (m): the filters' input limit on positions, controls and ranges
/// ([`MAX_MAGNITUDE`], 1e6), beyond which squares overflow and a state turns into inf and NaN.
pub(crate) const MAX_SCALE: f64 = MAX_MAGNITUDE;

/// Smallest accepted non-zero standard deviation and smallest wheelbase: `1 / MAX_SCALE`
/// (1e-6), so a variance stays a normal number and a turn `distance sin(steer) / wheelbase`
/// stays finite for every control the filters accept.
pub(crate) const MIN_SCALE: f64 = 1.0 / MAX_MAGNITUDE;

/// A wheelbase (axle distance, m) within `[MIN_SCALE, MAX_SCALE]`.
pub(crate) fn wheelbase(value: f64) -> Result<f64> {
    if (MIN_SCALE..=MAX_SCALE).contains(&value) {
        Ok(value)
    } else {
        Err(Error::param(
            "wheelbase",
            format!("a finite length in [{MIN_SCALE:e}, {MAX_SCALE:e}] m"),
            format!("{value:?}"),
        ))
    }
}

/// A sensor or encoder offset (m) within `+-MAX_SCALE`.
pub(crate) fn offset(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value.abs() <= MAX_SCALE {
        Ok(value)
    } else {
        Err(Error::param(
            name,
            format!("a finite offset within +-{MAX_SCALE:e} m"),
            format!("{value:?}"),
        ))
    }
}
