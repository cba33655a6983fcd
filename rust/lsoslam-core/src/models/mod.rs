//! Motion and observation models, shared by the simulator and every filter: there is one
//! vehicle model and one sensor model in the codebase.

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
