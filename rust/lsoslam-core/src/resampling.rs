//! Resampling schemes (Douc, Cappé and Moulines 2005). Each maps normalised weights and a
//! supply of U(0, 1) draws to the indices of the surviving particles. They consume the
//! uniforms exactly as `filterpy.monte_carlo` does, so both give the same indices for the
//! same draws.

/// A resampling scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResamplingScheme {
    /// One uniform `u`; positions `(u + i) / N`.
    Systematic,
    /// N uniforms; positions `(u_i + i) / N`. Bailey's choice, the default.
    Stratified,
    /// N independent draws from the weights (inverse CDF).
    Multinomial,
    /// `floor(N w_i)` copies of each particle, then multinomial draws on the residuals.
    Residual,
}

impl ResamplingScheme {
    /// Resampled indices for normalised `weights` (non-negative, summing to one), drawing
    /// uniforms from `uniform` in the order filterpy does.
    pub fn resample(self, weights: &[f64], mut uniform: impl FnMut() -> f64) -> Vec<usize> {
        let n = weights.len();
        if n == 0 {
            return Vec::new();
        }
        match self {
            Self::Systematic => {
                let u = uniform();
                ordered_positions(weights, (0..n).map(|i| (u + i as f64) / n as f64))
            }
            Self::Stratified => {
                let draws: Vec<f64> = (0..n).map(|_| uniform()).collect();
                ordered_positions(
                    weights,
                    draws
                        .iter()
                        .enumerate()
                        .map(|(i, u)| (u + i as f64) / n as f64),
                )
            }
            Self::Multinomial => {
                let cdf = cumulative(weights.iter().copied());
                (0..n).map(|_| search_sorted(&cdf, uniform())).collect()
            }
            Self::Residual => {
                let mut indices = Vec::with_capacity(n);
                let mut residual = Vec::with_capacity(n);
                for (i, &w) in weights.iter().enumerate() {
                    let scaled = n as f64 * w;
                    let copies = scaled.floor();
                    indices.extend(std::iter::repeat_n(i, copies as usize));
                    residual.push(scaled - copies);
                }
                // Round-off can make the copies exceed N by one; never return more than N.
                indices.truncate(n);
                let rest = n - indices.len();
                if rest > 0 {
                    let total: f64 = residual.iter().sum();
                    let cdf = if total > 0.0 {
                        cumulative(residual.iter().map(|r| r / total))
                    } else {
                        cumulative(weights.iter().copied())
                    };
                    indices.extend((0..rest).map(|_| search_sorted(&cdf, uniform())));
                }
                indices
            }
        }
    }
}

/// Cumulative sum with the last entry forced to exactly 1 against round-off.
fn cumulative(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut acc = 0.0;
    let mut cdf: Vec<f64> = values
        .map(|v| {
            acc += v;
            acc
        })
        .collect();
    if let Some(last) = cdf.last_mut() {
        *last = 1.0;
    }
    cdf
}

/// Index of the first CDF entry >= `u` (numpy's `searchsorted`, side "left").
fn search_sorted(cdf: &[f64], u: f64) -> usize {
    cdf.partition_point(|&c| c < u).min(cdf.len() - 1)
}

/// Walks increasing positions along the CDF: position i picks the first j with `pos < cdf[j]`.
fn ordered_positions(weights: &[f64], positions: impl Iterator<Item = f64>) -> Vec<usize> {
    let cdf = cumulative(weights.iter().copied());
    let last = cdf.len() - 1;
    let mut j = 0;
    positions
        .map(|pos| {
            while j < last && pos >= cdf[j] {
                j += 1;
            }
            j
        })
        .collect()
}

crate::names::named_enum!(ResamplingScheme, "resampling", {
    Systematic => "systematic",
    Stratified => "stratified",
    Multinomial => "multinomial",
    Residual => "residual",
});

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degenerate_weight_selects_one_particle() {
        let w = [0.0, 1.0, 0.0, 0.0];
        for scheme in [
            ResamplingScheme::Systematic,
            ResamplingScheme::Stratified,
            ResamplingScheme::Multinomial,
            ResamplingScheme::Residual,
        ] {
            let mut k = 0.0;
            let idx = scheme.resample(&w, || {
                k += 0.21;
                k % 1.0
            });
            assert_eq!(idx, vec![1; 4], "{scheme:?}");
        }
    }

    #[test]
    fn residual_keeps_the_integer_parts() {
        let w = [0.5, 0.3, 0.2, 0.0];
        let idx = ResamplingScheme::Residual.resample(&w, || 0.99);
        assert_eq!(&idx[..2], &[0, 0]);
        assert_eq!(idx.len(), 4);
    }
}
