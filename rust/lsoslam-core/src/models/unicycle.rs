use nalgebra::{Matrix3x2, Vector3};

use super::motion::{BodyMotion, MotionModel};
use crate::Control;

/// A unicycle driven by odometry commands `[v, omega]` (m/s, rad/s), integrated at the
/// midpoint heading: `x += v dt cos(phi + omega dt / 2)`, `y += v dt sin(phi + omega dt / 2)`,
/// `phi += omega dt`. Second-order accurate in `dt`; exact for a pure turn or a straight
/// drive, so the Freiburg course's rotate-translate-rotate odometry maps onto three steps.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Unicycle;

impl MotionModel for Unicycle {
    #[inline]
    fn body_motion(&self, control: &Control, dt: f64) -> BodyMotion {
        let (v, omega) = (control[0], control[1]);
        let d = v * dt;
        // The chord of the step leaves at half the turn: [d cos(w dt/2), d sin(w dt/2)].
        let (s, c) = crate::math::trig::sin_cos(0.5 * omega * dt);
        #[rustfmt::skip]
        let control_jac = Matrix3x2::new(
            dt * c, -0.5 * d * dt * s,
            dt * s,  0.5 * d * dt * c,
            0.0,     dt,
        );
        BodyMotion {
            delta: Vector3::new(d * c, d * s, omega * dt),
            control_jac,
        }
    }
}
