//! FastSLAM 1.0's prediction: every particle through a run of control steps, each drawing
//! its own noisy control, with the estimate of each step accumulated on the way.
//!
//! Between two observation updates every FastSLAM 1.0 particle moves on its own (its noisy
//! controls come from its own counter-based stream, keyed by draw and particle), so a run of
//! steps is done chunk by chunk of particles, in parallel: one fork per run of steps instead
//! of one per step, each chunk vectorised across its particles (`motion_lanes`). Each step's
//! estimate is accumulated as [`PoseMoments`] about a reference pose (particle 0's pose at
//! that step, computed first), per chunk, and the chunks are combined in order: the same bits
//! on any number of threads, and the same particles as one step at a time.

use nalgebra::Matrix3;

use super::motion_lanes::{advance_chunk, track_first, Chunk, Step};
use super::pose_moments::PoseMoments;
use crate::fastslam::filter::ParticleFilter;
use crate::models::MotionModel;
use crate::parallel::{map_chunk_pairs, CHUNK, PARALLEL_MIN_PREDICT};
use crate::rng::{Domain, KeyedStreams};
use crate::{Control, Pose};

impl<M: MotionModel + Clone> ParticleFilter<M> {
    /// FastSLAM 1.0: every particle through `steps`, each step drawing the particle's noisy
    /// control (a Box-Muller pair from the word keyed by (draw, particle)); with
    /// `estimates`, the estimate and covariance after each step (as
    /// [`ParticleFilter::estimate_with_covariance`] gives them). One fork for all the steps:
    /// particles are independent between updates.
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
        let seed = self.config.seed();
        // Each step's control deviations for its own duration (white control noise).
        let lanes: Vec<Step> = steps
            .iter()
            .zip(first_draw..)
            .map(|((control, dt), draw)| {
                let sigma = noise.sigma_over(*dt, noise_dt);
                Step {
                    streams: KeyedStreams::new(seed, Domain::Particle, draw),
                    control: [control[0], control[1]],
                    sigma: [sigma[0], sigma[1]],
                    dt: *dt,
                }
            })
            .collect();
        let motion = &self.motion;
        // The reference of each step's moments: particle 0's pose then.
        let references: Vec<Pose> = if estimates {
            let pose = self.particles[0].pose;
            track_first(
                motion,
                &lanes,
                &self.particles[0],
                self.headings.get(0, &pose),
            )
        } else {
            Vec::new()
        };
        let refs = estimates.then_some(references.as_slice());
        let weights = &self.weights;
        let parts = map_chunk_pairs(
            self.pool.as_deref(),
            parallel,
            &mut self.particles,
            self.headings.as_mut_slice(),
            |c, particles, headings| {
                let first = c * CHUNK;
                let chunk = Chunk {
                    weights: &weights[first..first + particles.len()],
                    particles,
                    headings,
                    first,
                };
                advance_chunk(motion, &lanes, refs, chunk)
            },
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
    use crate::fastslam::heading::Heading;
    use crate::fastslam::{FilterConfig, Proposal};
    use crate::math::angle::wrap_angle;
    use crate::math::normal::normal_pair;
    use crate::models::{Bicycle, VehicleModel};
    use crate::rng::counter_key;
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

    /// FastSLAM 1.0's segment prediction (chunks, lanes, the padded last group) moves each
    /// particle exactly as predicting it alone, step by step, with its own draws; leaves the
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
                    let (nv, ng) = normal_pair(streams.word(counter_key(i as u64)));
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

    /// The kernel the CPU dispatches to (AVX2 where there is one) gives the baseline
    /// kernel's bits, poses, headings and moments, for every motion model.
    #[test]
    fn dispatched_kernel_has_the_baseline_bits() -> Result<()> {
        use super::super::motion_lanes::{advance_chunk, advance_chunk_baseline, Chunk, Step};
        use crate::fastslam::particle::Particle;
        use crate::models::{Ackermann, Unicycle};
        let models = [
            VehicleModel::Bicycle(Bicycle::new(4.0)?),
            VehicleModel::Unicycle(Unicycle),
            VehicleModel::Ackermann(Ackermann::new(2.83, 0.76, 3.78, 0.5)?),
        ];
        let steps: Vec<Step> = (0..7u64)
            .map(|j| Step {
                streams: KeyedStreams::new(3, Domain::Particle, j + 1),
                control: [2.0 + 0.1 * j as f64, 0.3 - 0.1 * j as f64],
                sigma: [0.3, 0.6],
                dt: 0.025 * (1 + j % 3) as f64,
            })
            .collect();
        let n = 37;
        let start: Vec<Particle> = (0..n)
            .map(|i| {
                let x = i as f64;
                Particle::new(Pose::new(x, -0.5 * x, wrap_angle(3.1 + 0.9 * x)))
            })
            .collect();
        let weights: Vec<f64> = (0..n).map(|i| 1.0 + (i % 5) as f64).collect();
        let references: Vec<Pose> = (0..steps.len()).map(|j| start[j].pose).collect();
        for model in models {
            let run = |dispatched: bool| {
                let mut ps = start.clone();
                let mut ts: Vec<Heading> = ps.iter().map(|p| Heading::new(p.pose[2])).collect();
                let chunk = Chunk {
                    particles: &mut ps,
                    headings: &mut ts,
                    weights: &weights,
                    first: 5,
                };
                let moments = if dispatched {
                    advance_chunk(&model, &steps, Some(&references), chunk)
                } else {
                    advance_chunk_baseline(&model, &steps, Some(&references), chunk)
                };
                let estimates: Vec<f64> = moments
                    .iter()
                    .zip(&references)
                    .flat_map(|(m, r)| {
                        let (mean, cov) = m.estimate(r);
                        mean.iter().chain(cov.iter()).copied().collect::<Vec<_>>()
                    })
                    .collect();
                let poses: Vec<f64> = ps.iter().flat_map(|p| p.pose.iter().copied()).collect();
                let trig: Vec<f64> = ts
                    .iter()
                    .flat_map(|t| [t.sin_cos().0, t.sin_cos().1])
                    .collect();
                (bits(&poses), bits(&trig), bits(&estimates))
            };
            let (dispatched, baseline) = (run(true), run(false));
            assert_eq!(dispatched, baseline, "{model:?}");
            assert_ne!(bits(start[1].pose.as_slice()), dispatched.0[3..6].to_vec());
        }
        Ok(())
    }
}
