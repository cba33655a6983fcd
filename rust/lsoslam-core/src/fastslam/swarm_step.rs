//! The swarm step of LSO- and GFA-FastSLAM 2.0 (the paper's Section 4): after importance
//! sampling, the sampled poses are a population (lion `i` is particle `i`) whose fitness is
//! the log-likelihood of this instant's observations under that particle's own map; the
//! optimiser moves them, every heading wrapped after each move, and the filter then weights
//! and updates the maps at the final poses.

use std::sync::Arc;

use nalgebra::Vector3;

use super::update::{ParticleUpdate, PositionTerm, Proposed};
use super::{Associated, Particle};
use crate::parallel::{fork, in_pool};
use crate::rng::{keyed, mix64, Domain};
use crate::swarm::{History, IterationState, Objective, Population, PopulationOptimizer, Space};
use crate::{wrap_angle, Pose};

/// The optimiser that moves the particle set: any [`PopulationOptimizer`] (LSO, GFA, PSO or
/// one of the caller's), shared between clones of a filter's configuration.
#[derive(Debug, Clone)]
pub struct SwarmStep(Arc<dyn PopulationOptimizer>);

impl SwarmStep {
    /// The swarm step of `optimizer`.
    pub fn new(optimizer: impl PopulationOptimizer + 'static) -> Self {
        Self(Arc::new(optimizer))
    }

    /// A swarm step sharing an optimiser already behind an `Arc`.
    pub fn from_arc(optimizer: Arc<dyn PopulationOptimizer>) -> Self {
        Self(optimizer)
    }

    /// The optimiser.
    pub fn optimizer(&self) -> &dyn PopulationOptimizer {
        &*self.0
    }

    /// Inner iterations per update; 0 leaves the filter exactly FastSLAM 2.0.
    pub fn iterations(&self) -> usize {
        self.0.iterations()
    }

    fn seed(&self) -> u64 {
        self.0.seed()
    }
}

/// Two steps are equal when they are the same optimiser object or print alike: every
/// optimiser's `Debug` shows its whole configuration.
impl PartialEq for SwarmStep {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0) || format!("{:?}", self.0) == format!("{:?}", other.0)
    }
}

/// What the swarm maximises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SwarmFitness {
    /// `sum log N(z - h(x, m); 0, Hf Pf Hf' + R)` under the particle's map (the paper's).
    Likelihood,
    /// The likelihood plus the log motion prior `log N(x - x_pred; 0, Pv_pred)`.
    Posterior,
}

crate::names::named_enum!(SwarmFitness, "swarm_fitness", {
    Likelihood => "likelihood",
    Posterior => "posterior",
});

struct SlamObjective<'a, 'b> {
    step: &'a ParticleUpdate<'b>,
    particles: &'a [Particle],
    associations: &'a [&'a Associated],
    proposals: &'a [Proposed],
    with_prior: bool,
    /// Batches of at least `2 * EVALUATION_CHUNK` candidates are evaluated on this pool.
    pool: Option<&'a rayon::ThreadPool>,
    parallel: bool,
    memo: Memo,
}

/// Candidates per parallel task of a swarm evaluation. Each value is a pure function of its
/// candidate (the memo only saves work), so the split does not change any bit.
const EVALUATION_CHUNK: usize = 64;

/// The position terms of the last candidate evaluated: `(owner, x bits, y bits)` and one
/// term per associated observation. The king's line search tries N headings at one position.
#[derive(Default)]
struct Memo {
    key: Option<(usize, u64, u64)>,
    terms: Vec<PositionTerm>,
}

impl SlamObjective<'_, '_> {
    /// The particle's log-likelihood at `pose`, equal bit for bit to
    /// `ParticleUpdate::log_likelihood` (same terms, same order).
    fn fitness(&self, memo: &mut Memo, owner: usize, pose: &Pose) -> f64 {
        let key = (owner, pose[0].to_bits(), pose[1].to_bits());
        let assoc = self.associations[owner];
        if memo.key != Some(key) {
            let map = &self.particles[owner].map;
            memo.terms.clear();
            memo.terms.extend(
                assoc
                    .known
                    .iter()
                    .map(|(_, slot)| self.step.position_term(&map[*slot], pose)),
            );
            memo.key = Some(key);
        }
        let mut like = 0.0;
        for ((z, _), term) in assoc.known.iter().zip(&memo.terms) {
            like += self.step.factor(term, z, pose[2]);
        }
        if self.with_prior {
            like + self.step.prior_log_density(&self.proposals[owner], pose)
        } else {
            like
        }
    }

    /// [`SlamObjective::fitness`] of candidates `owners.len()` rows of `candidates`.
    fn evaluate_rows(
        &self,
        memo: &mut Memo,
        candidates: &[f64],
        owners: &[usize],
        out: &mut [f64],
    ) {
        for (k, &owner) in owners.iter().enumerate() {
            let pose = Pose::new(
                candidates[3 * k],
                candidates[3 * k + 1],
                wrap_angle(candidates[3 * k + 2]),
            );
            let f = self.fitness(memo, owner, &pose);
            out[k] = if f.is_nan() { f64::NEG_INFINITY } else { f };
        }
    }
}

impl Objective for SlamObjective<'_, '_> {
    fn evaluate(&mut self, candidates: &[f64], owners: &[usize], fitness: &mut [f64]) {
        if !self.parallel || owners.len() < 2 * EVALUATION_CHUNK {
            let mut memo = std::mem::take(&mut self.memo);
            self.evaluate_rows(&mut memo, candidates, owners, fitness);
            self.memo = memo;
            return;
        }
        let this = &*self;
        let chunks = fitness
            .chunks_mut(EVALUATION_CHUNK)
            .zip(owners.chunks(EVALUATION_CHUNK))
            .zip(candidates.chunks(3 * EVALUATION_CHUNK));
        let work = move || {
            fork::map_chunks(chunks, |_, ((out, owners), candidates)| {
                this.evaluate_rows(&mut Memo::default(), candidates, owners, out);
            });
        };
        in_pool(this.pool, work);
    }
}

/// The final pose of every particle after the swarm step, and the swarm's iterations.
#[allow(clippy::too_many_arguments)]
pub(super) fn move_particles(
    swarm: &SwarmStep,
    fitness_kind: SwarmFitness,
    step: &ParticleUpdate<'_>,
    particles: &[Particle],
    associations: &[&Associated],
    log_weights: &[f64],
    proposals: &[Proposed],
    filter_seed: u64,
    draw: u64,
    pool: Option<&rayon::ThreadPool>,
    parallel: bool,
) -> (Vec<Pose>, Vec<IterationState>) {
    let n = particles.len();
    let mut objective = SlamObjective {
        step,
        particles,
        associations,
        proposals,
        with_prior: fitness_kind == SwarmFitness::Posterior,
        pool,
        parallel,
        memo: Memo::default(),
    };
    let mut positions: Vec<f64> = proposals
        .iter()
        .flat_map(|p| [p.sample[0], p.sample[1], p.sample[2]])
        .collect();
    let mut fitness: Vec<f64> = match fitness_kind {
        SwarmFitness::Likelihood => proposals.iter().map(|p| p.log_likelihood).collect(),
        SwarmFitness::Posterior => (0..n)
            .map(|i| objective.fitness(&mut Memo::default(), i, &proposals[i].sample))
            .collect(),
    };
    let mut rng = keyed(
        swarm.seed() ^ mix64(filter_seed),
        Domain::Optimizer,
        draw,
        0,
    );
    let optimizer = swarm.optimizer();
    let masses = optimizer
        .uses_weights()
        .then(|| normalised_weights(log_weights, proposals));
    let mut history = History::default();
    let space = Space::pose();
    let population = Population {
        space: &space,
        positions: &mut positions,
        fitness: &mut fitness,
        bounds: None,
        weights: masses.as_deref(),
    };
    optimizer.optimize(population, &mut objective, &mut rng, Some(&mut history));
    let poses = positions
        .chunks_exact(3)
        .map(|c| Pose::from(Vector3::new(c[0], c[1], wrap_angle(c[2]))))
        .collect();
    (poses, history.0)
}

/// The particles' weights after this update's importance weights, normalised (uniform when
/// every one underflows): the masses of the optimisers that use them (GFA).
fn normalised_weights(log_weights: &[f64], proposals: &[Proposed]) -> Vec<f64> {
    let log_m: Vec<f64> = log_weights
        .iter()
        .zip(proposals)
        .map(|(w, p)| w + p.increment)
        .collect();
    let max = log_m
        .iter()
        .copied()
        .filter(|v| !v.is_nan())
        .fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() {
        return vec![1.0 / log_m.len() as f64; log_m.len()];
    }
    let e: Vec<f64> = log_m.iter().map(|v| (v - max).exp()).collect();
    let total: f64 = e.iter().sum();
    e.iter().map(|v| v / total).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fastslam::{Landmark, Proposal, Weighting};
    use crate::models::RangeBearing;
    use crate::{Measurement, Point};
    use nalgebra::Matrix2;

    /// The objective's cached position terms give exactly the bits of
    /// `ParticleUpdate::log_likelihood`: on hits (same position, other heading), on misses,
    /// and when the owner changes (another map, other slots) at the same position.
    #[test]
    fn cached_fitness_equals_the_likelihood_bit_for_bit() {
        let r = Matrix2::new(0.01, 0.0, 0.0, 0.0003);
        let step = ParticleUpdate {
            shared_prior: None,
            sensor: &RangeBearing,
            observation_cov: &r,
            proposal: Proposal::Optimal,
            weighting: Weighting::Sample,
            new_landmark_log_likelihood: None,
            feature_management: None,
        };
        let mut particle = Particle::new(Pose::new(0.0, 0.0, 0.1));
        for k in 0..5 {
            let f = f64::from(k);
            particle.map.push(Landmark::new(
                Point::new(10.0 + 3.0 * f, -4.0 + 2.5 * f),
                Matrix2::new(0.2 + 0.01 * f, 0.01, 0.01, 0.3),
            ));
        }
        let assoc = Associated {
            known: vec![
                (Measurement::new(11.0, -0.35), 0),
                (Measurement::new(14.5, 0.05), 2),
                (Measurement::new(20.0, 0.2), 4),
            ],
            new: Vec::new(),
            discarded: 0,
        };
        // A second particle whose landmarks sit elsewhere, observed through other slots.
        let mut other = Particle::new(Pose::new(0.0, 0.0, 0.1));
        for k in 0..5 {
            let f = f64::from(k);
            other.map.push(Landmark::new(
                Point::new(-8.0 + 2.0 * f, 12.0 - 1.5 * f),
                Matrix2::new(0.5, -0.02, -0.02, 0.1 + 0.02 * f),
            ));
        }
        let other_assoc = Associated {
            known: vec![
                (Measurement::new(13.0, 2.0), 1),
                (Measurement::new(9.0, 1.7), 3),
            ],
            new: Vec::new(),
            discarded: 0,
        };
        let particles = vec![particle, other];
        let associations = vec![&assoc, &other_assoc];
        let objective = SlamObjective {
            step: &step,
            particles: &particles,
            associations: &associations,
            proposals: &[],
            with_prior: false,
            pool: None,
            parallel: false,
            memo: Memo::default(),
        };
        let mut memo = Memo::default();
        let poses = [
            Pose::new(0.1, -0.2, 0.05),
            Pose::new(0.1, -0.2, 0.07),
            Pose::new(0.1, -0.2, -3.1),
            Pose::new(0.3, -0.2, 0.07),
            Pose::new(0.1, -0.2, 0.05),
        ];
        // Owner 0 for the first five poses, then owners alternating at one position and at
        // new ones.
        let order = [0, 0, 0, 0, 0, 1, 1, 0, 1, 0, 1, 1];
        for (k, &owner) in order.iter().enumerate() {
            let pose = poses[k % poses.len()];
            let direct = step.log_likelihood(&particles[owner].map, &pose, associations[owner]);
            assert!(direct.is_finite());
            assert_eq!(
                objective.fitness(&mut memo, owner, &pose).to_bits(),
                direct.to_bits(),
                "{owner} {pose:?}"
            );
        }
    }
}
