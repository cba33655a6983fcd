//! The swarm step of LSO- and GFA-FastSLAM 2.0 (the paper's Section 4): after importance
//! sampling, the sampled poses are a population (lion `i` is particle `i`) whose fitness is
//! the log-likelihood of this instant's observations under that particle's own map; the
//! optimiser moves them, every heading wrapped after each move, and the filter then weights
//! and updates the maps at the final poses.

use std::ops::Range;
use std::sync::Arc;

use nalgebra::Vector3;

use super::swarm_likelihood::{self, Gathered, Noise, LANES};
use super::update::{ParticleUpdate, Proposed};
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
    /// Every particle's associated landmarks and measurements, gathered once per update.
    gathered: Gathered,
    noise: Noise,
    proposals: &'a [Proposed],
    with_prior: bool,
    /// Batches of at least `2 * EVALUATION_CHUNK` candidates are evaluated on this pool.
    pool: Option<&'a rayon::ThreadPool>,
    parallel: bool,
}

/// Candidates per parallel task of a swarm evaluation (a multiple of [`LANES`]). Each value is
/// a pure function of its candidate, so the split does not change any bit.
const EVALUATION_CHUNK: usize = 64;

impl SlamObjective<'_, '_> {
    /// The fitness of one candidate (heading wrapped) by the one-lane kernel.
    #[cfg(test)]
    fn fitness(&self, owner: usize, pose: &Pose) -> f64 {
        let like = swarm_likelihood::log_likelihood(&self.noise, self.gathered.rows(owner), pose);
        self.with_prior_of(owner, pose, like)
    }

    #[inline]
    fn with_prior_of(&self, owner: usize, pose: &Pose, like: f64) -> f64 {
        let f = if self.with_prior {
            like + self.step.prior_log_density(&self.proposals[owner], pose)
        } else {
            like
        };
        if f.is_nan() {
            f64::NEG_INFINITY
        } else {
            f
        }
    }

    /// A candidate's fitness from its likelihood `like` at `(x, y, heading)`: the prior added
    /// where the fitness is the posterior; NaN counts as -inf.
    #[inline(always)]
    fn fitness_at(&self, owner: usize, x: f64, y: f64, heading: f64, like: f64) -> f64 {
        if self.with_prior {
            self.with_prior_of(owner, &Pose::new(x, y, heading), like)
        } else if like.is_nan() {
            f64::NEG_INFINITY
        } else {
            like
        }
    }

    /// The fitness of `owners.len()` rows of `candidates`, [`LANES`] at a time: a group is a
    /// run of candidates whose particles have as many associated observations; a short group
    /// is padded with copies of its last candidate. A group of one particle's candidates at
    /// one position (the king's search along the heading) shares the position's part.
    fn evaluate_rows(&self, candidates: &[f64], owners: &[usize], out: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            #[allow(unsafe_code)]
            // SAFETY: the CPU has AVX2 (checked just above), all that `evaluate_rows_avx2`'s
            // target feature requires.
            unsafe {
                self.evaluate_rows_avx2(candidates, owners, out)
            };
            return;
        }
        self.evaluate_rows_lanes(candidates, owners, out);
    }

    /// [`SlamObjective::evaluate_rows`] compiled for AVX2: four lanes per register instead of
    /// two. Without FMA (Rust never fuses a product and a sum on its own), every operation is
    /// the same IEEE operation as in the portable build, so the bits do not depend on the CPU.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(unsafe_code)]
    unsafe fn evaluate_rows_avx2(&self, candidates: &[f64], owners: &[usize], out: &mut [f64]) {
        self.evaluate_rows_lanes(candidates, owners, out);
    }

    #[inline(always)]
    fn evaluate_rows_lanes(&self, candidates: &[f64], owners: &[usize], out: &mut [f64]) {
        let all = self.gathered.all();
        let mut k = 0;
        while k < owners.len() {
            let (first, count) = self.gathered.span(owners[k]);
            let mut starts = [first; LANES];
            let mut end = k + 1;
            while end < owners.len() && end - k < LANES {
                let (start, n) = self.gathered.span(owners[end]);
                if n != count {
                    break;
                }
                starts[end - k] = start;
                end += 1;
            }
            // Padding lanes repeat the group's last candidate.
            for l in end - k..LANES {
                starts[l] = starts[end - k - 1];
            }
            let mut x = [0.0; LANES];
            let mut y = [0.0; LANES];
            let mut heading = [0.0; LANES];
            let (x0, y0) = (candidates[3 * k].to_bits(), candidates[3 * k + 1].to_bits());
            let mut one_position = true;
            for l in 0..LANES {
                let j = (k + l).min(end - 1);
                let c = &candidates[3 * j..3 * j + 3];
                x[l] = c[0];
                y[l] = c[1];
                heading[l] = wrap_angle(c[2]);
                one_position &= starts[l] == first && c[0].to_bits() == x0 && c[1].to_bits() == y0;
            }
            let like = if one_position {
                let rows = &all[first..first + count];
                swarm_likelihood::log_likelihood_headings(&self.noise, rows, x[0], y[0], heading)
            } else {
                swarm_likelihood::log_likelihood_lanes(
                    &self.noise,
                    all,
                    starts,
                    count,
                    x,
                    y,
                    heading,
                )
            };
            for (l, j) in (k..end).enumerate() {
                out[j] = self.fitness_at(owners[j], x[l], y[l], heading[l], like[l]);
            }
            k = end;
        }
    }
}

impl SlamObjective<'_, '_> {
    /// [`Objective::evaluate_moves`] for a pose, [`LANES`] moves at a time: the lanes start
    /// as the base pose and take their moved coordinate; a group of heading moves shares the
    /// position's part. No rows are written, and the owner's landmarks are broadcast to every
    /// lane rather than gathered. Each lane goes through the operations that
    /// [`SlamObjective::evaluate_rows`] applies to the written-out row, so the bits are the
    /// same.
    fn evaluate_moves_rows(
        &self,
        owner: usize,
        base: &[f64],
        moves: &[(usize, f64)],
        out: &mut [f64],
    ) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            #[allow(unsafe_code)]
            // SAFETY: the CPU has AVX2 (checked just above), all that the target feature of
            // `evaluate_moves_avx2` requires.
            unsafe {
                self.evaluate_moves_avx2(owner, base, moves, out)
            };
            return;
        }
        self.evaluate_moves_lanes(owner, base, moves, out);
    }

    /// [`SlamObjective::evaluate_moves_rows`] compiled for AVX2 (no FMA, as
    /// [`SlamObjective::evaluate_rows_avx2`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(unsafe_code)]
    unsafe fn evaluate_moves_avx2(
        &self,
        owner: usize,
        base: &[f64],
        moves: &[(usize, f64)],
        out: &mut [f64],
    ) {
        self.evaluate_moves_lanes(owner, base, moves, out);
    }

    #[inline(always)]
    fn evaluate_moves_lanes(
        &self,
        owner: usize,
        base: &[f64],
        moves: &[(usize, f64)],
        out: &mut [f64],
    ) {
        let (first, count) = self.gathered.span(owner);
        let rows = &self.gathered.all()[first..first + count];
        let (x0, y0, heading0) = (base[0], base[1], wrap_angle(base[2]));
        for (group, out) in moves.chunks(LANES).zip(out.chunks_mut(LANES)) {
            let mut x = [x0; LANES];
            let mut y = [y0; LANES];
            let mut heading = [heading0; LANES];
            let mut headings_only = true;
            // Padding lanes repeat the group's last move.
            for l in 0..LANES {
                let (d, value) = group[l.min(group.len() - 1)];
                match d {
                    0 => x[l] = value,
                    1 => y[l] = value,
                    _ => heading[l] = wrap_angle(value),
                }
                headings_only &= d >= 2;
            }
            let like = if headings_only {
                swarm_likelihood::log_likelihood_headings(&self.noise, rows, x0, y0, heading)
            } else {
                swarm_likelihood::log_likelihood_one_particle(&self.noise, rows, x, y, heading)
            };
            for (l, o) in out.iter_mut().enumerate() {
                *o = self.fitness_at(owner, x[l], y[l], heading[l], like[l]);
            }
        }
    }
}

impl SlamObjective<'_, '_> {
    /// `eval(range, out)` over ranges of candidate indices that cover `fitness`, `out` being
    /// the range's part of it: one call on this thread, or, when parallel and there are at
    /// least two chunks, one per chunk of [`EVALUATION_CHUNK`] on the pool.
    fn in_chunks(&self, fitness: &mut [f64], eval: impl Fn(Range<usize>, &mut [f64]) + Sync) {
        let n = fitness.len();
        if !self.parallel || n < 2 * EVALUATION_CHUNK {
            eval(0..n, fitness);
            return;
        }
        let work = || {
            fork::map_chunks(fitness.chunks_mut(EVALUATION_CHUNK), |c, out| {
                let start = c * EVALUATION_CHUNK;
                eval(start..start + out.len(), out);
            });
        };
        in_pool(self.pool, work);
    }
}

impl Objective for SlamObjective<'_, '_> {
    fn evaluate_moves(
        &mut self,
        owner: usize,
        base: &[f64],
        moves: &[(usize, f64)],
        fitness: &mut [f64],
    ) {
        self.in_chunks(fitness, |range, out| {
            self.evaluate_moves_rows(owner, base, &moves[range], out);
        });
    }

    fn evaluate(&mut self, candidates: &[f64], owners: &[usize], fitness: &mut [f64]) {
        self.in_chunks(fitness, |range, out| {
            let rows = &candidates[3 * range.start..3 * range.end];
            self.evaluate_rows(rows, &owners[range], out);
        });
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
        gathered: Gathered::new(particles.iter().map(|p| &p.map), associations),
        noise: Noise::new(step.observation_cov),
        proposals,
        with_prior: fitness_kind == SwarmFitness::Posterior,
        pool,
        parallel,
    };
    let mut positions: Vec<f64> = proposals
        .iter()
        .flat_map(|p| [p.sample[0], p.sample[1], p.sample[2]])
        .collect();
    // The samples' fitness by the same batched arithmetic as every candidate's, so that a
    // candidate equal to its lion's position never wins by rounding.
    let mut fitness = vec![f64::NEG_INFINITY; n];
    let owners: Vec<usize> = (0..n).collect();
    objective.evaluate(&positions, &owners, &mut fitness);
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

    /// The batched objective gives every candidate the bits of the one-lane kernel, however
    /// the batch groups them: runs at one position (other headings), mixed positions, owners
    /// with other maps and other observation counts, short groups; and that value is
    /// `ParticleUpdate::log_likelihood`, the factor-by-factor sum of
    /// `log N(z - h; 0, Hf Pf Hf' + R)` (FastSLAM 2.0's arithmetic), up to rounding.
    #[test]
    fn batched_fitness_equals_the_likelihood_bit_for_bit() {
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
        let particles = [particle, other];
        let associations = vec![&assoc, &other_assoc];
        let objective = SlamObjective {
            step: &step,
            gathered: Gathered::new(particles.iter().map(|p| &p.map), &associations),
            noise: Noise::new(&r),
            proposals: &[],
            with_prior: false,
            pool: None,
            parallel: false,
        };
        let mut candidates = Vec::new();
        let mut owners = Vec::new();
        // Eleven headings at one position (a group of eight at one position, then three),
        // one of them across the branch cut.
        for j in 0..11 {
            candidates.extend([0.1, -0.2, wrap_angle(3.1 + 0.01 * f64::from(j))]);
            owners.push(0);
        }
        // Positions and owners alternating (counts 3 and 2 break the groups).
        let order = [0, 0, 1, 1, 0, 1, 0, 0, 0, 1, 1, 1, 1, 0];
        for (k, &owner) in order.iter().enumerate() {
            let f = k as f64;
            candidates.extend([0.1 + 0.3 * f, -0.2 + 0.1 * f, wrap_angle(0.05 + 0.7 * f)]);
            owners.push(owner);
        }
        let mut batched = vec![0.0; owners.len()];
        objective.evaluate_rows(&candidates, &owners, &mut batched);
        // A line search's moves give the bits of their written-out rows: from a heading off
        // the branch cut's near side (so the base's heading is wrapped), along x, y and the
        // heading, in runs that do and do not fill a group of lanes.
        let base = [0.4, -0.3, 3.5];
        let moves: Vec<(usize, f64)> = (0..21)
            .map(|j| (0, 0.4 + 0.05 * f64::from(j)))
            .chain((0..5).map(|j| (1, -0.3 - 0.1 * f64::from(j))))
            .chain((0..19).map(|j| (2, wrap_angle(3.5 + 0.02 * f64::from(j)))))
            .chain([(0, -1.0), (2, 0.3)])
            .collect();
        for owner in [0, 1] {
            let mut rows = Vec::new();
            for &(d, value) in &moves {
                let mut row = base;
                row[d] = value;
                rows.extend(row);
            }
            let mut from_rows = vec![0.0; moves.len()];
            objective.evaluate_rows(&rows, &vec![owner; moves.len()], &mut from_rows);
            let mut from_moves = vec![0.0; moves.len()];
            objective.evaluate_moves_rows(owner, &base, &moves, &mut from_moves);
            for (k, (a, b)) in from_moves.iter().zip(&from_rows).enumerate() {
                assert!(a.is_finite(), "{owner} {k}");
                assert_eq!(a.to_bits(), b.to_bits(), "owner {owner}, move {k}");
            }
        }
        for (k, &owner) in owners.iter().enumerate() {
            let pose = Pose::new(
                candidates[3 * k],
                candidates[3 * k + 1],
                candidates[3 * k + 2],
            );
            let (map, assoc) = (&particles[owner].map, associations[owner]);
            let direct = step.log_likelihood(map, &pose, assoc);
            assert!(direct.is_finite());
            let one = objective.fitness(owner, &pose);
            assert_eq!(batched[k].to_bits(), one.to_bits(), "{k} {owner} {pose:?}");
            assert!(
                (one - direct).abs() <= 1e-12 * direct.abs().max(1.0),
                "{one} vs {direct}"
            );
        }
    }
}
