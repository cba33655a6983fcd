//! The observation update over the particle set: association, the per-particle update (or
//! the swarm step between sampling and mapping), then weighting and resampling.

use super::association::Associated;
use super::config::{DataAssociation, Proposal};
use super::filter::ParticleFilter;
use super::heading::{Heading, Headings};
use super::landmark_lanes::GROUP;
use super::particle::Particle;
use super::prediction::{SharedPrediction, SharedPrior};
use super::results::UpdateReport;
use super::state::Snapshot;
use super::swarm_step;
use super::update::ParticleUpdate;
use crate::error::{Error, Result};
use crate::models::MotionModel;
use crate::parallel::{
    map_particle_groups_ahead, map_particles, PARALLEL_MIN_UPDATE, PREFETCH_MIN_PARTICLES,
};
use crate::rng::{Domain, KeyedStreams};
use crate::{Measurement, Pose};

impl<M: MotionModel + Clone> ParticleFilter<M> {
    pub(super) fn update_particles(
        &mut self,
        observations: &[(Measurement, u64)],
        snapshot: Option<Snapshot>,
        pending: Option<SharedPrediction>,
    ) -> Result<UpdateReport> {
        let mut report = UpdateReport {
            n_known: 0,
            n_new: 0,
            neff: None,
            resampled: false,
            degenerate: false,
        };
        let parallel = self.parallel(PARALLEL_MIN_UPDATE);
        // Known association: one table for every particle. Maximum likelihood: each particle
        // decides at its own predicted pose, against its own map.
        let (shared, per_particle) = match self.config.data_association() {
            DataAssociation::Known => (self.association.associate(observations), Vec::new()),
            DataAssociation::MaximumLikelihood(ml) => {
                let (sensor, r) = (&self.sensor, &self.observation_cov);
                let each =
                    map_particles(self.pool.as_deref(), parallel, &self.particles, |_, p| {
                        ml.associate(sensor, p, observations, r)
                    });
                (Associated::default(), each)
            }
        };
        let associations: Vec<&Associated> = if per_particle.is_empty() {
            vec![&shared; self.particles.len()]
        } else {
            per_particle.iter().collect()
        };
        let best = self.best_particle();
        report.n_known = associations[best].known.len();
        report.n_new = associations[best].new.len();
        let any_known = associations.iter().any(|a| !a.known.is_empty());
        let ml = match self.config.data_association() {
            DataAssociation::MaximumLikelihood(ml) => Some(ml),
            DataAssociation::Known => None,
        };
        let weights_change =
            any_known || (ml.is_some() && associations.iter().any(|a| !a.new.is_empty()));
        let (seed, draw) = (self.config.seed(), self.next_draw());
        let streams = KeyedStreams::new(seed, Domain::Particle, draw);
        self.swarm_history.clear();
        let step = ParticleUpdate {
            shared_prior: pending.as_ref().and_then(SharedPrior::new),
            sensor: &self.sensor,
            observation_cov: &self.observation_cov,
            proposal: self.config.proposal(),
            weighting: self.config.weighting(),
            new_landmark_log_likelihood: ml
                .map(|m| m.new_landmark_log_likelihood(&self.config.observation_noise().sigma())),
            feature_management: if ml.is_some() {
                self.config.feature_management()
            } else {
                None
            },
        };
        let skipped = std::sync::atomic::AtomicU64::new(0);
        let count = |failures: u64| {
            if failures > 0 {
                skipped.fetch_add(failures, std::sync::atomic::Ordering::Relaxed);
            }
        };
        let swarm = self
            .config
            .optimizer()
            .filter(|s| s.iterations() > 0 && step.proposal == Proposal::Optimal && any_known);
        // The pending shared prediction applied to a group of particles (from index
        // `first`), with the frames of their motion priors.
        let apply_pending = |first: usize, ps: &mut [Particle]| match pending.as_ref() {
            Some(pd) => {
                let n = ps.len().min(GROUP);
                let trigs: [(f64, f64); GROUP] = std::array::from_fn(|k| match ps.get(k) {
                    Some(p) if k < n => self.headings.sin_cos(first + k, &p.pose),
                    _ => (0.0, 1.0),
                });
                pd.apply_to_group::<GROUP>(ps, &trigs[..n])
            }
            None => [None; GROUP],
        };
        // The runs `start..end` of the particles `first..first + n` that share one association
        // table: one run under known association; under maximum likelihood, consecutive
        // particles whose associations agree. Each run goes through the group kernels
        // together, with the bits its particles would have one at a time.
        let one_table = per_particle.is_empty();
        let tables: &[&Associated] = &associations;
        let table_runs = |first: usize, n: usize| {
            let mut start = 0;
            std::iter::from_fn(move || {
                if start >= n {
                    return None;
                }
                let table = tables[first + start];
                let end = if one_table {
                    n
                } else {
                    (start + 1..n)
                        .find(|&k| {
                            let other = tables[first + k];
                            !(std::ptr::eq(other, table) || *other == *table)
                        })
                        .unwrap_or(n)
                };
                let run = start..end;
                start = end;
                Some((run, table))
            })
        };
        match swarm {
            None => {
                // Prefetching pays once the maps outgrow the caches; below, it is overhead.
                // The slot of particle 0's first known observation is every particle's with
                // known association; under maximum likelihood another particle's may differ,
                // and a wrong hint only costs the loads it asked for. Two levels reach the
                // leaves of maps of up to 256 landmarks; deeper maps get their top two.
                let first_slot = associations
                    .first()
                    .and_then(|a| a.known.first())
                    .map(|k| k.1)
                    .filter(|_| self.particles.len() >= PREFETCH_MIN_PARTICLES);
                let prefetch = |ahead: &Particle, levels: u32| {
                    if let Some(slot) = first_slot {
                        ahead.map.prefetch(slot, levels);
                    }
                };
                let (pool, particles) = (self.pool.as_deref(), &mut self.particles);
                let log_weights = &mut self.log_weights;
                let update_group = |first: usize, ps: &mut [Particle], ws: &mut [f64]| {
                    let frames = apply_pending(first, ps);
                    let mut rngs: [_; GROUP] =
                        std::array::from_fn(|k| streams.get((first + k) as u64));
                    for (run, table) in table_runs(first, ps.len()) {
                        count(step.apply_group(
                            &mut ps[run.clone()],
                            &mut ws[run.clone()],
                            &mut rngs[run.clone()],
                            table,
                            &frames[run],
                        ));
                    }
                };
                if step.proposal == Proposal::Optimal {
                    // FastSLAM 2.0 sampled new poses: their sines and cosines, which rotate the
                    // next segment's shared prediction, are taken here while each pose is in
                    // this core's cache, rather than in a pass of their own. Resampling
                    // reorders them with the particles.
                    let fresh = map_particle_groups_ahead(
                        pool,
                        parallel,
                        particles,
                        log_weights,
                        GROUP,
                        prefetch,
                        |first, ps, ws, out| {
                            update_group(first, ps, ws);
                            out.extend(ps.iter().map(|p| Heading::new(p.pose[2])));
                        },
                    );
                    self.headings = Headings::from(fresh);
                } else {
                    // FastSLAM 1.0's update leaves the poses, and their sines and cosines, as
                    // they were.
                    map_particle_groups_ahead(
                        pool,
                        parallel,
                        particles,
                        log_weights,
                        GROUP,
                        prefetch,
                        |first, ps, ws, _: &mut Vec<()>| update_group(first, ps, ws),
                    );
                }
            }
            Some(swarm) => {
                // LSO / GFA-FastSLAM 2.0: sample every particle, move the samples as a swarm,
                // then weight and update the maps at the final poses. A particle with nothing
                // associated keeps its sample (its fitness is flat).
                // The proposals of each group at once (the weights are not read: `unused`).
                let mut unused = vec![(); self.particles.len()];
                let proposals = map_particle_groups_ahead(
                    self.pool.as_deref(),
                    parallel,
                    &mut self.particles,
                    &mut unused,
                    GROUP,
                    |_, _| {},
                    |first, ps, _, out| {
                        let frames = apply_pending(first, ps);
                        let mut rngs: [_; GROUP] =
                            std::array::from_fn(|k| streams.get((first + k) as u64));
                        for (run, table) in table_runs(first, ps.len()) {
                            out.extend(step.propose_group(
                                &ps[run.clone()],
                                &mut rngs[run.clone()],
                                table,
                                &frames[run],
                            ));
                        }
                    },
                );
                let (moved, history) = swarm_step::move_particles(
                    swarm,
                    self.config.swarm_fitness(),
                    &step,
                    &self.particles,
                    &associations,
                    &self.log_weights,
                    &proposals,
                    seed,
                    draw,
                    self.pool.as_deref(),
                    parallel,
                );
                self.swarm_history = history;
                // The weight at the final pose (the likelihood there unless the swarm left the
                // sample), then the landmark updates there.
                let increment_at = |i: usize, p: &Particle, pose: Pose| {
                    let proposed = &proposals[i];
                    if pose == proposed.sample {
                        proposed.increment
                    } else {
                        let log_likelihood = step.log_likelihood(&p.map, &pose, associations[i]);
                        step.weight_at(proposed, &pose, log_likelihood)
                    }
                };
                map_particle_groups_ahead(
                    self.pool.as_deref(),
                    parallel,
                    &mut self.particles,
                    &mut self.log_weights,
                    GROUP,
                    |_, _| {},
                    |first, ps, ws, _: &mut Vec<()>| {
                        let mut poses = [Pose::zeros(); GROUP];
                        let mut increments = [0.0; GROUP];
                        for (k, p) in ps.iter().enumerate() {
                            let i = first + k;
                            poses[k] = moved[i];
                            increments[k] = increment_at(i, p, moved[i]);
                            count(proposals[i].failures);
                        }
                        for (run, table) in table_runs(first, ps.len()) {
                            count(step.finish_group(
                                &mut ps[run.clone()],
                                &mut ws[run.clone()],
                                &poses[run.clone()],
                                &increments[run],
                                table,
                            ));
                        }
                    },
                );
                // The poses moved: `begin_segment` finds their headings stale.
            }
        }
        self.stats.skipped_ekf_steps += skipped.into_inner();
        if !weights_change {
            return Ok(report);
        }
        self.stats.weighted_updates += 1;
        report.degenerate = self.normalise();
        if let (true, Some(before)) = (report.degenerate, snapshot) {
            let update = self.stats.weighted_updates;
            self.restore(before)?;
            return Err(Error::DegenerateWeights { update });
        }
        let neff = self.neff();
        report.neff = Some(neff);
        if neff < self.config.neff_threshold() * self.particles.len() as f64 {
            self.resample();
            report.resampled = true;
        }
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fastslam::{FilterConfig, OnDegenerate, SwarmStep};
    use crate::models::Bicycle;
    use crate::parallel::PARALLEL_MIN_UPDATE;
    use crate::Control;

    /// A filter that has mapped landmark 0 and moved on, with every weight forced to zero.
    fn degenerate(on: OnDegenerate) -> Result<ParticleFilter> {
        let config = FilterConfig::new(Proposal::Optimal)
            .with_n_particles(8)?
            .with_seed(1)
            .with_on_degenerate(on);
        let mut f = ParticleFilter::new(config, Bicycle::new(4.0)?)?;
        f.predict(&Control::new(3.0, 0.0), 0.025)?;
        f.update(&[(Measurement::new(10.0, 0.1), 0)])?;
        f.predict(&Control::new(3.0, 0.0), 0.025)?;
        f.log_weights
            .iter_mut()
            .for_each(|w| *w = f64::NEG_INFINITY);
        Ok(f)
    }

    /// After every FastSLAM 2.0 update, the heading trigonometry the next segment rotates
    /// its prediction with is that of each particle's own final heading: computed inside the
    /// update's pass and reordered by resampling (always or never resampling, on one and two
    /// threads, in the parallel path's chunks and its remainder), and recomputed by the
    /// segment's start after a swarm step has moved the poses.
    #[test]
    fn update_leaves_the_final_headings_trigonometry() -> Result<()> {
        let model = Bicycle::new(4.0)?;
        let lso = SwarmStep::new(crate::swarm::lso::LsoOptimizer::new(
            crate::swarm::lso::LsoConfig {
                iterations: 2,
                ..Default::default()
            },
        )?);
        for (n, threads, neff_threshold, optimizer) in [
            (40, 1, 1.0, None),
            (40, 1, 0.0, None),
            (PARALLEL_MIN_UPDATE + 3, 2, 1.0, None),
            (PARALLEL_MIN_UPDATE + 3, 2, 0.0, None),
            (40, 1, 1.0, Some(lso)),
        ] {
            let swarm = optimizer.is_some();
            let config = FilterConfig::new(Proposal::Optimal)
                .with_n_particles(n)?
                .with_seed(3)
                .with_threads(Some(threads))?
                .with_neff_threshold(neff_threshold)?
                .with_optimizer(optimizer);
            let mut f = ParticleFilter::new(config, model)?;
            let mut resampled = 0;
            for k in 0..6 {
                for _ in 0..3 {
                    f.predict(&Control::new(3.0, 0.3), 0.025)?;
                }
                let z = [
                    (Measurement::new(10.0 - f64::from(k) * 0.2, 0.4), 0),
                    (Measurement::new(7.0, -0.9 + f64::from(k) * 0.05), 1),
                ];
                resampled += usize::from(f.update(&z)?.resampled);
                // From the second update on, both landmarks are mapped and the swarm moves.
                assert_eq!(!f.swarm_history().is_empty(), swarm && k > 0, "update {k}");
                // begin_segment has run: every heading has its current sine and cosine.
                assert!(f.headings.is_current(&f.particles), "n = {n}, update {k}");
            }
            assert_eq!(resampled > 0, neff_threshold > 0.0, "n = {n}");
        }
        Ok(())
    }

    #[test]
    fn degenerate_weights_reset_to_uniform_and_are_counted() -> Result<()> {
        let mut f = degenerate(OnDegenerate::Reset)?;
        let report = f.update(&[(Measurement::new(9.9, 0.1), 0)])?;
        assert!(report.degenerate);
        assert_eq!(f.stats().degenerate_resets, 1);
        assert!(f.weights().iter().all(|&w| w == 1.0 / 8.0));
        assert!(f.estimate().iter().all(|v| v.is_finite()));
        Ok(())
    }

    #[test]
    fn degenerate_weights_raise_and_undo_the_update() -> Result<()> {
        let mut f = degenerate(OnDegenerate::Raise)?;
        let before = f.state();
        let outcome = f.update(&[(Measurement::new(9.9, 0.1), 0)]);
        assert!(
            matches!(outcome, Err(Error::DegenerateWeights { .. })),
            "{outcome:?}"
        );
        let after = f.state();
        assert_eq!(after.particles, before.particles);
        assert_eq!(after.draws, before.draws);
        assert_eq!(after.stats, before.stats);
        Ok(())
    }
}
