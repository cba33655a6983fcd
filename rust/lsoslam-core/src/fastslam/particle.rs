//! A FastSLAM particle: one pose hypothesis and its own map of independent landmark EKFs
//! (the paper's eq. 3).

use std::sync::Arc;

use nalgebra::Matrix3;

use super::map::grid::GridIndex;
use super::map::LandmarkMap;
use crate::Pose;

/// One particle.
///
/// The map is a persistent tree shared copy-on-write ([`LandmarkMap`]): resampling copies a
/// pointer, and an update copies only the nodes on the path to the landmark it changes, so
/// duplicated particles never alias a landmark that one of them then changes.
#[derive(Debug, Clone, PartialEq)]
pub struct Particle {
    /// The pose (mean of the predicted pose between observation updates in FastSLAM 2.0).
    pub pose: Pose,
    /// FastSLAM 2.0: the covariance accumulated by prediction since the pose was last
    /// sampled (zero right after sampling). Always zero in FastSLAM 1.0.
    pub pose_cov: Matrix3<f64>,
    /// Landmark EKFs, indexed by the filter's landmark slot.
    pub map: LandmarkMap,
    /// Spatial index of `map` under maximum-likelihood association with a search radius;
    /// `None` otherwise. Shared copy-on-write like the map. An absent index is not an `Arc`
    /// at all: the particles would all share one, and every copy and drop of a particle
    /// (each resampling, on every thread) would count references on that one cache line.
    pub index: Option<Arc<GridIndex>>,
}

impl Particle {
    /// A particle at `pose` with an empty map and an index with cells of `cell` metres
    /// (0: no index).
    pub fn with_index(pose: Pose, cell: f64) -> Self {
        Self {
            index: (cell > 0.0).then(|| Arc::new(GridIndex::new(cell))),
            ..Self::new(pose)
        }
    }

    /// Drops the particle, its map's nodes that no other particle holds kept for reuse
    /// ([`LandmarkMap::recycle`]).
    pub(crate) fn recycle(self) {
        self.map.recycle();
    }

    /// A particle at `pose` with an empty map.
    pub fn new(pose: Pose) -> Self {
        Self {
            pose,
            pose_cov: Matrix3::zeros(),
            map: LandmarkMap::new(),
            index: None,
        }
    }
}
