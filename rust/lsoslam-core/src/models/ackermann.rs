use nalgebra::{Matrix3x2, Vector3};

use super::motion::{BodyMotion, MotionModel};
use crate::error::{Error, Result};
use crate::Control;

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
    /// The model; `wheelbase` within `[1e-6, 1e6]` m as for [`super::Bicycle`], the offsets
    /// finite and within +-1e6 m ([`super::MAX_SCALE`]).
    pub fn new(
        wheelbase: f64,
        encoder_offset: f64,
        sensor_ahead: f64,
        sensor_left: f64,
    ) -> Result<Self> {
        Ok(Self {
            wheelbase: super::wheelbase(wheelbase)?,
            encoder_offset: super::offset("encoder_offset", encoder_offset)?,
            sensor_ahead: super::offset("sensor_offset", sensor_ahead)?,
            sensor_left: super::offset("sensor_offset", sensor_left)?,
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

    fn body_motion(&self, control: &Control, dt: f64) -> BodyMotion {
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
        // In the body frame the sensor moves forward by v - w b and left by w a.
        // d/d v_e and d/d alpha through v and w:
        let (dv_dve, dw_dve) = (1.0 / k, t / (l * k));
        let dv_dalpha = ve * sec2 * h / (l * k * k);
        let dw_dalpha = (dv_dalpha * t + v * sec2) / l;
        #[rustfmt::skip]
        let control_jac = Matrix3x2::new(
            dt * (dv_dve - dw_dve * b), dt * (dv_dalpha - dw_dalpha * b),
            dt * dw_dve * a,            dt * dw_dalpha * a,
            dt * dw_dve,                dt * dw_dalpha,
        );
        BodyMotion {
            delta: Vector3::new(dt * (v - w * b), dt * w * a, dt * w),
            control_jac,
        }
    }
}
