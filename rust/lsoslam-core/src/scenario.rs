//! A scenario is data: the landmarks the sensor can see, the waypoints the vehicle drives
//! through in order, and the start pose.

#[path = "webmap.rs"]
mod webmap;

use crate::error::{finite, Error, Result};
use crate::{Point, Pose};

/// Landmarks, waypoints and the start pose of a simulated run.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    landmarks: Vec<Point>,
    waypoints: Vec<Point>,
    start_pose: Pose,
}

impl Scenario {
    /// A scenario from landmarks (may be empty), waypoints (at least one) and a start pose;
    /// all values finite.
    pub fn new(landmarks: Vec<Point>, waypoints: Vec<Point>, start_pose: Pose) -> Result<Self> {
        if waypoints.is_empty() {
            return Err(Error::input("waypoints", "expected at least one waypoint"));
        }
        finite(
            "landmarks",
            landmarks
                .iter()
                .flat_map(|p| p.iter().copied())
                .collect::<Vec<_>>()
                .as_slice(),
        )?;
        finite(
            "waypoints",
            waypoints
                .iter()
                .flat_map(|p| p.iter().copied())
                .collect::<Vec<_>>()
                .as_slice(),
        )?;
        finite("start_pose", start_pose.as_slice())?;
        Ok(Self {
            landmarks,
            waypoints,
            start_pose: Pose::new(
                start_pose[0],
                start_pose[1],
                crate::wrap_angle(start_pose[2]),
            ),
        })
    }

    /// Bailey's `example_webmap`, the paper's map: 35 landmarks, 17 waypoints, start at the
    /// origin heading along +x.
    pub fn webmap() -> Self {
        Self {
            landmarks: webmap::LANDMARKS
                .iter()
                .map(|p| Point::new(p[0], p[1]))
                .collect(),
            waypoints: webmap::WAYPOINTS
                .iter()
                .map(|p| Point::new(p[0], p[1]))
                .collect(),
            start_pose: Pose::zeros(),
        }
    }

    /// The landmarks; landmark id k is `landmarks()[k]`.
    pub fn landmarks(&self) -> &[Point] {
        &self.landmarks
    }

    /// The waypoints in driving order.
    pub fn waypoints(&self) -> &[Point] {
        &self.waypoints
    }

    /// The start pose.
    pub fn start_pose(&self) -> Pose {
        self.start_pose
    }
}
