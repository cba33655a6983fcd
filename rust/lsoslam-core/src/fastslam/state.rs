//! Saving and restoring a filter: [`FilterState`] holds everything that changes as a
//! filter runs; restoring it into a filter built from the same configuration continues the
//! run bit for bit.

use std::sync::Arc;

use super::association::KnownAssociation;
use super::config::{DataAssociation, Proposal};
use super::filter::ParticleFilter;
use super::map::grid;
use super::particle::Particle;
use super::prediction::SharedPrediction;
use super::results::FilterStats;
use crate::error::{Error, Result};
use crate::models::MotionModel;
use crate::rng::{stream, Domain};
use crate::Measurement;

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

impl<M: MotionModel + Clone> ParticleFilter<M> {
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
        let n = self.config.n_particles();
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
            if self.config.data_association() == DataAssociation::Known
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
            && (self.config.proposal() == Proposal::Optimal || state.pending.is_empty());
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
        let cell = match self.config.data_association() {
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
        self.resample_rng = stream(self.config.seed(), Domain::Filter);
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fastslam::FilterConfig;
    use crate::models::Bicycle;
    use crate::Control;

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
