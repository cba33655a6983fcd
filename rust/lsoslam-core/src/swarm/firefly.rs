//! The firefly algorithm of Yang (2009, "Firefly algorithms for multimodal optimization"),
//! the optimiser of the firefly-optimised FastSLAM the paper cites (its reference 29).
//!
//! A firefly's brightness is its fitness. Per iteration `t`, each firefly `i` moves toward
//! every brighter one `j` in turn (brighter as the iteration began), per dimension `d`:
//!
//! `x_i = x_i + beta0 exp(-gamma r_ij^2) (x_j - x_i)`,
//!
//! with `r_ij^2 = sum_d ((x_j - x_i) / L_d)^2` measured in the search box's widths `L_d`
//! (so `gamma` has no unit), then takes one random step
//! `alpha0 delta^t L_d (u - 1/2)`, `u ~ U(0, 1)`: the brightest moves at random only.
//! Differences are on the circle for angles. All moved fireflies are evaluated in one batch.
//! On return each holds the best position it visited, so, as with the other swarms here, no
//! member ends worse than it started.

use rand::{Rng, RngExt};

use super::{
    argmax, bounding_box, keep_improvements, observe_iteration, Objective, Observer, Population,
    PopulationOptimizer,
};
use crate::error::{Error, Result};

/// Parameters of the firefly algorithm, validated by [`FireflyOptimizer::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct FireflyConfig {
    /// Swarm size for [`PopulationOptimizer::minimize`] (>= 2). Default 30. In a filter the
    /// swarm is the particle set and this is not used.
    pub swarm_size: usize,
    /// Iterations (0 does nothing). Default 10, as the lion swarm's.
    pub iterations: usize,
    /// Attractiveness at distance zero, `beta0`, in `[0, 1]`. Default 1 (Yang's).
    pub attractiveness: f64,
    /// Light absorption `gamma` on the box-normalised distance, finite and >= 0. Default 1
    /// (Yang's).
    pub absorption: f64,
    /// Random step `alpha0` as a fraction of the box width, finite and >= 0. Default 0.2.
    pub randomness: f64,
    /// Factor `delta` on the random step per iteration, in `(0, 1]`. Default 0.97 (Yang's).
    pub randomness_decay: f64,
    /// Seed of the optimiser's stream.
    pub seed: u64,
}

impl Default for FireflyConfig {
    fn default() -> Self {
        Self {
            swarm_size: 30,
            iterations: 10,
            attractiveness: 1.0,
            absorption: 1.0,
            randomness: 0.2,
            randomness_decay: 0.97,
            seed: 0,
        }
    }
}

/// The firefly optimiser.
#[derive(Debug, Clone, PartialEq)]
pub struct FireflyOptimizer {
    config: FireflyConfig,
}

impl FireflyOptimizer {
    /// An optimiser; every parameter is checked against its documented domain.
    pub fn new(config: FireflyConfig) -> Result<Self> {
        super::check_sizes("swarm_size", config.swarm_size, config.iterations)?;
        if !(0.0..=1.0).contains(&config.attractiveness) {
            return Err(Error::param(
                "attractiveness",
                "a number in [0, 1]",
                config.attractiveness,
            ));
        }
        for (name, value) in [
            ("absorption", config.absorption),
            ("randomness", config.randomness),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Error::param(name, "a finite number >= 0", value));
            }
        }
        if !(config.randomness_decay > 0.0 && config.randomness_decay <= 1.0) {
            return Err(Error::param(
                "randomness_decay",
                "a number in (0, 1]",
                config.randomness_decay,
            ));
        }
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &FireflyConfig {
        &self.config
    }
}

impl PopulationOptimizer for FireflyOptimizer {
    fn name(&self) -> &'static str {
        "firefly"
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
        // A dimension whose box is not a finite width > 0 (non-finite members, or every
        // member at one value) adds nothing to the distance and takes no random step.
        let width: Vec<f64> = (0..dims)
            .map(|d| {
                let w = high[d] - low[d];
                if w.is_finite() && w > 0.0 {
                    w
                } else {
                    0.0
                }
            })
            .collect();
        let mut current = best_positions[..n * dims].to_vec();
        let mut brightness = best_fitness[..n].to_vec();
        let owners: Vec<usize> = (0..n).collect();
        let mut values = vec![f64::NEG_INFINITY; n];
        let mut evaluations = 0;
        let mut step = cfg.randomness;
        let mut start = current.clone();
        for t in 0..cfg.iterations {
            // Attraction toward the fireflies brighter at the start of the iteration, at
            // their positions then (so the order of the members does not matter).
            start.copy_from_slice(&current);
            for i in 0..n {
                for j in 0..n {
                    // Only strictly brighter ones attract (a NaN brightness attracts nothing).
                    if brightness[j].partial_cmp(&brightness[i])
                        != Some(std::cmp::Ordering::Greater)
                    {
                        continue;
                    }
                    let mut r2 = 0.0;
                    for d in 0..dims {
                        if width[d] > 0.0 {
                            let u = space.diff(d, start[j * dims + d], current[i * dims + d])
                                / width[d];
                            r2 += u * u;
                        }
                    }
                    let beta = cfg.attractiveness * (-cfg.absorption * r2).exp();
                    if !beta.is_finite() {
                        continue;
                    }
                    for d in 0..dims {
                        let k = i * dims + d;
                        let pull = beta * space.diff(d, start[j * dims + d], current[k]);
                        if pull.is_finite() {
                            current[k] += pull;
                        }
                    }
                }
                for d in 0..dims {
                    let k = i * dims + d;
                    let u: f64 = rng.random();
                    let x = current[k] + step * width[d] * (u - 0.5);
                    current[k] = match bounds {
                        Some((l, h)) if !space.circular[d] => x.clamp(l[d], h[d]),
                        _ => space.normalise(d, x),
                    };
                }
            }
            objective.evaluate(&current, &owners, &mut values);
            evaluations += n;
            brightness.copy_from_slice(&values);
            keep_improvements(&values, &current, best_positions, best_fitness, dims);
            step *= cfg.randomness_decay;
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
            let fa = FireflyOptimizer::new(FireflyConfig {
                iterations: 200,
                seed: 3,
                ..FireflyConfig::default()
            })?;
            let m = fa.minimize(
                &mut sphere_batch(dims),
                &vec![-5.0; dims],
                &vec![5.0; dims],
                None,
            )?;
            assert!(m.fun < 1e-3, "{dims} dims: {}", m.fun);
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
            let fa = FireflyOptimizer::new(FireflyConfig {
                iterations: 20,
                seed,
                ..FireflyConfig::default()
            })?;
            Ok(fa
                .minimize(&mut sphere_batch(3), &[-5.0; 3], &[5.0; 3], None)?
                .x)
        };
        assert_eq!(run(1)?, run(1)?);
        assert_ne!(run(1)?, run(2)?);
        Ok(())
    }

    /// Without the random step and with full attractiveness at any distance, one iteration
    /// moves every firefly onto the brightest (each brighter one pulls it all the way, the
    /// brightest last), and the brightest stays.
    #[test]
    fn full_attraction_gathers_the_swarm_on_the_brightest() -> Result<()> {
        let fa = FireflyOptimizer::new(FireflyConfig {
            iterations: 1,
            absorption: 0.0,
            randomness: 0.0,
            ..FireflyConfig::default()
        })?;
        let mut positions = vec![0.0, 0.0, 1.0, 0.0, 2.0, 0.0, 3.0, 0.0];
        // Brightness rises with x: firefly 3 is the brightest.
        let mut fitness = vec![0.0, 1.0, 2.0, 3.0];
        /// Fitness x; remembers the candidates it was given.
        struct Recording(Vec<f64>);
        impl Objective for Recording {
            fn evaluate(&mut self, c: &[f64], _: &[usize], out: &mut [f64]) {
                self.0 = c.to_vec();
                for (k, v) in out.iter_mut().enumerate() {
                    *v = c[2 * k];
                }
            }
        }
        let mut objective = Recording(Vec::new());
        let population = Population {
            space: &Space::euclidean(2),
            positions: &mut positions,
            fitness: &mut fitness,
            bounds: None,
            weights: None,
        };
        let evaluations = fa.optimize(
            population,
            &mut objective,
            &mut stream(1, Domain::Optimizer),
            None,
        );
        assert_eq!(evaluations, 4);
        assert_eq!(objective.0, vec![3.0, 0.0, 3.0, 0.0, 3.0, 0.0, 3.0, 0.0]);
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
        let fa = FireflyOptimizer::new(FireflyConfig {
            iterations: 60,
            ..FireflyConfig::default()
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
        let evaluations = fa.optimize(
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
        assert!(fitness[best] > -1e-2, "{}", fitness[best]);
        assert!(positions[3 * best + 2].abs() > 3.0);
        Ok(())
    }

    /// Members with non-finite coordinates: that dimension does not move, nothing panics,
    /// and the finite dimensions still improve.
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
        let fa = FireflyOptimizer::new(FireflyConfig::default())?;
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
        fa.optimize(
            population,
            &mut Plane,
            &mut stream(1, Domain::Optimizer),
            None,
        );
        assert!(fitness.iter().zip(&before).all(|(a, b)| a >= b));
        assert!(positions.iter().step_by(3).all(|v| v.is_finite()));
        Ok(())
    }

    #[test]
    fn rejects_bad_parameters() {
        let bad = [
            FireflyConfig {
                swarm_size: 1,
                ..FireflyConfig::default()
            },
            FireflyConfig {
                attractiveness: 1.5,
                ..FireflyConfig::default()
            },
            FireflyConfig {
                absorption: -1.0,
                ..FireflyConfig::default()
            },
            FireflyConfig {
                randomness: f64::NAN,
                ..FireflyConfig::default()
            },
            FireflyConfig {
                randomness_decay: 0.0,
                ..FireflyConfig::default()
            },
        ];
        for config in bad {
            assert!(FireflyOptimizer::new(config.clone()).is_err(), "{config:?}");
        }
    }
}
