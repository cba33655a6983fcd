//! The particle filter: its construction, its per-step API (predict, update, estimate, map)
//! and the bookkeeping between steps (normalising, resampling, the segment's caches).

use std::sync::Arc;

use nalgebra::{Matrix2, Matrix3};
use rand::RngExt;
use rand_pcg::Pcg64;

use super::association::KnownAssociation;
use super::config::{DataAssociation, FilterConfig, OnDegenerate, Proposal};
use super::heading::Headings;
use super::particle::Particle;
use super::prediction::{LaneMoments, PoseMoments, SegmentMoments, SharedPrediction};
use super::results::{FilterStats, MapEstimate, UpdateReport};
use crate::error::{Error, Result};
use crate::math::angle::wrap_angle;
use crate::models::{Bicycle, MotionModel, RangeBearing};
use crate::parallel::{
    chunk_results, clone_drawn, consume_each, for_each_particle, map_chunk_pairs, LANES,
    PARALLEL_MIN_PREDICT, PARALLEL_MIN_UPDATE,
};
use crate::rng::{stream, Domain};
use crate::swarm::IterationState;
use crate::validate::{validate_control, validate_observations};
use crate::{Control, Measurement, Point, Pose};

/// FastSLAM 1.0 / 2.0 over a motion model `M` and the range-bearing sensor.
#[derive(Debug, Clone)]
pub struct ParticleFilter<M: MotionModel = Bicycle> {
    pub(super) config: FilterConfig,
    pub(super) motion: M,
    pub(super) sensor: RangeBearing,
    pub(super) motion_cov: Matrix2<f64>,
    pub(super) observation_cov: Matrix2<f64>,
    pub(super) particles: Vec<Particle>,
    pub(super) log_weights: Vec<f64>,
    /// Normalised weights, kept in step with `log_weights`.
    pub(super) weights: Vec<f64>,
    pub(super) association: KnownAssociation,
    pub(super) resample_rng: Pcg64,
    /// Uniforms drawn from `resample_rng` since the reset (so a saved state can restore it).
    pub(super) resample_draws: u64,
    pub(super) draws: u64,
    pub(super) stats: FilterStats,
    /// The swarm's iterations at the last update (empty without a swarm step).
    pub(super) swarm_history: Vec<IterationState>,
    pub(super) pool: Option<Arc<rayon::ThreadPool>>,
    /// FastSLAM 2.0: the prediction since the last update (see [`SharedPrediction`]); the
    /// particles are materialised from it at the next update, or when a state is taken, so
    /// it is never part of a saved state. Always empty in FastSLAM 1.0.
    pub(super) pending: SharedPrediction,
    /// The sines and cosines of the particles' headings, for the passes that rotate by
    /// them. Self-checking (see [`Headings`]): the passes keep it current only for speed.
    pub(super) headings: Headings,
    /// FastSLAM 2.0: moments of the particles and weights as the last update left them.
    pub(super) moments: Option<SegmentMoments>,
}

impl<M: MotionModel + Clone> ParticleFilter<M> {
    /// A filter with every particle at the configured start pose and an empty map.
    pub fn new(config: FilterConfig, motion: M) -> Result<Self> {
        if config.n_particles() == 0 {
            return Err(Error::param("n_particles", "an integer >= 1", 0));
        }
        if !config.observation_noise().is_positive() {
            let s = config.observation_noise().sigma();
            return Err(Error::param(
                "observation_noise",
                "two finite standard deviations > 0",
                [s[0], s[1]],
            ));
        }
        let pool = match config.threads() {
            None => None,
            Some(n) => Some(Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .map_err(|e| {
                        Error::param(
                            "threads",
                            "a thread count the system can start",
                            e.to_string(),
                        )
                    })?,
            )),
        };
        let n = config.n_particles();
        let mut filter = Self {
            motion_cov: config.motion_noise().covariance(),
            observation_cov: config.observation_noise().covariance(),
            particles: Vec::new(),
            log_weights: Vec::new(),
            weights: Vec::new(),
            association: KnownAssociation::default(),
            resample_rng: stream(config.seed(), Domain::Filter),
            resample_draws: 0,
            draws: 0,
            stats: FilterStats::default(),
            swarm_history: Vec::new(),
            pool,
            pending: SharedPrediction::default(),
            headings: Headings::default(),
            moments: None,
            motion,
            sensor: RangeBearing,
            config,
        };
        filter.reset();
        debug_assert_eq!(filter.particles.len(), n);
        Ok(filter)
    }

    /// Back to the state right after construction: same start pose, maps empty or the
    /// configured given map, uniform weights, random streams restarted from the seed.
    pub fn reset(&mut self) {
        let n = self.config.n_particles();
        let cell = match self.config.data_association() {
            DataAssociation::MaximumLikelihood(ml) => ml.search_radius,
            DataAssociation::Known => 0.0,
        };
        let mut first = Particle::with_index(self.config.start_pose(), cell);
        self.association = KnownAssociation::default();
        if let Some(given) = self.config.landmark_map() {
            // Given landmarks count as created now, with feature management's initial
            // evidence (so they are managed as any landmark seen once).
            let evidence = self
                .config
                .feature_management()
                .map_or(0.0, |fm| fm.initial);
            first.map = given.landmarks(evidence).collect();
            if let Some(index) = first.index.as_mut() {
                let index = Arc::make_mut(index);
                for (slot, lm) in first.map.iter().enumerate() {
                    index.insert(slot, &lm.mean);
                }
            }
            // Slot k is the given map's row k (ids distinct, checked by `GivenMap`).
            let ids: Vec<(Measurement, u64)> = given
                .ids()
                .iter()
                .map(|&id| (Measurement::zeros(), id))
                .collect();
            self.association.associate(&ids);
        }
        // The clones share one map (copy-on-write) until an update writes a landmark.
        self.particles = vec![first; n];
        self.log_weights = vec![0.0; n];
        self.weights = vec![1.0 / n as f64; n];
        self.resample_rng = stream(self.config.seed(), Domain::Filter);
        self.resample_draws = 0;
        self.draws = 0;
        self.stats = FilterStats::default();
        self.swarm_history.clear();
        self.pending = SharedPrediction::default();
        self.begin_segment();
    }

    /// After the particles or weights changed (an update, a reset, a restore): the heading
    /// trigonometry and, for FastSLAM 2.0, the moments the per-step estimate comes from.
    pub(super) fn begin_segment(&mut self) {
        let parallel = self.parallel(PARALLEL_MIN_UPDATE);
        let pool = self.pool.as_deref();
        self.headings.refresh(&self.particles, pool, parallel);
        self.moments = (self.config.proposal() == Proposal::Optimal).then(|| {
            SegmentMoments::new(
                &self.particles,
                &self.weights,
                &self.headings,
                pool,
                parallel,
            )
        });
    }

    /// FastSLAM 2.0: applies the pending prediction to every particle.
    pub(super) fn materialise(&mut self) {
        if self.pending.is_empty() {
            return;
        }
        let pending = self.pending;
        let headings = &self.headings;
        let parallel = self.parallel(PARALLEL_MIN_PREDICT);
        for_each_particle(
            self.pool.as_deref(),
            parallel,
            &mut self.particles,
            &mut self.log_weights,
            |i, p, _| {
                let trig = headings.sin_cos(i, &p.pose);
                pending.apply_to(p, trig);
            },
        );
        // The headings moved: `headings` finds its entries stale and recomputes them.
        self.pending = SharedPrediction::default();
    }

    /// Whether a step over the particles should go to the thread pool: only with more than
    /// one thread (a one-thread pool would add a hand-off per step and no parallelism) and at
    /// least `min_particles` particles (below, dispatch costs more than the work).
    pub(super) fn parallel(&self, min_particles: usize) -> bool {
        let threads = self
            .pool
            .as_ref()
            .map_or_else(rayon::current_num_threads, |p| p.current_num_threads());
        threads > 1 && self.particles.len() >= min_particles
    }

    /// The configuration.
    pub fn config(&self) -> &FilterConfig {
        &self.config
    }

    /// The motion model.
    pub fn motion_model(&self) -> &M {
        &self.motion
    }

    /// The particles, with any pending FastSLAM 2.0 prediction applied.
    pub fn particles(&self) -> Vec<Particle> {
        let mut out = self.particles.clone();
        if !self.pending.is_empty() {
            for (i, p) in out.iter_mut().enumerate() {
                let trig = self.headings.sin_cos(i, &p.pose);
                self.pending.apply_to(p, trig);
            }
        }
        out
    }

    /// Normalised weights (sum to one).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Log weights, up to a common constant (the largest is 0 after each update).
    pub fn log_weights(&self) -> &[f64] {
        &self.log_weights
    }

    /// Counters since the last reset.
    pub fn stats(&self) -> FilterStats {
        self.stats
    }

    /// The swarm's iterations at the last update (empty without a swarm step).
    pub fn swarm_history(&self) -> &[IterationState] {
        &self.swarm_history
    }

    /// Effective sample size `1 / sum(w^2)`.
    pub fn neff(&self) -> f64 {
        1.0 / self.weights.iter().map(|w| w * w).sum::<f64>()
    }

    /// The pose estimate: weighted mean position and circular weighted mean heading.
    pub fn estimate(&self) -> Pose {
        self.estimate_with_covariance().0
    }

    /// The covariance of the estimate: `sum w_i (P_i + d_i d_i')` with `d_i` the particle's
    /// offset from [`ParticleFilter::estimate`] (heading wrapped) and `P_i` its predicted
    /// pose covariance (FastSLAM 2.0 between observations; zero otherwise).
    pub fn covariance(&self) -> Matrix3<f64> {
        self.estimate_with_covariance().1
    }

    /// [`ParticleFilter::estimate`] and [`ParticleFilter::covariance`] together. FastSLAM
    /// 2.0 takes both from the moments of the last update and the pending prediction, in
    /// O(1); FastSLAM 1.0 sums over the particles.
    pub fn estimate_with_covariance(&self) -> (Pose, Matrix3<f64>) {
        if let Some(moments) = &self.moments {
            return moments.estimate(&self.pending);
        }
        // FastSLAM 1.0: moments about particle 0's pose by chunks, each in lanes of `LANES`
        // (as the segment prediction accumulates them, so stepping and run() agree bit for
        // bit); a lane past the chunk's end holds the reference at weight 0 and sums to an
        // exact zero, as the prediction's padding does.
        let reference = self.particles[0].pose;
        let (particles, weights, headings) = (&self.particles, &self.weights, &self.headings);
        let parts = chunk_results(self.pool.as_deref(), false, particles.len(), |range| {
            let mut m = LaneMoments::<LANES>::default();
            for start in range.clone().step_by(LANES) {
                let mut lanes = [[0.0; LANES]; 6];
                lanes[0] = [reference[0]; LANES];
                lanes[1] = [reference[1]; LANES];
                lanes[2] = [reference[2]; LANES];
                for (l, i) in (start..range.end.min(start + LANES)).enumerate() {
                    let pose = &particles[i].pose;
                    let (s, c) = headings.sin_cos(i, pose);
                    (lanes[0][l], lanes[1][l], lanes[2][l]) = (pose[0], pose[1], pose[2]);
                    (lanes[3][l], lanes[4][l], lanes[5][l]) = (s, c, weights[i]);
                }
                let [x, y, phi, sin, cos, w] = &lanes;
                m.add(&reference, x, y, phi, sin, cos, w);
            }
            m.total()
        });
        let mut total = PoseMoments::default();
        for part in &parts {
            total.combine(part);
        }
        total.estimate(&reference)
    }

    /// The map estimate. With known association every particle maps the same landmarks, and
    /// each landmark's estimate is the moment-matched mixture of the particles' EKFs. With
    /// maximum-likelihood association the particles' maps differ, and the estimate is the
    /// map of the highest-weight particle, its landmarks numbered by slot.
    pub fn map(&self) -> MapEstimate {
        if let DataAssociation::MaximumLikelihood(_) = self.config.data_association() {
            let map = &self.particles[self.best_particle()].map;
            return MapEstimate {
                ids: (0..map.len() as u64).collect(),
                means: map.iter().map(|lm| lm.mean).collect(),
                covariances: map.iter().map(|lm| lm.cov).collect(),
            };
        }
        let ids = self.association.ids().to_vec();
        // Means as offsets from particle 0's landmarks, so a landmark every particle holds
        // at the same place (a fixed given landmark) comes out exactly there.
        let origin: Vec<Point> = self.particles[0].map.iter().map(|lm| lm.mean).collect();
        let mut offsets = vec![Point::zeros(); ids.len()];
        let mut covariances = vec![Matrix2::zeros(); ids.len()];
        for (p, &w) in self.particles.iter().zip(&self.weights) {
            for (k, lm) in p.map.iter().enumerate() {
                offsets[k] += (lm.mean - origin[k]) * w;
            }
        }
        let means: Vec<Point> = origin.iter().zip(&offsets).map(|(o, d)| o + d).collect();
        for (p, &w) in self.particles.iter().zip(&self.weights) {
            for (k, lm) in p.map.iter().enumerate() {
                let d = lm.mean - means[k];
                covariances[k] += (lm.cov + d * d.transpose()) * w;
            }
        }
        MapEstimate {
            ids,
            means,
            covariances,
        }
    }

    /// Predicts every particle through one control step.
    ///
    /// Errors (state untouched): a non-finite control, or `dt` not finite and > 0.
    pub fn predict(&mut self, control: &Control, dt: f64) -> Result<()> {
        validate_control(control, dt)?;
        self.motion.validate_control(control)?;
        self.predict_unchecked(control, dt);
        Ok(())
    }

    pub(super) fn predict_unchecked(&mut self, control: &Control, dt: f64) {
        match self.config.proposal() {
            Proposal::Optimal => {
                // Bailey's predict, Pv = Gv Pv Gv' + Gu Q Gu', once for every particle.
                let step = self.motion.body_motion(control, dt);
                // White control noise: the covariance of a control held for `dt` (exactly
                // `motion_cov` when `dt` is the noise's period).
                let q = self.motion_cov * (self.config.noise_dt() / dt);
                self.pending.advance(&step, &q);
            }
            Proposal::Motion => {
                self.advance_motion(&[(*control, dt)], false);
            }
        }
    }

    /// Incorporates one set of observations `(measurement [range, bearing], landmark id)`.
    ///
    /// Errors (state untouched): a non-finite value, a range <= 0, a bearing outside
    /// `[-4 pi, 4 pi]`, or an id that appears twice.
    pub fn update(&mut self, observations: &[(Measurement, u64)]) -> Result<UpdateReport> {
        validate_observations("observations", observations)?;
        let wrapped: Vec<(Measurement, u64)> = observations
            .iter()
            .map(|(z, id)| (Measurement::new(z[0], wrap_angle(z[1])), *id))
            .collect();
        self.update_unchecked(&wrapped)
    }

    pub(super) fn update_unchecked(
        &mut self,
        observations: &[(Measurement, u64)],
    ) -> Result<UpdateReport> {
        if observations.is_empty() {
            return Ok(UpdateReport {
                n_known: 0,
                n_new: 0,
                neff: None,
                resampled: false,
                degenerate: false,
            });
        }
        // Raising on degenerate weights undoes the update: keep the state to return to
        // (cheap: maps are shared, not copied).
        let snapshot =
            (self.config.on_degenerate() == OnDegenerate::Raise).then(|| self.snapshot());
        // With known association, each particle is materialised inside the update's own pass
        // (one fork fewer per update, and the motion prior's density is shared); otherwise
        // first, since maximum-likelihood association needs every pose.
        let fused = self.config.data_association() == DataAssociation::Known;
        let pending = if fused && !self.pending.is_empty() {
            Some(std::mem::take(&mut self.pending))
        } else {
            self.materialise();
            None
        };
        // The update leaves `headings` current (FastSLAM 1.0 keeps the poses; FastSLAM 2.0
        // computes them for its new ones) or, after a swarm step, stale for `begin_segment`
        // to refresh.
        let outcome = self.update_particles(observations, snapshot, pending);
        self.begin_segment();
        outcome
    }

    /// Index of the particle with the largest weight (the lowest index among ties).
    pub fn best_particle(&self) -> usize {
        let mut best = 0;
        for (i, &w) in self.weights.iter().enumerate() {
            if w > self.weights[best] {
                best = i;
            }
        }
        best
    }

    pub(super) fn next_draw(&mut self) -> u64 {
        self.draws += 1;
        self.draws
    }

    /// Normalises the weights (largest log weight becomes 0). Returns true when every
    /// weight had underflowed (or was NaN) and the weights were reset to uniform.
    pub(super) fn normalise(&mut self) -> bool {
        let max = self
            .log_weights
            .iter()
            .copied()
            .filter(|w| !w.is_nan())
            .fold(f64::NEG_INFINITY, f64::max);
        let n = self.log_weights.len() as f64;
        if !max.is_finite() {
            self.log_weights.iter_mut().for_each(|w| *w = 0.0);
            self.weights.iter_mut().for_each(|w| *w = 1.0 / n);
            self.stats.degenerate_resets += 1;
            return true;
        }
        for lw in self.log_weights.iter_mut() {
            *lw = if lw.is_nan() {
                f64::NEG_INFINITY
            } else {
                *lw - max
            };
        }
        // exp and the sum by chunks (same bits on any thread count).
        let parallel = self.parallel(PARALLEL_MIN_UPDATE);
        let totals = map_chunk_pairs(
            self.pool.as_deref(),
            parallel,
            &mut self.weights,
            &mut self.log_weights,
            |_, w, lw| {
                let mut total = 0.0;
                for (w, lw) in w.iter_mut().zip(lw.iter()) {
                    *w = lw.exp();
                    total += *w;
                }
                total
            },
        );
        let total: f64 = totals.iter().sum();
        self.weights.iter_mut().for_each(|w| *w /= total);
        false
    }

    pub(super) fn resample(&mut self) {
        let (rng, count) = (&mut self.resample_rng, &mut self.resample_draws);
        // One u64 per uniform: `count` lets a restored state advance a fresh stream to here.
        let indices = self.config.resampling().resample(&self.weights, || {
            *count += 1;
            rng.random::<f64>()
        });
        // The copies, then the old set's drop (a reference count per particle, and the map
        // nodes that only the particles not drawn held, kept as spares for the next update's
        // copies), both in parallel from `PARALLEL_MIN_UPDATE` particles.
        let (pool, parallel) = (self.pool.as_deref(), self.parallel(PARALLEL_MIN_UPDATE));
        let drawn = clone_drawn(pool, parallel, &self.particles, &indices);
        let old = std::mem::replace(&mut self.particles, drawn);
        consume_each(pool, parallel, old, Particle::recycle);
        self.headings.reorder(&indices);
        let n = self.particles.len() as f64;
        self.log_weights.iter_mut().for_each(|w| *w = 0.0);
        self.weights.iter_mut().for_each(|w| *w = 1.0 / n);
        self.stats.resamples += 1;
    }
}
