//! GFA: the gravitational-field step of GFA-FastSLAM 2.0, the paper's comparator (its
//! reference [33]).
//!
//! **A reconstruction.** The equations of [33] are not public; this follows the paper's
//! description: the particles are dust, the heaviest ("central") dust attracts the others
//! through a movement factor and a rotation factor, and dust that comes too close is pushed
//! away. Per iteration `t` of `T`, for every particle `i` other than the centre `c`
//! (masses `m = w / sum w`, `c = argmax m`):
//!
//! `d = p_c - p_i`, `lambda = lambda0 (1 - m_i / m_c) U(0, 1)`,
//! `phi = phi0 (T - t) / T U(-1, 1)`, `p_i' = p_c - (1 - lambda) R(phi) d`,
//! `theta_i' = theta_i + lambda wrap(theta_c - theta_i)`; a new position closer than
//! `r_min` to the centre is pushed out to `r_min`; a move is kept only if it improves the
//! particle's fitness.
//!
//! Outside a filter (minimising a function of `D` real dimensions) the same rules apply to
//! every real dimension, the rotation acting in the plane of the first two; the masses are
//! then the fitness rescaled between the worst and the best member, recomputed at every
//! iteration, so the centre is the best member of the moment.

use rand::{Rng, RngExt};

use super::{
    argmax, observe_iteration, Objective, Observer, Population, PopulationOptimizer, Space,
};
use crate::error::{Error, Result};

/// Parameters of the GFA step.
#[derive(Debug, Clone, PartialEq)]
pub struct GfaConfig {
    /// Iterations `T` (0 does nothing). Default 5.
    pub iterations: usize,
    /// Movement factor `lambda0`, in `[0, 1]`. Default 0.5.
    pub attraction: f64,
    /// Largest rotation `phi0` (rad), >= 0, shrinking linearly over the iterations.
    /// Default 0.2.
    pub rotation: f64,
    /// Repulsion radius `r_min` (m), >= 0. Default 0.01.
    pub min_radius: f64,
    /// Population size for [`PopulationOptimizer::minimize`] (>= 2). Default 30. In a
    /// filter the population is the particle set and this is not used.
    pub population: usize,
    /// Seed of the step's stream.
    pub seed: u64,
}

impl Default for GfaConfig {
    fn default() -> Self {
        Self {
            iterations: 5,
            attraction: 0.5,
            rotation: 0.2,
            min_radius: 0.01,
            population: 30,
            seed: 0,
        }
    }
}

/// The GFA particle-set step.
#[derive(Debug, Clone, PartialEq)]
pub struct GfaOptimizer {
    config: GfaConfig,
}

impl GfaOptimizer {
    /// A GFA step; parameters are checked against their documented domains.
    pub fn new(config: GfaConfig) -> Result<Self> {
        super::check_sizes("population", config.population, config.iterations)?;
        if !(0.0..=1.0).contains(&config.attraction) {
            return Err(Error::param(
                "attraction",
                "a number in [0, 1]",
                config.attraction,
            ));
        }
        if !(config.rotation.is_finite() && config.rotation >= 0.0) {
            return Err(Error::param(
                "rotation",
                "a finite angle >= 0 (rad)",
                config.rotation,
            ));
        }
        if !(config.min_radius.is_finite() && config.min_radius >= 0.0) {
            return Err(Error::param(
                "min_radius",
                "a finite distance >= 0 (m)",
                config.min_radius,
            ));
        }
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &GfaConfig {
        &self.config
    }

    /// One iteration's candidate for member `i`: attracted toward the centre `c` by
    /// `lambda`, its offset rotated by `phi` in the plane of the first two real
    /// dimensions, pushed out to `r_min` when closer, angles blended toward the centre's.
    #[allow(clippy::too_many_arguments)]
    fn candidate(
        &self,
        space: &Space,
        real: &[usize],
        row: &[f64],
        centre: &[f64],
        lambda: f64,
        phi: f64,
        offset: &mut Vec<f64>,
        out: &mut Vec<f64>,
    ) {
        let start = out.len();
        out.extend_from_slice(row);
        let cand = &mut out[start..];
        // The offset from the member to the centre, over the real dimensions.
        offset.clear();
        offset.extend(real.iter().map(|&d| centre[d] - row[d]));
        if offset.len() >= 2 {
            let (s, c) = crate::math::trig::sin_cos(phi);
            let (dx, dy) = (offset[0], offset[1]);
            offset[0] = c * dx - s * dy;
            offset[1] = s * dx + c * dy;
        }
        offset.iter_mut().for_each(|o| *o *= 1.0 - lambda);
        // hypot only where the squares would overflow (it costs a tenth of a run).
        let r2: f64 = offset.iter().map(|o| o * o).sum();
        let r = if r2.is_finite() {
            r2.sqrt()
        } else {
            offset.iter().fold(0.0f64, |acc, o| acc.hypot(*o))
        };
        if !offset.is_empty() && r < self.config.min_radius {
            // Too close to the centre: push out along the offset, or when it vanishes along
            // the centre's first angle (a pose: its heading), else the first real axis.
            if r > 0.0 {
                offset
                    .iter_mut()
                    .for_each(|o| *o = *o / r * self.config.min_radius);
            } else {
                offset.iter_mut().for_each(|o| *o = 0.0);
                match space.circular.iter().position(|&c| c) {
                    Some(a) if offset.len() >= 2 => {
                        offset[0] = centre[a].cos() * self.config.min_radius;
                        offset[1] = centre[a].sin() * self.config.min_radius;
                    }
                    _ => offset[0] = self.config.min_radius,
                }
            }
        }
        for (&d, o) in real.iter().zip(offset.iter()) {
            cand[d] = centre[d] - o;
        }
        for d in (0..space.dims()).filter(|&d| space.circular[d]) {
            cand[d] = space.normalise(d, row[d] + lambda * space.diff(d, centre[d], row[d]));
        }
    }

    /// Runs the configured iterations (see [`PopulationOptimizer::optimize`]): members move
    /// toward the heaviest, `weights` are the masses (from the fitness when `None`).
    fn run(
        &self,
        population: Population<'_>,
        objective: &mut dyn Objective,
        rng: &mut dyn Rng,
        mut observer: Option<&mut dyn Observer>,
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
        let dims = space.dims();
        if n < 2 || cfg.iterations == 0 || dims == 0 {
            return 0;
        }
        let real: Vec<usize> = (0..dims).filter(|&d| !space.circular[d]).collect();
        let mut offset = Vec::with_capacity(real.len());
        let mut centre_row = vec![0.0; dims];
        let mut masses = weights.map(<[f64]>::to_vec).unwrap_or_default();
        let mut evaluations = 0;
        let mut candidates = Vec::with_capacity(dims * n);
        let mut owners = Vec::with_capacity(n);
        let mut values = vec![0.0; n];
        for t in 0..cfg.iterations {
            // A particle set's masses are its weights, fixed during the step; otherwise the
            // masses follow the fitness, so the centre is the best member of the moment.
            if weights.is_none() {
                masses = masses_from_fitness(fitness);
            }
            let centre = argmax(&masses);
            let mc = masses[centre].max(f64::MIN_POSITIVE);
            centre_row.copy_from_slice(&positions[dims * centre..dims * (centre + 1)]);
            let c = &centre_row;
            let phi_max = cfg.rotation * (cfg.iterations - t) as f64 / cfg.iterations as f64;
            candidates.clear();
            owners.clear();
            for i in (0..n).filter(|&i| i != centre) {
                let lambda =
                    cfg.attraction * (1.0 - masses[i] / mc).clamp(0.0, 1.0) * rng.random::<f64>();
                let phi = phi_max * (2.0 * rng.random::<f64>() - 1.0);
                let row = &positions[dims * i..dims * (i + 1)];
                self.candidate(
                    space,
                    &real,
                    row,
                    c,
                    lambda,
                    phi,
                    &mut offset,
                    &mut candidates,
                );
                if let Some((lo, hi)) = bounds {
                    let cand = &mut candidates[dims * owners.len()..];
                    for &d in &real {
                        cand[d] = cand[d].clamp(lo[d], hi[d]);
                    }
                }
                owners.push(i);
            }
            let m = owners.len();
            objective.evaluate(&candidates, &owners, &mut values[..m]);
            evaluations += m;
            for (k, &i) in owners.iter().enumerate() {
                if values[k] > fitness[i] {
                    fitness[i] = values[k];
                    positions[dims * i..dims * (i + 1)]
                        .copy_from_slice(&candidates[dims * k..dims * (k + 1)]);
                }
            }
            if observe_iteration(&mut observer, space, positions, fitness, t, evaluations) {
                break;
            }
        }
        evaluations
    }
}

/// Masses for a population that is not a particle set: the fitness rescaled to `[0, 1]`
/// between the worst and the best finite member (the gravitational search's rule), uniform
/// when they are all equal. Members with NaN or infinite fitness weigh nothing.
fn masses_from_fitness(fitness: &[f64]) -> Vec<f64> {
    let finite = || fitness.iter().copied().filter(|f| f.is_finite());
    let best = finite().fold(f64::NEG_INFINITY, f64::max);
    let worst = finite().fold(f64::INFINITY, f64::min);
    if best.partial_cmp(&worst) != Some(std::cmp::Ordering::Greater) {
        return vec![1.0; fitness.len()];
    }
    // Halves keep the range finite when best - worst would overflow.
    let range = best / 2.0 - worst / 2.0;
    fitness
        .iter()
        .map(|&f| {
            if f.is_finite() {
                ((f / 2.0 - worst / 2.0) / range).clamp(0.0, 1.0)
            } else {
                0.0
            }
        })
        .collect()
}

impl PopulationOptimizer for GfaOptimizer {
    fn name(&self) -> &'static str {
        "gfa"
    }

    fn iterations(&self) -> usize {
        self.config.iterations
    }

    fn seed(&self) -> u64 {
        self.config.seed
    }

    fn population_size(&self) -> usize {
        self.config.population
    }

    fn uses_weights(&self) -> bool {
        true
    }

    fn optimize(
        &self,
        population: Population<'_>,
        objective: &mut dyn Objective,
        rng: &mut dyn Rng,
        observer: Option<&mut dyn Observer>,
    ) -> usize {
        self.run(population, objective, rng, observer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fitness: minus the squared distance from (10, -3), heading ignored.
    struct Bowl;
    impl Objective for Bowl {
        fn evaluate(&mut self, c: &[f64], owners: &[usize], out: &mut [f64]) {
            for k in 0..owners.len() {
                out[k] = -((c[3 * k] - 10.0).powi(2) + (c[3 * k + 1] + 3.0).powi(2));
            }
        }
    }

    #[test]
    fn attracts_toward_the_heaviest_and_never_worsens() -> Result<()> {
        let gfa = GfaOptimizer::new(GfaConfig {
            iterations: 20,
            ..GfaConfig::default()
        })?;
        let mut rng = crate::rng::stream(1, crate::rng::Domain::Optimizer);
        let mut positions = vec![10.0, -3.0, 0.0, 14.0, 1.0, 3.0, 5.0, -9.0, -3.0];
        let mut fitness = vec![0.0; 3];
        Bowl.evaluate(&positions.clone(), &[0, 1, 2], &mut fitness);
        let before = fitness.clone();
        let masses = [0.8, 0.1, 0.1];
        let population = Population {
            space: &Space::pose(),
            positions: &mut positions,
            fitness: &mut fitness,
            bounds: None,
            weights: Some(&masses),
        };
        gfa.optimize(population, &mut Bowl, &mut rng, None);
        for i in 1..3 {
            assert!(
                fitness[i] > before[i],
                "particle {i} did not improve: {} -> {}",
                before[i],
                fitness[i]
            );
        }
        assert_eq!(&positions[..3], &[10.0, -3.0, 0.0]);
        Ok(())
    }

    #[test]
    fn minimises_the_sphere_in_several_dimensions() -> Result<()> {
        let gfa = GfaOptimizer::new(GfaConfig {
            iterations: 300,
            seed: 5,
            ..GfaConfig::default()
        })?;
        let dims = 4;
        let mut f = |c: &[f64], out: &mut [f64]| {
            for (k, v) in out.iter_mut().enumerate() {
                *v = crate::swarm::objectives::sphere(&c[k * dims..(k + 1) * dims]);
            }
        };
        let m = gfa.minimize(&mut f, &[-5.0; 4], &[5.0; 4], None)?;
        let first = -m.history[0].best_fitness;
        assert!(m.fun < 0.05 && m.fun < 0.1 * first, "{first} -> {}", m.fun);
        for w in m.history.windows(2) {
            assert!(w[1].best_fitness >= w[0].best_fitness);
        }
        assert_eq!(m.evaluations, 30 + 300 * 29);
        Ok(())
    }

    #[test]
    fn masses_from_fitness_rescale_between_worst_and_best() {
        assert_eq!(
            masses_from_fitness(&[-3.0, -1.0, f64::NAN, -2.0]),
            [0.0, 1.0, 0.0, 0.5]
        );
        assert_eq!(masses_from_fitness(&[2.0, 2.0]), [1.0, 1.0]);
        assert_eq!(
            masses_from_fitness(&[-f64::MAX, f64::MAX, 0.0]),
            [0.0, 1.0, 0.5]
        );
    }
}
