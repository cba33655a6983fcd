//! A particle's landmark map: the persistent, shared-structure store of its landmark EKFs
//! ([`LandmarkMap`]) and the grid index that finds the landmarks near a pose
//! (maximum-likelihood association), and the map a run may start from (localisation mode,
//! [`GivenMap`]).

mod given;
pub mod grid;
mod landmark_map;

pub use given::{GivenMap, MAX_GIVEN_LANDMARKS};
pub use landmark_map::LandmarkMap;
