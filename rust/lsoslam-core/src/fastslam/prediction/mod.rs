//! The prediction between two observation updates: FastSLAM 2.0 predicts every particle with
//! one shared O(1) recursion ([`SharedPrediction`]), FastSLAM 1.0 moves each particle with
//! its own noisy controls (`sampled_motion`); both report each step's estimate from weighted
//! [`PoseMoments`].

mod motion_lanes;
mod pose_moments;
mod sampled_motion;
mod shared_prediction;

pub(crate) use pose_moments::{LaneMoments, PoseMoments};
pub(crate) use shared_prediction::{SegmentMoments, SharedPrediction, SharedPrior};
