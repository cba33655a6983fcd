//! Standard normal pairs from 64 random bits, with no branch and no table, so that a loop
//! over lanes of particles vectorises: the Box-Muller transform (Box and Muller 1958),
//! `z0 = rho cos t`, `z1 = rho sin t` with `rho = sqrt(-2 ln u)`, `u` uniform on `(0, 1]` and
//! `t` uniform on the circle.
//!
//! - `u` takes the word's high 32 bits, `u = 2 - m` with `m` in `[1, 2)`, so `u >= 2^-32`
//!   and `rho <= sqrt(64 ln 2) = 6.66`: the tails beyond 6.66 standard deviations (a
//!   probability of 3e-11) are never drawn.
//! - `t = q pi/2 + f`: the quadrant `q` is bits 30 and 31 of the word, `f` uniform on
//!   `[-pi/4, pi/4)` from its low 30 bits (the circle rotated by `-pi/4`, which leaves a
//!   uniform angle uniform; 2^32 angles in all), so the sine and cosine need no argument
//!   reduction: fdlibm's kernels on `[-pi/4, pi/4]` and a swap and signs by quadrant.
//! - `ln` is fdlibm's `e_log.c` scheme for normal arguments: `u = 2^k (1 + f)` with
//!   `sqrt(2)/2 <= 1 + f < sqrt(2)`, `s = f / (2 + f)` and a degree-14 polynomial in `s`
//!   (within 1 ulp; tested against the C library).
//!
//! Every operation is IEEE arithmetic, a square root or a bit operation, so a pair has the
//! same bits on every CPU and whatever the vector width.

use super::log::{log_polynomial, LN2_HI, LN2_LO};
use super::trig::{by_quadrant, sin_cos_quarter};

/// The bits of 1.0, and the mask of a double's 52 mantissa bits.
const ONE: u64 = 0x3ff0_0000_0000_0000;
const MANTISSA: u64 = (1 << 52) - 1;
/// The mantissa bits of sqrt(2): a mantissa at or above them is halved (and `k` raised).
const SQRT2_MANTISSA: u64 = 0x6_a09e_667f_3bcd;
/// 2^52 + 2^11 as a double's bits and value: `from_bits(MAGIC + i) - MAGIC` is `i` exactly
/// for a small integer `i` (an integer to double conversion that vectorises on any x86).
const MAGIC_BITS: u64 = 0x4330_0000_0000_0800;
const MAGIC: f64 = 4_503_599_627_372_544.0;

/// `ln x` for a normal double `0 < x <= 1` (the caller guarantees it; here `x >= 2^-32`).
#[inline(always)]
pub(crate) fn ln_unit(x: f64) -> f64 {
    let bits = x.to_bits();
    let mantissa = bits & MANTISSA;
    let halve = u64::from(mantissa >= SQRT2_MANTISSA);
    // 1 + f in [sqrt(2)/2, sqrt(2)), x = 2^k (1 + f).
    let m = f64::from_bits(mantissa | (ONE - (halve << 52)));
    let k = f64::from_bits(MAGIC_BITS + (bits >> 52) + halve) - MAGIC - 1023.0;
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let r = log_polynomial(s);
    let hfsq = 0.5 * f * f;
    k * LN2_HI - ((hfsq - (s * (hfsq + r) + k * LN2_LO)) - f)
}

/// Two independent standard normal deviates from one word of random bits.
#[inline(always)]
pub(crate) fn normal_pair(word: u64) -> (f64, f64) {
    let u = 2.0 - f64::from_bits(ONE | ((word >> 32) << 20));
    let rho = (-2.0 * ln_unit(u)).sqrt();
    let f = (f64::from_bits(ONE | ((word << 34) >> 12)) - 1.5) * std::f64::consts::FRAC_PI_2;
    let (s, c) = sin_cos_quarter(f);
    let (sin, cos) = by_quadrant(s, c, (word >> 30) & 3);
    (rho * cos, rho * sin)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::mix64;

    fn ulps(a: f64, b: f64) -> f64 {
        ((a - b) / (b.abs() * f64::EPSILON).max(f64::MIN_POSITIVE)).abs()
    }

    /// Within 1 ulp of the C library on `[2^-52, 1]`: every binade, both sides of the
    /// sqrt(2) split, and the ends.
    #[test]
    fn ln_within_one_ulp_of_the_c_library() {
        let mut worst: f64 = 0.0;
        let mut x = f64::from_bits(ONE - (52 << 52));
        while x < 1.0 {
            for k in 0..4000u64 {
                let y = x * (1.0 + k as f64 / 4000.0);
                if y <= 1.0 {
                    worst = worst.max(ulps(ln_unit(y), y.ln()));
                }
            }
            x *= 2.0;
        }
        assert!(worst <= 1.0, "worst {worst} ulp");
        assert_eq!(ln_unit(1.0), 0.0);
        let tiny = f64::from_bits(ONE - (52 << 52));
        assert!(ulps(ln_unit(tiny), tiny.ln()) <= 1.0);
    }

    /// The pairs have the first four moments of independent standard normals, no
    /// correlation between the two, and the tail mass of the normal beyond 3.
    #[test]
    fn pairs_are_standard_normal() {
        let n = 400_000u64;
        let (mut s1, mut s2, mut s3, mut s4, mut cross, mut tail) = (0.0, 0.0, 0.0, 0.0, 0.0, 0);
        for i in 0..n {
            let (z0, z1) = normal_pair(mix64(i));
            for z in [z0, z1] {
                s1 += z;
                s2 += z * z;
                s3 += z * z * z;
                s4 += z * z * z * z;
                tail += usize::from(z.abs() > 3.0);
            }
            cross += z0 * z1;
        }
        let m = 2.0 * n as f64;
        // Standard errors: 1/sqrt(m) for the mean, sqrt(2/m), sqrt(15/m), sqrt(96/m) for the
        // higher moments; five of them as the bound.
        assert!((s1 / m).abs() < 5.0 * (1.0 / m).sqrt());
        assert!((s2 / m - 1.0).abs() < 5.0 * (2.0 / m).sqrt());
        assert!((s3 / m).abs() < 5.0 * (15.0 / m).sqrt());
        assert!((s4 / m - 3.0).abs() < 5.0 * (96.0 / m).sqrt());
        assert!((cross / n as f64).abs() < 5.0 * (1.0 / n as f64).sqrt());
        // P(|z| > 3) = 0.0026998.
        let p = tail as f64 / m;
        assert!((p - 0.0026998).abs() < 5.0 * (0.0027 / m).sqrt(), "{p}");
    }
}
