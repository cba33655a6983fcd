//! Swarm optimisers over a population of candidate solutions, behind one trait,
//! [`PopulationOptimizer`]: the lion swarm ([`lso`]), the gravitational-field reconstruction
//! ([`gfa`]) and a standard particle swarm ([`pso`]). Each maximises a fitness evaluated in
//! batches, so that an objective implemented in Python is called once per phase, and each
//! serves two uses: as a general optimiser ([`PopulationOptimizer::minimize`]) and as the
//! step that moves a particle set after importance sampling in the swarm FastSLAM 2.0
//! variants, where member `i` is particle `i` and its fitness is the likelihood under its
//! own map.
//!
//! Adding an optimiser: one file here implementing [`PopulationOptimizer`], one arm in the
//! binding's optimiser description, one Python class and one registry entry
//! (`docs/architecture.md`).

pub mod firefly;
pub mod gfa;
pub mod lso;
mod lso_candidates;
mod minimize;
pub mod objectives;
pub mod pso;

pub use minimize::{minimize, minimize_interruptible, Minimum};

use std::fmt::Debug;

use rand::Rng;

use crate::error::{Error, Result};
use crate::math::angle::wrap_angle;

/// The largest population [`PopulationOptimizer::minimize`] builds, as the largest particle
/// set a filter takes: beyond it the population's arrays alone would exhaust memory.
pub const MAX_POPULATION: usize = 10_000_000;

/// The largest iteration count an optimiser accepts (a bound on the time of one call).
pub const MAX_ITERATIONS: usize = 1_000_000;

/// Checks a population size (`2..=MAX_POPULATION`) and an iteration count
/// (`0..=MAX_ITERATIONS`), naming the parameters.
pub(crate) fn check_sizes(
    population_name: &'static str,
    population: usize,
    iterations: usize,
) -> Result<()> {
    if !(2..=MAX_POPULATION).contains(&population) {
        return Err(Error::param(
            population_name,
            format!("an integer in [2, {MAX_POPULATION}]"),
            population,
        ));
    }
    if iterations > MAX_ITERATIONS {
        return Err(Error::param(
            "iterations",
            format!("an integer in [0, {MAX_ITERATIONS}]"),
            iterations,
        ));
    }
    Ok(())
}

/// A population moved in place by a [`PopulationOptimizer`].
///
/// Invariant on entry and on return: `fitness[i]` is the fitness of row `i` of `positions`
/// (`fitness.len()` rows of `space.dims()` values each).
pub struct Population<'a> {
    /// The search space (which dimensions are angles).
    pub space: &'a Space,
    /// Row-major positions, one row per member.
    pub positions: &'a mut [f64],
    /// One fitness per member (higher is better).
    pub fitness: &'a mut [f64],
    /// A search box `(lower, upper)`: real dimensions are clipped to it. `None`: the box is
    /// the population's own bounding box.
    pub bounds: Option<(&'a [f64], &'a [f64])>,
    /// Normalised importance weights when the members are particles of a filter (GFA's
    /// masses). `None`: an optimiser that needs masses derives them from the fitness.
    pub weights: Option<&'a [f64]>,
}

/// An optimiser that moves a population toward higher fitness; implemented by every swarm
/// the filters can use (`FastSlam2` with an optimizer) and exposed to Python.
///
/// Implementations are deterministic functions of their configuration, the population and
/// the random stream they are given: the filter passes a stream keyed by its seed and the
/// update's index, so results do not depend on threads.
pub trait PopulationOptimizer: Debug + Send + Sync {
    /// Short name: `"lso"`, `"gfa"`, `"pso"`. The filter's algorithm is `"{name}-fastslam2"`.
    fn name(&self) -> &'static str;

    /// Iterations per call of [`PopulationOptimizer::optimize`]; 0 leaves every member
    /// where it is (the filter is then FastSLAM 2.0 exactly).
    fn iterations(&self) -> usize;

    /// Seed of the optimiser's own stream, mixed with the filter's seed in a filter.
    fn seed(&self) -> u64;

    /// Population size used by [`PopulationOptimizer::minimize`] (in a filter the
    /// population is the particle set).
    fn population_size(&self) -> usize;

    /// Runs the configured iterations on `population` in place and returns the number of
    /// objective evaluations. `observer` receives each iteration's summary.
    fn optimize(
        &self,
        population: Population<'_>,
        objective: &mut dyn Objective,
        rng: &mut dyn Rng,
        observer: Option<&mut dyn Observer>,
    ) -> usize;

    /// Whether [`Population::weights`] matters to this optimiser; a filter computes the
    /// normalised weights only for those that read them. Default: false.
    fn uses_weights(&self) -> bool {
        false
    }

    /// Refuses, before any work, a `minimize` problem of `dims` dimensions that this
    /// optimiser could not afford (its cost grows faster than the population's size).
    /// Default: every problem is accepted.
    fn check_problem(&self, dims: usize) -> Result<()> {
        let _ = dims;
        Ok(())
    }

    /// Minimises `f` over the box `[lower, upper]` from a uniform initial population of
    /// [`PopulationOptimizer::population_size`] members (see [`minimize`]).
    fn minimize(
        &self,
        f: &mut dyn FnMut(&[f64], &mut [f64]),
        lower: &[f64],
        upper: &[f64],
        observer: Option<&mut dyn Observer>,
    ) -> Result<Minimum> {
        minimize(self, f, lower, upper, observer)
    }
}

/// Fitness of candidate positions (higher is better).
pub trait Objective {
    /// `candidates` holds `owners.len()` positions of `dims` values each, row after row;
    /// candidate `k` is proposed for lion `owners[k]`. Writes one fitness per candidate.
    fn evaluate(&mut self, candidates: &[f64], owners: &[usize], fitness: &mut [f64]);

    /// The points of a line search, all proposed for lion `owner`: candidate `k` is `base`
    /// with coordinate `moves[k].0` set to `moves[k].1`. Writes one fitness per candidate,
    /// the values [`Objective::evaluate`] gives those rows. The default writes the rows out
    /// and calls it; an objective that shares work between such candidates overrides it
    /// (the filter's swarm step: LSO's king searches `3N` of them per iteration).
    fn evaluate_moves(
        &mut self,
        owner: usize,
        base: &[f64],
        moves: &[(usize, f64)],
        fitness: &mut [f64],
    ) {
        let mut rows = Vec::with_capacity(moves.len() * base.len());
        for &(d, value) in moves {
            let start = rows.len();
            rows.extend_from_slice(base);
            rows[start + d] = value;
        }
        self.evaluate(&rows, &vec![owner; moves.len()], fitness);
    }
}

/// One iteration's summary, passed to an [`Observer`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterationState {
    /// 0-based iteration index.
    pub iteration: usize,
    /// Best fitness in the population after the iteration.
    pub best_fitness: f64,
    /// Mean fitness after the iteration.
    pub mean_fitness: f64,
    /// Mean distance of the positions from their centroid (circular dimensions wrapped).
    pub diversity: f64,
    /// Candidates evaluated so far.
    pub evaluations: usize,
}

/// Receives each iteration's state: logging, progress and plotting hang off observers.
pub trait Observer {
    /// Called after every iteration.
    fn observe(&mut self, state: &IterationState);

    /// Polled after every [`Observer::observe`]: true ends the optimisation there, with
    /// the population as that iteration left it (how [`minimize_interruptible`] stops).
    /// Default: never.
    fn should_stop(&mut self) -> bool {
        false
    }
}

/// An observer that keeps every iteration's state.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct History(pub Vec<IterationState>);

impl Observer for History {
    fn observe(&mut self, state: &IterationState) {
        self.0.push(*state);
    }
}

/// The search space: dimension count and which dimensions are angles (wrapped into
/// `[-pi, pi)` after every move, and averaged on the circle).
#[derive(Debug, Clone, PartialEq)]
pub struct Space {
    /// Whether each dimension is an angle.
    pub circular: Vec<bool>,
    /// Distance group of each dimension: the king's step of eq. (10) uses the largest
    /// distance from the king within each group (position and heading of a pose apart).
    pub groups: Vec<usize>,
}

impl Space {
    /// `dims` real dimensions in one distance group.
    pub fn euclidean(dims: usize) -> Self {
        Self {
            circular: vec![false; dims],
            groups: vec![0; dims],
        }
    }

    /// A planar pose `[x, y, heading]`: position and heading are separate groups.
    pub fn pose() -> Self {
        Self {
            circular: vec![false, false, true],
            groups: vec![0, 0, 1],
        }
    }

    /// Number of dimensions.
    pub fn dims(&self) -> usize {
        self.circular.len()
    }

    /// `a - b` in dimension `d`.
    #[inline]
    pub(crate) fn diff(&self, d: usize, a: f64, b: f64) -> f64 {
        offset(self.circular[d], a, b)
    }

    /// Puts a value back into its domain.
    #[inline]
    pub(crate) fn normalise(&self, d: usize, v: f64) -> f64 {
        normalised(self.circular[d], v)
    }

    /// `a + t (b - a)`, on the circle for angles.
    #[inline]
    pub(crate) fn lerp(&self, d: usize, a: f64, b: f64, t: f64) -> f64 {
        self.normalise(d, a + t * self.diff(d, b, a))
    }

    /// Mean distance from the centroid (angles about the first row's value).
    pub(crate) fn diversity(&self, positions: &[f64], n: usize) -> f64 {
        // A pose (the filter's swarm step) as a constant, so the loops are unrolled.
        match self.dims() {
            3 => self.diversity_in(positions, n, 3),
            dims => self.diversity_in(positions, n, dims),
        }
    }

    #[inline(always)]
    fn diversity_in(&self, positions: &[f64], n: usize, dims: usize) -> f64 {
        if n == 0 || dims == 0 {
            return 0.0;
        }
        let circular = &self.circular[..dims];
        let rows = &positions[..n * dims];
        let first = &rows[..dims];
        // Each row's offset from the first row, dimension by dimension.
        let mut centre = vec![0.0; dims];
        for row in rows.chunks_exact(dims) {
            for (c, o) in centre.iter_mut().zip(offsets(circular, row, first)) {
                *c += o;
            }
        }
        centre.iter_mut().for_each(|c| *c /= n as f64);
        rows.chunks_exact(dims)
            .map(|row| {
                offsets(circular, row, first)
                    .zip(&centre)
                    .map(|(o, c)| {
                        let off = o - c;
                        off * off
                    })
                    .sum::<f64>()
                    .sqrt()
            })
            .sum::<f64>()
            / n as f64
    }
}

/// `row - first` dimension by dimension, angles wrapped.
fn offsets<'a>(
    circular: &'a [bool],
    row: &'a [f64],
    first: &'a [f64],
) -> impl Iterator<Item = f64> + 'a {
    row.iter()
        .zip(first)
        .zip(circular)
        .map(|((v, f), circular)| offset(*circular, *v, *f))
}

/// `v` put back into its domain: wrapped when the dimension is an angle ([`Space::normalise`]
/// given the flag).
#[inline]
pub(crate) fn normalised(circular: bool, v: f64) -> f64 {
    if circular {
        wrap_angle(v)
    } else {
        v
    }
}

/// `a - b`, wrapped when the dimension is an angle ([`Space::diff`] given the flag).
#[inline]
fn offset(circular: bool, a: f64, b: f64) -> f64 {
    if circular {
        wrap_angle(a - b)
    } else {
        a - b
    }
}

/// The per-dimension bounding box of a population (angles: about the best lion, so the box
/// does not straddle the branch cut).
pub(crate) fn bounding_box(
    space: &Space,
    positions: &[f64],
    n: usize,
    best: usize,
) -> (Vec<f64>, Vec<f64>) {
    let mut survey = Survey::default();
    survey.measure(space, positions, n, best);
    (survey.low, survey.high)
}

/// A population seen from one of its members (the best, or LSO's king), in one pass with one
/// wrapped offset per coordinate: the per-dimension bounding box (angles unwrapped about that
/// member, so that the box does not straddle the branch cut) and, per distance group of
/// [`Space::groups`], the largest squared distance from it (eq. 10's king step).
#[derive(Debug, Default)]
pub(crate) struct Survey {
    pub low: Vec<f64>,
    pub high: Vec<f64>,
    /// Per group: the largest over the members of the sum of the group's squared offsets.
    pub reach_sq: Vec<f64>,
}

impl Survey {
    /// Measures the first `n` rows of `positions` about row `best`.
    pub(crate) fn measure(&mut self, space: &Space, positions: &[f64], n: usize, best: usize) {
        let dims = space.dims();
        let groups = space.groups.iter().copied().max().map_or(0, |m| m + 1);
        let (circular, group_of) = (&space.circular[..], space.groups.get(..dims).unwrap_or(&[]));
        let rows = Rows {
            circular,
            group_of,
            best_row: &positions[best * dims..(best + 1) * dims],
            rows: &positions[..n * dims],
        };
        // A pose (the filter's swarm step) in arrays on the stack, which the compiler keeps
        // in registers across the rows; any other space in vectors. The same arithmetic.
        // Each holds the low and high ends of the box, the reach per group, and the scratch
        // squares per dimension.
        if dims == 3 && groups <= 3 && group_of.len() == 3 {
            let mut b = [
                [f64::INFINITY; 3],
                [f64::NEG_INFINITY; 3],
                [0.0; 3],
                [0.0; 3],
            ];
            survey_rows(3, &rows, b.each_mut().map(|v| &mut v[..]));
            self.keep(&b[0], &b[1], &b[2][..groups]);
        } else {
            let mut b = [
                vec![f64::INFINITY; dims],
                vec![f64::NEG_INFINITY; dims],
                vec![0.0; groups],
                vec![0.0; dims],
            ];
            survey_rows(dims, &rows, b.each_mut().map(|v| &mut v[..]));
            self.keep(&b[0], &b[1], &b[2]);
        }
    }

    fn keep(&mut self, low: &[f64], high: &[f64], reach_sq: &[f64]) {
        for (to, from) in [
            (&mut self.low, low),
            (&mut self.high, high),
            (&mut self.reach_sq, reach_sq),
        ] {
            to.clear();
            to.extend_from_slice(from);
        }
    }
}

/// What [`Survey::measure`] passes over: `rows` of `best_row.len()` coordinates, the angle
/// flags and the group of each dimension (none when the groups do not cover the dimensions).
struct Rows<'a> {
    circular: &'a [bool],
    group_of: &'a [usize],
    best_row: &'a [f64],
    rows: &'a [f64],
}

/// [`Survey::measure`]'s pass over `rows` (of `dims` coordinates) about its best row:
/// `[low, high, reach_sq, squares]` are the box's ends and the reach per group, updated, and
/// `squares` (one per dimension) is scratch. A group's sum adds its squares in the order of
/// the dimensions, from 0, and costs `groups * dims` tests a row: the spaces in use have one
/// group or two. Every index of the pose's path is then a constant, so its arrays live in
/// registers.
#[inline(always)]
fn survey_rows(dims: usize, rows: &Rows<'_>, [low, high, reach_sq, squares]: [&mut [f64]; 4]) {
    let Rows {
        circular,
        group_of,
        best_row,
        rows,
    } = *rows;
    if dims == 0 {
        return;
    }
    let (circular, best_row) = (&circular[..dims], &best_row[..dims]);
    let (low, high, squares) = (&mut low[..dims], &mut high[..dims], &mut squares[..dims]);
    for row in rows.chunks_exact(dims) {
        for d in 0..dims {
            let off = offset(circular[d], row[d], best_row[d]);
            let v = if circular[d] {
                best_row[d] + off
            } else {
                row[d]
            };
            // Comparisons rather than `min` and `max`, which cost a few instructions more for
            // their NaN rules: a NaN fails both tests and is skipped, as `min` skips it.
            if v < low[d] {
                low[d] = v;
            }
            if v > high[d] {
                high[d] = v;
            }
            squares[d] = off * off;
        }
        for (g, reach) in reach_sq.iter_mut().enumerate() {
            let mut acc = 0.0;
            // An index to `dims` rather than a zip with `group_of` (whose length is not a
            // constant): the pose's loop keeps constant bounds.
            #[allow(clippy::needless_range_loop)]
            for d in 0..dims {
                if group_of.get(d) == Some(&g) {
                    acc += squares[d];
                }
            }
            if acc > *reach {
                *reach = acc;
            }
        }
    }
}

/// Population statistics for an [`IterationState`].
pub(crate) fn summarise(
    space: &Space,
    positions: &[f64],
    fitness: &[f64],
    iteration: usize,
    evaluations: usize,
) -> IterationState {
    let n = fitness.len();
    let best = fitness.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let finite = || fitness.iter().copied().filter(|f| f.is_finite());
    let count = finite().count();
    let mean = if count == 0 {
        f64::NEG_INFINITY
    } else {
        finite().sum::<f64>() / count as f64
    };
    IterationState {
        iteration,
        best_fitness: best,
        mean_fitness: mean,
        diversity: space.diversity(positions, n),
        evaluations,
    }
}

/// Reports iteration `iteration` to `observer`, if any; true when it asks the optimiser to
/// stop.
pub(crate) fn observe_iteration(
    observer: &mut Option<&mut dyn Observer>,
    space: &Space,
    positions: &[f64],
    fitness: &[f64],
    iteration: usize,
    evaluations: usize,
) -> bool {
    match observer.as_deref_mut() {
        Some(obs) => {
            obs.observe(&summarise(
                space,
                positions,
                fitness,
                iteration,
                evaluations,
            ));
            obs.should_stop()
        }
        None => false,
    }
}

/// Per member `i`, `candidates`' row `i` becomes its best position where `values[i]` beats
/// its best fitness (the swarms that move every member once per iteration: PSO, firefly).
pub(crate) fn keep_improvements(
    values: &[f64],
    candidates: &[f64],
    best_positions: &mut [f64],
    best_fitness: &mut [f64],
    dims: usize,
) {
    for (i, &value) in values.iter().enumerate() {
        if value > best_fitness[i] {
            best_fitness[i] = value;
            best_positions[i * dims..(i + 1) * dims]
                .copy_from_slice(&candidates[i * dims..(i + 1) * dims]);
        }
    }
}

/// Index of the largest fitness (NaN counts as worst; ties go to the lowest index).
pub(crate) fn argmax(fitness: &[f64]) -> usize {
    let mut best = 0;
    for (i, &f) in fitness.iter().enumerate() {
        if f > fitness[best] || fitness[best].is_nan() {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The survey's reach is, per group, the largest sum of the group's squared offsets from
    /// the best row (angles wrapped), and its box is `bounding_box`'s, bit for bit, on the
    /// pose's path and on the general one; a space whose groups do not cover its dimensions
    /// still gets its box.
    #[test]
    fn the_survey_reaches_the_farthest_member_of_each_group() {
        let rows: Vec<f64> = (0..7 * 4)
            .map(|k| ((k * 37 % 23) as f64 - 11.0) * 0.41)
            .collect();
        let pose = Space::pose();
        let mixed = Space {
            circular: vec![false, true, false, true],
            groups: vec![0, 1, 0, 2],
        };
        let short = Space {
            circular: vec![false, false, true],
            groups: vec![0],
        };
        for (space, n, best) in [(&pose, 9, 4), (&mixed, 7, 2), (&short, 9, 0)] {
            let dims = space.dims();
            let mut survey = Survey::default();
            survey.measure(space, &rows, n, best);
            let groups = space.groups.iter().max().map_or(0, |m| m + 1);
            let mut expected = vec![0.0f64; groups];
            let (mut low, mut high) = (vec![f64::INFINITY; dims], vec![f64::NEG_INFINITY; dims]);
            let best_row = &rows[best * dims..(best + 1) * dims];
            for row in rows[..n * dims].chunks_exact(dims) {
                for d in 0..dims {
                    let v = best_row[d] + space.diff(d, row[d], best_row[d]);
                    let v = if space.circular[d] { v } else { row[d] };
                    (low[d], high[d]) = (low[d].min(v), high[d].max(v));
                }
                let mut sums = vec![0.0f64; groups];
                for d in 0..dims.min(space.groups.len()) {
                    let off = space.diff(d, row[d], best_row[d]);
                    sums[space.groups[d]] += off * off;
                }
                for (e, s) in expected.iter_mut().zip(&sums) {
                    *e = e.max(*s);
                }
            }
            if space.groups.len() < dims {
                // Not every dimension has a group: the reach is not defined, the box is.
                assert_eq!(survey.reach_sq.len(), groups);
            } else {
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&survey.reach_sq), bits(&expected), "{space:?}");
                assert!(expected.iter().all(|&e| e > 0.0));
            }
            assert_eq!(
                bounding_box(space, &rows, n, best),
                (low.clone(), high.clone())
            );
            assert_eq!((survey.low, survey.high), (low.clone(), high.clone()));
            assert!((0..dims).all(|d| high[d] > low[d]), "{space:?}");
        }
    }

    #[test]
    fn diversity_is_the_mean_distance_from_the_centroid_across_the_branch_cut() {
        // Headings on both sides of +-pi: about the first row they are 3.0 + 0.1 k.
        let rows = [
            [1.0, 2.0, 3.0],
            [3.0, 2.0, 3.1],
            [1.0, 6.0, wrap_angle(3.2)],
            [3.0, 6.0, wrap_angle(3.3)],
        ];
        let positions: Vec<f64> = rows.iter().flatten().copied().collect();
        // Centroid (2, 4, 3.15): every row is (1, 2, 0.15 or 0.05) away.
        let expected =
            0.25 * (2.0 * (1.0 + 4.0 + 0.0225_f64).sqrt() + 2.0 * (1.0 + 4.0 + 0.0025_f64).sqrt());
        let got = Space::pose().diversity(&positions, 4);
        assert!((got - expected).abs() < 1e-12, "{got} vs {expected}");
    }

    /// The summary's and the bounding box's bits are those of the definitions written out
    /// directly with index loops: the centroid and the distances each take the offsets from
    /// the first row afresh, the mean is over a collected list of the finite fitness values,
    /// and the box wraps each heading about the best lion's.
    #[test]
    fn summary_equals_its_definitions_bit_for_bit() {
        let space = Space::pose();
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut uniform = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = 257;
        // Positions over tens of metres, headings on both sides of the branch cut.
        let positions: Vec<f64> = (0..n)
            .flat_map(|_| {
                let (x, y) = (40.0 * uniform() - 20.0, 30.0 * uniform() + 5.0);
                [
                    x,
                    y,
                    wrap_angle(std::f64::consts::PI + 0.6 * uniform() - 0.3),
                ]
            })
            .collect();
        let mut fitness: Vec<f64> = (0..n).map(|_| -50.0 * uniform()).collect();
        fitness[3] = f64::NAN;
        fitness[10] = f64::NEG_INFINITY;

        let dims = 3;
        let mut centre = [0.0; 3];
        for i in 0..n {
            for d in 0..dims {
                centre[d] += space.diff(d, positions[i * dims + d], positions[d]);
            }
        }
        centre.iter_mut().for_each(|c| *c /= n as f64);
        let diversity = (0..n)
            .map(|i| {
                (0..dims)
                    .map(|d| {
                        let off = space.diff(d, positions[i * dims + d], positions[d]) - centre[d];
                        off * off
                    })
                    .sum::<f64>()
                    .sqrt()
            })
            .sum::<f64>()
            / n as f64;
        let finite: Vec<f64> = fitness.iter().copied().filter(|f| f.is_finite()).collect();
        let mean = finite.iter().sum::<f64>() / finite.len() as f64;

        // The bounding box about lion 7, angles about its heading.
        let best = 7;
        let mut low = [f64::INFINITY; 3];
        let mut high = [f64::NEG_INFINITY; 3];
        for i in 0..n {
            for d in 0..dims {
                let v = if space.circular[d] {
                    positions[best * dims + d]
                        + wrap_angle(positions[i * dims + d] - positions[best * dims + d])
                } else {
                    positions[i * dims + d]
                };
                low[d] = low[d].min(v);
                high[d] = high[d].max(v);
            }
        }
        let (box_low, box_high) = bounding_box(&space, &positions, n, best);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&box_low), bits(&low));
        assert_eq!(bits(&box_high), bits(&high));
        assert!(
            high[2] > std::f64::consts::PI,
            "the heading box crosses the branch cut"
        );

        let state = summarise(&space, &positions, &fitness, 4, 99);
        assert_eq!(state.diversity.to_bits(), diversity.to_bits());
        assert_eq!(state.mean_fitness.to_bits(), mean.to_bits());
        assert_eq!(
            state.best_fitness,
            finite.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        );
        assert!(state.diversity > 1.0, "{}", state.diversity);
        assert_eq!((state.iteration, state.evaluations), (4, 99));
    }
}
