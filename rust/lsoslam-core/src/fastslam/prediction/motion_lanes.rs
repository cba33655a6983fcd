//! FastSLAM 1.0's per-particle motion, vectorised across particles: a chunk of particles is
//! laid out as structure of arrays in groups of [`LANES`], every step of a segment runs over
//! the groups with no branch in the lanes (counter-based random words, Box-Muller normals,
//! the model's body motions, the compounding, the heading's wrap, sine and cosine, and the
//! moments), and the chunk is written back once at the end of the segment.
//!
//! Invariant (the determinism promise): a lane's arithmetic depends only on its particle and
//! the step, never on its neighbours, and every operation is IEEE arithmetic, a square root
//! or a bit operation with no fused multiply-add, so a particle's bits do not depend on the
//! vector width, on which lane or chunk holds it, nor on the thread. The kernel is compiled
//! twice, for the baseline x86-64 (or any other target) and with AVX2, chosen at run time;
//! both give the same bits (tested).

use super::pose_moments::{LaneMoments, PoseMoments};
use crate::fastslam::heading::Heading;
use crate::fastslam::particle::Particle;
use crate::math::angle::wrap_angle_lanes;
use crate::math::normal::normal_pair;
use crate::math::trig::sin_cos_lanes;
use crate::models::MotionModel;
use crate::parallel::LANES;
use crate::rng::{counter_key, KeyedStreams};
use crate::Pose;

/// One control step of a segment: the streams of its draw, the control and its noise's
/// deviations for the step's duration.
#[derive(Debug, Clone, Copy)]
pub(super) struct Step {
    pub streams: KeyedStreams,
    pub control: [f64; 2],
    pub sigma: [f64; 2],
    pub dt: f64,
}

/// `L` particles side by side.
#[derive(Debug, Clone, Copy)]
struct Group<const L: usize> {
    x: [f64; L],
    y: [f64; L],
    phi: [f64; L],
    sin: [f64; L],
    cos: [f64; L],
    w: [f64; L],
    /// [`counter_key`] of each particle's index.
    key: [u64; L],
}

impl<const L: usize> Group<L> {
    /// One step of every lane: the particle's pair of normals for this draw (one word of
    /// its counter-based stream), its noisy control, the body motion, `pose (+) delta` in
    /// [`crate::models::BodyMotion::apply`]'s operations, and the new heading's sine and
    /// cosine.
    #[inline(always)]
    fn advance<M: MotionModel>(&mut self, motion: &M, step: &Step) {
        let mut speed = [0.0; L];
        let mut steer = [0.0; L];
        for l in 0..L {
            let (nv, ng) = normal_pair(step.streams.word(self.key[l]));
            speed[l] = step.control[0] + step.sigma[0] * nv;
            steer[l] = step.control[1] + step.sigma[1] * ng;
        }
        let d = motion.body_deltas(&speed, &steer, step.dt);
        let mut phi = [0.0; L];
        for l in 0..L {
            let (s, c) = (self.sin[l], self.cos[l]);
            self.x[l] = self.x[l] + c * d[0][l] - s * d[1][l];
            self.y[l] = self.y[l] + s * d[0][l] + c * d[1][l];
            phi[l] = self.phi[l] + d[2][l];
        }
        self.phi = wrap_angle_lanes(phi);
        (self.sin, self.cos) = sin_cos_lanes(self.phi);
    }
}

/// A chunk of particles as groups of `L` lanes; the last group is padded with copies of the
/// chunk's first particle at weight 0 (they add exact zeros to the moments and are never
/// written back).
struct Lanes<const L: usize> {
    groups: Vec<Group<L>>,
    len: usize,
}

impl<const L: usize> Lanes<L> {
    /// The particles `ps` (indices from `first`), their current headings and weights.
    #[inline(always)]
    fn gather(ps: &[Particle], ts: &[Heading], ws: &[f64], first: usize) -> Self {
        let len = ps.len().min(ts.len()).min(ws.len());
        let mut groups = Vec::with_capacity(len.div_ceil(L));
        for g in 0..len.div_ceil(L) {
            let mut group = Group {
                x: [0.0; L],
                y: [0.0; L],
                phi: [0.0; L],
                sin: [0.0; L],
                cos: [0.0; L],
                w: [0.0; L],
                key: [0; L],
            };
            for l in 0..L {
                let k = g * L + l;
                let (src, w) = if k < len { (k, ws[k]) } else { (0, 0.0) };
                let pose = &ps[src].pose;
                (group.x[l], group.y[l], group.phi[l]) = (pose[0], pose[1], pose[2]);
                (group.sin[l], group.cos[l]) = ts[src].sin_cos();
                group.w[l] = w;
                group.key[l] = counter_key((first + k) as u64);
            }
            groups.push(group);
        }
        Self { groups, len }
    }

    /// Every step over every group; with `references`, each step's moments about its
    /// reference. `track` records lane 0's pose after each step.
    #[inline(always)]
    fn run<M: MotionModel>(
        &mut self,
        motion: &M,
        steps: &[Step],
        references: Option<&[Pose]>,
        mut track: Option<&mut Vec<Pose>>,
    ) -> Vec<PoseMoments> {
        let mut moments = Vec::with_capacity(references.map_or(0, <[Pose]>::len));
        for (j, step) in steps.iter().enumerate() {
            let reference = references.and_then(|r| r.get(j));
            let mut m = LaneMoments::<L>::default();
            for g in &mut self.groups {
                g.advance(motion, step);
                if let Some(r) = reference {
                    m.add(r, &g.x, &g.y, &g.phi, &g.sin, &g.cos, &g.w);
                }
            }
            if reference.is_some() {
                moments.push(m.total());
            }
            if let (Some(t), Some(g)) = (track.as_deref_mut(), self.groups.first()) {
                t.push(Pose::new(g.x[0], g.y[0], g.phi[0]));
            }
        }
        moments
    }

    /// Writes the poses back, with their headings' trigonometry for the next pass.
    #[inline(always)]
    fn scatter(&self, ps: &mut [Particle], ts: &mut [Heading]) {
        for (g, group) in self.groups.iter().enumerate() {
            let headings = Heading::lanes(group.phi);
            for (l, heading) in headings.into_iter().enumerate() {
                let k = g * L + l;
                if k < self.len {
                    ps[k].pose = Pose::new(group.x[l], group.y[l], group.phi[l]);
                    ts[k] = heading;
                }
            }
        }
    }
}

/// The whole pass over one chunk, for lanes of `L`.
#[inline(always)]
fn chunk_in_lanes<M: MotionModel, const L: usize>(
    motion: &M,
    steps: &[Step],
    references: Option<&[Pose]>,
    chunk: Chunk<'_>,
) -> Vec<PoseMoments> {
    let mut lanes = Lanes::<L>::gather(chunk.particles, chunk.headings, chunk.weights, chunk.first);
    let moments = lanes.run(motion, steps, references, None);
    lanes.scatter(chunk.particles, chunk.headings);
    moments
}

/// One chunk of the particle set: its particles (indices from `first`), their current
/// headings (refreshed by the caller) and weights.
pub(super) struct Chunk<'a> {
    pub particles: &'a mut [Particle],
    pub headings: &'a mut [Heading],
    pub weights: &'a [f64],
    pub first: usize,
}

/// Every particle of `chunk` through `steps`, on the widest vector unit the CPU has (the
/// same bits on each); with `references`, each step's moments of the chunk about them.
pub(super) fn advance_chunk<M: MotionModel>(
    motion: &M,
    steps: &[Step],
    references: Option<&[Pose]>,
    chunk: Chunk<'_>,
) -> Vec<PoseMoments> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above), all the kernel's target feature needs.
        #[allow(unsafe_code)]
        let out = unsafe { avx2::chunk(motion, steps, references, chunk) };
        return out;
    }
    chunk_in_lanes::<M, LANES>(motion, steps, references, chunk)
}

/// [`advance_chunk`] on the baseline instruction set whatever the CPU (for the test that the
/// dispatched kernel gives its bits).
#[cfg(test)]
pub(super) fn advance_chunk_baseline<M: MotionModel>(
    motion: &M,
    steps: &[Step],
    references: Option<&[Pose]>,
    chunk: Chunk<'_>,
) -> Vec<PoseMoments> {
    chunk_in_lanes::<M, LANES>(motion, steps, references, chunk)
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx2 {
    use super::{chunk_in_lanes, Chunk, PoseMoments, Step, LANES};
    use crate::models::MotionModel;
    use crate::Pose;

    /// The kernel compiled with AVX2. Callers check that the CPU has it.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn chunk<M: MotionModel>(
        motion: &M,
        steps: &[Step],
        references: Option<&[Pose]>,
        chunk: Chunk<'_>,
    ) -> Vec<PoseMoments> {
        chunk_in_lanes::<M, LANES>(motion, steps, references, chunk)
    }
}

/// Particle 0's pose after each step (the moments' references), by the same arithmetic as
/// its lane in [`advance_chunk`].
pub(super) fn track_first<M: MotionModel>(
    motion: &M,
    steps: &[Step],
    particle: &Particle,
    heading: Heading,
) -> Vec<Pose> {
    let mut lanes = Lanes::<1>::gather(std::slice::from_ref(particle), &[heading], &[1.0], 0);
    let mut poses = Vec::with_capacity(steps.len());
    lanes.run(motion, steps, None, Some(&mut poses));
    poses
}
