//! The filtering posterior Cramér-Rao bound of the pose (Tichavský, Muravchik and Nehorai
//! 1998), computed with EKF-SLAM's covariance recursion evaluated at the truth.

use std::collections::HashMap;

use nalgebra::{DMatrix, Matrix3};

use crate::cancel::{Cancel, Never};
use crate::ekf_slam::{
    augment_covariance, check_observation_noise, predict_covariance, update_covariance,
    validate_model_controls,
};
use crate::error::{finite, Error, Result};
use crate::log::Observation;
use crate::models::{noise_period, MotionModel, Noise2, ObservationModel, RangeBearing};
use crate::validate::validate_run;
use crate::{Control, Measurement, Point, Pose};

/// Steps between two polls of the cancel request: a step costs O(L^2) for L landmarks, so
/// even large maps answer within milliseconds.
const CANCEL_EVERY: usize = 64;

/// The inputs of [`pcrb`] that describe the truth.
#[derive(Debug, Clone, Copy)]
pub struct TrueRun<'a> {
    /// The pose before the first step (known exactly).
    pub start_pose: Pose,
    /// The true pose after each step.
    pub poses: &'a [Pose],
    /// The noise-free controls of each step.
    pub controls: &'a [Control],
    /// The step durations.
    pub dts: &'a [f64],
    /// `(step, landmark id)` of every observation, ordered by step.
    pub observations: &'a [(usize, u64)],
    /// The id of each true landmark.
    pub landmark_ids: &'a [u64],
    /// The true landmarks.
    pub landmarks: &'a [Point],
}

/// The filtering posterior Cramér-Rao bound of the pose for SLAM with static landmarks and
/// known association (Tichavský, Muravchik and Nehorai 1998): the pose block of `J_k^-1`
/// after every step.
///
/// For additive Gaussian noise and a deterministic true trajectory the PCRB's information
/// recursion is `J_{k+1} = (F J_k^-1 F' + Q)^-1 + H' R^-1 H` with the Jacobians at the true
/// state; it is computed here in covariance form, as the EKF-SLAM covariance recursion
/// (prediction, Joseph update, augmentation) with every Jacobian evaluated at the **true**
/// pose, true control and true landmark and no state update. The start pose is known (zero
/// covariance). A landmark enters at its first observation with the augmentation covariance
/// at the truth, which equals the limit of an uninformative prior updated by that
/// observation. The motion noise enters as `Gu Q Gu'` (singular: the covariance form needs
/// no inverse of it).
///
/// Errors: lengths that differ, non-finite poses or controls, `dt` <= 0, observation noise
/// not > 0, observations not ordered by step, past the last step, repeated within a step or
/// of an id without a true landmark, repeated landmark ids, a landmark at the true pose.
pub fn pcrb<M: MotionModel>(
    motion: &M,
    truth: &TrueRun<'_>,
    motion_noise: Noise2,
    noise_dt: f64,
    observation_noise: Noise2,
) -> Result<Vec<Matrix3<f64>>> {
    pcrb_interruptible(
        motion,
        truth,
        motion_noise,
        noise_dt,
        observation_noise,
        &Never,
    )
}

/// [`pcrb()`], polling `cancel` every [`CANCEL_EVERY`] steps; when it asks to stop, returns
/// [`Error::Interrupted`] (nothing is left behind).
pub fn pcrb_interruptible<M: MotionModel>(
    motion: &M,
    truth: &TrueRun<'_>,
    motion_noise: Noise2,
    noise_dt: f64,
    observation_noise: Noise2,
    cancel: &dyn Cancel,
) -> Result<Vec<Matrix3<f64>>> {
    check_observation_noise(&observation_noise)?;
    let noise_dt = noise_period(noise_dt)?;
    let t = truth.controls.len();
    if truth.poses.len() != t {
        return Err(Error::input(
            "true_poses",
            format!(
                "expected one pose per control ({t}), got {}",
                truth.poses.len()
            ),
        ));
    }
    if truth.landmark_ids.len() != truth.landmarks.len() {
        return Err(Error::input(
            "landmark_ids",
            format!(
                "expected one id per landmark ({}), got {}",
                truth.landmarks.len(),
                truth.landmark_ids.len()
            ),
        ));
    }
    finite("start_pose", truth.start_pose.as_slice())?;
    for (k, p) in truth.poses.iter().enumerate() {
        finite(&format!("true_poses at step {k}"), p.as_slice())?;
    }
    for (k, lm) in truth.landmarks.iter().enumerate() {
        finite(&format!("landmarks row {k}"), lm.as_slice())?;
    }
    // Reuse the run validation (lengths, controls, dts, ordering) with dummy measurements.
    let as_obs: Vec<Observation> = truth
        .observations
        .iter()
        .map(|&(step, id)| Observation::at_step_end(step, Measurement::new(1.0, 0.0), id))
        .collect();
    validate_run(truth.controls, truth.dts, &as_obs)?;
    validate_model_controls(motion, truth.controls)?;
    let mut landmark_of: HashMap<u64, Point> = HashMap::with_capacity(truth.landmarks.len());
    for (&id, lm) in truth.landmark_ids.iter().zip(truth.landmarks) {
        if landmark_of.insert(id, *lm).is_some() {
            return Err(Error::input(
                "landmark_ids",
                format!("id {id} appears twice"),
            ));
        }
    }
    for (row, &(_, id)) in truth.observations.iter().enumerate() {
        if !landmark_of.contains_key(&id) {
            return Err(Error::input(
                "observations",
                format!("row {row}: landmark id {id} has no true landmark"),
            ));
        }
    }

    let sensor = RangeBearing;
    let q = motion_noise.covariance();
    let r = observation_noise.covariance();
    let mut p = DMatrix::<f64>::zeros(3, 3);
    let mut slot_of: HashMap<u64, usize> = HashMap::new();
    let mut out = Vec::with_capacity(t);
    let mut prior = truth.start_pose;
    let mut cursor = 0;
    for k in 0..t {
        if k % CANCEL_EVERY == 0 && cancel.requested() {
            return Err(Error::Interrupted { call: "pcrb" });
        }
        let jac = motion.jacobians(&prior, &truth.controls[k], truth.dts[k]);
        // White control noise over this step's own duration (exactly `q` at `noise_dt`).
        predict_covariance(&mut p, &jac, &(q * (noise_dt / truth.dts[k])));
        let pose = truth.poses[k];
        let mut new_ids = Vec::new();
        while cursor < truth.observations.len() && truth.observations[cursor].0 == k {
            let id = truth.observations[cursor].1;
            let lm = landmark_of.get(&id).copied().unwrap_or_else(Point::zeros);
            if (lm - pose.xy()).norm() <= 0.0 {
                return Err(Error::input(
                    "landmarks",
                    format!("landmark {id} is at the true pose of step {k}"),
                ));
            }
            match slot_of.get(&id) {
                Some(&slot) => {
                    let oj = sensor.jacobians(&pose, &lm);
                    // S = H P H' + R >= R > 0: always invertible.
                    let _ = update_covariance(&mut p, 3 + 2 * slot, &oj.pose, &oj.landmark, &r);
                }
                None => new_ids.push((id, lm)),
            }
            cursor += 1;
        }
        for (id, lm) in new_ids {
            let oj = sensor.jacobians(&pose, &lm);
            let (_, gz) = sensor.inverse(&pose, &oj.predicted);
            let gv = -(gz * oj.pose);
            slot_of.insert(id, slot_of.len());
            augment_covariance(&mut p, &gv, &gz, &r);
        }
        out.push(p.fixed_view::<3, 3>(0, 0).into_owned());
        prior = pose;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::Bicycle;
    use crate::scenario::Scenario;
    use crate::simulator::{SimConfig, Simulator};

    #[test]
    fn pcrb_is_finite_and_psd() -> Result<()> {
        let log = Simulator::new(SimConfig::paper(), Scenario::webmap(), 2)?.run()?;
        let t = 1500.min(log.len());
        let obs: Vec<(usize, u64)> = log
            .observations
            .iter()
            .filter(|o| o.step < t)
            .map(|o| (o.step, o.id))
            .collect();
        let ids: Vec<u64> = (0..log.landmarks.len() as u64).collect();
        let truth = TrueRun {
            start_pose: log.start_pose,
            poses: &log.true_poses[..t],
            controls: &log.true_controls[..t],
            dts: &log.dts[..t],
            observations: &obs,
            landmark_ids: &ids,
            landmarks: &log.landmarks,
        };
        let bound = pcrb(
            &Bicycle::new(log.wheelbase)?,
            &truth,
            log.motion_noise,
            log.noise_dt,
            log.observation_noise,
        )?;
        assert_eq!(bound.len(), t);
        for b in &bound[1..] {
            assert!(b.iter().all(|v| v.is_finite()));
            assert!(b.cholesky().is_some() || b.symmetric_eigen().eigenvalues.min() >= -1e-12);
        }
        Ok(())
    }
}
