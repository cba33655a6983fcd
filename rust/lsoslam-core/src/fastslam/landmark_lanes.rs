//! The landmark EKF update of [`landmark_ekf::update_landmark`] for `L` particles at once:
//! one measurement of one landmark, seen from each particle's pose against its own estimate
//! of that landmark, as structure of arrays so that every step is one operation across the
//! lanes (what the compiler keeps in vector registers).
//!
//! With known association every particle updates the same landmark slots with the same
//! measurement at an update, so the particles of a group share `z`, `R` and the order of the
//! steps; only the poses and the landmarks' means and covariances differ by lane.
//!
//! Invariant (tested): a lane's results have the bits of [`landmark_ekf::update_landmark`] on
//! its particle. The arithmetic is that function's operation for operation: the range-bearing
//! Jacobian of [`crate::models::RangeBearing::position_part`], and nalgebra's 2x2 products,
//! whose entry `(i, j)` is `a_i0 b_0j + a_i1 b_1j` summed in that order, its 2x2 inverse
//! (`m22 / det, -m12 / det, ...`, refused only when `det == 0`), `identity - X`, and
//! `symmetrised`'s `(m + m') * 0.5`. Lanes never mix, so a lane's bits do not depend on which
//! particles share its group, on the padding, or on the thread.
//!
//! [`landmark_ekf::update_landmark`]: super::landmark_ekf::update_landmark

// Lane loops index several arrays by the lane: the form the compiler vectorises.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Matrix2, Vector2};

use super::landmark_ekf::{Innovation, Landmark};
use crate::math::angle::wrap_angle_lanes;
use crate::math::trig::atan2_lanes;
use crate::{Measurement, Point};

/// Particles per group of the lane kernels: two AVX2 registers of doubles per quantity,
/// enough independent chains to hide a division's latency without spilling the 2x2 algebra
/// out of the registers.
pub(crate) const GROUP: usize = 8;

/// `L` 2x2 matrices, entry by entry (`m01` is row 0, column 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Mat2Lanes<const L: usize> {
    pub m00: [f64; L],
    pub m01: [f64; L],
    pub m10: [f64; L],
    pub m11: [f64; L],
}

impl<const L: usize> Mat2Lanes<L> {
    /// Lane `l` as a matrix.
    #[inline(always)]
    pub fn get(&self, l: usize) -> Matrix2<f64> {
        Matrix2::new(self.m00[l], self.m01[l], self.m10[l], self.m11[l])
    }

    /// Writes `m` into lane `l`.
    #[inline(always)]
    pub fn set(&mut self, l: usize, m: &Matrix2<f64>) {
        self.m00[l] = m[(0, 0)];
        self.m01[l] = m[(0, 1)];
        self.m10[l] = m[(1, 0)];
        self.m11[l] = m[(1, 1)];
    }

    const ZERO: Self = Self {
        m00: [0.0; L],
        m01: [0.0; L],
        m10: [0.0; L],
        m11: [0.0; L],
    };
}

/// `L` landmark estimates (means and covariances), one per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LandmarkLanes<const L: usize> {
    pub mx: [f64; L],
    pub my: [f64; L],
    pub cov: Mat2Lanes<L>,
}

impl<const L: usize> LandmarkLanes<L> {
    /// The landmarks `landmarks` in lanes `0, 1, ...` (at most `L` are read); the lanes after
    /// the last one given repeat lane 0 (all zero when none is given).
    #[inline(always)]
    pub fn gather<'a>(landmarks: impl IntoIterator<Item = &'a Landmark>) -> Self {
        let mut out = Self {
            mx: [0.0; L],
            my: [0.0; L],
            cov: Mat2Lanes::ZERO,
        };
        let mut count = 0;
        for (l, lm) in landmarks.into_iter().take(L).enumerate() {
            out.mx[l] = lm.mean[0];
            out.my[l] = lm.mean[1];
            out.cov.set(l, &lm.cov);
            count = l + 1;
        }
        let (mx, my, cov) = (out.mx[0], out.my[0], out.cov.get(0));
        for l in count.max(1)..L {
            out.mx[l] = mx;
            out.my[l] = my;
            out.cov.set(l, &cov);
        }
        out
    }

    /// Lane `l` as a landmark (with no existence evidence: the caller keeps its own).
    #[inline(always)]
    pub fn mean(&self, l: usize) -> Point {
        Point::new(self.mx[l], self.my[l])
    }
}

/// What [`update_landmark_lanes`] computed for each lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct UpdatedLanes<const L: usize> {
    /// The updated landmarks (meaningful where `ok`).
    pub landmark: LandmarkLanes<L>,
    /// The innovations `z - h` (bearing wrapped) and their covariances `S`.
    pub residual: [[f64; L]; 2],
    pub innovation_cov: Mat2Lanes<L>,
    /// False where `S` is singular: there `update_landmark` refuses and leaves the landmark.
    pub ok: [bool; L],
}

impl<const L: usize> UpdatedLanes<L> {
    /// Lane `l`'s innovation, as `update_landmark` returns it.
    #[inline(always)]
    pub fn innovation(&self, l: usize) -> Innovation {
        Innovation {
            residual: Vector2::new(self.residual[0][l], self.residual[1][l]),
            cov: self.innovation_cov.get(l),
        }
    }
}

/// [`super::landmark_ekf::update_landmark`] with the range-bearing sensor for each lane:
/// landmark `landmarks` lane `l` measured as `z` from pose `(x[l], y[l], heading[l])`.
#[inline(always)]
pub(crate) fn update_landmark_lanes<const L: usize>(
    x: &[f64; L],
    y: &[f64; L],
    heading: &[f64; L],
    landmarks: &LandmarkLanes<L>,
    z: &Measurement,
    observation_cov: &Matrix2<f64>,
) -> UpdatedLanes<L> {
    let r = observation_cov;
    let (r00, r01, r10, r11) = (r[(0, 0)], r[(0, 1)], r[(1, 0)], r[(1, 1)]);
    let p = &landmarks.cov;
    let mut dx = [0.0; L];
    let mut dy = [0.0; L];
    for l in 0..L {
        dx[l] = landmarks.mx[l] - x[l];
        dy[l] = landmarks.my[l] - y[l];
    }
    let direction = atan2_lanes(dy, dx);
    let mut diff = [0.0; L];
    for l in 0..L {
        diff[l] = direction[l] - heading[l];
    }
    let predicted_bearing = wrap_angle_lanes(diff);

    // The Jacobian Hf = [[c, s], [-s / d, c / d]], (c, s) the unit vector to the landmark.
    let mut h = Mat2Lanes::<L>::ZERO;
    let mut range = [0.0; L];
    // P Hf', S and its inverse, the gain K = P Hf' S^-1.
    let mut t = Mat2Lanes::<L>::ZERO;
    let mut s = Mat2Lanes::<L>::ZERO;
    let mut k = Mat2Lanes::<L>::ZERO;
    let mut ok = [false; L];
    let mut residual = [[0.0; L]; 2];
    let mut bearing_residual = [0.0; L];
    for l in 0..L {
        let d = (dx[l] * dx[l] + dy[l] * dy[l]).sqrt();
        let inv_d = 1.0 / d;
        let (c, sn) = (dx[l] * inv_d, dy[l] * inv_d);
        let (h00, h01, h10, h11) = (c, sn, -sn * inv_d, c * inv_d);
        (h.m00[l], h.m01[l], h.m10[l], h.m11[l]) = (h00, h01, h10, h11);
        range[l] = d;
        let (p00, p01, p10, p11) = (p.m00[l], p.m01[l], p.m10[l], p.m11[l]);
        let t00 = p00 * h00 + p01 * h01;
        let t01 = p00 * h10 + p01 * h11;
        let t10 = p10 * h00 + p11 * h01;
        let t11 = p10 * h10 + p11 * h11;
        (t.m00[l], t.m01[l], t.m10[l], t.m11[l]) = (t00, t01, t10, t11);
        // Hf (P Hf') + R, symmetrised.
        let m00 = (h00 * t00 + h01 * t10) + r00;
        let m01 = (h00 * t01 + h01 * t11) + r01;
        let m10 = (h10 * t00 + h11 * t10) + r10;
        let m11 = (h10 * t01 + h11 * t11) + r11;
        let (s00, s01, s10, s11) = (
            (m00 + m00) * 0.5,
            (m01 + m10) * 0.5,
            (m10 + m01) * 0.5,
            (m11 + m11) * 0.5,
        );
        (s.m00[l], s.m01[l], s.m10[l], s.m11[l]) = (s00, s01, s10, s11);
        let det = s00 * s11 - s10 * s01;
        ok[l] = det != 0.0;
        let (i00, i01, i10, i11) = (s11 / det, -s01 / det, -s10 / det, s00 / det);
        k.m00[l] = t00 * i00 + t01 * i10;
        k.m01[l] = t00 * i01 + t01 * i11;
        k.m10[l] = t10 * i00 + t11 * i10;
        k.m11[l] = t10 * i01 + t11 * i11;
        residual[0][l] = z[0] - d;
        bearing_residual[l] = z[1] - predicted_bearing[l];
    }
    residual[1] = wrap_angle_lanes(bearing_residual);

    let mut out = LandmarkLanes {
        mx: [0.0; L],
        my: [0.0; L],
        cov: Mat2Lanes::ZERO,
    };
    for l in 0..L {
        let (h00, h01, h10, h11) = (h.m00[l], h.m01[l], h.m10[l], h.m11[l]);
        let (g00, g01, g10, g11) = (k.m00[l], k.m01[l], k.m10[l], k.m11[l]);
        let (p00, p01, p10, p11) = (p.m00[l], p.m01[l], p.m10[l], p.m11[l]);
        let (e0, e1) = (residual[0][l], residual[1][l]);
        out.mx[l] = landmarks.mx[l] + (g00 * e0 + g01 * e1);
        out.my[l] = landmarks.my[l] + (g10 * e0 + g11 * e1);
        // A = I - K Hf.
        let a00 = 1.0 - (g00 * h00 + g01 * h10);
        let a01 = 0.0 - (g00 * h01 + g01 * h11);
        let a10 = 0.0 - (g10 * h00 + g11 * h10);
        let a11 = 1.0 - (g10 * h01 + g11 * h11);
        // (A P) A' + (K R) K' (Joseph form), symmetrised.
        let ap00 = a00 * p00 + a01 * p10;
        let ap01 = a00 * p01 + a01 * p11;
        let ap10 = a10 * p00 + a11 * p10;
        let ap11 = a10 * p01 + a11 * p11;
        let kr00 = g00 * r00 + g01 * r10;
        let kr01 = g00 * r01 + g01 * r11;
        let kr10 = g10 * r00 + g11 * r10;
        let kr11 = g10 * r01 + g11 * r11;
        let e00 = (ap00 * a00 + ap01 * a01) + (kr00 * g00 + kr01 * g01);
        let e01 = (ap00 * a10 + ap01 * a11) + (kr00 * g10 + kr01 * g11);
        let e10 = (ap10 * a00 + ap11 * a01) + (kr10 * g00 + kr11 * g01);
        let e11 = (ap10 * a10 + ap11 * a11) + (kr10 * g10 + kr11 * g11);
        out.cov.m00[l] = (e00 + e00) * 0.5;
        out.cov.m01[l] = (e01 + e10) * 0.5;
        out.cov.m10[l] = (e10 + e01) * 0.5;
        out.cov.m11[l] = (e11 + e11) * 0.5;
    }
    UpdatedLanes {
        landmark: out,
        residual,
        innovation_cov: s,
        ok,
    }
}

/// [`update_landmark_lanes`] for a group of [`GROUP`], on the widest vector unit the CPU has
/// (AVX2 when there is one, chosen at run time): the same bits on each, as every operation
/// is IEEE arithmetic or a square root and none is fused.
#[inline]
pub(crate) fn update_landmark_group(
    x: &[f64; GROUP],
    y: &[f64; GROUP],
    heading: &[f64; GROUP],
    landmarks: &LandmarkLanes<GROUP>,
    z: &Measurement,
    observation_cov: &Matrix2<f64>,
) -> UpdatedLanes<GROUP> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above), all the kernel's target feature needs.
        #[allow(unsafe_code)]
        let out = unsafe { avx2::update(x, y, heading, landmarks, z, observation_cov) };
        return out;
    }
    update_landmark_lanes(x, y, heading, landmarks, z, observation_cov)
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx2 {
    use super::{update_landmark_lanes, LandmarkLanes, UpdatedLanes, GROUP};
    use crate::Measurement;
    use nalgebra::Matrix2;

    /// The kernel compiled with AVX2. Callers check that the CPU has it.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn update(
        x: &[f64; GROUP],
        y: &[f64; GROUP],
        heading: &[f64; GROUP],
        landmarks: &LandmarkLanes<GROUP>,
        z: &Measurement,
        observation_cov: &Matrix2<f64>,
    ) -> UpdatedLanes<GROUP> {
        update_landmark_lanes(x, y, heading, landmarks, z, observation_cov)
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::fastslam::landmark_ekf::update_landmark;
    use crate::models::RangeBearing;
    use crate::rng::mix64;
    use crate::Pose;

    /// Uniform on `[lo, hi)` from a counter (also the proposal kernel's tests' generator).
    pub(in crate::fastslam) fn uniform(state: &mut u64, lo: f64, hi: f64) -> f64 {
        *state = mix64(*state);
        lo + (hi - lo) * ((*state >> 11) as f64 / (1u64 << 53) as f64)
    }

    /// A pose within 50 m of the origin, its heading on both sides of the branch cut.
    pub(in crate::fastslam) fn random_pose(state: &mut u64) -> Pose {
        Pose::new(
            uniform(state, -50.0, 50.0),
            uniform(state, -50.0, 50.0),
            uniform(state, -3.2, 3.2),
        )
    }

    fn bits(m: &Matrix2<f64>) -> [u64; 4] {
        [m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]].map(f64::to_bits)
    }

    /// Every lane has the bits of `update_landmark` on its particle: random poses on both
    /// sides of the bearing's branch cut, landmarks in every direction, covariances from
    /// tiny to large, asymmetric ones (as a caller could pass), a singular innovation, and a
    /// group padded from a short count.
    #[test]
    fn lanes_equal_update_landmark_bit_for_bit() {
        let mut state = 0x5eed_u64;
        let r = Matrix2::new(0.01, 0.0002, 0.0001, 0.0003);
        for case in 0..2000 {
            let mut poses = Vec::new();
            let mut lms = Vec::new();
            for _ in 0..GROUP {
                let pose = random_pose(&mut state);
                let scale = 10f64.powf(uniform(&mut state, -8.0, 1.0));
                let (a, e) = (uniform(&mut state, 0.1, 2.0), uniform(&mut state, 0.1, 2.0));
                let b = uniform(&mut state, -0.09, 0.09);
                let skew = if case % 7 == 0 { 1e-3 * scale } else { 0.0 };
                let cov = Matrix2::new(a * scale, b * scale + skew, b * scale, e * scale);
                let mean = Point::new(
                    pose[0] + uniform(&mut state, -30.0, 30.0),
                    pose[1] + uniform(&mut state, -30.0, 30.0),
                );
                poses.push(pose);
                lms.push(Landmark::new(mean, cov));
            }
            // A singular innovation: no noise and a landmark known exactly.
            let noise = if case == 5 { Matrix2::zeros() } else { r };
            if case == 5 {
                lms[3].cov = Matrix2::zeros();
            }
            let z = Measurement::new(
                uniform(&mut state, 0.5, 40.0),
                uniform(&mut state, -3.2, 3.2),
            );
            let count = if case % 5 == 0 {
                1 + case % GROUP
            } else {
                GROUP
            };
            let lanes = LandmarkLanes::<GROUP>::gather(&lms[..count]);
            let pick = |l: usize| if l < count { l } else { 0 };
            let coord = |k: usize| std::array::from_fn(|l| poses[pick(l)][k]);
            let (x, y, heading) = (coord(0), coord(1), coord(2));
            let out = update_landmark_lanes(&x, &y, &heading, &lanes, &z, &noise);
            // Debug strings tell -0 from 0 and keep NaN equal to NaN.
            assert_eq!(
                format!(
                    "{:?}",
                    update_landmark_group(&x, &y, &heading, &lanes, &z, &noise)
                ),
                format!("{out:?}"),
                "the dispatched kernel has the baseline's bits"
            );
            for l in 0..GROUP {
                let mut lm = lms[pick(l)];
                let scalar = update_landmark(&RangeBearing, &mut lm, &poses[pick(l)], &z, &noise);
                assert_eq!(out.ok[l], scalar.is_some(), "case {case} lane {l}");
                let Some(innovation) = scalar else { continue };
                let ours = out.innovation(l);
                assert_eq!(
                    ours.residual.map(f64::to_bits),
                    innovation.residual.map(f64::to_bits),
                    "case {case} lane {l}"
                );
                assert_eq!(
                    bits(&ours.cov),
                    bits(&innovation.cov),
                    "case {case} lane {l}"
                );
                assert_eq!(
                    out.landmark.mean(l).map(f64::to_bits),
                    lm.mean.map(f64::to_bits),
                    "case {case} lane {l}"
                );
                assert_eq!(
                    bits(&out.landmark.cov.get(l)),
                    bits(&lm.cov),
                    "case {case} lane {l}"
                );
            }
            if case == 5 {
                assert!(!out.ok[3], "the singular innovation is refused");
            }
        }
    }
}
