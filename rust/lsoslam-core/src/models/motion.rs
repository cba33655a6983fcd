use nalgebra::{Matrix3, Matrix3x2};

use crate::angle::wrap_angle;
use crate::error::{positive, Result};
use crate::{Control, Pose};

/// Jacobians of a motion model at `(pose, control)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionJacobians {
    /// d pose' / d pose (3x3).
    pub pose: Matrix3<f64>,
    /// d pose' / d control (3x2).
    pub control: Matrix3x2<f64>,
}

/// A vehicle model `pose' = f(pose, control, dt)` with its Jacobians, used for the truth in the
/// simulator and for prediction in the filters.
pub trait MotionModel: Send + Sync {
    /// Checks a finite control against the model's domain (e.g. a steer angle the car can
    /// make); the filters call it before predicting. Default: every finite control.
    fn validate_control(&self, _control: &Control) -> Result<()> {
        Ok(())
    }

    /// The pose after applying `control` for `dt` seconds; the heading is wrapped.
    fn predict(&self, pose: &Pose, control: &Control, dt: f64) -> Pose;

    /// The Jacobians of [`MotionModel::predict`] at `(pose, control, dt)`.
    fn jacobians(&self, pose: &Pose, control: &Control, dt: f64) -> MotionJacobians;

    /// Both at once; models override it to share the trigonometry.
    fn predict_with_jacobians(
        &self,
        pose: &Pose,
        control: &Control,
        dt: f64,
    ) -> (Pose, MotionJacobians) {
        (
            self.predict(pose, control, dt),
            self.jacobians(pose, control, dt),
        )
    }
}

/// Bailey's bicycle ("ACFR") vehicle, the paper's eq. (14): control `[V, G]`, with G the steer
/// angle relative to the body and `wheelbase` the distance between the axles.
///
/// `x += V dt cos(phi + G)`, `y += V dt sin(phi + G)`, `phi += V dt sin(G) / wheelbase`.
/// (Note `sin(G) / wheelbase`, not `sin(G / wheelbase)`.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bicycle {
    wheelbase: f64,
}

impl Bicycle {
    /// A bicycle with the given wheelbase in metres (finite, > 0).
    pub fn new(wheelbase: f64) -> Result<Self> {
        Ok(Self {
            wheelbase: positive("wheelbase", wheelbase)?,
        })
    }

    /// The wheelbase in metres.
    pub fn wheelbase(&self) -> f64 {
        self.wheelbase
    }
}

impl MotionModel for Bicycle {
    #[inline]
    fn predict(&self, pose: &Pose, control: &Control, dt: f64) -> Pose {
        let (speed, steer) = (control[0], control[1]);
        let distance = speed * dt;
        let course = pose[2] + steer;
        Pose::new(
            pose[0] + distance * course.cos(),
            pose[1] + distance * course.sin(),
            wrap_angle(pose[2] + distance * steer.sin() / self.wheelbase),
        )
    }

    #[inline]
    fn jacobians(&self, pose: &Pose, control: &Control, dt: f64) -> MotionJacobians {
        self.predict_with_jacobians(pose, control, dt).1
    }

    #[inline]
    fn predict_with_jacobians(
        &self,
        pose: &Pose,
        control: &Control,
        dt: f64,
    ) -> (Pose, MotionJacobians) {
        let (speed, steer) = (control[0], control[1]);
        let distance = speed * dt;
        let (s, c) = (pose[2] + steer).sin_cos();
        let (sg, cg) = steer.sin_cos();
        let next = Pose::new(
            pose[0] + distance * c,
            pose[1] + distance * s,
            wrap_angle(pose[2] + distance * sg / self.wheelbase),
        );
        #[rustfmt::skip]
        let pose_jac = Matrix3::new(
            1.0, 0.0, -distance * s,
            0.0, 1.0,  distance * c,
            0.0, 0.0,  1.0,
        );
        #[rustfmt::skip]
        let control_jac = Matrix3x2::new(
            dt * c,                   -distance * s,
            dt * s,                    distance * c,
            dt * sg / self.wheelbase,  distance * cg / self.wheelbase,
        );
        (
            next,
            MotionJacobians {
                pose: pose_jac,
                control: control_jac,
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn jacobians_match_finite_differences() -> crate::Result<()> {
        let model = Bicycle::new(4.0)?;
        let pose = Pose::new(1.0, -2.0, 0.7);
        let control = Control::new(3.0, 0.2);
        let dt = 0.025;
        let jac = model.jacobians(&pose, &control, dt);
        let h = 1e-6;
        for j in 0..3 {
            let mut dp = Pose::zeros();
            dp[j] = h;
            let d = (model.predict(&(pose + dp), &control, dt)
                - model.predict(&(pose - dp), &control, dt))
                / (2.0 * h);
            for i in 0..3 {
                assert_relative_eq!(jac.pose[(i, j)], d[i], epsilon = 1e-7);
            }
        }
        for j in 0..2 {
            let mut du = Control::zeros();
            du[j] = h;
            let d = (model.predict(&pose, &(control + du), dt)
                - model.predict(&pose, &(control - du), dt))
                / (2.0 * h);
            for i in 0..3 {
                assert_relative_eq!(jac.control[(i, j)], d[i], epsilon = 1e-7);
            }
        }
        Ok(())
    }

    #[test]
    fn fused_prediction_equals_predict() -> crate::Result<()> {
        let model = Bicycle::new(4.0)?;
        let (pose, control) = (Pose::new(1.0, -2.0, 3.1), Control::new(3.0, 0.4));
        let (next, jac) = model.predict_with_jacobians(&pose, &control, 0.025);
        assert_eq!(next, model.predict(&pose, &control, 0.025));
        assert_eq!(jac, model.jacobians(&pose, &control, 0.025));
        Ok(())
    }

    #[test]
    fn rejects_bad_wheelbase() {
        assert!(Bicycle::new(0.0).is_err());
        assert!(Bicycle::new(f64::NAN).is_err());
    }
}
