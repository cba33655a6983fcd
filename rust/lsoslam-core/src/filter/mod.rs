//! FastSLAM 1.0 and 2.0 with known data association (the paper's Section 2, steps 1-4), as
//! one particle filter parameterised by its [`Proposal`].
//!
//! Per control step every particle is predicted with the control (FastSLAM 2.0 predicts the
//! pose mean and accumulates its covariance; FastSLAM 1.0 samples a noisy control per
//! particle). At an observation the particles are weighted, their landmark EKFs updated, new
//! landmarks initialised, and the set resampled when the effective sample size falls below
//! the threshold. Weights are kept as logarithms.
//!
//! Determinism: every random draw of particle `i` comes from a stream keyed by
//! `(seed, draw number, i)`, and resampling uses one filter-wide stream, so results are
//! bit-identical whatever the number of threads.

mod association;
mod config;
pub mod ekf;
mod fork;
pub(crate) mod gaussian;
pub mod grid;
mod landmark_map;
mod motion_segment;
mod optimize;
mod particle;
mod shared_prediction;

use std::sync::Arc;

use nalgebra::{Matrix2, Matrix3, Vector3};
use rand::RngExt;
use rand_distr::StandardNormal;
use rand_pcg::Pcg64;

pub use association::{Associated, FeatureManagement, KnownAssociation, MaximumLikelihood};
pub use config::{DataAssociation, FilterConfig, OnDegenerate, Proposal, Weighting};
pub use ekf::{Innovation, Landmark};
pub use gaussian::{log_density2, log_density3, sqrt_psd3};
pub use landmark_map::LandmarkMap;
use motion_segment::PoseMoments;
pub use optimize::{SwarmFitness, SwarmStep};
pub use particle::Particle;
pub use shared_prediction::SharedPrediction;
use shared_prediction::{SegmentMoments, SharedPrior};

use crate::angle::wrap_angle;
use crate::error::{finite, Error, Result};
use crate::log::Observation;
use crate::models::{Bicycle, MotionModel, ObservationModel, RangeBearing};
use crate::rng::{stream, Domain, KeyedStreams};
use crate::swarm::IterationState;
use crate::{Control, Measurement, Point, Pose};

/// Below these particle counts a step runs on the calling thread: rayon's dispatch costs more
/// than the work. Results are the same either way.
const PARALLEL_MIN_PREDICT: usize = 512;
const PARALLEL_MIN_UPDATE: usize = 256;
/// Particle count from which the update prefetches each particle's map path ahead of use:
/// from here the webmap's maps (about 3 KiB a particle before sharing) no longer fit a
/// 2 MiB L2. Measured, two loops: no change at 100 and 600 particles, faster at 1000 and more.
const PREFETCH_MIN_PARTICLES: usize = 1000;

/// Largest accepted magnitude of a range (m), a control component and a time step (s):
/// beyond it squares overflow and a filter's state would turn into inf and NaN.
const MAX_MAGNITUDE: f64 = 1e6;

/// Largest accepted bearing magnitude (rad); bearings are wrapped on input.
const MAX_BEARING: f64 = 2.0 * std::f64::consts::TAU;

/// What one observation update did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateReport {
    /// Observations of already mapped landmarks.
    pub n_known: usize,
    /// New landmarks initialised.
    pub n_new: usize,
    /// Effective sample size after weighting, when weights changed (`n_known > 0`).
    pub neff: Option<f64>,
    /// Whether the set was resampled.
    pub resampled: bool,
    /// Whether every weight underflowed and the weights were reset to uniform.
    pub degenerate: bool,
}

/// Counters over a filter's life since its last reset.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FilterStats {
    /// Updates that changed the weights.
    pub weighted_updates: u64,
    /// Resampling events.
    pub resamples: u64,
    /// Updates after which every weight was zero (reset to uniform).
    pub degenerate_resets: u64,
    /// Per-particle EKF steps skipped because a covariance was not invertible.
    pub skipped_ekf_steps: u64,
}

/// The mutable state of a [`ParticleFilter`] (see [`ParticleFilter::state`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FilterState {
    /// The particles (poses, pose covariances, maps) as the last update left them, before
    /// `pending`.
    pub particles: Vec<Particle>,
    /// FastSLAM 2.0: the prediction since the last update, not yet applied to `particles`.
    pub pending: SharedPrediction,
    /// Log weights.
    pub log_weights: Vec<f64>,
    /// Known association: the landmark id of each map slot.
    pub association_ids: Vec<u64>,
    /// Random draws made (per-particle streams are keyed by it).
    pub draws: u64,
    /// Uniforms drawn for resampling.
    pub resample_draws: u64,
    /// Counters.
    pub stats: FilterStats,
}

/// The map estimate: one entry per mapped landmark.
#[derive(Debug, Clone, PartialEq)]
pub struct MapEstimate {
    /// Landmark ids, in the order they were first seen.
    pub ids: Vec<u64>,
    /// Means `[x, y]`.
    pub means: Vec<Point>,
    /// Covariances.
    pub covariances: Vec<Matrix2<f64>>,
}

/// Everything [`ParticleFilter::run`] records.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    /// The pose estimate after each control step (weighted mean, circular heading).
    pub estimates: Vec<Pose>,
    /// The estimate's covariance after each step (weighted spread plus the particles' own
    /// predicted covariances).
    pub covariances: Vec<Matrix3<f64>>,
    /// Effective sample size at each update that changed the weights, before resampling.
    pub neff: Vec<f64>,
    /// The control step of each entry of `neff`.
    pub neff_steps: Vec<usize>,
    /// Whether the set was resampled at each entry of `neff`.
    pub resampled: Vec<bool>,
    /// The final map.
    pub map: MapEstimate,
    /// Counters of the run.
    pub stats: FilterStats,
    /// Every swarm iteration of the run, with the control step of its update (empty
    /// without a swarm step).
    pub swarm: Vec<(usize, IterationState)>,
}

/// FastSLAM 1.0 / 2.0 over a motion model `M` and the range-bearing sensor.
#[derive(Debug, Clone)]
pub struct ParticleFilter<M: MotionModel = Bicycle> {
    config: FilterConfig,
    motion: M,
    sensor: RangeBearing,
    motion_cov: Matrix2<f64>,
    observation_cov: Matrix2<f64>,
    particles: Vec<Particle>,
    log_weights: Vec<f64>,
    /// Normalised weights, kept in step with `log_weights`.
    weights: Vec<f64>,
    association: KnownAssociation,
    resample_rng: Pcg64,
    /// Uniforms drawn from `resample_rng` since the reset (so a saved state can restore it).
    resample_draws: u64,
    draws: u64,
    stats: FilterStats,
    /// The swarm's iterations at the last update (empty without a swarm step).
    swarm_history: Vec<IterationState>,
    pool: Option<Arc<rayon::ThreadPool>>,
    /// FastSLAM 2.0: the prediction since the last update (see [`SharedPrediction`]); the
    /// particles are materialised from it at the next update. Always empty in FastSLAM 1.0.
    pending: SharedPrediction,
    /// `(sin, cos)` of each particle's stored heading: a pure function of `particles`, so it
    /// never needs saving. Current whenever no update is in progress: FastSLAM 2.0's update
    /// pass computes it for the new poses and resampling reorders it; after a swarm step, a
    /// reset or a restore it is cleared and `begin_segment` recomputes it; FastSLAM 1.0's
    /// prediction keeps it in step.
    heading_trig: Vec<(f64, f64)>,
    /// FastSLAM 2.0: moments of the particles and weights as the last update left them.
    moments: Option<SegmentMoments>,
}

impl<M: MotionModel + Clone> ParticleFilter<M> {
    /// A filter with every particle at the configured start pose and an empty map.
    pub fn new(config: FilterConfig, motion: M) -> Result<Self> {
        if config.n_particles == 0 {
            return Err(Error::param("n_particles", "an integer >= 1", 0));
        }
        if !config.observation_noise.is_positive() {
            let s = config.observation_noise.sigma();
            return Err(Error::param(
                "observation_noise",
                "two finite standard deviations > 0",
                format!("[{}, {}]", s[0], s[1]),
            ));
        }
        let pool = match config.threads {
            None => None,
            Some(n) => Some(Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .map_err(|e| {
                        Error::param("threads", "a thread count the system can start", e)
                    })?,
            )),
        };
        let n = config.n_particles;
        let mut filter = Self {
            motion_cov: config.motion_noise.covariance(),
            observation_cov: config.observation_noise.covariance(),
            particles: Vec::new(),
            log_weights: Vec::new(),
            weights: Vec::new(),
            association: KnownAssociation::default(),
            resample_rng: stream(config.seed, Domain::Filter),
            resample_draws: 0,
            draws: 0,
            stats: FilterStats::default(),
            swarm_history: Vec::new(),
            pool,
            pending: SharedPrediction::default(),
            heading_trig: Vec::new(),
            moments: None,
            motion,
            sensor: RangeBearing,
            config,
        };
        filter.reset();
        debug_assert_eq!(filter.particles.len(), n);
        Ok(filter)
    }

    /// Back to the state right after construction: same start pose, empty maps, uniform
    /// weights, random streams restarted from the seed.
    pub fn reset(&mut self) {
        let n = self.config.n_particles;
        let cell = match self.config.data_association {
            DataAssociation::MaximumLikelihood(ml) => ml.search_radius,
            DataAssociation::Known => 0.0,
        };
        self.particles = vec![Particle::with_index(self.config.start_pose, cell); n];
        self.log_weights = vec![0.0; n];
        self.weights = vec![1.0 / n as f64; n];
        self.association = KnownAssociation::default();
        self.resample_rng = stream(self.config.seed, Domain::Filter);
        self.resample_draws = 0;
        self.draws = 0;
        self.stats = FilterStats::default();
        self.swarm_history.clear();
        self.pending = SharedPrediction::default();
        self.heading_trig.clear();
        self.begin_segment();
    }

    /// After the particles or weights changed (an update, a reset, a restore): the heading
    /// trigonometry and, for FastSLAM 2.0, the moments the per-step estimate comes from.
    fn begin_segment(&mut self) {
        let parallel = self.parallel(PARALLEL_MIN_UPDATE);
        let pool = self.pool.as_deref();
        debug_assert!(
            self.heading_trig.len() != self.particles.len()
                || self.heading_trig.iter().zip(&self.particles).all(|(t, p)| {
                    let want = crate::trig::sin_cos(p.pose[2]);
                    (t.0.to_bits(), t.1.to_bits()) == (want.0.to_bits(), want.1.to_bits())
                }),
            "heading trigonometry of the right length but stale"
        );
        if self.heading_trig.len() != self.particles.len() {
            let particles = &self.particles;
            self.heading_trig = chunk_results(pool, parallel, particles.len(), |range| {
                particles[range]
                    .iter()
                    .map(|p| crate::trig::sin_cos(p.pose[2]))
                    .collect::<Vec<_>>()
            })
            .concat();
        }
        self.moments = (self.config.proposal == Proposal::Optimal).then(|| {
            SegmentMoments::new(
                &self.particles,
                &self.weights,
                &self.heading_trig,
                pool,
                parallel,
            )
        });
    }

    /// FastSLAM 2.0: applies the pending prediction to every particle.
    fn materialise(&mut self) {
        if self.pending.is_empty() {
            return;
        }
        let pending = self.pending;
        let trig = &self.heading_trig;
        let parallel = self.parallel(PARALLEL_MIN_PREDICT);
        for_each_particle(
            self.pool.as_deref(),
            parallel,
            &mut self.particles,
            &mut self.log_weights,
            |i, p, _| {
                pending.apply_to(p, trig[i]);
            },
        );
        self.pending = SharedPrediction::default();
        self.heading_trig.clear();
    }

    /// Whether a step over the particles should go to the thread pool: only with more than
    /// one thread (a one-thread pool would add a hand-off per step and no parallelism) and at
    /// least `min_particles` particles (below, dispatch costs more than the work).
    fn parallel(&self, min_particles: usize) -> bool {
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
            for (p, &trig) in out.iter_mut().zip(&self.heading_trig) {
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
        // FastSLAM 1.0: moments about particle 0's pose by chunks (as the segment
        // prediction accumulates them, so stepping and run() agree bit for bit).
        let reference = self.particles[0].pose;
        let (particles, weights, trig) = (&self.particles, &self.weights, &self.heading_trig);
        debug_assert_eq!(trig.len(), particles.len());
        let parts = chunk_results(self.pool.as_deref(), false, particles.len(), |range| {
            let mut m = PoseMoments::default();
            for i in range {
                let (s, c) = trig[i];
                m.add(&reference, &particles[i].pose, s, c, weights[i]);
            }
            m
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
        if let DataAssociation::MaximumLikelihood(_) = self.config.data_association {
            let map = &self.particles[self.best_particle()].map;
            return MapEstimate {
                ids: (0..map.len() as u64).collect(),
                means: map.iter().map(|lm| lm.mean).collect(),
                covariances: map.iter().map(|lm| lm.cov).collect(),
            };
        }
        let ids = self.association.ids().to_vec();
        let mut means = vec![Point::zeros(); ids.len()];
        let mut covariances = vec![Matrix2::zeros(); ids.len()];
        for (p, &w) in self.particles.iter().zip(&self.weights) {
            for (k, lm) in p.map.iter().enumerate() {
                means[k] += lm.mean * w;
            }
        }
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

    fn predict_unchecked(&mut self, control: &Control, dt: f64) {
        match self.config.proposal {
            Proposal::Optimal => {
                // Bailey's predict, Pv = Gv Pv Gv' + Gu Q Gu', once for every particle.
                let step = self.motion.body_motion(control, dt);
                self.pending.advance(&step, &self.motion_cov);
            }
            Proposal::Motion => {
                self.advance_motion(&[(*control, dt)], false);
            }
        }
    }

    /// FastSLAM 1.0: every particle through `steps`, each step drawing the particle's noisy
    /// control from the stream keyed by (draw, particle); with `estimates`, the estimate and
    /// covariance after each step (as [`ParticleFilter::estimate_with_covariance`] gives
    /// them). One fork for all the steps: particles are independent between updates.
    fn advance_motion(
        &mut self,
        steps: &[(Control, f64)],
        estimates: bool,
    ) -> Vec<(Pose, Matrix3<f64>)> {
        let first_draw = self.draws + 1;
        self.draws += steps.len() as u64;
        debug_assert_eq!(self.heading_trig.len(), self.particles.len());
        let sigma = self.config.motion_noise.sigma();
        let seed = self.config.seed;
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
            Control::new(control[0] + sigma[0] * nv, control[1] + sigma[1] * ng)
        };
        let advance = |i: usize, pose: &mut Pose, trig: &mut (f64, f64), j: usize| {
            *pose = motion
                .body_motion(&noisy_control(j, i), steps[j].1)
                .apply(pose, trig.0, trig.1);
            *trig = crate::trig::sin_cos(pose[2]);
        };
        // The reference of each step's moments: particle 0's pose then.
        let references: Vec<Pose> = if estimates {
            let (mut pose, mut trig) = (self.particles[0].pose, self.heading_trig[0]);
            (0..steps.len())
                .map(|j| {
                    advance(0, &mut pose, &mut trig, j);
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
        let chunk = |c: usize, ps: &mut [Particle], ts: &mut [(f64, f64)]| {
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
                        p.pose = motion.body_motion(&noisy[l], *dt).apply(&p.pose, t.0, t.1);
                        headings[l] = p.pose[2];
                    }
                    let (sin, cos) = crate::trig::sin_cos_lanes(headings);
                    for l in 0..LANES {
                        ts[k + l] = (sin[l], cos[l]);
                        if let Some(r) = reference {
                            m.add(r, &ps[k + l].pose, sin[l], cos[l], ws[k + l]);
                        }
                    }
                }
                for k in lanes_end..ps.len() {
                    advance(first + k, &mut ps[k].pose, &mut ts[k], j);
                    if let Some(r) = reference {
                        m.add(r, &ps[k].pose, ts[k].0, ts[k].1, ws[k]);
                    }
                }
                if reference.is_some() {
                    moments.push(m);
                }
            }
            moments
        };
        let parallel = self.parallel(PARALLEL_MIN_PREDICT);
        let parts = map_chunk_pairs(
            self.pool.as_deref(),
            parallel,
            &mut self.particles,
            &mut self.heading_trig,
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

    fn update_unchecked(&mut self, observations: &[(Measurement, u64)]) -> Result<UpdateReport> {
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
        let snapshot = (self.config.on_degenerate == OnDegenerate::Raise).then(|| self.state());
        // With known association, each particle is materialised inside the update's own pass
        // (one fork fewer per update, and the motion prior's density is shared); otherwise
        // first, since maximum-likelihood association needs every pose.
        let fused = self.config.data_association == DataAssociation::Known;
        let pending = if fused && !self.pending.is_empty() {
            Some(std::mem::take(&mut self.pending))
        } else {
            self.materialise();
            None
        };
        // The update leaves `heading_trig` either current (FastSLAM 1.0 keeps the poses;
        // FastSLAM 2.0 computes it for its new ones) or empty, for `begin_segment` to fill.
        let outcome = self.update_particles(observations, snapshot, pending);
        self.begin_segment();
        outcome
    }

    fn update_particles(
        &mut self,
        observations: &[(Measurement, u64)],
        snapshot: Option<FilterState>,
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
        let (shared, per_particle) = match self.config.data_association {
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
        let ml = match self.config.data_association {
            DataAssociation::MaximumLikelihood(ml) => Some(ml),
            DataAssociation::Known => None,
        };
        let weights_change =
            any_known || (ml.is_some() && associations.iter().any(|a| !a.new.is_empty()));
        let (seed, draw) = (self.config.seed, self.next_draw());
        let streams = KeyedStreams::new(seed, Domain::Particle, draw);
        self.swarm_history.clear();
        let step = ParticleUpdate {
            shared_prior: pending.as_ref().and_then(SharedPrior::new),
            sensor: &self.sensor,
            observation_cov: &self.observation_cov,
            proposal: self.config.proposal,
            weighting: self.config.weighting,
            new_landmark_log_likelihood: ml
                .map(|m| m.new_landmark_log_likelihood(&self.config.observation_noise.sigma())),
            feature_management: if ml.is_some() {
                self.config.feature_management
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
            .optimizer
            .as_ref()
            .filter(|s| s.iterations() > 0 && step.proposal == Proposal::Optimal && any_known);
        match swarm {
            None => {
                let trig = &self.heading_trig;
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
                let update = |i: usize, p: &mut Particle, log_w: &mut f64| {
                    let frame = pending.as_ref().and_then(|pd| pd.apply_to(p, trig[i]));
                    let mut rng = streams.get(i as u64);
                    count(step.apply(p, log_w, &mut rng, associations[i], frame));
                };
                let (pool, particles) = (self.pool.as_deref(), &mut self.particles);
                let log_weights = &mut self.log_weights;
                if step.proposal == Proposal::Optimal {
                    // FastSLAM 2.0 sampled new poses: their sines and cosines, which rotate the
                    // next segment's shared prediction, are taken here while each pose is in
                    // this core's cache, rather than in a pass of their own. Resampling
                    // reorders them with the particles.
                    self.heading_trig = map_particles_ahead(
                        pool,
                        parallel,
                        particles,
                        log_weights,
                        prefetch,
                        |i, p, w| {
                            update(i, p, w);
                            crate::trig::sin_cos(p.pose[2])
                        },
                    );
                } else {
                    // FastSLAM 1.0's update leaves the poses, and their sines and cosines, as
                    // they were.
                    for_each_particle_ahead(
                        pool,
                        parallel,
                        particles,
                        log_weights,
                        prefetch,
                        update,
                    );
                }
            }
            Some(swarm) => {
                // LSO / GFA-FastSLAM 2.0: sample every particle, move the samples as a swarm,
                // then weight and update the maps at the final poses. A particle with nothing
                // associated keeps its sample (its fitness is flat).
                let trig = &self.heading_trig;
                let proposals = map_particles_mut(
                    self.pool.as_deref(),
                    parallel,
                    &mut self.particles,
                    |i, p| {
                        let frame = pending.as_ref().and_then(|pd| pd.apply_to(p, trig[i]));
                        let mut rng = streams.get(i as u64);
                        step.propose(p, &mut rng, associations[i], frame)
                    },
                );
                let (moved, history) = optimize::move_particles(
                    swarm,
                    self.config.swarm_fitness,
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
                for_each_particle(
                    self.pool.as_deref(),
                    parallel,
                    &mut self.particles,
                    &mut self.log_weights,
                    |i, p, log_w| {
                        let (proposed, pose, assoc) = (&proposals[i], moved[i], associations[i]);
                        let increment = if pose == proposed.sample {
                            proposed.increment
                        } else {
                            step.weight_at(
                                proposed,
                                &pose,
                                step.log_likelihood(&p.map, &pose, assoc),
                            )
                        };
                        count(proposed.failures + step.finish(p, log_w, pose, increment, assoc));
                    },
                );
                // The poses moved.
                self.heading_trig.clear();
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
            self.set_state(before)?;
            return Err(Error::DegenerateWeights { update });
        }
        let neff = self.neff();
        report.neff = Some(neff);
        if neff < self.config.neff_threshold * self.particles.len() as f64 {
            self.resample();
            report.resampled = true;
        }
        Ok(report)
    }

    /// Everything that changes as the filter runs, for saving and restoring it (pickling):
    /// restoring a state into a filter built from the same configuration continues the run
    /// bit for bit.
    pub fn state(&self) -> FilterState {
        FilterState {
            particles: self.particles.clone(),
            pending: self.pending,
            log_weights: self.log_weights.clone(),
            association_ids: self.association.ids().to_vec(),
            draws: self.draws,
            resample_draws: self.resample_draws,
            stats: self.stats,
        }
    }

    /// Restores a [`FilterState`]: particle count as configured, finite poses and weights,
    /// landmark maps of the size the association table implies (known association).
    pub fn set_state(&mut self, state: FilterState) -> Result<()> {
        let n = self.config.n_particles;
        if state.particles.len() != n || state.log_weights.len() != n {
            return Err(Error::input(
                "state",
                format!(
                    "expected {n} particles and weights, got {} and {}",
                    state.particles.len(),
                    state.log_weights.len()
                ),
            ));
        }
        for (i, p) in state.particles.iter().enumerate() {
            let ok = p
                .pose
                .iter()
                .chain(p.pose_cov.iter())
                .all(|v| v.is_finite())
                && p.map
                    .iter()
                    .all(|lm| lm.mean.iter().chain(lm.cov.iter()).all(|v| v.is_finite()));
            if !ok {
                return Err(Error::input(
                    "state",
                    format!("particle {i}: expected finite poses, covariances and landmarks"),
                ));
            }
            if self.config.data_association == DataAssociation::Known
                && p.map.len() != state.association_ids.len()
            {
                return Err(Error::input(
                    "state",
                    format!(
                        "particle {i}: {} landmarks for {} known ids",
                        p.map.len(),
                        state.association_ids.len()
                    ),
                ));
            }
        }
        let pending_ok = state
            .pending
            .offset
            .iter()
            .chain(state.pending.cov.iter())
            .all(|v| v.is_finite())
            && (self.config.proposal == Proposal::Optimal || state.pending.is_empty());
        if !pending_ok {
            return Err(Error::input(
                "state",
                "expected a finite pending prediction (FastSLAM 2.0 only)",
            ));
        }
        if state
            .log_weights
            .iter()
            .any(|w| w.is_nan() || *w == f64::INFINITY)
        {
            return Err(Error::input(
                "state",
                "expected log weights that are finite or -inf",
            ));
        }
        let mut association = KnownAssociation::default();
        let ids: Vec<(Measurement, u64)> = state
            .association_ids
            .iter()
            .map(|&id| (Measurement::zeros(), id))
            .collect();
        association.associate(&ids);
        if association.ids() != state.association_ids.as_slice() {
            return Err(Error::input("state", "expected distinct landmark ids"));
        }
        let cell = match self.config.data_association {
            DataAssociation::MaximumLikelihood(ml) => ml.search_radius,
            DataAssociation::Known => 0.0,
        };
        self.particles = state.particles;
        for p in &mut self.particles {
            let mut index = grid::GridIndex::new(cell);
            if cell > 0.0 {
                index.rebuild(p.map.iter());
            }
            p.index = Arc::new(index);
        }
        self.log_weights = state.log_weights;
        self.association = association;
        self.draws = state.draws;
        self.resample_rng = stream(self.config.seed, Domain::Filter);
        self.resample_rng.advance(u128::from(state.resample_draws));
        self.resample_draws = state.resample_draws;
        self.stats = state.stats;
        self.swarm_history.clear();
        self.pending = state.pending;
        self.heading_trig.clear();
        let degenerate_before = self.stats.degenerate_resets;
        if self.normalise() {
            // All -inf: restore the counters as saved.
            self.stats.degenerate_resets = degenerate_before;
        }
        self.begin_segment();
        Ok(())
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

    /// Runs a whole log from the start pose: `controls[k]` for `dts[k]`, then the
    /// observations whose `step` is `k`. Resets the filter first; on return the filter holds
    /// the final state, so stepping can continue from it.
    ///
    /// Errors (state untouched): lengths that differ, a non-finite control, a `dt` <= 0,
    /// observations not ordered by step or past the last step, or an invalid observation.
    pub fn run(
        &mut self,
        controls: &[Control],
        dts: &[f64],
        observations: &[Observation],
    ) -> Result<RunOutput> {
        validate_run(controls, dts, observations)?;
        for (k, c) in controls.iter().enumerate() {
            self.motion.validate_control(c).map_err(|e| match e {
                Error::InvalidInput { name, reason } => {
                    Error::input(format!("{name} at step {k}"), reason)
                }
                other => other,
            })?;
        }
        self.reset();
        // The whole run inside the pool, with the other workers polling for work: the passes
        // then start from a pool thread, a fork to a worker that is awake rather than a
        // hand-off to sleeping workers at every step (see `fork`).
        let poll = self.parallel(PARALLEL_MIN_UPDATE.min(PARALLEL_MIN_PREDICT));
        match self.pool.clone() {
            Some(pool) if pool.current_num_threads() > 1 => pool.install(|| {
                let _polling = poll.then(|| fork::Polling::start(&pool));
                self.run_steps(controls, dts, observations)
            }),
            _ => self.run_steps(controls, dts, observations),
        }
    }

    fn run_steps(
        &mut self,
        controls: &[Control],
        dts: &[f64],
        observations: &[Observation],
    ) -> Result<RunOutput> {
        let steps = controls.len();
        let mut out = RunOutput {
            estimates: Vec::with_capacity(steps),
            covariances: Vec::with_capacity(steps),
            neff: Vec::new(),
            neff_steps: Vec::new(),
            resampled: Vec::new(),
            map: MapEstimate {
                ids: Vec::new(),
                means: Vec::new(),
                covariances: Vec::new(),
            },
            stats: FilterStats::default(),
            swarm: Vec::new(),
        };
        let mut cursor = 0;
        let mut batch: Vec<(Measurement, u64)> = Vec::new();
        let mut k = 0;
        while k < steps {
            // FastSLAM 1.0 predicts the steps up to the next update in one go (bounded, so
            // the per-step moments stay small); FastSLAM 2.0's prediction is O(1) per step.
            let (last, mut ahead) = match self.config.proposal {
                Proposal::Motion => {
                    let next = observations.get(cursor).map_or(usize::MAX, |o| o.step);
                    let last = next.min(steps - 1).min(k + MAX_SEGMENT - 1);
                    let segment: Vec<(Control, f64)> =
                        (k..=last).map(|j| (controls[j], dts[j])).collect();
                    (last, self.advance_motion(&segment, true).into_iter())
                }
                Proposal::Optimal => {
                    self.predict_unchecked(&controls[k], dts[k]);
                    (k, Vec::new().into_iter())
                }
            };
            for j in k..=last {
                let estimate = ahead.next();
                if j == last {
                    self.observe_step(j, observations, &mut cursor, &mut batch, &mut out)?;
                }
                let (estimate, covariance) = match estimate {
                    Some(e) if batch.is_empty() || j < last => e,
                    _ => self.estimate_with_covariance(),
                };
                out.covariances.push(covariance);
                out.estimates.push(estimate);
            }
            k = last + 1;
        }
        out.map = self.map();
        out.stats = self.stats;
        Ok(out)
    }

    /// The update of step `k` in a run, if it has observations (left in `batch`).
    fn observe_step(
        &mut self,
        k: usize,
        observations: &[Observation],
        cursor: &mut usize,
        batch: &mut Vec<(Measurement, u64)>,
        out: &mut RunOutput,
    ) -> Result<()> {
        batch.clear();
        while *cursor < observations.len() && observations[*cursor].step == k {
            let o = &observations[*cursor];
            batch.push((
                Measurement::new(o.measurement[0], wrap_angle(o.measurement[1])),
                o.id,
            ));
            *cursor += 1;
        }
        if !batch.is_empty() {
            let report = self.update_unchecked(batch)?;
            out.swarm.extend(self.swarm_history.iter().map(|s| (k, *s)));
            if let Some(neff) = report.neff {
                out.neff.push(neff);
                out.neff_steps.push(k);
                out.resampled.push(report.resampled);
            }
        }
        Ok(())
    }

    fn next_draw(&mut self) -> u64 {
        self.draws += 1;
        self.draws
    }

    /// Normalises the weights (largest log weight becomes 0). Returns true when every
    /// weight had underflowed (or was NaN) and the weights were reset to uniform.
    fn normalise(&mut self) -> bool {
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

    fn resample(&mut self) {
        let (rng, count) = (&mut self.resample_rng, &mut self.resample_draws);
        // One u64 per uniform: `count` lets a restored state advance a fresh stream to here.
        let indices = self.config.resampling.resample(&self.weights, || {
            *count += 1;
            rng.random::<f64>()
        });
        if self.parallel(PARALLEL_MIN_UPDATE) {
            // The copies in parallel. The old set is dropped on this thread: dropping it (a
            // free per tree node of the particles not drawn) while the other thread frees or
            // allocates, both wait on the allocator's locks (on two threads at 1,000
            // particles: 30,000-60,000 context switches per five runs, dropped in parallel or
            // by a background job, against under 2,000).
            let old = std::mem::take(&mut self.particles);
            let pool = self.pool.as_deref();
            let work = || map_task_chunks(indices.chunks(MIN_TASK), |_, &i| old[i].clone());
            self.particles = in_pool(pool, work);
            drop(old);
        } else {
            self.particles = indices.iter().map(|&i| self.particles[i].clone()).collect();
        }
        if self.heading_trig.len() == indices.len() {
            self.heading_trig = indices.iter().map(|&i| self.heading_trig[i]).collect();
        }
        let n = self.particles.len() as f64;
        self.log_weights.iter_mut().for_each(|w| *w = 0.0);
        self.weights.iter_mut().for_each(|w| *w = 1.0 / n);
        self.stats.resamples += 1;
    }
}

/// The per-particle part of an observation update, shared read-only by all workers.
struct ParticleUpdate<'a> {
    /// The motion prior's density shared by the particles whose covariance is the shared
    /// prediction's (known association; `None` otherwise or when that is singular).
    shared_prior: Option<SharedPrior>,
    sensor: &'a RangeBearing,
    observation_cov: &'a Matrix2<f64>,
    proposal: Proposal,
    weighting: Weighting,
    /// Maximum-likelihood association: the log-likelihood credited per new landmark.
    new_landmark_log_likelihood: Option<f64>,
    /// Maximum-likelihood association: feature management, if configured.
    feature_management: Option<FeatureManagement>,
}

/// What a landmark's likelihood factor needs from a position: range and world-frame
/// direction of the landmark, and the innovation covariance `Hf Pf Hf' + R`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PositionTerm {
    pub range: f64,
    pub direction: f64,
    /// `N(0, Hf Pf Hf' + R)`, or `None` when that is not positive definite.
    pub density: Option<gaussian::Gaussian2>,
}

/// The FastSLAM 2.0 proposal of one particle at one update, kept between the sampling and
/// the landmark updates so a swarm step can move the sample in between.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Proposed {
    /// The predicted pose and its covariance before this update.
    pub prior_pose: Pose,
    pub prior_cov: Matrix3<f64>,
    /// `(sin, cos)` of the heading that rotates the shared prediction into `prior_cov`, when
    /// that is all `prior_cov` is (see [`SharedPrior`]).
    pub prior_frame: Option<(f64, f64)>,
    /// The proposal's mean and covariance.
    pub mean: Pose,
    pub cov: Matrix3<f64>,
    /// The draw from the proposal.
    pub sample: Pose,
    /// `log q(sample)` when the proposal's covariance was positive definite.
    pub sample_log_density: Option<f64>,
    /// Log-likelihood of the observations at the sample under the particle's map.
    pub log_likelihood: f64,
    /// The log-weight increment at the sample.
    pub increment: f64,
    /// EKF steps skipped while building the proposal.
    pub failures: u64,
}

impl ParticleUpdate<'_> {
    /// `sum log N(z - h(pose, m); 0, Hf Pf Hf' + R)` over the particle's associated
    /// observations (Bailey's `likelihood_given_xv`); also the swarm's fitness.
    pub(crate) fn log_likelihood(&self, map: &LandmarkMap, pose: &Pose, assoc: &Associated) -> f64 {
        let mut total = 0.0;
        for (z, slot) in &assoc.known {
            total += self.factor(&self.position_term(&map[*slot], pose), z, pose[2]);
        }
        total
    }

    /// The heading-free part of a landmark's likelihood factor at `pose`'s position (`Hf`
    /// depends on the position only), so candidates that differ only in heading share it.
    #[inline]
    pub(crate) fn position_term(&self, landmark: &Landmark, pose: &Pose) -> PositionTerm {
        let (range, direction, hf) = self.sensor.position_part(pose[0], pose[1], &landmark.mean);
        let cov = ekf::innovation_cov(&hf, &(landmark.cov * hf.transpose()), self.observation_cov);
        PositionTerm {
            range,
            direction,
            density: gaussian::Gaussian2::new(&cov),
        }
    }

    /// `log N(z - h; 0, Sf)` from a [`PositionTerm`] and the heading.
    #[inline]
    pub(crate) fn factor(&self, term: &PositionTerm, z: &Measurement, heading: f64) -> f64 {
        let predicted = self.sensor.at_heading(term.range, term.direction, heading);
        let residual = self.sensor.residual(z, &predicted);
        term.density
            .map_or(f64::NEG_INFINITY, |g| g.log_density(&residual))
    }

    /// Steps 1-3 of FastSLAM 2.0 for a particle with mapped observations: Bailey's
    /// `sample_proposal` (sequential EKF updates of the pose, one sample, its weight).
    pub(crate) fn propose(
        &self,
        p: &Particle,
        rng: &mut impl rand::Rng,
        assoc: &Associated,
        prior_frame: Option<(f64, f64)>,
    ) -> Proposed {
        let mut proposed = self.sample_proposal(p, rng, assoc, prior_frame);
        let log_likelihood = self.log_likelihood(&p.map, &proposed.sample, assoc);
        proposed.log_likelihood = log_likelihood;
        if self.weighting == Weighting::Sample {
            proposed.increment = self.sample_weight(&proposed, &proposed.sample, log_likelihood);
        }
        proposed
    }

    /// Steps 1-2: the proposal by sequential EKF updates of the pose, and one draw from it.
    /// `log_likelihood` is left at 0 and `increment` is the marginal likelihood (Weighting::
    /// Marginal's weight; computed only then).
    fn sample_proposal(
        &self,
        p: &Particle,
        rng: &mut impl rand::Rng,
        assoc: &Associated,
        prior_frame: Option<(f64, f64)>,
    ) -> Proposed {
        let (prior_pose, prior_cov) = (p.pose, p.pose_cov);
        let (mut mean, mut cov) = (prior_pose, prior_cov);
        let mut marginal = 0.0;
        let mut failures = 0;
        let marginal_weight = self.weighting == Weighting::Marginal;
        for (z, slot) in &assoc.known {
            match ekf::update_pose_proposal(
                self.sensor,
                &mut mean,
                &mut cov,
                &p.map[*slot],
                z,
                self.observation_cov,
            ) {
                Some(innovation) if marginal_weight => marginal += innovation.log_likelihood(),
                Some(_) => {}
                None => failures += 1,
            }
        }
        let (sample, sample_log_density) = sample_pose(&mean, &cov, rng);
        Proposed {
            prior_pose,
            prior_cov,
            prior_frame,
            mean,
            cov,
            sample,
            sample_log_density,
            log_likelihood: 0.0,
            increment: marginal,
            failures,
        }
    }

    /// The log weight increment of a pose: `likelihood * prior / proposal` there for
    /// [`Weighting::Sample`]; the marginal likelihood (independent of the pose) otherwise.
    pub(crate) fn weight_at(&self, proposed: &Proposed, pose: &Pose, log_likelihood: f64) -> f64 {
        match self.weighting {
            Weighting::Sample => self.sample_weight(proposed, pose, log_likelihood),
            Weighting::Marginal => proposed.increment,
        }
    }

    /// `log N(pose - prior_pose; 0, prior_cov)`: the motion prior's density (the shared one
    /// when the proposal has a frame for it).
    pub(crate) fn prior_log_density(&self, proposed: &Proposed, pose: &Pose) -> f64 {
        let d = pose_difference(pose, &proposed.prior_pose);
        match (&self.shared_prior, proposed.prior_frame) {
            (Some(shared), Some(frame)) => shared.log_density(&d, frame),
            _ => log_density3(&d, &proposed.prior_cov),
        }
    }

    fn sample_weight(&self, proposed: &Proposed, pose: &Pose, log_likelihood: f64) -> f64 {
        let prior = self.prior_log_density(proposed, pose);
        let proposal = match proposed.sample_log_density {
            Some(at_sample) if *pose == proposed.sample => at_sample,
            _ => log_density3(&pose_difference(pose, &proposed.mean), &proposed.cov),
        };
        log_likelihood + prior - proposal
    }

    /// Steps 4-6 at the final pose: weight, landmark EKF updates, new landmarks, feature
    /// management. Returns the EKF steps skipped.
    pub(crate) fn finish(
        &self,
        p: &mut Particle,
        log_w: &mut f64,
        pose: Pose,
        increment: f64,
        assoc: &Associated,
    ) -> u64 {
        let mut failures = 0;
        *log_w += increment;
        p.pose = pose;
        p.pose_cov = Matrix3::zeros();
        for (z, slot) in &assoc.known {
            if self.update_indexed(p, *slot, z).is_none() {
                failures += 1;
            }
        }
        self.add_new_landmarks(p, log_w, assoc);
        failures
    }

    /// The landmark EKF update at the particle's pose, keeping its grid index in step.
    fn update_indexed(&self, p: &mut Particle, slot: usize, z: &Measurement) -> Option<Innovation> {
        let landmark = p.map.get_mut(slot);
        let before = landmark.mean;
        let innovation =
            ekf::update_landmark(self.sensor, landmark, &p.pose, z, self.observation_cov);
        let after = landmark.mean;
        if p.index.cell() > 0.0 {
            Arc::make_mut(&mut p.index).moved(slot, &before, &after);
        }
        innovation
    }

    /// Initialises the new landmarks from the particle's pose (credited with the
    /// new-landmark likelihood under maximum-likelihood association), then manages features.
    fn add_new_landmarks(&self, p: &mut Particle, log_w: &mut f64, assoc: &Associated) {
        let first_new = p.map.len();
        if !assoc.new.is_empty() {
            let map = &mut p.map;
            map.extend(
                assoc
                    .new
                    .iter()
                    .map(|z| ekf::init_landmark(self.sensor, &p.pose, z, self.observation_cov)),
            );
            if p.index.cell() > 0.0 {
                let index = Arc::make_mut(&mut p.index);
                for (slot, lm) in map.iter().enumerate().skip(first_new) {
                    index.insert(slot, &lm.mean);
                }
            }
            if let Some(p0) = self.new_landmark_log_likelihood {
                *log_w += p0 * assoc.new.len() as f64;
            }
        }
        if let Some(fm) = &self.feature_management {
            let seen: Vec<usize> = assoc.known.iter().map(|(_, slot)| *slot).collect();
            let pose = p.pose;
            let deleted = fm.apply(self.sensor, &mut p.map, &p.index, &pose, &seen, first_new);
            if deleted && p.index.cell() > 0.0 {
                Arc::make_mut(&mut p.index).rebuild(p.map.iter());
            }
        }
    }

    /// The whole update of one particle when no swarm step runs; returns the EKF steps
    /// skipped.
    fn apply(
        &self,
        p: &mut Particle,
        log_w: &mut f64,
        rng: &mut impl rand::Rng,
        assoc: &Associated,
        prior_frame: Option<(f64, f64)>,
    ) -> u64 {
        let known = &assoc.known;
        match self.proposal {
            Proposal::Optimal if !known.is_empty() => {
                // As propose + finish, with the likelihood at the sample taken from the
                // landmark updates' innovations (same pose, same prior landmarks).
                let mut proposed = self.sample_proposal(p, rng, assoc, prior_frame);
                let mut failures = proposed.failures;
                p.pose = proposed.sample;
                p.pose_cov = Matrix3::zeros();
                let mut log_likelihood = 0.0;
                for (z, slot) in known {
                    log_likelihood += match self.update_indexed(p, *slot, z) {
                        Some(innovation) => innovation.log_likelihood(),
                        None => {
                            failures += 1;
                            ekf::landmark_innovation(
                                self.sensor,
                                &p.map[*slot],
                                &p.pose,
                                z,
                                self.observation_cov,
                            )
                            .log_likelihood()
                        }
                    };
                }
                proposed.log_likelihood = log_likelihood;
                if self.weighting == Weighting::Sample {
                    proposed.increment =
                        self.sample_weight(&proposed, &proposed.sample, log_likelihood);
                }
                *log_w += proposed.increment;
                self.add_new_landmarks(p, log_w, assoc);
                failures
            }
            Proposal::Optimal => {
                // Nothing mapped observed: sample the pose from its prediction before mapping
                // (and before feature management, which needs a pose).
                if !assoc.new.is_empty() || self.feature_management.is_some() {
                    p.pose = sample_pose(&p.pose, &p.pose_cov, rng).0;
                    p.pose_cov = Matrix3::zeros();
                }
                self.add_new_landmarks(p, log_w, assoc);
                0
            }
            Proposal::Motion => {
                let mut failures = 0;
                for (z, slot) in known {
                    match self.update_indexed(p, *slot, z) {
                        Some(innovation) => *log_w += innovation.log_likelihood(),
                        None => failures += 1,
                    }
                }
                self.add_new_landmarks(p, log_w, assoc);
                failures
            }
        }
    }
}

/// A draw from `N(mean, cov)`, heading wrapped, and its log density when `cov` is positive
/// definite.
fn sample_pose(mean: &Pose, cov: &Matrix3<f64>, rng: &mut impl rand::Rng) -> (Pose, Option<f64>) {
    let n = Vector3::new(
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
    );
    let (root, log_det) = gaussian::sqrt_psd3_log_det(cov);
    let x = mean + root * n;
    let density = log_det.map(|d| gaussian::log_density3_of_draw(&n, d));
    (Pose::new(x[0], x[1], wrap_angle(x[2])), density)
}

/// `a - b` with the heading difference wrapped.
#[inline]
pub fn pose_difference(a: &Pose, b: &Pose) -> Vector3<f64> {
    Vector3::new(a[0] - b[0], a[1] - b[1], wrap_angle(a[2] - b[2]))
}

/// Most control steps FastSLAM 1.0 predicts in one go (between updates).
const MAX_SEGMENT: usize = 64;

/// `work` inside `pool`; without one, on the calling thread (the passes in it then fork on
/// rayon's global pool).
fn in_pool<R: Send>(pool: Option<&rayon::ThreadPool>, work: impl FnOnce() -> R + Send) -> R {
    match pool {
        Some(pool) => pool.install(work),
        None => work(),
    }
}

/// Particles per chunk of a parallel pass over the particles: smaller chunks cost more in
/// claiming than they save in balance.
const MIN_TASK: usize = 128;

/// Particles per chunk of a reduction: sums run over these fixed chunks and are combined in
/// chunk order, so a reduction gives the same bits on any number of threads.
const CHUNK: usize = 256;

/// Particles advanced side by side in FastSLAM 1.0's prediction.
const LANES: usize = 4;

/// `f` over the chunks `0..CHUNK, CHUNK..2 CHUNK, ...` of `0..n`, in order; on the pool when
/// `parallel` and there is more than one chunk.
pub(crate) fn chunk_results<T, F>(
    pool: Option<&rayon::ThreadPool>,
    parallel: bool,
    n: usize,
    f: F,
) -> Vec<T>
where
    T: Send,
    F: Fn(std::ops::Range<usize>) -> T + Send + Sync,
{
    let ranges: Vec<std::ops::Range<usize>> = (0..n)
        .step_by(CHUNK)
        .map(|s| s..(s + CHUNK).min(n))
        .collect();
    if !parallel || ranges.len() < 2 {
        return ranges.into_iter().map(f).collect();
    }
    let work = || fork::map_chunks(ranges.into_iter(), |_, r| f(r));
    in_pool(pool, work)
}

/// `f(chunk index, a chunk, b chunk)` over the matching `CHUNK`-long chunks of `a` and `b`,
/// results in chunk order; on the pool when `parallel`.
fn map_chunk_pairs<A, B, T, F>(
    pool: Option<&rayon::ThreadPool>,
    parallel: bool,
    a: &mut [A],
    b: &mut [B],
    f: F,
) -> Vec<T>
where
    A: Send,
    B: Send,
    T: Send,
    F: Fn(usize, &mut [A], &mut [B]) -> T + Send + Sync,
{
    if !parallel {
        return a
            .chunks_mut(CHUNK)
            .zip(b.chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, (x, y))| f(c, x, y))
            .collect();
    }
    let work = || {
        fork::map_chunks(a.chunks_mut(CHUNK).zip(b.chunks_mut(CHUNK)), |c, (x, y)| {
            f(c, x, y)
        })
    };
    in_pool(pool, work)
}

/// `f(i, particle, extra)` for every particle and its entry of `extra` (a log weight, a
/// heading's trigonometry), on the pool when `parallel`.
fn for_each_particle<T, F>(
    pool: Option<&rayon::ThreadPool>,
    parallel: bool,
    particles: &mut [Particle],
    log_weights: &mut [T],
    f: F,
) where
    T: Send,
    F: Fn(usize, &mut Particle, &mut T) + Send + Sync,
{
    for_each_particle_ahead(pool, parallel, particles, log_weights, |_, _| {}, f);
}

/// `f(i, particle)` for every particle, which it may change, results in particle order; on
/// the pool when `parallel`.
fn map_particles_mut<T, F>(
    pool: Option<&rayon::ThreadPool>,
    parallel: bool,
    particles: &mut [Particle],
    f: F,
) -> Vec<T>
where
    T: Send,
    F: Fn(usize, &mut Particle) -> T + Send + Sync,
{
    if !parallel {
        return particles
            .iter_mut()
            .enumerate()
            .map(|(i, p)| f(i, p))
            .collect();
    }
    in_pool(pool, || map_task_chunks(particles.chunks_mut(MIN_TASK), &f))
}

/// As [`for_each_particle`], calling `ahead(particle k + 2, 0)` and `ahead(particle k + 1, 1)`
/// before particle `k`: prefetches that start each particle's memory loads early.
fn for_each_particle_ahead<T, A, F>(
    pool: Option<&rayon::ThreadPool>,
    parallel: bool,
    particles: &mut [Particle],
    log_weights: &mut [T],
    ahead: A,
    f: F,
) where
    T: Send,
    A: Fn(&Particle, u32) + Send + Sync,
    F: Fn(usize, &mut Particle, &mut T) + Send + Sync,
{
    // `()` results: the vectors hold no memory.
    map_particles_ahead(pool, parallel, particles, log_weights, ahead, f);
}

/// [`for_each_particle_ahead`] that keeps `f`'s result for every particle, in particle order.
fn map_particles_ahead<T, R, A, F>(
    pool: Option<&rayon::ThreadPool>,
    parallel: bool,
    particles: &mut [Particle],
    log_weights: &mut [T],
    ahead: A,
    f: F,
) -> Vec<R>
where
    T: Send,
    R: Send,
    A: Fn(&Particle, u32) + Send + Sync,
    F: Fn(usize, &mut Particle, &mut T) -> R + Send + Sync,
{
    let run = |start: usize, ps: &mut [Particle], ws: &mut [T]| {
        debug_assert_eq!(ps.len(), ws.len());
        let mut out = Vec::with_capacity(ps.len());
        for k in 0..ps.len().min(ws.len()) {
            if let Some(p) = ps.get(k + 2) {
                ahead(p, 0);
            }
            if let Some(p) = ps.get(k + 1) {
                ahead(p, 1);
            }
            out.push(f(start + k, &mut ps[k], &mut ws[k]));
        }
        out
    };
    if !parallel {
        return run(0, particles, log_weights);
    }
    let n = particles.len();
    let chunks = particles
        .chunks_mut(MIN_TASK)
        .zip(log_weights.chunks_mut(MIN_TASK));
    let work = || fork::map_chunks(chunks, |c, (ps, ws)| run(c * MIN_TASK, ps, ws));
    concat_parts(in_pool(pool, work), n)
}

fn map_particles<T, F>(
    pool: Option<&rayon::ThreadPool>,
    parallel: bool,
    particles: &[Particle],
    f: F,
) -> Vec<T>
where
    T: Send,
    F: Fn(usize, &Particle) -> T + Send + Sync,
{
    if !parallel {
        return particles.iter().enumerate().map(|(i, p)| f(i, p)).collect();
    }
    in_pool(pool, || map_task_chunks(particles.chunks(MIN_TASK), &f))
}

/// `f(i, item i)` over items given as consecutive chunks of `MIN_TASK`, results in order; on
/// the current pool.
fn map_task_chunks<C, T, F>(chunks: C, f: F) -> Vec<T>
where
    C: ExactSizeIterator + Send,
    C::Item: IntoIterator + Send,
    T: Send,
    F: Fn(usize, <C::Item as IntoIterator>::Item) -> T + Sync,
{
    let parts = fork::map_chunks(chunks, |c, chunk| {
        let first = c * MIN_TASK;
        chunk
            .into_iter()
            .enumerate()
            .map(|(k, x)| f(first + k, x))
            .collect::<Vec<T>>()
    });
    let n = parts.iter().map(Vec::len).sum();
    concat_parts(parts, n)
}

/// The chunks' results as one vector of `n`: one block copy per chunk (`append`), not a move
/// per item through `flatten`.
fn concat_parts<T>(parts: Vec<Vec<T>>, n: usize) -> Vec<T> {
    let mut out = Vec::with_capacity(n);
    for mut part in parts {
        out.append(&mut part);
    }
    out
}

pub(crate) fn validate_control(control: &Control, dt: f64) -> Result<()> {
    finite("control", control.as_slice())?;
    if control.iter().any(|c| c.abs() > MAX_MAGNITUDE) {
        return Err(Error::input(
            "control",
            format!(
                "expected components within +-{MAX_MAGNITUDE:e}, got [{}, {}]",
                control[0], control[1]
            ),
        ));
    }
    if !(dt.is_finite() && dt > 0.0 && dt <= MAX_MAGNITUDE) {
        return Err(Error::input(
            "dt",
            format!("expected a finite time step > 0 s and <= {MAX_MAGNITUDE:e} s, got {dt}"),
        ));
    }
    Ok(())
}

pub(crate) fn validate_observations(name: &str, observations: &[(Measurement, u64)]) -> Result<()> {
    for (k, (z, id)) in observations.iter().enumerate() {
        if !(z[0].is_finite() && z[0] > 0.0 && z[0] <= MAX_MAGNITUDE) {
            return Err(Error::input(
                name,
                format!(
                    "row {k}: expected a finite range > 0 m and <= {MAX_MAGNITUDE:e} m, got {}",
                    z[0]
                ),
            ));
        }
        if !(z[1].is_finite() && z[1].abs() <= MAX_BEARING) {
            return Err(Error::input(
                name,
                format!(
                    "row {k}: expected a finite bearing within [-4 pi, 4 pi] rad, got {}",
                    z[1]
                ),
            ));
        }
        if observations[..k].iter().any(|(_, other)| other == id) {
            return Err(Error::input(
                name,
                format!("row {k}: landmark id {id} appears twice in one update"),
            ));
        }
    }
    Ok(())
}

pub(crate) fn validate_run(
    controls: &[Control],
    dts: &[f64],
    observations: &[Observation],
) -> Result<()> {
    if controls.len() != dts.len() {
        return Err(Error::input(
            "dts",
            format!(
                "expected one time step per control ({}), got {}",
                controls.len(),
                dts.len()
            ),
        ));
    }
    for (k, (c, &dt)) in controls.iter().zip(dts).enumerate() {
        validate_control(c, dt).map_err(|e| match e {
            Error::InvalidInput { name, reason } => {
                Error::input(format!("{name} at step {k}"), reason)
            }
            other => other,
        })?;
    }
    let mut start = 0;
    while start < observations.len() {
        let step = observations[start].step;
        if step >= controls.len() {
            return Err(Error::input(
                "observations",
                format!(
                    "row {start}: step {step} is past the last control step {}",
                    controls.len().saturating_sub(1)
                ),
            ));
        }
        let mut end = start;
        while end < observations.len() && observations[end].step == step {
            end += 1;
        }
        if end < observations.len() && observations[end].step < step {
            return Err(Error::input(
                "observations",
                format!(
                    "row {end}: expected rows ordered by step, got step {} after {step}",
                    observations[end].step
                ),
            ));
        }
        let batch: Vec<(Measurement, u64)> = observations[start..end]
            .iter()
            .map(|o| (o.measurement, o.id))
            .collect();
        validate_observations("observations", &batch).map_err(|e| match e {
            Error::InvalidInput { reason, .. } => {
                Error::input("observations", format!("at step {step}, {reason}"))
            }
            other => other,
        })?;
        start = end;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
                // begin_segment has run: the trigonometry is present either way.
                assert_eq!(f.heading_trig.len(), n);
                for (i, (p, trig)) in f.particles.iter().zip(&f.heading_trig).enumerate() {
                    let want = crate::trig::sin_cos(p.pose[2]);
                    assert_eq!(
                        (trig.0.to_bits(), trig.1.to_bits()),
                        (want.0.to_bits(), want.1.to_bits()),
                        "n = {n}, update {k}, particle {i}, swarm {swarm}"
                    );
                }
            }
            assert_eq!(resampled > 0, neff_threshold > 0.0, "n = {n}");
        }
        Ok(())
    }

    /// FastSLAM 1.0's segment prediction (256-particle chunks, four lanes, the remainder)
    /// moves each particle exactly as predicting it alone, step by step, with its own
    /// stream; each step's estimate is the weighted moments summed in particle order, chunk
    /// by chunk; and the heading trigonometry left behind is that of the final headings.
    #[test]
    fn segment_prediction_moves_each_particle_as_if_alone() -> Result<()> {
        let model = Bicycle::new(4.0)?;
        let bits = |p: &Pose| p.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        for n in [1, 3, 4, 5, 259, 1003] {
            let config = FilterConfig::new(Proposal::Motion)
                .with_n_particles(n)?
                .with_seed(7);
            let mut f = ParticleFilter::new(config, model)?;
            // Distinct poses and weights, so that a lane taking another's value shows.
            for (i, p) in f.particles.iter_mut().enumerate() {
                let x = i as f64;
                p.pose = Pose::new(0.1 * x, -0.05 * x, wrap_angle(3.0 + 0.37 * x));
            }
            f.heading_trig = f
                .particles
                .iter()
                .map(|p| crate::trig::sin_cos(p.pose[2]))
                .collect();
            f.weights = (0..n).map(|i| 1.0 + (i % 7) as f64).collect();
            let steps: Vec<(Control, f64)> = (0..5)
                .map(|j| (Control::new(3.0, 0.1 * f64::from(j) - 0.2), 0.025))
                .collect();
            let mut poses: Vec<Pose> = f.particles.iter().map(|p| p.pose).collect();
            let (first_draw, sigma) = (f.draws + 1, f.config.motion_noise.sigma());
            let estimates = f.advance_motion(&steps, true);
            assert_eq!(estimates.len(), steps.len());
            for (j, ((u, dt), (mean, cov))) in steps.iter().zip(&estimates).enumerate() {
                let streams = KeyedStreams::new(7, Domain::Particle, first_draw + j as u64);
                for (i, pose) in poses.iter_mut().enumerate() {
                    let mut rng = streams.get(i as u64);
                    let nv: f64 = rng.sample(StandardNormal);
                    let ng: f64 = rng.sample(StandardNormal);
                    let noisy = Control::new(u[0] + sigma[0] * nv, u[1] + sigma[1] * ng);
                    *pose = model.predict(pose, &noisy, *dt);
                }
                let reference = poses[0];
                let mut total = PoseMoments::default();
                for (ps, ws) in poses.chunks(CHUNK).zip(f.weights.chunks(CHUNK)) {
                    let mut m = PoseMoments::default();
                    for (p, w) in ps.iter().zip(ws) {
                        let (sin, cos) = crate::trig::sin_cos(p[2]);
                        m.add(&reference, p, sin, cos, *w);
                    }
                    total.combine(&m);
                }
                let (want_mean, want_cov) = total.estimate(&reference);
                assert_eq!(bits(mean), bits(&want_mean), "n = {n}, step {j}");
                let cov_bits = |c: &Matrix3<f64>| c.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(cov_bits(cov), cov_bits(&want_cov), "n = {n}, step {j}");
            }
            for (i, (p, pose)) in f.particles.iter().zip(&poses).enumerate() {
                assert_eq!(bits(&p.pose), bits(pose), "n = {n}, particle {i}");
                assert_eq!(f.heading_trig[i], crate::trig::sin_cos(pose[2]));
            }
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

    #[test]
    fn a_restored_state_continues_bit_for_bit() -> Result<()> {
        let config = FilterConfig::new(Proposal::Optimal)
            .with_n_particles(30)?
            .with_seed(5)
            .with_neff_threshold(1.0)?;
        let mut a = ParticleFilter::new(config.clone(), Bicycle::new(4.0)?)?;
        let mut b = ParticleFilter::new(config, Bicycle::new(4.0)?)?;
        let steps = |f: &mut ParticleFilter, k0: usize, k1: usize| -> Result<()> {
            for k in k0..k1 {
                f.predict(&Control::new(3.0, 0.05), 0.025)?;
                if k % 9 == 8 {
                    f.update(&[
                        (Measurement::new(10.0 - 0.01 * k as f64, 0.2), 0),
                        (Measurement::new(20.0, -0.4), 1),
                    ])?;
                }
            }
            Ok(())
        };
        steps(&mut a, 0, 100)?;
        b.set_state(a.state())?;
        steps(&mut a, 100, 200)?;
        steps(&mut b, 100, 200)?;
        assert!(a.stats().resamples > 0);
        assert_eq!(a.state(), b.state());
        Ok(())
    }
}
