//! Saving and restoring a filter: [`FilterState`] holds everything that changes as a
//! filter runs, in a versioned format; restoring it into a filter built from the same
//! configuration continues the run bit for bit.

use std::sync::Arc;

use super::association::KnownAssociation;
use super::config::DataAssociation;
use super::filter::ParticleFilter;
use super::map::grid;
use super::particle::Particle;
use super::prediction::SharedPrediction;
use super::results::FilterStats;
use crate::error::{Error, Result};
use crate::models::MotionModel;
use crate::rng::{stream, Domain};
use crate::Measurement;
use nalgebra::{Matrix2, Matrix3, SymmetricEigen};

/// Relative round-off allowed in a saved covariance: its asymmetry, and how far below zero
/// its smallest eigenvalue may be, as fractions of its largest entry. The filters keep their
/// covariances exactly symmetric and positive semi-definite up to round-off far below this.
const COV_TOLERANCE: f64 = 1e-9;

/// `Err(reason)` unless a matrix with largest entry `scale`, asymmetry `asymmetry` (largest
/// entry of `m - m'`) and smallest eigenvalue `low` of `(m + m') / 2` is symmetric and
/// positive semi-definite up to [`COV_TOLERANCE`].
fn psd_reason(scale: f64, asymmetry: f64, low: f64) -> std::result::Result<(), String> {
    let scale = scale.max(f64::MIN_POSITIVE);
    if asymmetry > COV_TOLERANCE * scale {
        return Err(String::from("expected a symmetric matrix"));
    }
    if low < -COV_TOLERANCE * scale {
        return Err(format!(
            "expected a positive semi-definite matrix, got smallest eigenvalue {low:e}"
        ));
    }
    Ok(())
}

/// The eigen check of [`psd_reason`] on a 2x2 matrix.
fn check_psd2(m: &Matrix2<f64>) -> std::result::Result<(), String> {
    let low = SymmetricEigen::new((m + m.transpose()) * 0.5)
        .eigenvalues
        .min();
    psd_reason(m.amax(), (m - m.transpose()).amax(), low)
}

/// The eigen check of [`psd_reason`] on a 3x3 matrix.
fn check_psd3(m: &Matrix3<f64>) -> std::result::Result<(), String> {
    let low = SymmetricEigen::new((m + m.transpose()) * 0.5)
        .eigenvalues
        .min();
    psd_reason(m.amax(), (m - m.transpose()).amax(), low)
}

/// What [`ParticleFilter::set_state`] requires of each particle beyond finiteness (checked
/// by the restore itself): covariances symmetric positive semi-definite, finite evidence.
/// Errors name the state field (as the Python binding spells it) and the particle index.
fn validate_particles(particles: &[Particle]) -> Result<()> {
    let field = |name: &str, i: usize, what: String| {
        Error::input(format!("state.{name}"), format!("particle {i}: {what}"))
    };
    for (i, p) in particles.iter().enumerate() {
        if let Some(k) = p.pose.iter().position(|v| !v.is_finite()) {
            return Err(field(
                "poses",
                i,
                format!("expected finite values, got {:?} at {k}", p.pose[k]),
            ));
        }
        if p.pose_cov.iter().any(|v| !v.is_finite()) {
            return Err(field(
                "pose_covs",
                i,
                String::from("expected finite values"),
            ));
        }
        check_psd3(&p.pose_cov).map_err(|why| field("pose_covs", i, why))?;
        for (j, lm) in p.map.iter().enumerate() {
            if lm.mean.iter().any(|v| !v.is_finite()) {
                return Err(field(
                    "landmark_means",
                    i,
                    format!("landmark {j}: expected finite values"),
                ));
            }
            if lm.cov.iter().any(|v| !v.is_finite()) {
                return Err(field(
                    "landmark_covs",
                    i,
                    format!("landmark {j}: expected finite values"),
                ));
            }
            check_psd2(&lm.cov)
                .map_err(|why| field("landmark_covs", i, format!("landmark {j}: {why}")))?;
            if !lm.evidence.is_finite() {
                return Err(field(
                    "landmark_evidence",
                    i,
                    format!(
                        "landmark {j}: expected a finite value, got {:?}",
                        lm.evidence
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The mutable state of a [`ParticleFilter`] (see [`ParticleFilter::state`]): the particles
/// as they are now (any pending FastSLAM 2.0 prediction applied), so the format holds no
/// evaluation-order internals of the filter.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterState {
    /// The format version ([`FilterState::VERSION`] when made by this crate);
    /// [`ParticleFilter::set_state`] refuses any other.
    pub version: u32,
    /// The particles: poses, pose covariances, maps.
    pub particles: Vec<Particle>,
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

impl FilterState {
    /// The format this crate writes and reads. Version 1 (unversioned, before this field)
    /// also held the pending FastSLAM 2.0 prediction; bump this whenever a field changes
    /// meaning, so an old saved state fails clearly instead of loading wrongly.
    pub const VERSION: u32 = 2;

    /// `Ok` for a state of format `found` that this crate can restore; otherwise an error
    /// naming both versions (for callers that check before decoding the rest).
    pub fn check_version(found: u32) -> Result<()> {
        if found == Self::VERSION {
            return Ok(());
        }
        Err(Error::input(
            "state",
            format!(
                "format version {found} found, version {} expected: the state was saved by \
                 another version of lsoslam; rerun the filter to rebuild it",
                Self::VERSION
            ),
        ))
    }
}

/// What an update that raises on degenerate weights returns to: the state with the pending
/// prediction kept apart, so undoing the update leaves the filter exactly as it was.
pub(super) struct Snapshot {
    state: FilterState,
    pending: SharedPrediction,
}

impl<M: MotionModel + Clone> ParticleFilter<M> {
    /// Everything that changes as the filter runs, for saving and restoring it (pickling):
    /// restoring it into a filter built from the same configuration continues the run bit
    /// for bit, exactly as this filter continues.
    ///
    /// FastSLAM 2.0 first applies its pending prediction to the particles (as the next
    /// update would), so the state is the particles as they are. The continuation is then
    /// the same for this filter and every restored copy; its last bits can differ from a
    /// run that never took a state (the prediction is then applied in two parts).
    pub fn state(&mut self) -> FilterState {
        if !self.pending.is_empty() {
            self.materialise();
            self.begin_segment();
        }
        self.snapshot().state
    }

    pub(super) fn snapshot(&self) -> Snapshot {
        Snapshot {
            state: FilterState {
                version: FilterState::VERSION,
                particles: self.particles.clone(),
                log_weights: self.log_weights.clone(),
                association_ids: self.association.ids().to_vec(),
                draws: self.draws,
                resample_draws: self.resample_draws,
                stats: self.stats,
            },
            pending: self.pending,
        }
    }

    /// Back to a [`Snapshot`] of this filter (valid by construction).
    pub(super) fn restore(&mut self, snapshot: Snapshot) -> Result<()> {
        self.restore_state(snapshot.state, snapshot.pending)
    }

    /// Restores a [`FilterState`]: format version [`FilterState::VERSION`], particle count as
    /// configured, finite poses and weights (a log weight may be -inf), pose and landmark
    /// covariances symmetric positive semi-definite (up to a relative round-off of 1e-9),
    /// finite feature-management evidence, landmark maps of the size the association table
    /// implies (known association). On error the filter is unchanged.
    pub fn set_state(&mut self, state: FilterState) -> Result<()> {
        FilterState::check_version(state.version)?;
        let n = self.config.n_particles();
        if state.particles.len() == n {
            validate_particles(&state.particles)?;
        }
        self.restore_state(state, SharedPrediction::default())
    }

    fn restore_state(&mut self, state: FilterState, pending: SharedPrediction) -> Result<()> {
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
            p.index = (cell > 0.0).then(|| {
                let mut index = grid::GridIndex::new(cell);
                index.rebuild(p.map.iter());
                Arc::new(index)
            });
        }
        self.log_weights = state.log_weights;
        self.association = association;
        self.draws = state.draws;
        self.resample_rng = stream(self.config.seed(), Domain::Filter);
        self.resample_rng.advance(u128::from(state.resample_draws));
        self.resample_draws = state.resample_draws;
        self.stats = state.stats;
        self.swarm_history.clear();
        self.pending = pending;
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
    use crate::fastslam::{FilterConfig, Proposal};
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

    /// Between updates a FastSLAM 2.0 state holds the predicted particles (what
    /// `particles()` shows), and a state of another format version is refused with both
    /// versions named, leaving the filter as it was.
    #[test]
    fn a_state_is_the_predicted_particles_and_names_its_version() -> Result<()> {
        let config = FilterConfig::new(Proposal::Optimal)
            .with_n_particles(5)?
            .with_seed(2);
        let mut f = ParticleFilter::new(config, Bicycle::new(4.0)?)?;
        for _ in 0..4 {
            f.predict(&Control::new(3.0, 0.1), 0.025)?;
        }
        let shown = f.particles();
        let state = f.state();
        assert_eq!(state.version, FilterState::VERSION);
        assert_eq!(state.particles, shown);
        assert!(state.particles.iter().all(|p| p.pose[0] > 0.2));
        let old = FilterState {
            version: 1,
            ..state.clone()
        };
        let before = f.state();
        let message = match f.set_state(old) {
            Err(e) => e.to_string(),
            Ok(()) => String::from("accepted"),
        };
        assert!(
            message.contains("version 1 found") && message.contains("version 2 expected"),
            "{message}"
        );
        assert_eq!(f.state(), before);
        Ok(())
    }

    /// A tampered state (negative-definite covariance, NaN evidence) is refused with the
    /// field and particle named, and the filter is left as it was.
    #[test]
    fn a_tampered_state_names_the_field_and_particle() -> Result<()> {
        let config = FilterConfig::new(Proposal::Optimal)
            .with_n_particles(4)?
            .with_seed(3);
        let mut f = ParticleFilter::new(config, Bicycle::new(4.0)?)?;
        for k in 0..20 {
            f.predict(&Control::new(3.0, 0.1), 0.025)?;
            if k % 5 == 4 {
                f.update(&[(Measurement::new(10.0, 0.2), 0)])?;
            }
        }
        let good = f.state();
        let refused = |f: &mut ParticleFilter, s: FilterState| {
            f.set_state(s)
                .map_or_else(|e| e.to_string(), |()| "accepted".into())
        };
        let mut s = good.clone();
        s.particles[2].pose_cov = -nalgebra::Matrix3::identity();
        let m = refused(&mut f, s);
        assert!(m.contains("pose_covs") && m.contains("particle 2"), "{m}");
        let mut s = good.clone();
        s.particles[1].map.get_mut(0).cov = -nalgebra::Matrix2::identity();
        let m = refused(&mut f, s);
        assert!(
            m.contains("landmark_covs") && m.contains("particle 1"),
            "{m}"
        );
        let mut s = good.clone();
        s.particles[3].map.get_mut(0).evidence = f64::NAN;
        let m = refused(&mut f, s);
        assert!(
            m.contains("landmark_evidence") && m.contains("particle 3"),
            "{m}"
        );
        assert_eq!(f.state(), good);
        f.set_state(good.clone())?;
        assert_eq!(f.state(), good);
        Ok(())
    }
}
