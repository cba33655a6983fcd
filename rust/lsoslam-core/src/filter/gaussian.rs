//! Gaussian densities and square roots used by the filters, robust to the nearly singular
//! covariances that a pose accumulates over few steps (rank 2 after one prediction).

use nalgebra::{Matrix2, Matrix3, SymmetricEigen, Vector2, Vector3};
use std::f64::consts::PI;

/// Relative floor applied to eigenvalues of a covariance that is not numerically positive
/// definite, so densities and samples stay finite.
const EIGEN_FLOOR: f64 = 1e-12;

/// `log N(v; 0, s)` for a 2-D innovation; `None` when `s` is not positive definite.
#[inline]
pub fn log_density2(v: &Vector2<f64>, s: &Matrix2<f64>) -> Option<f64> {
    let det = s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(1, 0)];
    if !(det > 0.0 && s[(0, 0)] > 0.0 && det.is_finite()) {
        return None;
    }
    // v' S^-1 v with the closed-form 2x2 inverse.
    let q = (s[(1, 1)] * v[0] * v[0] - (s[(0, 1)] + s[(1, 0)]) * v[0] * v[1]
        + s[(0, 0)] * v[1] * v[1])
        / det;
    Some(-0.5 * q - 0.5 * ((2.0 * PI).powi(2) * det).ln())
}

/// `log N(d; 0, p)` for a 3-D pose difference. A covariance that is only positive
/// semi-definite is regularised by flooring its eigenvalues at `EIGEN_FLOOR * trace`.
pub fn log_density3(d: &Vector3<f64>, p: &Matrix3<f64>) -> f64 {
    if let Some(chol) = p.cholesky() {
        let l = chol.l_dirty();
        let log_det = 2.0 * (l[(0, 0)] * l[(1, 1)] * l[(2, 2)]).ln();
        if log_det.is_finite() {
            let y = chol.solve(d);
            return -0.5 * d.dot(&y) - 0.5 * (3.0 * (2.0 * PI).ln() + log_det);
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
/// succeeds, otherwise an eigen square root with negative round-off clamped to zero).
pub fn sqrt_psd3(p: &Matrix3<f64>) -> Matrix3<f64> {
    sqrt_psd3_log_det(p).0
}

/// [`sqrt_psd3`] and, when `p` is positive definite (its Cholesky factor exists), `log det p`.
pub fn sqrt_psd3_log_det(p: &Matrix3<f64>) -> (Matrix3<f64>, Option<f64>) {
    if let Some(chol) = p.cholesky() {
        let l = chol.l();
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

/// `(p + p') / 2`.
#[inline]
pub fn symmetrised<const D: usize>(
    p: &nalgebra::SMatrix<f64, D, D>,
) -> nalgebra::SMatrix<f64, D, D> {
    (p + p.transpose()) * 0.5
}
