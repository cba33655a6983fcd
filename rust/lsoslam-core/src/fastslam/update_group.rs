//! [`ParticleUpdate::apply`], `propose` and `finish` for a group of particles that share one
//! association table: FastSLAM 2.0's proposal steps go through [`super::proposal_lanes`] and the
//! landmark EKF updates through [`super::landmark_lanes`], one observation at a time for all the
//! particles of the group; the draws, the weights and new landmarks stay particle by particle.
//!
//! Invariant (tested): every particle of the group ends with the bits the per-particle
//! functions give it alone. Each particle's own operations run in the same order (its
//! observations in the table's order, its weight summed in that order), and the kernels' lanes
//! have the scalar steps' bits.

use std::cell::RefCell;
use std::sync::Arc;

use nalgebra::Matrix3;

use super::association::Associated;
use super::config::{Proposal, Weighting};
use super::landmark_ekf::Landmark;
use super::landmark_lanes::{update_landmark_group, LandmarkLanes, UpdatedLanes, GROUP};
use super::particle::Particle;
use super::proposal_lanes::{pose_proposal_group, PoseLanes, StepLanes};
use super::update::{ParticleUpdate, Proposed};
use crate::{Measurement, Pose};

/// The vectors of one thread's group kernels, kept from group to group so that a group's
/// update allocates nothing (at a vector each per group of eight particles, the allocator
/// would be called about once per particle and update).
#[derive(Default)]
struct GroupBuffers {
    landmarks: Vec<LandmarkLanes<GROUP>>,
    measurements: Vec<Measurement>,
    steps: Vec<StepLanes<GROUP>>,
}

thread_local! {
    static BUFFERS: RefCell<GroupBuffers> = RefCell::new(GroupBuffers::default());
    /// [`ParticleUpdate::apply_group`]'s proposals (not in [`GroupBuffers`]: they are filled
    /// while those are borrowed).
    static PROPOSALS: RefCell<Vec<Proposed>> = const { RefCell::new(Vec::new()) };
}

impl ParticleUpdate<'_> {
    /// [`ParticleUpdate::apply`] on each of `ps` (at most [`GROUP`] particles) with its log
    /// weight in `ws`, its random stream in `rngs` and its prior frame in `frames`, every one
    /// under `assoc`. Returns the EKF steps skipped, summed over the group.
    pub(super) fn apply_group<R: rand::Rng>(
        &self,
        ps: &mut [Particle],
        ws: &mut [f64],
        rngs: &mut [R],
        assoc: &Associated,
        frames: &[Option<(f64, f64)>],
    ) -> u64 {
        let n = ps.len().min(ws.len()).min(rngs.len()).min(frames.len());
        let known = &assoc.known;
        // One particle alone is cheaper through the scalar path.
        if !(2..=GROUP).contains(&n) || known.is_empty() {
            return self.apply_each(ps, ws, rngs, assoc, frames);
        }
        match self.proposal {
            Proposal::Motion => {
                let mut failures = 0;
                for (z, slot) in known {
                    let out = self.landmark_step(&mut ps[..n], *slot, z);
                    for (l, w) in ws.iter_mut().enumerate().take(n) {
                        if out.ok[l] {
                            *w += out.innovation(l).log_likelihood();
                        } else {
                            failures += 1;
                        }
                    }
                }
                for (p, w) in ps.iter_mut().zip(ws.iter_mut()).take(n) {
                    self.add_new_landmarks(p, w, assoc);
                }
                failures
            }
            Proposal::Optimal => {
                // As `apply`: the proposal and its draw per particle, then the landmark
                // updates at the drawn poses, their innovations giving the likelihood.
                PROPOSALS.with_borrow_mut(|proposals| {
                    proposals.clear();
                    self.sample_proposals(&ps[..n], &mut rngs[..n], assoc, &frames[..n], proposals);
                    self.finish_proposals(&mut ps[..n], &mut ws[..n], assoc, proposals)
                })
            }
        }
    }

    /// The rest of [`ParticleUpdate::apply_group`] after the draws: each particle moves to its
    /// sample, its landmarks are updated there and its weight takes the increment.
    fn finish_proposals(
        &self,
        ps: &mut [Particle],
        ws: &mut [f64],
        assoc: &Associated,
        proposals: &mut [Proposed],
    ) -> u64 {
        let n = ps.len();
        let mut failures = 0;
        for (p, proposed) in ps.iter_mut().zip(proposals.iter()) {
            failures += proposed.failures;
            p.pose = proposed.sample;
            p.pose_cov = Matrix3::zeros();
        }
        let mut log_likelihood = [0.0; GROUP];
        for (z, slot) in &assoc.known {
            let out = self.landmark_step(ps, *slot, z);
            for l in 0..n {
                log_likelihood[l] += if out.ok[l] {
                    out.innovation(l).log_likelihood()
                } else {
                    failures += 1;
                    self.unchanged_log_likelihood(&ps[l], *slot, z)
                };
            }
        }
        for (l, proposed) in proposals.iter_mut().enumerate() {
            proposed.log_likelihood = log_likelihood[l];
            if self.weighting == Weighting::Sample {
                proposed.increment =
                    self.sample_weight(proposed, &proposed.sample, log_likelihood[l]);
            }
            ws[l] += proposed.increment;
            self.add_new_landmarks(&mut ps[l], &mut ws[l], assoc);
        }
        failures
    }

    /// [`ParticleUpdate::propose`] for each particle of `ps` (1 to [`GROUP`]), with its
    /// stream in `rngs` and its prior frame in `frames`: the proposals of the group at once,
    /// then each particle's likelihood and weight at its sample.
    pub(super) fn propose_group<R: rand::Rng>(
        &self,
        ps: &[Particle],
        rngs: &mut [R],
        assoc: &Associated,
        frames: &[Option<(f64, f64)>],
    ) -> Vec<Proposed> {
        if ps.len() < 2 {
            // One particle alone is cheaper through the scalar path.
            let each = ps.iter().zip(rngs.iter_mut()).zip(frames);
            return each
                .map(|((p, rng), f)| self.propose(p, rng, assoc, *f))
                .collect();
        }
        let mut proposals = Vec::with_capacity(ps.len());
        self.sample_proposals(ps, rngs, assoc, frames, &mut proposals);
        for (p, proposed) in ps.iter().zip(proposals.iter_mut()) {
            let log_likelihood = self.log_likelihood(&p.map, &proposed.sample, assoc);
            proposed.log_likelihood = log_likelihood;
            if self.weighting == Weighting::Sample {
                proposed.increment = self.sample_weight(proposed, &proposed.sample, log_likelihood);
            }
        }
        proposals
    }

    /// [`ParticleUpdate::finish`] for each particle of `ps` (1 to [`GROUP`]) at `poses`, with
    /// the log-weight increments `increments`: the landmark updates of the group at once.
    /// Returns the EKF steps skipped, summed over the group.
    pub(super) fn finish_group(
        &self,
        ps: &mut [Particle],
        ws: &mut [f64],
        poses: &[Pose],
        increments: &[f64],
        assoc: &Associated,
    ) -> u64 {
        let n = ps
            .len()
            .min(ws.len())
            .min(poses.len())
            .min(increments.len());
        if n < 2 {
            // One particle alone is cheaper through the scalar path.
            return (0..n)
                .map(|l| self.finish(&mut ps[l], &mut ws[l], poses[l], increments[l], assoc))
                .sum();
        }
        for l in 0..n {
            ws[l] += increments[l];
            ps[l].pose = poses[l];
            ps[l].pose_cov = Matrix3::zeros();
        }
        let mut failures = 0;
        for (z, slot) in &assoc.known {
            let out = self.landmark_step(&mut ps[..n], *slot, z);
            failures += out.ok[..n].iter().filter(|ok| !**ok).count() as u64;
        }
        for (p, w) in ps.iter_mut().zip(ws.iter_mut()).take(n) {
            self.add_new_landmarks(p, w, assoc);
        }
        failures
    }

    /// `sample_proposal` for each particle of `ps` (1 to [`GROUP`]), appended to `out`: the
    /// proposal's EKF steps for the whole group through [`pose_proposal_group`], then each
    /// particle's draw from its own stream.
    fn sample_proposals<R: rand::Rng>(
        &self,
        ps: &[Particle],
        rngs: &mut [R],
        assoc: &Associated,
        frames: &[Option<(f64, f64)>],
        out: &mut Vec<Proposed>,
    ) {
        let n = ps.len();
        let mut poses = PoseLanes::<GROUP>::gather(n, |l| (ps[l].pose, ps[l].pose_cov));
        BUFFERS.with_borrow_mut(|b| {
            b.landmarks.clear();
            b.measurements.clear();
            for (z, slot) in &assoc.known {
                b.landmarks.push(LandmarkLanes::<GROUP>::gather(
                    ps.iter().map(|p| &p.map[*slot]),
                ));
                b.measurements.push(*z);
            }
            pose_proposal_group(
                &mut poses,
                &b.landmarks,
                &b.measurements,
                self.observation_cov,
                &mut b.steps,
            );
            let marginal_weight = self.weighting == Weighting::Marginal;
            for (l, rng) in (0..n).zip(rngs.iter_mut()) {
                let mut marginal = 0.0;
                let mut failures = 0;
                for step in &b.steps {
                    match step.ok[l] {
                        true if marginal_weight => marginal += step.innovation(l).log_likelihood(),
                        true => {}
                        false => failures += 1,
                    }
                }
                let (mean, cov) = poses.get(l);
                let prior = (ps[l].pose, ps[l].pose_cov, frames[l]);
                out.push(Proposed::draw(prior, mean, cov, rng, marginal, failures));
            }
        });
    }

    /// The scalar path, particle by particle.
    fn apply_each<R: rand::Rng>(
        &self,
        ps: &mut [Particle],
        ws: &mut [f64],
        rngs: &mut [R],
        assoc: &Associated,
        frames: &[Option<(f64, f64)>],
    ) -> u64 {
        ps.iter_mut()
            .zip(ws.iter_mut())
            .zip(rngs.iter_mut())
            .zip(frames)
            .map(|(((p, w), rng), frame)| self.apply(p, w, rng, assoc, *frame))
            .sum()
    }

    /// The update of landmark `slot` by `z` in every particle of `ps` (1 to [`GROUP`]), each
    /// at its own pose against its own estimate, written back where the innovation
    /// covariance is invertible (as `update_indexed`: the landmark's path is copied in any
    /// case, its existence evidence kept, its grid index kept in step).
    #[inline]
    fn landmark_step(
        &self,
        ps: &mut [Particle],
        slot: usize,
        z: &Measurement,
    ) -> UpdatedLanes<GROUP> {
        let count = ps.len();
        let pick = |l: usize| if l < count { l } else { 0 };
        let coord = |k: usize| std::array::from_fn(|l| ps[pick(l)].pose[k]);
        let (x, y, heading) = (coord(0), coord(1), coord(2));
        let mut landmarks: [Option<&mut Landmark>; GROUP] = Default::default();
        for (r, p) in landmarks.iter_mut().zip(ps.iter_mut()) {
            *r = Some(p.map.get_mut(slot));
        }
        let prior = LandmarkLanes::<GROUP>::gather(landmarks.iter().flatten().map(|lm| &**lm));
        let out = update_landmark_group(&x, &y, &heading, &prior, z, self.observation_cov);
        for (l, lm) in landmarks.iter_mut().enumerate().take(count) {
            if let (Some(lm), true) = (lm, out.ok[l]) {
                lm.mean = out.landmark.mean(l);
                lm.cov = out.landmark.cov.get(l);
            }
        }
        for (l, p) in ps.iter_mut().enumerate() {
            if let (true, Some(index)) = (out.ok[l], p.index.as_mut()) {
                Arc::make_mut(index).moved(slot, &prior.mean(l), &out.landmark.mean(l));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::RangeBearing;
    use crate::rng::{Domain, KeyedStreams};
    use crate::{Point, Pose};
    use nalgebra::Matrix2;

    fn particles(n: usize, seed: u64) -> Vec<Particle> {
        let mut state = seed;
        let mut u = move || {
            state = crate::rng::mix64(state);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                let mut p = Particle::new(Pose::new(u() - 0.5, u() - 0.5, 6.0 * u() - 3.0));
                p.pose_cov = Matrix3::new(0.01, 0.001, 0.0, 0.001, 0.02, 0.0, 0.0, 0.0, 0.001);
                for k in 0..4 {
                    let a = f64::from(k) * 1.6 + u();
                    p.map.push(Landmark::new(
                        Point::new(8.0 * a.cos() + u(), 8.0 * a.sin() + u()),
                        Matrix2::new(0.05 + u() * 0.1, 0.01, 0.01, 0.05 + u() * 0.1),
                    ));
                }
                p
            })
            .collect()
    }

    /// A group gives every particle the bits `apply` gives it alone, for both proposals and
    /// both weightings, for a full group and a short one, with new landmarks in the table.
    #[test]
    fn group_equals_apply_bit_for_bit() {
        let r = Matrix2::new(0.01, 0.0, 0.0, 0.0003);
        let assoc = Associated {
            known: vec![
                (Measurement::new(7.9, 0.4), 0),
                (Measurement::new(8.3, 2.1), 2),
                (Measurement::new(8.1, -1.3), 3),
            ],
            new: vec![Measurement::new(5.0, 0.2)],
            discarded: 0,
        };
        for proposal in [Proposal::Motion, Proposal::Optimal] {
            for weighting in [Weighting::Sample, Weighting::Marginal] {
                let step = ParticleUpdate {
                    shared_prior: None,
                    sensor: &RangeBearing,
                    observation_cov: &r,
                    proposal,
                    weighting,
                    new_landmark_log_likelihood: None,
                    feature_management: None,
                };
                let streams = KeyedStreams::new(7, Domain::Particle, 3);
                for n in [GROUP, 3] {
                    let mut alone = particles(n, 11);
                    let mut grouped = alone.clone();
                    let mut w_alone = vec![-0.5; n];
                    let mut w_grouped = w_alone.clone();
                    let frames = vec![None; n];
                    let mut skipped = 0;
                    for (i, (p, w)) in alone.iter_mut().zip(&mut w_alone).enumerate() {
                        skipped += step.apply(p, w, &mut streams.get(i as u64), &assoc, None);
                    }
                    let mut rngs: Vec<_> = (0..n).map(|i| streams.get(i as u64)).collect();
                    let grouped_skipped =
                        step.apply_group(&mut grouped, &mut w_grouped, &mut rngs, &assoc, &frames);
                    assert_eq!(grouped_skipped, skipped);
                    assert_eq!(grouped, alone, "{proposal:?} {weighting:?} n={n}");
                    let bits = |w: &[f64]| w.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&w_grouped), bits(&w_alone));
                    assert_eq!(grouped[0].map.len(), 5, "the new landmark is mapped");
                    assert_ne!(grouped[0].map[2], particles(1, 11)[0].map[2]);

                    // The swarm filters' halves: propose, then finish at moved poses.
                    let start = particles(n, 23);
                    let alone: Vec<_> = start
                        .iter()
                        .enumerate()
                        .map(|(i, p)| step.propose(p, &mut streams.get(i as u64), &assoc, None))
                        .collect();
                    let mut rngs: Vec<_> = (0..n).map(|i| streams.get(i as u64)).collect();
                    let grouped = step.propose_group(&start, &mut rngs, &assoc, &frames);
                    assert_eq!(format!("{grouped:?}"), format!("{alone:?}"));
                    let poses: Vec<Pose> = alone
                        .iter()
                        .map(|p| p.sample + Pose::new(0.01, -0.02, 0.003))
                        .collect();
                    let increments: Vec<f64> = (0..n).map(|i| -0.1 * i as f64).collect();
                    let (mut one, mut all) = (start.clone(), start);
                    let (mut w_one, mut w_all) = (vec![0.25; n], vec![0.25; n]);
                    let mut skipped = 0;
                    for i in 0..n {
                        skipped += step.finish(
                            &mut one[i],
                            &mut w_one[i],
                            poses[i],
                            increments[i],
                            &assoc,
                        );
                    }
                    let skipped_all =
                        step.finish_group(&mut all, &mut w_all, &poses, &increments, &assoc);
                    assert_eq!(skipped_all, skipped);
                    assert_eq!(format!("{all:?} {w_all:?}"), format!("{one:?} {w_one:?}"));
                }
            }
        }
    }
}
