//! The EKF steps of FastSLAM, as free functions on plain values so each can be checked on its
//! own (the Python tests compare them with filterpy's `ExtendedKalmanFilter`).
//!
//! Covariance updates use the Joseph form `(I - K H) P (I - K H)' + K R K'`, made exactly
//! symmetric (the 2x2 landmark update by averaging with its transpose, the 3x3 pose proposal
//! by computing the lower triangle and mirroring it), so a covariance stays symmetric
//! positive definite under round-off.

use nalgebra::{Matrix2, Matrix3, Vector2};

use crate::math::angle::wrap_angle;
use crate::math::gaussian::{symmetrised, Gaussian2};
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
    /// the swarm's fitness computes it (`Gaussian2`), so the two agree bit for bit.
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
    *pose_cov = joseph3(pose_cov, &gain, &hv, &sf);
    Some(Innovation { residual, cov: s })
}

/// The Joseph form `(I - K H) P (I - K H)' + K R K'` for a 3-D state and a 2-D measurement,
/// computed on its lower triangle and mirrored: exactly symmetric, and positive
/// semi-definite for any gain (the Joseph form; Bucy and Joseph 1968), in 87 products instead
/// of the 111 of the full matrix products and the symmetrisation.
#[inline]
fn joseph3(
    p: &Matrix3<f64>,
    k: &nalgebra::Matrix3x2<f64>,
    h: &nalgebra::Matrix2x3<f64>,
    r: &Matrix2<f64>,
) -> Matrix3<f64> {
    let a = Matrix3::identity() - k * h;
    let ap = a * p;
    let kr = k * r;
    let mut out = Matrix3::zeros();
    for i in 0..3 {
        for j in 0..=i {
            let v = ap[(i, 0)] * a[(j, 0)]
                + ap[(i, 1)] * a[(j, 1)]
                + ap[(i, 2)] * a[(j, 2)]
                + kr[(i, 0)] * k[(j, 0)]
                + kr[(i, 1)] * k[(j, 1)];
            out[(i, j)] = v;
            out[(j, i)] = v;
        }
    }
    out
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

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{Matrix2x3, Matrix3x2};

    #[test]
    fn joseph3_is_the_full_joseph_form_exactly_symmetric() {
        let p = Matrix3::new(0.5, 0.1, 0.02, 0.1, 0.3, -0.01, 0.02, -0.01, 0.004);
        let h = Matrix2x3::new(-0.6, -0.8, 0.0, 0.04, -0.03, -1.0);
        let r = Matrix2::new(0.02, 0.001, 0.001, 0.0004);
        // Any gain, not only the optimal one.
        let k = Matrix3x2::new(0.3, -0.1, 0.2, 0.05, -0.02, 0.4);
        let i_kh = Matrix3::identity() - k * h;
        let full = i_kh * p * i_kh.transpose() + k * r * k.transpose();
        let ours = joseph3(&p, &k, &h, &r);
        assert_relative_eq!(ours, full, epsilon = 1e-15);
        assert_eq!(ours, ours.transpose());
    }
}
