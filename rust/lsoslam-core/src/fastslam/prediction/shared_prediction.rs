//! FastSLAM 2.0's prediction, done once for all particles.
//!
//! Between two observation updates FastSLAM 2.0 predicts every particle with the same control
//! and no noise (Bailey's `predict` with `SWITCH_PREDICT_NOISE = 0`), and every motion model
//! here is pose-invariant (`pose' = pose (+) delta`, see [`crate::models::BodyMotion`]). So
//! particle `i`, at pose `p_i` with covariance `P_i` when the updates last touched it, is
//! after `k` more steps at
//!
//! `p_i(k) = p_i (+) a_k` and `P_i(k) = F_i P_i F_i' + B_i P_k B_i'`,
//!
//! where `a_k` and `P_k` are the pose and covariance that the same steps give a vehicle that
//! starts at the origin with no uncertainty, `B_i = blockdiag(R(phi_i), 1)` rotates by the
//! particle's heading, and `F_i = [I, R(phi_i) J a_k; 0, 1]` is the product of the steps'
//! pose Jacobians (`J` the 90-degree rotation). This is Bailey's recursion
//! `P = Gv P Gv' + Gu Q Gu'` (and the paper's eq. 14) unrolled: each particle's Jacobians
//! are the origin's rotated by `R(phi_i)`.
//!
//! A step therefore costs O(1) whatever the number of particles: the filter advances `a_k`
//! and `P_k`, and materialises the particles only at the next update. The weighted mean and
//! covariance it reports at each step come from moments of the particles taken when the
//! updates last touched them ([`SegmentMoments`]), also in O(1).

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

use crate::fastslam::heading::Headings;
use crate::fastslam::particle::Particle;
use crate::math::angle::wrap_angle;
use crate::math::gaussian::{cholesky3, symmetrised};
use crate::math::lanes::Lanes;
use crate::models::BodyMotion;
use crate::parallel::chunk_results;
use crate::Pose;
use std::f64::consts::PI;

/// The prediction accumulated since the particles were last materialised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SharedPrediction {
    /// `a_k`: where the steps take a vehicle that starts at the origin (heading wrapped).
    pub offset: Pose,
    /// `P_k`: the covariance they accumulate there from zero (symmetric PSD).
    pub cov: Matrix3<f64>,
    /// Steps accumulated (0: nothing pending).
    pub steps: u64,
}

impl Default for SharedPrediction {
    fn default() -> Self {
        Self {
            offset: Pose::zeros(),
            cov: Matrix3::zeros(),
            steps: 0,
        }
    }
}

impl SharedPrediction {
    /// Whether no step is pending (the particles are up to date).
    pub fn is_empty(&self) -> bool {
        self.steps == 0
    }

    /// One more step with control noise covariance `q`: Bailey's `predict`,
    /// `P = Gv P Gv' + Gu Q Gu'` with the Jacobians at the prior pose, applied at the origin.
    #[inline]
    pub fn advance(&mut self, step: &BodyMotion, q: &Matrix2<f64>) {
        let (s, c) = crate::math::trig::sin_cos(self.offset[2]);
        let jac = step.jacobians(s, c);
        self.cov = symmetrised(
            &(jac.pose * self.cov * jac.pose.transpose()
                + jac.control * q * jac.control.transpose()),
        );
        self.offset = step.apply(&self.offset, s, c);
        self.steps += 1;
    }

    /// The pose and covariance of a particle at `pose` with covariance `cov` once the
    /// pending steps are applied; `sin`, `cos` are those of `pose`'s heading.
    #[inline]
    pub fn apply(
        &self,
        pose: &Pose,
        cov: &Matrix3<f64>,
        sin: f64,
        cos: f64,
    ) -> (Pose, Matrix3<f64>) {
        let a = &self.offset;
        let next = Pose::new(
            pose[0] + cos * a[0] - sin * a[1],
            pose[1] + sin * a[0] + cos * a[1],
            wrap_angle(pose[2] + a[2]),
        );
        let mut out = rotate_cov(&self.cov, sin, cos);
        if *cov != Matrix3::zeros() {
            // F P F' with F = [I, u; 0, 1] and u = R(phi) J a_xy.
            let u = Vector3::new(-(cos * a[1] + sin * a[0]), cos * a[0] - sin * a[1], 0.0);
            let p3 = cov.column(2).into_owned();
            out += cov + u * p3.transpose() + p3 * u.transpose() + u * u.transpose() * cov[(2, 2)];
        }
        (next, symmetrised(&out))
    }
}

impl SharedPrediction {
    /// Applies the pending steps to a particle in place; `trig` is `(sin, cos)` of its heading.
    /// Returns `trig` when the particle's covariance is now the shared one rotated into its
    /// frame (its own was zero), for [`SharedPrior::log_density`].
    #[inline]
    pub fn apply_to(&self, p: &mut Particle, trig: (f64, f64)) -> Option<(f64, f64)> {
        let own_was_zero = p.pose_cov == Matrix3::zeros();
        (p.pose, p.pose_cov) = self.apply(&p.pose, &p.pose_cov, trig.0, trig.1);
        own_was_zero.then_some(trig)
    }

    /// [`SharedPrediction::apply_to`] on each particle of `ps` (at most `L`), `trigs[k]` the
    /// `(sin, cos)` of particle `k`'s heading; returns each one's frame as `apply_to` does.
    /// The particles whose own covariance is zero (every one after a FastSLAM 2.0 update)
    /// take the rotation of the shared covariance across the lanes, written as
    /// `rotate_cov`'s products in nalgebra's order (so with `apply_to`'s bits); any other
    /// goes through `apply_to`.
    pub fn apply_to_group<const L: usize>(
        &self,
        ps: &mut [Particle],
        trigs: &[(f64, f64)],
    ) -> [Option<(f64, f64)>; L] {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above), all the kernel's target feature
            // needs.
            #[allow(unsafe_code)]
            let out = unsafe { avx2::apply_to_group(self, ps, trigs) };
            return out;
        }
        self.apply_to_group_lanes(ps, trigs)
    }

    /// The body of [`SharedPrediction::apply_to_group`], compiled for each instruction set
    /// it dispatches to.
    #[inline(always)]
    fn apply_to_group_lanes<const L: usize>(
        &self,
        ps: &mut [Particle],
        trigs: &[(f64, f64)],
    ) -> [Option<(f64, f64)>; L] {
        let n = ps.len().min(trigs.len()).min(L);
        let mut frames = [None; L];
        if n == 0 {
            return frames;
        }
        let trig = |l: usize| trigs[if l < n { l } else { 0 }];
        let s = Lanes(std::array::from_fn(|l| trig(l).0));
        let c = Lanes(std::array::from_fn(|l| trig(l).1));
        let (zero, one) = (Lanes::splat(0.0), Lanes::splat(1.0));
        let b = [[c, -s, zero], [s, c, zero], [zero, zero, one]];
        let pk = |i: usize, j: usize| Lanes::<L>::splat(self.cov[(i, j)]);
        let mut bp = [[zero; 3]; 3];
        for (i, row) in bp.iter_mut().enumerate() {
            for (j, e) in row.iter_mut().enumerate() {
                *e = (b[i][0] * pk(0, j) + b[i][1] * pk(1, j)) + b[i][2] * pk(2, j);
            }
        }
        let mut rotated = [[zero; 3]; 3];
        for (i, row) in rotated.iter_mut().enumerate() {
            for (j, e) in row.iter_mut().enumerate() {
                *e = (bp[i][0] * b[j][0] + bp[i][1] * b[j][1]) + bp[i][2] * b[j][2];
            }
        }
        let half = Lanes::splat(0.5);
        let mut symmetric = [[zero; 3]; 3];
        for (i, row) in symmetric.iter_mut().enumerate() {
            for (j, e) in row.iter_mut().enumerate() {
                *e = (rotated[i][j] + rotated[j][i]) * half;
            }
        }
        let a = &self.offset;
        for (l, p) in ps.iter_mut().enumerate().take(n) {
            if p.pose_cov != Matrix3::zeros() {
                frames[l] = self.apply_to(p, trigs[l]);
                continue;
            }
            let (sin, cos) = trigs[l];
            p.pose = Pose::new(
                p.pose[0] + cos * a[0] - sin * a[1],
                p.pose[1] + sin * a[0] + cos * a[1],
                wrap_angle(p.pose[2] + a[2]),
            );
            p.pose_cov = Matrix3::from_fn(|i, j| symmetric[i][j].0[l]);
            frames[l] = Some(trigs[l]);
        }
        frames
    }
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx2 {
    use super::{Particle, SharedPrediction};

    /// [`SharedPrediction::apply_to_group`] compiled with AVX2 (the same bits: IEEE
    /// operations, none fused). Callers check that the CPU has it.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn apply_to_group<const L: usize>(
        prediction: &SharedPrediction,
        ps: &mut [Particle],
        trigs: &[(f64, f64)],
    ) -> [Option<(f64, f64)>; L] {
        prediction.apply_to_group_lanes(ps, trigs)
    }
}

/// The motion prior's density for the particles whose whole covariance is the shared one,
/// `P_i = B_i P_k B_i'` (their own was zero when the steps began, as an update that samples
/// a pose leaves it; `apply_to` checks).
/// Then `log det P_i = log det P_k` and `d' P_i^-1 d = (B_i' d)' P_k^-1 (B_i' d)`: one
/// Cholesky factor and one logarithm per update instead of one per particle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SharedPrior {
    chol: Matrix3<f64>,
    log_norm: f64,
}

impl SharedPrior {
    /// The prior of `prediction`, or `None` when its covariance is not positive definite
    /// (a single step gives rank 2; those particles use the general density).
    pub fn new(prediction: &SharedPrediction) -> Option<Self> {
        let chol = cholesky3(&prediction.cov)?;
        let log_det = 2.0 * (chol[(0, 0)] * chol[(1, 1)] * chol[(2, 2)]).ln();
        log_det.is_finite().then(|| Self {
            chol,
            log_norm: -0.5 * (3.0 * (2.0 * PI).ln() + log_det),
        })
    }

    /// `log N(d; 0, B P_k B')` for a pose difference `d`, with `B` the rotation by the
    /// heading whose `(sin, cos)` is `trig`.
    #[inline]
    pub fn log_density(&self, d: &Vector3<f64>, trig: (f64, f64)) -> f64 {
        let (s, c) = trig;
        let e = [c * d[0] + s * d[1], c * d[1] - s * d[0], d[2]];
        let l = &self.chol;
        let y0 = e[0] / l[(0, 0)];
        let y1 = (e[1] - l[(1, 0)] * y0) / l[(1, 1)];
        let y2 = (e[2] - l[(2, 0)] * y0 - l[(2, 1)] * y1) / l[(2, 2)];
        -0.5 * (y0 * y0 + y1 * y1 + y2 * y2) + self.log_norm
    }
}

/// `B P B'` with `B = blockdiag(R(phi), 1)`.
#[inline]
fn rotate_cov(p: &Matrix3<f64>, sin: f64, cos: f64) -> Matrix3<f64> {
    #[rustfmt::skip]
    let b = Matrix3::new(
        cos, -sin, 0.0,
        sin,  cos, 0.0,
        0.0,  0.0, 1.0,
    );
    b * p * b.transpose()
}

/// Weighted moments of the particles as the updates left them, from which the weighted mean
/// pose and its covariance after any pending prediction follow in O(1).
///
/// With `e_i` the particle's offset from the weighted mean position, `alpha_i`, `beta_i` its
/// heading's cosine and sine less their weighted means `C`, `S`, and `h_i` its heading less
/// the circular mean `atan2(S, C)` (wrapped), a particle's offset from the mean after the
/// pending prediction `a` is `[e_i + alpha_i a + beta_i J a, h_i]`: every term of the
/// covariance is a weighted sum of products of these, taken once. The sums are centred, so
/// nothing cancels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentMoments {
    mean_xy: Vector2<f64>,
    mean_cos: f64,
    mean_sin: f64,
    mean_heading: f64,
    ee: Matrix2<f64>,
    alpha_e: Vector2<f64>,
    beta_e: Vector2<f64>,
    alpha2: f64,
    alpha_beta: f64,
    beta2: f64,
    h_e: Vector2<f64>,
    alpha_h: f64,
    beta_h: f64,
    h2: f64,
    // For the weighted mean of the particles' own covariances.
    cos2: f64,
    cos_sin: f64,
    sin2: f64,
    cov: Matrix3<f64>,
    cos_p3: Vector3<f64>,
    sin_p3: Vector3<f64>,
    p33_cos2: f64,
    p33_cos_sin: f64,
    p33_sin2: f64,
}

impl SegmentMoments {
    /// The moments of `particles` under normalised `weights`, with the particles' heading
    /// trigonometry from `headings`. Sums run over fixed chunks of particles,
    /// combined in order, on the pool when `parallel`: the same bits on any thread count.
    pub fn new(
        particles: &[Particle],
        weights: &[f64],
        headings: &Headings,
        pool: Option<&rayon::ThreadPool>,
        parallel: bool,
    ) -> Self {
        let n = particles.len();
        let firsts = chunk_results(pool, parallel, n, |range| {
            let (mut xy, mut c_sum, mut s_sum) = (Vector2::zeros(), 0.0, 0.0);
            for i in range {
                let (w, (s, c)) = (weights[i], headings.sin_cos(i, &particles[i].pose));
                xy += Vector2::new(particles[i].pose[0], particles[i].pose[1]) * w;
                c_sum += w * c;
                s_sum += w * s;
            }
            (xy, c_sum, s_sum)
        });
        let (mut mean_xy, mut mean_cos, mut mean_sin) = (Vector2::zeros(), 0.0, 0.0);
        for (xy, c, s) in firsts {
            mean_xy += xy;
            mean_cos += c;
            mean_sin += s;
        }
        let mean_heading = crate::math::trig::atan2(mean_sin, mean_cos);
        let empty = Self {
            mean_xy,
            mean_cos,
            mean_sin,
            mean_heading,
            ee: Matrix2::zeros(),
            alpha_e: Vector2::zeros(),
            beta_e: Vector2::zeros(),
            alpha2: 0.0,
            alpha_beta: 0.0,
            beta2: 0.0,
            h_e: Vector2::zeros(),
            alpha_h: 0.0,
            beta_h: 0.0,
            h2: 0.0,
            cos2: 0.0,
            cos_sin: 0.0,
            sin2: 0.0,
            cov: Matrix3::zeros(),
            cos_p3: Vector3::zeros(),
            sin_p3: Vector3::zeros(),
            p33_cos2: 0.0,
            p33_cos_sin: 0.0,
            p33_sin2: 0.0,
        };
        let parts = chunk_results(pool, parallel, n, |range| {
            let mut m = empty;
            for i in range {
                let p = &particles[i];
                let (w, (s, c)) = (weights[i], headings.sin_cos(i, &p.pose));
                m.accumulate(p, w, s, c);
            }
            m
        });
        let mut m = empty;
        for part in &parts {
            m.add(part);
        }
        m
    }

    /// Adds one particle's centred products (the means are already set).
    #[inline]
    fn accumulate(&mut self, p: &Particle, w: f64, s: f64, c: f64) {
        let e = Vector2::new(p.pose[0], p.pose[1]) - self.mean_xy;
        let (alpha, beta) = (c - self.mean_cos, s - self.mean_sin);
        let h = wrap_angle(p.pose[2] - self.mean_heading);
        self.ee += e * e.transpose() * w;
        self.alpha_e += e * (w * alpha);
        self.beta_e += e * (w * beta);
        self.alpha2 += w * alpha * alpha;
        self.alpha_beta += w * alpha * beta;
        self.beta2 += w * beta * beta;
        self.h_e += e * (w * h);
        self.alpha_h += w * alpha * h;
        self.beta_h += w * beta * h;
        self.h2 += w * h * h;
        self.cos2 += w * c * c;
        self.cos_sin += w * c * s;
        self.sin2 += w * s * s;
        if p.pose_cov != Matrix3::zeros() {
            let p3 = p.pose_cov.column(2).into_owned();
            let p33 = p.pose_cov[(2, 2)];
            self.cov += p.pose_cov * w;
            self.cos_p3 += p3 * (w * c);
            self.sin_p3 += p3 * (w * s);
            self.p33_cos2 += w * p33 * c * c;
            self.p33_cos_sin += w * p33 * c * s;
            self.p33_sin2 += w * p33 * s * s;
        }
    }

    /// Adds another chunk's sums (means are shared, not added).
    fn add(&mut self, o: &Self) {
        self.ee += o.ee;
        self.alpha_e += o.alpha_e;
        self.beta_e += o.beta_e;
        self.alpha2 += o.alpha2;
        self.alpha_beta += o.alpha_beta;
        self.beta2 += o.beta2;
        self.h_e += o.h_e;
        self.alpha_h += o.alpha_h;
        self.beta_h += o.beta_h;
        self.h2 += o.h2;
        self.cos2 += o.cos2;
        self.cos_sin += o.cos_sin;
        self.sin2 += o.sin2;
        self.cov += o.cov;
        self.cos_p3 += o.cos_p3;
        self.sin_p3 += o.sin_p3;
        self.p33_cos2 += o.p33_cos2;
        self.p33_cos_sin += o.p33_cos_sin;
        self.p33_sin2 += o.p33_sin2;
    }

    /// The weighted mean pose (circular mean heading) and the covariance
    /// `sum w_i (P_i + d_i d_i')` after `pending`.
    pub fn estimate(&self, pending: &SharedPrediction) -> (Pose, Matrix3<f64>) {
        let a3 = &pending.offset;
        let a = Vector2::new(a3[0], a3[1]);
        let ja = Vector2::new(-a3[1], a3[0]);
        let xy = self.mean_xy + a * self.mean_cos + ja * self.mean_sin;
        let mean = Pose::new(xy[0], xy[1], wrap_angle(self.mean_heading + a3[2]));

        // The particles' spread.
        let sym = |u: &Vector2<f64>, v: &Vector2<f64>| u * v.transpose() + v * u.transpose();
        let spread_xy = self.ee
            + sym(&self.alpha_e, &a)
            + sym(&self.beta_e, &ja)
            + a * a.transpose() * self.alpha2
            + sym(&a, &ja) * self.alpha_beta
            + ja * ja.transpose() * self.beta2;
        let spread_xh = self.h_e + a * self.alpha_h + ja * self.beta_h;

        // Their own covariances: the shared one rotated into each particle's frame ...
        let pk = &pending.cov;
        let pa = pk.fixed_view::<2, 2>(0, 0).into_owned();
        let pb = Vector2::new(pk[(0, 2)], pk[(1, 2)]);
        let j = Matrix2::new(0.0, -1.0, 1.0, 0.0);
        let own_xy = pa * self.cos2
            + (j * pa + pa * j.transpose()) * self.cos_sin
            + j * pa * j.transpose() * self.sin2;
        let own_xh = pb * self.mean_cos + j * pb * self.mean_sin;

        let mut cov = Matrix3::zeros();
        cov.fixed_view_mut::<2, 2>(0, 0)
            .copy_from(&(spread_xy + own_xy));
        let xh = spread_xh + own_xh;
        cov[(0, 2)] = xh[0];
        cov[(1, 2)] = xh[1];
        cov[(2, 0)] = xh[0];
        cov[(2, 1)] = xh[1];
        cov[(2, 2)] = self.h2 + pk[(2, 2)];

        // ... and each particle's covariance when the updates left it, carried by F_i.
        if self.cov != Matrix3::zeros() {
            let t = Vector3::new(-a3[1], a3[0], 0.0);
            let jt = Vector3::new(-a3[0], -a3[1], 0.0);
            let sym3 = |u: &Vector3<f64>, v: &Vector3<f64>| u * v.transpose() + v * u.transpose();
            cov += self.cov
                + sym3(&t, &self.cos_p3)
                + sym3(&jt, &self.sin_p3)
                + t * t.transpose() * self.p33_cos2
                + sym3(&t, &jt) * self.p33_cos_sin
                + jt * jt.transpose() * self.p33_sin2;
        }
        (mean, symmetrised(&cov))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::{Bicycle, MotionModel};
    use crate::Control;
    use approx::assert_relative_eq;

    /// `apply_to_group` gives each particle `apply_to`'s bits and frame: zero and nonzero
    /// own covariances, headings in every quadrant, a short group.
    #[test]
    fn group_equals_apply_to_bit_for_bit() {
        let model = Bicycle::new(4.0).unwrap_or_else(|e| panic!("{e}"));
        let mut pending = SharedPrediction::default();
        let q = Matrix2::new(0.09, 0.0, 0.0, 0.003);
        for k in 0..9 {
            let step = model.body_motion(&Control::new(3.0, 0.3 - 0.07 * f64::from(k)), 0.025);
            pending.advance(&step, &q);
        }
        for n in [8, 5] {
            let mut one = particles();
            one.extend(particles().into_iter().take(1));
            one.truncate(n);
            let trigs: Vec<(f64, f64)> = one.iter().map(|p| p.pose[2].sin_cos()).collect();
            let mut group = one.clone();
            let frames: Vec<_> = one
                .iter_mut()
                .zip(&trigs)
                .map(|(p, t)| pending.apply_to(p, *t))
                .collect();
            let mut baseline = group.clone();
            let grouped = pending.apply_to_group::<8>(&mut group, &trigs);
            let base = pending.apply_to_group_lanes::<8>(&mut baseline, &trigs);
            assert_eq!(
                format!("{grouped:?} {group:?}"),
                format!("{base:?} {baseline:?}")
            );
            assert_eq!(format!("{:?}", &grouped[..n]), format!("{frames:?}"));
            assert_eq!(format!("{group:?}"), format!("{one:?}"));
            assert!(frames.iter().any(Option::is_none) && frames.iter().any(Option::is_some));
        }
    }

    fn particles() -> Vec<Particle> {
        (0..7)
            .map(|i| {
                let f = f64::from(i);
                let mut p = Particle::new(Pose::new(0.3 * f - 1.0, 0.1 * f * f, 2.9 - 0.9 * f));
                if i % 3 == 0 {
                    p.pose_cov =
                        Matrix3::new(0.2, 0.01, 0.003, 0.01, 0.1, -0.002, 0.003, -0.002, 0.004)
                            * (1.0 + f);
                }
                p
            })
            .collect()
    }

    /// The particles predicted one by one (the textbook recursion).
    fn one_by_one(
        model: &Bicycle,
        ps: &mut [Particle],
        steps: &[(Control, f64)],
        q: &Matrix2<f64>,
    ) {
        for p in ps {
            for (u, dt) in steps {
                let (next, jac) = model.predict_with_jacobians(&p.pose, u, *dt);
                p.pose_cov = jac.pose * p.pose_cov * jac.pose.transpose()
                    + jac.control * q * jac.control.transpose();
                p.pose = next;
            }
        }
    }

    #[test]
    fn shared_prediction_equals_predicting_each_particle() -> crate::Result<()> {
        let model = Bicycle::new(4.0)?;
        let q = Matrix2::new(0.09, 0.0, 0.0, 0.0007);
        let steps: Vec<(Control, f64)> = (0..40)
            .map(|k| (Control::new(3.0, 0.4 - 0.02 * f64::from(k)), 0.025))
            .collect();
        let start = particles();
        let mut direct = start.clone();
        one_by_one(&model, &mut direct, &steps, &q);
        let mut shared = SharedPrediction::default();
        for (u, dt) in &steps {
            shared.advance(&model.body_motion(u, *dt), &q);
        }
        assert_eq!(shared.steps, 40);
        for (p, d) in start.iter().zip(&direct) {
            let (s, c) = p.pose[2].sin_cos();
            let (pose, cov) = shared.apply(&p.pose, &p.pose_cov, s, c);
            assert_relative_eq!(pose[0], d.pose[0], epsilon = 1e-12);
            assert_relative_eq!(pose[1], d.pose[1], epsilon = 1e-12);
            assert_relative_eq!(wrap_angle(pose[2] - d.pose[2]), 0.0, epsilon = 1e-12);
            assert_relative_eq!(cov, d.pose_cov, epsilon = 1e-12);
        }
        Ok(())
    }

    #[test]
    fn the_shared_prior_is_each_particles_own_density() -> crate::Result<()> {
        let model = Bicycle::new(4.0)?;
        let q = Matrix2::new(0.09, 0.0, 0.0, 0.0007);
        let mut shared = SharedPrediction::default();
        // Nothing predicted: no density to share.
        assert!(SharedPrior::new(&shared).is_none());
        for k in 0..8 {
            let u = Control::new(3.0, 0.2 - 0.05 * f64::from(k));
            shared.advance(&model.body_motion(&u, 0.025), &q);
        }
        let prior = SharedPrior::new(&shared).ok_or(crate::Error::param("cov", "pd", 0))?;
        for mut p in particles() {
            p.pose_cov = Matrix3::zeros();
            let trig = crate::math::trig::sin_cos(p.pose[2]);
            let frame = shared.apply_to(&mut p, trig);
            assert_eq!(frame, Some(trig));
            let d = Vector3::new(0.03, -0.02, 0.004);
            assert_relative_eq!(
                prior.log_density(&d, trig),
                crate::math::gaussian::log_density3(&d, &p.pose_cov),
                max_relative = 1e-11
            );
            // A particle with its own covariance is not the shared case.
            assert_eq!(shared.apply_to(&mut p, trig), None);
        }
        Ok(())
    }

    #[test]
    fn moments_give_the_weighted_mean_and_covariance() -> crate::Result<()> {
        let model = Bicycle::new(4.0)?;
        let q = Matrix2::new(0.09, 0.0, 0.0, 0.0007);
        let steps: Vec<(Control, f64)> =
            (0..25).map(|_| (Control::new(3.0, -0.3), 0.025)).collect();
        let start = particles();
        let raw = [3.0, 1.0, 0.5, 2.0, 0.1, 1.5, 0.9];
        let total: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / total).collect();
        let moments = SegmentMoments::new(&start, &weights, &Headings::default(), None, false);
        let mut shared = SharedPrediction::default();
        let mut direct = start.clone();
        for k in 0..=steps.len() {
            if k > 0 {
                shared.advance(&model.body_motion(&steps[k - 1].0, steps[k - 1].1), &q);
                one_by_one(&model, &mut direct, &steps[k - 1..k], &q);
            }
            let (mean, cov) = moments.estimate(&shared);
            // The definition, particle by particle.
            let (mut x, mut y, mut s, mut c) = (0.0, 0.0, 0.0, 0.0);
            for (p, &w) in direct.iter().zip(&weights) {
                x += w * p.pose[0];
                y += w * p.pose[1];
                s += w * p.pose[2].sin();
                c += w * p.pose[2].cos();
            }
            let heading = s.atan2(c);
            let mut expected = Matrix3::zeros();
            for (p, &w) in direct.iter().zip(&weights) {
                let d = Vector3::new(
                    p.pose[0] - x,
                    p.pose[1] - y,
                    wrap_angle(p.pose[2] - heading),
                );
                expected += (p.pose_cov + d * d.transpose()) * w;
            }
            assert_relative_eq!(mean[0], x, epsilon = 1e-12);
            assert_relative_eq!(mean[1], y, epsilon = 1e-12);
            assert_relative_eq!(wrap_angle(mean[2] - heading), 0.0, epsilon = 1e-12);
            assert_relative_eq!(cov, expected, epsilon = 1e-11);
        }
        Ok(())
    }
}
