//! The EKF steps of FastSLAM, as free functions on plain values so each can be checked on its
//! own (the Python tests compare them with filterpy's `ExtendedKalmanFilter`).
//!
//! Covariance updates use the Joseph form `(I - K H) P (I - K H)' + K R K'`, followed by
//! symmetrisation, so a covariance stays symmetric positive definite under round-off.

use nalgebra::{Matrix2, Matrix3, Vector2};

use super::gaussian::{symmetrised, Gaussian2};
use crate::angle::wrap_angle;
use crate::models::ObservationModel;
use crate::{Measurement, Point, Pose};

/// A mapped landmark: a 2-D Gaussian, with the evidence that it exists (feature
/// management; unused with known data association).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Landmark {
    /// Mean `[x, y]`.
    pub mean: Point,
    /// Covariance (2x2, symmetric positive definite).
    pub cov: Matrix2<f64>,
    /// Existence evidence: up when the landmark is seen, down when it is predicted visible
    /// and not seen.
    pub evidence: f64,
}

impl Landmark {
    /// A landmark with no evidence yet.
    pub fn new(mean: Point, cov: Matrix2<f64>) -> Self {
        Self {
            mean,
            cov,
            evidence: 0.0,
        }
    }
}

/// What an update saw: the innovation and its covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Innovation {
    /// `z - h(pose, landmark)`, bearing wrapped.
    pub residual: Vector2<f64>,
    /// Innovation covariance.
    pub cov: Matrix2<f64>,
}

impl Innovation {
    /// `log N(residual; 0, cov)`, or `-inf` when `cov` is not positive definite. Computed as
    /// the swarm's fitness computes it ([`Gaussian2`]), so the two agree bit for bit.
    pub fn log_likelihood(&self) -> f64 {
        Gaussian2::new(&self.cov).map_or(f64::NEG_INFINITY, |g| g.log_density(&self.residual))
    }
}

/// EKF update of a landmark from a measurement made at a known pose (FastSLAM's per-feature
/// EKF; Probabilistic Robotics Table 13.1 lines 12-16, with the Joseph form).
///
/// Returns the innovation at the prior landmark, or `None` (landmark untouched) when the
/// innovation covariance is not invertible.
pub fn update_landmark<O: ObservationModel>(
    sensor: &O,
    landmark: &mut Landmark,
    pose: &Pose,
    z: &Measurement,
    observation_cov: &Matrix2<f64>,
) -> Option<Innovation> {
    let jac = sensor.jacobians(pose, &landmark.mean);
    let h = jac.landmark;
    let ph_t = landmark.cov * h.transpose();
    let s = innovation_cov(&h, &ph_t, observation_cov);
    let gain = ph_t * s.try_inverse()?;
    let residual = sensor.residual(z, &jac.predicted);
    let i_kh = Matrix2::identity() - gain * h;
    landmark.mean += gain * residual;
    landmark.cov = symmetrised(
        &(i_kh * landmark.cov * i_kh.transpose() + gain * observation_cov * gain.transpose()),
    );
    Some(Innovation { residual, cov: s })
}

/// One step of the FastSLAM 2.0 proposal (Montemerlo et al. 2003, eqs. 13-14; Bailey's
/// `sample_proposal`): an EKF update of the pose by one mapped landmark, with the landmark's
/// uncertainty folded into the measurement noise `Sf = Hf Pf Hf' + R`.
///
/// Written in covariance form `K = Pv Hv' (Hv Pv Hv' + Sf)^-1`, equal to the paper's
/// information form `Pv = (Hv' Sf^-1 Hv + Pv^-1)^-1` wherever `Pv` is invertible, and defined
/// also where it is not (a pose covariance after one prediction has rank 2).
///
/// Returns the innovation at the pose before this step with covariance `Hv Pv Hv' + Sf`
/// (its log density is this landmark's factor of the marginal weight of Probabilistic
/// Robotics Table 13.3), or `None` (pose untouched) when a covariance is not invertible.
pub fn update_pose_proposal<O: ObservationModel>(
    sensor: &O,
    pose: &mut Pose,
    pose_cov: &mut Matrix3<f64>,
    landmark: &Landmark,
    z: &Measurement,
    observation_cov: &Matrix2<f64>,
) -> Option<Innovation> {
    let jac = sensor.jacobians(pose, &landmark.mean);
    let hf = jac.landmark;
    let hv = jac.pose;
    let sf = hf * landmark.cov * hf.transpose() + observation_cov;
    let ph_t = *pose_cov * hv.transpose();
    let s = symmetrised(&(hv * ph_t + sf));
    let gain = ph_t * s.try_inverse()?;
    let residual = sensor.residual(z, &jac.predicted);
    let step = gain * residual;
    *pose = Pose::new(
        pose[0] + step[0],
        pose[1] + step[1],
        wrap_angle(pose[2] + step[2]),
    );
    let i_kh = Matrix3::identity() - gain * hv;
    *pose_cov = symmetrised(&(i_kh * *pose_cov * i_kh.transpose() + gain * sf * gain.transpose()));
    Some(Innovation { residual, cov: s })
}

/// A landmark measurement's innovation covariance `S = Hf (Pf Hf') + R`, symmetrised, from
/// `Pf Hf'`. Every path that needs `S` (the landmark update, the likelihood at a pose, the
/// swarm's fitness) computes it here, so the same factor has the same bits on every path.
#[inline]
pub fn innovation_cov(
    hf: &Matrix2<f64>,
    pf_hf_t: &Matrix2<f64>,
    observation_cov: &Matrix2<f64>,
) -> Matrix2<f64> {
    symmetrised(&(hf * pf_hf_t + observation_cov))
}

/// A new landmark from a measurement at a known pose: the inverse measurement and
/// `Pf = G R G'` with `G = d landmark / d z = Hf^-1` (Probabilistic Robotics Table 13.2,
/// `Sigma = H^-1 Q (H^-1)'`; Bailey's `add_feature`).
pub fn init_landmark<O: ObservationModel>(
    sensor: &O,
    pose: &Pose,
    z: &Measurement,
    observation_cov: &Matrix2<f64>,
) -> Landmark {
    let (mean, g) = sensor.inverse(pose, z);
    Landmark::new(mean, symmetrised(&(g * observation_cov * g.transpose())))
}

/// The likelihood factor of a mapped landmark at a pose, without updating anything:
/// innovation with covariance `Hf Pf Hf' + R` (Bailey's `likelihood_given_xv`).
pub fn landmark_innovation<O: ObservationModel>(
    sensor: &O,
    landmark: &Landmark,
    pose: &Pose,
    z: &Measurement,
    observation_cov: &Matrix2<f64>,
) -> Innovation {
    let jac = sensor.jacobians(pose, &landmark.mean);
    let hf = jac.landmark;
    Innovation {
        residual: sensor.residual(z, &jac.predicted),
        cov: innovation_cov(&hf, &(landmark.cov * hf.transpose()), observation_cov),
    }
}
