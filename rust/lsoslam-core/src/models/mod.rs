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
pub use noise::Noise2;
pub use observation::{ObservationJacobians, ObservationModel, RangeBearing};
pub use unicycle::Unicycle;
pub use vehicle::VehicleModel;
