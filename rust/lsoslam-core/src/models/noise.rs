use nalgebra::{Matrix2, Vector2};

use super::{MAX_SCALE, MIN_SCALE};
use crate::error::{Error, Result};

/// Independent zero-mean Gaussian noise on a two-component quantity, given by its standard
/// deviations (SI units: m, m/s or rad). Controls `[speed, steer]` and measurements
/// `[range, bearing]` both use it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise2 {
    sigma: Vector2<f64>,
}

impl Noise2 {
    /// Noise with standard deviations `sigma0` and `sigma1`; each must be finite, >= 0 and
    /// at most [`MAX_SCALE`] (1e6, the filters' input limit), and a non-zero one at least
    /// [`MIN_SCALE`] (1e-6). Beyond these bounds a variance overflows or underflows and a
    /// filter's state turns into NaN (or every update is skipped as degenerate). Zero is
    /// allowed for simulation (noise switched off); filters require > 0 where they invert
    /// the covariance and say so.
    pub fn new(name: &'static str, sigma0: f64, sigma1: f64) -> Result<Self> {
        for s in [sigma0, sigma1] {
            if !(s.is_finite() && (s == 0.0 || (MIN_SCALE..=MAX_SCALE).contains(&s))) {
                return Err(Error::param(
                    name,
                    format!(
                        "two finite standard deviations >= 0 and <= {MAX_SCALE:e} \
                         (a non-zero one >= {MIN_SCALE:e})"
                    ),
                    [sigma0, sigma1],
                ));
            }
        }
        Ok(Self {
            sigma: Vector2::new(sigma0, sigma1),
        })
    }

    /// Noise from constants known to be valid (presets and defaults).
    pub(crate) const fn from_sigma(sigma0: f64, sigma1: f64) -> Self {
        Self {
            sigma: Vector2::new(sigma0, sigma1),
        }
    }

    /// The standard deviations.
    pub fn sigma(&self) -> Vector2<f64> {
        self.sigma
    }

    /// The diagonal covariance `diag(sigma^2)`.
    pub fn covariance(&self) -> Matrix2<f64> {
        Matrix2::from_diagonal(&self.sigma.component_mul(&self.sigma))
    }

    /// Control noise as a rate: `self` gives the deviations of a control held for `period`
    /// seconds, and the noise is continuous-time white noise on the controls, so a control
    /// held for `dt` has the covariance `diag(sigma^2) * period / dt`. The pose variance a
    /// step adds then grows linearly with `dt` (the motion Jacobian carries a factor `dt`),
    /// so cutting a step into pieces adds the same variance as the whole. When `dt ==
    /// period` the factor is exactly 1 and the result is [`Self::covariance`] bit for bit.
    pub fn covariance_over(&self, dt: f64, period: f64) -> Matrix2<f64> {
        self.covariance() * (period / dt)
    }

    /// The deviations of a control held for `dt` seconds (see [`Self::covariance_over`]):
    /// `sigma * sqrt(period / dt)`, exactly `sigma` when `dt == period`.
    pub fn sigma_over(&self, dt: f64, period: f64) -> Vector2<f64> {
        self.sigma * (period / dt).sqrt()
    }

    /// True when both deviations are > 0 (the covariance is invertible).
    pub fn is_positive(&self) -> bool {
        self.sigma.iter().all(|&s| s > 0.0)
    }
}

/// The default period of the control noise (s): the paper's and Bailey's control period, so
/// their `motion_noise` numbers keep their meaning (deviations of one 25 ms control).
pub const DEFAULT_NOISE_DT: f64 = 0.025;

/// A noise period (s) within `[MIN_SCALE, MAX_SCALE]`.
pub fn noise_period(value: f64) -> Result<f64> {
    if (MIN_SCALE..=MAX_SCALE).contains(&value) {
        Ok(value)
    } else {
        Err(Error::param(
            "noise_dt",
            format!("a finite duration in [{MIN_SCALE:e}, {MAX_SCALE:e}] s"),
            value,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_cut_in_pieces_adds_the_variance_of_the_whole() -> Result<()> {
        let noise = Noise2::new("motion_noise", 0.3, 0.05)?;
        let same = noise.covariance_over(DEFAULT_NOISE_DT, DEFAULT_NOISE_DT);
        assert_eq!(same, noise.covariance());
        assert_eq!(noise.sigma_over(0.025, 0.025), noise.sigma());
        // A displacement v * dt with v's variance q * period / dt: variance q * period * dt.
        let whole = 0.1f64.powi(2) * noise.covariance_over(0.1, 0.025)[(0, 0)];
        let piece = 0.025f64.powi(2) * noise.covariance_over(0.025, 0.025)[(0, 0)];
        assert!((whole - 4.0 * piece).abs() < 1e-15 * whole);
        assert!(noise_period(0.0).is_err() && noise_period(f64::NAN).is_err());
        assert_eq!(noise_period(1.0)?, 1.0);
        Ok(())
    }

    #[test]
    fn bounds_the_deviations_and_names_the_parameter() {
        assert!(Noise2::new("motion_noise", 0.0, MAX_SCALE).is_ok());
        assert!(Noise2::new("motion_noise", MIN_SCALE, 0.3).is_ok());
        for (a, b) in [
            (1e200, 0.1),
            (0.1, 1.1e6),
            (1e-7, 0.1),
            (0.1, 1e-300),
            (-0.1, 0.1),
        ] {
            let message = match Noise2::new("observation_noise", a, b) {
                Err(e) => e.to_string(),
                Ok(_) => String::from("accepted"),
            };
            assert!(
                message.contains("`observation_noise`"),
                "{a} {b}: {message}"
            );
            assert!(message.len() < 200, "{message}");
        }
    }
}
