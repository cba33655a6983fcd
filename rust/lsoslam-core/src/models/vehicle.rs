use super::ackermann::Ackermann;
use super::motion::{Bicycle, BodyMotion, MotionModel};
use super::unicycle::Unicycle;
use crate::error::Result;
use crate::Control;

/// One of the vehicle models, chosen at run time (the Python binding and the dataset logs
/// name theirs). Dispatches to the model; filters and the simulator are generic over
/// [`MotionModel`] and take this like any other.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum VehicleModel {
    /// Bailey's bicycle, `[speed, steer]` (the paper's eq. 14).
    Bicycle(Bicycle),
    /// A unicycle, `[speed, turn rate]` (odometry logs).
    Unicycle(Unicycle),
    /// A car with an offset sensor, `[encoder speed, steer]` (Victoria Park).
    Ackermann(Ackermann),
}

impl MotionModel for VehicleModel {
    fn validate_control(&self, control: &Control) -> Result<()> {
        match self {
            Self::Bicycle(m) => m.validate_control(control),
            Self::Unicycle(m) => m.validate_control(control),
            Self::Ackermann(m) => m.validate_control(control),
        }
    }

    #[inline]
    fn body_motion(&self, control: &Control, dt: f64) -> BodyMotion {
        match self {
            Self::Bicycle(m) => m.body_motion(control, dt),
            Self::Unicycle(m) => m.body_motion(control, dt),
            Self::Ackermann(m) => m.body_motion(control, dt),
        }
    }

    #[inline(always)]
    fn body_deltas<const L: usize>(
        &self,
        speed: &[f64; L],
        steer: &[f64; L],
        dt: f64,
    ) -> [[f64; L]; 3] {
        match self {
            Self::Bicycle(m) => m.body_deltas(speed, steer, dt),
            Self::Unicycle(m) => m.body_deltas(speed, steer, dt),
            Self::Ackermann(m) => m.body_deltas(speed, steer, dt),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Pose;
    use approx::assert_relative_eq;

    fn check_jacobians(model: &VehicleModel, pose: Pose, control: Control, dt: f64) {
        let (next, jac) = model.predict_with_jacobians(&pose, &control, dt);
        assert_eq!(next, model.predict(&pose, &control, dt));
        let h = 1e-6;
        for j in 0..3 {
            let mut dp = Pose::zeros();
            dp[j] = h;
            let d = (model.predict(&(pose + dp), &control, dt)
                - model.predict(&(pose - dp), &control, dt))
                / (2.0 * h);
            for i in 0..3 {
                assert_relative_eq!(jac.pose[(i, j)], d[i], epsilon = 1e-6);
            }
        }
        for j in 0..2 {
            let mut du = Control::zeros();
            du[j] = h;
            let d = (model.predict(&pose, &(control + du), dt)
                - model.predict(&pose, &(control - du), dt))
                / (2.0 * h);
            for i in 0..3 {
                assert_relative_eq!(jac.control[(i, j)], d[i], epsilon = 1e-6);
            }
        }
    }

    #[test]
    fn every_model_has_consistent_jacobians() -> Result<()> {
        let pose = Pose::new(2.0, -1.0, 0.8);
        check_jacobians(
            &VehicleModel::Bicycle(Bicycle::new(4.0)?),
            pose,
            Control::new(3.0, 0.2),
            0.025,
        );
        check_jacobians(
            &VehicleModel::Unicycle(Unicycle),
            pose,
            Control::new(0.4, -0.7),
            0.1,
        );
        check_jacobians(
            &VehicleModel::Ackermann(Ackermann::new(2.83, 0.76, 3.78, 0.5)?),
            pose,
            Control::new(2.0, 0.15),
            0.025,
        );
        Ok(())
    }

    #[test]
    fn unicycle_turns_and_drives_exactly() {
        let u = Unicycle;
        let turned = u.predict(&Pose::zeros(), &Control::new(0.0, 0.5), 1.0);
        assert_relative_eq!(turned, Pose::new(0.0, 0.0, 0.5), epsilon = 1e-15);
        let driven = u.predict(&turned, &Control::new(2.0, 0.0), 1.0);
        assert_relative_eq!(
            driven,
            Pose::new(2.0 * 0.5f64.cos(), 2.0 * 0.5f64.sin(), 0.5),
            epsilon = 1e-15
        );
    }

    #[test]
    fn ackermann_without_offsets_is_a_rear_axle_bicycle() -> Result<()> {
        // H = a = b = 0: the rear axle moves along the heading, turning at v tan(alpha) / L.
        let car = Ackermann::new(2.0, 0.0, 0.0, 0.0)?;
        let p = car.predict(&Pose::new(0.0, 0.0, 0.3), &Control::new(2.0, 0.2), 0.1);
        assert_relative_eq!(
            p,
            Pose::new(
                0.2 * 0.3f64.cos(),
                0.2 * 0.3f64.sin(),
                0.3 + 0.1 * 2.0 * 0.2f64.tan() / 2.0
            ),
            epsilon = 1e-14
        );
        assert!(car.validate_control(&Control::new(1.0, 1.6)).is_err());
        Ok(())
    }
}
