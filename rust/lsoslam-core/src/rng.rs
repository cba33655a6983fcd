//! Random streams. Every stochastic object is seeded; independent consumers (the simulator's
//! control noise, its sensor noise, each particle of a filter at each draw) get their own
//! stream derived from `(seed, domain, counters)`, so results do not depend on the order in
//! which threads run, nor on the number of threads.

use rand::SeedableRng;
use rand_pcg::{Pcg64, Pcg64Mcg};

/// Stream domains: the same user seed gives unrelated streams in different domains.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Domain {
    /// Noise added to the controls the filter receives.
    ControlNoise = 0x5103_c0de,
    /// Noise added to the simulated range-bearing measurements.
    SensorNoise = 0x5e45_0a11,
    /// Per-particle draws of a filter (proposal samples, noisy controls).
    Particle = 0xfa57_51a3,
    /// Filter-wide draws (resampling uniforms).
    Filter = 0xf117_e125,
    /// Swarm optimisers.
    Optimizer = 0x0b71_3125,
    /// The simulator's missed detections and clutter.
    Detection = 0xde7e_c710,
}

/// SplitMix64 finaliser: a bijective mixer with good avalanche.
#[inline(always)]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A sequential stream for one consumer.
pub fn stream(seed: u64, domain: Domain) -> Pcg64 {
    Pcg64::seed_from_u64(mix64(seed ^ mix64(domain as u64)))
}

/// A short stream keyed by two counters (for example draw number and particle index).
/// Cheap to create: one multiplication-based generator from a 128-bit state.
#[inline]
pub fn keyed(seed: u64, domain: Domain, a: u64, b: u64) -> Pcg64Mcg {
    KeyedStreams::new(seed, domain, a).get(b)
}

/// The streams [`keyed`]`(seed, domain, a, b)` of one `(seed, domain, a)`, for any `b`: the
/// part of the key that does not depend on `b` (one draw, every particle) is mixed once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KeyedStreams {
    hi: u64,
}

impl KeyedStreams {
    /// The family of `(seed, domain, a)`.
    #[inline]
    pub fn new(seed: u64, domain: Domain, a: u64) -> Self {
        Self {
            hi: mix64(seed ^ mix64(domain as u64 ^ mix64(a))),
        }
    }

    /// The stream of `b`, bit for bit `keyed(seed, domain, a, b)`.
    #[inline]
    pub fn get(&self, b: u64) -> Pcg64Mcg {
        let lo = self.word(counter_key(b));
        // The MCG state must be odd.
        Pcg64Mcg::new(((u128::from(self.hi) << 64) | u128::from(lo)) | 1)
    }

    /// One counter-based word of `(seed, domain, a, b)` given `counter_key(b)`: no state,
    /// so a loop over lanes of `b` vectorises, and the word does not depend on which
    /// thread or lane asks for it.
    #[inline(always)]
    pub fn word(&self, b_key: u64) -> u64 {
        mix64(self.hi ^ b_key)
    }
}

/// The part of a key that depends only on the second counter `b` (a particle's index):
/// computed once per particle, not once per draw.
#[inline(always)]
pub fn counter_key(b: u64) -> u64 {
    mix64(b.wrapping_add(0x632b_e59b_d9b4_e019))
}
