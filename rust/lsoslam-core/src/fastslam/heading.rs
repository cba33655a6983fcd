//! The sines and cosines of the particles' headings, cached for the passes that rotate by
//! them (FastSLAM 2.0's shared prediction, the segment's moments, FastSLAM 1.0's motion).
//!
//! Invariant, kept by the types rather than by their callers: a [`Heading`] holds an angle
//! with its own sine and cosine (only [`Heading::new`] and [`Heading::lanes`] make one),
//! and [`Headings::sin_cos`] answers for a pose only from an entry of that very angle, bit
//! for bit, computing the pair otherwise. A stale or missing entry therefore costs a
//! computation, never a wrong result; the passes that move the poses fill the cache only so
//! that the next pass finds it current.

use crate::fastslam::particle::Particle;
use crate::math::trig;
use crate::parallel::chunk_results;
use crate::Pose;

/// An angle with its sine and cosine (the crate's [`trig::sin_cos`], same bits everywhere).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Heading {
    angle: f64,
    sin: f64,
    cos: f64,
}

impl Heading {
    /// `angle` with its sine and cosine.
    #[inline]
    pub(crate) fn new(angle: f64) -> Self {
        let (sin, cos) = trig::sin_cos(angle);
        Self { angle, sin, cos }
    }

    /// [`Heading::new`] of `L` angles side by side ([`trig::sin_cos_lanes`] gives the same
    /// bits as [`trig::sin_cos`]).
    #[inline(always)]
    pub(crate) fn lanes<const L: usize>(angles: [f64; L]) -> [Self; L] {
        let (sin, cos) = trig::sin_cos_lanes(angles);
        std::array::from_fn(|l| Self {
            angle: angles[l],
            sin: sin[l],
            cos: cos[l],
        })
    }

    /// Whether this is the heading of `pose` (same bits).
    #[inline]
    pub(crate) fn is_of(&self, pose: &Pose) -> bool {
        self.angle.to_bits() == pose[2].to_bits()
    }

    /// `(sin, cos)` of the angle.
    #[inline]
    pub(crate) fn sin_cos(&self) -> (f64, f64) {
        (self.sin, self.cos)
    }
}

/// The [`Heading`] of each particle, by index.
#[derive(Debug, Clone, Default)]
pub(crate) struct Headings(Vec<Heading>);

impl Headings {
    /// `(sin, cos)` of `pose`'s heading, `pose` being particle `i`'s: from the cache when
    /// its entry is of that angle, else computed.
    #[inline]
    pub(crate) fn sin_cos(&self, i: usize, pose: &Pose) -> (f64, f64) {
        match self.0.get(i) {
            Some(h) if h.is_of(pose) => h.sin_cos(),
            _ => trig::sin_cos(pose[2]),
        }
    }

    /// Particle `i`'s entry when it is current, else the heading of `pose` computed now.
    #[inline]
    pub(crate) fn get(&self, i: usize, pose: &Pose) -> Heading {
        match self.0.get(i) {
            Some(h) if h.is_of(pose) => *h,
            _ => Heading::new(pose[2]),
        }
    }

    /// Whether every particle has a current entry (the caches' fast path will hit).
    pub(crate) fn is_current(&self, particles: &[Particle]) -> bool {
        self.0.len() == particles.len()
            && self.0.iter().zip(particles).all(|(h, p)| h.is_of(&p.pose))
    }

    /// Makes every entry current, computing only the stale ones (by chunks, on the pool
    /// when `parallel`).
    pub(crate) fn refresh(
        &mut self,
        particles: &[Particle],
        pool: Option<&rayon::ThreadPool>,
        parallel: bool,
    ) {
        if self.is_current(particles) {
            return;
        }
        let old = &*self;
        let fresh = chunk_results(pool, parallel, particles.len(), |range| {
            range
                .map(|i| old.get(i, &particles[i].pose))
                .collect::<Vec<_>>()
        })
        .concat();
        self.0 = fresh;
    }

    /// The entries in the order `indices` draws them (resampling), when there is one per
    /// particle; otherwise the cache is left to [`Headings::refresh`].
    pub(crate) fn reorder(&mut self, indices: &[usize]) {
        if self.0.len() == indices.len() {
            self.0 = indices.iter().map(|&i| self.0[i]).collect();
        } else {
            self.0.clear();
        }
    }

    /// The entries, for a pass that moves the poses and keeps each entry in step.
    pub(crate) fn as_mut_slice(&mut self) -> &mut [Heading] {
        &mut self.0
    }
}

impl From<Vec<Heading>> for Headings {
    fn from(entries: Vec<Heading>) -> Self {
        Self(entries)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn particle(heading: f64) -> Particle {
        Particle::new(Pose::new(1.0, 2.0, heading))
    }

    /// An entry is served only for its own angle: a pose that moved gets its own sine and
    /// cosine, refreshing recomputes exactly the stale entries, and reordering follows the
    /// drawn indices.
    #[test]
    fn a_stale_entry_is_never_served() {
        let mut particles: Vec<Particle> = [0.3, -2.0, 3.1].map(particle).to_vec();
        let mut headings = Headings::default();
        assert!(!headings.is_current(&particles));
        assert_eq!(headings.sin_cos(1, &particles[1].pose), trig::sin_cos(-2.0));
        headings.refresh(&particles, None, false);
        assert!(headings.is_current(&particles));
        particles[1].pose[2] = 1.0;
        assert!(!headings.is_current(&particles));
        assert_eq!(headings.sin_cos(1, &particles[1].pose), trig::sin_cos(1.0));
        headings.refresh(&particles, None, false);
        assert!(headings.is_current(&particles));
        headings.reorder(&[2, 2, 0]);
        let drawn: Vec<Particle> = [2, 2, 0].map(|i| particles[i].clone()).to_vec();
        assert!(headings.is_current(&drawn));
        let lanes = Heading::lanes([0.3, -2.0, 3.1, 1e5]);
        for h in lanes {
            assert_eq!(h, Heading::new(h.angle));
        }
    }
}
