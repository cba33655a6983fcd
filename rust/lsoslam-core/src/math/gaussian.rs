//! Gaussian densities and square roots used by the filters, robust to the nearly singular
//! covariances that a pose accumulates over few steps (rank 2 after one prediction).

use nalgebra::{Matrix2, Matrix3, SymmetricEigen, Vector2, Vector3};
use std::f64::consts::PI;

/// Relative floor applied to eigenvalues of a covariance that is not numerically positive
/// definite, so densities and samples stay finite.
const EIGEN_FLOOR: f64 = 1e-12;

/// A zero-mean 2-D Gaussian prepared for repeated densities: the inverse and the log
/// normaliser, so each density costs a quadratic form (no division, no logarithm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gaussian2 {
    inv: Matrix2<f64>,
    log_norm: f64,
}

impl Gaussian2 {
    /// `N(0, s)`; `None` when `s` is not positive definite (determinant and leading entry
    /// not both finite and > 0).
    #[inline]
    pub fn new(s: &Matrix2<f64>) -> Option<Self> {
        let det = s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(1, 0)];
        if !(det > 0.0 && s[(0, 0)] > 0.0 && det.is_finite()) {
            return None;
        }
        let inv = Matrix2::new(s[(1, 1)], -s[(0, 1)], -s[(1, 0)], s[(0, 0)]) * (1.0 / det);
        Some(Self {
            inv,
            log_norm: -0.5 * ((2.0 * PI).powi(2) * det).ln(),
        })
    }

    /// `log N(v; 0, s)`.
    #[inline]
    pub fn log_density(&self, v: &Vector2<f64>) -> f64 {
        let i = &self.inv;
        let q = i[(0, 0)] * v[0] * v[0]
            + (i[(0, 1)] + i[(1, 0)]) * v[0] * v[1]
            + i[(1, 1)] * v[1] * v[1];
        -0.5 * q + self.log_norm
    }
}

/// `log N(d; 0, p)` for a 3-D pose difference. A covariance that is only positive
/// semi-definite is regularised by flooring its eigenvalues at `EIGEN_FLOOR * trace`.
pub fn log_density3(d: &Vector3<f64>, p: &Matrix3<f64>) -> f64 {
    if let Some(l) = cholesky3(p) {
        let log_det = 2.0 * (l[(0, 0)] * l[(1, 1)] * l[(2, 2)]).ln();
        if log_det.is_finite() {
            // |L^-1 d|^2 by forward substitution.
            let y0 = d[0] / l[(0, 0)];
            let y1 = (d[1] - l[(1, 0)] * y0) / l[(1, 1)];
            let y2 = (d[2] - l[(2, 0)] * y0 - l[(2, 1)] * y1) / l[(2, 2)];
            let quad = y0 * y0 + y1 * y1 + y2 * y2;
            return -0.5 * quad - 0.5 * (3.0 * (2.0 * PI).ln() + log_det);
        }
    }
    let eig = SymmetricEigen::new(symmetrised(p));
    let floor = EIGEN_FLOOR * p.trace().abs().max(f64::MIN_POSITIVE);
    let mut quad = 0.0;
    let mut log_det = 0.0;
    for k in 0..3 {
        let lambda = eig.eigenvalues[k].max(floor);
        let proj = eig.eigenvectors.column(k).dot(d);
        quad += proj * proj / lambda;
        log_det += lambda.ln();
    }
    -0.5 * quad - 0.5 * (3.0 * (2.0 * PI).ln() + log_det)
}

/// A matrix `L` with `L L' = p` for a symmetric positive semi-definite `p` (Cholesky when it
/// succeeds, otherwise an eigen square root with negative round-off clamped to zero) and,
/// when `p` is positive definite (its Cholesky factor exists), `log det p`.
pub fn sqrt_psd3_log_det(p: &Matrix3<f64>) -> (Matrix3<f64>, Option<f64>) {
    if let Some(l) = cholesky3(p) {
        let log_det = 2.0 * (l[(0, 0)] * l[(1, 1)] * l[(2, 2)]).ln();
        return (l, log_det.is_finite().then_some(log_det));
    }
    let eig = SymmetricEigen::new(symmetrised(p));
    let roots = eig.eigenvalues.map(|l| l.max(0.0).sqrt());
    (eig.eigenvectors * Matrix3::from_diagonal(&roots), None)
}

/// `log N(x; mean, L L')` at a draw `x = mean + L n`, from the standard normal `n` and
/// `log det(L L')`: no solve needed.
#[inline]
pub fn log_density3_of_draw(n: &Vector3<f64>, log_det: f64) -> f64 {
    -0.5 * n.norm_squared() - 0.5 * (3.0 * (2.0 * PI).ln() + log_det)
}

/// The lower Cholesky factor of a 3x3 matrix from its lower triangle, or `None` when a pivot
/// is not > 0 (not positive definite, or NaN).
#[inline]
pub fn cholesky3(p: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let d0 = p[(0, 0)];
    if d0.is_nan() || d0 <= 0.0 {
        return None;
    }
    let l00 = d0.sqrt();
    let l10 = p[(1, 0)] / l00;
    let l20 = p[(2, 0)] / l00;
    let d1 = p[(1, 1)] - l10 * l10;
    if d1.is_nan() || d1 <= 0.0 {
        return None;
    }
    let l11 = d1.sqrt();
    let l21 = (p[(2, 1)] - l20 * l10) / l11;
    let d2 = p[(2, 2)] - l20 * l20 - l21 * l21;
    if d2.is_nan() || d2 <= 0.0 {
        return None;
    }
    #[rustfmt::skip]
    let l = Matrix3::new(
        l00, 0.0, 0.0,
        l10, l11, 0.0,
        l20, l21, d2.sqrt(),
    );
    Some(l)
}

/// `(p + p') / 2`.
#[inline]
pub fn symmetrised<const D: usize>(
    p: &nalgebra::SMatrix<f64, D, D>,
) -> nalgebra::SMatrix<f64, D, D> {
    (p + p.transpose()) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn cholesky3_matches_nalgebra_and_rejects_indefinite() {
        let a = Matrix3::new(2.0, 0.3, -0.1, 0.3, 1.5, 0.2, -0.1, 0.2, 0.1);
        let ours = cholesky3(&a).map(|l| l * l.transpose());
        assert_relative_eq!(ours.unwrap_or_else(Matrix3::zeros), a, epsilon = 1e-14);
        let reference = a.cholesky().map(|c| c.l());
        assert_relative_eq!(
            cholesky3(&a).unwrap_or_else(Matrix3::zeros),
            reference.unwrap_or_else(Matrix3::zeros),
            epsilon = 1e-14
        );
        let rank2 = Matrix3::new(1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        assert!(cholesky3(&rank2).is_none());
        assert!(cholesky3(&(Matrix3::identity() * f64::NAN)).is_none());
    }

    #[test]
    fn densities_agree_with_the_definition() {
        let p = Matrix3::new(0.5, 0.1, 0.02, 0.1, 0.3, -0.01, 0.02, -0.01, 0.004);
        let d = Vector3::new(0.2, -0.4, 0.03);
        let inv = p.try_inverse().unwrap_or_else(Matrix3::zeros);
        let direct = -0.5 * (d.transpose() * inv * d)[(0, 0)]
            - 0.5 * ((2.0 * PI).powi(3) * p.determinant()).ln();
        assert_relative_eq!(log_density3(&d, &p), direct, epsilon = 1e-12);
        // At a draw x = L n the density follows from n alone.
        let (l, log_det) = sqrt_psd3_log_det(&p);
        let n = Vector3::new(0.3, -1.1, 0.7);
        let from_draw = log_density3_of_draw(&n, log_det.unwrap_or(f64::NAN));
        assert_relative_eq!(from_draw, log_density3(&(l * n), &p), epsilon = 1e-12);
    }
}
