//! The per-particle maths of an observation update (the paper's Section 2, steps 1-6):
//! FastSLAM 2.0's proposal and its weight, the landmark EKF updates and new landmarks,
//! FastSLAM 1.0's likelihood weight. Shared read-only by every worker.

use std::sync::Arc;

use nalgebra::{Matrix2, Matrix3, Vector3};
use rand::RngExt;
use rand_distr::StandardNormal;

use super::association::{Associated, FeatureManagement};
use super::config::{Proposal, Weighting};
use super::landmark_ekf::{self, Innovation, Landmark};
use super::map::LandmarkMap;
use super::particle::Particle;
use super::prediction::SharedPrior;
use crate::math::angle::wrap_angle;
use crate::math::gaussian::{self, log_density3};
use crate::models::{ObservationModel, RangeBearing};
use crate::{Measurement, Pose};

/// The per-particle part of an observation update, shared read-only by all workers.
pub(crate) struct ParticleUpdate<'a> {
    /// The motion prior's density shared by the particles whose covariance is the shared
    /// prediction's (known association; `None` otherwise or when that is singular).
    pub(super) shared_prior: Option<SharedPrior>,
    pub(super) sensor: &'a RangeBearing,
    pub(super) observation_cov: &'a Matrix2<f64>,
    pub(super) proposal: Proposal,
    pub(super) weighting: Weighting,
    /// Maximum-likelihood association: the log-likelihood credited per new landmark.
    pub(super) new_landmark_log_likelihood: Option<f64>,
    /// Maximum-likelihood association: feature management, if configured.
    pub(super) feature_management: Option<FeatureManagement>,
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

impl Proposed {
    /// The proposal `N(mean, cov)` after the prior `(pose, covariance, frame)`, with one draw
    /// from `rng`; `marginal` is the marginal likelihood (the increment of
    /// `Weighting::Marginal`), the likelihood at the sample is left at 0.
    #[inline]
    pub(crate) fn draw(
        prior: (Pose, Matrix3<f64>, Option<(f64, f64)>),
        mean: Pose,
        cov: Matrix3<f64>,
        rng: &mut impl rand::Rng,
        marginal: f64,
        failures: u64,
    ) -> Self {
        let (sample, sample_log_density) = sample_pose(&mean, &cov, rng);
        Self {
            prior_pose: prior.0,
            prior_cov: prior.1,
            prior_frame: prior.2,
            mean,
            cov,
            sample,
            sample_log_density,
            log_likelihood: 0.0,
            increment: marginal,
            failures,
        }
    }
}

impl ParticleUpdate<'_> {
    /// `sum log N(z - h(pose, m); 0, Hf Pf Hf' + R)` over the particle's associated
    /// observations (Bailey's `likelihood_given_xv`), factor by factor: the bits of FastSLAM
    /// 2.0's likelihood from its landmark updates, so a swarm step that moves nothing weights
    /// exactly as FastSLAM 2.0. The swarm's fitness is the same quantity evaluated in batches
    /// (`swarm_likelihood`), equal up to rounding.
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
        let cov = landmark_ekf::innovation_cov(
            &hf,
            &(landmark.cov * hf.transpose()),
            self.observation_cov,
        );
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
    pub(super) fn sample_proposal(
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
            match landmark_ekf::update_pose_proposal(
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
        Proposed::draw(
            (prior_pose, prior_cov, prior_frame),
            mean,
            cov,
            rng,
            marginal,
            failures,
        )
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

    pub(super) fn sample_weight(
        &self,
        proposed: &Proposed,
        pose: &Pose,
        log_likelihood: f64,
    ) -> f64 {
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

    /// The likelihood factor of landmark `slot` for `z` at the particle's pose, for a landmark
    /// whose update was refused (singular innovation covariance) and so is unchanged.
    pub(super) fn unchanged_log_likelihood(
        &self,
        p: &Particle,
        slot: usize,
        z: &Measurement,
    ) -> f64 {
        landmark_ekf::landmark_innovation(
            self.sensor,
            &p.map[slot],
            &p.pose,
            z,
            self.observation_cov,
        )
        .log_likelihood()
    }

    /// The landmark EKF update at the particle's pose, keeping its grid index in step.
    fn update_indexed(&self, p: &mut Particle, slot: usize, z: &Measurement) -> Option<Innovation> {
        let landmark = p.map.get_mut(slot);
        let before = landmark.mean;
        let innovation =
            landmark_ekf::update_landmark(self.sensor, landmark, &p.pose, z, self.observation_cov);
        let after = landmark.mean;
        if let Some(index) = p.index.as_mut() {
            Arc::make_mut(index).moved(slot, &before, &after);
        }
        innovation
    }

    /// Initialises the new landmarks from the particle's pose (credited with the
    /// new-landmark likelihood under maximum-likelihood association), then manages features.
    pub(super) fn add_new_landmarks(&self, p: &mut Particle, log_w: &mut f64, assoc: &Associated) {
        let first_new = p.map.len();
        if !assoc.new.is_empty() {
            let map = &mut p.map;
            map.extend(assoc.new.iter().map(|z| {
                landmark_ekf::init_landmark(self.sensor, &p.pose, z, self.observation_cov)
            }));
            if let Some(index) = p.index.as_mut() {
                let index = Arc::make_mut(index);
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
            let deleted = fm.apply(
                self.sensor,
                &mut p.map,
                p.index.as_deref(),
                &pose,
                &seen,
                first_new,
            );
            if let (true, Some(index)) = (deleted, p.index.as_mut()) {
                Arc::make_mut(index).rebuild(p.map.iter());
            }
        }
    }

    /// The whole update of one particle when no swarm step runs; returns the EKF steps
    /// skipped.
    pub(super) fn apply(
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
                            self.unchanged_log_likelihood(p, *slot, z)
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
pub(crate) fn sample_pose(
    mean: &Pose,
    cov: &Matrix3<f64>,
    rng: &mut impl rand::Rng,
) -> (Pose, Option<f64>) {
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
pub(crate) fn pose_difference(a: &Pose, b: &Pose) -> Vector3<f64> {
    Vector3::new(a[0] - b[0], a[1] - b[1], wrap_angle(a[2] - b[2]))
}
