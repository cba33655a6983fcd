//! The normalised estimation error squared of a pose, `e' P^-1 e` (Bar-Shalom, Li and
//! Kirubarajan, *Estimation with Applications to Tracking and Navigation*, 2001, sec. 5.4.2):
//! chi-square with 3 degrees of freedom for a consistent filter.

use nalgebra::{Matrix3, Vector3};

use crate::math::gaussian::cholesky3;

/// A covariance whose smallest eigenvalue is at most this fraction of its largest is
/// numerically singular (a depleted particle set gives one): its inverse is round-off, so it
/// has no NEES.
pub const MIN_CONDITION: f64 = 1e-12;

/// The bound `4 det P / (tr P)^3` on `l3 / l1` above which [`pose_nees`] trusts the Cholesky
/// factor: a million times `MIN_CONDITION`, far above the factor's round-off.
const CHOLESKY_CONDITION: f64 = 1e-6;

/// `e' P^-1 e`, or NaN when `e` or `P` is not finite or `P` is numerically singular
/// (smallest eigenvalue `<= MIN_CONDITION` times the largest, or not positive).
///
/// Most covariances are decided without eigenvalues: when the Cholesky factor of `P` exists,
/// its eigenvalues `l1 >= l2 >= l3 > 0` satisfy `l1 <= tr P` and, since `l1 l2 <= ((l1 +
/// l2) / 2)^2 <= (tr P / 2)^2` (AM-GM), `l3 = det P / (l1 l2) >= 4 det P / (tr P)^2`; so
/// `4 det P / (tr P)^3 > CHOLESKY_CONDITION` proves `l3 / l1 > MIN_CONDITION` with room for
/// round-off, and the factor gives the quadratic form. The others take the eigenvalues.
pub fn pose_nees(error: &Vector3<f64>, cov: &Matrix3<f64>) -> f64 {
    if !(error.iter().all(|v| v.is_finite()) && cov.iter().all(|v| v.is_finite())) {
        return f64::NAN;
    }
    if let Some(l) = cholesky3(cov) {
        let root_det = l[(0, 0)] * l[(1, 1)] * l[(2, 2)];
        let trace = cov.trace();
        if 4.0 * root_det * root_det > CHOLESKY_CONDITION * trace * trace * trace {
            let y0 = error[0] / l[(0, 0)];
            let y1 = (error[1] - l[(1, 0)] * y0) / l[(1, 1)];
            let y2 = (error[2] - l[(2, 0)] * y0 - l[(2, 1)] * y1) / l[(2, 2)];
            return y0 * y0 + y1 * y1 + y2 * y2;
        }
    }
    let eig = cov.symmetric_eigenvalues();
    let (low, high) = eig
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    // Written so that a NaN eigenvalue also fails.
    let conditioned = low > MIN_CONDITION * high.max(f64::MIN_POSITIVE);
    if !conditioned {
        return f64::NAN;
    }
    cov.lu()
        .solve(error)
        .map_or(f64::NAN, |solution| error.dot(&solution))
}

/// [`pose_nees`] of each step; as many values as the shorter of the two inputs (the binding
/// checks that they have the same length).
pub fn pose_nees_all(errors: &[Vector3<f64>], covariances: &[Matrix3<f64>]) -> Vec<f64> {
    errors
        .iter()
        .zip(covariances)
        .map(|(e, p)| pose_nees(e, p))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn rotation() -> Matrix3<f64> {
        nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1).into_inner()
    }

    /// `R diag(values) R'` for a fixed rotation `R`.
    fn with_eigenvalues(values: [f64; 3]) -> Matrix3<f64> {
        let r = rotation();
        r * Matrix3::from_diagonal(&Vector3::from(values)) * r.transpose()
    }

    #[test]
    fn nees_is_the_quadratic_form_on_both_paths() {
        let e = Vector3::new(0.4, -0.2, 0.05);
        // Well conditioned (Cholesky path) and conditioned near 1e-9 (eigenvalue path).
        for values in [[2.0, 0.5, 0.01], [1.0, 1e-3, 1e-9]] {
            let p = with_eigenvalues(values);
            // sum_k (r_k' e)^2 / lambda_k from the construction.
            let projected = rotation().transpose() * e;
            let exact: f64 = (0..3).map(|k| projected[k].powi(2) / values[k]).sum();
            assert_relative_eq!(pose_nees(&e, &p), exact, max_relative = 1e-5);
        }
    }

    #[test]
    fn singular_and_non_finite_covariances_have_no_nees() {
        let e = Vector3::new(0.4, -0.2, 0.05);
        for p in [
            with_eigenvalues([1.0, 0.1, 1e-13]),
            with_eigenvalues([1.0, 0.1, -1e-3]),
            Matrix3::zeros(),
            Matrix3::identity() * f64::NAN,
        ] {
            assert!(pose_nees(&e, &p).is_nan(), "{p}");
        }
        assert!(pose_nees(&Vector3::new(f64::INFINITY, 0.0, 0.0), &Matrix3::identity()).is_nan());
        // Just above the threshold: still a number.
        assert!(pose_nees(&e, &with_eigenvalues([1.0, 0.1, 1e-11])).is_finite());
    }
}
