//! Particle swarm optimisation: the global-best swarm of Kennedy and Eberhart (1995) with
//! Clerc and Kennedy's constriction coefficients (2002), the optimiser of the PSO-FastSLAM
//! variants the paper cites (its references 18 and 25).
//!
//! Each member `i` keeps a position `x_i`, a velocity `v_i` (zero at the start) and the best
//! position it has visited, `p_i`; `g` is the best of all `p_i`. Per iteration, per
//! dimension `d`, with `r1, r2 ~ U(0, 1)` drawn afresh:
//!
//! `v = w v + c1 r1 (p_i - x_i) + c2 r2 (g - x_i)`, clamped to `+-v_max`,
//! `x_i = x_i + v`,
//!
//! differences on the circle for angles, `v_max = velocity_fraction (high - low)` over the
//! search box (the bounds, or the population's bounding box when the call starts). All moved
//! members are evaluated in one batch. On return each member holds its best position `p_i`,
//! so, as with the lion swarm's greedy moves, no member ends worse than it started.

use rand::{Rng, RngExt};

use super::{
    argmax, bounding_box, keep_improvements, observe_iteration, Objective, Observer, Population,
    PopulationOptimizer,
};
use crate::error::{Error, Result};

/// Parameters of the particle swarm, validated by [`PsoOptimizer::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct PsoConfig {
    /// Swarm size for [`PopulationOptimizer::minimize`] (>= 2). Default 30. In a filter the
    /// swarm is the particle set and this is not used.
    pub swarm_size: usize,
    /// Iterations (0 does nothing). Default 10, as the lion swarm's.
    pub iterations: usize,
    /// Inertia weight `w`, in `[0, 1]`. Default 0.7298 (Clerc and Kennedy's `chi`).
    pub inertia: f64,
    /// Cognitive coefficient `c1`, finite and >= 0. Default 1.49618 (`chi * 2.05`).
    pub cognitive: f64,
    /// Social coefficient `c2`, finite and >= 0. Default 1.49618 (`chi * 2.05`).
    pub social: f64,
    /// `v_max = velocity_fraction * (high - low)` per dimension, finite and > 0. Default 0.2.
    pub velocity_fraction: f64,
    /// Seed of the optimiser's stream.
    pub seed: u64,
}

impl Default for PsoConfig {
    fn default() -> Self {
        Self {
            swarm_size: 30,
            iterations: 10,
            inertia: 0.7298,
            cognitive: 1.49618,
            social: 1.49618,
            velocity_fraction: 0.2,
            seed: 0,
        }
    }
}

/// The particle swarm optimiser.
#[derive(Debug, Clone, PartialEq)]
pub struct PsoOptimizer {
    config: PsoConfig,
}

impl PsoOptimizer {
    /// An optimiser; every parameter is checked against its documented domain.
    pub fn new(config: PsoConfig) -> Result<Self> {
        super::check_sizes("swarm_size", config.swarm_size, config.iterations)?;
        if !(0.0..=1.0).contains(&config.inertia) {
            return Err(Error::param(
                "inertia",
                "a number in [0, 1]",
                config.inertia,
            ));
        }
        for (name, value) in [("cognitive", config.cognitive), ("social", config.social)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Error::param(name, "a finite number >= 0", value));
            }
        }
        if !(config.velocity_fraction.is_finite() && config.velocity_fraction > 0.0) {
            return Err(Error::param(
                "velocity_fraction",
                "a finite number > 0",
                config.velocity_fraction,
            ));
        }
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &PsoConfig {
        &self.config
    }
}

impl PopulationOptimizer for PsoOptimizer {
    fn name(&self) -> &'static str {
        "pso"
    }

    fn iterations(&self) -> usize {
        self.config.iterations
    }

    fn seed(&self) -> u64 {
        self.config.seed
    }

    fn population_size(&self) -> usize {
        self.config.swarm_size
    }

    fn optimize(
        &self,
        population: Population<'_>,
        objective: &mut dyn Objective,
        rng: &mut dyn Rng,
        mut observer: Option<&mut dyn Observer>,
    ) -> usize {
        let Population {
            space,
            positions: best_positions,
            fitness: best_fitness,
            bounds,
            ..
        } = population;
        let cfg = &self.config;
        let n = best_fitness.len();
        let dims = space.dims();
        if n < 2 || cfg.iterations == 0 || dims == 0 {
            return 0;
        }
        let (low, high) = match bounds {
            Some((l, h)) => (l.to_vec(), h.to_vec()),
            None => bounding_box(space, best_positions, n, argmax(best_fitness)),
        };
        // A dimension whose box is not a finite width (non-finite members) does not move.
        let v_max: Vec<f64> = (0..dims)
            .map(|d| {
                let width = high[d] - low[d];
                if width.is_finite() && width >= 0.0 {
                    cfg.velocity_fraction * width
                } else {
                    0.0
                }
            })
            .collect();
        let mut current = best_positions[..n * dims].to_vec();
        let mut velocity = vec![0.0; n * dims];
        let owners: Vec<usize> = (0..n).collect();
        let mut values = vec![f64::NEG_INFINITY; n];
        let mut evaluations = 0;
        for t in 0..cfg.iterations {
            let g = argmax(best_fitness);
            let global = best_positions[g * dims..(g + 1) * dims].to_vec();
            for i in 0..n {
                for d in 0..dims {
                    let k = i * dims + d;
                    let (r1, r2): (f64, f64) = (rng.random(), rng.random());
                    let x = current[k];
                    let v = cfg.inertia * velocity[k]
                        + cfg.cognitive * r1 * space.diff(d, best_positions[k], x)
                        + cfg.social * r2 * space.diff(d, global[d], x);
                    let v = if v.is_finite() {
                        v.max(-v_max[d]).min(v_max[d])
                    } else {
                        0.0
                    };
                    velocity[k] = v;
                    current[k] = match bounds {
                        Some((l, h)) if !space.circular[d] => (x + v).clamp(l[d], h[d]),
                        _ => space.normalise(d, x + v),
                    };
                }
            }
            objective.evaluate(&current, &owners, &mut values);
            evaluations += n;
            keep_improvements(&values, &current, best_positions, best_fitness, dims);
            if observe_iteration(
                &mut observer,
                space,
                best_positions,
                best_fitness,
                t,
                evaluations,
            ) {
                break;
            }
        }
        evaluations
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{stream, Domain};
    use crate::swarm::{objectives, History, Space};

    fn sphere_batch(dims: usize) -> impl FnMut(&[f64], &mut [f64]) {
        move |c: &[f64], out: &mut [f64]| {
            for (k, v) in out.iter_mut().enumerate() {
                *v = objectives::sphere(&c[k * dims..(k + 1) * dims]);
            }
        }
    }

    #[test]
    fn solves_the_sphere_and_the_best_never_worsens() -> Result<()> {
        for dims in [2, 5] {
            let pso = PsoOptimizer::new(PsoConfig {
                iterations: 200,
                seed: 3,
                ..PsoConfig::default()
            })?;
            let m = pso.minimize(
                &mut sphere_batch(dims),
                &vec![-5.0; dims],
                &vec![5.0; dims],
                None,
            )?;
            assert!(m.fun < 1e-6, "{dims} dims: {}", m.fun);
            assert_eq!(m.history.len(), 200);
            assert_eq!(m.evaluations, 30 + 200 * 30);
            for w in m.history.windows(2) {
                assert!(w[1].best_fitness >= w[0].best_fitness);
            }
            assert!(m.x.iter().all(|v| (-5.0..=5.0).contains(v)));
        }
        Ok(())
    }

    #[test]
    fn the_same_seed_gives_the_same_bits_and_another_seed_others() -> Result<()> {
        let run = |seed| -> Result<Vec<f64>> {
            let pso = PsoOptimizer::new(PsoConfig {
                iterations: 20,
                seed,
                ..PsoConfig::default()
            })?;
            Ok(pso
                .minimize(&mut sphere_batch(3), &[-5.0; 3], &[5.0; 3], None)?
                .x)
        };
        assert_eq!(run(1)?, run(1)?);
        assert_ne!(run(1)?, run(2)?);
        Ok(())
    }

    /// On a pose space the heading moves on the circle: a swarm around +-pi whose optimum
    /// is at pi converges there without crossing through zero.
    #[test]
    fn headings_move_on_the_circle() -> Result<()> {
        struct Heading;
        impl Objective for Heading {
            fn evaluate(&mut self, c: &[f64], owners: &[usize], out: &mut [f64]) {
                for k in 0..owners.len() {
                    let e = crate::wrap_angle(c[3 * k + 2] - std::f64::consts::PI);
                    out[k] = -(c[3 * k].powi(2) + c[3 * k + 1].powi(2) + e * e);
                }
            }
        }
        let pso = PsoOptimizer::new(PsoConfig {
            iterations: 60,
            ..PsoConfig::default()
        })?;
        let mut positions = Vec::new();
        for k in 0..10 {
            let h = if k % 2 == 0 { 3.0 } else { -3.0 };
            positions.extend_from_slice(&[0.1 * f64::from(k), -0.05 * f64::from(k), h]);
        }
        let mut fitness = vec![0.0; 10];
        let owners: Vec<usize> = (0..10).collect();
        Heading.evaluate(&positions, &owners, &mut fitness);
        let before = fitness.clone();
        let mut history = History::default();
        let population = Population {
            space: &Space::pose(),
            positions: &mut positions,
            fitness: &mut fitness,
            bounds: None,
            weights: None,
        };
        let evaluations = pso.optimize(
            population,
            &mut Heading,
            &mut stream(4, Domain::Optimizer),
            Some(&mut history),
        );
        assert_eq!(evaluations, 600);
        assert_eq!(history.0.len(), 60);
        for (b, a) in before.iter().zip(&fitness) {
            assert!(a >= b);
        }
        let best = argmax(&fitness);
        assert!(fitness[best] > -1e-3, "{}", fitness[best]);
        assert!(positions[3 * best + 2].abs() > 3.0);
        Ok(())
    }

    /// Members with non-finite coordinates give a box of no finite width: that dimension
    /// does not move, nothing panics, and the finite dimensions still improve.
    #[test]
    fn non_finite_members_do_not_panic() -> Result<()> {
        struct Plane;
        impl Objective for Plane {
            fn evaluate(&mut self, c: &[f64], owners: &[usize], out: &mut [f64]) {
                for k in 0..owners.len() {
                    out[k] = -(c[3 * k] - 1.0).powi(2);
                }
            }
        }
        let pso = PsoOptimizer::new(PsoConfig::default())?;
        let mut positions = vec![0.0, f64::NAN, 0.1, 2.0, f64::NAN, 0.2, 3.0, f64::NAN, 0.3];
        let mut fitness = vec![0.0; 3];
        Plane.evaluate(&positions, &[0, 1, 2], &mut fitness);
        let before = fitness.clone();
        let population = Population {
            space: &Space::pose(),
            positions: &mut positions,
            fitness: &mut fitness,
            bounds: None,
            weights: None,
        };
        pso.optimize(
            population,
            &mut Plane,
            &mut stream(1, Domain::Optimizer),
            None,
        );
        assert!(fitness.iter().zip(&before).all(|(a, b)| a >= b));
        assert!(positions.iter().skip(1).step_by(3).all(|v| v.is_nan()));
        assert!(positions.iter().step_by(3).all(|v| v.is_finite()));
        Ok(())
    }

    #[test]
    fn a_population_too_large_for_memory_is_an_error() -> Result<()> {
        let pso = PsoOptimizer::new(PsoConfig {
            swarm_size: 10_000_000,
            ..PsoConfig::default()
        })?;
        let dims = 20_000;
        let err = pso.minimize(&mut |_, _| {}, &vec![-1.0; dims], &vec![1.0; dims], None);
        assert!(matches!(err, Err(crate::Error::InvalidInput { .. })));
        Ok(())
    }

    #[test]
    fn rejects_bad_parameters() {
        let bad = [
            PsoConfig {
                swarm_size: 1,
                ..PsoConfig::default()
            },
            PsoConfig {
                inertia: 1.5,
                ..PsoConfig::default()
            },
            PsoConfig {
                social: -1.0,
                ..PsoConfig::default()
            },
            PsoConfig {
                cognitive: f64::NAN,
                ..PsoConfig::default()
            },
            PsoConfig {
                velocity_fraction: 0.0,
                ..PsoConfig::default()
            },
        ];
        for config in bad {
            assert!(PsoOptimizer::new(config.clone()).is_err(), "{config:?}");
        }
    }
}
