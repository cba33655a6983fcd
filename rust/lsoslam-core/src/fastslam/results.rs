//! What the particle filters report: one update's report, the life counters, the map
//! estimate and everything a whole run records.

use nalgebra::{Matrix2, Matrix3};

use crate::swarm::IterationState;
use crate::{Point, Pose};

/// What one observation update did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateReport {
    /// Observations of already mapped landmarks.
    pub n_known: usize,
    /// New landmarks initialised.
    pub n_new: usize,
    /// Effective sample size after weighting, when weights changed (`n_known > 0`).
    pub neff: Option<f64>,
    /// Whether the set was resampled.
    pub resampled: bool,
    /// Whether every weight underflowed and the weights were reset to uniform.
    pub degenerate: bool,
}

/// Counters over a filter's life since its last reset.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FilterStats {
    /// Updates that changed the weights.
    pub weighted_updates: u64,
    /// Resampling events.
    pub resamples: u64,
    /// Updates after which every weight was zero (reset to uniform).
    pub degenerate_resets: u64,
    /// Per-particle EKF steps skipped because a covariance was not invertible.
    pub skipped_ekf_steps: u64,
}

/// The map estimate: one entry per mapped landmark.
#[derive(Debug, Clone, PartialEq)]
pub struct MapEstimate {
    /// Landmark ids, in the order they were first seen.
    pub ids: Vec<u64>,
    /// Means `[x, y]`.
    pub means: Vec<Point>,
    /// Covariances.
    pub covariances: Vec<Matrix2<f64>>,
}

/// Everything [`ParticleFilter::run`](super::ParticleFilter::run) records.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    /// The pose estimate after each control step (weighted mean, circular heading).
    pub estimates: Vec<Pose>,
    /// The estimate's covariance after each step (weighted spread plus the particles' own
    /// predicted covariances).
    pub covariances: Vec<Matrix3<f64>>,
    /// Effective sample size at each update that changed the weights, before resampling.
    pub neff: Vec<f64>,
    /// The control step of each entry of `neff`.
    pub neff_steps: Vec<usize>,
    /// Whether the set was resampled at each entry of `neff`.
    pub resampled: Vec<bool>,
    /// The final map.
    pub map: MapEstimate,
    /// Counters of the run.
    pub stats: FilterStats,
    /// Every swarm iteration of the run, with the control step of its update (empty
    /// without a swarm step).
    pub swarm: Vec<(usize, IterationState)>,
}
