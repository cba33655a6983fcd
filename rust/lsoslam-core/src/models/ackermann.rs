use nalgebra::{Matrix3, Matrix3x2};

use super::motion::{MotionJacobians, MotionModel};
use crate::angle::wrap_angle;
use crate::error::{finite, positive, Error, Result};
use crate::{Control, Pose};

/// A car with Ackermann steering whose pose is that of a sensor mounted off the rear axle:
/// the Victoria Park model of Guivant and Nebot (2001), control `[v_e, alpha]` with `v_e`
/// the speed at a wheel encoder `encoder_offset` (H) to the side of the rear axle centre and
/// `alpha` the steer angle. With `L` the axle distance and the sensor `a` ahead of the rear
/// axle and `b` to the left of the centre line:
///
/// `v = v_e / (1 - tan(alpha) H / L)`, `w = v tan(alpha) / L`,
/// `x += dt (v cos phi - w (a sin phi + b cos phi))`,
/// `y += dt (v sin phi + w (a cos phi - b sin phi))`, `phi += dt w`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ackermann {
    wheelbase: f64,
    encoder_offset: f64,
    sensor_ahead: f64,
    sensor_left: f64,
}

impl Ackermann {
    /// The model; `wheelbase` > 0, the offsets finite (m).
    pub fn new(
        wheelbase: f64,
        encoder_offset: f64,
        sensor_ahead: f64,
        sensor_left: f64,
    ) -> Result<Self> {
        finite(
            "ackermann offsets",
            &[encoder_offset, sensor_ahead, sensor_left],
        )?;
        Ok(Self {
            wheelbase: positive("wheelbase", wheelbase)?,
            encoder_offset,
            sensor_ahead,
            sensor_left,
        })
    }

    /// `1 - tan(alpha) H / L`: the encoder-to-axle speed ratio's denominator; > 0 for every
    /// steer the car can make.
    fn speed_factor(&self, steer: f64) -> f64 {
        1.0 - steer.tan() * self.encoder_offset / self.wheelbase
    }
}

impl MotionModel for Ackermann {
    fn validate_control(&self, control: &Control) -> Result<()> {
        if control[1].abs() >= std::f64::consts::FRAC_PI_2 || self.speed_factor(control[1]) <= 0.0 {
            return Err(Error::input(
                "control",
                format!(
                    "expected a steer angle the Ackermann model can drive, got {} rad",
                    control[1]
                ),
            ));
        }
        Ok(())
    }

    #[inline]
    fn predict(&self, pose: &Pose, control: &Control, dt: f64) -> Pose {
        self.predict_with_jacobians(pose, control, dt).0
    }

    #[inline]
    fn jacobians(&self, pose: &Pose, control: &Control, dt: f64) -> MotionJacobians {
        self.predict_with_jacobians(pose, control, dt).1
    }

    fn predict_with_jacobians(
        &self,
        pose: &Pose,
        control: &Control,
        dt: f64,
    ) -> (Pose, MotionJacobians) {
        let (ve, alpha) = (control[0], control[1]);
        let (l, h, a, b) = (
            self.wheelbase,
            self.encoder_offset,
            self.sensor_ahead,
            self.sensor_left,
        );
        let t = alpha.tan();
        let sec2 = 1.0 + t * t;
        let k = self.speed_factor(alpha);
        let v = ve / k;
        let w = v * t / l;
        let (s, c) = pose[2].sin_cos();
        let lever_x = a * s + b * c; // d(lever_x)/d phi = lever_y
        let lever_y = a * c - b * s; // d(lever_y)/d phi = -lever_x
        let next = Pose::new(
            pose[0] + dt * (v * c - w * lever_x),
            pose[1] + dt * (v * s + w * lever_y),
            wrap_angle(pose[2] + dt * w),
        );
        #[rustfmt::skip]
        let pose_jac = Matrix3::new(
            1.0, 0.0, dt * (-v * s - w * lever_y),
            0.0, 1.0, dt * (v * c - w * lever_x),
            0.0, 0.0, 1.0,
        );
        // d/d v_e and d/d alpha through v and w.
        let (dv_dve, dw_dve) = (1.0 / k, t / (l * k));
        let dv_dalpha = ve * sec2 * h / (l * k * k);
        let dw_dalpha = (dv_dalpha * t + v * sec2) / l;
        #[rustfmt::skip]
        let control_jac = Matrix3x2::new(
            dt * (dv_dve * c - dw_dve * lever_x), dt * (dv_dalpha * c - dw_dalpha * lever_x),
            dt * (dv_dve * s + dw_dve * lever_y), dt * (dv_dalpha * s + dw_dalpha * lever_y),
            dt * dw_dve,                          dt * dw_dalpha,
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
