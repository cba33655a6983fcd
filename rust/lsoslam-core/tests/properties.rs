//! Property tests of the core: the angle wrap, resampling, and that a rejected input leaves a
//! filter exactly as it was.

use std::f64::consts::{PI, TAU};

use lsoslam_core::{
    wrap_angle, Bicycle, Control, FilterConfig, Measurement, ParticleFilter, Proposal,
    ResamplingScheme,
};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn wrap_lands_in_range_is_idempotent_and_periodic(a in -1e6f64..1e6, k in -1_000_000i64..1_000_000) {
        let w = wrap_angle(a);
        prop_assert!((-PI..PI).contains(&w));
        prop_assert_eq!(wrap_angle(w), w);
        if (-PI..PI).contains(&a) {
            prop_assert_eq!(w, a);
        }
        let shifted = a + TAU * k as f64;
        let d = wrap_angle(wrap_angle(shifted) - w).abs();
        // Forming a + 2 pi k rounds at the scale of its terms: allow a few of their ulps.
        let scale = a.abs() + (TAU * k as f64).abs();
        prop_assert!(d <= 8.0 * f64::EPSILON * scale.max(1.0), "{} {} {}", a, k, d);
    }

    #[test]
    fn every_scheme_returns_n_valid_indices(weights in prop::collection::vec(0.0f64..1.0, 1..60), seed in any::<u64>()) {
        let total: f64 = weights.iter().sum();
        prop_assume!(total > 1e-9);
        let w: Vec<f64> = weights.iter().map(|v| v / total).collect();
        for scheme in [ResamplingScheme::Systematic, ResamplingScheme::Stratified, ResamplingScheme::Multinomial, ResamplingScheme::Residual] {
            let mut state = seed | 1;
            let idx = scheme.resample(&w, || {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (state >> 11) as f64 / (1u64 << 53) as f64
            });
            prop_assert_eq!(idx.len(), w.len());
            // Only particles of positive weight survive.
            prop_assert!(idx.iter().all(|&i| i < w.len() && w[i] > 0.0), "{:?} {:?}", scheme, idx);
        }
    }

    #[test]
    fn a_rejected_update_leaves_the_filter_as_it_was(range in prop::num::f64::ANY, bearing in prop::num::f64::ANY, id in 0u64..3) {
        let config = FilterConfig::new(Proposal::Optimal).with_n_particles(16).map(|c| c.with_seed(2));
        let Ok(config) = config else { return Err(TestCaseError::fail("config")) };
        let Ok(mut f) = ParticleFilter::new(config, Bicycle::new(4.0).map_err(|e| TestCaseError::fail(e.to_string()))?) else {
            return Err(TestCaseError::fail("filter"));
        };
        let _ = f.predict(&Control::new(3.0, 0.1), 0.025);
        let _ = f.update(&[(Measurement::new(10.0, 0.2), 0), (Measurement::new(12.0, -0.3), 1)]);
        let _ = f.predict(&Control::new(3.0, 0.1), 0.025);
        let before = f.state();
        let valid = range.is_finite() && range > 0.0 && range <= 1e6 && bearing.is_finite() && bearing.abs() <= 4.0 * PI;
        let outcome = f.update(&[(Measurement::new(range, bearing), id)]);
        prop_assert_eq!(outcome.is_ok(), valid);
        if !valid {
            prop_assert_eq!(f.state(), before);
        }
    }
}
