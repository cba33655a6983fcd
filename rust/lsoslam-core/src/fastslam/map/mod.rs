//! A particle's landmark map: the persistent, shared-structure store of its landmark EKFs
//! ([`LandmarkMap`]) and the grid index that finds the landmarks near a pose
//! (maximum-likelihood association).

pub mod grid;
mod landmark_map;

pub use landmark_map::LandmarkMap;
