//! Lion swarm optimisation.
//!
//! - `mode = Original`: Liu et al.'s LSO as the paper's Section 3 states it: the king moves by
//!   eq. (6), lionesses hunt in pairs by eq. (7) with the disturbance `alpha_f` of eq. (8),
//!   cubs follow the king, a lioness or flee by eq. (9); every move is kept only when it
//!   improves that lion's fitness (greedy update).
//! - `mode = Paper`: the paper's Section 4 changes: the king searches a line set of `N + 1`
//!   points around itself along each dimension (eq. 10, step `Delta = high * 1e-4` clipped to
//!   `Delta_max`), lionesses do arithmetic crossover in pairs (eqs. 11-12, `a = 0.7`), cubs
//!   move toward the king (eq. 13, `alpha_c = step (T - t) / T`).
//!
//! Roles are assigned by fitness at the start of every iteration: the best lion is the
//! king, the next `adult_fraction * n` are lionesses, the rest cubs. `step` is
//! `step_fraction * (high - low)` per dimension, over the search box (for a particle set,
//! the particles' bounding box).
//!
//! The paper's moves `c (1 + alpha gamma)` multiply the position, so their spread grows with
//! the distance from the origin of the coordinate frame: the optimiser is not translation
//! invariant. `variant = Faithful` keeps that; `variant = Invariant` uses `c + alpha gamma`
//! instead (the same spread wherever the problem sits), for ablation.

use rand::{Rng, RngExt};
use rand_distr::StandardNormal;

use super::lso_candidates::{Batch, Moves};
use super::{
    argmax, normalised, observe_iteration, Objective, Observer, Population, PopulationOptimizer,
    Space, Survey,
};
use crate::error::{Error, Result};

/// Which set of movement rules.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LsoMode {
    /// The paper's Section 4 (eqs. 10-13). The default.
    Paper,
    /// The original LSO of the paper's Section 3 (eqs. 6-9).
    Original,
}

/// How a perturbation applies to a position.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LsoVariant {
    /// `c (1 + alpha gamma)`, literally as written. The default.
    Faithful,
    /// `c + alpha gamma`: translation invariant.
    Invariant,
}

/// What ranks the lions into king, lionesses and cubs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LsoRoles {
    /// This iteration's fitness (the observation likelihood in a filter). The default.
    Fitness,
    /// The particles' importance weights, as the paper words it ("the individual with the
    /// largest weight is selected as the new Lion King"); fitness where there are none
    /// ([`PopulationOptimizer::minimize`]).
    Weight,
}

/// How many lions are lionesses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LsoLionesses {
    /// `adult_fraction` of the pride. The default.
    Fixed,
    /// A fraction `beta` drawn uniformly in (0, 0.5) per call, as Section 3 states it
    /// ("the proportion of adult lions beta is a random number between 0 and 0.5").
    Drawn,
}

/// The king's candidate set of eq. (10), `x ~ [x, x +- j Delta]`, `j = 1..N/2`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LsoKingSet {
    /// `x +- j Delta` along each dimension in turn: `2 (N/2)` points per dimension. The
    /// default.
    PerDimension,
    /// `x +- j Delta` in every dimension at once: the "set with the number N + 1" of the
    /// text (the king and `2 (N/2)` points).
    Joint,
}

/// How the crossover coefficient `a` of eqs. (11-12) acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LsoCrossover {
    /// A fixed blend: `x_m = a x_m + (1 - a) x_n` for every pair. The default.
    Blend,
    /// `a` as the crossover probability the text calls it: each pair is crossed with
    /// probability `a`, by a blend weight drawn uniformly in [0, 1] (arithmetic crossover of
    /// a genetic algorithm), and otherwise left as it is.
    Probability,
}

/// The iteration count `t` in the cubs' disturbance `alpha_c = step (T - t) / T` (eq. 13).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LsoCubSchedule {
    /// `t = 0..T-1`: `alpha_c` never reaches 0. The default.
    FromZero,
    /// `t = 1..T`: `alpha_c` reaches 0 at the last iteration.
    FromOne,
}

crate::names::named_enum!(LsoRoles, "roles", {
    Fitness => "fitness",
    Weight => "weight",
});

crate::names::named_enum!(LsoLionesses, "lionesses", {
    Fixed => "fixed",
    Drawn => "drawn",
});

crate::names::named_enum!(LsoKingSet, "king_set", {
    PerDimension => "per-dimension",
    Joint => "joint",
});

crate::names::named_enum!(LsoCrossover, "crossover_rule", {
    Blend => "blend",
    Probability => "probability",
});

crate::names::named_enum!(LsoCubSchedule, "cub_schedule", {
    FromZero => "from-zero",
    FromOne => "from-one",
});

crate::names::named_enum!(LsoMode, "mode", {
    Paper => "paper",
    Original => "original",
});

crate::names::named_enum!(LsoVariant, "variant", {
    Faithful => "faithful",
    Invariant => "invariant",
});

/// Parameters of the lion swarm, validated by [`LsoOptimizer::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct LsoConfig {
    /// Population size for [`PopulationOptimizer::minimize`] (>= 2). Default 30. In LSO-FastSLAM
    /// the pride is the particle set and this is not used.
    pub n_lions: usize,
    /// Iterations `T` (>= 0; 0 does nothing). Default 10.
    pub iterations: usize,
    /// Movement rules. Default [`LsoMode::Paper`].
    pub mode: LsoMode,
    /// Perturbation form. Default [`LsoVariant::Faithful`].
    pub variant: LsoVariant,
    /// What ranks the roles. Default [`LsoRoles::Fitness`].
    pub roles: LsoRoles,
    /// How many lions are lionesses. Default [`LsoLionesses::Fixed`].
    pub lionesses: LsoLionesses,
    /// The king's set in [`LsoMode::Paper`]. Default [`LsoKingSet::PerDimension`].
    pub king_set: LsoKingSet,
    /// What `crossover` means in [`LsoMode::Paper`]. Default [`LsoCrossover::Blend`].
    pub crossover_rule: LsoCrossover,
    /// The cubs' schedule. Default [`LsoCubSchedule::FromZero`].
    pub cub_schedule: LsoCubSchedule,
    /// Fraction `beta` of lions that are lionesses, in `[0, 0.5]`. Default 0.2 (the original
    /// LSO draws it in (0, 0.5); public codes use 0.2).
    pub adult_fraction: f64,
    /// `step = step_fraction * (high - low)`, > 0. Default 0.1 (the original LSO's).
    pub step_fraction: f64,
    /// Crossover coefficient `a` of eqs. (11-12), in `[0, 1]`. Default 0.7 (the paper's).
    pub crossover: f64,
    /// The king's step `Delta = king_step_fraction * high` of eq. (10), > 0. Default 1e-4
    /// (the paper's).
    pub king_step_fraction: f64,
    /// `Delta_max` of eq. (10), > 0, in the units of the search space (for a pose: metres
    /// and radians alike). The paper gives no value. Default infinity (never clips).
    pub king_step_max: f64,
    /// Seed of the optimiser's stream.
    pub seed: u64,
}

impl Default for LsoConfig {
    fn default() -> Self {
        Self {
            n_lions: 30,
            iterations: 10,
            mode: LsoMode::Paper,
            variant: LsoVariant::Faithful,
            roles: LsoRoles::Fitness,
            lionesses: LsoLionesses::Fixed,
            king_set: LsoKingSet::PerDimension,
            crossover_rule: LsoCrossover::Blend,
            cub_schedule: LsoCubSchedule::FromZero,
            adult_fraction: 0.2,
            step_fraction: 0.1,
            crossover: 0.7,
            king_step_fraction: 1e-4,
            king_step_max: f64::INFINITY,
            seed: 0,
        }
    }
}

/// The most coordinates one evaluation batch of the king's line search holds (80 MB): the
/// search has `2 max(n / 2, 1)` candidates of `dims` values per dimension, so it is evaluated
/// in chunks of at most this many values (at least one candidate each).
const KING_BATCH_VALUES: usize = 10_000_000;

/// The most candidate coordinates the king's line search of [`LsoMode::Paper`] may build per
/// iteration in [`PopulationOptimizer::minimize`] (`2 max(n / 2, 1) dims^2`, a few tenths of a
/// second of work per iteration on one core; 10 lions in 10,000 dimensions would need ten
/// times this and took several seconds per iteration): past it `minimize` refuses the problem
/// at once instead of running for minutes. The filter's swarm step (3 dimensions) is not
/// subject to it.
pub const MAX_KING_VALUES: usize = 100_000_000;

/// The lion swarm optimiser.
#[derive(Debug, Clone, PartialEq)]
pub struct LsoOptimizer {
    config: LsoConfig,
}

impl LsoOptimizer {
    /// An optimiser; every parameter is checked against its documented domain.
    pub fn new(config: LsoConfig) -> Result<Self> {
        super::check_sizes("n_lions", config.n_lions, config.iterations)?;
        if !(0.0..=0.5).contains(&config.adult_fraction) {
            return Err(Error::param(
                "adult_fraction",
                "a fraction in [0, 0.5]",
                config.adult_fraction,
            ));
        }
        if !(config.step_fraction.is_finite() && config.step_fraction > 0.0) {
            return Err(Error::param(
                "step_fraction",
                "a finite number > 0",
                config.step_fraction,
            ));
        }
        if !(0.0..=1.0).contains(&config.crossover) {
            return Err(Error::param(
                "crossover",
                "a number in [0, 1]",
                config.crossover,
            ));
        }
        if !(config.king_step_fraction.is_finite() && config.king_step_fraction > 0.0) {
            return Err(Error::param(
                "king_step_fraction",
                "a finite number > 0",
                config.king_step_fraction,
            ));
        }
        if config.king_step_max.is_nan() || config.king_step_max <= 0.0 {
            return Err(Error::param(
                "king_step_max",
                "a number > 0 (infinity allowed)",
                config.king_step_max,
            ));
        }
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &LsoConfig {
        &self.config
    }

    /// Candidate coordinates of the king's line search per iteration for a pride of `n` in
    /// `dims` dimensions (`None` on overflow).
    fn king_values(n: usize, dims: usize) -> Option<usize> {
        (n / 2)
            .max(1)
            .checked_mul(2)?
            .checked_mul(dims)?
            .checked_mul(dims)
    }

    /// Runs the configured iterations (see [`PopulationOptimizer::optimize`]). With
    /// `bounds`, real dimensions are clipped to them and they are the search box; otherwise
    /// the box is the population's bounding box at each iteration. The king's line search is
    /// evaluated in batches of at most `king_batch_values` coordinates (at least one
    /// candidate): every candidate derives from the king's position at the start of the
    /// phase, and acceptance walks the candidates in order with a strict `>`, so the result
    /// does not depend on the batch size.
    fn run(
        &self,
        population: Population<'_>,
        objective: &mut dyn Objective,
        rng: &mut dyn Rng,
        observer: Option<&mut dyn Observer>,
        king_batch_values: usize,
    ) -> usize {
        // A pose (the filter's swarm step) as a constant: the loops over the dimensions are
        // then unrolled.
        match population.space.dims() {
            3 => self.run_in(population, objective, rng, observer, king_batch_values, 3),
            dims => self.run_in(
                population,
                objective,
                rng,
                observer,
                king_batch_values,
                dims,
            ),
        }
    }

    /// [`LsoOptimizer::run`] in a space of `dims` dimensions.
    #[inline(always)]
    fn run_in(
        &self,
        population: Population<'_>,
        objective: &mut dyn Objective,
        rng: &mut dyn Rng,
        mut observer: Option<&mut dyn Observer>,
        king_batch_values: usize,
        dims: usize,
    ) -> usize {
        let Population {
            space,
            positions,
            fitness,
            bounds,
            weights,
        } = population;
        let cfg = &self.config;
        let n = fitness.len();
        let total = cfg.iterations;
        if n < 2 || total == 0 || dims == 0 {
            return 0;
        }
        // Ranked by weight only where the particles' weights came with the population.
        let ranking = match (cfg.roles, weights) {
            (LsoRoles::Weight, Some(w)) if w.len() == n => Some(w),
            _ => None,
        };
        // Drawn once per call, before any other draw (a fixed share draws nothing).
        let adult_fraction = match cfg.lionesses {
            LsoLionesses::Fixed => cfg.adult_fraction,
            LsoLionesses::Drawn => 0.5 * (1.0 - rng.random::<f64>()),
        };
        let mut evaluations = 0;
        // The king's line search has 2 max(n / 2, 1) points per dimension, evaluated
        // `king_batch` at a time; every other batch (the joint king set included) has at
        // most n.
        let king_batch = (king_batch_values / dims).max(1);
        let mut batch = Batch::with_capacity(dims, n);
        let mut line =
            Moves::with_capacity(dims.saturating_mul(2 * (n / 2).max(1)).min(king_batch));
        let mut previous_king = positions[argmax(fitness) * dims..][..dims].to_vec();
        let mut candidate = vec![0.0; dims];
        let mut order: Vec<usize> = (0..n).collect();
        let mut keys = Vec::with_capacity(n);
        // Kept across the iterations: the roles, the survey about the king, the per-dimension
        // steps and the king's position.
        let mut lionesses: Vec<usize> = Vec::with_capacity(n);
        let mut survey = Survey::default();
        let (mut step, mut delta, mut g) = (vec![0.0; dims], vec![0.0; dims], vec![0.0; dims]);
        // The paper's king step needs the survey's reach even where the bounds give the box.
        let surveyed = bounds.is_none() || cfg.mode == LsoMode::Paper;
        for t in 0..total {
            rank_again(ranking.unwrap_or(fitness), &mut order, &mut keys);
            let king = order[0];
            let n_lionesses = ((adult_fraction * n as f64).round() as usize).min(n - 1);
            lionesses.clear();
            lionesses.extend_from_slice(&order[1..1 + n_lionesses]);
            let cubs = &order[1 + n_lionesses..];
            if surveyed {
                survey.measure(space, positions, n, king);
            }
            let (low, high) = match bounds {
                Some((l, h)) => (l, h),
                None => (&survey.low[..], &survey.high[..]),
            };
            for d in 0..dims {
                step[d] = cfg.step_fraction * (high[d] - low[d]);
            }
            let elapsed = match cfg.cub_schedule {
                LsoCubSchedule::FromZero => t,
                LsoCubSchedule::FromOne => t + 1,
            };
            let remaining = (total - elapsed) as f64 / total as f64;
            g.copy_from_slice(&positions[king * dims..][..dims]);
            let clip = |d: usize, v: f64| Clip::new(space, bounds, d).apply(v);
            let perturb = |c: f64, alpha: f64, gamma: f64| -> f64 {
                match cfg.variant {
                    LsoVariant::Faithful => c * (1.0 + alpha * gamma),
                    LsoVariant::Invariant => c + alpha * gamma,
                }
            };
            match cfg.mode {
                LsoMode::Paper => {
                    // King, eq. (10): line search of N/2 steps each way along every dimension.
                    // The farthest lion per group: the largest squared distance (the survey),
                    // then one square root (sqrt is monotone, so the bits are those of the
                    // largest root).
                    for (delta, group) in delta.iter_mut().zip(&space.groups[..dims]) {
                        let far = survey.reach_sq[*group].sqrt();
                        *delta = (far * cfg.king_step_fraction).min(cfg.king_step_max);
                    }
                    match cfg.king_set {
                        LsoKingSet::PerDimension => {
                            line.start_from(&g);
                            for d in 0..dims {
                                if delta[d] <= 0.0 {
                                    continue;
                                }
                                let (centre, delta) = (g[d], delta[d]);
                                let clip = Clip::new(space, bounds, d);
                                for j in 1..=(n / 2).max(1) {
                                    for sign in [-1.0, 1.0] {
                                        let value = clip.apply(centre + sign * j as f64 * delta);
                                        if line.push(d, value) >= king_batch {
                                            evaluations +=
                                                line.accept(objective, king, positions, fitness);
                                        }
                                    }
                                }
                            }
                            evaluations += line.accept(objective, king, positions, fitness);
                        }
                        LsoKingSet::Joint => {
                            if delta.iter().any(|&v| v > 0.0) {
                                for j in 1..=(n / 2).max(1) {
                                    for sign in [-1.0, 1.0] {
                                        for d in 0..dims {
                                            candidate[d] =
                                                clip(d, g[d] + sign * j as f64 * delta[d].max(0.0));
                                        }
                                        batch.push(king, &candidate);
                                    }
                                }
                            }
                        }
                    }
                    evaluations += batch.accept(objective, positions, fitness);
                    // Lionesses, eqs. (11-12): random pairs, arithmetic crossover.
                    shuffle(&mut lionesses, rng);
                    for pair in lionesses.chunks_exact(2) {
                        let (m, k) = (pair[0], pair[1]);
                        // The weight of the partner in each child: 1 - a for the fixed blend;
                        // with a as a probability, a drawn weight for a crossed pair.
                        let partner_weight = match cfg.crossover_rule {
                            LsoCrossover::Blend => 1.0 - cfg.crossover,
                            LsoCrossover::Probability => {
                                let crossed = rng.random::<f64>() < cfg.crossover;
                                let w: f64 = rng.random();
                                if !crossed {
                                    continue;
                                }
                                w
                            }
                        };
                        for (own, other) in [(m, k), (k, m)] {
                            for d in 0..dims {
                                candidate[d] = clip(
                                    d,
                                    space.lerp(
                                        d,
                                        positions[own * dims + d],
                                        positions[other * dims + d],
                                        partner_weight,
                                    ),
                                );
                            }
                            batch.push(own, &candidate);
                        }
                    }
                    evaluations += batch.accept(objective, positions, fitness);
                    // Cubs, eq. (13): toward the king, disturbance shrinking over the iterations.
                    g.copy_from_slice(&positions[king * dims..][..dims]);
                    for &i in cubs {
                        for d in 0..dims {
                            let centre = space.lerp(d, positions[i * dims + d], g[d], 0.5);
                            let gamma: f64 = rng.sample(StandardNormal);
                            candidate[d] = clip(d, perturb(centre, step[d] * remaining, gamma));
                        }
                        batch.push(i, &candidate);
                    }
                    evaluations += batch.accept(objective, positions, fitness);
                }
                LsoMode::Original => {
                    // King, eq. (6): scaled by its distance from the previous best.
                    let scale = (0..dims)
                        .map(|d| space.diff(d, previous_king[d], g[d]).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    for d in 0..dims {
                        let gamma: f64 = rng.sample(StandardNormal);
                        candidate[d] = clip(d, perturb(g[d], scale, gamma));
                    }
                    batch.push(king, &candidate);
                    // Lionesses, eqs. (7-8): midpoint with a random partner, disturbance
                    // alpha_f = step * exp(-30 t / T)^10.
                    let alpha_f = (-30.0 * t as f64 / total as f64).exp().powi(10);
                    for &i in &lionesses {
                        let partner = lionesses[rng.random_range(0..lionesses.len())];
                        for d in 0..dims {
                            let centre = space.lerp(
                                d,
                                positions[i * dims + d],
                                positions[partner * dims + d],
                                0.5,
                            );
                            let gamma: f64 = rng.sample(StandardNormal);
                            candidate[d] = clip(d, perturb(centre, step[d] * alpha_f, gamma));
                        }
                        batch.push(i, &candidate);
                    }
                    // Cubs, eq. (9): toward the king, a lioness, or away (g' = low + high - g).
                    for &i in cubs {
                        let q: f64 = rng.random();
                        let lioness = if lionesses.is_empty() {
                            king
                        } else {
                            lionesses[rng.random_range(0..lionesses.len())]
                        };
                        for d in 0..dims {
                            let target = if q <= 1.0 / 3.0 {
                                g[d]
                            } else if q <= 2.0 / 3.0 {
                                positions[lioness * dims + d]
                            } else {
                                space.normalise(d, low[d] + high[d] - g[d])
                            };
                            let centre = space.lerp(d, positions[i * dims + d], target, 0.5);
                            let gamma: f64 = rng.sample(StandardNormal);
                            candidate[d] = clip(d, perturb(centre, step[d] * remaining, gamma));
                        }
                        batch.push(i, &candidate);
                    }
                    evaluations += batch.accept(objective, positions, fitness);
                    previous_king.copy_from_slice(&g);
                }
            }
            if observe_iteration(&mut observer, space, positions, fitness, t, evaluations) {
                break;
            }
        }
        evaluations
    }
}

/// How a moved coordinate of one dimension is put back into the search space: an angle
/// wrapped, a real dimension clipped to the bounds if any.
#[derive(Clone, Copy)]
struct Clip {
    circular: bool,
    limits: Option<(f64, f64)>,
}

impl Clip {
    #[inline(always)]
    fn new(space: &Space, bounds: Option<(&[f64], &[f64])>, d: usize) -> Self {
        let circular = space.circular[d];
        let limits = match bounds {
            Some((l, h)) if !circular => Some((l[d], h[d])),
            _ => None,
        };
        Self { circular, limits }
    }

    #[inline(always)]
    fn apply(self, v: f64) -> f64 {
        match self.limits {
            Some((low, high)) => v.clamp(low, high),
            None => normalised(self.circular, v),
        }
    }
}

/// Fisher-Yates with the optimiser's stream.
fn shuffle(items: &mut [usize], rng: &mut dyn Rng) {
    for i in (1..items.len()).rev() {
        let j = rng.random_range(0..=i);
        items.swap(i, j);
    }
}

/// Shifts per lion past which [`rank_again`] stops inserting and sorts: a ranking far from
/// the previous one costs at most this much more than a sort. It changes no result.
const INSERTION_BUDGET: usize = 8;

/// Ranks the lions again, best first, ties by index; NaN ranks as -inf. `order` holds the
/// previous ranking (any permutation of the indices) and is overwritten with the new one.
///
/// The keys are sorted as integers: each is the fitness's position in `f64::total_cmp`'s
/// order, reversed, above the index, so the order is exactly that of sorting by
/// `(total_cmp descending, index)`. The keys are distinct, so there is one sorted order,
/// and the result does not depend on how it is found: by insertion from the previous
/// ranking, which an iteration's greedy moves (or weights that do not change) leave nearly
/// sorted, so that it costs about one comparison per lion; by a sort once insertion has
/// shifted more than [`INSERTION_BUDGET`] keys per lion.
fn rank_again(fitness: &[f64], order: &mut [usize], keys: &mut Vec<u128>) {
    keys.clear();
    keys.extend(order.iter().map(|&i| {
        let f = fitness[i];
        let f = if f.is_nan() { f64::NEG_INFINITY } else { f };
        // total_cmp's key as a signed integer, shifted to unsigned order.
        let bits = f.to_bits() as i64;
        let ordered = (bits ^ ((((bits >> 63) as u64) >> 1) as i64)) as u64 ^ (1 << 63);
        (u128::from(!ordered) << 64) | i as u128
    }));
    let budget = INSERTION_BUDGET.saturating_mul(keys.len());
    let mut shifts = 0;
    for i in 1..keys.len() {
        let key = keys[i];
        let mut j = i;
        while j > 0 && keys[j - 1] > key {
            keys[j] = keys[j - 1];
            j -= 1;
        }
        keys[j] = key;
        shifts += i - j;
        if shifts > budget {
            keys.sort_unstable();
            break;
        }
    }
    for (slot, key) in order.iter_mut().zip(keys.iter()) {
        *slot = *key as u64 as usize;
    }
}

impl PopulationOptimizer for LsoOptimizer {
    fn name(&self) -> &'static str {
        "lso"
    }

    fn iterations(&self) -> usize {
        self.config.iterations
    }

    fn seed(&self) -> u64 {
        self.config.seed
    }

    fn population_size(&self) -> usize {
        self.config.n_lions
    }

    fn uses_weights(&self) -> bool {
        self.config.roles == LsoRoles::Weight
    }

    fn optimize(
        &self,
        population: Population<'_>,
        objective: &mut dyn Objective,
        rng: &mut dyn Rng,
        observer: Option<&mut dyn Observer>,
    ) -> usize {
        self.run(population, objective, rng, observer, KING_BATCH_VALUES)
    }

    /// Refuses a problem whose king line search (paper mode) would exceed
    /// [`MAX_KING_VALUES`] coordinates per iteration.
    fn check_problem(&self, dims: usize) -> Result<()> {
        let n = self.config.n_lions;
        if self.config.mode == LsoMode::Paper && self.config.iterations > 0 {
            let cost = Self::king_values(n, dims);
            if cost.is_none_or(|c| c > MAX_KING_VALUES) {
                let cost = cost.map_or_else(|| "more than usize".to_string(), |c| c.to_string());
                return Err(Error::input(
                    "n_lions",
                    format!(
                        "the paper mode's king line search costs 2 max(n_lions / 2, 1) D^2 \
                         candidate coordinates per iteration, {cost} for n_lions = {n} and \
                         bounds of dimension D = {dims}; at most {MAX_KING_VALUES} are allowed \
                         (use fewer dimensions or lions, or mode=\"original\")"
                    ),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
#[path = "lso_tests.rs"]
mod tests;
