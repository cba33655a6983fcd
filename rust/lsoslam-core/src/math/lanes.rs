//! [`Lanes`]: `L` doubles, one per particle of a group, with arithmetic lane by lane, so a
//! kernel over a group is written as the scalar formula and every operation is one loop over
//! the lanes (one or two vector instructions).
//!
//! Invariant: each operation is the IEEE operation of its lanes (no fused multiply-add, no
//! reassociation), so a kernel written with [`Lanes`] gives each lane the bits of the same
//! formula on scalars, whatever the vector width.

// Lane loops index arrays by the lane: the form the compiler vectorises.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, Div, Mul, Neg, Sub};

/// `L` doubles operated on lane by lane.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(transparent)]
pub(crate) struct Lanes<const L: usize>(pub [f64; L]);

impl<const L: usize> Lanes<L> {
    /// `v` in every lane.
    #[inline(always)]
    pub fn splat(v: f64) -> Self {
        Self([v; L])
    }

    /// The square root of each lane.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut out = [0.0; L];
        for l in 0..L {
            out[l] = f(self.0[l]);
        }
        Self(out)
    }

    #[inline(always)]
    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut out = [0.0; L];
        for l in 0..L {
            out[l] = f(self.0[l], other.0[l]);
        }
        Self(out)
    }
}

impl<const L: usize> Add for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn add(self, other: Self) -> Self {
        self.zip(other, |a, b| a + b)
    }
}

impl<const L: usize> Sub for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, other: Self) -> Self {
        self.zip(other, |a, b| a - b)
    }
}

impl<const L: usize> Mul for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, other: Self) -> Self {
        self.zip(other, |a, b| a * b)
    }
}

impl<const L: usize> Div for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn div(self, other: Self) -> Self {
        self.zip(other, |a, b| a / b)
    }
}

impl<const L: usize> Neg for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_lane_is_the_scalar_operation() {
        let a = Lanes([1.5, -0.0, 3.0, f64::NAN]);
        let b = Lanes([0.25, 2.0, -0.0, 1.0]);
        let scalar =
            |f: fn(f64, f64) -> f64| std::array::from_fn::<f64, 4, _>(|l| f(a.0[l], b.0[l]));
        let bits = |v: [f64; 4]| v.map(f64::to_bits);
        assert_eq!(bits((a + b).0), bits(scalar(|x, y| x + y)));
        assert_eq!(bits((a - b).0), bits(scalar(|x, y| x - y)));
        assert_eq!(bits((a * b).0), bits(scalar(|x, y| x * y)));
        assert_eq!(bits((a / b).0), bits(scalar(|x, y| x / y)));
        assert_eq!(bits((-a).0), bits(a.0.map(|x| -x)));
        assert_eq!(bits(b.sqrt().0), bits(b.0.map(f64::sqrt)));
        assert_eq!(Lanes::<4>::splat(2.0).0, [2.0; 4]);
    }
}
