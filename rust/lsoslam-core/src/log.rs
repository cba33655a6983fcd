//! A log is what a run produced: the controls and observations a filter consumes, with the
//! ground truth and the models that generated them.

use crate::models::Noise2;
use crate::{Control, Measurement, Point, Pose};

/// One range-bearing detection of landmark `id`, made during control step `step`, `lag`
/// seconds before the step's end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// 0-based index of the control step during which the detection was made.
    pub step: usize,
    /// `[range, bearing]`.
    pub measurement: Measurement,
    /// The landmark id (row of the scenario's landmark array).
    pub id: u64,
    /// Time from the detection to the end of its step (s), in `[0, dts[step])`; 0 (the
    /// simulator's) means at the step's end. The filters predict the step up to the
    /// detection, update, then predict the rest of the step.
    pub lag: f64,
}

impl Observation {
    /// A detection at the end of step `step`.
    pub fn at_step_end(step: usize, measurement: Measurement, id: u64) -> Self {
        Self {
            step,
            measurement,
            id,
            lag: 0.0,
        }
    }
}

/// A simulated run. Step `k` applies `controls[k]` for `dts[k]` seconds and ends at
/// `true_poses[k]` at time `times[k]`; observations with `step == k` were made there.
#[derive(Debug, Clone, PartialEq)]
pub struct Log {
    /// Duration of each control step (s).
    pub dts: Vec<f64>,
    /// Time at the end of each step (s), starting from 0 at the start pose.
    pub times: Vec<f64>,
    /// The noisy controls as the filter receives them.
    pub controls: Vec<Control>,
    /// The noise-free controls the true vehicle drove with.
    pub true_controls: Vec<Control>,
    /// The true pose after each step.
    pub true_poses: Vec<Pose>,
    /// All detections, ordered by step, then by landmark index.
    pub observations: Vec<Observation>,
    /// The true landmarks; id k is `landmarks[k]`.
    pub landmarks: Vec<Point>,
    /// The waypoints the vehicle drove through.
    pub waypoints: Vec<Point>,
    /// The pose before the first step.
    pub start_pose: Pose,
    /// Wheelbase of the bicycle model (m).
    pub wheelbase: f64,
    /// Standard deviations of the control noise `[speed (m/s), steer (rad)]` of a control
    /// held for `noise_dt` seconds (white noise).
    pub motion_noise: Noise2,
    /// The period `motion_noise` refers to (s).
    pub noise_dt: f64,
    /// Standard deviations of the sensor noise `[range (m), bearing (rad)]`.
    pub observation_noise: Noise2,
    /// The sensor's maximum range (m).
    pub max_range: f64,
}

impl Log {
    /// Number of control steps.
    pub fn len(&self) -> usize {
        self.dts.len()
    }

    /// True when the log has no steps.
    pub fn is_empty(&self) -> bool {
        self.dts.is_empty()
    }
}
