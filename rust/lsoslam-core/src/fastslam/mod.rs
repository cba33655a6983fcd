//! FastSLAM 1.0 and 2.0 with known or maximum-likelihood data association (the paper's
//! Section 2, steps 1-4), as one particle filter parameterised by its [`Proposal`], and the
//! swarm step of LSO- and GFA-FastSLAM 2.0 (Section 4).
//!
//! Per control step every particle is predicted with the control (`prediction`: FastSLAM 2.0
//! predicts the pose mean and accumulates its covariance once for all particles; FastSLAM 1.0
//! samples a noisy control per particle). At an observation (`update_pass`) the particles are
//! weighted, their landmark EKFs updated (`update`, `landmark_ekf`), new landmarks
//! initialised, and the set resampled when the effective sample size falls below the
//! threshold. Weights are kept as logarithms.
//!
//! Determinism: every random draw of particle `i` comes from a stream keyed by
//! `(seed, draw number, i)`, resampling uses one filter-wide stream, and every sum over the
//! particles runs over fixed chunks (see the `parallel` module), so results are bit-identical
//! whatever the number of threads.

mod association;
mod config;
mod filter;
mod heading;
pub mod landmark_ekf;
mod landmark_lanes;
pub mod map;
mod particle;
mod prediction;
mod proposal_lanes;
mod results;
mod run;
mod state;
mod swarm_likelihood;
mod swarm_step;
mod update;
mod update_group;
mod update_pass;

pub use association::{Associated, FeatureManagement, KnownAssociation, MaximumLikelihood};
pub use config::{DataAssociation, FilterConfig, OnDegenerate, Proposal, Weighting, MAX_PARTICLES};
pub use filter::ParticleFilter;
pub use landmark_ekf::{Innovation, Landmark};
pub use map::LandmarkMap;
pub use particle::Particle;
pub use results::{FilterStats, MapEstimate, RunOutput, UpdateReport};
pub use state::FilterState;
pub use swarm_step::{SwarmFitness, SwarmStep};
