use nalgebra::{Matrix3, Matrix3x2, Vector3};

use crate::error::Result;
use crate::math::angle::wrap_angle;
use crate::{Control, Pose};

/// Jacobians of a motion model at `(pose, control)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionJacobians {
    /// d pose' / d pose (3x3).
    pub pose: Matrix3<f64>,
    /// d pose' / d control (3x2).
    pub control: Matrix3x2<f64>,
}

/// One control step as a motion of the vehicle in its own frame at the start of the step:
/// `[forward, left, turn]`, and its derivative with respect to the control.
///
/// Every model here is invariant to the pose it starts from (a step drives the same way
/// wherever the vehicle stands), so a step is `pose' = pose (+) delta`: the body motion
/// rotated by the heading and added. The filters use this to predict many particles through
/// the same control with the step's trigonometry computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyMotion {
    /// `[forward (m), left (m), turn (rad)]`.
    pub delta: Vector3<f64>,
    /// d delta / d control (3x2).
    pub control_jac: Matrix3x2<f64>,
}

impl BodyMotion {
    /// `pose (+) delta` for a pose whose heading has sine `sin` and cosine `cos`: the
    /// compounding of Smith, Self and Cheeseman; the heading is wrapped.
    #[inline]
    pub fn apply(&self, pose: &Pose, sin: f64, cos: f64) -> Pose {
        let d = &self.delta;
        Pose::new(
            pose[0] + cos * d[0] - sin * d[1],
            pose[1] + sin * d[0] + cos * d[1],
            wrap_angle(pose[2] + d[2]),
        )
    }

    /// The Jacobians of [`BodyMotion::apply`]: `d pose'/d pose = [I, J R delta_xy; 0, 1]` and
    /// `d pose'/d control = blockdiag(R, 1) d delta/d control`, with `R` the heading's rotation.
    #[inline]
    pub fn jacobians(&self, sin: f64, cos: f64) -> MotionJacobians {
        let d = &self.delta;
        let (wx, wy) = (cos * d[0] - sin * d[1], sin * d[0] + cos * d[1]);
        #[rustfmt::skip]
        let pose = Matrix3::new(
            1.0, 0.0, -wy,
            0.0, 1.0,  wx,
            0.0, 0.0,  1.0,
        );
        let b = &self.control_jac;
        #[rustfmt::skip]
        let control = Matrix3x2::new(
            cos * b[(0, 0)] - sin * b[(1, 0)], cos * b[(0, 1)] - sin * b[(1, 1)],
            sin * b[(0, 0)] + cos * b[(1, 0)], sin * b[(0, 1)] + cos * b[(1, 1)],
            b[(2, 0)],                         b[(2, 1)],
        );
        MotionJacobians { pose, control }
    }
}

/// A vehicle model `pose' = f(pose, control, dt)` with its Jacobians, used for the truth in the
/// simulator and for prediction in the filters. A model defines its step once, as a
/// [`BodyMotion`]; prediction and Jacobians follow from it.
pub trait MotionModel: Send + Sync {
    /// Checks a finite control against the model's domain (e.g. a steer angle the car can
    /// make); the filters call it before predicting. Default: every finite control.
    fn validate_control(&self, _control: &Control) -> Result<()> {
        Ok(())
    }

    /// The step of `control` applied for `dt` seconds, in the vehicle's frame.
    fn body_motion(&self, control: &Control, dt: f64) -> BodyMotion;

    /// The body motions `[forward, left, turn]` of `L` controls `[speed[l], steer[l]]` held
    /// for `dt`, lane by lane: bit for bit `body_motion(control, dt).delta` of each lane.
    /// The default asks [`MotionModel::body_motion`] lane by lane; a model whose step has
    /// no branch overrides it with code that vectorises across the lanes.
    #[inline(always)]
    fn body_deltas<const L: usize>(
        &self,
        speed: &[f64; L],
        steer: &[f64; L],
        dt: f64,
    ) -> [[f64; L]; 3] {
        let mut out = [[0.0; L]; 3];
        for l in 0..L {
            let d = self
                .body_motion(&Control::new(speed[l], steer[l]), dt)
                .delta;
            for (k, row) in out.iter_mut().enumerate() {
                row[l] = d[k];
            }
        }
        out
    }

    /// The pose after applying `control` for `dt` seconds; the heading is wrapped.
    #[inline]
    fn predict(&self, pose: &Pose, control: &Control, dt: f64) -> Pose {
        let (s, c) = crate::math::trig::sin_cos(pose[2]);
        self.body_motion(control, dt).apply(pose, s, c)
    }

    /// The Jacobians of [`MotionModel::predict`] at `(pose, control, dt)`.
    #[inline]
    fn jacobians(&self, pose: &Pose, control: &Control, dt: f64) -> MotionJacobians {
        let (s, c) = crate::math::trig::sin_cos(pose[2]);
        self.body_motion(control, dt).jacobians(s, c)
    }

    /// Both at once, sharing the trigonometry.
    #[inline]
    fn predict_with_jacobians(
        &self,
        pose: &Pose,
        control: &Control,
        dt: f64,
    ) -> (Pose, MotionJacobians) {
        let (s, c) = crate::math::trig::sin_cos(pose[2]);
        let step = self.body_motion(control, dt);
        (step.apply(pose, s, c), step.jacobians(s, c))
    }
}

/// Bailey's bicycle ("ACFR") vehicle, the paper's eq. (14): control `[V, G]`, with G the steer
/// angle relative to the body and `wheelbase` the distance between the axles.
///
/// `x += V dt cos(phi + G)`, `y += V dt sin(phi + G)`, `phi += V dt sin(G) / wheelbase`;
/// in the body frame `delta = V dt [cos G, sin G, sin(G) / wheelbase]`.
/// (Note `sin(G) / wheelbase`, not `sin(G / wheelbase)`.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bicycle {
    wheelbase: f64,
}

impl Bicycle {
    /// A bicycle with the given wheelbase in metres, within `[1e-6, 1e6]`
    /// ([`super::MIN_SCALE`], [`super::MAX_SCALE`]): a shorter one turns the heading by
    /// `distance sin(steer) / wheelbase` into inf.
    pub fn new(wheelbase: f64) -> Result<Self> {
        Ok(Self {
            wheelbase: super::wheelbase(wheelbase)?,
        })
    }

    /// The wheelbase in metres.
    pub fn wheelbase(&self) -> f64 {
        self.wheelbase
    }
}

impl MotionModel for Bicycle {
    #[inline]
    fn body_motion(&self, control: &Control, dt: f64) -> BodyMotion {
        let (speed, steer) = (control[0], control[1]);
        let distance = speed * dt;
        let (sg, cg) = crate::math::trig::sin_cos(steer);
        let l = self.wheelbase;
        #[rustfmt::skip]
        let control_jac = Matrix3x2::new(
            dt * cg,      -distance * sg,
            dt * sg,       distance * cg,
            dt * sg / l,   distance * cg / l,
        );
        BodyMotion {
            delta: Vector3::new(distance * cg, distance * sg, distance * sg / l),
            control_jac,
        }
    }

    #[inline(always)]
    fn body_deltas<const L: usize>(
        &self,
        speed: &[f64; L],
        steer: &[f64; L],
        dt: f64,
    ) -> [[f64; L]; 3] {
        let (sg, cg) = crate::math::trig::sin_cos_lanes(*steer);
        let l = self.wheelbase;
        let mut out = [[0.0; L]; 3];
        for k in 0..L {
            let distance = speed[k] * dt;
            out[0][k] = distance * cg[k];
            out[1][k] = distance * sg[k];
            out[2][k] = distance * sg[k] / l;
        }
        out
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

    /// The lanes' body motions are `body_motion`'s, bit for bit, far-out steers included.
    #[test]
    fn body_deltas_are_body_motion_lane_by_lane() -> crate::Result<()> {
        let model = Bicycle::new(4.0)?;
        let speed = [3.0, 0.0, -1.5, 2.9, 3.1, 1e3, 0.3, 7.0];
        let steer = [0.2, -0.5, 3.1, 1e7, -2e6, 0.0, -0.0, 0.52];
        let lanes = model.body_deltas(&speed, &steer, 0.025);
        for l in 0..8 {
            let d = model
                .body_motion(&Control::new(speed[l], steer[l]), 0.025)
                .delta;
            for k in 0..3 {
                assert_eq!(lanes[k][l].to_bits(), d[k].to_bits(), "lane {l}, {k}");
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
    fn bicycle_step_is_the_papers_equation_14() -> crate::Result<()> {
        let model = Bicycle::new(4.0)?;
        for (phi, steer) in [(0.7, 0.2), (3.1, -0.5), (-3.0, 0.52), (-1.2, 0.0)] {
            let (pose, control, dt) = (Pose::new(1.0, -2.0, phi), Control::new(3.0, steer), 0.025);
            let next = model.predict(&pose, &control, dt);
            let d = 3.0 * dt;
            assert_relative_eq!(next[0], 1.0 + d * (phi + steer).cos(), epsilon = 1e-14);
            assert_relative_eq!(next[1], -2.0 + d * (phi + steer).sin(), epsilon = 1e-14);
            let turn = wrap_angle(phi + d * steer.sin() / 4.0);
            assert_relative_eq!(next[2], turn, epsilon = 1e-14);
        }
        Ok(())
    }

    #[test]
    fn rejects_bad_wheelbase() {
        for bad in [0.0, f64::NAN, 1e-300, 9e-7, 1.1e6, f64::INFINITY] {
            let message = Bicycle::new(bad).map_or_else(|e| e.to_string(), |_| "accepted".into());
            assert!(message.contains("`wheelbase`"), "{bad}: {message}");
        }
        assert!(Bicycle::new(1e-6).is_ok() && Bicycle::new(1e6).is_ok());
    }
}
