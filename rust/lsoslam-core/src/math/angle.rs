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
    let wrapped = remainder_of_shifted(angle + PI) - PI;
    // rem_euclid can round up to exactly TAU for a tiny negative remainder.
    if wrapped >= PI {
        wrapped - TAU
    } else {
        wrapped
    }
}

/// [`wrap_angle`] of each lane, bit for bit. The angles in range and the one-turn overshoots
/// (what a heading plus a step gives) take [`wrap_angle`]'s own operations as selections, with
/// no branch, so the lanes can be vectorised; any other lane is redone by [`wrap_angle`].
#[inline(always)]
// `&` of two comparisons rather than `Range::contains` (`&&`): no branch between them.
#[allow(clippy::manual_range_contains)]
pub fn wrap_angle_lanes<const L: usize>(angles: [f64; L]) -> [f64; L] {
    // The common case first: every lane in range is returned as it is.
    let mut all_inside = true;
    for a in angles {
        all_inside &= (a >= -PI) & (a < PI);
    }
    if all_inside {
        return angles;
    }
    let mut out = [0.0; L];
    let mut redo = false;
    for l in 0..L {
        let a = angles[l];
        let shifted = a + PI;
        // The two cases of `remainder_of_shifted` without `fmod`, as selections.
        // Non-short-circuit `&` and `|`: comparisons the compiler can do lane-wise.
        let up = (shifted >= TAU) & (shifted < 2.0 * TAU);
        let down = (-TAU < shifted) & (shifted < 0.0);
        let rem = if up { shifted - TAU } else { shifted + TAU };
        let wrapped = rem - PI;
        let wrapped = if wrapped >= PI {
            wrapped - TAU
        } else {
            wrapped
        };
        let inside = (a >= -PI) & (a < PI);
        out[l] = if inside { a } else { wrapped };
        redo |= !(inside | up | down);
    }
    if redo {
        for l in 0..L {
            let a = angles[l];
            let shifted = a + PI;
            let simple = (-PI..PI).contains(&a)
                || (TAU..2.0 * TAU).contains(&shifted)
                || (-TAU < shifted && shifted < 0.0);
            if !simple {
                out[l] = wrap_angle(a);
            }
        }
    }
    out
}

/// `shifted.rem_euclid(TAU)`, bit for bit, without the software `fmod` for the one-turn
/// overshoots that most out-of-range angles are (a difference of two wrapped angles, an angle
/// plus a small step).
///
/// - On `[TAU, 2 TAU)` the remainder is `shifted - TAU`, and that subtraction is exact
///   (Sterbenz: `shifted / 2 <= TAU <= shifted`), as `fmod` is.
/// - On `(-TAU, 0)` the truncated remainder is `shifted` itself, which `rem_euclid` then
///   lifts by adding `TAU`: the same rounded addition (which may give `TAU` itself).
#[inline]
fn remainder_of_shifted(shifted: f64) -> f64 {
    if (TAU..2.0 * TAU).contains(&shifted) {
        shifted - TAU
    } else if -TAU < shifted && shifted < 0.0 {
        shifted + TAU
    } else {
        shifted.rem_euclid(TAU)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lanes give [`wrap_angle`]'s bits: in range, at the ends of the one-turn
    /// overshoots, far out (the redone lanes) and for non-finite input.
    #[test]
    fn lanes_are_wrap_angle_bit_for_bit() {
        let mut values = vec![
            0.0,
            -0.0,
            PI,
            -PI,
            TAU,
            -TAU,
            3.0 * PI,
            -3.0 * PI,
            1e10,
            -7.5,
        ];
        values.extend([f64::NAN, f64::INFINITY, f64::NEG_INFINITY]);
        for base in [
            PI,
            -PI,
            3.0 * PI,
            -3.0 * PI,
            0.5,
            4.0,
            -4.0,
            9.0,
            -9.5,
            2.9e3,
        ] {
            let mut x = base;
            for _ in 0..6 {
                x = f64::from_bits(x.to_bits() + 1);
                values.push(x);
            }
            let mut x = base;
            for _ in 0..6 {
                x = f64::from_bits(x.to_bits() - 1);
                values.push(x);
            }
        }
        for chunk in values.chunks(8) {
            let mut lanes = [0.25; 8];
            lanes[..chunk.len()].copy_from_slice(chunk);
            let got = wrap_angle_lanes(lanes);
            for (a, w) in lanes.iter().zip(got) {
                assert_eq!(w.to_bits(), wrap_angle(*a).to_bits(), "{a:e}");
            }
        }
    }

    /// The two shortcuts give `rem_euclid`'s bits: at the ends of their ranges, up to four
    /// ulps either side, and on a dense sweep of angles within two turns of the range.
    #[test]
    fn shortcut_remainder_equals_rem_euclid_bit_for_bit() {
        let mut values = vec![
            TAU,
            2.0 * TAU,
            -TAU,
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            -5e-324,
            1e-300,
            -1e-300,
        ];
        for v in [TAU, 2.0 * TAU, -TAU, 0.0, 3.0 * PI, -PI, 1.5 * TAU] {
            let (mut up, mut down) = (v, v);
            for _ in 0..4 {
                up = up.next_up();
                down = down.next_down();
                values.extend([up, down]);
            }
        }
        // Angles from -5 pi to 5 pi, shifted by pi as `wrap_angle` shifts them.
        let steps = 200_003;
        for k in 0..=steps {
            let angle = -5.0 * PI + 10.0 * PI * f64::from(k) / f64::from(steps);
            values.push(angle + PI);
        }
        for v in values {
            assert_eq!(
                remainder_of_shifted(v).to_bits(),
                v.rem_euclid(TAU).to_bits(),
                "{v:e}"
            );
        }
    }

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

    /// The lanes give `wrap_angle`'s bits across the edges of the select path (a turn either
    /// side of the range, a few ulps around each edge), beyond it, and on non-finite input.
    #[test]
    fn lanes_equal_wrap_angle_bit_for_bit() {
        let mut values = vec![f64::NAN, f64::INFINITY, -f64::INFINITY, 1e300, -0.0, 0.0];
        for edge in [
            -3.0 * PI,
            -PI,
            PI,
            3.0 * PI,
            -TAU - PI,
            2.0 * TAU - PI,
            5.0 * PI,
        ] {
            let (mut up, mut down) = (edge, edge);
            for _ in 0..6 {
                up = up.next_up();
                down = down.next_down();
                values.extend([edge, up, down]);
            }
        }
        let steps = 100_003;
        for k in 0..=steps {
            values.push(-7.0 * PI + 14.0 * PI * f64::from(k) / f64::from(steps));
        }
        for chunk in values.chunks_exact(4) {
            let lanes = wrap_angle_lanes([chunk[0], chunk[1], chunk[2], chunk[3]]);
            for (v, w) in chunk.iter().zip(lanes) {
                let one = wrap_angle(*v);
                assert!(
                    w.to_bits() == one.to_bits() || (w.is_nan() && one.is_nan()),
                    "{v}: {w} vs {one}"
                );
            }
        }
    }
}
