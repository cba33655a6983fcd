//! The FastSLAM 2.0 proposal's EKF step ([`landmark_ekf::update_pose_proposal`]) for
//! [`GROUP`] particles at once, as structure of arrays: one measurement of one landmark
//! folded into each particle's pose mean and covariance, against that particle's estimate of
//! the landmark.
//!
//! Invariant (tested): a lane's results have the bits of
//! [`landmark_ekf::update_pose_proposal`] on its particle: the same operations in the same
//! order (nalgebra's small products sum `a_i0 b_0j + a_i1 b_1j (+ a_i2 b_2j)` left to right,
//! including the terms with the Jacobian's constant 0 and -1, which IEEE arithmetic does not
//! let one drop), the 2x2 inverse refused only when `det == 0` (the lane then keeps its pose
//! and covariance, as the scalar step does), and `joseph3`'s lower triangle mirrored.
//!
//! [`landmark_ekf::update_pose_proposal`]: super::landmark_ekf::update_pose_proposal

// Lane loops index several arrays by the lane: the form the compiler vectorises.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Matrix2, Matrix3, Vector2};

use super::landmark_ekf::Innovation;
use super::landmark_lanes::{LandmarkLanes, GROUP};
use crate::math::angle::wrap_angle_lanes;
use crate::math::lanes::Lanes;
use crate::math::trig::atan2_lanes;
use crate::{Measurement, Pose};

/// `L` pose means and covariances, one per lane: `mean[k][l]`, `cov[i][j][l]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PoseLanes<const L: usize> {
    pub mean: [[f64; L]; 3],
    pub cov: [[[f64; L]; 3]; 3],
}

impl<const L: usize> PoseLanes<L> {
    /// The poses `lanes(l)` for `l < count`; the lanes from `count` on repeat lane 0.
    pub fn gather(count: usize, lanes: impl Fn(usize) -> (Pose, Matrix3<f64>)) -> Self {
        let mut out = Self {
            mean: [[0.0; L]; 3],
            cov: [[[0.0; L]; 3]; 3],
        };
        for l in 0..L {
            let (mean, cov) = lanes(if l < count { l } else { 0 });
            for i in 0..3 {
                out.mean[i][l] = mean[i];
                for j in 0..3 {
                    out.cov[i][j][l] = cov[(i, j)];
                }
            }
        }
        out
    }

    /// Lane `l`'s mean and covariance.
    pub fn get(&self, l: usize) -> (Pose, Matrix3<f64>) {
        let c = |i: usize, j: usize| self.cov[i][j][l];
        (
            Pose::new(self.mean[0][l], self.mean[1][l], self.mean[2][l]),
            Matrix3::new(
                c(0, 0),
                c(0, 1),
                c(0, 2),
                c(1, 0),
                c(1, 1),
                c(1, 2),
                c(2, 0),
                c(2, 1),
                c(2, 2),
            ),
        )
    }
}

/// One proposal step's outcome per lane: whether it was taken, and its innovation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct StepLanes<const L: usize> {
    pub ok: [bool; L],
    pub residual: [[f64; L]; 2],
    /// The innovation covariance `Hv Pv Hv' + Sf`, symmetrised: `[s00, s01, s10, s11]`.
    pub cov: [[f64; L]; 4],
}

impl<const L: usize> StepLanes<L> {
    /// Lane `l`'s innovation, as `update_pose_proposal` returns it.
    pub fn innovation(&self, l: usize) -> Innovation {
        let c = &self.cov;
        Innovation {
            residual: Vector2::new(self.residual[0][l], self.residual[1][l]),
            cov: Matrix2::new(c[0][l], c[1][l], c[2][l], c[3][l]),
        }
    }
}

/// [`super::landmark_ekf::update_pose_proposal`] with the range-bearing sensor for each lane:
/// `poses` lane `l` updated in place by the measurement `z` of `landmarks` lane `l`.
#[inline(always)]
pub(crate) fn pose_proposal_lanes<const L: usize>(
    poses: &mut PoseLanes<L>,
    landmarks: &LandmarkLanes<L>,
    z: &Measurement,
    observation_cov: &Matrix2<f64>,
) -> StepLanes<L> {
    let splat = Lanes::<L>::splat;
    let r = |i: usize, j: usize| splat(observation_cov[(i, j)]);
    let [x, y, heading] = poses.mean.map(Lanes);
    let p = poses.cov.map(|row| row.map(Lanes));
    let dx = Lanes(landmarks.mx) - x;
    let dy = Lanes(landmarks.my) - y;
    let direction = Lanes(atan2_lanes(dy.0, dx.0));
    let predicted_bearing = Lanes(wrap_angle_lanes((direction - heading).0));
    // Hf = [[c, s], [-s / d, c / d]] and Hv = [[-c, -s, 0], [s / d, -c / d, -1]].
    let d = (dx * dx + dy * dy).sqrt();
    let inv_d = splat(1.0) / d;
    let (cs, sn) = (dx * inv_d, dy * inv_d);
    let h = [[cs, sn], [-sn * inv_d, cs * inv_d]];
    let v = [
        [-h[0][0], -h[0][1], splat(0.0)],
        [-h[1][0], -h[1][1], splat(-1.0)],
    ];
    // Sf = (Hf Pf) Hf' + R.
    let c = &landmarks.cov;
    let cm = [[Lanes(c.m00), Lanes(c.m01)], [Lanes(c.m10), Lanes(c.m11)]];
    let hc = entries::<L, 2, 2>(|i, j| h[i][0] * cm[0][j] + h[i][1] * cm[1][j]);
    let f = entries::<L, 2, 2>(|i, j| (hc[i][0] * h[j][0] + hc[i][1] * h[j][1]) + r(i, j));
    // Pv Hv' (3x2).
    let pt = entries::<L, 3, 2>(|i, j| (p[i][0] * v[j][0] + p[i][1] * v[j][1]) + p[i][2] * v[j][2]);
    // S = Hv (Pv Hv') + Sf, symmetrised; its inverse; the gain K = Pv Hv' S^-1.
    let m = entries::<L, 2, 2>(|i, j| {
        ((v[i][0] * pt[0][j] + v[i][1] * pt[1][j]) + v[i][2] * pt[2][j]) + f[i][j]
    });
    let half = splat(0.5);
    let s = [
        [(m[0][0] + m[0][0]) * half, (m[0][1] + m[1][0]) * half],
        [(m[1][0] + m[0][1]) * half, (m[1][1] + m[1][1]) * half],
    ];
    let det = s[0][0] * s[1][1] - s[1][0] * s[0][1];
    let inv = [
        [s[1][1] / det, -s[0][1] / det],
        [-s[1][0] / det, s[0][0] / det],
    ];
    let k = entries::<L, 3, 2>(|i, j| pt[i][0] * inv[0][j] + pt[i][1] * inv[1][j]);
    let residual = splat(z[0]) - d;
    let bearing_residual = Lanes(wrap_angle_lanes((splat(z[1]) - predicted_bearing).0));
    let step = entries::<L, 3, 1>(|i, _| k[i][0] * residual + k[i][1] * bearing_residual);
    let step = [step[0][0], step[1][0], step[2][0]];
    let turned = Lanes(wrap_angle_lanes((heading + step[2]).0));
    // joseph3: A = I - K Hv, (A P) A' + (K Sf) K' on the lower triangle, mirrored.
    let a = entries::<L, 3, 3>(|i, j| {
        splat(if i == j { 1.0 } else { 0.0 }) - (k[i][0] * v[0][j] + k[i][1] * v[1][j])
    });
    let ap = entries::<L, 3, 3>(|i, j| (a[i][0] * p[0][j] + a[i][1] * p[1][j]) + a[i][2] * p[2][j]);
    let kr = entries::<L, 3, 2>(|i, j| k[i][0] * f[0][j] + k[i][1] * f[1][j]);
    let mut cov = p;
    for i in 0..3 {
        for j in 0..=i {
            let e = ap[i][0] * a[j][0]
                + ap[i][1] * a[j][1]
                + ap[i][2] * a[j][2]
                + kr[i][0] * k[j][0]
                + kr[i][1] * k[j][1];
            cov[i][j] = e;
            cov[j][i] = e;
        }
    }
    // Where S is singular the scalar step returns before changing anything.
    let mut ok = [false; L];
    for l in 0..L {
        ok[l] = det.0[l] != 0.0;
        if ok[l] {
            poses.mean[0][l] = (x + step[0]).0[l];
            poses.mean[1][l] = (y + step[1]).0[l];
            poses.mean[2][l] = turned.0[l];
            for i in 0..3 {
                for j in 0..3 {
                    poses.cov[i][j][l] = cov[i][j].0[l];
                }
            }
        }
    }
    StepLanes {
        ok,
        residual: [residual.0, bearing_residual.0],
        cov: [s[0][0].0, s[0][1].0, s[1][0].0, s[1][1].0],
    }
}

/// The `R x C` matrix of lanes with entries `f(i, j)`, written out entry by entry (no loop
/// left for the optimiser to unroll).
#[inline(always)]
fn entries<const L: usize, const R: usize, const C: usize>(
    f: impl Fn(usize, usize) -> Lanes<L>,
) -> [[Lanes<L>; C]; R] {
    let mut out = [[Lanes::splat(0.0); C]; R];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, e) in row.iter_mut().enumerate() {
            *e = f(i, j);
        }
    }
    out
}

/// Every step of a proposal for a group: `poses` updated in place by each measurement
/// `measurements[k]` of `landmarks[k]` in turn, on the widest vector unit the CPU has (AVX2
/// when there is one, chosen at run time; the same bits on each). Each step's outcome goes
/// into `steps`, cleared first (the caller keeps one vector from group to group).
pub(crate) fn pose_proposal_group(
    poses: &mut PoseLanes<GROUP>,
    landmarks: &[LandmarkLanes<GROUP>],
    measurements: &[Measurement],
    observation_cov: &Matrix2<f64>,
    steps: &mut Vec<StepLanes<GROUP>>,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above), all the kernel's target feature needs.
        #[allow(unsafe_code)]
        unsafe {
            avx2::proposal(poses, landmarks, measurements, observation_cov, steps)
        };
        return;
    }
    proposal_steps(poses, landmarks, measurements, observation_cov, steps)
}

/// The steps of [`pose_proposal_group`] into `steps`, cleared first.
#[inline(always)]
fn proposal_steps(
    poses: &mut PoseLanes<GROUP>,
    landmarks: &[LandmarkLanes<GROUP>],
    measurements: &[Measurement],
    observation_cov: &Matrix2<f64>,
    steps: &mut Vec<StepLanes<GROUP>>,
) {
    // A loop rather than an iterator's `collect`: the kernel is inlined here, so it is
    // compiled with this function's target features (a `collect` would compile it inside the
    // standard library's generic code, on the baseline instruction set).
    steps.clear();
    for (lm, z) in landmarks.iter().zip(measurements) {
        steps.push(pose_proposal_lanes(poses, lm, z, observation_cov));
    }
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx2 {
    use super::{proposal_steps, LandmarkLanes, PoseLanes, StepLanes, GROUP};
    use crate::Measurement;
    use nalgebra::Matrix2;

    /// The steps compiled with AVX2. Callers check that the CPU has it.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn proposal(
        poses: &mut PoseLanes<GROUP>,
        landmarks: &[LandmarkLanes<GROUP>],
        measurements: &[Measurement],
        observation_cov: &Matrix2<f64>,
        steps: &mut Vec<StepLanes<GROUP>>,
    ) {
        proposal_steps(poses, landmarks, measurements, observation_cov, steps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fastslam::landmark_ekf::{update_pose_proposal, Landmark};
    use crate::fastslam::landmark_lanes::tests::{random_pose, uniform};
    use crate::models::RangeBearing;
    use crate::Point;

    /// Every lane has the bits of `update_pose_proposal` on its particle through a sequence
    /// of steps: random poses across the branch cut, covariances of rank 2 (one prediction),
    /// full rank and zero (just sampled), landmarks in every direction, a singular step, and
    /// short groups; and the dispatched kernel has the baseline's bits.
    #[test]
    fn lanes_equal_update_pose_proposal_bit_for_bit() {
        let mut state = 0xfeed_u64;
        let r = Matrix2::new(0.01, 0.0002, 0.0001, 0.0003);
        for case in 0..600 {
            let count = if case % 4 == 0 {
                1 + case % GROUP
            } else {
                GROUP
            };
            let mut poses = Vec::new();
            for _ in 0..GROUP {
                let pose = random_pose(&mut state);
                let g = Vector2::new(
                    uniform(&mut state, -1.0, 1.0),
                    uniform(&mut state, -1.0, 1.0),
                );
                let q = 10f64.powf(uniform(&mut state, -6.0, -1.0));
                let mut cov = match case % 3 {
                    0 => Matrix3::zeros(),
                    1 => {
                        let b = nalgebra::Vector3::new(g[0], g[1], 0.3);
                        b * b.transpose() * q + Matrix3::from_diagonal_element(q * 1e-3)
                    }
                    _ => {
                        let b = nalgebra::Matrix3x2::new(g[0], 0.1, g[1], -0.2, 0.0, 1.0);
                        b * b.transpose() * q
                    }
                };
                cov[(0, 1)] += if case % 11 == 0 { 1e-9 } else { 0.0 };
                poses.push((pose, cov));
            }
            let steps = 1 + case % 4;
            let mut marks = Vec::new();
            let mut zs = Vec::new();
            for k in 0..steps {
                let lms: Vec<Landmark> = (0..GROUP)
                    .map(|l| {
                        let mut lm = Landmark::new(
                            Point::new(
                                poses[l].0[0] + uniform(&mut state, -30.0, 30.0),
                                poses[l].0[1] + uniform(&mut state, -30.0, 30.0),
                            ),
                            Matrix2::new(0.05, 0.01, 0.01, 0.08) * uniform(&mut state, 0.01, 3.0),
                        );
                        if case == 6 && k == 0 && l == 2 {
                            lm.cov = Matrix2::zeros();
                        }
                        lm
                    })
                    .collect();
                marks.push(lms);
                zs.push(Measurement::new(
                    uniform(&mut state, 0.5, 40.0),
                    uniform(&mut state, -3.2, 3.2),
                ));
            }
            // Case 6: no noise, an exact landmark and no pose uncertainty: S = 0.
            let noise = if case == 6 { Matrix2::zeros() } else { r };
            let lanes: Vec<LandmarkLanes<GROUP>> = marks
                .iter()
                .map(|lms| LandmarkLanes::gather(&lms[..count]))
                .collect();
            let mut group = PoseLanes::<GROUP>::gather(count, |l| poses[l]);
            let mut baseline = group;
            // Both vectors start with stale steps: each call clears what it is given.
            let stale = StepLanes {
                ok: [true; GROUP],
                residual: [[9.0; GROUP]; 2],
                cov: [[9.0; GROUP]; 4],
            };
            let (mut outcomes, mut expected) = (vec![stale; 3], vec![stale; 2]);
            pose_proposal_group(&mut group, &lanes, &zs, &noise, &mut outcomes);
            proposal_steps(&mut baseline, &lanes, &zs, &noise, &mut expected);
            assert_eq!(outcomes.len(), steps);
            assert_eq!(format!("{outcomes:?}"), format!("{expected:?}"));
            assert_eq!(format!("{group:?}"), format!("{baseline:?}"));
            for l in 0..count {
                let (mut mean, mut cov) = poses[l];
                for k in 0..steps {
                    let scalar = update_pose_proposal(
                        &RangeBearing,
                        &mut mean,
                        &mut cov,
                        &marks[k][l],
                        &zs[k],
                        &noise,
                    );
                    assert_eq!(
                        outcomes[k].ok[l],
                        scalar.is_some(),
                        "case {case} step {k} lane {l}"
                    );
                    if let Some(innovation) = scalar {
                        let ours = outcomes[k].innovation(l);
                        assert_eq!(
                            format!("{ours:?}"),
                            format!("{innovation:?}"),
                            "case {case}"
                        );
                    }
                }
                let (m, c) = group.get(l);
                assert_eq!(
                    format!("{m:?} {c:?}"),
                    format!("{mean:?} {cov:?}"),
                    "case {case} lane {l}"
                );
            }
            if case == 6 {
                assert!(!outcomes[0].ok[2], "the singular step is refused");
            }
        }
    }
}
