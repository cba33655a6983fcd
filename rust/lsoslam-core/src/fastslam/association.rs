//! Data association: which mapped landmark (if any) each observation belongs to.
//!
//! With known association the observation carries the landmark id, and every particle maps
//! the same ids in the same order, so one table (id -> slot in each particle's map) serves
//! all particles. Unknown association (per particle, maximum likelihood) replaces this table
//! with a per-particle decision ([`MaximumLikelihood`]) at the same point of the update.

use std::collections::HashMap;

use nalgebra::Matrix2;

use super::map::grid::GridIndex;
use super::map::LandmarkMap;
use super::particle::Particle;
use crate::error::{Error, Result};
use crate::models::ObservationModel;
use crate::{Measurement, Pose};

/// Observations split into those of mapped landmarks (with their slot) and new ones.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Associated {
    /// `(measurement, slot)` of already mapped landmarks, in observation order.
    pub known: Vec<(Measurement, usize)>,
    /// Measurements of landmarks seen for the first time, in observation order; they take
    /// the next free slots.
    pub new: Vec<Measurement>,
    /// Observations neither associated nor new (between the two gates).
    pub discarded: usize,
}

/// The id -> slot table of known data association.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct KnownAssociation {
    slot_of: HashMap<u64, usize>,
    ids: Vec<u64>,
}

impl KnownAssociation {
    /// Splits `observations` into mapped and new landmarks, registering the new ids.
    /// Ids must be unique within one call (checked by the caller's validation).
    pub fn associate(&mut self, observations: &[(Measurement, u64)]) -> Associated {
        let mut out = Associated::default();
        for &(z, id) in observations {
            match self.slot_of.get(&id) {
                Some(&slot) => out.known.push((z, slot)),
                None => {
                    self.slot_of.insert(id, self.ids.len());
                    self.ids.push(id);
                    out.new.push(z);
                }
            }
        }
        out
    }

    /// The landmark id of each slot.
    pub fn ids(&self) -> &[u64] {
        &self.ids
    }
}

/// Per-particle maximum-likelihood association with two gates on the normalised innovation
/// squared `d2 = v' S^-1 v`, `S = Hf Pf Hf' + Hv Pv Hv' + R` at the particle's predicted pose
/// (the gates of Bailey's EKF-SLAM `data_associate`): an observation joins the mapped
/// landmark with the smallest `d2 + ln det S` among those with `d2 < gate_reject`; with none,
/// it starts a new landmark if every `d2 > gate_augment`, and is discarded as ambiguous in
/// between. The observation's id is never read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaximumLikelihood {
    /// Associate below this NIS. Default 4.0.
    pub gate_reject: f64,
    /// Create a landmark above this NIS. Default 25.0.
    pub gate_augment: f64,
    /// Log-likelihood credited per new landmark, so particles that explain an observation
    /// with a new landmark compete fairly with those that associate it (Montemerlo's `p0`).
    /// `None` (the default): the sensor Gaussian's log density at the augment gate,
    /// `-gate_augment / 2 - ln(2 pi sigma_range sigma_bearing)`.
    pub new_landmark_log_likelihood: Option<f64>,
    /// Only landmarks within this distance (m) of the observation's implied position are
    /// candidates (found through each particle's grid index); a farther landmark counts as
    /// outside both gates. Default 10 m: with metre-level uncertainty such a landmark has a
    /// NIS far above the augment gate.
    pub search_radius: f64,
}

/// Default candidate radius of maximum-likelihood association (m).
pub const DEFAULT_SEARCH_RADIUS: f64 = 10.0;

impl Default for MaximumLikelihood {
    /// Bailey's gates (4 and 25), the default new-landmark likelihood and search radius.
    fn default() -> Self {
        Self::new(4.0, 25.0)
    }
}

impl MaximumLikelihood {
    /// Checks the parameters: finite `0 < gate_reject <= gate_augment`, a finite
    /// new-landmark log-likelihood if given, a finite `search_radius > 0`.
    pub fn validate(&self) -> Result<()> {
        let (r, a) = (self.gate_reject, self.gate_augment);
        if !(r.is_finite() && a.is_finite() && 0.0 < r && r <= a) {
            return Err(Error::param(
                "gates",
                "finite 0 < gate_reject <= gate_augment",
                [r, a],
            ));
        }
        if self
            .new_landmark_log_likelihood
            .is_some_and(|v| !v.is_finite())
        {
            return Err(Error::param(
                "new_landmark_log_likelihood",
                "a finite number",
                format!("{:?}", self.new_landmark_log_likelihood),
            ));
        }
        if !(self.search_radius.is_finite() && self.search_radius > 0.0) {
            return Err(Error::param(
                "search_radius",
                "a finite distance > 0 (m)",
                self.search_radius,
            ));
        }
        Ok(())
    }

    /// The gates given, the default new-landmark likelihood and search radius.
    pub fn new(gate_reject: f64, gate_augment: f64) -> Self {
        Self {
            gate_reject,
            gate_augment,
            new_landmark_log_likelihood: None,
            search_radius: DEFAULT_SEARCH_RADIUS,
        }
    }

    /// The log-likelihood credited per new landmark for sensor noise `sigma`.
    pub fn new_landmark_log_likelihood(&self, sigma: &nalgebra::Vector2<f64>) -> f64 {
        self.new_landmark_log_likelihood.unwrap_or_else(|| {
            -0.5 * self.gate_augment - (2.0 * std::f64::consts::PI * sigma[0] * sigma[1]).ln()
        })
    }

    /// Splits `observations` for one particle; candidates come from its grid index.
    pub(crate) fn associate<O: ObservationModel>(
        &self,
        sensor: &O,
        particle: &Particle,
        observations: &[(Measurement, u64)],
        observation_cov: &Matrix2<f64>,
    ) -> Associated {
        let mut out = Associated::default();
        let pose = &particle.pose;
        let mut candidates = Vec::new();
        for &(z, _) in observations {
            let mut best: Option<(f64, usize)> = None;
            let mut nearest = f64::INFINITY;
            let (q, _) = sensor.inverse(pose, &z);
            if let Some(index) = particle.index.as_deref() {
                index.near(&particle.map, &q, self.search_radius, &mut candidates);
            } else {
                candidates.clear();
                candidates.extend(0..particle.map.len());
            }
            for &slot in &candidates {
                let lm = &particle.map[slot];
                let jac = sensor.jacobians(pose, &lm.mean);
                let s = jac.landmark * lm.cov * jac.landmark.transpose()
                    + jac.pose * particle.pose_cov * jac.pose.transpose()
                    + observation_cov;
                let det = s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(1, 0)];
                let Some(s_inv) = s.try_inverse() else {
                    continue;
                };
                let v = sensor.residual(&z, &jac.predicted);
                let d2 = (v.transpose() * s_inv * v)[(0, 0)];
                nearest = nearest.min(d2);
                if d2 < self.gate_reject {
                    let score = d2 + det.ln();
                    if best.is_none_or(|(b, _)| score < b) {
                        best = Some((score, slot));
                    }
                }
            }
            match best {
                Some((_, slot)) => out.known.push((z, slot)),
                None if nearest > self.gate_augment => out.new.push(z),
                None => out.discarded += 1,
            }
        }
        out
    }
}

/// Feature management (the paper's step 6), with maximum-likelihood association: each
/// landmark's evidence starts at `initial`, rises by `seen` when it is associated, falls by
/// `missed` when it lies within `max_range` and `field_of_view` of the pose and is not seen;
/// a landmark whose evidence falls below `delete_below` is deleted (clutter, moved objects).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureManagement {
    /// Sensor range (m) within which a landmark is predicted visible.
    pub max_range: f64,
    /// Half-angle of the sensor's field of view (rad); pi/2 is a forward half disc.
    pub field_of_view: f64,
    /// Evidence of a new landmark. Default 1.
    pub initial: f64,
    /// Evidence gained when seen. Default 1.
    pub seen: f64,
    /// Evidence lost when predicted visible and not seen. Default 1.
    pub missed: f64,
    /// Deletion threshold. Default 0 (a landmark seen once goes after two misses).
    pub delete_below: f64,
}

impl FeatureManagement {
    /// Evidence counting for a sensor of `max_range` and `field_of_view`, with the default
    /// evidence values above.
    pub fn new(max_range: f64, field_of_view: f64) -> Self {
        Self {
            max_range,
            field_of_view,
            initial: 1.0,
            seen: 1.0,
            missed: 1.0,
            delete_below: 0.0,
        }
    }

    /// Updates the evidence of every landmark of `map` from what was associated (`seen`
    /// slots) at `pose`, and deletes those below the threshold. New landmarks appended
    /// after `first_new` start at `initial`.
    /// Only landmarks within `max_range` of the pose can be predicted visible; with an
    /// index only those are visited. Returns true when it deleted any.
    pub(crate) fn apply<O: ObservationModel>(
        &self,
        sensor: &O,
        map: &mut LandmarkMap,
        index: Option<&GridIndex>,
        pose: &Pose,
        seen: &[usize],
        first_new: usize,
    ) -> bool {
        let mut nearby = Vec::new();
        if let Some(index) = index {
            index.near(map, &pose.xy(), self.max_range, &mut nearby);
        } else {
            nearby.extend(0..first_new);
        }
        let mut any_deleted = false;
        for &slot in nearby
            .iter()
            .filter(|&&s| s < first_new && !seen.contains(&s))
        {
            let lm = map.get_mut(slot);
            let z = sensor.predict(pose, &lm.mean);
            if z[0] < self.max_range && z[1].abs() < self.field_of_view {
                lm.evidence -= self.missed;
                any_deleted |= lm.evidence < self.delete_below;
            }
        }
        for &slot in seen {
            map.get_mut(slot).evidence += self.seen;
        }
        for slot in first_new..map.len() {
            map.get_mut(slot).evidence = self.initial;
            any_deleted |= self.initial < self.delete_below;
        }
        if any_deleted {
            map.retain(|lm| lm.evidence >= self.delete_below);
        }
        any_deleted
    }
}
