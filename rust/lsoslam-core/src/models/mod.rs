//! Motion and observation models, shared by the simulator and every filter: there is one
//! vehicle model and one sensor model in the codebase.

mod motion;
mod noise;
mod observation;

pub use motion::{Bicycle, MotionJacobians, MotionModel};
pub use noise::Noise2;
pub use observation::{ObservationJacobians, ObservationModel, RangeBearing};
