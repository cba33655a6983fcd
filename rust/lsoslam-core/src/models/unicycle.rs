use nalgebra::{Matrix3, Matrix3x2};

use super::motion::{MotionJacobians, MotionModel};
use crate::angle::wrap_angle;
use crate::{Control, Pose};

/// A unicycle driven by odometry commands `[v, omega]` (m/s, rad/s), integrated at the
/// midpoint heading: `x += v dt cos(phi + omega dt / 2)`, `y += v dt sin(phi + omega dt / 2)`,
/// `phi += omega dt`. Second-order accurate in `dt`; exact for a pure turn or a straight
/// drive, so the Freiburg course's rotate-translate-rotate odometry maps onto three steps.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Unicycle;

impl MotionModel for Unicycle {
    #[inline]
    fn predict(&self, pose: &Pose, control: &Control, dt: f64) -> Pose {
        self.predict_with_jacobians(pose, control, dt).0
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
        let (v, omega) = (control[0], control[1]);
        let (s, c) = (pose[2] + 0.5 * omega * dt).sin_cos();
        let d = v * dt;
        let next = Pose::new(
            pose[0] + d * c,
            pose[1] + d * s,
            wrap_angle(pose[2] + omega * dt),
        );
        #[rustfmt::skip]
        let pose_jac = Matrix3::new(
            1.0, 0.0, -d * s,
            0.0, 1.0,  d * c,
            0.0, 0.0,  1.0,
        );
        #[rustfmt::skip]
        let control_jac = Matrix3x2::new(
            dt * c, -0.5 * d * dt * s,
            dt * s,  0.5 * d * dt * c,
            0.0,     dt,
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
