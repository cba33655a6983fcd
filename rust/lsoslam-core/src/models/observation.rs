use nalgebra::{Matrix2, Matrix2x3};

use crate::math::angle::wrap_angle;
use crate::{Measurement, Point, Pose};

/// The predicted measurement of a landmark and the Jacobians of the measurement function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObservationJacobians {
    /// The predicted measurement `h(pose, landmark)`.
    pub predicted: Measurement,
    /// d h / d pose (2x3).
    pub pose: Matrix2x3<f64>,
    /// d h / d landmark (2x2).
    pub landmark: Matrix2<f64>,
}

/// A landmark sensor `z = h(pose, landmark)` with its Jacobians and inverse.
pub trait ObservationModel: Send + Sync {
    /// The noise-free measurement of `landmark` from `pose`.
    fn predict(&self, pose: &Pose, landmark: &Point) -> Measurement;

    /// The predicted measurement and the Jacobians at `(pose, landmark)`.
    fn jacobians(&self, pose: &Pose, landmark: &Point) -> ObservationJacobians;

    /// `z - z_predicted` with angular components wrapped.
    fn residual(&self, measured: &Measurement, predicted: &Measurement) -> Measurement;

    /// The landmark that produces `measurement` from `pose`, and `d landmark / d measurement`
    /// (the inverse of the landmark Jacobian, used for a new landmark's covariance).
    fn inverse(&self, pose: &Pose, measurement: &Measurement) -> (Point, Matrix2<f64>);
}

/// The range-bearing sensor of the paper's eq. (15):
/// `r = |m - p|`, `b = wrap(atan2(m_y - y, m_x - x) - phi)`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RangeBearing;

impl RangeBearing {
    /// The part of a measurement that does not depend on the heading: the range, the
    /// world-frame direction `atan2(m_y - y, m_x - x)` of the landmark from `(x, y)`, and
    /// `d h / d landmark` (which does not depend on the heading either).
    #[inline]
    pub fn position_part(&self, x: f64, y: f64, landmark: &Point) -> (f64, f64, Matrix2<f64>) {
        let dx = landmark[0] - x;
        let dy = landmark[1] - y;
        let d = (dx * dx + dy * dy).sqrt();
        // One division: the unit vector (c, s) toward the landmark, and (c, s) / d.
        let inv_d = 1.0 / d;
        let (c, s) = (dx * inv_d, dy * inv_d);
        #[rustfmt::skip]
        let landmark_jac = Matrix2::new(
             c,          s,
            -s * inv_d,  c * inv_d,
        );
        (d, crate::math::trig::atan2(dy, dx), landmark_jac)
    }

    /// The measurement from a [`RangeBearing::position_part`] and the heading.
    #[inline]
    pub fn at_heading(&self, range: f64, direction: f64, heading: f64) -> Measurement {
        Measurement::new(range, wrap_angle(direction - heading))
    }
}

impl ObservationModel for RangeBearing {
    #[inline]
    fn predict(&self, pose: &Pose, landmark: &Point) -> Measurement {
        let dx = landmark[0] - pose[0];
        let dy = landmark[1] - pose[1];
        Measurement::new(
            dx.hypot(dy),
            wrap_angle(crate::math::trig::atan2(dy, dx) - pose[2]),
        )
    }

    #[inline]
    fn jacobians(&self, pose: &Pose, landmark: &Point) -> ObservationJacobians {
        let (d, direction, landmark_jac) = self.position_part(pose[0], pose[1], landmark);
        let predicted = self.at_heading(d, direction, pose[2]);
        // Moving the vehicle by dp moves the landmark by -dp in its frame; turning it by dphi
        // turns the bearing by -dphi.
        let h = &landmark_jac;
        #[rustfmt::skip]
        let pose_jac = Matrix2x3::new(
            -h[(0, 0)], -h[(0, 1)],  0.0,
            -h[(1, 0)], -h[(1, 1)], -1.0,
        );
        ObservationJacobians {
            predicted,
            pose: pose_jac,
            landmark: landmark_jac,
        }
    }

    #[inline]
    fn residual(&self, measured: &Measurement, predicted: &Measurement) -> Measurement {
        Measurement::new(
            measured[0] - predicted[0],
            wrap_angle(measured[1] - predicted[1]),
        )
    }

    #[inline]
    fn inverse(&self, pose: &Pose, measurement: &Measurement) -> (Point, Matrix2<f64>) {
        let (range, bearing) = (measurement[0], measurement[1]);
        let (s, c) = crate::math::trig::sin_cos(pose[2] + bearing);
        let landmark = Point::new(pose[0] + range * c, pose[1] + range * s);
        // d landmark / d [range, bearing]; equals the inverse of the landmark Jacobian.
        #[rustfmt::skip]
        let jac = Matrix2::new(
            c, -range * s,
            s,  range * c,
        );
        (landmark, jac)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn jacobians_match_finite_differences_and_inverse() {
        let sensor = RangeBearing;
        let pose = Pose::new(1.0, -2.0, 2.9);
        let lm = Point::new(-7.0, 3.0);
        let jac = sensor.jacobians(&pose, &lm);
        let h = 1e-6;
        for j in 0..3 {
            let mut dp = Pose::zeros();
            dp[j] = h;
            let hi = sensor.predict(&(pose + dp), &lm);
            let lo = sensor.predict(&(pose - dp), &lm);
            let d = sensor.residual(&hi, &lo) / (2.0 * h);
            for i in 0..2 {
                assert_relative_eq!(jac.pose[(i, j)], d[i], epsilon = 1e-6);
            }
        }
        for j in 0..2 {
            let mut dm = Point::zeros();
            dm[j] = h;
            let d = sensor.residual(
                &sensor.predict(&pose, &(lm + dm)),
                &sensor.predict(&pose, &(lm - dm)),
            ) / (2.0 * h);
            for i in 0..2 {
                assert_relative_eq!(jac.landmark[(i, j)], d[i], epsilon = 1e-6);
            }
        }
        let (back, ginv) = sensor.inverse(&pose, &jac.predicted);
        assert_relative_eq!(back, lm, epsilon = 1e-9);
        assert_relative_eq!(ginv * jac.landmark, Matrix2::identity(), epsilon = 1e-9);
    }
}
