//! Validated configuration of the particle filters.

use std::sync::Arc;

use super::association::{FeatureManagement, MaximumLikelihood};
use super::map::GivenMap;
use super::swarm_step::{SwarmFitness, SwarmStep};
use crate::error::{Error, Result};
use crate::models::{noise_period, Noise2, DEFAULT_NOISE_DT};
use crate::resampling::ResamplingScheme;
use crate::Pose;

/// The largest particle set a filter takes: each particle holds a pose, a map and its
/// streams, so far beyond this the allocation alone would exhaust the memory of a machine.
pub const MAX_PARTICLES: usize = 10_000_000;

/// How a particle's pose is drawn at each step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Proposal {
    /// FastSLAM 1.0 (Montemerlo et al. 2002): each particle samples its own noisy control
    /// from the motion model; the weight is the observation likelihood.
    Motion,
    /// FastSLAM 2.0 (Montemerlo et al. 2003): the pose is predicted in mean and covariance,
    /// and at each observation sampled from the EKF posterior given the mapped observations.
    Optimal,
}

/// The FastSLAM 2.0 importance weight.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weighting {
    /// `likelihood * prior / proposal` evaluated at the sampled pose (Bailey's
    /// `sample_proposal`, the code behind the paper's numbers). The default.
    Sample,
    /// The marginal likelihood `N(z; h(prior), Hv Pv Hv' + Hf Pf Hf' + R)`, chained over the
    /// observations (Probabilistic Robotics Table 13.3; Montemerlo et al. 2003 eq. 20).
    Marginal,
}

/// What an update does when every weight underflows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnDegenerate {
    /// Reset the weights to uniform, count it in the stats, go on. The default.
    Reset,
    /// Undo the update and return [`crate::Error::DegenerateWeights`].
    Raise,
}

crate::names::named_enum!(Weighting, "weighting", {
    Sample => "sample",
    Marginal => "marginal",
});

crate::names::named_enum!(OnDegenerate, "on_degenerate", {
    Reset => "reset",
    Raise => "raise",
});

/// How observations are matched to mapped landmarks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DataAssociation {
    /// By the id in each observation (the simulator's, or a dataset's landmark ids).
    Known,
    /// Per particle, maximum likelihood with gates; ids are never read.
    MaximumLikelihood(MaximumLikelihood),
}

/// Configuration of a [`crate::ParticleFilter`], built with [`FilterConfig::new`] and the
/// validated `with_*` setters, read through the getters of the same names: the fields are
/// private, so every configuration a filter sees has passed its setter's checks.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterConfig {
    /// FastSLAM 1.0 or 2.0.
    proposal: Proposal,
    /// Number of particles (>= 1). Default 100.
    n_particles: usize,
    /// Resampling scheme. Default stratified (Bailey's).
    resampling: ResamplingScheme,
    /// Resample when `Neff < neff_threshold * n_particles`; in `[0, 1]`, 0 never resamples,
    /// 1 resamples at every update with unequal weights. Default 0.75 (Bailey's).
    neff_threshold: f64,
    /// Control noise the filter assumes `[speed (m/s), steer (rad)]`: the deviations of a
    /// control held for `noise_dt` seconds (white noise, see [`Noise2::covariance_over`]).
    /// Default: the paper's Table 1 (0.3 m/s, 1.5 deg).
    motion_noise: Noise2,
    /// The period `motion_noise` refers to (s). Default 0.025, the paper's control period.
    noise_dt: f64,
    /// Sensor noise the filter assumes `[range (m), bearing (rad)]`, both > 0. Default 0.1 m,
    /// 1 deg.
    observation_noise: Noise2,
    /// FastSLAM 2.0 weight. Default [`Weighting::Sample`].
    weighting: Weighting,
    /// Seed of the filter's random streams. Default 0.
    seed: u64,
    /// Pose of every particle at the start. Default the origin.
    start_pose: Pose,
    /// Worker threads for this filter (`None`: rayon's global pool). Results do not depend
    /// on it.
    threads: Option<usize>,
    /// FastSLAM 2.0 only: a swarm step that moves the sampled poses before the landmark
    /// updates (LSO- or GFA-FastSLAM 2.0). Default none.
    optimizer: Option<SwarmStep>,
    /// What the swarm maximises. Default [`SwarmFitness::Likelihood`] (the paper's).
    swarm_fitness: SwarmFitness,
    /// Data association. Default [`DataAssociation::Known`].
    data_association: DataAssociation,
    /// Feature management (with maximum-likelihood association only). Default none.
    feature_management: Option<FeatureManagement>,
    /// Degenerate weights: reset or raise. Default [`OnDegenerate::Reset`].
    on_degenerate: OnDegenerate,
    /// Localisation mode: landmarks every particle's map starts with (validated by
    /// [`GivenMap::new`]; shared, since configurations are cloned). Default none (SLAM from
    /// an empty map).
    landmark_map: Option<Arc<GivenMap>>,
}

impl FilterConfig {
    /// The defaults above for the given proposal.
    pub fn new(proposal: Proposal) -> Self {
        Self {
            proposal,
            n_particles: 100,
            resampling: ResamplingScheme::Stratified,
            neff_threshold: 0.75,
            motion_noise: Noise2::from_sigma(0.3, 1.5f64.to_radians()),
            noise_dt: DEFAULT_NOISE_DT,
            observation_noise: Noise2::from_sigma(0.1, 1f64.to_radians()),
            weighting: Weighting::Sample,
            seed: 0,
            start_pose: Pose::zeros(),
            threads: None,
            optimizer: None,
            swarm_fitness: SwarmFitness::Likelihood,
            data_association: DataAssociation::Known,
            feature_management: None,
            on_degenerate: OnDegenerate::Reset,
            landmark_map: None,
        }
    }

    /// Sets the map every particle starts with (`None`: an empty map). Its landmarks take the
    /// first slots, in its order; with known association observations of its ids update
    /// them, other ids become new landmarks; with maximum-likelihood association they are
    /// candidates like any mapped landmark. Valid by construction ([`GivenMap::new`]).
    pub fn with_landmark_map(mut self, map: Option<GivenMap>) -> Self {
        self.landmark_map = map.map(Arc::new);
        self
    }

    /// Sets the degenerate-weights behaviour.
    pub fn with_on_degenerate(mut self, on_degenerate: OnDegenerate) -> Self {
        self.on_degenerate = on_degenerate;
        self
    }

    /// Maximum-likelihood association (see [`MaximumLikelihood::validate`]).
    pub fn with_ml_association(mut self, ml: MaximumLikelihood) -> Result<Self> {
        ml.validate()?;
        self.data_association = DataAssociation::MaximumLikelihood(ml);
        Ok(self)
    }

    /// Feature management (applies with maximum-likelihood association); every value finite,
    /// `max_range` and `field_of_view` > 0.
    pub fn with_feature_management(
        mut self,
        management: Option<FeatureManagement>,
    ) -> Result<Self> {
        if let Some(m) = &management {
            let values = [
                m.max_range,
                m.field_of_view,
                m.initial,
                m.seen,
                m.missed,
                m.delete_below,
            ];
            if values.iter().any(|v| !v.is_finite())
                || m.max_range <= 0.0
                || m.field_of_view <= 0.0
                || m.seen < 0.0
                || m.missed < 0.0
            {
                return Err(Error::param(
                    "feature_management",
                    "finite values, max_range and field_of_view > 0, seen and missed >= 0",
                    format!("{m:?}"),
                ));
            }
        }
        self.feature_management = management;
        Ok(self)
    }

    /// Sets the swarm step (FastSLAM 2.0 only; ignored by FastSLAM 1.0).
    pub fn with_optimizer(mut self, optimizer: Option<SwarmStep>) -> Self {
        self.optimizer = optimizer;
        self
    }

    /// Sets what the swarm maximises.
    pub fn with_swarm_fitness(mut self, fitness: SwarmFitness) -> Self {
        self.swarm_fitness = fitness;
        self
    }

    /// Sets the particle count (`1..=MAX_PARTICLES`).
    pub fn with_n_particles(mut self, n: usize) -> Result<Self> {
        if !(1..=MAX_PARTICLES).contains(&n) {
            return Err(Error::param(
                "n_particles",
                format!("an integer in [1, {MAX_PARTICLES}]"),
                n,
            ));
        }
        self.n_particles = n;
        Ok(self)
    }

    /// Sets the resampling scheme.
    pub fn with_resampling(mut self, scheme: ResamplingScheme) -> Self {
        self.resampling = scheme;
        self
    }

    /// Sets the resampling threshold (fraction of the particle count, in `[0, 1]`).
    pub fn with_neff_threshold(mut self, fraction: f64) -> Result<Self> {
        if !(0.0..=1.0).contains(&fraction) {
            return Err(Error::param(
                "neff_threshold",
                "a fraction in [0, 1]",
                fraction,
            ));
        }
        self.neff_threshold = fraction;
        Ok(self)
    }

    /// Sets the assumed control noise std. devs (each finite, >= 0).
    pub fn with_motion_noise(mut self, speed: f64, steer: f64) -> Result<Self> {
        self.motion_noise = Noise2::new("motion_noise", speed, steer)?;
        Ok(self)
    }

    /// Sets the period (s) the control noise refers to.
    pub fn with_noise_dt(mut self, period: f64) -> Result<Self> {
        self.noise_dt = noise_period(period)?;
        Ok(self)
    }

    /// Sets the assumed sensor noise std. devs (each finite, > 0).
    pub fn with_observation_noise(mut self, range: f64, bearing: f64) -> Result<Self> {
        if !(range > 0.0 && bearing > 0.0) {
            return Err(Error::param(
                "observation_noise",
                "two finite standard deviations > 0",
                [range, bearing],
            ));
        }
        let noise = Noise2::new("observation_noise", range, bearing)?;
        if !noise.is_positive() {
            return Err(Error::param(
                "observation_noise",
                "two finite standard deviations > 0",
                [range, bearing],
            ));
        }
        self.observation_noise = noise;
        Ok(self)
    }

    /// Sets the FastSLAM 2.0 weighting.
    pub fn with_weighting(mut self, weighting: Weighting) -> Self {
        self.weighting = weighting;
        self
    }

    /// Sets the seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Sets the start pose (finite).
    pub fn with_start_pose(mut self, pose: Pose) -> Result<Self> {
        crate::error::finite("start_pose", pose.as_slice())?;
        self.start_pose = Pose::new(pose[0], pose[1], crate::wrap_angle(pose[2]));
        Ok(self)
    }

    /// Sets the number of worker threads (>= 1), or `None` for rayon's global pool.
    pub fn with_threads(mut self, threads: Option<usize>) -> Result<Self> {
        if threads == Some(0) {
            return Err(Error::param("n_threads", "an integer >= 1 or None", 0));
        }
        self.threads = threads;
        Ok(self)
    }
}

/// Getters: one per field, documented on the field.
impl FilterConfig {
    /// See the field `proposal`.
    pub fn proposal(&self) -> Proposal {
        self.proposal
    }

    /// See the field `n_particles`.
    pub fn n_particles(&self) -> usize {
        self.n_particles
    }

    /// See the field `resampling`.
    pub fn resampling(&self) -> ResamplingScheme {
        self.resampling
    }

    /// See the field `neff_threshold`.
    pub fn neff_threshold(&self) -> f64 {
        self.neff_threshold
    }

    /// See the field `motion_noise`.
    pub fn motion_noise(&self) -> Noise2 {
        self.motion_noise
    }

    /// See the field `noise_dt`.
    pub fn noise_dt(&self) -> f64 {
        self.noise_dt
    }

    /// See the field `observation_noise`.
    pub fn observation_noise(&self) -> Noise2 {
        self.observation_noise
    }

    /// See the field `weighting`.
    pub fn weighting(&self) -> Weighting {
        self.weighting
    }

    /// See the field `seed`.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// See the field `start_pose`.
    pub fn start_pose(&self) -> Pose {
        self.start_pose
    }

    /// See the field `threads`.
    pub fn threads(&self) -> Option<usize> {
        self.threads
    }

    /// See the field `optimizer`.
    pub fn optimizer(&self) -> Option<&SwarmStep> {
        self.optimizer.as_ref()
    }

    /// See the field `swarm_fitness`.
    pub fn swarm_fitness(&self) -> SwarmFitness {
        self.swarm_fitness
    }

    /// See the field `data_association`.
    pub fn data_association(&self) -> DataAssociation {
        self.data_association
    }

    /// See the field `feature_management`.
    pub fn feature_management(&self) -> Option<FeatureManagement> {
        self.feature_management
    }

    /// See the field `on_degenerate`.
    pub fn on_degenerate(&self) -> OnDegenerate {
        self.on_degenerate
    }

    /// See the field `landmark_map`.
    pub fn landmark_map(&self) -> Option<&GivenMap> {
        self.landmark_map.as_deref()
    }
}
