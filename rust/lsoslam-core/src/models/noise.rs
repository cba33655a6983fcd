use nalgebra::{Matrix2, Vector2};

use crate::error::{Error, Result};

/// Independent zero-mean Gaussian noise on a two-component quantity, given by its standard
/// deviations (SI units: m, m/s or rad). Controls `[speed, steer]` and measurements
/// `[range, bearing]` both use it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise2 {
    sigma: Vector2<f64>,
}

impl Noise2 {
    /// Noise with standard deviations `sigma0` and `sigma1`; both must be finite and >= 0.
    /// Zero is allowed for simulation (noise switched off); filters require > 0 where they
    /// invert the covariance and say so.
    pub fn new(name: &'static str, sigma0: f64, sigma1: f64) -> Result<Self> {
        for s in [sigma0, sigma1] {
            if !(s.is_finite() && s >= 0.0) {
                return Err(Error::param(
                    name,
                    "two finite standard deviations >= 0",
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

    /// True when both deviations are > 0 (the covariance is invertible).
    pub fn is_positive(&self) -> bool {
        self.sigma.iter().all(|&s| s > 0.0)
    }
}
