//! FastSLAM 1.0's prediction: every particle through a run of control steps, each drawing
//! its own noisy control, with the estimate of each step accumulated on the way.
//!
//! Between two observation updates every FastSLAM 1.0 particle moves on its own (its noisy
//! controls come from its own keyed stream), so a run of steps is done particle by particle,
//! in fixed chunks of particles, in parallel: one fork per run of steps instead of one per
//! step. Each step's estimate is accumulated as [`PoseMoments`] about a reference pose
//! (particle 0's pose at that step, computed first), per chunk, and the chunks are combined
//! in order: the same bits on any number of threads, and the same as one step at a time.

use nalgebra::{Matrix3, Vector2};
use rand::RngExt;
use rand_distr::StandardNormal;

use super::pose_moments::PoseMoments;
use crate::fastslam::filter::ParticleFilter;
use crate::fastslam::heading::Heading;
use crate::fastslam::particle::Particle;
use crate::models::MotionModel;
use crate::parallel::{map_chunk_pairs, CHUNK, LANES, PARALLEL_MIN_PREDICT};
use crate::rng::{Domain, KeyedStreams};
use crate::{Control, Pose};

impl<M: MotionModel + Clone> ParticleFilter<M> {
    /// FastSLAM 1.0: every particle through `steps`, each step drawing the particle's noisy
    /// control from the stream keyed by (draw, particle); with `estimates`, the estimate and
    /// covariance after each step (as [`ParticleFilter::estimate_with_covariance`] gives
    /// them). One fork for all the steps: particles are independent between updates.
    pub(in crate::fastslam) fn advance_motion(
        &mut self,
        steps: &[(Control, f64)],
        estimates: bool,
    ) -> Vec<(Pose, Matrix3<f64>)> {
        let first_draw = self.draws + 1;
        self.draws += steps.len() as u64;
        // One entry per particle, so the chunks of both line up.
        let parallel = self.parallel(PARALLEL_MIN_PREDICT);
        self.headings
            .refresh(&self.particles, self.pool.as_deref(), parallel);
        let noise = self.config.motion_noise();
        let noise_dt = self.config.noise_dt();
        // Each step's control deviations for its own duration (white control noise).
        let sigmas: Vec<Vector2<f64>> = steps
            .iter()
            .map(|(_, dt)| noise.sigma_over(*dt, noise_dt))
            .collect();
        let seed = self.config.seed();
        let motion = &self.motion;
        let streams: Vec<KeyedStreams> = (0..steps.len() as u64)
            .map(|j| KeyedStreams::new(seed, Domain::Particle, first_draw + j))
            .collect();
        // Particle i's noisy control at step j, from its own stream.
        let noisy_control = |j: usize, i: usize| {
            let control = &steps[j].0;
            let mut rng = streams[j].get(i as u64);
            let nv: f64 = rng.sample(StandardNormal);
            let ng: f64 = rng.sample(StandardNormal);
            let sigma = &sigmas[j];
            Control::new(control[0] + sigma[0] * nv, control[1] + sigma[1] * ng)
        };
        let advance = |i: usize, pose: &mut Pose, heading: &mut Heading, j: usize| {
            let (s, c) = heading.sin_cos();
            *pose = motion
                .body_motion(&noisy_control(j, i), steps[j].1)
                .apply(pose, s, c);
            *heading = Heading::new(pose[2]);
        };
        // The reference of each step's moments: particle 0's pose then.
        let references: Vec<Pose> = if estimates {
            let mut pose = self.particles[0].pose;
            let mut heading = self.headings.get(0, &pose);
            (0..steps.len())
                .map(|j| {
                    advance(0, &mut pose, &mut heading, j);
                    pose
                })
                .collect()
        } else {
            Vec::new()
        };
        let weights = &self.weights;
        // Step by step over the chunk (which stays in L1), so that a step's moments live in
        // one local accumulator rather than in a vector indexed by step, and `LANES`
        // particles at a time, so that their independent chains of arithmetic sit side by
        // side. Every particle goes through `advance`'s operations (its noisy control, the
        // motion, then `sin_cos`, which `sin_cos_lanes` equals bit for bit), and the
        // particles are summed in index order.
        let chunk = |c: usize, ps: &mut [Particle], ts: &mut [Heading]| {
            let first = c * CHUNK;
            let ws = &weights[first..first + ps.len()];
            let lanes_end = ps.len() - ps.len() % LANES;
            let mut moments = Vec::with_capacity(references.len());
            for (j, (_, dt)) in steps.iter().enumerate() {
                let mut m = PoseMoments::default();
                let reference = references.get(j);
                for k in (0..lanes_end).step_by(LANES) {
                    let (lane_ps, lane_ts) = (&mut ps[k..k + LANES], &ts[k..k + LANES]);
                    let noisy: [Control; LANES] =
                        std::array::from_fn(|l| noisy_control(j, first + k + l));
                    let mut headings = [0.0; LANES];
                    for (l, (p, t)) in lane_ps.iter_mut().zip(lane_ts).enumerate() {
                        let (s, c) = t.sin_cos();
                        p.pose = motion.body_motion(&noisy[l], *dt).apply(&p.pose, s, c);
                        headings[l] = p.pose[2];
                    }
                    for (l, heading) in Heading::lanes(headings).into_iter().enumerate() {
                        ts[k + l] = heading;
                        if let Some(r) = reference {
                            let (s, c) = heading.sin_cos();
                            m.add(r, &ps[k + l].pose, s, c, ws[k + l]);
                        }
                    }
                }
                for k in lanes_end..ps.len() {
                    advance(first + k, &mut ps[k].pose, &mut ts[k], j);
                    if let Some(r) = reference {
                        let (s, c) = ts[k].sin_cos();
                        m.add(r, &ps[k].pose, s, c, ws[k]);
                    }
                }
                if reference.is_some() {
                    moments.push(m);
                }
            }
            moments
        };
        let parts = map_chunk_pairs(
            self.pool.as_deref(),
            parallel,
            &mut self.particles,
            self.headings.as_mut_slice(),
            chunk,
        );
        references
            .iter()
            .enumerate()
            .map(|(j, reference)| {
                let mut total = PoseMoments::default();
                for part in &parts {
                    total.combine(&part[j]);
                }
                total.estimate(reference)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fastslam::{FilterConfig, Proposal};
    use crate::math::angle::wrap_angle;
    use crate::models::Bicycle;
    use crate::Result;

    type Estimates = Vec<(Pose, Matrix3<f64>)>;

    /// `n` particles at distinct poses with distinct weights (so that a lane taking
    /// another's value shows), predicted through five steps on `threads` threads.
    fn segment(n: usize, threads: usize) -> Result<(ParticleFilter<Bicycle>, Estimates)> {
        let config = FilterConfig::new(Proposal::Motion)
            .with_n_particles(n)?
            .with_seed(7)
            .with_threads(Some(threads))?;
        let mut f = ParticleFilter::new(config, Bicycle::new(4.0)?)?;
        for (i, p) in f.particles.iter_mut().enumerate() {
            let x = i as f64;
            p.pose = Pose::new(0.1 * x, -0.05 * x, wrap_angle(3.0 + 0.37 * x));
        }
        let raw: Vec<f64> = (0..n).map(|i| 1.0 + (i % 7) as f64).collect();
        let total: f64 = raw.iter().sum();
        f.weights = raw.iter().map(|w| w / total).collect();
        let estimates = f.advance_motion(&steps(), true);
        Ok((f, estimates))
    }

    fn steps() -> Vec<(Control, f64)> {
        (0..5)
            .map(|j| (Control::new(3.0, 0.1 * f64::from(j) - 0.2), 0.025))
            .collect()
    }

    fn bits(values: &[f64]) -> Vec<u64> {
        values.iter().map(|v| v.to_bits()).collect()
    }

    /// FastSLAM 1.0's segment prediction (chunks, lanes, the remainder) moves each particle
    /// exactly as predicting it alone, step by step, with its own stream; leaves the
    /// trigonometry of the final headings; gives each step's weighted mean; and gives the
    /// same bits on one, two and three threads (the determinism promise).
    #[test]
    fn segment_prediction_moves_each_particle_as_if_alone() -> Result<()> {
        let model = Bicycle::new(4.0)?;
        for n in [1, 3, 4, 5, 259, 1003] {
            let (f, estimates) = segment(n, 1)?;
            assert_eq!(estimates.len(), steps().len());
            let sigma = f.config.motion_noise().sigma();
            let mut poses: Vec<Pose> = (0..n)
                .map(|i| {
                    let x = i as f64;
                    Pose::new(0.1 * x, -0.05 * x, wrap_angle(3.0 + 0.37 * x))
                })
                .collect();
            for (j, ((u, dt), (mean, _))) in steps().iter().zip(&estimates).enumerate() {
                let streams = KeyedStreams::new(7, Domain::Particle, 1 + j as u64);
                for (i, pose) in poses.iter_mut().enumerate() {
                    let mut rng = streams.get(i as u64);
                    let nv: f64 = rng.sample(StandardNormal);
                    let ng: f64 = rng.sample(StandardNormal);
                    let noisy = Control::new(u[0] + sigma[0] * nv, u[1] + sigma[1] * ng);
                    *pose = model.predict(pose, &noisy, *dt);
                }
                let weighted =
                    |k: usize| -> f64 { poses.iter().zip(&f.weights).map(|(p, w)| p[k] * w).sum() };
                approx::assert_relative_eq!(mean[0], weighted(0), epsilon = 1e-9);
                approx::assert_relative_eq!(mean[1], weighted(1), epsilon = 1e-9);
            }
            for (i, (p, pose)) in f.particles.iter().zip(&poses).enumerate() {
                assert_eq!(
                    bits(p.pose.as_slice()),
                    bits(pose.as_slice()),
                    "n = {n}, {i}"
                );
            }
            assert!(f.headings.is_current(&f.particles), "n = {n}");
            for threads in [2, 3] {
                let (g, other) = segment(n, threads)?;
                for ((m1, c1), (m2, c2)) in estimates.iter().zip(&other) {
                    assert_eq!(bits(m1.as_slice()), bits(m2.as_slice()), "n = {n}");
                    assert_eq!(bits(c1.as_slice()), bits(c2.as_slice()), "n = {n}");
                }
                for (p, q) in f.particles.iter().zip(&g.particles) {
                    assert_eq!(bits(p.pose.as_slice()), bits(q.pose.as_slice()), "n = {n}");
                }
            }
        }
        Ok(())
    }
}
