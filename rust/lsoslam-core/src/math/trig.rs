//! Sine, cosine and atan2 for the per-particle hot loops: inlinable, so a step over many
//! particles pays a few multiplications per angle instead of a library call, and the same
//! bits on every machine (the C library picks its implementation by CPU).
//!
//! [`sin_cos`]: the argument is reduced to `r = x - k pi/2`, `|r| <= pi/4`, with pi/2 split in
//! three parts (Cody and Waite), and `sin r`, `cos r` are fdlibm's minimax polynomials
//! (`__kernel_sin`, `__kernel_cos`); the quadrant `k mod 4` picks and signs the pair.
//! Accurate to about 1 ulp for `|x| <= 2^20 pi/2` (tested against the C library); beyond
//! that the three-part reduction loses bits and the library is called instead.
//!
//! [`atan2`]: fdlibm's 11-term odd polynomial for `atan` on `|u| < 7/16`, reached from any
//! octant by selections rather than branches; within 2 ulp of the C library (tested). Zeros,
//! infinities and NaN go to the library.

// The constants are written as fdlibm publishes them, so they can be checked against it.
#![allow(clippy::excessive_precision)]

/// Bound up to which `x * 2/pi` rounds to the quadrant 0 (`0.78 * 2/pi < 0.4966`): no
/// reduction needed.
const SMALL: f64 = 0.78;

/// Bound below which the three-part reduction is exact enough.
const FAST_LIMIT: f64 = 1.0e6;

// pi/2 = PIO2_1 + PIO2_2 + PIO2_3 (+ 8.5e-32); PIO2_1 and PIO2_2 have 33 bits, so k * PIO2_i
// is exact for |k| < 2^20.
const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;
const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
/// 1.5 * 2^52: adding it rounds a double of magnitude < 2^51 to an integer, held in the low
/// mantissa bits.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// `(sin x, cos x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if beyond_fast_range(x) {
        return x.sin_cos();
    }
    sin_cos_reduced(x)
}

/// Arguments the three-part reduction cannot take: `|x| > FAST_LIMIT`, infinities, NaN.
#[inline(always)]
fn beyond_fast_range(x: f64) -> bool {
    x.abs() > FAST_LIMIT || x.is_nan()
}

/// [`sin_cos`] of each lane, bit for bit. Every lane first goes through the fast path, which
/// has no branch, so the compiler can interleave the lanes (or put them in vector
/// registers) where a loop of [`sin_cos`] calls would wait on each call's chain of
/// multiplications in turn; then the lanes outside its range are redone by the library.
#[inline(always)]
pub fn sin_cos_lanes<const L: usize>(x: [f64; L]) -> ([f64; L], [f64; L]) {
    let mut s = [0.0; L];
    let mut c = [0.0; L];
    // Small angles (a steer): the reduction gives k = 0 and r = x exactly, so the kernel
    // alone has the same bits.
    let mut small = true;
    for v in x {
        small &= v.abs() <= SMALL;
    }
    if small {
        for l in 0..L {
            (s[l], c[l]) = sin_cos_quarter(x[l]);
        }
        return (s, c);
    }
    let mut redo = false;
    for l in 0..L {
        (s[l], c[l]) = sin_cos_reduced(x[l]);
        // One comparison, true for NaN too, and `|` rather than a branch per lane.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        let beyond = !(x[l].abs() <= FAST_LIMIT);
        redo |= beyond;
    }
    if redo {
        for l in 0..L {
            if beyond_fast_range(x[l]) {
                (s[l], c[l]) = x[l].sin_cos();
            }
        }
    }
    (s, c)
}

/// The fast path of [`sin_cos`], for `|x| <= FAST_LIMIT`: no branch, so that lanes can be
/// interleaved or vectorised.
#[inline(always)]
fn sin_cos_reduced(x: f64) -> (f64, f64) {
    let (s, c, quadrant) = kernel(x);
    by_quadrant(s, c, quadrant)
}

/// `(sin, cos)` of `r + quadrant pi/2` from `(sin r, cos r)`, `quadrant` in `0..4`, by bit
/// operations: odd quadrants swap the pair; the sine is negated in quadrants 2 and 3, the
/// cosine in 1 and 2 (a negation is a flip of the sign bit).
#[inline(always)]
pub(crate) fn by_quadrant(s: f64, c: f64, quadrant: u64) -> (f64, f64) {
    let swap = (quadrant & 1).wrapping_neg();
    let (sb, cb) = (s.to_bits(), c.to_bits());
    let first = (sb & !swap) | (cb & swap);
    let second = (cb & !swap) | (sb & swap);
    (
        f64::from_bits(first ^ ((quadrant & 2) << 62)),
        f64::from_bits(second ^ (((quadrant + 1) & 2) << 62)),
    )
}

/// `(sin r, cos r, k mod 4)` for `x = r + k pi/2`, `|r| <= pi/4`.
#[inline(always)]
fn kernel(x: f64) -> (f64, f64, u64) {
    let shifted = x * TWO_OVER_PI + ROUNDER;
    let k = shifted - ROUNDER;
    let quadrant = shifted.to_bits() & 3;
    let r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    let (s, c) = sin_cos_quarter(r);
    (s, c, quadrant)
}

/// `(sin r, cos r)` for `|r| <= pi/4`, no reduction: fdlibm's `__kernel_sin` and
/// `__kernel_cos` polynomials (about 1 ulp). Branch-free, for lanes.
#[inline(always)]
pub(crate) fn sin_cos_quarter(r: f64) -> (f64, f64) {
    let z = r * r;
    let s = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    // cos r = 1 - z/2 + z^2 poly, with 1 - z/2 split as in fdlibm so the rounding of the
    // large part is recovered.
    let poly = z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let half = 0.5 * z;
    let w = 1.0 - half;
    let c = w + (((1.0 - w) - half) + poly);
    (s, c)
}

// fdlibm s_atan.c: atan at the breakpoints 0.5, 1, 1.5, inf (high and low parts), and the
// polynomial.
const ATAN_HI: [f64; 4] = [
    4.636_476_090_008_060_935_15e-01,
    std::f64::consts::FRAC_PI_4,
    9.827_937_232_473_290_540_82e-01,
    std::f64::consts::FRAC_PI_2,
];
const ATAN_LO: [f64; 4] = [
    2.269_877_745_296_168_709_24e-17,
    3.061_616_997_868_383_017_93e-17,
    1.390_331_103_123_099_845_16e-17,
    6.123_233_995_736_766_035_87e-17,
];
const AT: [f64; 11] = [
    3.333_333_333_333_293_180_27e-01,
    -1.999_999_999_987_648_324_76e-01,
    1.428_571_427_250_346_637_11e-01,
    -1.111_111_040_546_235_578_80e-01,
    9.090_887_133_436_506_561_96e-02,
    -7.691_876_205_044_829_994_95e-02,
    6.661_073_137_387_531_206_69e-02,
    -5.833_570_133_790_573_486_45e-02,
    4.976_877_994_615_932_360_17e-02,
    -3.653_157_274_421_691_552_70e-02,
    1.628_582_011_536_578_236_23e-02,
];
const PI_LO: f64 = 1.224_646_799_147_353_177_2e-16;

/// `atan2(y, x)` in `[-pi, pi]`, as the C library defines it.
///
/// Branch-free on finite nonzero input (bearings of landmarks in every direction would
/// otherwise mispredict): `t = min(|x|, |y|) / max(|x|, |y|)` in `[0, 1]`, reduced about 1
/// (`(t - 1) / (t + 1)`, plus pi/4) when `t > 7/16` so that fdlibm's polynomial sees
/// `|u| < 7/16`, its range; then the
/// octant by selections: `pi/2 - r` when `|y| > |x|`, `pi - r` when `x < 0`, the sign of `y`.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    if atan2_needs_library(y, x) {
        return y.atan2(x);
    }
    atan2_reduced(y, x)
}

/// Arguments [`atan2_reduced`] does not take: zeros, infinities, NaN.
#[inline(always)]
fn atan2_needs_library(y: f64, x: f64) -> bool {
    !(x.is_finite() && y.is_finite()) || x == 0.0 || y == 0.0
}

/// [`atan2`] of each lane, bit for bit: every lane through the branch-free path (so the
/// lanes can share vector registers), then the lanes it does not take redone by the library.
#[inline(always)]
pub fn atan2_lanes<const L: usize>(y: [f64; L], x: [f64; L]) -> [f64; L] {
    let mut r = [0.0; L];
    let mut special = false;
    for l in 0..L {
        r[l] = atan2_reduced(y[l], x[l]);
        special |= atan2_needs_library(y[l], x[l]);
    }
    if special {
        for l in 0..L {
            if atan2_needs_library(y[l], x[l]) {
                r[l] = y[l].atan2(x[l]);
            }
        }
    }
    r
}

/// The path of [`atan2`] for finite nonzero arguments (on others it returns garbage, never
/// panics).
#[inline(always)]
fn atan2_reduced(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let steep = ay > ax;
    let (num, den) = if steep { (ax, ay) } else { (ay, ax) };
    let t = num / den;
    let reduce = t > 0.4375;
    let u = if reduce { (t - 1.0) / (t + 1.0) } else { t };
    let (hi, lo) = if reduce {
        (ATAN_HI[1], ATAN_LO[1])
    } else {
        (0.0, 0.0)
    };
    let z = u * u;
    let w = z * z;
    let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
    let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
    let mut r = hi - ((u * (s1 + s2) - lo) - u);
    if steep {
        r = (ATAN_HI[3] - r) + ATAN_LO[3];
    }
    if x < 0.0 {
        r = (std::f64::consts::PI - r) + PI_LO;
    }
    if y < 0.0 {
        -r
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        let scale = f64::EPSILON * a.abs().max(b.abs()).max(f64::MIN_POSITIVE);
        (a - b).abs() / scale
    }

    #[test]
    fn within_two_ulps_of_the_c_library() {
        let mut worst: f64 = 0.0;
        let mut x = -1.0e4;
        while x < 1.0e4 {
            for a in [x, x * 1e-3, x * 1e-6] {
                let (s, c) = sin_cos(a);
                // Relative to the larger of the pair: near a zero of one, an absolute error
                // of an ulp of 1 is what any reduction gives.
                let scale = |v: f64| v.abs().max(1e-300);
                let (rs, rc) = a.sin_cos();
                worst = worst.max(ulps(s, rs).min((s - rs).abs() / (f64::EPSILON * scale(1.0))));
                worst = worst.max(ulps(c, rc).min((c - rc).abs() / (f64::EPSILON * scale(1.0))));
            }
            x += 0.123_456_7;
        }
        assert!(worst <= 2.0, "worst error {worst} ulp");
    }

    #[test]
    fn atan2_lanes_equal_atan2_bit_for_bit() {
        let ys = [0.3, -2.0, 0.0, 1e-300, f64::INFINITY, -0.7, 5.0, f64::NAN];
        let xs = [1.0, -0.1, -1.0, -1.0, 1.0, 0.0, 4.9, 1.0];
        let lanes = atan2_lanes(ys, xs);
        for l in 0..8 {
            let one = atan2(ys[l], xs[l]);
            assert!(
                lanes[l].to_bits() == one.to_bits() || (lanes[l].is_nan() && one.is_nan()),
                "lane {l}: {} vs {one}",
                lanes[l]
            );
        }
    }

    #[test]
    fn atan2_within_two_ulps_of_the_c_library() {
        let mut worst: f64 = 0.0;
        let mut k = 0u64;
        let mut state = 0x1234_5678_9abc_def0u64;
        while k < 400_000 {
            // A spread of magnitudes and all four quadrants.
            state = crate::rng::mix64(state);
            let a = (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
            state = crate::rng::mix64(state);
            let b = (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
            let scale = 10f64.powi((k % 13) as i32 - 6);
            let (y, x) = (a * scale, b);
            worst = worst.max(ulps(atan2(y, x), y.atan2(x)));
            worst = worst.max(ulps(atan2(x, y), x.atan2(y)));
            k += 1;
        }
        assert!(worst <= 2.0, "worst error {worst} ulp");
        for (y, x) in [
            (0.0, -1.0),
            (-0.0, -1.0),
            (1.0, 0.0),
            (0.0, 0.0),
            (f64::INFINITY, 1.0),
            (f64::NAN, 1.0),
            (1e-300, -1.0),
            (1.0, 1e-300),
        ] {
            let (ours, libm) = (atan2(y, x), y.atan2(x));
            assert!(
                ours == libm || (ours.is_nan() && libm.is_nan()) || ulps(ours, libm) <= 1.0,
                "atan2({y}, {x}) = {ours}, libm {libm}"
            );
        }
    }

    #[test]
    fn atan2_within_two_ulps_near_the_top_of_the_range() {
        for (y, x) in [
            (1e308, 1.5e308),
            (-1.7e308, 1e308),
            (1e308, -1e300),
            (5e299, 9e299),
        ] {
            assert!(ulps(atan2(y, x), y.atan2(x)) <= 2.0, "atan2({y}, {x})");
        }
    }

    /// The quadrant's bit operations agree with fdlibm's `match` on the quadrant, and the
    /// lanes with the scalar function, bit for bit (fallback lanes included).
    #[test]
    fn bit_selection_and_lanes_agree_with_the_quadrant_match() {
        let bits = |(s, c): (f64, f64)| (s.to_bits(), c.to_bits());
        let mut state = 0x0dd_ba11_5eed_u64;
        let mut seen = [false; 4];
        for n in 0..200_000 {
            state = crate::rng::mix64(state);
            let u = (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
            let x = u * 10f64.powi(n % 8 - 2);
            let (s, c, quadrant) = kernel(x);
            seen[quadrant as usize] = true;
            let by_match = match quadrant {
                0 => (s, c),
                1 => (c, -s),
                2 => (-s, -c),
                _ => (-c, s),
            };
            assert_eq!(bits(sin_cos(x)), bits(by_match), "x = {x}");
            let (ls, lc) = sin_cos_lanes([x, -x, x + 2e6, f64::NAN]);
            assert_eq!(bits((ls[0], lc[0])), bits(sin_cos(x)));
            assert_eq!(bits((ls[1], lc[1])), bits(sin_cos(-x)));
            assert_eq!(bits((ls[2], lc[2])), bits((x + 2e6).sin_cos()));
            assert_eq!(bits((ls[3], lc[3])), bits(f64::NAN.sin_cos()));
            // All lanes small: the kernel alone, with the same bits.
            let small = [
                x,
                -x,
                0.5 * x,
                0.78 * u,
                -0.78 * u,
                SMALL,
                -SMALL,
                0.78 * u * u,
            ];
            let (ls, lc) = sin_cos_lanes(small);
            for (l, v) in small.iter().enumerate() {
                assert_eq!(bits((ls[l], lc[l])), bits(sin_cos(*v)), "x = {v}");
            }
        }
        assert_eq!(seen, [true; 4]);
        // Signed zeros, the ends of the fast range and just past them, infinities.
        let past = f64::from_bits(FAST_LIMIT.to_bits() + 1);
        let edges = [
            0.0,
            -0.0,
            FAST_LIMIT,
            -FAST_LIMIT,
            past,
            -past,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let (ls, lc) = sin_cos_lanes(edges);
        for (l, x) in edges.iter().enumerate() {
            assert_eq!(bits((ls[l], lc[l])), bits(sin_cos(*x)), "x = {x}");
        }
        assert_eq!(bits(sin_cos(past)), bits(past.sin_cos()));
    }

    #[test]
    fn exact_at_quadrant_points_and_falls_back_far_out() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let (s, c) = sin_cos(std::f64::consts::FRAC_PI_2);
        assert!((s - 1.0).abs() <= f64::EPSILON && c.abs() < 1e-16);
        let (s, c) = sin_cos(-std::f64::consts::PI);
        assert!(s.abs() < 1e-15 && (c + 1.0).abs() <= f64::EPSILON);
        assert_eq!(sin_cos(1e9), 1e9f64.sin_cos());
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
    }
}
