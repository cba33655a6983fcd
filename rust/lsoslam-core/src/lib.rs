//! # lsoslam-core
//!
//! Landmark SLAM with particle filters, in pure Rust: the simulator of the paper's Section 5
//! (Bailey's bicycle vehicle driving the `example_webmap` waypoints), FastSLAM 1.0 and
//! FastSLAM 2.0 (Montemerlo et al. 2002, 2003), with known data association.
//!
//! The crate has no Python dependency; `lsoslam-py` wraps it as `lsoslam._core`.
//!
//! Layout, by what each part is in the algorithm:
//! - [`fastslam`]: the particle filters (FastSLAM 1.0 and 2.0, and the swarm step of LSO- and
//!   GFA-FastSLAM 2.0): configuration, particles and their landmark maps, the prediction, the
//!   per-particle update and the per-landmark EKF, saving and restoring a state;
//! - [`swarm`]: the population optimisers (LSO, GFA) the swarm step uses, also usable alone;
//! - [`ekf_slam`]: joint-state EKF-SLAM, the classic baseline;
//! - [`bounds`]: the posterior Cramér-Rao bound of the pose;
//! - [`models`]: the vehicle (motion) models and the range-bearing sensor;
//! - [`simulator`], [`scenario`], [`log`]: the paper's simulated runs and their data;
//! - [`math`]: angle wrapping, deterministic trigonometry, robust Gaussian densities;
//! - [`cancel`]: stopping a long call (a run, a minimisation) from outside;
//! - [`resampling`], [`rng`], [`nees`]: resampling schemes, keyed random streams, consistency;
//! - `parallel` (private): the chunked fork-join passes that keep results bit-identical on
//!   any number of threads, and the tuning constants of the filters.
//!
//! Conventions used everywhere:
//! - a pose is `[x, y, heading]` in metres and radians, heading wrapped by [`wrap_angle`];
//! - a bicycle control is `[speed, steer]` in m/s and radians (steer relative to the body);
//! - an observation is `[range, bearing]` in metres and radians;
//! - noise is given as standard deviations of independent components ([`Noise2`]).
//!
//! The crate's `unsafe` blocks are the cache prefetch hint of the landmark maps, the length
//! set on the resampled particle set once every thread has written its copies into place
//! (`parallel::clone_drawn`), and the calls of the AVX2 builds of its lane kernels (FastSLAM
//! 1.0's prediction, the shared prediction's rotation into each particle's frame, the
//! proposal steps, the landmark updates, the swarm fitness), each right after the CPU was
//! found to have AVX2; under the lint below any other would need an explicit allow.

#![deny(unsafe_code)]

pub mod bounds;
pub mod cancel;
pub mod ekf_slam;
pub mod error;
pub mod fastslam;
pub mod log;
pub mod math;
pub mod models;
pub mod names;
pub mod nees;
mod parallel;
pub mod resampling;
pub mod rng;
pub mod scenario;
pub mod simulator;
pub mod swarm;
mod validate;

pub use cancel::Cancel;
pub use error::{Error, Result};
pub use fastslam::{FilterConfig, ParticleFilter, Proposal, RunOutput};
pub use log::{Log, Observation};
pub use math::angle::wrap_angle;
pub use models::{
    Ackermann, Bicycle, MotionModel, Noise2, ObservationModel, RangeBearing, Unicycle,
    VehicleModel, DEFAULT_NOISE_DT,
};
pub use resampling::ResamplingScheme;
pub use scenario::Scenario;
pub use simulator::{ObservationTiming, SimConfig, Simulator};

/// A robot pose `[x, y, heading]`.
pub type Pose = nalgebra::Vector3<f64>;
/// A control `[speed, steer]` (bicycle) or `[speed, turn rate]` (unicycle).
pub type Control = nalgebra::Vector2<f64>;
/// A range-bearing measurement `[range, bearing]`.
pub type Measurement = nalgebra::Vector2<f64>;
/// A point landmark `[x, y]`.
pub type Point = nalgebra::Vector2<f64>;
