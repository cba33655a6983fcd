//! The natural logarithm of many positive numbers at once, for the swarm's fitness (one
//! logarithm per candidate): fdlibm's `__ieee754_log` (`x = 2^k (1 + f)`, `s = f / (2 + f)`,
//! a degree-14 even minimax polynomial in `s`) with its branches turned into selections, so
//! that the lanes share vector registers; the same bits on every machine, within 1 ulp of the
//! correctly rounded value (tested against the C library).

// The constants are written as fdlibm publishes them, so they can be checked against it.
#![allow(clippy::excessive_precision)]

pub(crate) const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-01;
pub(crate) const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
const LG1: f64 = 6.666_666_666_666_735_130e-01;
const LG2: f64 = 3.999_999_999_940_941_908e-01;
const LG3: f64 = 2.857_142_874_366_239_149e-01;
const LG4: f64 = 2.222_219_843_214_978_396e-01;
const LG5: f64 = 1.818_357_216_161_805_012e-01;
const LG6: f64 = 1.531_383_769_920_937_332e-01;
const LG7: f64 = 1.479_819_860_511_658_591e-01;

/// `ln x` of each lane, for positive normal `x` (other lanes give garbage, never a panic: the
/// caller checks its input).
#[inline(always)]
pub fn ln_lanes<const L: usize>(x: [f64; L]) -> [f64; L] {
    let mut out = [0.0; L];
    for l in 0..L {
        out[l] = ln_normal(x[l]);
    }
    out
}

/// fdlibm's path for a positive normal number: the mantissa moved into
/// `[sqrt(2)/2, sqrt(2))`, and the two forms of the result selected by fdlibm's test.
#[inline(always)]
fn ln_normal(x: f64) -> f64 {
    let bits = x.to_bits();
    let high = (bits >> 32) as u32 as i32;
    let hx = high & 0x000f_ffff;
    let i = (hx + 0x95f64) & 0x0010_0000;
    let k = ((high >> 20) - 1023) + (i >> 20);
    let normalised = (((hx | (i ^ 0x3ff0_0000)) as u32 as u64) << 32) | (bits & 0xffff_ffff);
    let f = f64::from_bits(normalised) - 1.0;
    let s = f / (2.0 + f);
    let dk = f64::from(k);
    let r = log_polynomial(s);
    let hfsq = 0.5 * f * f;
    // fdlibm's k == 0 forms are these with dk = 0 (the same bits: a product with 0 adds 0,
    // and its negations are exact).
    let large = dk * LN2_HI - ((hfsq - (s * (hfsq + r) + dk * LN2_LO)) - f);
    let small = dk * LN2_HI - ((s * (f - r) - dk * LN2_LO) - f);
    if ((hx - 0x6147a) | (0x6b851 - hx)) > 0 {
        large
    } else {
        small
    }
}

/// fdlibm's `R(z)` of `log(1 + f)` for `s = f / (2 + f)`: `t2 + t1`, its two halves in even
/// and odd powers of `w = s^4` (the order of operations is fdlibm's, so the bits are too).
#[inline(always)]
pub(crate) fn log_polynomial(s: f64) -> f64 {
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    t2 + t1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn within_one_ulp_of_the_c_library() {
        let mut worst: f64 = 0.0;
        let mut state = 0x0123_4567_89ab_cdefu64;
        let mut values = vec![
            1.0,
            2.0,
            0.5,
            f64::MIN_POSITIVE,
            f64::MAX,
            1.0 + 1e-15,
            1.0 - 1e-15,
        ];
        for _ in 0..400_000 {
            state = crate::rng::mix64(state);
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            // Magnitudes from 1e-300 to 1e300, and many near 1 (the polynomial's edge cases).
            values.push(10f64.powf(600.0 * u - 300.0));
            values.push(1.0 + (u - 0.5) * 1e-3);
        }
        for chunk in values.chunks(4) {
            let mut x = [1.0; 4];
            x[..chunk.len()].copy_from_slice(chunk);
            let ours = ln_lanes(x);
            for l in 0..chunk.len() {
                let libm = x[l].ln();
                let ulp = (libm.abs().max(f64::MIN_POSITIVE) * f64::EPSILON).max(5e-324);
                worst = worst.max((ours[l] - libm).abs() / ulp);
                if x[l] == 1.0 {
                    assert_eq!(ours[l], 0.0);
                }
            }
        }
        assert!(worst <= 1.0, "worst error {worst} ulp");
    }
}
