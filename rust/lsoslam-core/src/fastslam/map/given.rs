//! A landmark map given before the run (localisation mode): every particle's map starts
//! with these landmarks.
//!
//! With a zero covariance a given landmark never moves: its EKF gain `Pf Hf' S^-1` is zero,
//! its covariance stays zero, and it enters the proposal and the weights as the sensor
//! noise alone (`Hf Pf Hf' + R = R`). The filter is then Monte Carlo localisation with
//! FastSLAM's proposal; landmarks not in the given map are still mapped as they are seen.
//! A small positive covariance lets the given landmarks be refined.

use nalgebra::Matrix2;

use crate::error::{Error, Num, Result};
use crate::fastslam::landmark_ekf::Landmark;
use crate::validate::MAX_MAGNITUDE;
use crate::Point;

/// The most landmarks a given map may hold. The particles share one copy of it until they
/// update a landmark, so its size is bounded by memory once (about 60 bytes a landmark),
/// not per particle.
pub const MAX_GIVEN_LANDMARKS: usize = 1_000_000;

/// Relative round-off allowed in a given covariance (as in a saved state): its asymmetry
/// and how far below zero its smallest eigenvalue may be, as fractions of its largest entry.
const COV_TOLERANCE: f64 = 1e-9;

/// Landmarks known before the run: ids, positions and covariances, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct GivenMap {
    ids: Vec<u64>,
    means: Vec<Point>,
    covariances: Vec<Matrix2<f64>>,
}

impl GivenMap {
    /// A map of `ids.len()` landmarks: ids distinct, positions finite and within 1e6 m,
    /// covariances finite, symmetric and positive semi-definite (zero: the landmark is
    /// fixed), all three of the same length, at most [`MAX_GIVEN_LANDMARKS`].
    pub fn new(ids: Vec<u64>, means: Vec<Point>, covariances: Vec<Matrix2<f64>>) -> Result<Self> {
        let n = ids.len();
        if means.len() != n || covariances.len() != n {
            return Err(Error::input(
                "landmark_map",
                format!(
                    "expected as many positions and covariances as ids ({n}), got {} and {}",
                    means.len(),
                    covariances.len()
                ),
            ));
        }
        if n > MAX_GIVEN_LANDMARKS {
            return Err(Error::input(
                "landmark_map",
                format!("expected at most {MAX_GIVEN_LANDMARKS} landmarks, got {n}"),
            ));
        }
        let mut seen = std::collections::HashSet::with_capacity(n);
        for (k, id) in ids.iter().enumerate() {
            if !seen.insert(*id) {
                return Err(Error::input(
                    "landmark_map",
                    format!("expected distinct ids, got id {id} again at row {k}"),
                ));
            }
        }
        for (k, p) in means.iter().enumerate() {
            if !p.iter().all(|v| v.is_finite() && v.abs() <= MAX_MAGNITUDE) {
                return Err(Error::input(
                    "landmark_map",
                    format!(
                        "row {k}: expected a finite position within +-{MAX_MAGNITUDE:e} m, got \
                         [{}, {}]",
                        Num(p[0]),
                        Num(p[1])
                    ),
                ));
            }
        }
        for (k, c) in covariances.iter().enumerate() {
            if let Err(why) = check_covariance(c) {
                return Err(Error::input(
                    "landmark_map_covariance",
                    format!("row {k}: {why}"),
                ));
            }
        }
        Ok(Self {
            ids,
            means,
            covariances,
        })
    }

    /// The same isotropic variance (m^2, finite, >= 0) for every landmark.
    pub fn isotropic(ids: Vec<u64>, means: Vec<Point>, variance: f64) -> Result<Self> {
        if !(variance.is_finite() && variance >= 0.0) {
            return Err(Error::input(
                "landmark_map_covariance",
                format!("expected a finite variance >= 0 m^2, got {}", Num(variance)),
            ));
        }
        let covariances = vec![Matrix2::identity() * variance; means.len()];
        Self::new(ids, means, covariances)
    }

    /// The number of landmarks.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether the map is empty.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The landmark ids, in map order.
    pub fn ids(&self) -> &[u64] {
        &self.ids
    }

    /// The positions, in map order.
    pub fn means(&self) -> &[Point] {
        &self.means
    }

    /// The covariances, in map order.
    pub fn covariances(&self) -> &[Matrix2<f64>] {
        &self.covariances
    }

    /// The landmarks as a particle's map starts with them, each with `evidence`.
    pub fn landmarks(&self, evidence: f64) -> impl Iterator<Item = Landmark> + '_ {
        self.means
            .iter()
            .zip(&self.covariances)
            .map(move |(mean, cov)| Landmark {
                mean: *mean,
                cov: *cov,
                evidence,
            })
    }
}

/// `Err(reason)` unless `c` is finite, symmetric and positive semi-definite up to
/// [`COV_TOLERANCE`] of its largest entry.
fn check_covariance(c: &Matrix2<f64>) -> std::result::Result<(), String> {
    if !c.iter().all(|v| v.is_finite()) {
        return Err(String::from("expected a finite 2x2 covariance"));
    }
    let scale = c.amax().max(f64::MIN_POSITIVE);
    if (c - c.transpose()).amax() > COV_TOLERANCE * scale {
        return Err(String::from("expected a symmetric 2x2 covariance"));
    }
    let (a, b, d) = (c[(0, 0)], 0.5 * (c[(0, 1)] + c[(1, 0)]), c[(1, 1)]);
    // Smallest eigenvalue of [[a, b], [b, d]].
    let low = 0.5 * (a + d) - (0.25 * (a - d) * (a - d) + b * b).sqrt();
    if low < -COV_TOLERANCE * scale {
        return Err(format!(
            "expected a positive semi-definite 2x2 covariance, got smallest eigenvalue {low:e}"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn points(n: usize) -> Vec<Point> {
        (0..n).map(|k| Point::new(k as f64, 1.0)).collect()
    }

    #[test]
    fn refuses_what_a_filter_could_not_start_from() {
        let message = |r: Result<GivenMap>| r.map_or_else(|e| e.to_string(), |_| "ok".into());
        assert_eq!(
            message(GivenMap::isotropic(vec![1, 2], points(2), 0.0)),
            "ok"
        );
        let m = message(GivenMap::isotropic(vec![1, 1], points(2), 0.0));
        assert!(
            m.contains("distinct ids") && m.contains("id 1 again"),
            "{m}"
        );
        let m = message(GivenMap::isotropic(vec![1, 2, 3], points(2), 0.0));
        assert!(m.contains("as many positions"), "{m}");
        let mut bad = points(2);
        bad[1].x = f64::NAN;
        let m = message(GivenMap::isotropic(vec![1, 2], bad, 0.0));
        assert!(m.contains("row 1") && m.contains("NaN"), "{m}");
        let m = message(GivenMap::isotropic(vec![1, 2], points(2), -1.0));
        assert!(m.contains("variance >= 0"), "{m}");
        let neg = vec![Matrix2::zeros(), Matrix2::new(1.0, 2.0, 2.0, 1.0)];
        let m = message(GivenMap::new(vec![1, 2], points(2), neg));
        assert!(m.contains("row 1") && m.contains("semi-definite"), "{m}");
        let skew = vec![Matrix2::new(1.0, 0.5, 0.0, 1.0)];
        let m = message(GivenMap::new(vec![1], points(1), skew));
        assert!(m.contains("symmetric"), "{m}");
    }
}
