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

use rand::{Rng, RngExt};

use super::{argmax, summarise, Objective, Observer, Space};
use crate::error::{Error, Result};
use crate::math::angle::wrap_angle;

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

    /// Moves planar poses `[x, y, heading]` (rows of `positions`) toward the heaviest one.
    /// `masses` are the normalised weights. Returns the number of evaluations.
    pub fn optimize<O: Objective + ?Sized, R: Rng + ?Sized>(
        &self,
        positions: &mut [f64],
        fitness: &mut [f64],
        masses: &[f64],
        objective: &mut O,
        rng: &mut R,
        mut observer: Option<&mut dyn Observer>,
    ) -> usize {
        let cfg = &self.config;
        let n = fitness.len();
        if n < 2 || cfg.iterations == 0 {
            return 0;
        }
        let space = Space::pose();
        let centre = argmax(masses);
        let mc = masses[centre].max(f64::MIN_POSITIVE);
        let mut evaluations = 0;
        let mut candidates = Vec::with_capacity(3 * n);
        let mut owners = Vec::with_capacity(n);
        let mut values = vec![0.0; n];
        for t in 0..cfg.iterations {
            let (cx, cy, ch) = (
                positions[3 * centre],
                positions[3 * centre + 1],
                positions[3 * centre + 2],
            );
            let phi_max = cfg.rotation * (cfg.iterations - t) as f64 / cfg.iterations as f64;
            candidates.clear();
            owners.clear();
            for i in (0..n).filter(|&i| i != centre) {
                let (dx, dy) = (cx - positions[3 * i], cy - positions[3 * i + 1]);
                let lambda =
                    cfg.attraction * (1.0 - masses[i] / mc).clamp(0.0, 1.0) * rng.random::<f64>();
                let phi = phi_max * (2.0 * rng.random::<f64>() - 1.0);
                let (s, c) = crate::math::trig::sin_cos(phi);
                let (mut ox, mut oy) = (
                    (1.0 - lambda) * (c * dx - s * dy),
                    (1.0 - lambda) * (s * dx + c * dy),
                );
                // hypot only where the squares would overflow (it costs a tenth of a run).
                let r2 = ox * ox + oy * oy;
                let r = if r2.is_finite() {
                    r2.sqrt()
                } else {
                    ox.hypot(oy)
                };
                if r < cfg.min_radius {
                    // Too close to the centre: push out along the offset (or along the
                    // heading of the centre when the offset vanishes).
                    let (ux, uy) = if r > 0.0 {
                        (ox / r, oy / r)
                    } else {
                        (ch.cos(), ch.sin())
                    };
                    ox = ux * cfg.min_radius;
                    oy = uy * cfg.min_radius;
                }
                let heading = wrap_angle(
                    positions[3 * i + 2] + lambda * wrap_angle(ch - positions[3 * i + 2]),
                );
                candidates.extend_from_slice(&[cx - ox, cy - oy, heading]);
                owners.push(i);
            }
            let m = owners.len();
            objective.evaluate(&candidates, &owners, &mut values[..m]);
            evaluations += m;
            for (k, &i) in owners.iter().enumerate() {
                if values[k] > fitness[i] {
                    fitness[i] = values[k];
                    positions[3 * i..3 * i + 3].copy_from_slice(&candidates[3 * k..3 * k + 3]);
                }
            }
            if let Some(obs) = observer.as_deref_mut() {
                obs.observe(&summarise(&space, positions, fitness, t, evaluations));
            }
        }
        evaluations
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
        gfa.optimize(
            &mut positions,
            &mut fitness,
            &masses,
            &mut Bowl,
            &mut rng,
            None,
        );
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
}
