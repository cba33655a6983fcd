//! Classic joint-state EKF-SLAM (Probabilistic Robotics Table 10.1; Tim Bailey's `ekfslam`
//! code: `predict`, `update`, `augment`, `data_associate`). Its covariance recursion also
//! gives the posterior Cramér-Rao bound ([`crate::bounds::pcrb()`]).
//!
//! The state is `[x, y, heading, m1x, m1y, m2x, m2y, ...]` with one dense joint covariance.
//!
//! - **Prediction** touches only the pose rows and columns (Bailey's `predict`):
//!   `P_vv = G P_vv G' + Gu Q Gu'`, `P_vm = G P_vm`, O(n) per step.
//! - **Update**: observations are processed **sequentially**, one range-bearing measurement
//!   at a time (the exact equivalent of Bailey's batch update for a linear model; with the
//!   nonlinear sensor each later observation is linearised at the state already updated by
//!   the earlier ones). `H` has two non-zero blocks (`Hv` on the pose, `Hf` on the landmark),
//!   so `P H'` costs O(n); the covariance update is the Joseph form
//!   `(I - K H) P (I - K H)' + K R K'`, evaluated exactly as
//!   `P - K (P H')' - (P H') K' + K S K'` with `S = H P H' + R` (O(n^2)), then symmetrised.
//! - **Augmentation** of a new landmark (Bailey's `augment`): `m = g(pose, z)`,
//!   `P_mm = Gv P_vv Gv' + Gz R Gz'`, `P_mx = Gv P_v.` with `Gz = dg/dz` and
//!   `Gv = dg/dpose = -Gz Hv` (differentiating `h(pose, g(pose, z)) = z`).
//! - **Association**: known (an id -> slot table), or maximum likelihood with Bailey's gates
//!   on the normalised innovation squared against the joint covariance
//!   (`S = H P H' + R` with the pose-landmark cross terms): the landmark with the smallest
//!   `NIS + ln det S` among those with `NIS < gate_reject`, else a new landmark if every
//!   `NIS > gate_augment`, else discarded. As in Bailey's code, every observation of a set
//!   is associated at the predicted state, before any of the set's updates; known landmarks
//!   are then updated and new ones augmented.

mod covariance;

use std::collections::HashMap;

use nalgebra::{DMatrix, DVector, Matrix2, Matrix3};

use crate::error::{finite, Error, Result};
use crate::fastslam::MapEstimate;
use crate::log::Observation;
use crate::math::angle::wrap_angle;
use crate::models::{
    noise_period, MotionModel, Noise2, ObservationModel, RangeBearing, DEFAULT_NOISE_DT,
};
use crate::validate::{validate_control, validate_observations, validate_run};
use crate::{Control, Measurement, Point, Pose};
pub(crate) use covariance::{augment_covariance, predict_covariance, update_covariance};
use covariance::{innovation_covariance, symmetrised_dyn};

/// How EKF-SLAM decides which landmark an observation belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EkfAssociation {
    /// By the observation's landmark id.
    Known,
    /// Maximum likelihood with Bailey's two NIS gates (the id is never read).
    MaximumLikelihood {
        /// Associate below this NIS (Bailey: 4).
        gate_reject: f64,
        /// Create a landmark above this NIS (Bailey: 25).
        gate_augment: f64,
    },
}

/// What one observation update did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EkfUpdateReport {
    /// Observations that updated a mapped landmark.
    pub n_updated: usize,
    /// Landmarks added.
    pub n_new: usize,
    /// Observations between the ML gates (ignored).
    pub n_discarded: usize,
    /// Updates skipped because the innovation covariance was not invertible.
    pub n_skipped: usize,
}

/// Everything [`EkfSlam::run`] records.
#[derive(Debug, Clone, PartialEq)]
pub struct EkfRunOutput {
    /// The pose estimate after each control step.
    pub estimates: Vec<Pose>,
    /// Its covariance (the pose block of the joint covariance) after each step.
    pub covariances: Vec<Matrix3<f64>>,
    /// The final map: ids (the log's ids with known association, slot numbers with ML),
    /// means and the 2x2 diagonal blocks of the joint covariance.
    pub map: MapEstimate,
    /// The normalised innovation squared of every update, in order.
    pub nis: Vec<f64>,
    /// The control step of each `nis` entry.
    pub nis_steps: Vec<usize>,
    /// Totals over the run.
    pub totals: EkfUpdateReport,
}

/// Joint-state EKF-SLAM over a motion model `M` and the range-bearing sensor.
#[derive(Debug, Clone)]
pub struct EkfSlam<M: MotionModel> {
    motion: M,
    sensor: RangeBearing,
    motion_cov: Matrix2<f64>,
    /// The period (s) `motion_cov` refers to: white control noise (see
    /// [`Noise2::covariance_over`]).
    noise_dt: f64,
    observation_cov: Matrix2<f64>,
    start_pose: Pose,
    association: EkfAssociation,
    x: DVector<f64>,
    p: DMatrix<f64>,
    ids: Vec<u64>,
    slot_of: HashMap<u64, usize>,
}

impl<M: MotionModel> EkfSlam<M> {
    /// A filter at `start_pose` (known exactly: zero covariance) with an empty map.
    ///
    /// Errors: observation noise not > 0, a non-finite start pose, gates not finite with
    /// `0 < gate_reject <= gate_augment`.
    pub fn new(
        motion: M,
        motion_noise: Noise2,
        observation_noise: Noise2,
        start_pose: Pose,
        association: EkfAssociation,
    ) -> Result<Self> {
        check_observation_noise(&observation_noise)?;
        finite("start_pose", start_pose.as_slice())?;
        if let EkfAssociation::MaximumLikelihood {
            gate_reject,
            gate_augment,
        } = association
        {
            if !(gate_reject.is_finite() && gate_reject > 0.0) {
                return Err(Error::param(
                    "gate_reject",
                    "a finite number > 0",
                    gate_reject,
                ));
            }
            if !(gate_augment.is_finite() && gate_augment >= gate_reject) {
                return Err(Error::param(
                    "gate_augment",
                    "a finite number >= gate_reject",
                    gate_augment,
                ));
            }
        }
        let start_pose = Pose::new(start_pose[0], start_pose[1], wrap_angle(start_pose[2]));
        let mut filter = Self {
            motion,
            sensor: RangeBearing,
            motion_cov: motion_noise.covariance(),
            noise_dt: DEFAULT_NOISE_DT,
            observation_cov: observation_noise.covariance(),
            start_pose,
            association,
            x: DVector::zeros(3),
            p: DMatrix::zeros(3, 3),
            ids: Vec::new(),
            slot_of: HashMap::new(),
        };
        filter.reset();
        Ok(filter)
    }

    /// Back to the start pose with zero covariance and an empty map.
    pub fn reset(&mut self) {
        self.x = DVector::from_column_slice(self.start_pose.as_slice());
        self.p = DMatrix::zeros(3, 3);
        self.ids.clear();
        self.slot_of.clear();
    }

    /// The motion model.
    pub fn motion_model(&self) -> &M {
        &self.motion
    }

    /// The pose estimate.
    pub fn pose(&self) -> Pose {
        Pose::new(self.x[0], self.x[1], self.x[2])
    }

    /// The pose block of the covariance.
    pub fn pose_covariance(&self) -> Matrix3<f64> {
        self.p.fixed_view::<3, 3>(0, 0).into_owned()
    }

    /// The joint state `[pose; landmarks]`.
    pub fn state(&self) -> &DVector<f64> {
        &self.x
    }

    /// The joint covariance.
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// Number of mapped landmarks.
    pub fn n_landmarks(&self) -> usize {
        self.ids.len()
    }

    /// The id of each landmark slot.
    pub fn landmark_ids(&self) -> &[u64] {
        &self.ids
    }

    /// The map: means and the diagonal 2x2 blocks of the covariance.
    pub fn map(&self) -> MapEstimate {
        let n = self.ids.len();
        MapEstimate {
            ids: self.ids.clone(),
            means: (0..n)
                .map(|i| Point::new(self.x[3 + 2 * i], self.x[4 + 2 * i]))
                .collect(),
            covariances: (0..n)
                .map(|i| self.p.fixed_view::<2, 2>(3 + 2 * i, 3 + 2 * i).into_owned())
                .collect(),
        }
    }

    /// Replaces the joint state (for stepping from a given belief and for testing).
    ///
    /// Errors (state untouched): `state` not of length `3 + 2 * ids.len()`, `cov` not square
    /// of that size, non-finite values, `cov` not symmetric or not positive semi-definite
    /// (each up to a round-off of 1e-9 of its largest entry), repeated ids.
    pub fn set_state(
        &mut self,
        state: DVector<f64>,
        cov: DMatrix<f64>,
        ids: Vec<u64>,
    ) -> Result<()> {
        let n = 3 + 2 * ids.len();
        if state.len() != n {
            return Err(Error::input(
                "state",
                format!(
                    "expected length 3 + 2 * {} = {n}, got {}",
                    ids.len(),
                    state.len()
                ),
            ));
        }
        if cov.nrows() != n || cov.ncols() != n {
            return Err(Error::input(
                "cov",
                format!(
                    "expected shape ({n}, {n}), got ({}, {})",
                    cov.nrows(),
                    cov.ncols()
                ),
            ));
        }
        finite("state", state.as_slice())?;
        finite("cov", cov.as_slice())?;
        let scale = cov.amax().max(f64::MIN_POSITIVE);
        if (&cov - cov.transpose()).amax() > 1e-9 * scale {
            return Err(Error::input("cov", "expected a symmetric matrix"));
        }
        // Positive semi-definite up to the same relative round-off: the symmetrised matrix
        // shifted by 1e-9 of its largest entry has a Cholesky factor (O(n^3 / 3), cheaper
        // than its eigenvalues). A covariance the filter made passes; an indefinite one would
        // give negative variances and NaN at the next update.
        let shifted = symmetrised_dyn(&cov) + DMatrix::identity(n, n) * (1e-9 * scale);
        if nalgebra::Cholesky::new(shifted).is_none() {
            return Err(Error::input(
                "cov",
                "expected a positive semi-definite matrix (it has a negative eigenvalue)",
            ));
        }
        let mut slot_of = HashMap::with_capacity(ids.len());
        for (slot, &id) in ids.iter().enumerate() {
            if slot_of.insert(id, slot).is_some() {
                return Err(Error::input(
                    "ids",
                    format!("landmark id {id} appears twice"),
                ));
            }
        }
        self.x = state;
        self.x[2] = wrap_angle(self.x[2]);
        self.p = symmetrised_dyn(&cov);
        self.ids = ids;
        self.slot_of = slot_of;
        Ok(())
    }

    /// The same filter with its control noise referring to `period` seconds (default
    /// 0.025, the paper's control period).
    ///
    /// Errors: a period not finite within `[1e-6, 1e6]` s.
    pub fn with_noise_dt(mut self, period: f64) -> Result<Self> {
        self.noise_dt = noise_period(period)?;
        Ok(self)
    }

    /// Predicts through one control step.
    ///
    /// Errors (state untouched): a non-finite control or one the model cannot drive, or `dt`
    /// not finite and > 0.
    pub fn predict(&mut self, control: &Control, dt: f64) -> Result<()> {
        validate_control(control, dt)?;
        self.motion.validate_control(control)?;
        self.predict_unchecked(control, dt);
        Ok(())
    }

    fn predict_unchecked(&mut self, control: &Control, dt: f64) {
        let (next, jac) = self
            .motion
            .predict_with_jacobians(&self.pose(), control, dt);
        let q = self.motion_cov * (self.noise_dt / dt);
        predict_covariance(&mut self.p, &jac, &q);
        self.x[0] = next[0];
        self.x[1] = next[1];
        self.x[2] = next[2];
    }

    /// Incorporates one set of observations `(measurement, landmark id)` (the id is ignored
    /// with ML association). Returns the report and appends each update's NIS to `nis`.
    ///
    /// Errors (state untouched): a non-finite value, a range <= 0, a bearing outside
    /// `[-4 pi, 4 pi]`, or an id that appears twice.
    pub fn update(&mut self, observations: &[(Measurement, u64)]) -> Result<EkfUpdateReport> {
        validate_observations("observations", observations)?;
        let wrapped: Vec<(Measurement, u64)> = observations
            .iter()
            .map(|(z, id)| (Measurement::new(z[0], wrap_angle(z[1])), *id))
            .collect();
        let mut nis = Vec::new();
        Ok(self.update_unchecked(&wrapped, &mut nis))
    }

    fn update_unchecked(
        &mut self,
        observations: &[(Measurement, u64)],
        nis: &mut Vec<f64>,
    ) -> EkfUpdateReport {
        let mut report = EkfUpdateReport::default();
        let mut known: Vec<(Measurement, usize)> = Vec::new();
        let mut new: Vec<(Measurement, Option<u64>)> = Vec::new();
        match self.association {
            EkfAssociation::Known => {
                for &(z, id) in observations {
                    match self.slot_of.get(&id) {
                        Some(&slot) => known.push((z, slot)),
                        None => new.push((z, Some(id))),
                    }
                }
            }
            EkfAssociation::MaximumLikelihood {
                gate_reject,
                gate_augment,
            } => {
                for &(z, _) in observations {
                    match self.associate_ml(&z, gate_reject, gate_augment) {
                        MlDecision::Known(slot) => known.push((z, slot)),
                        MlDecision::New => new.push((z, None)),
                        MlDecision::Discard => report.n_discarded += 1,
                    }
                }
            }
        }
        for (z, slot) in known {
            match self.update_slot(slot, &z) {
                Some(d2) => {
                    nis.push(d2);
                    report.n_updated += 1;
                }
                None => report.n_skipped += 1,
            }
        }
        for (z, id) in new {
            let id = id.unwrap_or(self.ids.len() as u64);
            self.augment(&z, id);
            report.n_new += 1;
        }
        report
    }

    fn landmark(&self, slot: usize) -> Point {
        Point::new(self.x[3 + 2 * slot], self.x[4 + 2 * slot])
    }

    fn associate_ml(&self, z: &Measurement, gate_reject: f64, gate_augment: f64) -> MlDecision {
        let pose = self.pose();
        let mut best: Option<(f64, usize)> = None;
        let mut nearest = f64::INFINITY;
        for slot in 0..self.ids.len() {
            let jac = self.sensor.jacobians(&pose, &self.landmark(slot));
            let s = innovation_covariance(
                &self.p,
                3 + 2 * slot,
                &jac.pose,
                &jac.landmark,
                &self.observation_cov,
            );
            let Some(s_inv) = s.try_inverse() else {
                continue;
            };
            let v = self.sensor.residual(z, &jac.predicted);
            let d2 = (v.transpose() * s_inv * v)[(0, 0)];
            nearest = nearest.min(d2);
            if d2 < gate_reject {
                let score = d2 + s.determinant().ln();
                if best.is_none_or(|(b, _)| score < b) {
                    best = Some((score, slot));
                }
            }
        }
        match best {
            Some((_, slot)) => MlDecision::Known(slot),
            None if nearest > gate_augment => MlDecision::New,
            None => MlDecision::Discard,
        }
    }

    /// EKF update by one observation of a mapped landmark; returns its NIS, or `None`
    /// (state untouched) when `S` is not invertible.
    fn update_slot(&mut self, slot: usize, z: &Measurement) -> Option<f64> {
        let fm = 3 + 2 * slot;
        let jac = self.sensor.jacobians(&self.pose(), &self.landmark(slot));
        let residual = self.sensor.residual(z, &jac.predicted);
        let (gain, s_inv) = update_covariance(
            &mut self.p,
            fm,
            &jac.pose,
            &jac.landmark,
            &self.observation_cov,
        )?;
        self.x += &gain * residual;
        self.x[2] = wrap_angle(self.x[2]);
        Some((residual.transpose() * s_inv * residual)[(0, 0)])
    }

    /// Appends a landmark initialised from `z` at the current pose (Bailey's `augment`).
    fn augment(&mut self, z: &Measurement, id: u64) {
        let pose = self.pose();
        let (m, gz) = self.sensor.inverse(&pose, z);
        let hv = self.sensor.jacobians(&pose, &m).pose;
        let gv = -(gz * hv);
        augment_covariance(&mut self.p, &gv, &gz, &self.observation_cov);
        let n = self.x.len();
        let x = std::mem::replace(&mut self.x, DVector::zeros(0));
        self.x = x.resize_vertically(n + 2, 0.0);
        self.x[n] = m[0];
        self.x[n + 1] = m[1];
        self.slot_of.insert(id, self.ids.len());
        self.ids.push(id);
    }

    /// Runs a whole log from the start pose: `controls[k]` for `dts[k]`, with the
    /// observations of step `k` applied at their own times (`lag` before the step's end).
    /// Resets first; on return the filter holds the final state.
    ///
    /// Errors (state untouched): as [`crate::ParticleFilter::run`].
    pub fn run(
        &mut self,
        controls: &[Control],
        dts: &[f64],
        observations: &[Observation],
    ) -> Result<EkfRunOutput> {
        validate_run(controls, dts, observations)?;
        validate_model_controls(&self.motion, controls)?;
        self.reset();
        let steps = controls.len();
        let mut out = EkfRunOutput {
            estimates: Vec::with_capacity(steps),
            covariances: Vec::with_capacity(steps),
            map: MapEstimate {
                ids: Vec::new(),
                means: Vec::new(),
                covariances: Vec::new(),
            },
            nis: Vec::new(),
            nis_steps: Vec::new(),
            totals: EkfUpdateReport::default(),
        };
        let mut cursor = 0;
        let mut batch: Vec<(Measurement, u64)> = Vec::new();
        for (k, (control, &dt)) in controls.iter().zip(dts).enumerate() {
            // Predict to each detection time of the step (rows of equal `lag`), update, and
            // predict the rest of the step after the last one.
            let at_step = |i: usize| observations.get(i).filter(|o| o.step == k);
            let mut remaining = dt;
            while let Some(first) = at_step(cursor) {
                let lag = first.lag;
                self.predict_unchecked(control, remaining - lag);
                remaining = lag;
                batch.clear();
                while let Some(o) = at_step(cursor).filter(|o| o.lag == lag) {
                    batch.push((
                        Measurement::new(o.measurement[0], wrap_angle(o.measurement[1])),
                        o.id,
                    ));
                    cursor += 1;
                }
                let before = out.nis.len();
                let r = self.update_unchecked(&batch, &mut out.nis);
                out.nis_steps
                    .extend(std::iter::repeat_n(k, out.nis.len() - before));
                out.totals.n_updated += r.n_updated;
                out.totals.n_new += r.n_new;
                out.totals.n_discarded += r.n_discarded;
                out.totals.n_skipped += r.n_skipped;
            }
            if remaining > 0.0 {
                self.predict_unchecked(control, remaining);
            }
            out.estimates.push(self.pose());
            out.covariances.push(self.pose_covariance());
        }
        out.map = self.map();
        Ok(out)
    }
}

enum MlDecision {
    Known(usize),
    New,
    Discard,
}

pub(crate) fn check_observation_noise(noise: &Noise2) -> Result<()> {
    if noise.is_positive() {
        return Ok(());
    }
    let s = noise.sigma();
    Err(Error::param(
        "observation_noise",
        "two finite standard deviations > 0",
        [s[0], s[1]],
    ))
}

pub(crate) fn validate_model_controls<M: MotionModel>(
    motion: &M,
    controls: &[Control],
) -> Result<()> {
    for (k, c) in controls.iter().enumerate() {
        motion.validate_control(c).map_err(|e| match e {
            Error::InvalidInput { name, reason } => {
                Error::input(format!("{name} at step {k}"), reason)
            }
            other => other,
        })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::Bicycle;
    use crate::scenario::Scenario;
    use crate::simulator::{SimConfig, Simulator};
    use approx::assert_relative_eq;
    use nalgebra::Matrix2x3;

    fn noise() -> Result<(Noise2, Noise2)> {
        Ok((
            Noise2::new("motion_noise", 0.3, 1.5f64.to_radians())?,
            Noise2::new("observation_noise", 0.1, 1.0f64.to_radians())?,
        ))
    }

    fn is_psd(p: &DMatrix<f64>) -> bool {
        let scale = p.amax().max(1.0);
        let eig = p.clone().symmetric_eigen();
        eig.eigenvalues.iter().all(|&l| l >= -1e-9 * scale)
    }

    #[test]
    fn augmentation_is_jacobian_consistent() -> Result<()> {
        let (q, r) = noise()?;
        let mut f = EkfSlam::new(
            Bicycle::new(4.0)?,
            q,
            r,
            Pose::new(1.0, 2.0, 0.3),
            EkfAssociation::Known,
        )?;
        for _ in 0..20 {
            f.predict(&Control::new(3.0, 0.1), 0.025)?;
        }
        let pose = f.pose();
        let z = Measurement::new(12.0, 0.4);
        f.update(&[(z, 7)])?;
        // Gv and Gz by central differences of the inverse measurement.
        let sensor = RangeBearing;
        let h = 1e-6;
        let mut gv = Matrix2x3::zeros();
        for j in 0..3 {
            let mut d = Pose::zeros();
            d[j] = h;
            let col =
                (sensor.inverse(&(pose + d), &z).0 - sensor.inverse(&(pose - d), &z).0) / (2.0 * h);
            gv.set_column(j, &col);
        }
        let mut gz = Matrix2::zeros();
        for j in 0..2 {
            let mut d = Measurement::zeros();
            d[j] = h;
            let col =
                (sensor.inverse(&pose, &(z + d)).0 - sensor.inverse(&pose, &(z - d)).0) / (2.0 * h);
            gz.set_column(j, &col);
        }
        let pvv = f.pose_covariance();
        let p = f.covariance();
        let rc = r.covariance();
        let want_mm = gv * pvv * gv.transpose() + gz * rc * gz.transpose();
        let want_mv = gv * pvv;
        assert_relative_eq!(
            p.fixed_view::<2, 2>(3, 3).into_owned(),
            want_mm,
            epsilon = 1e-7
        );
        assert_relative_eq!(
            p.fixed_view::<2, 3>(3, 0).into_owned(),
            want_mv,
            epsilon = 1e-7
        );
        assert_relative_eq!(
            f.map().means[0],
            sensor.inverse(&pose, &z).0,
            epsilon = 1e-12
        );
        assert!(is_psd(p));
        Ok(())
    }

    #[test]
    fn paper_log_known_association_stays_symmetric_psd_and_finite() -> Result<()> {
        let log = Simulator::new(SimConfig::paper(), Scenario::webmap(), 1)?.run()?;
        let mut f = EkfSlam::new(
            Bicycle::new(log.wheelbase)?,
            log.motion_noise,
            log.observation_noise,
            log.start_pose,
            EkfAssociation::Known,
        )?;
        let t = 2000.min(log.len());
        let obs: Vec<Observation> = log
            .observations
            .iter()
            .filter(|o| o.step < t)
            .copied()
            .collect();
        let out = f.run(&log.controls[..t], &log.dts[..t], &obs)?;
        assert_eq!(out.estimates.len(), t);
        for (e, c) in out.estimates.iter().zip(&out.covariances) {
            assert!(e.iter().all(|v| v.is_finite()));
            assert_relative_eq!(*c, c.transpose(), epsilon = 1e-12);
        }
        let p = f.covariance();
        assert_relative_eq!(p.clone(), p.transpose(), epsilon = 1e-12);
        assert!(is_psd(p));
        assert!(out.totals.n_updated > 0 && out.totals.n_new > 0);
        let err: f64 = out
            .estimates
            .iter()
            .zip(&log.true_poses[..t])
            .map(|(e, p)| (e.xy() - p.xy()).norm())
            .sum::<f64>()
            / t as f64;
        assert!(err.is_finite() && err < 10.0, "mean error {err}");
        Ok(())
    }

    #[test]
    fn rejects_bad_inputs() -> Result<()> {
        let (q, _) = noise()?;
        let zero = Noise2::new("observation_noise", 0.0, 0.1)?;
        assert!(EkfSlam::new(
            Bicycle::new(4.0)?,
            q,
            zero,
            Pose::zeros(),
            EkfAssociation::Known
        )
        .is_err());
        let (q, r) = noise()?;
        let ml = EkfAssociation::MaximumLikelihood {
            gate_reject: 5.0,
            gate_augment: 4.0,
        };
        assert!(EkfSlam::new(Bicycle::new(4.0)?, q, r, Pose::zeros(), ml).is_err());
        let mut f = EkfSlam::new(
            Bicycle::new(4.0)?,
            q,
            r,
            Pose::zeros(),
            EkfAssociation::Known,
        )?;
        assert!(f.predict(&Control::new(f64::NAN, 0.0), 0.1).is_err());
        assert!(f.update(&[(Measurement::new(-1.0, 0.0), 0)]).is_err());
        assert_eq!(f.n_landmarks(), 0);
        Ok(())
    }

    /// `set_state` refuses an indefinite covariance and a state of the wrong size, leaving
    /// the filter as it was; a semi-definite one (the start's zero pose block) is accepted.
    #[test]
    fn set_state_requires_a_psd_covariance_of_the_right_size() -> Result<()> {
        let (q, r) = noise()?;
        let mut f = EkfSlam::new(
            Bicycle::new(4.0)?,
            q,
            r,
            Pose::zeros(),
            EkfAssociation::Known,
        )?;
        let x = DVector::zeros(5);
        let negative = -DMatrix::<f64>::identity(5, 5);
        let message = f
            .set_state(x.clone(), negative, vec![1])
            .map_or_else(|e| e.to_string(), |()| String::from("accepted"));
        assert!(
            message.contains("`cov`") && message.contains("semi-definite"),
            "{message}"
        );
        let mut indefinite = DMatrix::<f64>::identity(5, 5);
        indefinite[(3, 4)] = 2.0;
        indefinite[(4, 3)] = 2.0;
        assert!(f.set_state(x.clone(), indefinite, vec![1]).is_err());
        assert!(f
            .set_state(DVector::zeros(7), DMatrix::zeros(7, 7), vec![1])
            .is_err());
        assert_eq!(f.n_landmarks(), 0);
        let mut psd = DMatrix::<f64>::zeros(5, 5);
        psd[(3, 3)] = 1.0;
        psd[(4, 4)] = 1.0;
        f.set_state(x, psd, vec![1])?;
        assert_eq!(f.n_landmarks(), 1);
        Ok(())
    }
}
