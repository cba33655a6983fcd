//! The one angle-wrap function of the crate. Every heading, bearing and bearing residual goes
//! through [`wrap_angle`], so no two places can disagree on the branch cut.

use std::f64::consts::{PI, TAU};

/// Wraps an angle into `[-pi, pi)`.
///
/// Values already in range are returned unchanged (bit for bit), so wrapping is idempotent.
/// Large multiples of `pi` are reduced with an exact floating-point remainder, so
/// `wrap_angle(a + 2 pi k)` stays close to `wrap_angle(a)` as far as `a + 2 pi k` itself is
/// representable. Non-finite input gives NaN.
#[inline]
pub fn wrap_angle(angle: f64) -> f64 {
    if (-PI..PI).contains(&angle) {
        return angle;
    }
    if !angle.is_finite() {
        return f64::NAN;
    }
    let wrapped = (angle + PI).rem_euclid(TAU) - PI;
    // rem_euclid can round up to exactly TAU for a tiny negative remainder.
    if wrapped >= PI {
        wrapped - TAU
    } else {
        wrapped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_and_branch_cut() {
        assert_eq!(wrap_angle(PI), -PI);
        assert_eq!(wrap_angle(-PI), -PI);
        assert_eq!(wrap_angle(0.5), 0.5);
        assert!((wrap_angle(3.0 * PI) + PI).abs() < 1e-12);
        assert!((wrap_angle(-2.5 * PI) + 0.5 * PI).abs() < 1e-12);
        for k in -1000..1000 {
            let a = 0.3 + TAU * f64::from(k);
            let w = wrap_angle(a);
            assert!((-PI..PI).contains(&w), "{a} -> {w}");
            assert!((w - 0.3).abs() < 1e-9);
        }
        assert!(wrap_angle(f64::INFINITY).is_nan());
        let huge = wrap_angle(1e300);
        assert!((-PI..PI).contains(&huge));
    }
}
